// SVG writers (no library: the documents are small and fully specified here) and PNG
// rendering through rsvg-convert.
#include "endless/host/plot.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <limits>
#include <spawn.h>
#include <sstream>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "endless/host/error.hpp"
#include "endless/host/output.hpp"

extern char **environ;

namespace endless
{

namespace
{

// ColorBrewer "Paired" (12 classes, qualitative), with class 11's pale yellow (#ffff99),
// invisible as a line on white, replaced by a darker gold.
constexpr std::array<const char *, 12> k_palette = {"#1f78b4", "#e31a1c", "#33a02c", "#ff7f00",
                                                    "#6a3d9a", "#b15928", "#a6cee3", "#fb9a99",
                                                    "#b2df8a", "#fdbf6f", "#cab2d6", "#d4b82a"};

const char *k_font = "DejaVu Sans, Helvetica, Arial, sans-serif";
const char *k_ink = "#222222";
const char *k_muted = "#555555";
const char *k_grid = "#dddddd";

std::string esc(const std::string &s)
{
    std::string out;
    out.reserve(s.size());
    for (char c : s) {
        switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        case '\'': out += "&apos;"; break;
        default:
            // control characters are not allowed in XML 1.0
            if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') {
                out += ' ';
            } else {
                out += c;
            }
        }
    }
    return out;
}

