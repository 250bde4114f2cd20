# A consumer project: find_package(endless) from an install prefix, link the three formats.
cmake_minimum_required(VERSION 3.25)
project(endless_consumer LANGUAGES C)
find_package(endless 0.1 REQUIRED)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE endless::core_f64 endless::core_f32 endless::core_q16)
