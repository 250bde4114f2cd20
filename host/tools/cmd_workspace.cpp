// endless workspace: total-orientation (or inclusion) workspace of a robot, hull or grid.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <system_error>
#include <unistd.h>

#include "cli.hpp"
#include "endless/host/certify.hpp"
#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/output.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"
#include "endless/model.h"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless workspace ROBOT.json (--hull [SPEC] | --grid SPEC) -o DIR [OPTIONS]\n"
    "\n"
    "Total-orientation workspace (every orientation of the set feasible) or inclusion\n"
    "workspace (at least one), by the hull method or on a grid (docs/workspace.md).\n"
    "\n"
    "  --hull SPEC          hull method; SPEC: comma-separated, every key optional:\n"
    "                       depth=D (3; 4*4^D+2 rays), tol=T (1e-4 m, bisection accuracy),\n"
    "                       center=X:Y:Z (0:0:1.5 m, must be in the workspace),\n"
    "                       radius=R (0: rays end at the frame box) ('--hull=' for defaults)\n"
    "  --grid SPEC          grid of cell centres; SPEC: CELL (m), or "
    "cell=CELL[,box=X0:Y0:Z0:X1:Y1:Z1]\n"
    "                       (box default: the robot's frame)\n"
    "  --orientation SPEC   constant | rpy:R,P,Y | yaw:N | range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N\n"
    "                       (angles 90deg, 1.5708rad or plain radians, within 4 pi;\n"
    "                       default yaw:360, a full turn)\n"
    "  --method M           cf | icf | dykstra | exact | nearest (default icf)\n"
    "  --criterion C        total | inclusion (default total)\n"
    "  --min-stiffness K    also: the smallest translational platform stiffness at the\n"
    "                       distribution >= K [N/m] at each orientation tested (every cable\n"
    "                       needs ea_n; docs/cable-model.md)\n"
    "  --max-sag S          also: every cable with a mass per length sags <= S [m]\n"
    "  --fmin N, --fmax N   override every cable's force limits [N]\n"
    "  --wrench W           applied wrench fx,fy,fz,mx,my,mz [N, N m] (default: the robot's)\n"
    "  --wrench-box LO:HI   a box of wrenches, LO and HI six comma-separated numbers each\n"
    "  --dykstra-tol T      Dykstra tolerance [N] (default 1e-6)\n"
    "  --dykstra-iter N     Dykstra iteration cap (default 5000)\n"
    "  --threads N          worker threads (default 1)\n"
    "  -o DIR               output directory (created if missing): report.json, mesh.stl,\n"
    "                       mesh.ply and, for a grid, points.csv; every file written atomically\n"
    "  --certify            with --grid: the certified three-valued map instead (every pose of a\n"
    "                       cell proved feasible at every yaw of the set's interval, yaw:N = the\n"
    "                       full turn; exact capacity margins; docs/workspace.md): report.json,\n"
    "                       certified.u8 (one byte per cell, x fastest: 0 outside, 1 inside,\n"
    "                       2 undecided), witnesses.csv, points.csv (the inside cells)\n"
    "  --certify-depth D    octant splits of a cell at most (default 2)\n"
    "  --certify-evals N    capacity margins per cell at most, then undecided (default 20000)\n"
    "  --force              run a grid the estimate refuses (over 1e10 pose evaluations\n"
    "                       or 8 GiB; docs/output.md)\n"
    "  --quiet              no progress and no summary\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 ok, 2 bad input (one line on stderr, no file written), 1 other failure.\n";

Eigen::Vector3d vec3(const std::vector<double> &v)
{
    return {v[0], v[1], v[2]};
}

HullSpec parse_hull(const std::string &text)
{
    HullSpec h;
    const std::string what = "--hull '" + text + "'";
    if (text.empty() || text == "default") {
        return h;
    }
    bool seen[4] = {false, false, false, false};
    for (const auto &part : split(text, ',')) {
        const size_t eq = part.find('=');
        if (eq == std::string::npos) {
            throw InputError(what + ": expected key=value (depth, tol, center, radius), found '" +
                             part + "'");
        }
        const std::string key = part.substr(0, eq), value = part.substr(eq + 1);
        const int idx = key == "depth"    ? 0
                        : key == "tol"    ? 1
                        : key == "center" ? 2
                        : key == "radius" ? 3
                                          : -1;
        if (idx < 0) {
            throw InputError(what + ": unknown key '" + key +
                             "' (expected depth, tol, center, radius)");
        }
        if (seen[idx]) {
            throw InputError(what + ": '" + key + "' given twice");
        }
        seen[idx] = true;
        if (idx == 0) {
            const double d = parse_number(value, what + ": depth");
            if (d != std::floor(d) || d < 0 || d > 8) {
                throw InputError(what + ": depth: expected an integer in [0, 8], found '" + value +
                                 "'");
            }
            h.depth = static_cast<int>(d);
        } else if (idx == 1) {
            h.tolerance = parse_number(value, what + ": tol");
            if (!(h.tolerance >= 1e-9 && h.tolerance <= 1.0)) {
                throw InputError(what + ": tol: expected a length in [1e-9, 1] m, found '" + value +
                                 "'");
            }
        } else if (idx == 2) {
            h.center = vec3(parse_numbers(value, ':', 3, what + ": center"));
        } else {
            h.max_radius = parse_number(value, what + ": radius");
            if (!(h.max_radius >= 0 && h.max_radius <= ENDLESS_MODEL_MAX_COORD_M)) {
                throw InputError(what + ": radius: expected a length in [0, " +
                                 std::to_string(ENDLESS_MODEL_MAX_COORD_M) + "] m, found " +
                                 short_value(value));
            }
        }
    }
    return h;
}

} // namespace

