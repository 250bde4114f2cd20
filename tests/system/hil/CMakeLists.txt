# Hardware-in-the-loop on vcan (tests/system/hil/README.md): endless-fw, endless winchsim and a
# telemetry subscriber together on SocketCAN, natively where the kernel has vcan, otherwise
# in the QEMU VM of scripts/hil-vm. Labels: "hil" for the scenarios (ctest -L hil runs
# exactly them), "host" for the unit tests of the simulator and the frame-log checker.

# programs the scenarios run (also inside the VM: scripts/hil-vm copies their libraries)
add_executable(hil_can_smoke hil_can_smoke.c)
endless_target_flags(hil_can_smoke)
add_executable(hil_canlog hil_canlog.c)
endless_target_flags(hil_canlog)
add_executable(hil_cable_check hil_cable_check.c)
target_include_directories(hil_cable_check PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_link_libraries(hil_cable_check PRIVATE endless::image m)
endless_target_flags(hil_cable_check)
# Debian 12's aarch64-linux-gnu-gcc 12 stops with an internal compiler error (in
# vect_transform_reduction) vectorising its plant check at -O3; a test tool needs no SIMD
target_compile_options(hil_cable_check PRIVATE -fno-tree-vectorize)
add_executable(hil_canlog_check hil_canlog_check.cpp)
# the firmware core for its winch conversion (counts -> cable length) in the --image IK check
target_link_libraries(hil_canlog_check PRIVATE endless_host endless_fw_core)
endless_target_flags(hil_canlog_check)
if(TARGET endless_lcmtypes_c)
  add_executable(hil_lcm_smoke hil_lcm_smoke.c)
  target_link_libraries(hil_lcm_smoke PRIVATE endless_lcmtypes_c) # brings liblcm
  endless_target_flags(hil_lcm_smoke)
endif()

# unit tests without sockets
add_executable(test_winchsim test_winchsim.cpp)
target_link_libraries(test_winchsim PRIVATE endless_host)
endless_target_flags(test_winchsim)
add_test(NAME host.winchsim COMMAND test_winchsim)
add_executable(test_canlog_check test_canlog_check.cpp)
target_link_libraries(test_canlog_check PRIVATE endless_host endless_fw_core)
endless_target_flags(test_canlog_check)
add_test(NAME host.canlog-check COMMAND test_canlog_check ${PROJECT_SOURCE_DIR}/tests/data/image/z12-small.img)
add_test(NAME host.winchsim-cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/winchsim_cli.sh $<TARGET_FILE:endless> ${PROJECT_SOURCE_DIR}/robots)
set_tests_properties(host.winchsim host.canlog-check host.winchsim-cli PROPERTIES LABELS "host" TIMEOUT 60)

# The scenarios: one run of the harness (one VM boot for all of them), then one test per
# scenario that passes only when that scenario's result file says so. In the VM the guest's
# time is instruction-counted (docs/hil.md, "Virtual time"): a VM test is not disturbed by
# what else runs on the host, so none of them needs RUN_SERIAL; hil_vcan serialises the runs
# that share this tree's harness work directory (and, natively, the vcan names).
file(GLOB hil_scenario_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/*.sh)
set(ENDLESS_HIL_SCENARIOS)
foreach(f IN LISTS hil_scenario_files)
  get_filename_component(n ${f} NAME_WE)
  if(NOT n STREQUAL "lib" AND NOT n STREQUAL "run-all")
    list(APPEND ENDLESS_HIL_SCENARIOS ${n})
  endif()
endforeach()
set(hil_out ${CMAKE_CURRENT_BINARY_DIR}/results)
add_test(NAME hil.run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --build-dir ${PROJECT_BINARY_DIR} --out ${hil_out}
                      --no-build --fixture)
set_tests_properties(hil.run PROPERTIES LABELS "hil" TIMEOUT 3000 FIXTURES_SETUP hil_results
                     RESOURCE_LOCK hil_vcan)
foreach(s IN LISTS ENDLESS_HIL_SCENARIOS)
  add_test(NAME hil.${s} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --result ${hil_out} ${s})
  set_tests_properties(hil.${s} PROPERTIES LABELS "hil" TIMEOUT 30 FIXTURES_REQUIRED hil_results)
endforeach()
# the load test: the nominal scenario in the VM while two busy processes of the harness load
# both host cores (bounded by the run's limit, ended by the harness); its cycle, telemetry,
# RUNNING and per-bus SYNC counts must equal those of an idle run of the same scenario, which
# the harness makes first (docs/hil.md, "CTest"). Its own work directory, so it runs beside
# hil.run.
add_test(NAME hil.load
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --build-dir ${PROJECT_BINARY_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/results-load
                      --work ${CMAKE_CURRENT_BINARY_DIR}/work-load --vm --no-build --only nominal
                      --load 2 --same-as idle)
set_tests_properties(hil.load PROPERTIES LABELS "hil" TIMEOUT 3000)
# the native path (vcan in this kernel, private network namespace): skipped with a message
# where `ip link add type vcan` fails, as on a kernel without CAN
add_test(NAME hil.native
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --build-dir ${PROJECT_BINARY_DIR}
                      --out ${CMAKE_CURRENT_BINARY_DIR}/results-native --native --no-build --only smoke,nominal)
set_tests_properties(hil.native PROPERTIES LABELS "hil" TIMEOUT 300 SKIP_RETURN_CODE 77
                     RESOURCE_LOCK hil_vcan)

# The emulated arm64 board (scripts/hil-arm64, docs/hil.md): cross-builds the rig's programs
# into its own tree inside this one, boots the arm64 QEMU VM and runs smoke and nominal there
# Registered where the arm64 cross toolchain (scripts/install-deps cross) and
# qemu-system-aarch64 are installed; its own tree, so it runs beside hil.run.
find_program(ENDLESS_AARCH64_GXX aarch64-linux-gnu-g++)
find_program(ENDLESS_QEMU_SYSTEM_AARCH64 qemu-system-aarch64)
if(ENDLESS_AARCH64_GXX AND ENDLESS_QEMU_SYSTEM_AARCH64 AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME hil.arm64
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/hil-arm64 --build-dir ${CMAKE_CURRENT_BINARY_DIR}/arm64
                        --host-build-dir ${PROJECT_BINARY_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/results-arm64)
  set_tests_properties(hil.arm64 PROPERTIES LABELS "hil;arm64" TIMEOUT 3000)
endif()
