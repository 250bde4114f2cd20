# Independent peers (docs/hil.md, "Independent peers"): tshark's CANopen dissector decodes our
# frame logs; the Python canopen library (build/interop/venv, scripts/install-deps interop)
# is the master of winchsim and the drives of endless-fw. Label "interop".
if(TARGET endless-fw-framelog)
  add_test(NAME interop.tshark-framelog
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/framelog_tshark.sh $<TARGET_FILE:endless-fw-framelog>
                        ${CMAKE_CURRENT_BINARY_DIR}/framelog)
  set_tests_properties(interop.tshark-framelog PROPERTIES LABELS "interop" TIMEOUT 600)
endif()

# the scenarios on vcan in the HIL VM (tests/system/interop/run, scripts/hil-vm --host-root):
# one VM boot for all of them (interop.run, the fixture), then one test per scenario
set(interop_out ${CMAKE_CURRENT_BINARY_DIR}/results)
# drives-identity, -readback and -master-killed need the start-up of issue 15
# (PDOs configured by SDO, 0x1018 compared, 0x1016 and the master's heartbeat)
set(ENDLESS_INTEROP_SCENARIOS master-winchsim drives-nominal drives-identity drives-readback drives-sdo-abort
                              drives-master-killed)
string(REPLACE ";" "," interop_list "${ENDLESS_INTEROP_SCENARIOS}")
add_test(NAME interop.run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --build-dir ${PROJECT_BINARY_DIR} --out ${interop_out}
                      --only ${interop_list})
set_tests_properties(interop.run PROPERTIES LABELS "interop" TIMEOUT 3000 FIXTURES_SETUP interop_results)
foreach(s IN LISTS ENDLESS_INTEROP_SCENARIOS)
  add_test(NAME interop.${s} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --result ${interop_out} ${s})
  set_tests_properties(interop.${s} PROPERTIES LABELS "interop" TIMEOUT 30 FIXTURES_REQUIRED interop_results)
endforeach()
# tshark decodes the frame log of drives-nominal (endless-fw against the Python drives, every
# frame of both sides on the three buses): the drives' heartbeats at the 50 ms of 0x1017, and
# the master's own (node 127) at the same 50 ms, half robots/z12.json's 100 ms heartbeat timeout
add_test(NAME interop.tshark-hil
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tshark_check.py ${interop_out}/drives-nominal/frames.log
                 --out ${interop_out}/drives-nominal/tshark --require-sdo 6060:00 --require-sdo 1017:00
                 --require-heartbeats --min-cycles 4000 --heartbeat-ms 127=50)
set_tests_properties(interop.tshark-hil PROPERTIES LABELS "interop" TIMEOUT 300 FIXTURES_REQUIRED interop_results)
