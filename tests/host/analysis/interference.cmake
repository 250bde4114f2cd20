# Cable-cable interference (regions, numeric check, maps, meshes) and `endless interference`.
# The timed full run is a command, not a test: test_interference --bench (docs/interference.md).
# Parts that CTest runs in parallel (the maps and the agreement of the two methods are the
# long ones, minutes each in the sanitizer build); "regions" runs every other case.
endless_analysis_test(test_interference interference SPLIT
  "regions=*"
  "free-z12-hp02=free_z12_hp02"
  "free-z9=free_z9"
  "free-z12-hp03=free_z12_hp03"
  "threads=threads_and_rules"
  "agreement-z12=agreement_z12"
  "agreement-cube8=agreement_cube8")
