# The firmware: core/ the portable control step (C11, no heap, no OS calls: it also compiles
# with arm-none-eabi-gcc) and port/linux/ endless-fw (SocketCAN, clock_nanosleep, LCM).
add_subdirectory(protocol) # endless::canopen, linked by the host too

# endless::fw_core: the step with its numerics in double; endless::fw_core_f32 (where the f32
# core is built): the same sources in single precision (ENDLESS_FW_F32, endless/fw/real.h),
# for boards with a single-precision FPU. Both parse the image in double (endless::image).
set(ENDLESS_FW_CORE_SOURCES
  core/src/winch.c core/src/traj.c core/src/fk.c core/src/drives.c core/src/motion.c core/src/plan.c
  core/src/monitors.c core/src/supervisor.c core/src/step.c)
add_library(endless_fw_core STATIC ${ENDLESS_FW_CORE_SOURCES})
add_library(endless::fw_core ALIAS endless_fw_core)
target_include_directories(endless_fw_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(endless_fw_core PUBLIC endless_canopen endless_core_f64 endless_image)
target_compile_options(endless_fw_core PRIVATE -fno-math-errno)
endless_target_flags(endless_fw_core)
if(TARGET endless_core_f32)
  add_library(endless_fw_core_f32 STATIC ${ENDLESS_FW_CORE_SOURCES})
  add_library(endless::fw_core_f32 ALIAS endless_fw_core_f32)
  target_include_directories(endless_fw_core_f32 PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core/include> $<INSTALL_INTERFACE:include>)
  target_compile_definitions(endless_fw_core_f32 PUBLIC ENDLESS_FW_F32=1)
  target_link_libraries(endless_fw_core_f32 PUBLIC endless_canopen endless_core_f32 endless_image)
  target_compile_options(endless_fw_core_f32 PRIVATE -fno-math-errno)
  endless_target_flags(endless_fw_core_f32)
endif()

if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/port/linux/CMakeLists.txt)
  set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME fw) # the endless-fw package (packaging/)
  add_subdirectory(port/linux)
endif()
# the emulated board run of the step (Cortex-M4F under QEMU, and its host reference)
add_subdirectory(port/mcu)
