# Tests of the Linux port of the firmware (firmware/port/linux/): CMocka unit tests of its
# modules (no CAN needed), the LCM publisher over memq://, the endless-fw command line, and
# the SocketCAN program for a real vcan interface (tests/system/hil/test_socketcan.c).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

set(port_tests test_args test_calibfile test_txq test_spsc test_canframe test_supervise)
if(ENDLESS_WITH_LCM)
  list(APPEND port_tests test_telemetry test_publisher)
endif()
foreach(name IN LISTS port_tests)
  add_executable(port_${name} ${name}.c)
  target_link_libraries(port_${name} PRIVATE endless_fw_port PkgConfig::CMOCKA)
  endless_target_flags(port_${name})
  add_test(NAME port.${name} COMMAND port_${name})
  set_tests_properties(port.${name} PROPERTIES LABELS "unit;port" TIMEOUT 60)
endforeach()

if(ENDLESS_WITH_LCM)
  # the same over UDP multicast, kept inside a private network namespace (skips without root)
  add_test(NAME port.test_publisher.udpm
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/support/netns-run $<TARGET_FILE:port_test_publisher>)
  set_tests_properties(port.test_publisher.udpm PROPERTIES LABELS "port" TIMEOUT 60 SKIP_RETURN_CODE 77
                       ENVIRONMENT "ENDLESS_TEST_LCM_URL=udpm://239.255.76.67:7667?ttl=0")
endif()

# endless-fw's start-up refusals: one line, the right exit code, no frame (needs no CAN)
add_test(NAME port.endless-fw.cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli.sh $<TARGET_FILE:endless-fw>
                                          $<$<TARGET_EXISTS:endless>:$<TARGET_FILE:endless>>)
set_tests_properties(port.endless-fw.cli PROPERTIES LABELS "port" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The SocketCAN program on real vcan: natively in a private network namespace where the kernel
# has vcan (socketcan.sh, FD and classic MTU), in the HIL VM by tests/system/hil/; here (no CAN in the
# kernel) it reports SKIP (exit 77).
add_executable(test_socketcan ${PROJECT_SOURCE_DIR}/tests/system/hil/test_socketcan.c)
target_link_libraries(test_socketcan PRIVATE endless_fw_socketcan endless_fw_port)
endless_target_flags(test_socketcan)
add_test(NAME port.socketcan.vcan0 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/socketcan.sh $<TARGET_FILE:test_socketcan>)
set_tests_properties(port.socketcan.vcan0 PROPERTIES LABELS "port;vcan" TIMEOUT 60 SKIP_RETURN_CODE 77)

# endless-bench-port: the step of Z12, wake-up latency, the publisher hand-over (figures in
# docs/benchmarks.md); needs the firmware core's simulated drives (tests/firmware/core/fwharness)
if(TARGET endless_fw_harness)
  add_executable(endless-bench-port bench_port.c)
  target_link_libraries(endless-bench-port PRIVATE endless_fw_harness endless_fw_port)
  target_link_options(endless-bench-port PRIVATE -Wl,--wrap=endless_fw_step)
  endless_target_flags(endless-bench-port)
  add_test(NAME bench.port.smoke COMMAND endless-bench-port --cycles 200 --rate 2000 --rt 0)
  set_tests_properties(bench.port.smoke PROPERTIES LABELS "bench;port" TIMEOUT 120)
endif()
