# endless monitor / endless plot (host/lib/src/lcm/, host/tools/cmd_monitor.cpp, cmd_plot.cpp):
# the library over memq://, the CLI on LCM logs, lcm-logger / lcm-logplayer over UDP
# multicast inside a private network namespace, the generated Python types, the benchmark.
add_executable(test_monitor test_monitor.cpp)
target_link_libraries(test_monitor PRIVATE endless_monitor)
target_include_directories(test_monitor PRIVATE ${PROJECT_SOURCE_DIR}/tests/host/analysis)
endless_target_flags(test_monitor)
add_test(NAME monitor.lib COMMAND test_monitor)

add_executable(telemetry_pub telemetry_pub.cpp)
target_link_libraries(telemetry_pub PRIVATE endless_monitor)
endless_target_flags(telemetry_pub)

add_executable(bench_monitor bench_monitor.cpp)
target_link_libraries(bench_monitor PRIVATE endless_monitor)
endless_target_flags(bench_monitor)

set(ENDLESS_MONITOR_ENV "ENDLESS_CLI=$<TARGET_FILE:endless>" "TELEMETRY_PUB=$<TARGET_FILE:telemetry_pub>"
    "BENCH_MONITOR=$<TARGET_FILE:bench_monitor>" "ENDLESS_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "ENDLESS_LCMTYPES_PYTHON_DIR=${ENDLESS_LCMTYPES_PYTHON_DIR}")
add_test(NAME monitor.cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh)
# lcm-logger and lcm-logplayer need UDP multicast: only inside `unshare -n` (root); skipped
# (exit 77) where a private network namespace cannot be made
add_test(NAME monitor.netns-logger COMMAND bash ${PROJECT_SOURCE_DIR}/tests/support/netns-run
                                          bash ${CMAKE_CURRENT_SOURCE_DIR}/test_netns.sh)
add_test(NAME monitor.python COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_python.sh)
add_test(NAME monitor.bench-smoke COMMAND bench_monitor --url memq:// --seconds 1)
set_tests_properties(monitor.lib monitor.cli monitor.netns-logger monitor.python monitor.bench-smoke
                     PROPERTIES LABELS "monitor" TIMEOUT 120 ENVIRONMENT "${ENDLESS_MONITOR_ENV}")
set_tests_properties(monitor.netns-logger PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL ON)
set_tests_properties(monitor.python PROPERTIES SKIP_RETURN_CODE 77) # without python3
