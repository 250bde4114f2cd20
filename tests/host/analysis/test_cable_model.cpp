// The cable model of the host library and CLI (docs/cable-model.md): the robot file's pulley
// and ea_n fields, the platform stiffness against central differences of the cables' wrench at
// fixed unstretched lengths, and `endless kinematics` / `endless stiffness`.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/sag.hpp"
#include "endless/host/stiffness.hpp"
#include "endless/host/workspace.hpp"
#include "endless/kinematics.h"

namespace fs = std::filesystem;
using endless::InputError;
using endless::Robot;

namespace
{

const std::string k_src = ENDLESS_SOURCE_DIR;
const std::string k_cli = ENDLESS_CLI;
const std::string k_robot = k_src + "/robots/z12-cable.json";

endless_pose_f64_t make_pose(double x, double y, double z, double roll, double pitch, double yaw)
{
    endless_pose_f64_t p;
    p.r[0] = x;
    p.r[1] = y;
    p.r[2] = z;
    (void)endless_rot_from_rpy_f64(roll, pitch, yaw, p.R);
    return p;
}

// the cables' wrench A^T f at pose p for fixed unstretched lengths l0 (f = EA (l - l0) / l0)
endless::Vector6d cable_wrench(const Robot &robot, const endless_model_f64_t &model,
                               const endless_pose_f64_t &p, const Eigen::VectorXd &l0)
{
    endless_data_f64_t d;
    (void)endless_data_init_f64(&model, &d, nullptr);
    if (endless_ik_f64(&model, &p, &d) != ENDLESS_OK) {
        throw std::runtime_error("ik failed");
    }
    endless::Vector6d w = endless::Vector6d::Zero();
    for (int i = 0; i < model.m; i++) {
        const double ea = robot.cables[static_cast<size_t>(i)].ea_n;
        const double f = ea * (d.length[i] - l0[i]) / l0[i];
        for (int k = 0; k < 6; k++) {
            w[k] += f * d.at[k][i];
        }
    }
    return w;
}

// dx = [dr; dtheta]: translation, then a rotation about the world axes (R -> Rot(theta) R)
endless_pose_f64_t displaced(const endless_pose_f64_t &p0, int k, double h)
{
    endless_pose_f64_t p = p0;
    if (k < 3) {
        p.r[k] += h;
        return p;
    }
    double rr[9];
    (void)endless_rot_from_rpy_f64(k == 3 ? h : 0, k == 4 ? h : 0, k == 5 ? h : 0, rr);
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            double s = 0;
            for (int j = 0; j < 3; j++) {
                s += rr[3 * r + j] * p0.R[3 * j + c];
            }
            p.R[3 * r + c] = s;
        }
    }
    return p;
}

void stiffness_fd(const Robot &robot, const char *what)
{
    const endless_model_f64_t model = robot.model();
    const std::array<std::array<double, 6>, 4> poses = {{{0, 0, 1.5, 0, 0, 0},
                                                         {0.4, -0.3, 1.2, 0.1, -0.2, 0.7},
                                                         {-1.0, 0.8, 2.2, 0, 0, 2.5},
                                                         {0.2, 0.5, 0.6, -0.3, 0.2, -1.0}}};
    for (const auto &ps : poses) {
        const endless_pose_f64_t p0 = make_pose(ps[0], ps[1], ps[2], ps[3], ps[4], ps[5]);
        endless_data_f64_t d;
        CHECK(endless_data_init_f64(&model, &d, nullptr) == ENDLESS_OK);
        CHECK(endless_ik_f64(&model, &p0, &d) == ENDLESS_OK);
        // forces that are not in equilibrium on purpose: the geometric term holds for any f
        Eigen::VectorXd f(model.m);
        for (int i = 0; i < model.m; i++) {
            f[i] = 2.0 + 0.7 * i;
        }
        const endless::Stiffness s = endless::platform_stiffness(robot, model, p0, d, f);
        const endless::Matrix6d K = s.total();
        const double h = 1e-6;
        double worst = 0, scale = 0;
        for (int k = 0; k < 6; k++) {
            const endless::Vector6d wp =
                cable_wrench(robot, model, displaced(p0, k, h), s.unstretched_m);
            const endless::Vector6d wm =
                cable_wrench(robot, model, displaced(p0, k, -h), s.unstretched_m);
            const endless::Vector6d col = -(wp - wm) / (2 * h);
            worst = std::max(worst, (col - K.col(k)).cwiseAbs().maxCoeff());
            scale = std::max(scale, K.col(k).cwiseAbs().maxCoeff());
        }
        // the cables' forces at x0 are f: the unstretched lengths reproduce them
        const endless::Vector6d w0 = cable_wrench(robot, model, p0, s.unstretched_m);
        endless::Vector6d want = endless::Vector6d::Zero();
        for (int i = 0; i < model.m; i++) {
            for (int k = 0; k < 6; k++) {
                want[k] += f[i] * d.at[k][i];
            }
        }
        CHECK_MSG((w0 - want).cwiseAbs().maxCoeff() < 1e-8, std::string(what) + ": forces");
        CHECK_MSG(worst < 1e-5 * scale, std::string(what) + ": K against differences, worst " +
                                            std::to_string(worst) + " of " + std::to_string(scale));
        // the geometric term matters: without it the check would fail
        const double geo = s.geometric.cwiseAbs().maxCoeff();
        CHECK_MSG(geo > 1e3 * worst, std::string(what) + ": geometric term " + std::to_string(geo));
    }
}

