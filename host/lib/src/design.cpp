// Design families and the design objective (design.hpp, docs/design.md).
#include "endless/host/design.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/interference.hpp"
#include "endless/host/orientation.hpp"

namespace endless
{

namespace
{

constexpr double k_half_side = 2.0; // the frame [-2, 2]^2 x [0, 3] m
constexpr double k_top = 3.0;
constexpr double k_gravity = 9.81;
constexpr double k_two_pi = 6.283185307179586;

// perimeter coordinate s (any real, taken mod 4) -> point of the square's boundary
Eigen::Vector2d perimeter_point(double s)
{
    static const Eigen::Vector2d corner[4] = {{k_half_side, k_half_side},
                                              {-k_half_side, k_half_side},
                                              {-k_half_side, -k_half_side},
                                              {k_half_side, -k_half_side}};
    s = std::fmod(s, 4.0);
    if (s < 0) {
        s += 4.0;
    }
    const int k = std::min(3, static_cast<int>(std::floor(s)));
    const double t = s - k;
    return corner[k] + t * (corner[(k + 1) % 4] - corner[k]);
}

// CPU time of the calling thread: a Dask worker runs several evaluations at once
double thread_cpu()
{
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

} // namespace

std::vector<std::string> DesignFamily::names() const
{
    std::vector<std::string> n = {"hB", "rP", "HP", "hP_frac"};
    static const char *layer[3] = {"top", "mid", "bot"};
    for (int l = 0; l < 3; l++) {
        if (symmetric) {
            n.push_back(std::string("s0_") + layer[l]);
        } else {
            for (int k = 0; k < layers[l]; k++) {
                n.push_back(std::string("s_") + layer[l] + std::to_string(k + 1));
            }
        }
    }
    return n;
}

std::vector<double> DesignFamily::lower() const
{
    std::vector<double> lo = {0.3, 0.05, 0.15, 0.05};
    lo.resize(names().size(), 0.0);
    return lo;
}

std::vector<double> DesignFamily::upper() const
{
    std::vector<double> hi = {2.7, 0.6, 0.9, 0.95};
    for (int l = 0; l < 3; l++) {
        if (symmetric) {
            hi.push_back(4.0 / layers[l]); // the phase repeats after one spacing
        } else {
            hi.insert(hi.end(), static_cast<size_t>(layers[l]), 4.0);
        }
    }
    return hi;
}

DesignFamily parse_family(const std::string &name)
{
    DesignFamily f;
    f.name = name;
    const auto bad = [&]() {
        return InputError("family: expected L<top><middle><bottom>-sym or -asym with 1 to 4 "
                          "cables per layer and 6 to 12 in all (e.g. L332-sym), found '" +
                          name.substr(0, 40) + "'");
    };
    if (name.size() < 8 || name[0] != 'L' || name[4] != '-') {
        throw bad();
    }
    for (int l = 0; l < 3; l++) {
        const char c = name[1 + static_cast<size_t>(l)];
        if (c < '1' || c > '4') {
            throw bad();
        }
        f.layers[l] = c - '0';
    }
    const std::string variant = name.substr(5);
    if (variant == "sym") {
        f.symmetric = true;
    } else if (variant == "asym") {
        f.symmetric = false;
    } else {
        throw bad();
    }
    if (f.cables() < 6 || f.cables() > 12) {
        throw bad();
    }
    return f;
}

std::vector<std::string> design_family_names()
{
    std::vector<std::string> out;
    for (const char *l : {"L332", "L323", "L233", "L422", "L242", "L224", "L322", "L232", "L223",
                          "L331", "L313", "L133"}) {
        out.push_back(std::string(l) + "-sym");
        out.push_back(std::string(l) + "-asym");
    }
    return out;
}

Robot design_robot(const DesignFamily &family, const std::vector<double> &x, double f_min,
                   double f_max, double mass_kg)
{
    const std::vector<std::string> names = family.names();
    const std::vector<double> lo = family.lower(), hi = family.upper();
    if (x.size() != names.size()) {
        std::ostringstream s;
        s << family.name << ": expected " << names.size() << " parameters, found " << x.size();
        throw InputError(s.str());
    }
    for (size_t k = 0; k < x.size(); k++) {
        if (!std::isfinite(x[k]) || x[k] < lo[k] || x[k] > hi[k]) {
            std::ostringstream s;
            s << family.name << ": parameter " << names[k] << " = " << x[k] << ": expected "
              << lo[k] << " .. " << hi[k];
            throw InputError(s.str());
        }
    }
    if (!(std::isfinite(mass_kg) && mass_kg >= 0)) {
        throw InputError("mass: expected a finite number >= 0 kg");
    }
    const double hB = x[0], rP = x[1], HP = x[2], hP = x[3] * x[2];
    const double zb[3] = {k_top, hB, 0.0};
    const Eigen::Vector3d bp[3] = {{rP, 0, HP}, {0, 0, hP}, {0, 0, 0}};
    Robot r;
    r.name = "design-" + family.name;
    size_t p = 4;
    for (int l = 0; l < 3; l++) {
        const double s0 = family.symmetric ? x[p++] : 0.0;
        for (int k = 0; k < family.layers[l]; k++) {
            const double s = family.symmetric ? s0 + 4.0 * k / family.layers[l] : x[p++];
            const Eigen::Vector2d a = perimeter_point(s);
            Cable c;
            c.base = Eigen::Vector3d(a.x(), a.y(), zb[l]);
            c.platform = bp[l];
            c.f_min = f_min;
            c.f_max = f_max;
            r.cables.push_back(c);
        }
    }
    r.platform_mass_kg = mass_kg;
    r.wrench = Wrench::Zero();
    r.wrench[2] = -k_gravity * mass_kg;
    assign_buses(r);
    r.frame.min = Eigen::Vector3d(-k_half_side, -k_half_side, 0);
    r.frame.max = Eigen::Vector3d(k_half_side, k_half_side, k_top);
    (void)r.model(); // validates the limits and anchors
    return r;
}

std::vector<double> critical_yaws(const Robot &robot)
{
    double psi = 0;
    bool off_axis = false;
    for (const auto &c : robot.cables) {
        if (std::hypot(c.platform.x(), c.platform.y()) > 1e-12) {
            psi = std::atan2(c.platform.y(), c.platform.x());
            off_axis = true;
            break;
        }
    }
    std::vector<double> out;
    if (!off_axis) {
        return out;
    }
    const size_t m = robot.cables.size();
    for (size_t i = 0; i < m; i++) {
        for (size_t j = i + 1; j < m; j++) {
            const auto &a = robot.cables[i], &b = robot.cables[j];
            const Eigen::Vector3d d = b.base - a.base;
            if ((a.platform - b.platform).norm() > 1e-12 || std::hypot(d.x(), d.y()) < 1e-12) {
                continue;
            }
            const double phi = std::atan2(d.y(), d.x()) - psi;
            for (double f : {phi, phi + k_two_pi / 2}) {
                out.push_back(std::remainder(f, k_two_pi));
            }
        }
    }
    return out;
}

DesignScore evaluate_design(const Robot &robot, const DesignSettings &settings)
{
    const double cpu0 = thread_cpu();
    if (!(std::isfinite(settings.cell) && settings.cell >= 0.005 && settings.cell <= 100)) {
        throw InputError("design cell: expected 0.005 .. 100 m");
    }
    if (settings.yaw < 1 || settings.yaw > 100000) {
        throw InputError("design yaw: expected 1 .. 100000 angles");
    }
    GridSpec grid;
    grid.cell = settings.cell;
    grid.box = settings.box;
    if (grid.box.min.isZero() && grid.box.max.isZero()) {
        grid.box = robot.frame;
    }
    Eigen::Vector3i n;
    for (int a = 0; a < 3; a++) {
        const double c = std::floor((grid.box.max[a] - grid.box.min[a]) / grid.cell + 1e-9);
        if (!(c >= 1 && c <= 2000)) {
            throw InputError("design grid: expected 1 .. 2000 cells along each axis");
        }
        n[a] = static_cast<int>(c);
    }
    const OrientationSet turn = OrientationSet::parse("yaw:" + std::to_string(settings.yaw));
    std::vector<Eigen::Matrix3d> rot;
    for (const auto &o : turn.items) {
        rot.push_back(o.R());
    }
    if (settings.critical_yaw) {
        for (double phi : critical_yaws(robot)) {
            Orientation o;
            o.yaw = phi;
            rot.push_back(o.R());
        }
    }
    InterferenceMap map;
    if (settings.interference) {
        InterferenceSpec is;
        is.orientations = turn;
        is.grid = grid;
        is.anchor_zone_m = settings.anchor_zone_m;
        check_spec(robot, is);
        map = numeric_interference_map(robot, is, CellRule::centre);
    }

    PoseEvaluator ev(robot, Method::exact);
    DesignScore s;
    s.cells = static_cast<long>(n.x()) * n.y() * n.z();
    s.best_margin = -std::numeric_limits<double>::infinity();
    const size_t K = rot.size();
    size_t start = 0; // the yaw that decided the previous cell: tried first
    long idx = 0;
    for (int k = 0; k < n.z(); k++) {
        for (int j = 0; j < n.y(); j++) {
            for (int i = 0; i < n.x(); i++, idx++) {
                const Eigen::Vector3d r =
                    grid.box.min +
                    (Eigen::Vector3d(i, j, k) + Eigen::Vector3d::Constant(0.5)) * grid.cell;
                const double limit = std::min(0.0, s.best_margin);
                double worst = std::numeric_limits<double>::infinity();
                for (size_t t = 0; t < K; t++) {
                    const size_t q = (start + t) % K;
                    double m = ev.capacity_margin(r, rot[q], robot.wrench);
                    s.margins++;
                    if (!std::isfinite(m)) {
                        m = -std::numeric_limits<double>::infinity(); // no kinematics
                    }
                    if (m < worst) {
                        worst = m;
                        if (worst < limit) {
                            start = q;
                            break;
                        }
                    }
                }
                if (worst > s.best_margin) {
                    s.best_margin = worst;
                    s.best_at = r;
                }
                if (worst > 0) {
                    s.workspace_cells++;
                    if (settings.interference && map.grid[static_cast<size_t>(idx)]) {
                        s.overlap_cells++;
                    }
                }
            }
        }
    }
    s.interference_cells = settings.interference ? map.cells_set : 0;
    const double cell3 = grid.cell * grid.cell * grid.cell;
    s.workspace_m3 = static_cast<double>(s.workspace_cells) * cell3;
    s.overlap_m3 = static_cast<double>(s.overlap_cells) * cell3;
    s.free_m3 = s.workspace_m3 - s.overlap_m3;
    s.cpu_seconds = thread_cpu() - cpu0;
    return s;
}

std::string design_score_json(const DesignScore &s)
{
    nlohmann::json j;
    j["cells"] = s.cells;
    j["workspace_cells"] = s.workspace_cells;
    j["interference_cells"] = s.interference_cells;
    j["overlap_cells"] = s.overlap_cells;
    j["workspace_m3"] = s.workspace_m3;
    j["free_m3"] = s.free_m3;
    j["overlap_m3"] = s.overlap_m3;
    j["best_margin_n"] = s.best_margin;
    j["best_at"] = {s.best_at.x(), s.best_at.y(), s.best_at.z()};
    j["margins"] = s.margins;
    j["cpu_seconds"] = s.cpu_seconds;
    return j.dump();
}

} // namespace endless