// pixel coordinate: two decimals are far below what a renderer resolves
std::string px(double v)
{
    if (!std::isfinite(v)) {
        v = 0;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    std::string s = buf;
    while (!s.empty() && s.back() == '0') {
        s.pop_back();
    }
    if (!s.empty() && s.back() == '.') {
        s.pop_back();
    }
    if (s == "-0") {
        s = "0";
    }
    return s;
}

// Rough advance width of sans-serif text (DejaVu Sans averages ~0.58 em): only used to size
// the legend, so an overestimate is harmless.
double text_width(const std::string &s, double size)
{
    return 0.6 * size * static_cast<double>(s.size());
}

void text(std::ostringstream &o, double x, double y, const std::string &s, double size,
          const char *anchor = "start", const char *colour = k_ink, const char *extra = "")
{
    o << "<text x=\"" << px(x) << "\" y=\"" << px(y) << "\" font-size=\"" << px(size)
      << "\" text-anchor=\"" << anchor << "\" fill=\"" << colour << "\"" << extra << ">" << esc(s)
      << "</text>\n";
}

void begin_svg(std::ostringstream &o, int width, int height, const std::string &title)
{
    o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << width << " " << height << "\" font-family=\"" << k_font << "\">\n"
      << "<title>" << esc(title) << "</title>\n"
      << "<rect x=\"0\" y=\"0\" width=\"" << width << "\" height=\"" << height
      << "\" fill=\"#ffffff\"/>\n";
}

void titles(std::ostringstream &o, int width, const std::string &title, const std::string &subtitle)
{
    if (!title.empty()) {
        text(o, width / 2.0, 30, title, 18, "middle", k_ink, " font-weight=\"bold\"");
    }
    if (!subtitle.empty()) {
        text(o, width / 2.0, 50, subtitle, 13, "middle", k_muted);
    }
}

// Ticks at multiples of a 1-2-5 step (Heckbert's "nice numbers"), covering [lo, hi].
struct Ticks {
    double lo = 0, hi = 1, step = 0.2;
    int decimals = 1;
    std::vector<double> values; // inside [lo, hi]
};

double nice_step(double range, int target)
{
    const double raw = range / std::max(1, target);
    const double e = std::pow(10.0, std::floor(std::log10(raw)));
    const double f = raw / e;
    const double nice = f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10;
    return nice * e;
}

int decimals_for(double step)
{
    int d = 0;
    while (d < 10 && std::fabs(step * std::pow(10.0, d) - std::round(step * std::pow(10.0, d))) >
                         1e-6 * step * std::pow(10.0, d)) {
        d++;
    }
    return d;
}

// expand: round lo/hi outwards to ticks; else keep [lo, hi] and place ticks inside
Ticks make_ticks(double lo, double hi, int target, bool expand, double step = 0)
{
    Ticks t;
    if (!(std::isfinite(lo) && std::isfinite(hi))) {
        lo = 0;
        hi = 1;
    }
    if (hi - lo < 1e-12 * std::max(1.0, std::fabs(lo))) {
        const double pad = lo == 0 ? 1 : 0.1 * std::fabs(lo);
        lo -= pad;
        hi += pad;
    }
    t.step = step > 0 ? step : nice_step(hi - lo, target);
    if ((hi - lo) / t.step > 200) {
        t.step = nice_step(hi - lo, target); // a tiny fixed step would flood the axis
    }
    t.lo = expand ? std::floor(lo / t.step + 1e-9) * t.step : lo;
    t.hi = expand ? std::ceil(hi / t.step - 1e-9) * t.step : hi;
    t.decimals = decimals_for(t.step);
    const double eps = 1e-9 * t.step;
    for (double k = std::ceil((t.lo - eps) / t.step); k * t.step <= t.hi + eps; k += 1) {
        t.values.push_back(k * t.step);
    }
    return t;
}

std::string tick_label(double v, int decimals)
{
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    std::string s = buf;
    if (s.find_first_not_of("-0.") == std::string::npos) {
        s = s.substr(s[0] == '-' ? 1 : 0); // "-0.0" -> "0.0"
    }
    // a real minus sign reads better than a hyphen
    if (!s.empty() && s[0] == '-') {
        s = "\xE2\x88\x92" + s.substr(1);
    }
    return s;
}

// The plot area of a 2-D chart and the maps from data to pixels.
struct Frame {
    double left, top, width, height; // px
    Ticks x, y;
    double sx(double v) const { return left + (v - x.lo) / (x.hi - x.lo) * width; }
    double sy(double v) const { return top + height - (v - y.lo) / (y.hi - y.lo) * height; }
};

void axes(std::ostringstream &o, const Frame &f, const std::string &xlabel,
          const std::string &ylabel, bool grid)
{
    o << "<g stroke=\"" << k_grid << "\" stroke-width=\"1\">\n";
    if (grid) {
        for (double v : f.x.values) {
            o << "<line x1=\"" << px(f.sx(v)) << "\" y1=\"" << px(f.top) << "\" x2=\""
              << px(f.sx(v)) << "\" y2=\"" << px(f.top + f.height) << "\"/>\n";
        }
        for (double v : f.y.values) {
            o << "<line x1=\"" << px(f.left) << "\" y1=\"" << px(f.sy(v)) << "\" x2=\""
              << px(f.left + f.width) << "\" y2=\"" << px(f.sy(v)) << "\"/>\n";
        }
    }
    o << "</g>\n";
    // ticks and labels
    o << "<g stroke=\"" << k_ink << "\" stroke-width=\"1\">\n";
    for (double v : f.x.values) {
        o << "<line x1=\"" << px(f.sx(v)) << "\" y1=\"" << px(f.top + f.height) << "\" x2=\""
          << px(f.sx(v)) << "\" y2=\"" << px(f.top + f.height + 5) << "\"/>\n";
    }
    for (double v : f.y.values) {
        o << "<line x1=\"" << px(f.left - 5) << "\" y1=\"" << px(f.sy(v)) << "\" x2=\""
          << px(f.left) << "\" y2=\"" << px(f.sy(v)) << "\"/>\n";
    }
    o << "</g>\n";
    for (double v : f.x.values) {
        text(o, f.sx(v), f.top + f.height + 20, tick_label(v, f.x.decimals), 12, "middle");
    }
    double widest = 0;
    for (double v : f.y.values) {
        const std::string s = tick_label(v, f.y.decimals);
        widest = std::max(widest, text_width(s, 12));
        text(o, f.left - 9, f.sy(v) + 4, s, 12, "end");
    }
    o << "<rect x=\"" << px(f.left) << "\" y=\"" << px(f.top) << "\" width=\"" << px(f.width)
      << "\" height=\"" << px(f.height) << "\" fill=\"none\" stroke=\"" << k_ink
      << "\" stroke-width=\"1\"/>\n";
    if (!xlabel.empty()) {
        text(o, f.left + f.width / 2, f.top + f.height + 44, xlabel, 14, "middle");
    }
    if (!ylabel.empty()) {
        const double x = f.left - 18 - std::max(18.0, widest);
        const double y = f.top + f.height / 2;
        o << "<text x=\"" << px(x) << "\" y=\"" << px(y) << "\" font-size=\"14\" "
          << "text-anchor=\"middle\" fill=\"" << k_ink << "\" transform=\"rotate(-90 " << px(x)
          << " " << px(y) << ")\">" << esc(ylabel) << "</text>\n";
    }
}

std::string format_number(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

// A legend column: entries drawn by `swatch(o, x, y)` next to their text.
struct LegendEntry {
    std::string label;
    std::string kind; // "line", "band", "mark", "cell"
    std::string colour;
};

double legend_width(const std::vector<LegendEntry> &entries)
{
    double w = 0;
    for (const auto &e : entries) {
        w = std::max(w, text_width(e.label, 12));
    }
    return entries.empty() ? 0 : w + 48;
}

void swatch(std::ostringstream &o, double sx, double cy, const LegendEntry &e)
{
    if (e.kind == "line") {
        o << "<line x1=\"" << px(sx) << "\" y1=\"" << px(cy) << "\" x2=\"" << px(sx + 22)
          << "\" y2=\"" << px(cy) << "\" stroke=\"" << e.colour << "\" stroke-width=\"2.5\"/>\n";
    } else if (e.kind == "band") {
        o << "<rect x=\"" << px(sx) << "\" y=\"" << px(cy - 6)
          << "\" width=\"22\" height=\"12\" fill=\"" << e.colour
          << "\" stroke=\"#4f9a63\" stroke-dasharray=\"3 2\"/>\n";
    } else if (e.kind == "mark") {
        o << "<rect x=\"" << px(sx + 8) << "\" y=\"" << px(cy - 7)
          << "\" width=\"6\" height=\"14\" fill=\"" << e.colour << "\" fill-opacity=\"0.35\"/>\n"
          << "<path d=\"M" << px(sx + 11) << " " << px(cy + 1) << " l-5 7 h10 z\" fill=\""
          << e.colour << "\"/>\n";
    } else {
        o << "<rect x=\"" << px(sx + 4) << "\" y=\"" << px(cy - 7)
          << "\" width=\"14\" height=\"14\" fill=\"" << esc(e.colour)
          << "\" stroke=\"#666666\" stroke-width=\"0.5\"/>\n";
    }
}

// a boxed column of entries with its top left corner at (x, y)
void legend(std::ostringstream &o, double x, double y, double max_height,
            const std::vector<LegendEntry> &entries)
{
    if (entries.empty()) {
        return;
    }
    const double row =
        std::min(20.0, std::max(12.0, (max_height - 16) / static_cast<double>(entries.size())));
    const double w = legend_width(entries);
    const double h = row * static_cast<double>(entries.size()) + 12;
    o << "<g>\n<rect x=\"" << px(x) << "\" y=\"" << px(y) << "\" width=\"" << px(w)
      << "\" height=\"" << px(h) << "\" rx=\"3\" fill=\"#ffffff\" stroke=\"#bbbbbb\"/>\n";
    double cy = y + 6 + row / 2;
    for (const auto &e : entries) {
        swatch(o, x + 10, cy, e);
        text(o, x + 40, cy + 4, e.label, 12);
        cy += row;
    }
    o << "</g>\n";
}

double legend_row_width(const std::vector<LegendEntry> &entries)
{
    double w = 0;
    for (const auto &e : entries) {
        w += 30 + text_width(e.label, 12) + 24;
    }
    return w;
}

// one line of entries centred on cx, its middle at y
void legend_row(std::ostringstream &o, double cx, double y, const std::vector<LegendEntry> &entries)
{
    double x = cx - legend_row_width(entries) / 2 + 12;
    for (const auto &e : entries) {
        swatch(o, x, y, e);
        text(o, x + 30, y + 4, e.label, 12);
        x += 30 + text_width(e.label, 12) + 24;
    }
}

} // namespace

const char *plot_colour(size_t index)
{
    return k_palette[index % k_palette.size()];
}

std::string svg_line_plot(const LinePlot &plot, int width, int height)
{
    width = std::max(width, 200);
    height = std::max(height, 150);
    // data range
    double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
    for (const auto &s : plot.series) {
        const size_t n = std::min(s.x.size(), s.y.size());
        for (size_t i = 0; i < n; i++) {
            if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
                x0 = std::min(x0, s.x[i]);
                x1 = std::max(x1, s.x[i]);
                y0 = std::min(y0, s.y[i]);
                y1 = std::max(y1, s.y[i]);
            }
        }
    }
    for (double m : plot.marks) {
        if (std::isfinite(m)) {
            x0 = std::min(x0, m);
            x1 = std::max(x1, m);
        }
    }
    const bool band =
        std::isfinite(plot.band_lo) && std::isfinite(plot.band_hi) && plot.band_lo < plot.band_hi;
    if (band) {
        y0 = std::min(y0, plot.band_lo);
        y1 = std::max(y1, plot.band_hi);
    }
    if (plot.xmin < plot.xmax && std::isfinite(plot.xmin) && std::isfinite(plot.xmax)) {
        x0 = plot.xmin;
        x1 = plot.xmax;
    }
    if (!(x0 <= x1)) {
        x0 = 0;
        x1 = 1;
    }
    if (!(y0 <= y1)) {
        y0 = 0;
        y1 = 1;
    }
    // a little headroom so that lines on the band's edges are not drawn on the frame
    const double ypad = 0.04 * std::max(y1 - y0, 1e-9);

    std::vector<LegendEntry> entries;
    for (size_t k = 0; k < plot.series.size(); k++) {
        entries.push_back({plot.series[k].label, "line", plot_colour(k)});
    }
    if (band) {
        entries.push_back({plot.band_label.empty() ? "[" + format_number(plot.band_lo) + ", " +
                                                         format_number(plot.band_hi) + "]"
                                                   : plot.band_label,
                           "band", "#e3f2e6"});
    }
    if (!plot.marks.empty()) {
        entries.push_back(
            {plot.marks_label.empty() ? "marked" : plot.marks_label, "mark", "#d62728"});
    }

    Frame f;
    f.top = plot.subtitle.empty() ? 48 : 66;
    f.left = 78;
    const double lw = legend_width(entries);
    f.width = width - f.left - (lw > 0 ? lw + 34 : 28);
    f.height = height - f.top - 62;
    f.x = make_ticks(x0, x1, std::max(2, static_cast<int>(f.width / 90)), false, plot.xstep);
    f.y = make_ticks(y0 - ypad, y1 + ypad, std::max(2, static_cast<int>(f.height / 55)), true);

    std::ostringstream o;
    begin_svg(o, width, height, plot.title);
    titles(o, width, plot.title, plot.subtitle);
    o << "<defs><clipPath id=\"plot-area\"><rect x=\"" << px(f.left) << "\" y=\"" << px(f.top)
      << "\" width=\"" << px(f.width) << "\" height=\"" << px(f.height)
      << "\"/></clipPath></defs>\n";
    if (band) {
        const double ya = f.sy(plot.band_hi), yb = f.sy(plot.band_lo);
        o << "<rect x=\"" << px(f.left) << "\" y=\"" << px(ya) << "\" width=\"" << px(f.width)
          << "\" height=\"" << px(yb - ya) << "\" fill=\"#e3f2e6\"/>\n";
    }
    axes(o, f, plot.xlabel, plot.ylabel, true);
    o << "<g clip-path=\"url(#plot-area)\">\n";
    if (band) {
        for (double v : {plot.band_lo, plot.band_hi}) {
            o << "<line x1=\"" << px(f.left) << "\" y1=\"" << px(f.sy(v)) << "\" x2=\""
              << px(f.left + f.width) << "\" y2=\"" << px(f.sy(v))
              << "\" stroke=\"#4f9a63\" stroke-width=\"1.2\" stroke-dasharray=\"6 4\"/>\n";
        }
    }
    // marks: each [m - w/2, m + w/2], overlapping ones merged so that a run of marks is
    // one evenly tinted span; at least 2 px wide
    std::vector<std::pair<double, double>> spans; // px
    {
        std::vector<double> ms;
        for (double m : plot.marks) {
            if (std::isfinite(m)) {
                ms.push_back(m);
            }
        }
        std::sort(ms.begin(), ms.end());
        const double half = std::isfinite(plot.mark_width) && plot.mark_width > 0
                                ? std::max(1.0, plot.mark_width / 2 / (f.x.hi - f.x.lo) * f.width)
                                : 1.0;
        for (double m : ms) {
            const double a = f.sx(m) - half, b = f.sx(m) + half;
            if (!spans.empty() && a <= spans.back().second + 0.01) {
                spans.back().second = std::max(spans.back().second, b);
            } else {
                spans.emplace_back(a, b);
            }
        }
    }
    for (const auto &sp : spans) {
        o << "<rect x=\"" << px(sp.first) << "\" y=\"" << px(f.top) << "\" width=\""
          << px(sp.second - sp.first) << "\" height=\"" << px(f.height)
          << "\" fill=\"#d62728\" fill-opacity=\"0.16\"/>\n";
    }
    for (size_t k = 0; k < plot.series.size(); k++) {
        const Series &s = plot.series[k];
        const size_t n = std::min(s.x.size(), s.y.size());
        const char *c = plot_colour(k);
        o << "<g stroke=\"" << c << "\">\n";
        std::string pts;
        size_t count = 0, finite = 0;
        auto flush = [&]() {
            if (count > 0) {
                o << "<polyline fill=\"none\" stroke-width=\"1.8\" stroke-linejoin=\"round\" "
                  << "stroke-linecap=\"round\" points=\"" << pts << "\"/>\n";
            }
            pts.clear();
            count = 0;
        };
        auto add = [&](size_t i) {
            if (count > 0) {
                pts += ' ';
            }
            pts += px(f.sx(s.x[i])) + "," + px(f.sy(s.y[i]));
            count++;
        };
        // More points than pixel columns: each column keeps its lowest and highest point (in
        // order), which draws the same line; the SVG stays a few hundred kB whatever n is (a
        // 100000-orientation run made a 16 MB file rsvg-convert could not read).
        const bool thin = n > 4 * static_cast<size_t>(f.width);
        long column = -1;
        size_t lo_i = 0, hi_i = 0;
        auto close_column = [&]() {
            if (column >= 0) {
                add(std::min(lo_i, hi_i));
                if (hi_i != lo_i) {
                    add(std::max(lo_i, hi_i));
                }
            }
            column = -1;
        };
        for (size_t i = 0; i < n; i++) {
            if (!(std::isfinite(s.x[i]) && std::isfinite(s.y[i]))) {
                close_column();
                flush();
                continue;
            }
            finite++;
            if (!thin) {
                add(i);
                continue;
            }
            const long col = static_cast<long>(std::floor(f.sx(s.x[i])));
            if (col != column) {
                close_column();
                column = col;
                lo_i = hi_i = i;
            } else if (s.y[i] < s.y[lo_i]) {
                lo_i = i;
            } else if (s.y[i] > s.y[hi_i]) {
                hi_i = i;
            }
        }
        close_column();
        flush();
        if (finite <= 60) {
            o << "</g>\n<g fill=\"" << c << "\" stroke=\"#ffffff\" stroke-width=\"0.8\">\n";
            for (size_t i = 0; i < n; i++) {
                if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
                    o << "<circle cx=\"" << px(f.sx(s.x[i])) << "\" cy=\"" << px(f.sy(s.y[i]))
                      << "\" r=\"3\"/>\n";
                }
            }
        }
        o << "</g>\n";
    }
    o << "</g>\n";
    // a solid bar and a pointer along the x axis keep marks visible under dense lines
    for (const auto &sp : spans) {
        const double a = std::max(sp.first, f.left), b = std::min(sp.second, f.left + f.width);
        if (a > b) {
            continue;
        }
        o << "<rect x=\"" << px(a) << "\" y=\"" << px(f.top + f.height - 4) << "\" width=\""
          << px(std::max(b - a, 1.0)) << "\" height=\"4\" fill=\"#d62728\"/>\n"
          << "<path d=\"M" << px((a + b) / 2) << " " << px(f.top + f.height - 13)
          << " l-4.5 9 h9 z\" fill=\"#d62728\"/>\n";
    }
    legend(o, f.left + f.width + 16, f.top, f.height, entries);
    o << "</svg>\n";
    return o.str();
}

