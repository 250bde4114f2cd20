# The Linux port of the firmware: endless-fw (SocketCAN, clock_nanosleep loop, LCM publisher).
#
#   endless_fw_socketcan  the one SocketCAN adapter: raw CAN sockets and frame conversion, no
#                         dependency on the core (endless-fw, endless winchsim and
#                         tests/system/hil/test_socketcan link it)
#   endless_fw_port       everything of the port but main(): arguments, calibration file, transmit
#                         queue, SPSC ring, LCM publisher and telemetry copy (with ENDLESS_WITH_LCM)
#   endless-fw            the executable
find_package(Threads REQUIRED)

add_library(endless_fw_socketcan STATIC socketcan.c canframe.c)
add_library(endless::fw_socketcan ALIAS endless_fw_socketcan)
target_include_directories(endless_fw_socketcan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(endless_fw_socketcan PUBLIC endless_canopen endless_base)
endless_target_flags(endless_fw_socketcan)

add_library(endless_fw_port STATIC args.c calibfile.c txq.c spsc.c supervise.c)
add_library(endless::fw_port ALIAS endless_fw_port)
target_include_directories(endless_fw_port PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(endless_fw_port PUBLIC endless_fw_socketcan endless_fw_core Threads::Threads m)
if(ENDLESS_WITH_LCM)
  target_sources(endless_fw_port PRIVATE publisher.c telemetry.c)
  target_link_libraries(endless_fw_port PUBLIC endless_lcmtypes_c)
  target_compile_definitions(endless_fw_port PUBLIC ENDLESS_PORT_WITH_LCM=1)
else()
  target_compile_definitions(endless_fw_port PUBLIC ENDLESS_PORT_WITH_LCM=0)
endif()
endless_target_flags(endless_fw_port)

add_executable(endless-fw main.c)
target_link_libraries(endless-fw PRIVATE endless_fw_port endless_image)
endless_target_flags(endless-fw)
install(TARGETS endless-fw RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
