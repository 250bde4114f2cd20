# Cable-cable interference (regions, numeric check, maps, meshes) and `endless interference`.
# The timed full run is a command, not a test: test_interference --bench (docs/interference.md).
# Four parts that CTest runs in parallel (the maps and the agreement of the two methods are the
# long ones, minutes each in the sanitizer build).
endless_analysis_test(test_interference interference SPLIT
  "regions=segment_distance,arcs,crossing_pair,shared_anchors,parallel_pairs,exports,cli"
  "free=interference_free,threads_and_rules"
  "agreement-z12=agreement_z12"
  "agreement-cube8=agreement_cube8")
