# The emulated board run of the control step (docs/mcu.md, scripts/mcu-run):
#   bare metal (Cortex-M4F tree with ENDLESS_FORMATS=f64 and ENDLESS_MCU_IMAGE_C set):
#     endless_mcu_fw.elf  for QEMU's mps2-an386, output over semihosting
#   host:
#     endless-mcu-ref     the same run on the host, and the comparison with the MCU's output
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
    target_link_libraries(endless_mcu_fw PRIVATE endless_fw_core)
    target_link_options(endless_mcu_fw PRIVATE
      --specs=nano.specs --specs=nosys.specs -nostartfiles
      -T${CMAKE_CURRENT_SOURCE_DIR}/mps2-an386.ld
      -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/endless_mcu_fw.map)
    endless_target_flags(endless_mcu_fw)
  endif()
else()
  add_executable(endless-mcu-ref ref_main.c run.c loopback.c)
  target_include_directories(endless-mcu-ref PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(endless-mcu-ref PRIVATE -fno-math-errno)
  target_link_libraries(endless-mcu-ref PRIVATE endless_fw_core m)
  endless_target_flags(endless-mcu-ref)
endif()