std::string svg_cell_map(const CellMap &map, int width, int height)
{
    width = std::max(width, 200);
    height = std::max(height, 150);
    double xmin = map.xmin, xmax = map.xmax, ymin = map.ymin, ymax = map.ymax;
    if (!(std::isfinite(xmin) && std::isfinite(xmax) && xmin < xmax)) {
        xmin = 0;
        xmax = 1;
    }
    if (!(std::isfinite(ymin) && std::isfinite(ymax) && ymin < ymax)) {
        ymin = 0;
        ymax = 1;
    }
    const double cell = std::isfinite(map.cell) && map.cell > 0 ? map.cell : 0.05;

    std::vector<LegendEntry> entries;
    for (size_t k = 0; k < map.layers.size(); k++) {
        const auto &l = map.layers[k];
        entries.push_back({l.label + " (" + std::to_string(l.centres.size()) + " cells)", "cell",
                           l.colour.empty() ? plot_colour(k) : l.colour});
    }
    // the legend goes under the map when it fits there: a map is usually square, so the
    // height left over is cheaper than width
    const bool row = legend_row_width(entries) <= width - 40;
    const double lw = row ? 0 : legend_width(entries);
    const double left = 78, top = 52, right = lw > 0 ? lw + 34 : 28;
    const double bottom = 62 + (row && !entries.empty() ? 30 : 0);
    const double aw = width - left - right, ah = height - top - bottom;
    const double scale = std::min(aw / (xmax - xmin), ah / (ymax - ymin)); // px per m
    Frame f;
    f.width = (xmax - xmin) * scale;
    f.height = (ymax - ymin) * scale;
    f.left = left + (aw - f.width) / 2;
    f.top = top;
    // one tick step for both axes keeps the grid square
    const double step = nice_step(std::max(xmax - xmin, ymax - ymin),
                                  std::max(2, static_cast<int>(std::max(f.width, f.height) / 60)));
    f.x = make_ticks(xmin, xmax, 0, false, step);
    f.y = make_ticks(ymin, ymax, 0, false, step);

    std::ostringstream o;
    begin_svg(o, width, height, map.title);
    titles(o, width, map.title, "");
    o << "<defs><clipPath id=\"map-area\"><rect x=\"" << px(f.left) << "\" y=\"" << px(f.top)
      << "\" width=\"" << px(f.width) << "\" height=\"" << px(f.height)
      << "\"/></clipPath></defs>\n";
    axes(o, f, map.xlabel, map.ylabel, true);
    o << "<g clip-path=\"url(#map-area)\" shape-rendering=\"crispEdges\">\n";
    for (size_t k = 0; k < map.layers.size(); k++) {
        const auto &l = map.layers[k];
        std::vector<Eigen::Vector2d> c;
        for (const auto &p : l.centres) {
            if (std::isfinite(p.x()) && std::isfinite(p.y())) {
                c.push_back(p);
            }
        }
        // cells of a row that touch become one rectangle: smaller files, no seams
        std::sort(c.begin(), c.end(), [](const Eigen::Vector2d &a, const Eigen::Vector2d &b) {
            return a.y() != b.y() ? a.y() < b.y() : a.x() < b.x();
        });
        o << "<g fill=\"" << esc(entries[k].colour) << "\">\n";
        for (size_t i = 0; i < c.size();) {
            size_t j = i + 1;
            while (j < c.size() && std::fabs(c[j].y() - c[i].y()) < 1e-6 * cell &&
                   std::fabs(c[j].x() - c[j - 1].x() - cell) < 1e-3 * cell) {
                j++;
            }
            const double xa = f.sx(c[i].x() - cell / 2), xb = f.sx(c[j - 1].x() + cell / 2);
            const double ya = f.sy(c[i].y() + cell / 2), yb = f.sy(c[i].y() - cell / 2);
            o << "<rect x=\"" << px(xa) << "\" y=\"" << px(ya) << "\" width=\"" << px(xb - xa)
              << "\" height=\"" << px(yb - ya) << "\"/>\n";
            i = j;
        }
        o << "</g>\n";
    }
    o << "</g>\n";
    // frame on top of the cells
    o << "<rect x=\"" << px(f.left) << "\" y=\"" << px(f.top) << "\" width=\"" << px(f.width)
      << "\" height=\"" << px(f.height) << "\" fill=\"none\" stroke=\"" << k_ink << "\"/>\n";
    if (row) {
        legend_row(o, width / 2.0, f.top + f.height + 70, entries);
    } else {
        legend(o, f.left + f.width + 16, f.top, f.height, entries);
    }
    o << "</svg>\n";
    return o.str();
}

