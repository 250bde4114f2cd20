// endless design: the design families, one design's robot file and score, and the table of
// docs/design.md from the stored robot files (the search itself: python -m endless.design).
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "endless/host/design.hpp"
#include "endless/host/error.hpp"
#include "endless/host/outfile.hpp"
#include "endless/host/robot.hpp"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless design families\n"
    "       endless design robot FAMILY X1,X2,... [--fmin N] [--fmax N] [--mass KG] [-o FILE]\n"
    "       endless design evaluate ROBOT.json [SETTINGS] [--mass KG]\n"
    "       endless design --reproduce [SETTINGS] [--mass KG] [--robots DIR] [-o FILE]\n"
    "\n"
    "Design synthesis (docs/design.md). families: every family with its parameters and bounds.\n"
    "robot: the robot file of one design. evaluate: the objective of one robot file as one JSON\n"
    "line: total-orientation workspace of the full turn (capacity margin > 0 at every yaw\n"
    "sample, the exact method), the cells of it in the conservative interference map of the\n"
    "whole turn, the best worst-case capacity margin. --reproduce: the table of docs/design.md\n"
    "for the robot files z9, z12, z12-interference, design-8, design-7 of DIR (those present),\n"
    "without and with gravity for the mass.\n"
    "\n"
    "  SETTINGS      --cell 0.2 (m)  --yaw 24 (angles of the turn)  --no-interference\n"
    "                --no-critical-yaw (only the yaw:N samples, as endless workspace)\n"
    "                (--reproduce: --cell 0.2 --yaw 360)\n"
    "  --mass KG     evaluate: the platform's weight replaces the robot's wrench;\n"
    "                --reproduce: the mass of the gravity columns (default 0.5)\n"
    "  --fmin/--fmax force limits of every cable [N] (1, 10)\n"
    "  --robots DIR  where the robot files are (default robots)\n"
    "  -o FILE       output file, written atomically; '-' or no -o: standard output\n"
    "\n"
    "The search (CMA-ES, evaluations on Dask): python -m endless.design --help.\n"
    "Exit status: 0 ok, 2 bad input (one line on stderr, nothing written), 1 other failure.\n";

DesignSettings settings(const Args &args, double cell, int yaw)
{
    DesignSettings s;
    s.cell = args.number("cell", cell);
    s.yaw = args.integer("yaw", yaw);
    s.interference = !args.flag("no-interference");
    s.critical_yaw = !args.flag("no-critical-yaw");
    if (!(s.cell >= 0.01 && s.cell <= 1.0)) {
        throw InputError("--cell: expected 0.01 .. 1 m, found " + *args.get("cell"));
    }
    if (s.yaw < 1 || s.yaw > 3600) {
        throw InputError("--yaw: expected 1 .. 3600 angles, found " + *args.get("yaw"));
    }
    return s;
}

double mass(const Args &args, double fallback)
{
    const double m = args.number("mass", fallback);
    if (!(m >= 0 && m <= 1000)) {
        throw InputError("--mass: expected 0 .. 1000 kg, found " + *args.get("mass"));
    }
    return m;
}

void set_weight(Robot &r, double mass_kg)
{
    r.platform_mass_kg = mass_kg;
    r.wrench = Wrench::Zero();
    r.wrench[2] = -9.81 * mass_kg;
}

nlohmann::json score_json(const Robot &r, const DesignSettings &st, const DesignScore &s)
{
    nlohmann::json j = nlohmann::json::parse(design_score_json(s));
    j["robot"] = r.name;
    j["cables"] = r.cables.size();
    j["cell_m"] = st.cell;
    j["yaw"] = st.yaw;
    j["critical_yaw"] = st.critical_yaw;
    j["wrench"] = std::vector<double>(r.wrench.data(), r.wrench.data() + 6);
    return j;
}

std::string fixed(double v, int digits)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

std::string general(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
}

int families()
{
    for (const auto &name : design_family_names()) {
        const DesignFamily f = parse_family(name);
        const auto n = f.names();
        const auto lo = f.lower(), hi = f.upper();
        std::printf("%s (m = %d):", name.c_str(), f.cables());
        for (size_t k = 0; k < n.size(); k++) {
            std::printf(" %s [%g, %g]", n[k].c_str(), lo[k], hi[k]);
        }
        std::printf("\n");
    }
    return 0;
}