void test_stiffness()
{
    const Robot robot = endless::load_robot(k_robot);
    stiffness_fd(robot, "pulleys");
    Robot plain = robot;
    for (auto &c : plain.cables) {
        c.pulley = false;
    }
    stiffness_fd(plain, "no pulleys");
    // l0 = l / (1 + f / EA): 4 m at 10 N on EA = 20 kN is 2.0 mm longer than l0
    CHECK(std::fabs(4.0 - endless::unstretched_length(4.0, 10.0, 2e4) - 4.0 * 10 / 20010) < 1e-15);
    CHECK(endless::unstretched_length(4.0, 10.0, 0.0) == 4.0);
    CHECK_THROWS(InputError, endless::unstretched_length(4.0, -1.0, 2e4), "force >= 0");
    Robot rigid = robot;
    rigid.cables[3].ea_n = 0;
    const endless_model_f64_t model = rigid.model();
    endless_data_f64_t d;
    (void)endless_data_init_f64(&model, &d, nullptr);
    const endless_pose_f64_t p = make_pose(0, 0, 1.5, 0, 0, 0);
    (void)endless_ik_f64(&model, &p, &d);
    CHECK_THROWS(InputError,
                 endless::platform_stiffness(rigid, model, p, d, Eigen::VectorXd::Ones(12)),
                 "cables[3].ea_n");
}

// Independent of the closed form: the statics give the tension (H, V0 + w s) along the
// unstretched arc s, and the cable's shape follows from dr/ds = T/|T| (1 + |T|/EA),
// integrated by RK4 from the platform anchor.
struct Rk4Sag {
    double x = 0, z = 0, sag = 0; // the end point and the largest distance from the chord
};
Rk4Sag rk4_sag(const endless::Catenary &c, double dx, double dz, double w, double ea)
{
    const int n = 4000;
    const double h = c.l0_m / n;
    auto rhs = [&](double s, double &vx, double &vz) {
        const double tx = c.h_n, tz = c.v0_n + w * s, t = std::hypot(tx, tz);
        const double stretch = 1.0 + (ea > 0 ? t / ea : 0.0);
        vx = tx / t * stretch;
        vz = tz / t * stretch;
    };
    double x = 0, z = 0, sag = 0;
    const double nx = -dz / std::hypot(dx, dz), nz = dx / std::hypot(dx, dz);
    for (int j = 0; j < n; j++) {
        const double s = j * h;
        double k1x, k1z, k2x, k2z, k3x, k3z, k4x, k4z;
        rhs(s, k1x, k1z);
        rhs(s + h / 2, k2x, k2z);
        rhs(s + h / 2, k3x, k3z);
        rhs(s + h, k4x, k4z);
        x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
        z += h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z);
        sag = std::max(sag, std::fabs(x * nx + z * nz));
    }
    return Rk4Sag{x, z, sag};
}