int cmd_workspace(const std::vector<std::string> &argv)
{
    const Args args(argv,
                    {"orientation", "method", "fmin", "fmax", "hull", "grid", "criterion", "wrench",
                     "wrench-box", "dykstra-tol", "dykstra-iter", "threads", "output",
                     "certify-depth", "certify-evals", "min-stiffness", "max-sag"},
                    {"quiet", "help", "force", "certify"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");

    // Everything is validated before the computation: bad input writes no file.
    WorkspaceSpec spec;
    spec.method = parse_method(args.get_or("method", "icf"));
    spec.orientations = OrientationSet::parse(args.get_or("orientation", "yaw:360"));
    const std::string crit = args.get_or("criterion", "total");
    if (crit == "total") {
        spec.criterion = Criterion::total;
    } else if (crit == "inclusion") {
        spec.criterion = Criterion::inclusion;
    } else {
        throw InputError("--criterion: expected total or inclusion, found '" + crit + "'");
    }
    spec.min_stiffness_npm = args.number("min-stiffness", 0.0);
    if (args.get("min-stiffness") &&
        !(spec.min_stiffness_npm > 0 && spec.min_stiffness_npm <= 1e12)) {
        throw InputError("--min-stiffness: expected a stiffness in (0, 1e12] N/m, found " +
                         *args.get("min-stiffness"));
    }
    spec.max_sag_m = args.number("max-sag", 0.0);
    if (args.get("max-sag") && !(spec.max_sag_m > 0 && spec.max_sag_m <= 100)) {
        throw InputError("--max-sag: expected a sag in (0, 100] m, found " + *args.get("max-sag"));
    }
    spec.threads = args.integer("threads", 1);
    if (spec.threads < 1 || spec.threads > 1024) {
        throw InputError("--threads: expected 1 to 1024, found " + *args.get("threads"));
    }
    spec.dykstra.tolerance = args.number("dykstra-tol", spec.dykstra.tolerance);
    if (!(spec.dykstra.tolerance > 0)) {
        throw InputError("--dykstra-tol: expected a number > 0, found " + *args.get("dykstra-tol"));
    }
    spec.dykstra.max_iterations = args.integer("dykstra-iter", spec.dykstra.max_iterations);
    if (spec.dykstra.max_iterations < 1) {
        throw InputError("--dykstra-iter: expected an integer >= 1, found " +
                         *args.get("dykstra-iter"));
    }
    for (const char *opt : {"dykstra-tol", "dykstra-iter"}) {
        if (args.get(opt) && spec.method != Method::dykstra) {
            throw InputError(std::string("--") + opt + " applies to --method dykstra only, not " +
                             method_name(spec.method));
        }
    }
    const bool hull = args.get("hull").has_value(), grid = args.get("grid").has_value();
    if (hull == grid) {
        throw InputError(hull ? "--hull and --grid exclude each other"
                              : "expected --hull SPEC or --grid SPEC (see --help)");
    }
    HullSpec hs;
    GridSpec gs;
    if (hull) {
        hs = parse_hull(*args.get("hull"));
    } else {
        gs = parse_grid(*args.get("grid"), 1e-4);
    }
    if (args.get("wrench") && args.get("wrench-box")) {
        throw InputError("--wrench and --wrench-box exclude each other");
    }
    const bool certify = args.flag("certify");
    if (certify) {
        if (!grid) {
            throw InputError("--certify needs --grid (a certified map is a grid of cells)");
        }
        for (const char *opt :
             {"method", "criterion", "dykstra-tol", "dykstra-iter", "min-stiffness", "max-sag"}) {
            if (args.get(opt)) {
                throw InputError(std::string("--") + opt +
                                 " does not apply to --certify (exact margins, total criterion)");
            }
        }
    }
    CertifySpec cs;
    certify_options(args, certify, cs.max_depth, cs.max_evaluations);
    const std::string out = output_dir(args);
    OutputDir odir(
        out, "-o",
        certify
            ? std::vector<std::string>{"report.json", "certified.u8", "witnesses.csv", "points.csv"}
            : std::vector<std::string>{"report.json", "mesh.stl", "mesh.ply", "points.csv"},
        {args.positionals()[0]});
    Robot robot = load_robot_with_limits(args, args.positionals()[0]);
    spec.wrenches = WrenchSet::single(robot.wrench);
    if (auto w = args.get("wrench")) {
        spec.wrenches = WrenchSet::single(parse_wrench(*w, "--wrench"));
    } else if (auto wb = args.get("wrench-box")) {
        const auto parts = split(*wb, ':');
        if (parts.size() != 2) {
            throw InputError(
                "--wrench-box: expected LO:HI (six comma-separated numbers each), found '" + *wb +
                "'");
        }
        spec.wrenches.lo = parse_wrench(parts[0], "--wrench-box LO");
        spec.wrenches.hi = parse_wrench(parts[1], "--wrench-box HI");
        for (int k = 0; k < 6; k++) {
            if (spec.wrenches.lo[k] > spec.wrenches.hi[k]) {
                throw InputError("--wrench-box: expected LO <= HI in every component");
            }
        }
    }
    if (hull && hs.max_radius == 0 && !robot.frame.contains(hs.center)) {
        std::ostringstream s;
        s << "--hull: centre (" << hs.center.x() << "," << hs.center.y() << "," << hs.center.z()
          << ") is outside the frame box of " << robot.name;
        throw InputError(s.str());
    }
    { // the method must be usable with these options before any work starts
        PoseEvaluator probe(robot, spec.method, spec.dykstra);
        (void)probe;
    }
    if (grid) { // a grid cell, a box vector and a point per cell, at most
        refuse_huge_run(estimate_grid_run(robot, spec.orientations, gs, 1, 1 + 2 * 24),
                        args.flag("force"), "--grid");
    }
    spec.progress = progress_wanted(args);
    if (certify) {
        cs.cell = gs.cell;
        cs.box = gs.box;
        cs.yaw = YawSet::from(spec.orientations);
        cs.wrenches = spec.wrenches;
        cs.threads = spec.threads;
        cs.progress = spec.progress;
        const CertifiedMap map = certify_workspace(robot, cs);
        const std::string dir = odir.stage();
        write_certified(dir, robot, spec.orientations.spec, cs, map);
        odir.commit();
        if (!args.flag("quiet")) {
            const double v = map.cell * map.cell * map.cell;
            std::printf("%s: certified map, %s: inside %ld (%.4f m^3), outside %ld, undecided %ld "
                        "(%.4f m^3) of %zu cells of %g m\n",
                        robot.name.c_str(), spec.orientations.spec.c_str(), map.inside,
                        map.inside * v, map.outside, map.undecided, map.undecided * v,
                        map.state.size(), map.cell);
            std::printf("time %.3f s wall, %.3f s CPU, %d thread%s; %ld margins; -> %s\n",
                        map.seconds, map.cpu_seconds, map.threads, map.threads == 1 ? "" : "s",
                        map.evaluations, out.c_str());
        }
        return 0;
    }

    const WorkspaceResult res =
        hull ? hull_workspace(robot, spec, hs) : grid_workspace(robot, spec, gs);

    const std::string dir = odir.stage();
    write_stl(dir + "mesh.stl", res.mesh,
              robot.name + " " + res.method_used + " " + method_name(spec.method));
    write_ply(dir + "mesh.ply", res.mesh);
    if (grid) {
        write_points_csv(dir + "points.csv", res.points);
    }
    write_file_atomic(dir + "report.json", workspace_report_json(robot, spec, res));
    odir.commit();

    if (!args.flag("quiet")) {
        std::printf("%s: %s workspace, %s, %s (%zu orientations): volume %.4f m^3",
                    robot.name.c_str(),
                    spec.criterion == Criterion::total ? "total-orientation" : "inclusion",
                    method_name(spec.method), spec.orientations.spec.c_str(),
                    spec.orientations.items.size(), res.volume_m3);
        if (hull) {
            std::printf(" (hull depth %d, %zu vertices, tol %g m)\n", hs.depth,
                        res.mesh.vertices.size(), hs.tolerance);
        } else {
            std::printf(" (grid %g m, %ld of %zu cells)\n", res.grid_spec.cell, res.feasible_points,
                        res.grid.size());
        }
        std::printf("time %.3f s wall, %.3f s CPU, %d thread%s; %ld evaluations; -> %s\n",
                    res.seconds, res.cpu_seconds, res.threads, res.threads == 1 ? "" : "s",
                    res.evaluations, out.c_str());
        if (res.dykstra_nonconverged > 0) {
            std::printf("dykstra: %ld evaluations did not converge (counted infeasible)\n",
                        res.dykstra_nonconverged);
        }
    }
    return 0;
}

} // namespace endless::cli
