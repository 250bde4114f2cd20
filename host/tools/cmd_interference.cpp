// endless interference: cable-cable interference regions and maps, the interference-free
// total-orientation workspace, and the paper's Fig. 5.
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <system_error>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/interference.hpp"
#include "endless/host/output.hpp"
#include "endless/host/plot.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless interference ROBOT.json [OPTIONS] -o DIR\n"
    "\n"
    "Cable-cable interference (Perreault's regions, the paper's eq. 5-9) over an orientation\n"
    "set, checked by segment distances, against the total-orientation workspace on the same\n"
    "grid: the interference-free workspace, the clearance between the two, and the paper's\n"
    "Fig. 5 (docs/interference.md).\n"
    "\n"
    "  --orientation SPEC   constant | rpy:R,P,Y | yaw:N | range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N\n"
    "                       (angles 90deg, 1.5708rad or plain radians, within 4 pi;\n"
    "                       default yaw:360, a full turn)\n"
    "  --grid SPEC          CELL (m) or cell=CELL[,box=X0:Y0:Z0:X1:Y1:Z1] (default 0.05, the "
    "frame)\n"
    "  --method M           force distribution of the workspace: cf | icf | dykstra | exact |\n"
    "                       nearest (default icf)\n"
    "  --fmin N, --fmax N   override every cable's force limits [N]\n"
    "  --diameter D         cable diameter [m] (default: the robot file's cable_diameter_m)\n"
    "  --anchor-zone L      largest contact zone excluded at a shared anchor [m] (default 0.1)\n"
    "  --region-yaw N       yaw angles of the exported region triangles (default 36)\n"
    "  --threads N          worker threads (default 1)\n"
    "  -o DIR               output directory (created if missing): report.json,\n"
    "                       interference.{stl,ply} (the map's cells), free.{stl,ply} (the\n"
    "                       interference-free workspace), regions.{stl,ply} (Perreault "
    "triangles),\n"
    "                       section-y0.json (region polygons in the plane y = 0),\n"
    "                       fig5-xz, fig5-xz-lateral, fig5-xy, regions (.svg and .png)\n"
    "  --force              run a grid the estimate refuses (docs/output.md)\n"
    "  --quiet              no progress and no summary\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 ok, 2 bad input (one line on stderr, no file written), 1 other failure.\n";

using json = nlohmann::ordered_json;

double seconds_since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

json vec(const Eigen::Vector3d &v)
{
    return {v.x(), v.y(), v.z()};
}

json map_json(const InterferenceMap &m)
{
    return {{"cells", m.cells_set},
            {"volume_m3", m.volume_m3},
            {"evaluations", m.evaluations},
            {"seconds", m.seconds},
            {"cpu_seconds", m.cpu_seconds}};
}

json comparison_json(const MapComparison &c)
{
    return {{"both", c.both},
            {"neither", c.neither},
            {"only_geometric", c.only_reference},
            {"only_numeric", c.only_other},
            {"only_geometric_at_border", c.only_reference_border},
            {"only_numeric_at_border", c.only_other_border},
            {"farther_than_one_cell", c.far()}};
}

// Cells of a workspace grid and a map, overlap and clearance
json separation_json(const WorkspaceResult &ws, const InterferenceMap &m)
{
    const InterferenceFree f = interference_free(ws, m);
    return {{"interference_cells", f.interference_cells},
            {"overlap_cells", f.overlap_cells},
            {"overlap_m3", static_cast<double>(f.overlap_cells) * std::pow(m.grid_spec.cell, 3)},
            {"clearance_m", f.clearance_m}};
}

struct Layers {
    std::vector<Eigen::Vector2d> workspace, map, region, overlap_map, overlap_region;
};

