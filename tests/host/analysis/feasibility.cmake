# Force distribution methods against an LP (GLPK, test-only dependency).
endless_analysis_test(test_feasibility SPLIT
  "random-z12=random_z12_10,random_z12_100" "random-cube8=random_cube8_10,random_cube8_100"
  "methods=*"
  "nearest-z12=nearest_z12" "nearest-cube8=nearest_cube8" "nearest-tilted8=nearest_tilted8"
  "nearest-grid=nearest_grid" "nearest-continuity=nearest_continuity"
  "certify=certify_bound,certify_soundness")
target_link_libraries(test_feasibility PRIVATE glpk)
# the sanitizer pass samples 20 000 + 20 000 poses of the certified cells (the Release pass the
# issue's 100 000 + 100 000; GLPK's LPs, not our instrumented code, are most of the time)
if(ENDLESS_SANITIZE)
  set_tests_properties(analysis.test_feasibility.certify PROPERTIES ENVIRONMENT ENDLESS_CERTIFY_POSES=20000
                       TIMEOUT 1500) # the force certificate's larger bound check: 119 s at -O0
endif()
