# Host tests (C++17): the f64 core against an independent Eigen double reference.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_executable(test_reference test_reference.cpp)
target_compile_features(test_reference PRIVATE cxx_std_17)
target_link_libraries(test_reference PRIVATE endless_test_support Eigen3::Eigen)
endless_target_flags(test_reference)
add_test(NAME host.reference COMMAND test_reference)
set_tests_properties(host.reference PROPERTIES LABELS "host")