std::string svg_mesh_view(const Mesh &mesh, const Box &frame, const std::string &title,
                          double azimuth_deg, double elevation_deg, int width, int height)
{
    width = std::max(width, 200);
    height = std::max(height, 150);
    const double deg = 3.14159265358979323846 / 180.0;
    const double az = (std::isfinite(azimuth_deg) ? azimuth_deg : 35) * deg;
    const double el = (std::isfinite(elevation_deg) ? elevation_deg : 25) * deg;
    // camera frame: d points from the scene to the viewer, u to the right, v up on screen
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const Eigen::Vector3d u(-std::sin(az), std::cos(az), 0);
    const Eigen::Vector3d v = d.cross(u);
    // light from the upper left, in front of the viewer
    const Eigen::Vector3d light = (-0.35 * u + 0.5 * v + 1.0 * d).normalized();

    // extent: frame box corners and mesh vertices
    std::vector<Eigen::Vector3d> corners;
    const bool has_frame =
        frame.min.allFinite() && frame.max.allFinite() && (frame.max - frame.min).minCoeff() > 0;
    if (has_frame) {
        for (int k = 0; k < 8; k++) {
            corners.emplace_back((k & 1) ? frame.max.x() : frame.min.x(),
                                 (k & 2) ? frame.max.y() : frame.min.y(),
                                 (k & 4) ? frame.max.z() : frame.min.z());
        }
    }
    double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
    auto grow = [&](const Eigen::Vector3d &p) {
        if (p.allFinite()) {
            x0 = std::min(x0, p.dot(u));
            x1 = std::max(x1, p.dot(u));
            y0 = std::min(y0, p.dot(v));
            y1 = std::max(y1, p.dot(v));
        }
    };
    for (const auto &p : corners) {
        grow(p);
    }
    for (const auto &p : mesh.vertices) {
        grow(p);
    }
    if (!(x0 < x1)) {
        x0 = (x0 <= x1 ? x0 : 0) - 1;
        x1 = x0 + 2;
    }
    if (!(y0 < y1)) {
        y0 = (y0 <= y1 ? y0 : 0) - 1;
        y1 = y0 + 2;
    }
    const double top = 64, margin = 56;
    const double aw = width - 2 * margin, ah = height - top - margin;
    const double scale = std::min(aw / (x1 - x0), ah / (y1 - y0));
    const double ox = margin + (aw - (x1 - x0) * scale) / 2 - x0 * scale;
    const double oy = top + (ah - (y1 - y0) * scale) / 2 + y1 * scale;
    auto sx = [&](const Eigen::Vector3d &p) { return ox + p.dot(u) * scale; };
    auto sy = [&](const Eigen::Vector3d &p) { return oy - p.dot(v) * scale; };

    // signed volume: its sign tells which side the normals face
    const auto nv = static_cast<int>(mesh.vertices.size());
    auto valid = [&](const Eigen::Vector3i &t) {
        for (int k = 0; k < 3; k++) {
            if (t[k] < 0 || t[k] >= nv || !mesh.vertices[static_cast<size_t>(t[k])].allFinite()) {
                return false;
            }
        }
        return true;
    };
    double vol6 = 0;
    for (const auto &t : mesh.triangles) {
        if (valid(t)) {
            const auto &a = mesh.vertices[static_cast<size_t>(t[0])];
            const auto &b = mesh.vertices[static_cast<size_t>(t[1])];
            const auto &c = mesh.vertices[static_cast<size_t>(t[2])];
            vol6 += a.dot(b.cross(c));
        }
    }
    const double outward = vol6 < 0 ? -1.0 : 1.0;

    struct Face {
        double depth;
        std::array<Eigen::Vector3d, 3> p;
        double shade;
    };
    std::vector<Face> faces;
    faces.reserve(mesh.triangles.size() / 2 + 1);
    for (const auto &t : mesh.triangles) {
        if (!valid(t)) {
            continue;
        }
        Face fc;
        for (int k = 0; k < 3; k++) {
            fc.p[static_cast<size_t>(k)] = mesh.vertices[static_cast<size_t>(t[k])];
        }
        Eigen::Vector3d n = outward * (fc.p[1] - fc.p[0]).cross(fc.p[2] - fc.p[0]);
        const double len = n.norm();
        if (!(len > 0)) {
            continue;
        }
        n /= len;
        if (n.dot(d) <= 0) {
            continue; // faces away from the viewer
        }
        fc.depth = (fc.p[0] + fc.p[1] + fc.p[2]).dot(d) / 3;
        fc.shade = 0.36 + 0.64 * std::max(0.0, n.dot(light));
        faces.push_back(fc);
    }
    std::sort(faces.begin(), faces.end(),
              [](const Face &a, const Face &b) { return a.depth < b.depth; });

    std::ostringstream o;
    begin_svg(o, width, height, title);
    char sub[96];
    std::snprintf(sub, sizeof sub, "orthographic view, azimuth %g\xC2\xB0, elevation %g\xC2\xB0",
                  azimuth_deg, elevation_deg);
    titles(o, width, title, sub);

    // frame box: edges behind the box centre before the mesh, the rest after it
    const Eigen::Vector3d centre = (frame.min + frame.max) / 2;
    std::vector<std::pair<int, int>> edges;
    if (has_frame) {
        for (int a = 0; a < 8; a++) {
            for (int bit = 1; bit < 8; bit <<= 1) {
                if (!(a & bit)) {
                    edges.emplace_back(a, a | bit);
                }
            }
        }
    }
    auto edge_line = [&](const std::pair<int, int> &e, const char *style) {
        const auto &a = corners[static_cast<size_t>(e.first)];
        const auto &b = corners[static_cast<size_t>(e.second)];
        o << "<line x1=\"" << px(sx(a)) << "\" y1=\"" << px(sy(a)) << "\" x2=\"" << px(sx(b))
          << "\" y2=\"" << px(sy(b)) << "\" " << style << "/>\n";
    };
    auto behind = [&](const std::pair<int, int> &e) {
        const Eigen::Vector3d mid =
            (corners[static_cast<size_t>(e.first)] + corners[static_cast<size_t>(e.second)]) / 2;
        return (mid - centre).dot(d) < -1e-9 * (frame.max - frame.min).norm();
    };
    for (const auto &e : edges) {
        if (behind(e)) {
            edge_line(e, "stroke=\"#9a9a9a\" stroke-width=\"1\" stroke-dasharray=\"4 3\"");
        }
    }
    o << "<g stroke-width=\"1\" stroke-linejoin=\"round\">\n";
    const Eigen::Vector3d base(0.30, 0.55, 0.85); // steel blue
    for (const auto &fc : faces) {
        char colour[8];
        const Eigen::Vector3d c = (base * fc.shade).cwiseMin(1.0).cwiseMax(0.0) * 255.0;
        std::snprintf(colour, sizeof colour, "#%02x%02x%02x", static_cast<int>(std::lround(c.x())),
                      static_cast<int>(std::lround(c.y())), static_cast<int>(std::lround(c.z())));
        // the stroke in the fill colour hides the hairline seams of anti-aliasing
        o << "<polygon points=\"" << px(sx(fc.p[0])) << "," << px(sy(fc.p[0])) << " "
          << px(sx(fc.p[1])) << "," << px(sy(fc.p[1])) << " " << px(sx(fc.p[2])) << ","
          << px(sy(fc.p[2])) << "\" fill=\"" << colour << "\" stroke=\"" << colour << "\"/>\n";
    }
    o << "</g>\n";
    for (const auto &e : edges) {
        if (!behind(e)) {
            edge_line(e, "stroke=\"#555555\" stroke-width=\"1\"");
        }
    }

    // extents of the frame: on each axis the edge nearest to the viewer's lower left; a
    // label that would overlap one already placed (the shared corners) is left out
    if (has_frame) {
        struct Placed {
            double x, y, hw, hh;
        };
        std::vector<Placed> placed;
        auto place = [&](double cx, double cy, const std::string &s, double size) {
            const Placed b{cx, cy, text_width(s, size) / 2 + 2, size / 2 + 2};
            for (const auto &q : placed) {
                if (std::fabs(q.x - b.x) < q.hw + b.hw && std::fabs(q.y - b.y) < q.hh + b.hh) {
                    return false;
                }
            }
            placed.push_back(b);
            return true;
        };
        const Eigen::Vector2d sc(sx(centre), sy(centre));
        const char *names[3] = {"x", "y", "z"};
        for (int axis = 0; axis < 3; axis++) {
            int best = -1;
            double best_score = -std::numeric_limits<double>::infinity();
            for (size_t k = 0; k < edges.size(); k++) {
                const int bit = edges[k].first ^ edges[k].second;
                if (bit != (1 << axis)) {
                    continue;
                }
                const auto &a = corners[static_cast<size_t>(edges[k].first)];
                const auto &b = corners[static_cast<size_t>(edges[k].second)];
                const Eigen::Vector3d mid = (a + b) / 2;
                // x, y: a bottom edge in front; z: the vertical edge furthest left
                const double score = axis < 2 ? (mid.z() <= frame.min.z() ? 1e6 : 0) + mid.dot(d)
                                              : -sx(mid) + 1e-3 * mid.dot(d);
                if (score > best_score) {
                    best_score = score;
                    best = static_cast<int>(k);
                }
            }
            if (best < 0) {
                continue;
            }
            const auto &a = corners[static_cast<size_t>(edges[static_cast<size_t>(best)].first)];
            const auto &b = corners[static_cast<size_t>(edges[static_cast<size_t>(best)].second)];
            const Eigen::Vector3d mid = (a + b) / 2;
            Eigen::Vector2d out(sx(mid) - sc.x(), sy(mid) - sc.y());
            out = out.norm() > 1e-9 ? out.normalized() : Eigen::Vector2d(0, 1);
            const Ticks t = make_ticks(frame.min[axis], frame.max[axis], 4, false);
            double reach = 0; // of the tick labels along `out`
            for (double val : t.values) {
                Eigen::Vector3d p = a;
                p[axis] = val;
                const double tx = sx(p), ty = sy(p);
                const std::string s = tick_label(val, t.decimals);
                const double hw = text_width(s, 11) / 2, hh = 6;
                reach = std::max(reach, hw * std::fabs(out.x()) + hh * std::fabs(out.y()));
                const double cx =
                    tx + (10 + hw * std::fabs(out.x()) + hh * std::fabs(out.y())) * out.x();
                const double cy =
                    ty + (10 + hw * std::fabs(out.x()) + hh * std::fabs(out.y())) * out.y();
                o << "<line x1=\"" << px(tx) << "\" y1=\"" << px(ty) << "\" x2=\""
                  << px(tx + 5 * out.x()) << "\" y2=\"" << px(ty + 5 * out.y())
                  << "\" stroke=\"#555555\"/>\n";
                if (place(cx, cy, s, 11)) {
                    text(o, cx, cy + 4, s, 11, "middle", k_muted);
                }
            }
            const std::string name = std::string(names[axis]) + " [m]";
            const double hw = text_width(name, 13) / 2, hh = 7;
            const double dist =
                10 + 2 * reach + 8 + hw * std::fabs(out.x()) + hh * std::fabs(out.y());
            const double cx = sx(mid) + dist * out.x(), cy = sy(mid) + dist * out.y();
            place(cx, cy, name, 13);
            text(o, cx, cy + 5, name, 13, "middle", k_ink, " font-style=\"italic\"");
        }
    }

    // triad in the lower left corner
    const double tx = 40, ty = height - 34, tl = 26;
    const char *tcol[3] = {"#d62728", "#2ca02c", "#1f77b4"};
    const char *tname[3] = {"x", "y", "z"};
    for (int axis = 0; axis < 3; axis++) {
        Eigen::Vector3d e = Eigen::Vector3d::Zero();
        e[axis] = 1;
        const double ex = tx + tl * e.dot(u), ey = ty - tl * e.dot(v);
        o << "<line x1=\"" << px(tx) << "\" y1=\"" << px(ty) << "\" x2=\"" << px(ex) << "\" y2=\""
          << px(ey) << "\" stroke=\"" << tcol[axis]
          << "\" stroke-width=\"2\" stroke-linecap=\"round\"/>\n";
        text(o, tx + (tl + 9) * e.dot(u), ty - (tl + 9) * e.dot(v) + 4, tname[axis], 12, "middle",
             tcol[axis], " font-weight=\"bold\"");
    }
    o << "</svg>\n";
    return o.str();
}

