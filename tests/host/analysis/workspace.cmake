# Workspace analysis (hull, grid, meshes, reports) and `endless workspace`.
endless_analysis_test(test_workspace workspace)
