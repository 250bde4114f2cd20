add_library(endless_test_support STATIC support/robots.c)
target_include_directories(endless_test_support PUBLIC support)
target_link_libraries(endless_test_support PUBLIC endless_core_f64 endless_core_f32 endless_core_q16)
endless_target_flags(endless_test_support)
# The tree mirrors the source tree: common/, firmware/{core,protocol,port/...}, host/..., and
# system/ for what runs the built programs together (HIL, packaging, install, fuzzing)
add_subdirectory(common) # common/: CMocka per module and format, the Eigen reference, the image parser
add_subdirectory(bench)
if(TARGET endless_fw_core)
  add_subdirectory(firmware)
endif()
if(TARGET endless_host)
  add_subdirectory(host)       # needs the host library (ENDLESS_BUILD_HOST)
  add_subdirectory(system/hil) # winchsim, frame logs, the vcan scenarios (natively or in the VM)
  add_subdirectory(system/interop) # tshark and the Python canopen library against our CANopen
endif()
add_subdirectory(system/packaging) # cpack -G DEB, dpkg -c, systemd-analyze verify; scripts/flash --dry-run

# The rest builds and runs host programs: not in a cross build (preset arm64), whose tests
# run in qemu-aarch64-static
if(CMAKE_CROSSCOMPILING)
  return()
endif()

# Every C/C++ source and header as clang-format-16 writes it with .clang-format (braces on
# every body: MISRA C:2012 15.6); scripts/format --fix rewrites them. The self-test checks
# that the check refuses a brace-less if/for and that the fix compiles.
add_test(NAME format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/format --check)
add_test(NAME format.self-test COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/format --self-test)
set_tests_properties(format format.self-test PROPERTIES LABELS "format" TIMEOUT 300)

# find_package(endless) from an installed tree works for another CMake project
add_test(NAME install.find-package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/install/run.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install.find-package PROPERTIES LABELS "install" TIMEOUT 120)

# Cortex-M builds of the core (scripts/mcu-check, docs/mcu.md): the Cortex-M0 q16 build must
# not contain a floating-point routine. Registered only where the cross compiler is installed
# (scripts/install-deps mcu). The MCU trees go into this build tree so that host trees
# tested in parallel never share one.
find_program(ENDLESS_ARM_NONE_EABI_GCC arm-none-eabi-gcc)
if(ENDLESS_ARM_NONE_EABI_GCC)
  add_test(NAME mcu.cortex-m0-no-float
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/mcu-check --build-dir ${CMAKE_CURRENT_BINARY_DIR}/mcu)
  add_test(NAME mcu.check-self-test COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/mcu-check --self-test)
  set_tests_properties(mcu.cortex-m0-no-float mcu.check-self-test PROPERTIES LABELS "mcu" TIMEOUT 300)
endif()

# The control step on an emulated Cortex-M4F (QEMU mps2-an386, semihosting) against the host's
# forces (scripts/mcu-run, docs/mcu.md); needs scripts/install-deps mcu (qemu-system-arm).
find_program(ENDLESS_QEMU_SYSTEM_ARM qemu-system-arm)
if(ENDLESS_ARM_NONE_EABI_GCC AND ENDLESS_QEMU_SYSTEM_ARM AND TARGET endless AND TARGET endless-mcu-ref)
  add_test(NAME mcu.m4f-control-step
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/mcu-run --endless $<TARGET_FILE:endless>
                   --ref $<TARGET_FILE:endless-mcu-ref> --build-dir ${CMAKE_CURRENT_BINARY_DIR}/mcu-run)
  set_tests_properties(mcu.m4f-control-step PROPERTIES LABELS "mcu" TIMEOUT 900)
  if(TARGET endless-mcu-ref-f32)
    # the f32 step on the FPU (its own tree DIR/m4f-f32); RUN_SERIAL with the f64 run: both
    # pack into the same DIR
    add_test(NAME mcu.m4f-control-step-f32
             COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/mcu-run --format f32 --endless $<TARGET_FILE:endless>
                     --ref $<TARGET_FILE:endless-mcu-ref-f32> --build-dir ${CMAKE_CURRENT_BINARY_DIR}/mcu-run)
    set_tests_properties(mcu.m4f-control-step-f32 PROPERTIES LABELS "mcu" TIMEOUT 900 RUN_SERIAL ON)
    set_tests_properties(mcu.m4f-control-step PROPERTIES RUN_SERIAL ON)
  endif()
endif()

# libFuzzer on the robot image parser, the robot JSON loader and the trajectory CSV parser
# (scripts/fuzz: its own clang tree in this build tree), about 60 s each; fails on any crash
# or sanitizer report. Label fuzz: the Release pass only. The three share the tree, so they
# run one after the other.
find_program(ENDLESS_CLANG clang)
if(ENDLESS_CLANG AND TARGET endless_image)
  foreach(target image robot traj)
    add_test(NAME fuzz.${target} COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz --target ${target}
             --build-dir ${CMAKE_CURRENT_BINARY_DIR}/fuzz --time 60)
    set_tests_properties(fuzz.${target} PROPERTIES LABELS "fuzz" TIMEOUT 600 RESOURCE_LOCK fuzz-tree)
  endforeach()
endif()
