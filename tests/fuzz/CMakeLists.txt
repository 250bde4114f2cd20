# A stand-alone clang tree for the libFuzzer target of the image parser: configured and run
# by scripts/fuzz (the main build uses gcc). It builds common/ (f64 only) with
# -fsanitize=fuzzer-no-link,address,undefined and links fuzz_image with -fsanitize=fuzzer.
cmake_minimum_required(VERSION 3.25)
project(endless_fuzz LANGUAGES C)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(ENDLESS_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
list(APPEND CMAKE_MODULE_PATH ${ENDLESS_ROOT}/cmake)
include(EndlessWarnings)
set(ENDLESS_MAX_CABLES 16 CACHE STRING "Maximum cable count of the core (7..32)")
set(ENDLESS_FORMATS "f64" CACHE STRING "Number formats of the core to build")
if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "tests/fuzz: configure with clang (scripts/fuzz does)")
endif()
# every object of this tree, the parser included, is instrumented
add_compile_options(-g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                    -fno-omit-frame-pointer)
add_subdirectory(${ENDLESS_ROOT}/common common)
add_executable(fuzz_image fuzz_image.c)
target_link_libraries(fuzz_image PRIVATE endless_image)
target_link_options(fuzz_image PRIVATE -fsanitize=fuzzer,address,undefined)
endless_target_flags(fuzz_image)
