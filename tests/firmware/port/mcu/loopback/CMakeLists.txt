# The loop-back CiA 402 drives of the emulated board run (firmware/port/mcu/loopback.c),
# compiled for the tree's own target (natively, or arm64 under qemu-aarch64-static). The run
# itself on the Cortex-M4F is mcu.m4f-control-step (tests/CMakeLists.txt, scripts/mcu-run).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
add_executable(test_mcu_loopback test_loopback.c ${PROJECT_SOURCE_DIR}/firmware/port/mcu/loopback.c)
target_include_directories(test_mcu_loopback PRIVATE ${PROJECT_SOURCE_DIR}/firmware/port/mcu)
target_link_libraries(test_mcu_loopback PRIVATE endless_fw_core PkgConfig::CMOCKA)
endless_target_flags(test_mcu_loopback)
add_test(NAME mcu-run.loopback COMMAND test_mcu_loopback)
set_tests_properties(mcu-run.loopback PROPERTIES LABELS "unit;firmware" TIMEOUT 60)
