// endless forces: the force distribution at one position for every orientation of a set
// (the paper's Fig. 3: a full yaw turn at r = (0, 0, 1.5) m).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <system_error>
#include <unistd.h>
#include <vector>

#include "cli.hpp"
#include "endless/forces.h"
#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/output.hpp"
#include "endless/host/plot.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/sag.hpp"
#include "endless/kinematics.h"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless forces ROBOT.json --at X,Y,Z -o DIR [OPTIONS]\n"
    "\n"
    "Force distribution at the position X,Y,Z [m] for every orientation of a set, by default\n"
    "a full yaw turn (the paper's Fig. 3). Writes DIR/forces.csv (one row per orientation)\n"
    "and DIR/forces.svg, DIR/forces.png (forces over the yaw angle, the force band shaded,\n"
    "infeasible orientations marked), then prints a summary (docs/plots.md).\n"
    "\n"
    "  --at X,Y,Z           platform position [m] (required)\n"
    "  --orientation SPEC   constant | rpy:R,P,Y | yaw:N | range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N\n"
    "                       (angles 90deg, 1.5708rad or plain radians, within 4 pi;\n"
    "                       default yaw:360, a full turn)\n"
    "  --method M           cf | icf | dykstra | exact | nearest (default icf)\n"
    "  --fmin N, --fmax N   override every cable's force limits [N]\n"
    "  --wrench W           applied wrench fx,fy,fz,mx,my,mz [N, N m] (default: the robot's)\n"
    "  -o DIR               output directory (created if missing); files written atomically\n"
    "  --quiet              no progress and no summary\n"
    "  --help               this text\n"
    "\n"
    "CSV columns: index, roll_rad, pitch_rad, yaw_rad, feasible (1/0), f1_N..fm_N,\n"
    "residual_N (max |A^T f + w|, N or N m); forces and residual are empty where no\n"
    "distribution was found. A robot with mass per length (mass_per_m_kg) adds\n"
    "sag1_m..sagm_m: each cable's sag [m] by the elastic catenary for its force (empty\n"
    "without mass, force or distribution; inf where no catenary holds that force).\n"
    "\n"
    "Exit status: 0 every orientation feasible, 1 some are not (or another failure),\n"
    "2 bad input (one line on stderr, no file written).\n";

std::string g(double v, int digits = 10)
{
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    return buf;
}

struct Row {
    Orientation o;
    PoseResult res;
    double residual = std::numeric_limits<double>::quiet_NaN();
};

// max |A^T f + w| of a distribution, recomputed with the core's own check rather than
// trusted from the method that produced it.
double residual_of(const endless_model_f64_t &model, endless_data_f64_t &data,
                   const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w,
                   const Eigen::VectorXd &f)
{
    endless_pose_f64_t pose;
    for (int k = 0; k < 3; k++) {
        pose.r[k] = r[k];
        for (int j = 0; j < 3; j++) {
            pose.R[3 * k + j] = R(k, j);
        }
    }
    endless_fd_check_f64_t check{};
    if (f.size() != model.m || endless_ik_f64(&model, &pose, &data) != ENDLESS_OK) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    const endless_status_t st = endless_fd_verify_f64(&model, &data, w.data(), f.data(),
                                                      std::numeric_limits<double>::max(), &check);
    return st == ENDLESS_OK || st == ENDLESS_E_INFEASIBLE
               ? check.residual
               : std::numeric_limits<double>::quiet_NaN();
}

// The sag of every cable at every orientation with forces (Irvine's elastic catenary between
// the platform anchor and the leave point, docs/cable-model.md): one vector of m per row, NaN
// where none was computed (no forces, no mass or no force on the cable), +inf where no
// catenary exists for the force.
std::vector<std::vector<double>> sag_rows(const Robot &robot, const Eigen::Vector3d &r,
                                          const std::vector<Orientation> &items,
                                          const std::vector<Row> &rows)
{
    const size_t m = robot.cables.size();
    std::vector<std::vector<double>> out(
        rows.size(), std::vector<double>(m, std::numeric_limits<double>::quiet_NaN()));
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t data;
    if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK) {
        return out;
    }
    for (size_t k = 0; k < rows.size(); k++) {
        const auto &f = rows[k].res.forces;
        if (!rows[k].res.feasible || f.size() != static_cast<Eigen::Index>(m)) {
            continue;
        }
        const Eigen::Matrix3d R = items[k].R();
        endless_pose_f64_t pose;
        for (int a = 0; a < 3; a++) {
            pose.r[a] = r[a];
            for (int b = 0; b < 3; b++) {
                pose.R[3 * a + b] = R(a, b);
            }
        }
        if (endless_ik_f64(&model, &pose, &data) != ENDLESS_OK) {
            continue;
        }
        const std::vector<double> sag = cable_sags(robot, r, data, f);
        for (size_t i = 0; i < m; i++) {
            // a cable without mass (or force) stays NaN: no sag computed
            if (robot.cables[i].mass_per_m_kg > 0 && f[static_cast<Eigen::Index>(i)] > 0) {
                out[k][i] = sag[i];
            }
        }
    }
    return out;
}

