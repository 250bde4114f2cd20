// The cable model of the host library and CLI (docs/cable-model.md): the robot file's pulley
// and ea_n fields, the platform stiffness against central differences of the cables' wrench at
// fixed unstretched lengths, and `endless kinematics` / `endless stiffness`.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/sag.hpp"
#include "endless/host/stiffness.hpp"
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
void sag_case(double dx, double dz, double f, double w, double ea)
{
    const endless::Catenary c = endless::solve_catenary(dx, dz, f, w, ea);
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
    return endless::test::finish();
}