int reproduce(const Args &args)
{
    const DesignSettings st = settings(args, 0.2, 360);
    const double m = mass(args, 0.5);
    const std::string dir = args.get_or("robots", "robots");
    const OutputFile out(args.get_or("output", "-"), "-o");
    std::ostringstream t;
    t << "| robot | m | W [m³] | W per cable [m³] | W ∩ I [m³] | best worst-case margin [N] | W, "
      << fixed(m, 2) << " kg [m³] | margin, " << fixed(m, 2) << " kg [N] | CPU [s] |\n"
      << "|---|---|---|---|---|---|---|---|---|\n";
    int rows = 0;
    for (const char *name : {"z9", "z12", "z12-interference", "design-8", "design-7"}) {
        const std::string path = dir + "/" + name + ".json";
        if (!std::ifstream(path)) {
            continue;
        }
        Robot r = load_robot(path);
        set_weight(r, 0.0);
        const DesignScore a = evaluate_design(r, st);
        Robot g = r;
        set_weight(g, m);
        DesignSettings sg = st;
        sg.interference = false; // the map does not depend on the wrench
        const DesignScore b = evaluate_design(g, sg);
        t << "| " << name << " | " << r.cables.size() << " | " << fixed(a.workspace_m3, 3) << " | "
          << fixed(a.workspace_m3 / static_cast<double>(r.cables.size()), 3) << " | "
          << (st.interference ? fixed(a.overlap_m3, 3) : std::string("-")) << " | "
          << general(a.best_margin) << " | " << fixed(b.workspace_m3, 3) << " | "
          << general(b.best_margin) << " | " << fixed(a.cpu_seconds + b.cpu_seconds, 1) << " |\n";
        rows++;
    }
    if (rows == 0) {
        throw InputError("--robots " + dir +
                         ": none of z9, z12, z12-interference, design-8, "
                         "design-7 (.json) found");
    }
    t << "\nGrid " << st.cell << " m over each robot's frame, yaw:" << st.yaw
      << " (the full turn) and the critical yaws, exact method, f as in each robot file; W ∩ "
         "I: cells of W whose centre is in the interference map of the whole turn (centre "
         "rule, continuous in yaw).\n";
    out.write(t.str());
    return 0;
}

} // namespace

int cmd_design(const std::vector<std::string> &argv)
{
    const Args args(argv, {"cell", "yaw", "mass", "fmin", "fmax", "robots", "output"},
                    {"help", "reproduce", "no-interference", "no-critical-yaw"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    if (args.flag("reproduce")) {
        args.require_positionals(0, "no positional argument with --reproduce");
        return reproduce(args);
    }
    if (args.positionals().empty()) {
        throw InputError("expected families, robot FAMILY X1,X2,..., evaluate ROBOT.json or "
                         "--reproduce (see --help)");
    }
    const std::string what = args.positionals()[0];
    if (what == "families") {
        args.require_positionals(1, "families alone");
        return families();
    }
    if (what == "robot") {
        args.require_positionals(3, "robot FAMILY X1,X2,...");
        const DesignFamily f = parse_family(args.positionals()[1]);
        const std::vector<double> x =
            parse_numbers(args.positionals()[2], ',', f.names().size(), "parameters");
        const double f_min = args.number("fmin", 1.0), f_max = args.number("fmax", 10.0);
        const OutputFile out(args.get_or("output", "-"), "-o");
        out.write(robot_to_json(design_robot(f, x, f_min, f_max, mass(args, 0.0))));
        return 0;
    }
    if (what == "evaluate") {
        args.require_positionals(2, "evaluate ROBOT.json");
        const DesignSettings st = settings(args, 0.2, 24);
        Robot r = load_robot(args.positionals()[1]);
        if (args.get("mass")) {
            set_weight(r, mass(args, 0.0));
        }
        std::printf("%s\n", score_json(r, st, evaluate_design(r, st)).dump().c_str());
        return 0;
    }
    throw InputError("unknown design command '" + what +
                     "' (expected families, robot, evaluate or --reproduce)");
}

} // namespace endless::cli
