find_package(PkgConfig REQUIRED)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

# A unit test per module, compiled once per number format from one source.
function(endless_unit_test name)
  foreach(fmt IN ITEMS f64 f32 q16)
    string(TOUPPER ${fmt} FMT)
    add_executable(${name}_${fmt} ${name}.c)
    target_compile_definitions(${name}_${fmt} PRIVATE ENDLESS_FMT_${FMT})
    target_include_directories(${name}_${fmt} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name}_${fmt} PRIVATE endless_test_support PkgConfig::CMOCKA m)
    endless_target_flags(${name}_${fmt})
    add_test(NAME unit.${name}.${fmt} COMMAND ${name}_${fmt})
    set_tests_properties(unit.${name}.${fmt} PROPERTIES LABELS "unit;${fmt}")
  endforeach()
endfunction()

endless_unit_test(test_linalg)
endless_unit_test(test_model)
endless_unit_test(test_kinematics)
endless_unit_test(test_pulley)
endless_unit_test(test_forces)

# Debian 12's aarch64-linux-gnu-gcc 12.2 crashes (internal compiler error in
# vect_transform_reduction) vectorising run_case of test_formats.c at -O3: cross builds for
# arm64 compile that file without the loop vectoriser.
if(CMAKE_C_COMPILER_ID STREQUAL "GNU" AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64"
   AND CMAKE_C_COMPILER_VERSION VERSION_LESS 13)
  set_source_files_properties(test_formats.c PROPERTIES COMPILE_OPTIONS -fno-tree-loop-vectorize)
endif()

# Tests that are about one format or compare the formats with each other.
foreach(name IN ITEMS test_q16 test_formats)
  add_executable(${name} ${name}.c)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE endless_test_support PkgConfig::CMOCKA m)
  endless_target_flags(${name})
  add_test(NAME unit.${name} COMMAND ${name})
  set_tests_properties(unit.${name} PROPERTIES LABELS "unit")
endforeach()

# The robot image parser (double-based, one build): the golden image is a C array written by
# `endless pack --c-array` (tests/data/image/regen.sh).
if(TARGET endless_image)
  add_executable(test_image test_image.c ${PROJECT_SOURCE_DIR}/tests/data/image/z12-small.c)
  target_link_libraries(test_image PRIVATE endless_image PkgConfig::CMOCKA m)
  endless_target_flags(test_image)
  target_compile_definitions(test_image PRIVATE
    ENDLESS_IMAGE_GOLDEN_DIR="${PROJECT_SOURCE_DIR}/tests/data/image/golden")
  add_test(NAME unit.test_image COMMAND test_image)
  set_tests_properties(unit.test_image PROPERTIES LABELS "unit")
endif()

# The f64 core against an independent Eigen double reference (C++17).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_executable(test_reference test_reference.cpp)
target_compile_features(test_reference PRIVATE cxx_std_17)
target_link_libraries(test_reference PRIVATE endless_test_support Eigen3::Eigen)
endless_target_flags(test_reference)
add_test(NAME host.reference COMMAND test_reference)
set_tests_properties(host.reference PROPERTIES LABELS "host")
