# Host tools (C++17, Eigen): the endless_host library and the `endless` CLI.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

file(GLOB ENDLESS_HOST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/src/*.cpp)
add_library(endless_host STATIC ${ENDLESS_HOST_SOURCES})
add_library(endless::host ALIAS endless_host)
target_include_directories(endless_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
target_link_libraries(endless_host PUBLIC endless_core_f64 endless_image Eigen3::Eigen Threads::Threads
                                   PRIVATE nlohmann_json::nlohmann_json)
endless_target_flags(endless_host)
# The drive simulator (lib/src/winchsim.cpp, endless winchsim) speaks CAN through the
# frame codec of the protocol library (endless::canopen, configured before host/).
target_link_libraries(endless_host PUBLIC endless_canopen)
# ... and the one SocketCAN adapter of the firmware's Linux port (never the firmware core)
if(TARGET endless_fw_socketcan)
  target_link_libraries(endless_host PRIVATE endless_fw_socketcan)
  target_compile_definitions(endless_host PRIVATE ENDLESS_HOST_SOCKETCAN=1)
endif()

file(GLOB ENDLESS_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
add_executable(endless ${ENDLESS_CLI_SOURCES})
target_link_libraries(endless PRIVATE endless_host)
endless_target_flags(endless)
install(TARGETS endless RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# endless monitor / endless plot: the LCM telemetry monitor (host/lib/src/lcm/), only where the
# generated LCM types exist (ENDLESS_WITH_LCM); without it the CLI says so and exits 1.
if(TARGET endless_lcmtypes_cpp)
  add_library(endless_monitor STATIC lib/src/lcm/monitor.cpp lib/src/lcm/telemetry_fields.cpp
                                     lib/src/lcm/telemetry_plot.cpp)
  add_library(endless::monitor ALIAS endless_monitor)
  target_link_libraries(endless_monitor PUBLIC endless_host endless_lcmtypes_cpp)
  endless_target_flags(endless_monitor)
  target_link_libraries(endless PRIVATE endless_monitor)
  target_compile_definitions(endless PRIVATE ENDLESS_HAVE_MONITOR=1)
endif()
