# The emulated board run of the control step (docs/mcu.md, scripts/mcu-run):
#   bare metal (Cortex-M4F tree with ENDLESS_FORMATS=f64 and ENDLESS_MCU_IMAGE_C set):
#     endless_mcu_fw.elf  for QEMU's mps2-an386, output over semihosting
#   host:
#     endless-mcu-ref     the same run on the host, and the comparison with the MCU's output
# the number format of the step on the board: f64 (endless::fw_core, software double on a
# Cortex-M4F) or f32 (endless::fw_core_f32, the FPU; needs f32 in ENDLESS_FORMATS)
set(ENDLESS_MCU_FW_FORMAT "f64" CACHE STRING "Number format of the control step of the board run (f64 or f32)")
if(ENDLESS_MCU_FW_FORMAT STREQUAL "f32")
  set(_endless_mcu_fw endless_fw_core_f32)
else()
  set(_endless_mcu_fw endless_fw_core)
endif()
if(ENDLESS_BARE_METAL)
  set(ENDLESS_MCU_IMAGE_C "" CACHE FILEPATH
      "robot image as C: endless pack ROBOT --c-array FILE --c-symbol endless_mcu_image")
  if(ENDLESS_MCU_IMAGE_C)
    add_executable(endless_mcu_fw main_mps2.c startup_cortexm.c run.c loopback.c ${ENDLESS_MCU_IMAGE_C})
    set_target_properties(endless_mcu_fw PROPERTIES SUFFIX ".elf"
                          LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mps2-an386.ld)
    target_include_directories(endless_mcu_fw PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(endless_mcu_fw PRIVATE ENDLESS_STARTUP_FPU ENDLESS_STARTUP_PAINT_STACK)
    target_compile_options(endless_mcu_fw PRIVATE --specs=nano.specs -fno-math-errno)
    target_link_libraries(endless_mcu_fw PRIVATE ${_endless_mcu_fw})
    target_link_options(endless_mcu_fw PRIVATE
      --specs=nano.specs --specs=nosys.specs -nostartfiles
      -T${CMAKE_CURRENT_SOURCE_DIR}/mps2-an386.ld
      -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/endless_mcu_fw.map)
    endless_target_flags(endless_mcu_fw)
  endif()
else()
  # endless-mcu-ref: the host side of the f64 board run; endless-mcu-ref-f32: of the f32 run
  add_executable(endless-mcu-ref ref_main.c run.c loopback.c)
  target_include_directories(endless-mcu-ref PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(endless-mcu-ref PRIVATE -fno-math-errno)
  target_link_libraries(endless-mcu-ref PRIVATE endless_fw_core m)
  endless_target_flags(endless-mcu-ref)
  if(TARGET endless_fw_core_f32)
    add_executable(endless-mcu-ref-f32 ref_main.c run.c loopback.c)
    target_include_directories(endless-mcu-ref-f32 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(endless-mcu-ref-f32 PRIVATE -fno-math-errno)
    target_link_libraries(endless-mcu-ref-f32 PRIVATE endless_fw_core_f32 m)
    endless_target_flags(endless-mcu-ref-f32)
  endif()
endif()
