# Cable-cable interference (regions, numeric check, maps, meshes) and `endless interference`.
# The timed full run is a command, not a test: test_interference --bench (docs/interference.md).
endless_analysis_test(test_interference interference)