void sag_case(double dx, double dz, double f, double w, double ea)
{
    const endless::Catenary c = endless::solve_catenary(dx, dz, f, w, ea);
    const Rk4Sag k = rk4_sag(c, dx, dz, w, ea);
    const double x = k.x, z = k.z, sag = k.sag;
    const std::string what =
        "sag dx " + std::to_string(dx) + " dz " + std::to_string(dz) + " f " + std::to_string(f);
    CHECK_MSG(std::fabs(x - dx) < 1e-9 && std::fabs(z - dz) < 1e-9, what + ": end point");
    CHECK_MSG(std::fabs(sag - c.sag_m) < 1e-7,
              what + ": sag " + std::to_string(c.sag_m) + " against " + std::to_string(sag));
    CHECK_MSG(std::fabs(std::hypot(c.h_n, c.v0_n) - f) < 1e-9 * f, what + ": tension");
}

void test_sag()
{
    const double w = 9.81 * 0.0015; // the 1.5 g/m
    sag_case(4.0, 0.0, 1.0, w, 2e4);
    sag_case(2.8, 1.5, 1.0, w, 2e4);
    sag_case(2.8, -1.5, 10.0, w, 2e4);
    sag_case(0.5, 3.0, 2.0, w, 0.0);
    sag_case(3.0, 0.3, 1.0, 0.3, 1e3); // a deep catenary: the cable weighs 0.9 N
    // the figure: 1 N over 4 m sags about 3 cm (parabola w L^2 / (8 H) = 2.94 cm)
    const endless::Catenary c = endless::solve_catenary(4.0, 0.0, 1.0, w, 2e4);
    CHECK_MSG(std::fabs(c.sag_m - w * 16 / 8) < 0.02 * c.sag_m,
              "sag of 4 m at 1 N: " + std::to_string(c.sag_m));
    CHECK_THROWS(InputError, endless::solve_catenary(-1, 0, 1, w, 0), "dx >= 0");
    CHECK_THROWS(InputError, endless::solve_catenary(1, 0, 0, w, 0), "f > 0");
}

void test_robot_file()
{
    const Robot robot = endless::load_robot(k_robot);
    CHECK(robot.cables.size() == 12);
    for (const auto &c : robot.cables) {
        CHECK(c.pulley && std::fabs(c.pulley_axis.norm() - 1) < 1e-12 && c.ea_n > 0);
    }
    // round trip keeps the fields
    const Robot back = endless::parse_robot(endless::robot_to_json(robot), "round trip");
    for (size_t i = 0; i < robot.cables.size(); i++) {
        CHECK(back.cables[i].pulley && back.cables[i].pulley_axis == robot.cables[i].pulley_axis &&
              back.cables[i].pulley_radius_m == robot.cables[i].pulley_radius_m &&
              back.cables[i].ea_n == robot.cables[i].ea_n);
    }
    // bad fields: one line with the JSON path
    auto doc = nlohmann::json::parse(endless::robot_to_json(robot));
    auto bad = doc;
    bad["cables"][2]["pulley"]["axis"] = {0, 0, 2};
    CHECK_THROWS(InputError, endless::parse_robot(bad.dump(), "t"), "cables[2].pulley.axis");
    bad = doc;
    bad["cables"][4]["pulley"]["radius_m"] = 0;
    CHECK_THROWS(InputError, endless::parse_robot(bad.dump(), "t"),
                 "cables[4].pulley.radius_m: expected a number in [0.001, 1]");
    bad = doc;
    bad["cables"][4]["pulley"]["radiu_m"] = 0.1;
    CHECK_THROWS(InputError, endless::parse_robot(bad.dump(), "t"), "unknown field 'radiu_m'");
    bad = doc;
    bad["cables"][0]["ea_n"] = -5;
    CHECK_THROWS(InputError, endless::parse_robot(bad.dump(), "t"), "cables[0].ea_n");
}

