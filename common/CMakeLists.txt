# The portable C11 core: one source compiled as double (_f64), float (_f32) and Q16.16 (_q16).
# The Cortex-M builds (cmake/toolchains/) reuse this file with ENDLESS_FORMATS set.
set(ENDLESS_FORMATS "f64;f32;q16" CACHE STRING "Number formats of the core to build")

add_library(endless_base STATIC src/status.c src/names.c src/q16.c)
add_library(endless::base ALIAS endless_base)
target_include_directories(endless_base PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_definitions(endless_base PUBLIC ENDLESS_MAX_CABLES=${ENDLESS_MAX_CABLES})
endless_target_flags(endless_base)

set(ENDLESS_CORE_SOURCES src/linalg.c src/model.c src/kinematics.c src/forces.c)
foreach(fmt IN LISTS ENDLESS_FORMATS)
  string(TOUPPER ${fmt} FMT)
  add_library(endless_core_${fmt} STATIC ${ENDLESS_CORE_SOURCES})
  add_library(endless::core_${fmt} ALIAS endless_core_${fmt})
  target_compile_definitions(endless_core_${fmt} PRIVATE ENDLESS_FMT_${FMT})
  target_link_libraries(endless_core_${fmt} PUBLIC endless_base)
  if(NOT fmt STREQUAL "q16")
    if(CMAKE_CROSSCOMPILING)
      # By name: the compiler driver picks newlib's libm of the multilib that matches the
      # CPU and float-ABI flags; a path found by find_library would be the default
      # (ARM-state, soft-float) one and fail to link or mix ABIs.
      target_link_libraries(endless_core_${fmt} PUBLIC m)
    else()
      find_library(ENDLESS_LIBM m)
      if(ENDLESS_LIBM)
        target_link_libraries(endless_core_${fmt} PUBLIC ${ENDLESS_LIBM})
      endif()
    endif()
  endif()
  # the core never reads errno (STYLE: no global errno); this lets sqrt be one instruction
  target_compile_options(endless_core_${fmt} PRIVATE -fno-math-errno)
  endless_target_flags(endless_core_${fmt})
endforeach()

# The robot image parser (docs/robot-image.md): double-based, so only where the f64 core is
# built; the firmware and the host tools link endless::image.
if("f64" IN_LIST ENDLESS_FORMATS)
  add_library(endless_image STATIC src/image.c)
  add_library(endless::image ALIAS endless_image)
  target_link_libraries(endless_image PUBLIC endless_core_f64)
  target_compile_options(endless_image PRIVATE -fno-math-errno)
  endless_target_flags(endless_image)
endif()

# install and export: another CMake project does find_package(endless) and links
# endless::core_f64 (or core_f32, core_q16)
include(GNUInstallDirs)
set_target_properties(endless_base PROPERTIES EXPORT_NAME base)
set(endless_install_targets endless_base)
foreach(fmt IN LISTS ENDLESS_FORMATS)
  set_target_properties(endless_core_${fmt} PROPERTIES EXPORT_NAME core_${fmt})
  list(APPEND endless_install_targets endless_core_${fmt})
endforeach()
if(TARGET endless_image)
  set_target_properties(endless_image PROPERTIES EXPORT_NAME image)
  list(APPEND endless_install_targets endless_image)
endif()
install(TARGETS ${endless_install_targets} EXPORT endlessTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/endless DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
