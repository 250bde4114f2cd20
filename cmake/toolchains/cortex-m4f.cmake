# Cortex-M4 with the single-precision FPU (hard-float ABI): the target of the f32 core.
#   cmake -S . -B build/mcu-m4f -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/cortex-m4f.cmake \
#         -DENDLESS_FORMATS=f32        (or: cmake --preset mcu-m4f)
set(ENDLESS_MCU_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-gcc.cmake)
