# firmware/: the protocol library, the portable core (CMocka on a mocked port), the ports
find_package(PkgConfig REQUIRED)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
add_subdirectory(core)     # firmware/core: the harness (a Z12 image in memory, reference drives) and one test per part
add_subdirectory(protocol) # firmware/protocol: codec, events, the reference CiA 402 drive
if(TARGET endless_fw_port)
  add_subdirectory(port/linux) # firmware/port/linux: unit tests, endless-fw CLI, SocketCAN on vcan
endif()
add_subdirectory(port/mcu/loopback) # firmware/port/mcu: the loop-back drives of the emulated Cortex-M4F run