// One cell row (axis `normal` at index `row`) or, row < 0, the projection along `normal`.
Layers section(const std::vector<unsigned char> &W, const InterferenceMap &map,
               const InterferenceMap &region, int normal, int row)
{
    const Eigen::Vector3i n = map.dims;
    const int a1 = normal == 0 ? 1 : 0, a2 = normal == 2 ? 1 : 2;
    Layers L;
    const double h = map.grid_spec.cell;
    for (int v = 0; v < n[a2]; v++) {
        for (int u = 0; u < n[a1]; u++) {
            bool w = false, x = false, g = false, o = false, og = false;
            const int r0 = row < 0 ? 0 : row, r1 = row < 0 ? n[normal] : row + 1;
            for (int r = r0; r < r1; r++) {
                Eigen::Vector3i c;
                c[normal] = r;
                c[a1] = u;
                c[a2] = v;
                const size_t idx = static_cast<size_t>(c.x()) +
                                   static_cast<size_t>(n.x()) *
                                       (static_cast<size_t>(c.y()) +
                                        static_cast<size_t>(n.y()) * static_cast<size_t>(c.z()));
                w = w || W[idx];
                x = x || map.grid[idx];
                g = g || region.grid[idx];
                o = o || (W[idx] && map.grid[idx]);
                og = og || (W[idx] && region.grid[idx]);
            }
            const Eigen::Vector2d p(map.grid_spec.box.min[a1] + (u + 0.5) * h,
                                    map.grid_spec.box.min[a2] + (v + 0.5) * h);
            if (x) {
                L.map.push_back(p);
            }
            if (g) {
                L.region.push_back(p);
            }
            if (w) {
                L.workspace.push_back(p);
            }
            if (o) {
                L.overlap_map.push_back(p);
            }
            if (og) {
                L.overlap_region.push_back(p);
            }
        }
    }
    return L;
}

std::string cell_plot(const Layers &L, const InterferenceMap &map, int normal,
                      const std::string &title)
{
    const int a1 = normal == 0 ? 1 : 0, a2 = normal == 2 ? 1 : 2;
    const char *names = "xyz";
    CellMap cm;
    cm.title = title;
    cm.xlabel = std::string(1, names[a1]) + " [m]";
    cm.ylabel = std::string(1, names[a2]) + " [m]";
    cm.cell = map.grid_spec.cell;
    cm.xmin = map.grid_spec.box.min[a1];
    cm.xmax = map.grid_spec.box.min[a1] + map.dims[a1] * cm.cell;
    cm.ymin = map.grid_spec.box.min[a2];
    cm.ymax = map.grid_spec.box.min[a2] + map.dims[a2] * cm.cell;
    cm.layers.push_back({"I, conservative map", "#f5b7b1", L.map});
    cm.layers.push_back({"I, Perreault region", "#c0392b", L.region});
    cm.layers.push_back({"W", "#27ae60", L.workspace});
    cm.layers.push_back({"W and I (map)", "#7f8c8d", L.overlap_map});
    cm.layers.push_back({"W and I (Perreault)", "#000000", L.overlap_region});
    return svg_cell_map(cm, 900, normal == 2 ? 660 : 540);
}

std::string fmt(double v, int prec = 3)
{
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", prec, v);
    return b;
}

} // namespace

