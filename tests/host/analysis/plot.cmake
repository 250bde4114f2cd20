# Plots (host/lib/src/plot.cpp) and `endless forces`: SVG structure, PNG through
# rsvg-convert, the mesh view, and the paper's Fig. 3 through the CLI.
endless_analysis_test(test_plot plot)
