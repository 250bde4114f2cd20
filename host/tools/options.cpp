// Option parsing shared by the subcommands.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <unistd.h>

#include "cli.hpp"
#include "endless/host/error.hpp"

namespace endless::cli
{

double parse_number(const std::string &text, const std::string &what)
{
    errno = 0;
    char *end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || errno != 0 || !std::isfinite(v)) {
        throw InputError(what + ": expected a finite number, found '" + text + "'");
    }
    return v;
}

std::vector<std::string> split(const std::string &text, char sep)
{
    std::vector<std::string> out;
    std::string item;
    std::stringstream ss(text);
    while (std::getline(ss, item, sep)) {
        out.push_back(item);
    }
    if (!text.empty() && text.back() == sep) {
        out.push_back("");
    }
    return out;
}

std::vector<double> parse_numbers(const std::string &text, char sep, size_t n,
                                  const std::string &what)
{
    const auto parts = split(text, sep);
    if (parts.size() != n) {
        throw InputError(what + ": expected " + std::to_string(n) + " numbers separated by '" +
                         std::string(1, sep) + "', found '" + text + "'");
    }
    std::vector<double> out;
    for (const auto &p : parts) {
        out.push_back(parse_number(p, what));
    }
    return out;
}

GridSpec parse_grid(const std::string &text, double min_cell_m)
{
    GridSpec g;
    const std::string what = "--grid '" + text + "'";
    if (text.find('=') == std::string::npos) {
        g.cell = parse_number(text, what);
    } else {
        bool seen_cell = false, seen_box = false;
        for (const auto &part : split(text, ',')) {
            const size_t eq = part.find('=');
            const std::string key = eq == std::string::npos ? part : part.substr(0, eq);
            const std::string value = eq == std::string::npos ? "" : part.substr(eq + 1);
            if (key == "cell" && eq != std::string::npos && !seen_cell) {
                g.cell = parse_number(value, what + ": cell");
                seen_cell = true;
            } else if (key == "box" && eq != std::string::npos && !seen_box) {
                const auto b = parse_numbers(value, ':', 6, what + ": box");
                g.box.min = Eigen::Vector3d(b[0], b[1], b[2]);
                g.box.max = Eigen::Vector3d(b[3], b[4], b[5]);
                if (!(g.box.min.array() < g.box.max.array()).all()) {
                    throw InputError(what + ": box: expected X0 < X1, Y0 < Y1, Z0 < Z1");
                }
                seen_box = true;
            } else {
                throw InputError(what +
                                 ": expected CELL or cell=CELL[,box=X0:Y0:Z0:X1:Y1:Z1], found '" +
                                 part + "'");
            }
        }
        if (!seen_cell) {
            throw InputError(what + ": cell=CELL is required");
        }
    }
    if (!(g.cell >= min_cell_m && g.cell <= 100)) {
        std::ostringstream s;
        s << what << ": expected a cell size in [" << min_cell_m << ", 100] m";
        throw InputError(s.str());
    }
    return g;
}

Wrench parse_wrench(const std::string &text, const std::string &what)
{
    const auto v = parse_numbers(text, ',', 6, what);
    Wrench w;
    for (int k = 0; k < 6; k++) {
        w[k] = v[static_cast<size_t>(k)];
    }
    return w;
}

std::string output_dir(const Args &args)
{
    const auto out = args.get("output");
    if (!out || out->empty()) {
        throw InputError("expected -o DIR (output directory)");
    }
    return *out;
}

Robot load_robot_with_limits(const Args &args, const std::string &path)
{
    Robot robot = load_robot(path);
    if (args.get("fmin") || args.get("fmax")) {
        for (auto &c : robot.cables) {
            c.f_min = args.number("fmin", c.f_min);
            c.f_max = args.number("fmax", c.f_max);
        }
        try {
            (void)robot.model();
        } catch (const InputError &e) {
            throw InputError(std::string("--fmin/--fmax: ") + e.what());
        }
    }
    return robot;
}

void certify_options(const Args &args, bool certify, int &depth, long &evals,
                     const std::vector<std::string> &also_certify_only)
{
    if (!certify) {
        std::vector<std::string> names = {"certify-depth", "certify-evals"};
        names.insert(names.end(), also_certify_only.begin(), also_certify_only.end());
        for (const std::string &opt : names) {
            if (args.get(opt)) {
                throw InputError("--" + opt + " applies to --certify only");
            }
        }
        return;
    }
    depth = args.integer("certify-depth", depth);
    if (depth < 0 || depth > 10) {
        throw InputError("--certify-depth: expected 0 to 10, found " + *args.get("certify-depth"));
    }
    const int e = args.integer("certify-evals", static_cast<int>(std::min(evals, 2000000000L)));
    if (e < 1) {
        throw InputError("--certify-evals: expected an integer >= 1, found " +
                         *args.get("certify-evals"));
    }
    evals = e;
}

} // namespace endless::cli