int cmd_interference(const std::vector<std::string> &argv)
{
    const auto t_start = std::chrono::steady_clock::now();
    const Args args(argv,
                    {"orientation", "grid", "method", "fmin", "fmax", "diameter", "anchor-zone",
                     "region-yaw", "threads", "output"},
                    {"quiet", "help", "force"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");

    // Everything is validated before the computation: bad input writes no file.
    InterferenceSpec ispec;
    ispec.orientations = OrientationSet::parse(args.get_or("orientation", "yaw:360"));
    ispec.grid = parse_grid(args.get_or("grid", "0.05"), 1e-3);
    ispec.anchor_zone_m = args.number("anchor-zone", ispec.anchor_zone_m);
    ispec.threads = args.integer("threads", 1);
    const int region_yaw = args.integer("region-yaw", 36);
    if (region_yaw < 1 || region_yaw > 3600) {
        throw InputError("--region-yaw: expected 1 to 3600, found " + *args.get("region-yaw"));
    }
    WorkspaceSpec wspec;
    wspec.method = parse_method(args.get_or("method", "icf"));
    wspec.orientations = ispec.orientations;
    wspec.threads = ispec.threads;
    const std::string out = output_dir(args);
    OutputDir odir(out, "-o",
                   {"report.json", "interference.stl", "interference.ply", "free.stl", "free.ply",
                    "regions.stl", "regions.ply", "section-y0.json", "fig5-xz.svg", "fig5-xz.png",
                    "fig5-xz-lateral.svg", "fig5-xz-lateral.png", "fig5-xy.svg", "fig5-xy.png",
                    "regions.svg", "regions.png"},
                   {args.positionals()[0]});
    Robot robot = load_robot_with_limits(args, args.positionals()[0]);
    if (args.get("diameter")) {
        robot.cable_diameter_m = args.number("diameter", 0);
    }
    wspec.wrenches = WrenchSet::single(robot.wrench);
    GridSpec wgrid = ispec.grid;
    wgrid.early_exit = true;
    { // the spec, the grid and the method must be usable before any work starts
        check_spec(robot, ispec);
        PoseEvaluator probe(robot, wspec.method, wspec.dykstra);
        (void)probe;
        // four interference maps and the workspace; five grids and the points per cell
        refuse_huge_run(estimate_grid_run(robot, ispec.orientations, ispec.grid, 5, 5 + 2 * 24),
                        args.flag("force"), "--grid");
    }
    const bool quiet = args.flag("quiet");
    ispec.progress = progress_wanted(args);
    wspec.progress = ispec.progress;

    // the computation
    const InterferenceMap geo = geometric_interference_map(robot, ispec);
    const InterferenceMap num_centre = numeric_interference_map(robot, ispec, CellRule::centre);
    const InterferenceMap num_cell = numeric_interference_map(robot, ispec, CellRule::cell);
    Robot thin = robot; // the geometric model's cables, within rounding
    thin.cable_diameter_m = 1e-6;
    const InterferenceMap num_thin = numeric_interference_map(thin, ispec, CellRule::centre);
    const MapComparison cmp = compare_maps(geo, num_centre);
    const MapComparison cmp_thin = compare_maps(geo, num_thin);

    const WorkspaceResult ws = grid_workspace(robot, wspec, wgrid);
    const InterferenceFree fr = interference_free(ws, num_cell);
    auto t0 = std::chrono::steady_clock::now();
    const CableClearance cc =
        min_cable_clearance(robot, ws.points, ispec.orientations, ispec.threads);
    const double clearance_s = seconds_since(t0);

    t0 = std::chrono::steady_clock::now();
    std::vector<Eigen::Matrix3d> rots;
    for (int k = 0; k < region_yaw; k++) {
        rots.push_back(
            Eigen::AngleAxisd(-M_PI + 2 * M_PI * k / region_yaw, Eigen::Vector3d::UnitZ())
                .toRotationMatrix());
    }
    const Mesh regions = region_mesh(robot, rots, num_cell.grid_spec.box);
    const auto polys = region_section(robot, ispec.orientations, 1, 0.0, num_cell.grid_spec.box);
    const double regions_s = seconds_since(t0);

    // figures: the cell row touching y = 0 (or the frame's middle), the lateral view, z = 1.5
    const Eigen::Vector3i n = num_cell.dims;
    const double h = num_cell.grid_spec.cell;
    const Box &box = num_cell.grid_spec.box;
    auto row_at = [&](int axis, double value) {
        const int r = static_cast<int>(std::floor((value - box.min[axis]) / h));
        return std::max(0, std::min(n[axis] - 1, r));
    };
    const int jy =
        row_at(1, box.min.y() < 0 && box.max.y() > 0 ? -1e-9 : 0.5 * (box.min.y() + box.max.y()));
    const double y_row = box.min.y() + (jy + 0.5) * h;
    const int kz = row_at(2, fr.clearance_m >= 0 ? fr.clearance_workspace.z()
                                                 : 0.5 * (box.min.z() + box.max.z()));
    const double z_row = box.min.z() + (kz + 0.5) * h;
    const std::string who =
        robot.name + ", " + ispec.orientations.spec + ", " + method_name(wspec.method);
    const std::string svg_xz = cell_plot(section(ws.grid, num_cell, geo, 1, jy), num_cell, 1,
                                         "xz at y = " + fmt(y_row) + " m: " + who);
    const std::string svg_lat = cell_plot(section(ws.grid, num_cell, geo, 1, -1), num_cell, 1,
                                          "Fig. 5, lateral view (along y): " + who);
    const std::string svg_xy =
        cell_plot(section(ws.grid, num_cell, geo, 2, kz), num_cell, 2,
                  "xy at z = " + fmt(z_row) + " m (closest approach): " + who);

    // the triangles of eq. 8-9 for the region yaw angles, both sides drawn
    Mesh both = regions;
    for (const auto &t : regions.triangles) {
        both.triangles.emplace_back(t[0], t[2], t[1]);
    }
    const std::string svg_regions = svg_mesh_view(
        both, box,
        "Perreault triangles, " + std::to_string(region_yaw) + " yaw angles: " + robot.name);

    // report
    json pairs = json::array();
    long n_base = 0, n_plat = 0;
    for (size_t k = 0; k < geo.pairs.size(); k++) {
        const auto [i, j] = geo.pairs[k];
        const AnchorShare s = shared_anchor(robot, i, j);
        n_base += s == AnchorShare::base;
        n_plat += s == AnchorShare::platform;
        if (geo.pair_cells[k] == 0 && num_centre.pair_cells[k] == 0 &&
            num_cell.pair_cells[k] == 0) {
            continue;
        }
        pairs.push_back({{"cables", {i + 1, j + 1}},
                         {"shared_anchor", s == AnchorShare::none   ? "none"
                                           : s == AnchorShare::base ? "base"
                                                                    : "platform"},
                         {"geometric_cells", geo.pair_cells[k]},
                         {"numeric_centre_cells", num_centre.pair_cells[k]},
                         {"numeric_cell_cells", num_cell.pair_cells[k]}});
    }
    json arcs = json::array();
    for (const auto &a : yaw_arcs(ispec.orientations)) {
        arcs.push_back({{"yaw_lo_rad", a.lo},
                        {"yaw_hi_rad", a.hi},
                        {"full_turn", a.full_turn},
                        {"samples", a.samples.size()},
                        {"max_gap_rad", a.max_gap}});
    }
    json rep;
    rep["robot"] = {{"name", robot.name},
                    {"file", args.positionals()[0]},
                    {"cables", robot.cables.size()},
                    {"cable_diameter_m", robot.cable_diameter_m}};
    rep["settings"] = {{"orientations",
                        {{"spec", ispec.orientations.spec},
                         {"count", ispec.orientations.items.size()},
                         {"arcs", arcs}}},
                       {"grid",
                        {{"cell_m", h},
                         {"box", {{"min", vec(box.min)}, {"max", vec(box.max)}}},
                         {"dims", {n.x(), n.y(), n.z()}},
                         {"cells", num_cell.grid.size()}}},
                       {"workspace_method", method_name(wspec.method)},
                       {"anchor_zone_m", ispec.anchor_zone_m},
                       {"region_yaw", region_yaw},
                       {"threads", ispec.threads}};
    rep["pairs"] = {{"checked", geo.pairs.size()},
                    {"shared_base_anchor", n_base},
                    {"shared_platform_anchor", n_plat},
                    {"interfering", pairs}};
    rep["maps"] = {{"geometric", map_json(geo)},
                   {"numeric_centre", map_json(num_centre)},
                   {"numeric_cell", map_json(num_cell)},
                   {"numeric_centre_1um", map_json(num_thin)},
                   {"interference_map", "numeric_cell"}};
    rep["agreement"] = {{"reference", "geometric"},
                        {"numeric_centre", comparison_json(cmp)},
                        {"numeric_centre_1um", comparison_json(cmp_thin)}};
    rep["workspace"] = {{"method", method_name(wspec.method)},
                        {"cells", ws.feasible_points},
                        {"volume_m3", ws.volume_m3},
                        {"seconds", ws.seconds}};
    rep["interference_free"] = {{"map", "numeric_cell"},
                                {"workspace_cells", fr.workspace_cells},
                                {"interference_cells", fr.interference_cells},
                                {"overlap_cells", fr.overlap_cells},
                                {"free_cells", fr.free_cells},
                                {"workspace_m3", fr.workspace_m3},
                                {"interference_m3", fr.interference_m3},
                                {"free_m3", fr.free_m3},
                                {"clearance_m", fr.clearance_m},
                                {"clearance_workspace_cell_m", vec(fr.clearance_workspace)},
                                {"clearance_interference_cell_m", vec(fr.clearance_interference)}};
    rep["separation"] = {{"geometric", separation_json(ws, geo)},
                         {"numeric_centre", separation_json(ws, num_centre)},
                         {"numeric_cell", separation_json(ws, num_cell)}};
    json ccj = {{"distance_m", std::isfinite(cc.distance_m) ? json(cc.distance_m) : json(nullptr)},
                {"evaluations", cc.evaluations},
                {"seconds", clearance_s}};
    if (cc.i >= 0) {
        ccj["cables"] = {cc.i + 1, cc.j + 1};
        ccj["position_m"] = vec(cc.r);
        ccj["yaw_rad"] = cc.yaw;
    }
    rep["cable_clearance_in_workspace"] = ccj;
    const double interference_s =
        geo.seconds + num_centre.seconds + num_cell.seconds + num_thin.seconds;
    rep["timings"] = {{"geometric_s", geo.seconds},
                      {"numeric_centre_s", num_centre.seconds},
                      {"numeric_cell_s", num_cell.seconds},
                      {"numeric_centre_1um_s", num_thin.seconds},
                      {"interference_total_s", interference_s},
                      {"workspace_s", ws.seconds},
                      {"cable_clearance_s", clearance_s},
                      {"regions_s", regions_s}};
    json sec = json::array();
    for (const auto &p : polys) {
        json pts = json::array();
        for (const auto &q : p.points) {
            pts.push_back({q.x(), q.y()});
        }
        sec.push_back(
            {{"cables", {p.i + 1, p.j + 1}}, {"yaw_rad", {p.yaw_lo, p.yaw_hi}}, {"xz_m", pts}});
    }
    const json section_doc = {{"robot", robot.name},
                              {"plane", "y = 0"},
                              {"orientations", ispec.orientations.spec},
                              {"note", "quadrilaterals between the sections of each Perreault "
                                       "triangle at neighbouring yaw samples"},
                              {"polygons", sec}};

    // output
    const std::string dir = odir.stage();
    write_stl(dir + "interference.stl", fr.interference_mesh, robot.name + " interference map");
    write_ply(dir + "interference.ply", fr.interference_mesh);
    write_stl(dir + "free.stl", fr.free_mesh, robot.name + " interference-free workspace");
    write_ply(dir + "free.ply", fr.free_mesh);
    write_stl(dir + "regions.stl", regions, robot.name + " Perreault regions");
    write_ply(dir + "regions.ply", regions);
    write_file_atomic(dir + "section-y0.json", section_doc.dump() + "\n");
    write_svg_and_png(dir + "fig5-xz", svg_xz);
    write_svg_and_png(dir + "fig5-xz-lateral", svg_lat);
    write_svg_and_png(dir + "fig5-xy", svg_xy);
    write_svg_and_png(dir + "regions", svg_regions);
    rep["timings"]["total_s"] = seconds_since(t_start);
    write_file_atomic(dir + "report.json", rep.dump(2) + "\n");
    odir.commit();

    if (!quiet) {
        std::printf("%s: %zu pairs, %s: interference map %ld cells (%.3f m^3, conservative), "
                    "Perreault region %ld cells; workspace %.3f m^3, interference-free %.3f m^3, "
                    "overlap %ld cells, clearance %s m; interference %.2f s, workspace %.2f s\n",
                    robot.name.c_str(), geo.pairs.size(), ispec.orientations.spec.c_str(),
                    num_cell.cells_set, num_cell.volume_m3, geo.cells_set, ws.volume_m3, fr.free_m3,
                    fr.overlap_cells, fr.clearance_m < 0 ? "n/a" : fmt(fr.clearance_m).c_str(),
                    interference_s, ws.seconds);
    }
    return 0;
}

} // namespace endless::cli
