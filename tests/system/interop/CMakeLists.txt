# Independent peers (docs/hil.md, "Independent peers"): tshark's CANopen dissector decodes our
# frame logs; the Python canopen library (build/interop/venv, scripts/install-deps interop)
# is the master of winchsim and the drives of endless-fw. Label "interop".
if(TARGET endless-fw-framelog)
  add_test(NAME interop.tshark-framelog
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/framelog_tshark.sh $<TARGET_FILE:endless-fw-framelog>
                        ${CMAKE_CURRENT_BINARY_DIR}/framelog)
  set_tests_properties(interop.tshark-framelog PROPERTIES LABELS "interop" TIMEOUT 600)
endif()
