# Bare-metal link programs of the core, one per format of this MCU build tree
# (ENDLESS_FORMATS): every public function on the Z12, linked with a vector table (firmware/port/mcu/startup_cortexm.c),
# mcu.ld and newlib-nano so that the ELF holds all the core needs. scripts/mcu-check inspects
# and measures them. Added by the top level only when cross-compiling.
foreach(fmt IN LISTS ENDLESS_FORMATS)
  string(TOUPPER ${fmt} FMT)
  set(tgt endless_mcu_main_${fmt})
  add_executable(${tgt} mcu_main.c ${PROJECT_SOURCE_DIR}/firmware/port/mcu/startup_cortexm.c)
  set_target_properties(${tgt} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mcu.ld)
  target_compile_definitions(${tgt} PRIVATE ENDLESS_FMT_${FMT})
  target_compile_options(${tgt} PRIVATE --specs=nano.specs)
  target_link_libraries(${tgt} PRIVATE endless_core_${fmt})
  target_link_options(${tgt} PRIVATE
    --specs=nano.specs --specs=nosys.specs -nostartfiles
    -T${CMAKE_CURRENT_SOURCE_DIR}/mcu.ld
    -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${tgt}.map -Wl,--cref)
  endless_target_flags(${tgt})
endforeach()
