# 64-bit Arm Linux boards (Debian arm64): Debian's gcc-aarch64-linux-gnu cross compiler
# (scripts/install-deps cross). Builds endless-fw, the portable core and their tests; the
# host tools are not cross-built by preset arm64 (ENDLESS_BUILD_HOST=OFF), but do build with
# ENDLESS_BUILD_HOST=ON for the emulated arm64 board's HIL run (scripts/hil-arm64): Eigen and
# nlohmann-json are header-only, found through the host's CMake packages (package mode BOTH)
# and Debian's cross g++, which searches /usr/include after its own headers.
#   cmake --preset arm64            (or: cmake -S . -B build/arm64 -G Ninja \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake -DENDLESS_BUILD_HOST=OFF)
#
# The C library comes with the cross compiler (/usr/aarch64-linux-gnu). LCM and CMocka for
# arm64 come from ENDLESS_ARM64_SYSROOT (default <build>/arm64-sysroot), a tree of
# Debian's arm64 .debs unpacked by scripts/arm64-sysroot, which this file runs when the
# tree is missing: Debian's liblcm-dev:arm64 cannot be installed next to the host's LCM.
# The test programs run on this machine through qemu-aarch64-static
# (CMAKE_CROSSCOMPILING_EMULATOR), so `ctest` runs the cross-built tests.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

if(NOT ENDLESS_ARM64_SYSROOT)
  set(ENDLESS_ARM64_SYSROOT "${CMAKE_BINARY_DIR}/arm64-sysroot" CACHE PATH
      "arm64 LCM and CMocka unpacked by scripts/arm64-sysroot")
endif()
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES ENDLESS_ARM64_SYSROOT)
if(NOT EXISTS "${ENDLESS_ARM64_SYSROOT}/pkgconfig/lcm.pc")
  execute_process(COMMAND bash "${CMAKE_CURRENT_LIST_DIR}/../../scripts/arm64-sysroot"
                          "${ENDLESS_ARM64_SYSROOT}" RESULT_VARIABLE _endless_sysroot_rc)
  if(NOT _endless_sysroot_rc EQUAL 0)
    message(FATAL_ERROR "scripts/arm64-sysroot ${ENDLESS_ARM64_SYSROOT} failed")
  endif()
endif()

# pkg-config sees only the arm64 .pc files of the sysroot, never the host's
set(ENV{PKG_CONFIG_LIBDIR} "${ENDLESS_ARM64_SYSROOT}/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

# Libraries and headers from the cross toolchain and the sysroot only, programs (lcm-gen)
# from the host.
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu "${ENDLESS_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
# arch-independent CMake packages (Eigen3, header-only) from the host too; arch-specific
# ones only from lib/aarch64-linux-gnu (CMAKE_LIBRARY_ARCHITECTURE)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# Run the cross-built programs (tests) in user-mode QEMU: the loader and libc from the cross
# toolchain, the unpacked libraries through LD_LIBRARY_PATH (read by the arm64 loader).
find_program(ENDLESS_QEMU_AARCH64 qemu-aarch64-static)
if(ENDLESS_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${ENDLESS_QEMU_AARCH64} -L /usr/aarch64-linux-gnu
      -E "LD_LIBRARY_PATH=${ENDLESS_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu:${ENDLESS_ARM64_SYSROOT}/lib/aarch64-linux-gnu")
endif()
