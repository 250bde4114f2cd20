# LCM message types of endless (package `endless`), generated at build time by Debian's lcm-gen
# (scripts/install-deps build: liblcm-dev, liblcm-bin). docs/telemetry.md has every field.
#
# Targets:
#   endless::lcmtypes_c    static library of the generated C; include dir has endless_telemetry_t.h,
#                          endless_event_t.h; links lcm (pkg-config lcm)
#   endless::lcmtypes_cpp  INTERFACE; include dir has endless/telemetry_t.hpp, endless/event_t.hpp;
#                          links lcm (lcm/lcm-cpp.hpp is header-only over the C library)
# Python bindings: ${ENDLESS_LCMTYPES_PYTHON_DIR}/endless/{__init__,telemetry_t,event_t}.py
# (also the global property ENDLESS_LCMTYPES_PYTHON_DIR); put that directory on PYTHONPATH.
find_program(ENDLESS_LCM_GEN lcm-gen)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM IMPORTED_TARGET lcm)
if(NOT ENDLESS_LCM_GEN OR NOT LCM_FOUND)
  message(FATAL_ERROR "ENDLESS_WITH_LCM=ON needs lcm-gen and pkg-config lcm "
                      "(scripts/install-deps build), or configure with -DENDLESS_WITH_LCM=OFF")
endif()

set(ENDLESS_LCMTYPES ${CMAKE_CURRENT_SOURCE_DIR}/endless_telemetry_t.lcm
                     ${CMAKE_CURRENT_SOURCE_DIR}/endless_event_t.lcm)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(gen_c ${gen}/c)
set(gen_cpp ${gen}/cpp)
set(gen_py ${gen}/python)

set(outputs_c ${gen_c}/endless_telemetry_t.c ${gen_c}/endless_telemetry_t.h
              ${gen_c}/endless_event_t.c ${gen_c}/endless_event_t.h)
set(outputs_cpp ${gen_cpp}/endless/telemetry_t.hpp ${gen_cpp}/endless/event_t.hpp)
set(outputs_py ${gen_py}/endless/__init__.py ${gen_py}/endless/telemetry_t.py
               ${gen_py}/endless/event_t.py)

# One invocation for all types: lcm-gen writes the Python package's __init__.py from the set
# it is given. The old output is removed first so that a renamed type leaves nothing behind.
add_custom_command(
  OUTPUT ${outputs_c} ${outputs_cpp} ${outputs_py}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_c} ${gen_cpp} ${gen_py}
  COMMAND ${ENDLESS_LCM_GEN} -c --c-cpath ${gen_c} --c-hpath ${gen_c}
                             -x --cpp-std c++11 --cpp-hpath ${gen_cpp}
                             -p --ppath ${gen_py}
                             ${ENDLESS_LCMTYPES}
  DEPENDS ${ENDLESS_LCMTYPES}
  COMMENT "lcm-gen: endless LCM types (C, C++, Python)"
  VERBATIM)
add_custom_target(endless_lcmtypes_gen DEPENDS ${outputs_c} ${outputs_cpp} ${outputs_py})

add_library(endless_lcmtypes_c STATIC ${gen_c}/endless_telemetry_t.c ${gen_c}/endless_event_t.c)
add_library(endless::lcmtypes_c ALIAS endless_lcmtypes_c)
add_dependencies(endless_lcmtypes_c endless_lcmtypes_gen)
target_include_directories(endless_lcmtypes_c PUBLIC
  $<BUILD_INTERFACE:${gen_c}> $<INSTALL_INTERFACE:include/endless/lcmtypes>)
target_link_libraries(endless_lcmtypes_c PUBLIC PkgConfig::LCM)
set_target_properties(endless_lcmtypes_c PROPERTIES POSITION_INDEPENDENT_CODE ON)
# generated code: not held to the house warning set, but built with the sanitizers when asked
if(ENDLESS_SANITIZE)
  target_compile_options(endless_lcmtypes_c PRIVATE -fsanitize=address,undefined
                         -fno-sanitize-recover=all -fno-omit-frame-pointer)
endif()

add_library(endless_lcmtypes_cpp INTERFACE)
add_library(endless::lcmtypes_cpp ALIAS endless_lcmtypes_cpp)
add_dependencies(endless_lcmtypes_cpp endless_lcmtypes_gen) # followed transitively by users
target_include_directories(endless_lcmtypes_cpp INTERFACE
  $<BUILD_INTERFACE:${gen_cpp}> $<INSTALL_INTERFACE:include/endless/lcmtypes>)
target_link_libraries(endless_lcmtypes_cpp INTERFACE PkgConfig::LCM)

set(ENDLESS_LCMTYPES_PYTHON_DIR ${gen_py} CACHE INTERNAL "generated Python LCM types (PYTHONPATH)")
set_property(GLOBAL PROPERTY ENDLESS_LCMTYPES_PYTHON_DIR ${gen_py})

include(GNUInstallDirs)
install(FILES ${ENDLESS_LCMTYPES} DESTINATION ${CMAKE_INSTALL_DATADIR}/endless/lcmtypes)
install(FILES ${gen_c}/endless_telemetry_t.h ${gen_c}/endless_event_t.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/endless/lcmtypes)
install(FILES ${outputs_cpp} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/endless/lcmtypes/endless)
install(FILES ${outputs_py} DESTINATION ${CMAKE_INSTALL_DATADIR}/endless/lcmtypes/python/endless)
install(TARGETS endless_lcmtypes_c ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
