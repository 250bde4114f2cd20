cmake_minimum_required(VERSION 3.25)
project(endless VERSION 0.1.0 LANGUAGES C CXX)

option(ENDLESS_BUILD_TESTS "Build the test suite" ON)
option(ENDLESS_BUILD_HOST "Build the host tools (C++17, Eigen)" ON)
option(ENDLESS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ENDLESS_WITH_LCM "LCM types and telemetry of endless-fw (needs lcm-gen, pkg-config lcm)" ON)
option(ENDLESS_BUILD_PYTHON "The Python module endless._endless (python/, built by pip install . via pyproject.toml)" OFF)
set(ENDLESS_MAX_CABLES 16 CACHE STRING "Maximum cable count of the core (7..32)")

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(EndlessWarnings)

# Bare metal (Cortex-M, cmake/toolchains/cortex-*.cmake) builds the core only; a Linux cross
# build (cmake/toolchains/aarch64-linux-gnu.cmake) builds the firmware and its tests too.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set(ENDLESS_BARE_METAL ON)
else()
  set(ENDLESS_BARE_METAL OFF)
endif()

# install() without COMPONENT lands in the Debian package of its part (packaging/)
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME dev)
add_subdirectory(common)
if(ENDLESS_WITH_LCM AND NOT ENDLESS_BARE_METAL)
  add_subdirectory(common/lcmtypes) # endless::lcmtypes_c, endless::lcmtypes_cpp
endif()
if(TARGET endless_image)
  add_subdirectory(firmware) # endless::fw_core (portable), endless-fw (port/linux)
endif()
# host tools cross-build for Linux targets (the emulated arm64 board of tests/system/hil: winchsim,
# monitor); the arm64 preset keeps them off
if(ENDLESS_BUILD_HOST AND NOT ENDLESS_BARE_METAL)
  set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME host)
  add_subdirectory(host)
  set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME dev)
endif()
if(ENDLESS_BUILD_PYTHON AND NOT ENDLESS_BARE_METAL)
  add_subdirectory(python) # endless._endless (nanobind) and its stub, install component python
endif()
if(ENDLESS_BUILD_TESTS AND ENDLESS_BARE_METAL)
  # bare-metal link programs of the core (scripts/mcu-check)
  add_subdirectory(tests/firmware/port/mcu/link)
endif()
if(ENDLESS_BUILD_TESTS AND NOT ENDLESS_BARE_METAL)
  enable_testing()
  add_subdirectory(tests)
endif()

include(CMakePackageConfigHelpers)
install(EXPORT endlessTargets NAMESPACE endless:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/endless)
configure_package_config_file(cmake/endlessConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/endlessConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/endless)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/endlessConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/endlessConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/endlessConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/endless)

if(NOT ENDLESS_BARE_METAL)
  add_subdirectory(packaging) # CPack DEB: endless-fw (with its service), endless-tools, endless-dev
endif()