int run(const std::string &cmd, std::string &out)
{
    out.clear();
    FILE *p = popen((cmd + " 2>&1").c_str(), "r");
    if (p == nullptr) {
        return -1;
    }
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) {
        out.append(buf, n);
    }
    const int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void test_cli()
{
    std::string out;
    const std::string base = k_cli + " kinematics " + k_robot + " --at 0.4,-0.3,1.2 ";
    CHECK(run(base + "--orientation rpy:0.1,-0.2,0.7 --json", out) == 0);
    const auto doc = nlohmann::json::parse(out);
    const Robot robot = endless::load_robot(k_robot);
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t d;
    (void)endless_data_init_f64(&model, &d, nullptr);
    const endless_pose_f64_t p = make_pose(0.4, -0.3, 1.2, 0.1, -0.2, 0.7);
    CHECK(endless_ik_f64(&model, &p, &d) == ENDLESS_OK);
    CHECK(doc["cables"].size() == 12);
    for (int i = 0; i < 12; i++) {
        const auto &c = doc["cables"][static_cast<size_t>(i)];
        CHECK(std::fabs(c["length_m"].get<double>() - d.length[i]) < 1e-12);
        CHECK(std::fabs(c["wrap_rad"].get<double>() - d.wrap[i]) < 1e-12);
        CHECK(std::fabs(c["column"][5].get<double>() - d.at[5][i]) < 1e-12);
        CHECK(c["wrap_rad"].get<double>() > 0);
    }
    CHECK(run(base, out) == 0 && out.find("wrap_rad") != std::string::npos);
    CHECK(run(k_cli + " kinematics " + k_robot + " --at 0,0", out) == 2 &&
          out.find("--at") != std::string::npos);
    CHECK(run(k_cli + " kinematics " + k_robot + " --at 0,0,1 --orientation yaw:4", out) == 2 &&
          out.find("one orientation") != std::string::npos);
    // a platform anchor inside a pulley: no kinematics, exit 1
    CHECK(run(k_cli + " kinematics " + k_robot + " --at 2,-2,0.0", out) == 1 &&
          out.find("no inverse kinematics") != std::string::npos);
    CHECK(run(k_cli + " stiffness " + k_robot + " --at 0,0,1.5 --json", out) == 0);
    const auto st = nlohmann::json::parse(out);
    CHECK(st["min_translational_n_per_m"].get<double>() > 0);
    CHECK(st["K"].size() == 6);
    const std::string dir = (fs::temp_directory_path() / "endless-test-cable-forces").string();
    CHECK(run(k_cli + " forces " + k_robot + " --at 0,0,1.5 --orientation yaw:36 -o " + dir, out) ==
              0 &&
          out.find("largest sag per cable") != std::string::npos);
    std::error_code ec;
    fs::remove_all(dir, ec);
    CHECK(run(k_cli + " stiffness " + k_src + "/robots/z12.json --at 0,0,1.5", out) == 2 &&
          out.find("ea_n") != std::string::npos);
}

std::vector<std::string> csv_fields(const std::string &line)
{
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string v;
    while (std::getline(ss, v, ',')) {
        out.push_back(v);
    }
    if (!line.empty() && line.back() == ',') {
        out.emplace_back();
    }
    return out;
}

