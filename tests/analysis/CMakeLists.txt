# Tests of the host analysis library and the `endless` CLI (C++).
# endless_analysis_test(NAME [LABELS ...] [SPLIT PART=CASE,CASE... ...]): tests/analysis/NAME.cpp,
# test "analysis.NAME"; with SPLIT one test "analysis.NAME.PART" per part, each running the
# named cases (`NAME --only CASE,...`, check.hpp), so that CTest runs a long test's parts in
# parallel. The parts together must name every case the program runs.
function(endless_analysis_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SPLIT")
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE endless_host)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ENDLESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             ENDLESS_CLI="$<TARGET_FILE:endless>")
  add_dependencies(${name} endless)
  endless_target_flags(${name})
  if(NOT arg_SPLIT)
    add_test(NAME analysis.${name} COMMAND ${name})
    set_tests_properties(analysis.${name} PROPERTIES LABELS "analysis;${arg_UNPARSED_ARGUMENTS}" TIMEOUT 600)
  endif()
  foreach(part IN LISTS arg_SPLIT)
    string(REPLACE "=" ";" kv "${part}")
    list(GET kv 0 pname)
    list(GET kv 1 cases)
    add_test(NAME analysis.${name}.${pname} COMMAND ${name} --only ${cases})
    set_tests_properties(analysis.${name}.${pname} PROPERTIES LABELS "analysis;${arg_UNPARSED_ARGUMENTS}" TIMEOUT 600)
  endforeach()
endfunction()

# each helper's tests are listed in its own file, included here
file(GLOB ENDLESS_ANALYSIS_TEST_LISTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(list IN LISTS ENDLESS_ANALYSIS_TEST_LISTS)
  include(${list})
endforeach()
