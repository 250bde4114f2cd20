// endless robot: write a robot description of the paper's families, or check one.
#include <algorithm>
#include <cstdio>
#include <sstream>
#include <string>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/outfile.hpp"
#include "endless/host/robot.hpp"
#include "endless/model.h"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless robot z9|z12 [GEOMETRY] [--fmin N] [--fmax N] [--name NAME] [-o FILE]\n"
    "       endless robot cube8 [--fmin N] [--fmax N] [--name NAME] [-o FILE]\n"
    "       endless robot check FILE\n"
    "\n"
    "Writes the robot description (docs/robot-format.md) of one of the paper's families\n"
    "(Table 1), or loads FILE, checks it and prints a one-line summary.\n"
    "\n"
    "  z9, z12       endless Z9 (9 cables) / Z12 (12 cables) of the paper's Table 1\n"
    "  cube8         an 8-cable robot of crossed type (fixed geometry: no GEOMETRY options)\n"
    "  GEOMETRY      lengths in m, the paper's values by default:\n"
    "                --rB 2  base radius        --rP 0.3  platform radius\n"
    "                --HB 3  upper base layer   --hB 2    middle base layer (0 < hB < HB)\n"
    "                --HP 0.5 upper platform    --hP 0.3  middle platform (0 < hP < HP)\n"
    "  --fmin N      minimum cable force of every cable [N] (default 1)\n"
    "  --fmax N      maximum cable force of every cable [N] (default 10)\n"
    "  --name NAME   robot name (default endless-z9, endless-z12, cube8)\n"
    "  -o FILE       output file, written atomically; '-' or no -o: standard output\n"
    "\n"
    "Exit status: 0 ok, 2 bad input (one line on stderr, no file written), 1 other failure.\n";

const char *const k_geometry[] = {"rB", "rP", "HB", "hB", "HP", "hP"};

std::string fmt(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

double length(const Args &args, const char *name, double fallback)
{
    const double v = args.number(name, fallback);
    if (!(v > 0 && v <= ENDLESS_MODEL_MAX_COORD_M)) {
        throw InputError(std::string("--") + name + ": expected a length in (0, " +
                         std::to_string(ENDLESS_MODEL_MAX_COORD_M) + "] m, found " +
                         *args.get(name));
    }
    return v;
}

// The layer heights must be ordered: hB in (0, HB), hP in (0, HP).
void check_below(const char *low, double lo, const char *high, double hi)
{
    if (!(lo < hi)) {
        throw InputError(std::string("--") + low + ": expected a height below " + high + " = " +
                         fmt(hi) + " m, found " + fmt(lo));
    }
}

std::string option_name(const std::string &opt)
{
    return opt == "output" ? "-o" : "--" + opt;
}

void forces(const Args &args, double &f_min, double &f_max)
{
    f_min = args.number("fmin", 1.0);
    f_max = args.number("fmax", 10.0);
    if (f_min < 0) {
        throw InputError("--fmin: expected a force >= 0 N, found " + *args.get("fmin"));
    }
    if (!(f_max >= f_min + 1e-3 && f_max <= ENDLESS_MODEL_MAX_FORCE_N)) {
        throw InputError("--fmax: expected a force in [fmin + 0.001, " +
                         std::to_string(ENDLESS_MODEL_MAX_FORCE_N) +
                         "] N with fmin = " + fmt(f_min) + ", found " + fmt(f_max));
    }
}

int check(const Args &args)
{
    args.require_positionals(2, "check FILE");
    const std::string &path = args.positionals()[1];
    const Robot r = load_robot(path);
    double lo_min = r.cables[0].f_min, hi_min = lo_min;
    double lo_max = r.cables[0].f_max, hi_max = lo_max;
    for (const auto &c : r.cables) {
        lo_min = std::min(lo_min, c.f_min);
        hi_min = std::max(hi_min, c.f_min);
        lo_max = std::min(lo_max, c.f_max);
        hi_max = std::max(hi_max, c.f_max);
    }
    std::ostringstream s;
    s << path << ": " << r.name << ", " << r.cables.size() << " cables on " << r.buses.size()
      << (r.buses.size() == 1 ? " bus" : " buses") << ", frame [" << fmt(r.frame.min.x()) << ", "
      << fmt(r.frame.max.x()) << "] x [" << fmt(r.frame.min.y()) << ", " << fmt(r.frame.max.y())
      << "] x [" << fmt(r.frame.min.z()) << ", " << fmt(r.frame.max.z()) << "] m, ";
    if (lo_min == hi_min && lo_max == hi_max) {
        s << "f in [" << fmt(lo_min) << ", " << fmt(lo_max) << "] N";
    } else {
        s << "f_min in [" << fmt(lo_min) << ", " << fmt(hi_min) << "] N, f_max in [" << fmt(lo_max)
          << ", " << fmt(hi_max) << "] N";
    }
    std::printf("%s\n", s.str().c_str());
    return 0;
}

} // namespace

int cmd_robot(const std::vector<std::string> &argv)
{
    const Args args(argv, {"rB", "rP", "HB", "hB", "HP", "hP", "fmin", "fmax", "name", "output"},
                    {"help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    if (args.positionals().empty()) {
        throw InputError("expected a robot family (z9, z12, cube8) or 'check FILE' (see --help)");
    }
    const std::string family = args.positionals()[0];
    if (family == "check") {
        for (const char *opt :
             {"rB", "rP", "HB", "hB", "HP", "hP", "fmin", "fmax", "name", "output"}) {
            if (args.get(opt)) {
                throw InputError(option_name(opt) + " does not apply to check (see --help)");
            }
        }
        return check(args);
    }
    if (family != "z9" && family != "z12" && family != "cube8") {
        throw InputError("unknown robot family '" + family +
                         "' (expected z9, z12, cube8 or check)");
    }
    args.require_positionals(1, "one robot family");
    const OutputFile out(args.get_or("output", "-"), "-o");

    double f_min = 0, f_max = 0;
    forces(args, f_min, f_max);
    Robot robot;
    if (family == "cube8") {
        for (const char *opt : k_geometry) {
            if (args.get(opt)) {
                throw InputError(std::string("--") + opt +
                                 " does not apply to cube8 (its geometry is fixed; see --help)");
            }
        }
        robot = make_cube8(f_min, f_max);
    } else {
        ZParams p;
        p.rB = length(args, "rB", p.rB);
        p.rP = length(args, "rP", p.rP);
        p.HB = length(args, "HB", p.HB);
        p.hB = length(args, "hB", p.hB);
        p.HP = length(args, "HP", p.HP);
        p.hP = length(args, "hP", p.hP);
        check_below("hB", p.hB, "HB", p.HB);
        check_below("hP", p.hP, "HP", p.HP);
        p.f_min = f_min;
        p.f_max = f_max;
        robot = family == "z9" ? make_z9(p) : make_z12(p);
    }
    if (auto name = args.get("name")) {
        check_robot_name(*name, "--name");
        robot.name = *name;
    }

    out.write(robot_to_json(robot));
    return 0;
}

} // namespace endless::cli