// `endless forces` writes the sag of every cable through the turn: each sag column against
// the shape integrated by RK4 (rk4_sag) on the chord from the core's leave point to the
// platform anchor, for the row's orientation and force; the plain Z12 (no mass) has none.
void test_forces_sag()
{
    const std::string dir = (fs::temp_directory_path() / "endless-test-cable-sag").string();
    std::string out;
    CHECK(run(k_cli + " forces " + k_robot + " --at 0.3,-0.2,1.2 --orientation yaw:12 -o " + dir +
                  " --quiet",
              out) == 0);
    std::ifstream in(dir + "/forces.csv");
    std::string line;
    std::getline(in, line);
    const std::vector<std::string> head = csv_fields(line);
    const Robot robot = endless::load_robot(k_robot);
    const size_t m = robot.cables.size();
    const size_t f0 = 5, s0 = 5 + m + 1;
    CHECK_MSG(head.size() == s0 + m && head[s0] == "sag1_m" && head[s0 + m - 1] == "sag12_m",
              "a sag column per cable after residual_N: " + line);
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t d;
    (void)endless_data_init_f64(&model, &d, nullptr);
    const double w = 9.81 * robot.cables[0].mass_per_m_kg;
    int rows = 0, values = 0;
    double worst = 0.0, largest = 0.0;
    while (std::getline(in, line) && head.size() == s0 + m) {
        const std::vector<std::string> v = csv_fields(line);
        CHECK(v.size() == head.size());
        if (v.size() != head.size() || v[4] != "1") {
            continue;
        }
        rows++;
        const endless_pose_f64_t p =
            make_pose(0.3, -0.2, 1.2, std::stod(v[1]), std::stod(v[2]), std::stod(v[3]));
        CHECK(endless_ik_f64(&model, &p, &d) == ENDLESS_OK);
        for (size_t i = 0; i < m; i++) {
            const double f = std::stod(v[f0 + i]);
            Eigen::Vector3d anchor;
            for (int a = 0; a < 3; a++) {
                anchor[a] = p.r[a] + d.rb[i][a];
            }
            const Eigen::Vector3d span =
                Eigen::Vector3d(d.leave[i][0], d.leave[i][1], d.leave[i][2]) - anchor;
            const double dx = std::hypot(span.x(), span.y());
            const endless::Catenary c =
                endless::solve_catenary(dx, span.z(), f, w, robot.cables[i].ea_n);
            const double want = rk4_sag(c, dx, span.z(), w, robot.cables[i].ea_n).sag;
            const double got = std::stod(v[s0 + i]);
            worst = std::max(worst, std::fabs(got - want));
            largest = std::max(largest, got);
            values++;
        }
    }
    std::printf("    forces.csv: %d rows, %d sag values, largest %.2f mm, max |csv - RK4| %.2e m\n",
                rows, values, 1e3 * largest, worst);
    CHECK_MSG(rows == 12 && values == 12 * static_cast<int>(m), "every orientation and cable");
    CHECK_MSG(worst < 1e-7, "sag columns against RK4");
    CHECK_MSG(largest > 1e-3, "the cables sag by millimetres");
    std::error_code ec;
    fs::remove_all(dir, ec);
    CHECK(run(k_cli + " forces " + k_src + "/robots/z12.json --at 0,0,1.5 --orientation yaw:4 -o " +
                  dir + " --quiet",
              out) == 0);
    std::ifstream plain(dir + "/forces.csv");
    std::getline(plain, line);
    CHECK_MSG(line.find("sag") == std::string::npos, "no sag columns without mass: " + line);
    fs::remove_all(dir, ec);
}

// The cable-model workspace criteria (WorkspaceSpec min_stiffness_npm, max_sag_m) on a
// coarse grid of robots/z12-cable.json: each result is a subset of the plain
// total-orientation workspace, and a cell is in it exactly when every orientation's
// distribution (ICF) passes the criterion, recomputed here cell by cell; each criterion
// removes some cells and keeps some.
struct CellVerdict {
    bool plain = true;
    double k_min = 1e300; // smallest translational stiffness over the orientations
    double sag_max = 0;   // largest sag over the cables and orientations
};

std::vector<CellVerdict> cell_verdicts(const Robot &robot, const endless::WorkspaceSpec &spec,
                                       const std::vector<Eigen::Vector3d> &centres)
{
    endless::PoseEvaluator ev(robot, spec.method);
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t d;
    (void)endless_data_init_f64(&model, &d, nullptr);
    std::vector<CellVerdict> out;
    for (const auto &r : centres) {
        CellVerdict v;
        for (const auto &o : spec.orientations.items) {
            const Eigen::Matrix3d R = o.R();
            const endless::PoseResult res = ev.evaluate(r, R, robot.wrench);
            if (!res.feasible) {
                v.plain = false;
                break;
            }
            endless_pose_f64_t p = make_pose(r.x(), r.y(), r.z(), o.roll, o.pitch, o.yaw);
            CHECK(endless_ik_f64(&model, &p, &d) == ENDLESS_OK);
            const endless::Stiffness st =
                endless::platform_stiffness(robot, model, p, d, res.forces);
            const Eigen::Matrix3d Kt = st.total().block<3, 3>(0, 0);
            const Eigen::Matrix3d sym = 0.5 * (Kt + Kt.transpose());
            v.k_min = std::min(
                v.k_min, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(sym).eigenvalues()[0]);
            for (int i = 0; i < model.m; i++) {
                const auto &c = robot.cables[static_cast<size_t>(i)];
                const Eigen::Vector3d a(d.rb[i][0], d.rb[i][1], d.rb[i][2]);
                const Eigen::Vector3d dv =
                    Eigen::Vector3d(d.leave[i][0], d.leave[i][1], d.leave[i][2]) - (r + a);
                const endless::Catenary cat =
                    endless::solve_catenary(std::hypot(dv.x(), dv.y()), dv.z(), res.forces[i],
                                            9.81 * c.mass_per_m_kg, c.ea_n);
                v.sag_max = std::max(v.sag_max, cat.sag_m);
            }
        }
        out.push_back(v);
    }
    return out;
}

