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
set(ENDLESS_INTEROP_SCENARIOS master-winchsim)
string(REPLACE ";" "," interop_list "${ENDLESS_INTEROP_SCENARIOS}")
add_test(NAME interop.run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --build-dir ${PROJECT_BINARY_DIR} --out ${interop_out}
                      --only ${interop_list})
set_tests_properties(interop.run PROPERTIES LABELS "interop" TIMEOUT 3000 FIXTURES_SETUP interop_results)
foreach(s IN LISTS ENDLESS_INTEROP_SCENARIOS)
  add_test(NAME interop.${s} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --result ${interop_out} ${s})
  set_tests_properties(interop.${s} PROPERTIES LABELS "interop" TIMEOUT 30 FIXTURES_REQUIRED interop_results)
endforeach()
