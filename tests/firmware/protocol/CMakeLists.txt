# CMocka tests of the protocol library (endless::canopen): the frame codec against CiA 301/402
# vectors, the event table and its formatter, the reference CiA 402 drive and its fault hooks.
foreach(name IN ITEMS test_canopen test_events test_drive)
  add_executable(fw_${name} ${name}.c)
  target_link_libraries(fw_${name} PRIVATE endless_canopen PkgConfig::CMOCKA m)
  endless_target_flags(fw_${name})
  add_test(NAME fw.${name} COMMAND fw_${name})
  set_tests_properties(fw.${name} PROPERTIES LABELS "unit;firmware" TIMEOUT 120)
endforeach()

# endless-fw-events: the event table of docs/telemetry.md from the protocol library's table;
# docs.event-table fails when the docs differ from it (the lines between the two markers)
add_executable(endless-fw-events events_table.c)
target_link_libraries(endless-fw-events PRIVATE endless_canopen)
endless_target_flags(endless-fw-events)
add_test(NAME docs.event-table
         COMMAND bash -c "set -e; doc=${PROJECT_SOURCE_DIR}/docs/telemetry.md; got=$(sed -n '/<!-- event-table begin -->/,/<!-- event-table end -->/p' \"$doc\" | sed '1d;$d'); want=$($<TARGET_FILE:endless-fw-events> --markdown); if [ \"$got\" != \"$want\" ]; then diff <(echo \"$want\") <(echo \"$got\") | head -20; echo 'docs.event-table: docs/telemetry.md differs from the table of firmware/protocol/src/events.c: replace the lines between the event-table markers with the output of endless-fw-events --markdown'; exit 1; fi; echo 'docs.event-table: docs/telemetry.md holds the table'")
set_tests_properties(docs.event-table PROPERTIES LABELS "unit;firmware;docs" TIMEOUT 60)

