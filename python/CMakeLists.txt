# The Python module endless._endless (nanobind) over the analysis part of the host library,
# and its type stub. Built by `pip install .` (pyproject.toml, scikit-build-core), which turns
# ENDLESS_BUILD_PYTHON on and the CLI, tests, LCM and the float/q16 cores off.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT
                RESULT_VARIABLE nanobind_found)
if(NOT nanobind_found EQUAL 0)
  message(FATAL_ERROR "ENDLESS_BUILD_PYTHON: nanobind is not importable by ${Python_EXECUTABLE} "
                      "(pip install . fetches it; by hand: scripts/install-deps python)")
endif()
find_package(nanobind CONFIG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

# The analysis sources of host/lib: everything but the drive simulator (needs the firmware),
# the SVG/PNG plots and the LCM log reader, which the module does not expose.
file(GLOB ENDLESS_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/host/lib/src/*.cpp)
list(FILTER ENDLESS_ANALYSIS_SOURCES EXCLUDE REGEX "/(winchsim|plot|lcmlog)\\.cpp$")
add_library(endless_analysis STATIC ${ENDLESS_ANALYSIS_SOURCES})
target_include_directories(endless_analysis PUBLIC ${PROJECT_SOURCE_DIR}/host/lib/include)
target_link_libraries(endless_analysis PUBLIC endless_core_f64 endless_image Eigen3::Eigen
                                              Threads::Threads
                                       PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(endless_analysis PROPERTIES POSITION_INDEPENDENT_CODE ON)
endless_target_flags(endless_analysis)

nanobind_add_module(_endless NB_STATIC src/module.cpp src/robot.cpp src/pose.cpp
                    src/workspace.cpp src/interference.cpp src/design.cpp)
target_link_libraries(_endless PRIVATE endless_analysis)
set_target_properties(endless_core_f64 endless_base endless_image PROPERTIES
                      POSITION_INDEPENDENT_CODE ON)

nanobind_add_stub(_endless_stub MODULE _endless OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/_endless.pyi
                  PYTHON_PATH $<TARGET_FILE_DIR:_endless> DEPENDS _endless MARKER_FILE py.typed)
install(TARGETS _endless LIBRARY DESTINATION endless COMPONENT python)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_endless.pyi ${CMAKE_CURRENT_BINARY_DIR}/py.typed
        DESTINATION endless COMPONENT python)
