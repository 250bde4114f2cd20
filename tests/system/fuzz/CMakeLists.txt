# A stand-alone clang tree for the libFuzzer targets: the image parser (fuzz_image), the
# trajectory CSV parser (fuzz_traj) and the robot JSON loader (fuzz_robot); configured and run
# by scripts/fuzz (the main build uses gcc). It builds common/ (f64 only) with
# -fsanitize=fuzzer-no-link,address,undefined and links each target with -fsanitize=fuzzer.
cmake_minimum_required(VERSION 3.25)
project(endless_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(ENDLESS_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../../..)
list(APPEND CMAKE_MODULE_PATH ${ENDLESS_ROOT}/cmake)
include(EndlessWarnings)
set(ENDLESS_MAX_CABLES 16 CACHE STRING "Maximum cable count of the core (7..32)")
set(ENDLESS_FORMATS "f64" CACHE STRING "Number formats of the core to build")
if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "tests/system/fuzz: configure with clang (scripts/fuzz does)")
endif()
# every object of this tree, the parser included, is instrumented
add_compile_options(-g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                    -fno-omit-frame-pointer)
add_subdirectory(${ENDLESS_ROOT}/common common)
add_executable(fuzz_image fuzz_image.c)
target_link_libraries(fuzz_image PRIVATE endless_image)
target_link_options(fuzz_image PRIVATE -fsanitize=fuzzer,address,undefined)
endless_target_flags(fuzz_image)

add_executable(fuzz_traj fuzz_traj.c ${ENDLESS_ROOT}/firmware/core/src/traj.c)
target_include_directories(fuzz_traj PRIVATE ${ENDLESS_ROOT}/firmware/core/include)
target_link_libraries(fuzz_traj PRIVATE endless_base)
target_link_options(fuzz_traj PRIVATE -fsanitize=fuzzer,address,undefined)
endless_target_flags(fuzz_traj)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
set(ENDLESS_HOST_SRC ${ENDLESS_ROOT}/host/lib/src)
add_executable(fuzz_robot fuzz_robot.cpp ${ENDLESS_HOST_SRC}/robot.cpp
                          ${ENDLESS_HOST_SRC}/robot_json.cpp ${ENDLESS_HOST_SRC}/outfile.cpp)
target_include_directories(fuzz_robot PRIVATE ${ENDLESS_ROOT}/host/lib/include)
target_link_libraries(fuzz_robot PRIVATE endless_core_f64 Eigen3::Eigen nlohmann_json::nlohmann_json)
target_link_options(fuzz_robot PRIVATE -fsanitize=fuzzer,address,undefined)
