# Cortex-M0 (ARMv6-M, no FPU, soft-float ABI): the target of the Q16.16 core, which must not
# need a single floating-point routine (scripts/mcu-check verifies it).
#   cmake -S . -B build/mcu-m0 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/cortex-m0.cmake \
#         -DENDLESS_FORMATS=q16        (or: cmake --preset mcu-m0)
set(ENDLESS_MCU_CPU_FLAGS "-mcpu=cortex-m0 -mthumb -mfloat-abi=soft")
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-gcc.cmake)