void test_criteria()
{
    const Robot robot = endless::load_robot(k_robot);
    endless::WorkspaceSpec spec;
    spec.orientations = endless::OrientationSet::parse("yaw:8");
    spec.wrenches = endless::WrenchSet::single(robot.wrench);
    spec.threads = 2;
    endless::GridSpec g;
    g.cell = 0.5;
    const endless::WorkspaceResult plain = endless::grid_workspace(robot, spec, g);
    std::vector<Eigen::Vector3d> centres;
    const Eigen::Vector3i n = plain.grid_dims;
    for (int k = 0; k < n.z(); k++) {
        for (int j = 0; j < n.y(); j++) {
            for (int i = 0; i < n.x(); i++) {
                centres.push_back(robot.frame.min +
                                  g.cell * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
            }
        }
    }
    const std::vector<CellVerdict> v = cell_verdicts(robot, spec, centres);
    std::vector<double> ks, sags;
    for (size_t c = 0; c < v.size(); c++) {
        CHECK_MSG((plain.grid[c] != 0) == v[c].plain, "the plain workspace cell by cell");
        if (v[c].plain) {
            ks.push_back(v[c].k_min);
            sags.push_back(v[c].sag_max);
        }
    }
    CHECK(ks.size() > 10);
    std::sort(ks.begin(), ks.end());
    std::sort(sags.begin(), sags.end());
    // thresholds between two distinct values near the middle (symmetric cells tie to the
    // last bits): some cells in, some out
    const auto between = [](const std::vector<double> &x) {
        for (size_t d = 0; d < x.size() / 2; d++) {
            for (size_t h : {x.size() / 2 + d, x.size() / 2 - d}) {
                if (h >= 1 && h < x.size() && x[h] - x[h - 1] > 1e-6 * std::fabs(x[h])) {
                    return 0.5 * (x[h - 1] + x[h]);
                }
            }
        }
        return x.back() + 1.0;
    };
    endless::WorkspaceSpec stiff = spec;
    stiff.min_stiffness_npm = between(ks);
    endless::WorkspaceSpec sag = spec;
    sag.max_sag_m = between(sags);
    const endless::WorkspaceResult rs = endless::grid_workspace(robot, stiff, g);
    const endless::WorkspaceResult rg = endless::grid_workspace(robot, sag, g);
    long in_s = 0, in_g = 0, wrong = 0;
    for (size_t c = 0; c < v.size(); c++) {
        const bool want_s = v[c].plain && v[c].k_min >= stiff.min_stiffness_npm;
        const bool want_g = v[c].plain && v[c].sag_max <= sag.max_sag_m;
        wrong += (rs.grid[c] != 0) != want_s;
        wrong += (rg.grid[c] != 0) != want_g;
        in_s += rs.grid[c] != 0;
        in_g += rg.grid[c] != 0;
    }
    CHECK_MSG(wrong == 0, std::to_string(wrong) + " cells differ from the recomputation");
    CHECK(in_s > 0 && in_s < long(ks.size()) && in_g > 0 && in_g < long(ks.size()));
    std::printf("criteria: %zu of %zu cells in the plain workspace; min stiffness %.0f N/m keeps "
                "%ld, max sag %.2f mm keeps %ld\n",
                ks.size(), v.size(), stiff.min_stiffness_npm, in_s, 1e3 * sag.max_sag_m, in_g);
    // a robot without EA cannot have the stiffness criterion
    const Robot rigid = endless::load_robot(k_src + "/robots/z12.json");
    CHECK_THROWS(InputError, endless::grid_workspace(rigid, stiff, g), "cables[0].ea_n");
}

} // namespace

int main(int argc, char **argv)
{
    if (!endless::test::select_cases(argc, argv)) {
        return 2;
    }
    endless::test::run("robot file", test_robot_file);
    endless::test::run("stiffness", test_stiffness);
    endless::test::run("sag", test_sag);
    endless::test::run("cli", test_cli);
    endless::test::run("forces sag", test_forces_sag);
    endless::test::run("criteria", test_criteria);
    return endless::test::finish();
}
