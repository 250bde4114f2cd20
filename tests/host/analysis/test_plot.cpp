// Plots (host/lib/src/plot.cpp) and `endless forces` (host/tools/cmd_forces.cpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/plot.hpp"
#include "endless/host/robot.hpp"

namespace fs = std::filesystem;
using namespace endless;

namespace
{

std::string g_tmp;

size_t count(const std::string &hay, const std::string &needle)
{
    size_t n = 0;
    for (size_t p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) {
        n++;
    }
    return n;
}

// Every start tag is closed in order, attribute values are quoted, and no bare '&' or '<'
// appears in text: enough of XML to catch a writer's slips.
bool well_formed(const std::string &s, std::string &why)
{
    std::vector<std::string> open;
    size_t i = 0;
    bool root_seen = false;
    while (i < s.size()) {
        if (s[i] == '&') {
            const size_t semi = s.find(';', i);
            const std::string ent = semi == std::string::npos ? "" : s.substr(i, semi - i + 1);
            if (ent != "&amp;" && ent != "&lt;" && ent != "&gt;" && ent != "&quot;" &&
                ent != "&apos;") {
                why = "bad entity at " + std::to_string(i);
                return false;
            }
            i = semi + 1;
            continue;
        }
        if (s[i] != '<') {
            if (s[i] == '>') {
                why = "bare '>' at " + std::to_string(i);
                return false;
            }
            i++;
            continue;
        }
        if (s.compare(i, 2, "<?") == 0) {
            i = s.find("?>", i);
            if (i == std::string::npos) {
                why = "unterminated <?";
                return false;
            }
            i += 2;
            continue;
        }
        // a tag: find its end outside quoted attribute values
        size_t j = i + 1;
        char quote = 0;
        for (; j < s.size(); j++) {
            if (quote) {
                if (s[j] == quote) {
                    quote = 0;
                } else if (s[j] == '<') {
                    why = "'<' inside an attribute at " + std::to_string(j);
                    return false;
                }
            } else if (s[j] == '"' || s[j] == '\'') {
                quote = s[j];
            } else if (s[j] == '>') {
                break;
            } else if (s[j] == '<') {
                why = "'<' inside a tag at " + std::to_string(j);
                return false;
            }
        }
        if (j >= s.size()) {
            why = "unterminated tag at " + std::to_string(i);
            return false;
        }
        const std::string tag = s.substr(i + 1, j - i - 1);
        const bool closing = !tag.empty() && tag[0] == '/';
        const bool empty = !tag.empty() && tag.back() == '/';
        std::string name = tag.substr(closing ? 1 : 0);
        name = name.substr(0, name.find_first_of(" \t\n/"));
        if (name.empty()) {
            why = "tag without a name at " + std::to_string(i);
            return false;
        }
        if (closing) {
            if (open.empty() || open.back() != name) {
                why = "</" + name + "> closes " +
                      (open.empty() ? "nothing" : "<" + open.back() + ">");
                return false;
            }
            open.pop_back();
        } else if (!empty) {
            if (open.empty()) {
                if (root_seen) {
                    why = "second root element <" + name + ">";
                    return false;
                }
                root_seen = true;
            }
            open.push_back(name);
        }
        i = j + 1;
    }
    if (!open.empty()) {
        why = "<" + open.back() + "> never closed";
        return false;
    }
    if (!root_seen) {
        why = "no root element";
        return false;
    }
    return true;
}

#define CHECK_WELL_FORMED(svg)                                                                     \
    do {                                                                                           \
        std::string why_;                                                                          \
        const bool ok_ = well_formed((svg), why_);                                                 \
        CHECK_MSG(ok_, "SVG not well formed: " + why_);                                            \
    } while (0)

std::string read(const std::string &path)
{
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

uint32_t be32(const std::string &s, size_t at)
{
    return (uint32_t(uint8_t(s[at])) << 24) | (uint32_t(uint8_t(s[at + 1])) << 16) |
           (uint32_t(uint8_t(s[at + 2])) << 8) | uint32_t(uint8_t(s[at + 3]));
}

// PNG signature, then IHDR with the expected size
void check_png(const std::string &path, uint32_t width, uint32_t height)
{
    const std::string png = read(path);
    CHECK_MSG(png.size() > 2000, path + ": " + std::to_string(png.size()) + " bytes");
    CHECK_MSG(png.compare(0, 8, "\x89PNG\r\n\x1a\n", 8) == 0, path + ": no PNG signature");
    if (png.size() >= 24) {
        CHECK_MSG(png.compare(12, 4, "IHDR") == 0, path + ": no IHDR chunk");
        CHECK_MSG(be32(png, 16) == width && be32(png, 20) == height,
                  path + ": " + std::to_string(be32(png, 16)) + " x " +
                      std::to_string(be32(png, 20)) + " px, expected " + std::to_string(width) +
                      " x " + std::to_string(height));
    }
}

bool no_temporaries(const std::string &dir)
{
    for (const auto &e : fs::directory_iterator(dir)) {
        if (e.path().filename().string().find(".tmp.") != std::string::npos) {
            return false;
        }
    }
    return true;
}

Mesh cube(bool flip)
{
    Mesh m;
    for (int k = 0; k < 8; k++) {
        m.vertices.emplace_back(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    }
    const int faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                              {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (const auto &f : faces) {
        m.triangles.emplace_back(f[0], flip ? f[2] : f[1], flip ? f[1] : f[2]);
    }
    return m;
}

void test_line_plot()
{
    LinePlot p;
    p.title = "a < b & \"c\"";
    p.xlabel = "x [m]";
    p.ylabel = "y <N>";
    p.band_lo = 1;
    p.band_hi = 10;
    for (int k = 0; k < 3; k++) {
        Series s;
        s.label = "s" + std::to_string(k) + " & co";
        for (int i = 0; i <= 100; i++) {
            s.x.push_back(i * 0.1);
            s.y.push_back(5 + k + std::sin(i * 0.1));
        }
        p.series.push_back(s);
    }
    const std::string svg = svg_line_plot(p);
    CHECK_WELL_FORMED(svg);
    CHECK(svg.find("<svg") != std::string::npos && svg.find("</svg>") != std::string::npos);
    CHECK(svg.find("width=\"900\" height=\"500\"") != std::string::npos);
    CHECK_MSG(count(svg, "<polyline") == 3, std::to_string(count(svg, "<polyline")) + " polylines");
    CHECK(svg.find("a &lt; b &amp; &quot;c&quot;") != std::string::npos);
    CHECK(svg.find("a < b") == std::string::npos);
    CHECK(svg.find("s2 &amp; co") != std::string::npos);
    CHECK(svg.find("y &lt;N&gt;") != std::string::npos);
    CHECK(svg.find("[1, 10]") != std::string::npos); // band legend
    CHECK(svg.find("sans-serif") != std::string::npos);
    // three distinct colours from the palette
    for (size_t k = 0; k < 3; k++) {
        CHECK(svg.find(std::string("stroke=\"") + plot_colour(k) + "\"") != std::string::npos);
    }
    CHECK(std::string(plot_colour(0)) != plot_colour(1) &&
          std::string(plot_colour(12)) == plot_colour(0));
    for (size_t a = 0; a < 12; a++) {
        for (size_t b = a + 1; b < 12; b++) {
            CHECK(std::string(plot_colour(a)) != plot_colour(b));
        }
    }

    // NaN breaks a line, non-finite values never reach the document, marks are drawn
    LinePlot q;
    q.title = "gaps";
    Series s;
    s.label = "gappy";
    s.x = {0, 1, 2, 3, 4, 5};
    s.y = {
        1, 2, std::numeric_limits<double>::quiet_NaN(), 3, std::numeric_limits<double>::infinity(),
        4};
    q.series.push_back(s);
    q.marks = {2, 4};
    q.marks_label = "bad";
    const std::string svg2 = svg_line_plot(q);
    CHECK_WELL_FORMED(svg2);
    CHECK_MSG(count(svg2, "<polyline") == 3,
              std::to_string(count(svg2, "<polyline")) + " polylines");
    CHECK(svg2.find("nan") == std::string::npos && svg2.find("inf") == std::string::npos);
    CHECK(svg2.find(">bad</text>") != std::string::npos);
    CHECK(count(svg2, "<circle") == 4); // few points: a dot each

    // degenerate input still gives a valid document
    const std::string svg3 = svg_line_plot(LinePlot{});
    CHECK_WELL_FORMED(svg3);
    CHECK(svg3.find("nan") == std::string::npos);
}

void test_cell_map()
{
    CellMap m;
    m.title = "cells <z = 1.5 m>";
    m.xlabel = "x [m]";
    m.ylabel = "y [m]";
    m.cell = 0.5;
    m.xmin = -2;
    m.xmax = 2;
    m.ymin = -1;
    m.ymax = 1;
    CellLayer a{"in & out", "#4c8cc8", {}}, b{"other", "", {}};
    for (int i = 0; i < 4; i++) {
        a.centres.emplace_back(-1.75 + 0.5 * i, 0.25); // one row: merged into one rectangle
    }
    b.centres.emplace_back(1.25, -0.75);
    b.centres.emplace_back(std::nan(""), 0.0); // dropped
    m.layers = {a, b};
    const std::string svg = svg_cell_map(m);
    CHECK_WELL_FORMED(svg);
    CHECK(svg.find("cells &lt;z = 1.5 m&gt;") != std::string::npos);
    CHECK(svg.find("in &amp; out (4 cells)") != std::string::npos);
    CHECK(svg.find("fill=\"#4c8cc8\"") != std::string::npos);
    CHECK(svg.find(std::string("fill=\"") + plot_colour(1) + "\"") != std::string::npos);
    CHECK(svg.find("nan") == std::string::npos);
    // equal aspect: the frame of a 4 m x 2 m map is twice as wide as high
    const size_t at = svg.find("<clipPath id=\"map-area\"><rect");
    CHECK(at != std::string::npos);
    if (at != std::string::npos) {
        double x, y, w, h;
        CHECK(
            std::sscanf(
                svg.c_str() + at,
                "<clipPath id=\"map-area\"><rect x=\"%lf\" y=\"%lf\" width=\"%lf\" height=\"%lf\"",
                &x, &y, &w, &h) == 4 &&
            std::fabs(w - 2 * h) < 0.05);
    }
}

void test_mesh_view()
{
    Box frame;
    frame.min = Eigen::Vector3d(-0.5, -0.5, -0.5);
    frame.max = Eigen::Vector3d(1.5, 1.5, 1.5);
    for (bool flip : {false, true}) {
        const std::string svg = svg_mesh_view(cube(flip), frame, "cube & frame");
        CHECK_WELL_FORMED(svg);
        // three faces face the viewer, two triangles each; either winding
        CHECK_MSG(count(svg, "<polygon") == 6,
                  std::to_string(count(svg, "<polygon")) + " polygons");
        CHECK(svg.find("cube &amp; frame") != std::string::npos);
        CHECK(count(svg, "<line") >= 12 + 3); // frame edges and the triad
        CHECK(svg.find("x [m]") != std::string::npos && svg.find("z [m]") != std::string::npos);
    }
    // seen from below, the bottom face is visible instead of the top
    const std::string below = svg_mesh_view(cube(false), frame, "below", 35, -30);
    CHECK(count(below, "<polygon") == 6);
    // the lit faces differ: Lambert shading gives each visible face its own fill
    const std::string svg = svg_mesh_view(cube(false), frame, "cube");
    std::vector<std::string> fills;
    for (size_t p = svg.find("<polygon"); p != std::string::npos; p = svg.find("<polygon", p + 1)) {
        const size_t f = svg.find("fill=\"", p);
        const std::string c = svg.substr(f + 6, 7);
        if (std::find(fills.begin(), fills.end(), c) == fills.end()) {
            fills.push_back(c);
        }
    }
    CHECK_MSG(fills.size() == 3, std::to_string(fills.size()) + " shades");
    // painter's order: seen along -x (azimuth 0, elevation 0), a cube at x = 3 hides one at
    // x = 0; shifted by 0.5 m in y it is 0.5 m to the right on screen, and drawn last
    Mesh two = cube(false);
    const Mesh b = cube(false);
    for (const auto &t : b.triangles) {
        two.triangles.emplace_back(t + Eigen::Vector3i::Constant(8));
    }
    for (const auto &p : b.vertices) {
        two.vertices.push_back(p + Eigen::Vector3d(3, 0.5, 0));
    }
    const std::string pv = svg_mesh_view(two, Box{}, "two", 0, 0);
    std::vector<double> xs; // mean x of each polygon, in drawing order
    for (size_t p = pv.find("<polygon points=\""); p != std::string::npos;
         p = pv.find("<polygon points=\"", p + 1)) {
        double x[3], y[3];
        if (std::sscanf(pv.c_str() + p, "<polygon points=\"%lf,%lf %lf,%lf %lf,%lf", &x[0], &y[0],
                        &x[1], &y[1], &x[2], &y[2]) == 6) {
            xs.push_back((x[0] + x[1] + x[2]) / 3);
        }
    }
    CHECK_MSG(xs.size() == 4, std::to_string(xs.size()) + " polygons"); // one face per cube
    if (xs.size() == 4) {
        CHECK(std::min(xs[2], xs[3]) > std::max(xs[0], xs[1]));
    }
    // degenerate input: empty mesh, empty frame, bad indices
    Mesh bad;
    bad.vertices.emplace_back(0, 0, 0);
    bad.triangles.emplace_back(0, 1, 2);
    const std::string e = svg_mesh_view(bad, Box{}, "empty");
    CHECK_WELL_FORMED(e);
    CHECK(count(e, "<polygon") == 0 && e.find("nan") == std::string::npos);
}

void test_png()
{
    LinePlot p;
    p.title = "png";
    p.series.push_back({"one", {0, 1, 2}, {0, 1, 0}});
    const std::string base = g_tmp + "/plot";
    write_svg_and_png(base, svg_line_plot(p));
    CHECK(fs::exists(base + ".svg"));
    CHECK(read(base + ".svg") == svg_line_plot(p));
    check_png(base + ".png", 900, 500);
    CHECK(no_temporaries(g_tmp));

    // rsvg-convert refuses a broken document: Error names the PNG, nothing is left over
    CHECK_THROWS(Error, write_svg_and_png(g_tmp + "/broken", "<svg"), "broken.png");
    CHECK(!fs::exists(g_tmp + "/broken.png"));
    CHECK(no_temporaries(g_tmp));
    // an unwritable place: Error names the SVG
    CHECK_THROWS(Error, write_svg_and_png(g_tmp + "/no/such/dir/x", svg_line_plot(p)),
                 "/no/such/dir/x.svg");

    // the mesh view renders too
    Box frame;
    frame.min = Eigen::Vector3d(-1, -1, -1);
    frame.max = Eigen::Vector3d(2, 2, 2);
    write_svg_and_png(g_tmp + "/cube", svg_mesh_view(cube(false), frame, "cube", 35, 25, 640, 480));
    check_png(g_tmp + "/cube.png", 640, 480);
}

std::string quote(const std::string &s)
{
    std::string q = "'";
    for (char c : s) {
        q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    }
    return q + "'";
}

// run the CLI, stdout and stderr to files in the temporary directory; the exit status
int cli(const std::string &args, std::string *err = nullptr)
{
    const std::string out = g_tmp + "/cli.out", errf = g_tmp + "/cli.err";
    const std::string cmd =
        quote(ENDLESS_CLI) + " " + args + " >" + quote(out) + " 2>" + quote(errf);
    const int st = std::system(cmd.c_str());
    if (err) {
        *err = read(errf);
    }
    return st != -1 && WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::vector<std::string> split(const std::string &s, char sep)
{
    std::vector<std::string> out;
    std::string item;
    std::stringstream ss(s);
    while (std::getline(ss, item, sep)) {
        out.push_back(item);
    }
    return out; // a trailing separator ends the last item: no empty item after it
}

// robots/z12.json from the repository, else one written by `endless robot z12`; "" if neither
std::string z12_file()
{
    const std::string repo = std::string(ENDLESS_SOURCE_DIR) + "/robots/z12.json";
    if (fs::exists(repo)) {
        return repo;
    }
    const std::string made = g_tmp + "/z12.json";
    if (cli("robot z12 -o " + quote(made)) == 0 && fs::exists(made)) {
        return made;
    }
    return "";
}

void test_cli_forces()
{
    std::string err;
    CHECK(cli("forces --help") == 0);

    const std::string robot = z12_file();
    if (robot.empty()) {
        std::printf("SKIP endless forces on Z12: no robots/z12.json and `endless robot z12` "
                    "does not work yet\n");
        return;
    }
    const std::string dir = g_tmp + "/fig3";
    const int rc = cli("forces " + quote(robot) + " --at 0,0,1.5 --orientation yaw:360 -o " +
                           quote(dir) + " --quiet",
                       &err);
    CHECK_MSG(rc == 0, "exit " + std::to_string(rc) + ": " + err);
    const auto lines = split(read(dir + "/forces.csv"), '\n');
    CHECK_MSG(lines.size() == 361, std::to_string(lines.size()) + " CSV lines");
    if (!lines.empty()) {
        std::string header = "index,roll_rad,pitch_rad,yaw_rad,feasible";
        for (int i = 1; i <= 12; i++) {
            header += ",f" + std::to_string(i) + "_N";
        }
        header += ",residual_N";
        CHECK_MSG(lines[0] == header, "header: " + lines[0]);
    }
    // the paper's Fig. 3: every angle of the turn has all 12 forces in [1, 10] N
    size_t good = 0;
    double fmin = 1e300, fmax = -1e300;
    for (size_t k = 1; k < lines.size(); k++) {
        const auto c = split(lines[k], ',');
        if (c.size() != 18) {
            CHECK_MSG(false,
                      "row " + std::to_string(k) + ": " + std::to_string(c.size()) + " columns");
            continue;
        }
        const double yaw = std::atof(c[3].c_str());
        const double expected =
            -3.14159265358979323846 + 2 * 3.14159265358979323846 * double(k - 1) / 360;
        bool ok = c[0] == std::to_string(k - 1) && c[4] == "1" &&
                  std::fabs(yaw - expected) < 1e-12 && std::atof(c[17].c_str()) <= 1e-6;
        for (int i = 5; i < 17; i++) {
            const double f = std::atof(c[size_t(i)].c_str());
            ok = ok && !c[size_t(i)].empty() && f >= 1.0 - 1e-9 && f <= 10.0 + 1e-9;
            fmin = std::min(fmin, f);
            fmax = std::max(fmax, f);
        }
        good += ok ? 1 : 0;
    }
    CHECK_MSG(good == 360, std::to_string(good) + " of 360 rows feasible with forces in [1, 10] N");
    std::printf("Fig. 3 at (0, 0, 1.5): forces %.3f .. %.3f N\n", fmin, fmax);
    const std::string svg = read(dir + "/forces.svg");
    CHECK_WELL_FORMED(svg);
    CHECK(count(svg, "<polyline") == 12);
    check_png(dir + "/forces.png", 1000, 540);
    CHECK(no_temporaries(dir));

    // the summary goes to stdout unless --quiet
    CHECK(cli("forces " + quote(robot) + " --at 0,0,1.5 --orientation yaw:8 -o " + quote(dir)) ==
          0);
    const std::string summary = read(g_tmp + "/cli.out");
    CHECK_MSG(summary.find("feasible: 8 / 8") != std::string::npos, summary);

    // some orientations infeasible: exit 1, said on stderr, the files still written
    const std::string heavy = g_tmp + "/heavy";
    CHECK(cli("forces " + quote(robot) +
                  " --at 0,0,1.5 --orientation yaw:12 --wrench 0,0,-1000,0,0,0 -o " + quote(heavy) +
                  " --quiet",
              &err) == 1);
    CHECK_MSG(err.find("not feasible at 12 of 12") != std::string::npos, err);
    const auto hl = split(read(heavy + "/forces.csv"), '\n');
    CHECK(hl.size() == 13 && hl.size() > 1 && hl[1].find(",0,,,,,,,,,,,,,") != std::string::npos);
    CHECK(fs::exists(heavy + "/forces.png"));

    // bad input: exit 2, one line on stderr, no directory, no file
    const std::string r = quote(robot);
    const std::vector<std::string> bad = {
        "forces " + r + " -o DIR",                                  // no --at
        "forces " + r + " --at 0,0 -o DIR",                         // two coordinates
        "forces " + r + " --at 0,0,x -o DIR",                       // not a number
        "forces " + r + " --at 0,0,1.5",                            // no -o
        "forces " + r + " --at 0,0,1.5 --method simplex -o DIR",    // unknown method
        "forces " + r + " --at 0,0,1.5 --orientation yaw:0 -o DIR", // empty set
        "forces " + r + " --at 0,0,1.5 --fmin 5 --fmax 2 -o DIR",   // fmin > fmax
        "forces " + r + " --at 0,0,1.5 --fmin -1 -o DIR",           // negative force
        "forces " + r + " --at 0,0,1.5 --wrench 1,2,3 -o DIR",      // three components
        "forces " + r + " --at 0,0,1.5 --bogus -o DIR",             // unknown option
        "forces --at 0,0,1.5 -o DIR",                               // no robot
        "forces " + quote(g_tmp + "/missing.json") + " --at 0,0,1.5 -o DIR",
        "forces " + r + " --at 0,0,1.5 -o " + quote(dir + "/forces.csv/DIR"), // under a file
    };
    for (const auto &b : bad) {
        std::string cmd = b;
        const std::string out = g_tmp + "/bad-out";
        for (size_t p = cmd.find("DIR"); p != std::string::npos; p = cmd.find("DIR", p + 1)) {
            if (cmd.compare(p - 1, 1, "/") != 0) {
                cmd.replace(p, 3, quote(out));
            }
        }
        const int code = cli(cmd, &err);
        CHECK_MSG(code == 2, cmd + ": exit " + std::to_string(code) + ", " + err);
        CHECK_MSG(err.find("endless forces: ") == 0 && count(err, "\n") == 1,
                  cmd + ": stderr '" + err + "'");
        CHECK_MSG(!fs::exists(out), cmd + ": left " + out + " behind");
        CHECK(!fs::exists(dir + "/forces.csv/DIR"));
    }
}

// the library path of Fig. 3, independent of the CLI: make_z12 at (0, 0, 1.5)
void test_fig3_library()
{
    const Robot robot = make_z12(ZParams{});
    PoseEvaluator ev(robot, Method::icf);
    const OrientationSet set = OrientationSet::parse("yaw:360");
    size_t ok = 0;
    for (const auto &o : set.items) {
        const PoseResult res = ev.evaluate(Eigen::Vector3d(0, 0, 1.5), o.R(), Wrench::Zero());
        ok += res.feasible && res.forces.size() == 12 && res.forces.minCoeff() >= 1.0 - 1e-9 &&
                      res.forces.maxCoeff() <= 10.0 + 1e-9
                  ? 1
                  : 0;
    }
    CHECK_MSG(ok == 360, std::to_string(ok) + " of 360");
}

} // namespace

int main()
{
    char tmpl[] = "/tmp/endless-test-plot-XXXXXX";
    if (mkdtemp(tmpl) == nullptr) {
        std::perror("mkdtemp");
        return 1;
    }
    g_tmp = tmpl;
    endless::test::run("line_plot", test_line_plot);
    endless::test::run("cell_map", test_cell_map);
    endless::test::run("mesh_view", test_mesh_view);
    endless::test::run("png", test_png);
    endless::test::run("fig3_library", test_fig3_library);
    endless::test::run("cli_forces", test_cli_forces);
    std::error_code ec;
    fs::remove_all(g_tmp, ec);
    return endless::test::finish();
}
