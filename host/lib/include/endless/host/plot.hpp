// Minimal SVG plotting (line plots, filled cell maps, 3-D mesh views) and PNG through
// rsvg-convert (Debian librsvg2-bin, installed by scripts/install-deps).
//
// The writers return a complete, standalone SVG document (white background, sans-serif
// text, sizes in px). Every text given by the caller is XML-escaped. Non-finite data never
// reaches the SVG: a NaN y value breaks a series' line, non-finite points are skipped.
// None of them throws; only write_svg_and_png does I/O. Host only.
#pragma once

#include <string>
#include <vector>

#include "endless/host/workspace.hpp"

namespace endless
{

struct Series {
    std::string label;
    std::vector<double> x, y; // same length (extra values of the longer one are ignored)
};

struct LinePlot {
    std::string title, xlabel, ylabel;
    std::vector<Series> series;
    double band_lo = 0, band_hi = 0; // shaded band (e.g. [f_min, f_max]) when band_lo < band_hi
    std::string band_label;          // legend text of the band ("" = "[lo, hi]")
    std::string subtitle;            // smaller line under the title ("" = none)
    double xmin = 0, xmax = 0;       // x range when xmin < xmax, else from the data
    double xstep = 0;                // x tick spacing when > 0, else automatic (1-2-5 steps)
    std::vector<double> marks;       // x positions to flag (e.g. infeasible angles)
    double mark_width = 0;           // each mark spans this in x (e.g. the sample spacing); 0: 2 px
    std::string marks_label;         // legend text of the marks ("" = "marked")
};

// One line per series, a colour each from a 12-colour qualitative palette (cycled beyond
// 12); series of at most 60 points also get a dot per point. Legend on the right.
std::string svg_line_plot(const LinePlot &plot, int width = 900, int height = 500);

// A 2-D map of cells (e.g. a cross-section of a grid workspace): each layer a colour.
struct CellLayer {
    std::string label, colour;            // colour as "#rrggbb" ("" = palette colour)
    std::vector<Eigen::Vector2d> centres; // cell centres in plot coordinates [m]
};
struct CellMap {
    std::string title, xlabel, ylabel;
    double cell = 0.05;                            // cell edge [m], > 0
    double xmin = 0, xmax = 1, ymin = 0, ymax = 1; // extent [m], drawn as a frame
    std::vector<CellLayer> layers;                 // drawn in order (later layers on top)
};
// Equal aspect (1 m is as long on both axes); legend lists each layer and its cell count.
std::string svg_cell_map(const CellMap &map, int width = 700, int height = 600);

// Shaded orthographic view of a mesh (azimuth from +x about +z, elevation above the xy
// plane, in degrees), with the frame box as a wireframe, its extents labelled, and an axis
// triad. Triangles facing away are culled (the winding is taken from the sign of the
// mesh's volume, so either winding works for a closed mesh); the rest are drawn far to
// near (painter's algorithm) with Lambert shading.
std::string svg_mesh_view(const Mesh &mesh, const Box &frame, const std::string &title,
                          double azimuth_deg = 35, double elevation_deg = 25, int width = 800,
                          int height = 700);

// Write SVG (atomically) and, next to it, the PNG rendered by rsvg-convert
// (path_without_extension + ".svg" / ".png"; the PNG through a temporary file renamed
// into place). Throws Error naming the path if a write fails, rsvg-convert cannot be run
// or exits non-zero (its first line of stderr is quoted).
void write_svg_and_png(const std::string &path_without_extension, const std::string &svg);

// The 12-colour palette of the plots ("#rrggbb"), index taken modulo 12.
const char *plot_colour(size_t index);

} // namespace endless
