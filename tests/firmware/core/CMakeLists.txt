# CMocka tests of firmware/core, one file per module, on a mocked port (fwharness: a Z12 image
# in memory and simulated CiA 402 drives).
add_library(endless_fw_harness STATIC fwharness.c)
target_include_directories(endless_fw_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(endless_fw_harness PUBLIC endless_fw_core endless_test_support m)
endless_target_flags(endless_fw_harness)

foreach(name IN ITEMS test_winch test_traj test_fk test_monitors test_step test_safety test_exit test_rx test_startup test_cable)
  add_executable(fw_${name} ${name}.c)
  target_link_libraries(fw_${name} PRIVATE endless_fw_harness PkgConfig::CMOCKA m)
  endless_target_flags(fw_${name})
  add_test(NAME fw.${name} COMMAND fw_${name})
  set_tests_properties(fw.${name} PROPERTIES LABELS "unit;firmware" TIMEOUT 120)
endforeach()

# endless-bench-fwstep: step time per phase (figures in docs/benchmarks.md); the smoke test
# only shows that it runs (its timings mean nothing)
add_executable(endless-bench-fwstep bench_step.c)
target_link_libraries(endless-bench-fwstep PRIVATE endless_fw_harness m)
endless_target_flags(endless-bench-fwstep)
add_test(NAME bench.fwstep.smoke COMMAND endless-bench-fwstep --cycles 500 --json)
set_tests_properties(bench.fwstep.smoke PROPERTIES LABELS "bench" TIMEOUT 120)

# firmware/core and the protocol library stay portable: every source compiles for a Cortex-M4F with newlib, warnings as
# errors (where scripts/install-deps mcu installed the cross compiler)
find_program(ENDLESS_FW_ARM_GCC arm-none-eabi-gcc)
if(ENDLESS_FW_ARM_GCC)
  file(GLOB fw_core_sources ${PROJECT_SOURCE_DIR}/firmware/core/src/*.c
                            ${PROJECT_SOURCE_DIR}/firmware/protocol/src/*.c)
  add_test(NAME fw.core-compiles-for-cortex-m4f
           COMMAND bash -c "set -e; for f in \"$@\"; do ${ENDLESS_FW_ARM_GCC} -std=c11 -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -Wall -Wextra -Wpedantic -Wshadow -Wvla -Werror -DENDLESS_MAX_CABLES=${ENDLESS_MAX_CABLES} -I${PROJECT_SOURCE_DIR}/common/include -I${PROJECT_SOURCE_DIR}/firmware/core/include -I${PROJECT_SOURCE_DIR}/firmware/protocol/include -c \"$f\" -o /dev/null; done" fwcore ${fw_core_sources})
  set_tests_properties(fw.core-compiles-for-cortex-m4f PROPERTIES LABELS "firmware;mcu" TIMEOUT 120)
endif()

# endless-fw-framelog: every frame of five deterministic scenarios; fw.framelog compares their
# SHA-256 with tests/data/fw-framelog.sha256, recorded from the core before its split into four
# parts (the logs were identical byte for byte): a change of any frame the step emits fails it
add_executable(endless-fw-framelog framelog.c)
target_link_libraries(endless-fw-framelog PRIVATE endless_fw_harness m)
endless_target_flags(endless-fw-framelog)
add_test(NAME fw.framelog
         COMMAND bash -c "set -e -o pipefail; while read -r sum name; do case \"$sum\" in \"#\"*) continue ;; esac; got=$($<TARGET_FILE:endless-fw-framelog> \"$name\" 2>/dev/null | sha256sum | cut -d' ' -f1); if [ \"$got\" != \"$sum\" ]; then echo \"fw.framelog: $name: frames changed (sha256 $got, recorded $sum)\"; exit 1; fi; echo \"fw.framelog: $name: identical\"; done < ${PROJECT_SOURCE_DIR}/tests/data/fw-framelog.sha256")
set_tests_properties(fw.framelog PROPERTIES LABELS "unit;firmware" TIMEOUT 300)

# the f32 build of the core against the f64 build: the harness and the frame-log program built
# again on endless::fw_core_f32; fw.f32-vs-f64 compares their target counts and forces cycle
# by cycle over the nominal turn and the fault-reset scenario (bounds: tests/firmware/core/f32_vs_f64.sh)
if(TARGET endless_fw_core_f32)
  add_library(endless_fw_harness_f32 STATIC fwharness.c)
  target_include_directories(endless_fw_harness_f32 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(endless_fw_harness_f32 PUBLIC endless_fw_core_f32 endless_test_support m)
  endless_target_flags(endless_fw_harness_f32)
  add_executable(endless-fw-framelog-f32 framelog.c)
  target_link_libraries(endless-fw-framelog-f32 PRIVATE endless_fw_harness_f32 m)
  endless_target_flags(endless-fw-framelog-f32)
  add_test(NAME fw.f32-vs-f64
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/f32_vs_f64.sh $<TARGET_FILE:endless-fw-framelog>
                   $<TARGET_FILE:endless-fw-framelog-f32>)
  set_tests_properties(fw.f32-vs-f64 PROPERTIES LABELS "unit;firmware" TIMEOUT 300)
endif()
