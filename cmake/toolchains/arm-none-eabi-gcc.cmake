# Shared part of the Cortex-M toolchain files (cortex-m4f.cmake, cortex-m0.cmake): Debian's
# arm-none-eabi-gcc with newlib (scripts/install-deps mcu). The including file sets
# ENDLESS_MCU_CPU_FLAGS (core, instruction set, float ABI) before including this one.
#
# The CPU and ABI flags go into CMAKE_<LANG>_FLAGS_INIT rather than onto targets: they
# describe the platform, must reach every object (try_compile checks included) and must
# match the multilib the driver picks for newlib and libgcc. Warning and feature flags stay
# per target (cmake/EndlessWarnings.cmake).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
# No hosted link without a linker script and startup code: compiler checks build archives.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(_endless_mcu_common "${ENDLESS_MCU_CPU_FLAGS} -ffunction-sections -fdata-sections -fno-math-errno")
set(CMAKE_C_FLAGS_INIT "${_endless_mcu_common}")
set(CMAKE_CXX_FLAGS_INIT "${_endless_mcu_common}")
set(CMAKE_ASM_FLAGS_INIT "${ENDLESS_MCU_CPU_FLAGS}")
# Per-configuration optimisation (-Os for Release and MinSizeRel) replaces CMake's GNU
# defaults outright; it has to be set after they are loaded, hence an override file.
set(CMAKE_USER_MAKE_RULES_OVERRIDE ${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-gcc-flags.cmake)
set(CMAKE_EXE_LINKER_FLAGS_INIT "${ENDLESS_MCU_CPU_FLAGS} -Wl,--gc-sections")

# Libraries and headers come from the cross toolchain only, programs from the host.
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
