# Loaded through CMAKE_USER_MAKE_RULES_OVERRIDE by arm-none-eabi-gcc.cmake, after CMake's GNU
# compiler defaults (which would append -O3 to Release): size is what matters on these parts.
foreach(_lang C CXX)
  set(CMAKE_${_lang}_FLAGS_RELEASE_INIT "-Os -DNDEBUG")
  set(CMAKE_${_lang}_FLAGS_MINSIZEREL_INIT "-Os -DNDEBUG")
  set(CMAKE_${_lang}_FLAGS_RELWITHDEBINFO_INIT "-Os -g -DNDEBUG")
  set(CMAKE_${_lang}_FLAGS_DEBUG_INIT "-Og -g")
endforeach()
