# Tests of the host analysis library and the `endless` CLI (C++).
# endless_analysis_test(NAME [LABELS ...]): tests/analysis/NAME.cpp, test "analysis.NAME".
function(endless_analysis_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE endless_host)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ENDLESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             ENDLESS_CLI="$<TARGET_FILE:endless>")
  add_dependencies(${name} endless)
  endless_target_flags(${name})
  add_test(NAME analysis.${name} COMMAND ${name})
  set_tests_properties(analysis.${name} PROPERTIES LABELS "analysis;${ARGN}" TIMEOUT 600)
endfunction()

# each helper's tests are listed in its own file, included here
file(GLOB ENDLESS_ANALYSIS_TEST_LISTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(list IN LISTS ENDLESS_ANALYSIS_TEST_LISTS)
  include(${list})
endforeach()
