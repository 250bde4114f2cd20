# Force distribution methods against an LP (GLPK, test-only dependency).
endless_analysis_test(test_feasibility)
target_link_libraries(test_feasibility PRIVATE glpk)