// Largest sag per cable over the rows (NaN where no row has one).
std::vector<double> max_sag(const std::vector<std::vector<double>> &sags, size_t m)
{
    std::vector<double> out(m, std::numeric_limits<double>::quiet_NaN());
    for (const auto &row : sags) {
        for (size_t i = 0; i < m; i++) {
            if (!std::isnan(row[i])) {
                out[i] = std::isnan(out[i]) ? row[i] : std::max(out[i], row[i]);
            }
        }
    }
    return out;
}

} // namespace

int cmd_forces(const std::vector<std::string> &argv)
{
    const Args args(argv, {"at", "orientation", "method", "fmin", "fmax", "wrench", "output"},
                    {"quiet", "help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");

    // Everything is validated before the computation: bad input writes no file.
    const auto at = args.get("at");
    if (!at) {
        throw InputError("expected --at X,Y,Z (platform position in m)");
    }
    const auto p = parse_list(*at, 3, "--at");
    const Eigen::Vector3d r(p[0], p[1], p[2]);
    const Method method = parse_method(args.get_or("method", "icf"));
    const OrientationSet set = OrientationSet::parse(args.get_or("orientation", "yaw:360"));
    if (set.items.size() > 1000000) {
        throw InputError("--orientation " + short_value(set.spec) + ": " +
                         std::to_string(set.items.size()) +
                         " orientations, expected at most 1e6 for one position");
    }
    const std::string out = output_dir(args);
    OutputDir odir(out, "-o", {"forces.csv", "forces.svg", "forces.png"}, {args.positionals()[0]});
    Robot robot = load_robot_with_limits(args, args.positionals()[0]);
    Wrench w = robot.wrench;
    if (auto ws = args.get("wrench")) {
        w = parse_wrench(*ws, "--wrench");
    }
    const size_t m = robot.cables.size();
    const size_t n = set.items.size();
    const bool progress =
        progress_wanted(args) && isatty(STDERR_FILENO) != 0; // a short run: the bar only
    const bool quiet = args.flag("quiet");

    PoseEvaluator ev(robot, method);
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t data;
    if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK) {
        throw InputError(args.positionals()[0] + ": robot model rejected by the core");
    }
    std::vector<Row> rows(n);
    const size_t step = std::max<size_t>(1, n / 100);
    for (size_t k = 0; k < n; k++) {
        rows[k].o = set.items[k];
        const Eigen::Matrix3d R = set.items[k].R();
        rows[k].res = ev.evaluate(r, R, w);
        if (rows[k].res.feasible && rows[k].res.forces.size() == static_cast<Eigen::Index>(m)) {
            rows[k].residual = residual_of(model, data, r, R, w, rows[k].res.forces);
        }
        if (progress && (k % step == 0 || k + 1 == n)) {
            std::fprintf(stderr, "\rforces: %zu / %zu orientations", k + 1, n);
        }
    }
    if (progress) {
        std::fprintf(stderr, "\r%*s\r", 40, "");
    }

    // statistics
    size_t feasible = 0, without_forces = 0;
    double fmin_all = std::numeric_limits<double>::infinity(), fmax_all = -fmin_all;
    size_t fmin_k = 0, fmax_k = 0, fmin_i = 0, fmax_i = 0;
    std::vector<double> lo(m, std::numeric_limits<double>::infinity()), hi(m, -lo[0]);
    std::vector<size_t> infeasible;
    double worst_residual = 0;
    for (size_t k = 0; k < n; k++) {
        const auto &res = rows[k].res;
        if (!res.feasible) {
            infeasible.push_back(k);
            continue;
        }
        feasible++;
        if (res.forces.size() != static_cast<Eigen::Index>(m)) {
            without_forces++;
            continue;
        }
        worst_residual = std::max(worst_residual, rows[k].residual);
        for (size_t i = 0; i < m; i++) {
            const double f = res.forces[static_cast<Eigen::Index>(i)];
            lo[i] = std::min(lo[i], f);
            hi[i] = std::max(hi[i], f);
            if (f < fmin_all) {
                fmin_all = f;
                fmin_k = k;
                fmin_i = i;
            }
            if (f > fmax_all) {
                fmax_all = f;
                fmax_k = k;
                fmax_i = i;
            }
        }
    }

    // Yaw on the x axis when only yaw varies, in increasing order (yaw:N, rpy, constant,
    // range over yaw alone); otherwise the orientation index.
    bool yaw_axis = true;
    for (size_t k = 0; k < n; k++) {
        if (set.items[k].roll != 0 || set.items[k].pitch != 0 ||
            (k > 0 && !(set.items[k].yaw > set.items[k - 1].yaw))) {
            yaw_axis = false;
        }
    }
    const double deg = 180.0 / 3.14159265358979323846;
    auto xval = [&](size_t k) {
        return yaw_axis ? set.items[k].yaw * deg : static_cast<double>(k);
    };
    // printed angles in the unit of the spec (plain numbers: radians), as the CSV's columns
    auto where = [&](size_t k) {
        return yaw_axis ? "yaw " + set.format_angle(set.items[k].yaw)
                        : "orientation " + std::to_string(k);
    };

    double band_lo = std::numeric_limits<double>::infinity(), band_hi = -band_lo;
    for (const auto &c : robot.cables) {
        band_lo = std::min(band_lo, c.f_min);
        band_hi = std::max(band_hi, c.f_max);
    }
    LinePlot plot;
    const bool full_turn = set.spec.compare(0, 4, "yaw:") == 0;
    plot.title = robot.name + ": cable forces " +
                 (full_turn ? "over a full turn" : "over the orientation set");
    {
        std::ostringstream s;
        s << "r = (" << g(r.x(), 6) << ", " << g(r.y(), 6) << ", " << g(r.z(), 6) << ") m,  "
          << set.spec << ",  method " << method_name(method) << ",  " << feasible << " / " << n
          << " orientations feasible";
        if (w.norm() > 0) {
            s << ",  w = (";
            for (int k = 0; k < 6; k++) {
                s << (k ? ", " : "") << g(w[k], 4);
            }
            s << ")";
        }
        plot.subtitle = s.str();
    }
    plot.xlabel =
        yaw_axis ? "yaw angle \xCF\x86 [\xC2\xB0]" : "orientation index (" + set.spec + ")";
    plot.ylabel = "cable force [N]";
    plot.band_lo = band_lo;
    plot.band_hi = band_hi;
    plot.band_label = "limits [" + g(band_lo, 6) + ", " + g(band_hi, 6) + "] N";
    if (yaw_axis && n > 1 && xval(n - 1) - xval(0) >= 90) {
        plot.xstep = 45;
        plot.xmin = std::floor(xval(0) / 45 + 1e-9) * 45;
        plot.xmax = std::ceil(xval(n - 1) / 45 - 1e-9) * 45;
    }
    for (size_t i = 0; i < m; i++) {
        Series s;
        s.label = "f" + std::to_string(i + 1);
        for (size_t k = 0; k < n; k++) {
            const auto &res = rows[k].res;
            s.x.push_back(xval(k));
            s.y.push_back(res.forces.size() == static_cast<Eigen::Index>(m)
                              ? res.forces[static_cast<Eigen::Index>(i)]
                              : std::numeric_limits<double>::quiet_NaN());
        }
        plot.series.push_back(std::move(s));
    }
    for (size_t k : infeasible) {
        plot.marks.push_back(xval(k));
    }
    plot.mark_width = n > 1 ? std::fabs(xval(n - 1) - xval(0)) / static_cast<double>(n - 1) : 0;
    plot.marks_label = "infeasible (" + std::to_string(infeasible.size()) + ")";
    const std::string svg = svg_line_plot(plot, 1000, 540);

    bool massive = false;
    for (const auto &c : robot.cables) {
        massive = massive || c.mass_per_m_kg > 0;
    }
    const std::vector<std::vector<double>> sags =
        massive ? sag_rows(robot, r, set.items, rows) : std::vector<std::vector<double>>();
    std::ostringstream csv;
    csv << "index,roll_rad,pitch_rad,yaw_rad,feasible";
    for (size_t i = 0; i < m; i++) {
        csv << ",f" << i + 1 << "_N";
    }
    csv << ",residual_N";
    for (size_t i = 0; massive && i < m; i++) {
        csv << ",sag" << i + 1 << "_m";
    }
    csv << "\n";
    for (size_t k = 0; k < n; k++) {
        const auto &row = rows[k];
        const bool have = row.res.forces.size() == static_cast<Eigen::Index>(m);
        csv << k << "," << g(row.o.roll, 17) << "," << g(row.o.pitch, 17) << "," << g(row.o.yaw, 17)
            << "," << (row.res.feasible ? 1 : 0);
        for (size_t i = 0; i < m; i++) {
            csv << ",";
            if (have) {
                csv << g(row.res.forces[static_cast<Eigen::Index>(i)], 12);
            }
        }
        csv << ",";
        if (have && std::isfinite(row.residual)) {
            csv << g(row.residual, 4);
        }
        for (size_t i = 0; massive && i < m; i++) {
            const double s = sags[k][i];
            csv << "," << (std::isnan(s) ? std::string() : std::isinf(s) ? "inf" : g(s, 8));
        }
        csv << "\n";
    }

    {
        const std::string staged = odir.stage();
        write_file_atomic(staged + "forces.csv", csv.str());
        write_svg_and_png(staged + "forces", svg);
        odir.commit();
    }
    const std::string dir = out + (out.back() == '/' ? "" : "/");

    if (!quiet) {
        std::printf("%s at (%s, %s, %s) m, %s (%zu orientations), method %s, f in [%s, %s] N\n",
                    robot.name.c_str(), g(r.x(), 6).c_str(), g(r.y(), 6).c_str(),
                    g(r.z(), 6).c_str(), set.spec.c_str(), n, method_name(method),
                    g(band_lo, 6).c_str(), g(band_hi, 6).c_str());
        std::printf("feasible: %zu / %zu orientations\n", feasible, n);
        if (without_forces > 0) {
            std::printf("  %zu of them feasible by the facet test without a force vector\n",
                        without_forces);
        }
        if (std::isfinite(fmin_all)) {
            std::printf("force: min %.4f N (f%zu, %s), max %.4f N (f%zu, %s); "
                        "max residual %.2g\n",
                        fmin_all, fmin_i + 1, where(fmin_k).c_str(), fmax_all, fmax_i + 1,
                        where(fmax_k).c_str(), worst_residual);
            std::printf("per cable [N]:");
            for (size_t i = 0; i < m; i++) {
                if (i % 4 == 0) {
                    std::printf("\n ");
                }
                if (std::isfinite(lo[i])) {
                    std::printf("  f%-2zu %6.3f .. %6.3f", i + 1, lo[i], hi[i]);
                } else {
                    std::printf("  f%-2zu       --       ", i + 1);
                }
            }
            std::printf("\n");
            if (massive) {
                const std::vector<double> sag = max_sag(sags, m);
                std::printf("largest sag per cable over the orientations [mm]:");
                for (size_t i = 0; i < m; i++) {
                    if (i % 6 == 0) {
                        std::printf("\n ");
                    }
                    if (std::isfinite(sag[i])) {
                        std::printf("  s%-2zu %7.2f", i + 1, 1e3 * sag[i]);
                    } else if (std::isinf(sag[i])) {
                        std::printf("  s%-2zu unknown", i + 1);
                    } else {
                        std::printf("  s%-2zu      --", i + 1);
                    }
                }
                std::printf("\n");
            }
        }
        std::printf("-> %sforces.csv, %sforces.svg, %sforces.png\n", dir.c_str(), dir.c_str(),
                    dir.c_str());
    }
    if (!infeasible.empty()) {
        std::fprintf(stderr,
                     "endless forces: not feasible at %zu of %zu orientations (first: %s)\n",
                     infeasible.size(), n, where(infeasible[0]).c_str());
        return 1;
    }
    return 0;
}

} // namespace endless::cli
