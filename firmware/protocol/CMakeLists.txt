# The protocol library (endless::canopen): the one CANopen / CiA 402 frame codec, the
# firmware's state and event enums with their names and texts, and the reference CiA 402
# drive. Linked by the firmware, the drive simulator and the host tools; it depends only on
# endless_base (status codes), never on the firmware core. Portable C11, no heap, no OS calls.
add_library(endless_canopen STATIC src/canopen.c src/events.c src/drive.c)
add_library(endless::canopen ALIAS endless_canopen)
target_include_directories(endless_canopen PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(endless_canopen PUBLIC endless_base)
# the drive's CSP model (exp, sqrt): libm by name when cross-compiling (see common/CMakeLists.txt)
if(CMAKE_CROSSCOMPILING)
  target_link_libraries(endless_canopen PUBLIC m)
else()
  find_library(ENDLESS_LIBM m)
  if(ENDLESS_LIBM)
    target_link_libraries(endless_canopen PUBLIC ${ENDLESS_LIBM})
  endif()
endif()
target_compile_options(endless_canopen PRIVATE -fno-math-errno)
endless_target_flags(endless_canopen)
