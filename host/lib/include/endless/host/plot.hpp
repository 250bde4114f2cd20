// Minimal SVG plotting (line plots, filled cell maps, 3-D mesh views) and PNG through
// rsvg-convert (Debian librsvg2-bin, installed by scripts/install-deps).
#pragma once

#include <string>
#include <vector>

#include "endless/host/workspace.hpp"

namespace endless {

struct Series {
    std::string label;
    std::vector<double> x, y;
};

struct LinePlot {
    std::string title, xlabel, ylabel;
    std::vector<Series> series;
    double band_lo = 0, band_hi = 0; // shaded band (e.g. [f_min, f_max]) when band_lo < band_hi
};

std::string svg_line_plot(const LinePlot &plot, int width = 900, int height = 500);

// A 2-D map of cells (e.g. a cross-section of a grid workspace): each layer a colour.
struct CellLayer {
    std::string label, colour;            // colour as "#rrggbb"
    std::vector<Eigen::Vector2d> centres; // cell centres in plot coordinates [m]
};
struct CellMap {
    std::string title, xlabel, ylabel;
    double cell = 0.05;
    double xmin = 0, xmax = 1, ymin = 0, ymax = 1;
    std::vector<CellLayer> layers;
};
std::string svg_cell_map(const CellMap &map, int width = 700, int height = 600);

// Shaded orthographic view of a mesh (azimuth, elevation in degrees), with the frame box.
std::string svg_mesh_view(const Mesh &mesh, const Box &frame, const std::string &title,
                          double azimuth_deg = 35, double elevation_deg = 25, int width = 800,
                          int height = 700);

// Write SVG (atomically) and, next to it, the PNG rendered by rsvg-convert
// (path_without_extension + ".svg" / ".png"). Throws Error if rsvg-convert fails.
void write_svg_and_png(const std::string &path_without_extension, const std::string &svg);

} // namespace endless