void write_svg_and_png(const std::string &path_without_extension, const std::string &svg)
{
    const std::string svg_path = path_without_extension + ".svg";
    const std::string png_path = path_without_extension + ".png";
    write_file_atomic(svg_path, svg);

    std::string tmp = png_path + ".tmp.XXXXXX";
    const int fd = mkstemp(tmp.data());
    if (fd < 0) {
        throw Error(png_path + ": cannot create a temporary file: " + std::strerror(errno));
    }
    ::close(fd);
    int err_pipe[2];
    if (::pipe(err_pipe) != 0) {
        const int e = errno;
        ::unlink(tmp.c_str());
        throw Error(png_path + ": cannot run rsvg-convert: " + std::strerror(e));
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
    posix_spawn_file_actions_addclose(&actions, err_pipe[0]);
    posix_spawn_file_actions_addclose(&actions, err_pipe[1]);
    std::string prog = "rsvg-convert", opt = "-o";
    char *args[] = {prog.data(), opt.data(), tmp.data(), const_cast<char *>(svg_path.c_str()),
                    nullptr};
    pid_t pid = 0;
    const int rc = posix_spawnp(&pid, "rsvg-convert", &actions, nullptr, args, environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(err_pipe[1]);
    if (rc != 0) {
        ::close(err_pipe[0]);
        ::unlink(tmp.c_str());
        throw Error(png_path + ": cannot run rsvg-convert (" + std::strerror(rc) +
                    "; it comes with librsvg2-bin, see scripts/install-deps)");
    }
    std::string err;
    char buf[512];
    for (;;) {
        const ssize_t n = ::read(err_pipe[0], buf, sizeof buf);
        if (n > 0) {
            if (err.size() < 4096) {
                err.append(buf, static_cast<size_t>(n));
            }
        } else if (n == 0 || errno != EINTR) {
            break;
        }
    }
    ::close(err_pipe[0]);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) {
            status = -1;
            break;
        }
    }
    struct stat st {
    };
    const bool ran = status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (!ran || ::stat(tmp.c_str(), &st) != 0 || st.st_size < 8) {
        ::unlink(tmp.c_str());
        std::string why;
        if (status == -1) {
            why = "lost track of rsvg-convert";
        } else if (WIFSIGNALED(status)) {
            why = "rsvg-convert killed by signal " + std::to_string(WTERMSIG(status));
        } else if (WIFEXITED(status) && WEXITSTATUS(status) != 0) {
            why = "rsvg-convert exited with status " + std::to_string(WEXITSTATUS(status));
        } else {
            why = "rsvg-convert wrote no image";
        }
        const std::string first = err.substr(0, err.find('\n'));
        throw Error(png_path + ": " + why + (first.empty() ? "" : ": " + first));
    }
    if (::chmod(tmp.c_str(), 0644) != 0 || std::rename(tmp.c_str(), png_path.c_str()) != 0) {
        const int e = errno;
        ::unlink(tmp.c_str());
        throw Error(png_path + ": cannot move the rendered image into place: " + std::strerror(e));
    }
}

} // namespace endless
