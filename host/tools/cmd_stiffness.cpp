// endless stiffness: the platform stiffness at one pose (docs/cable-model.md).
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "endless/forces.h"
#include "endless/host/error.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/stiffness.hpp"
#include "endless/kinematics.h"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless stiffness ROBOT.json --at X,Y,Z [--orientation rpy:R,P,Y] [--json]\n"
    "\n"
    "Platform stiffness at one pose for the cable forces of the improved closed-form method\n"
    "(the robot's wrench): K = A^T diag(EA_i / l0_i) A plus the geometric term of the forces,\n"
    "the smallest eigenvalue of its symmetric part and its direction, over all six\n"
    "coordinates [N/m, N/rad, N m/rad] and over the translations alone [N/m]; per cable the\n"
    "force, length, unstretched length l0 = l / (1 + f / EA) and stiffness. Every cable needs\n"
    "ea_n in the robot file (docs/cable-model.md).\n"
    "\n"
    "  --at X,Y,Z              platform position [m] (required)\n"
    "  --orientation rpy:R,P,Y roll, pitch, yaw (default constant)\n"
    "  --json                  one JSON object on stdout\n"
    "  --help                  this text\n"
    "\n"
    "Exit status: 0 done, 1 no kinematics or no force distribution at the pose, 2 bad input.\n";

std::vector<double> to_vec(const Eigen::VectorXd &v)
{
    return std::vector<double>(v.data(), v.data() + v.size());
}

} // namespace

int cmd_stiffness(const std::vector<std::string> &argv)
{
    const Args args(argv, {"at", "orientation"}, {"json", "help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");
    const endless_pose_f64_t pose = parse_one_pose(args);
    const Robot robot = load_robot(args.positionals()[0]);
    for (size_t i = 0; i < robot.cables.size(); i++) {
        if (!(robot.cables[i].ea_n > 0)) {
            throw InputError(args.positionals()[0] + ": cables[" + std::to_string(i) +
                             "].ea_n: the stiffness needs every cable's EA (N), found none");
        }
    }
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t data;
    if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK) {
        throw InputError("the robot's model failed validation");
    }
    endless_status_t st = endless_ik_f64(&model, &pose, &data);
    if (st != ENDLESS_OK) {
        std::fprintf(stderr, "endless stiffness: no inverse kinematics at this pose: %s\n",
                     endless_status_str(st));
        return 1;
    }
    Eigen::VectorXd f(model.m);
    st = endless_fd_icf_f64(&model, &data, robot.wrench.data(), nullptr, f.data(), nullptr);
    if (st != ENDLESS_OK) {
        std::fprintf(stderr, "endless stiffness: no force distribution at this pose: %s\n",
                     endless_status_str(st));
        return 1;
    }
    const Stiffness s = platform_stiffness(robot, model, pose, data, f);
    const Matrix6d K = s.total();
    const EigenMin all = smallest_eigen(K);
    const EigenMin trans = smallest_eigen(K.block<3, 3>(0, 0));
    Eigen::VectorXd len(model.m);
    for (int i = 0; i < model.m; i++) {
        len[i] = data.length[i];
    }
    if (args.flag("json")) {
        nlohmann::json doc = nlohmann::json::object();
        doc["robot"] = robot.name;
        doc["position_m"] = {pose.r[0], pose.r[1], pose.r[2]};
        doc["forces_n"] = to_vec(f);
        doc["length_m"] = to_vec(len);
        doc["unstretched_m"] = to_vec(s.unstretched_m);
        doc["k_n_per_m"] = to_vec(s.k);
        nlohmann::json rows = nlohmann::json::array();
        for (int r = 0; r < 6; r++) {
            rows.push_back(to_vec(K.row(r).transpose()));
        }
        doc["K"] = rows;
        doc["min_eigenvalue"] = all.value;
        doc["min_direction"] = to_vec(all.direction);
        doc["min_translational_n_per_m"] = trans.value;
        doc["min_translational_direction"] = to_vec(trans.direction);
        std::printf("%s\n", doc.dump(1).c_str());
        return 0;
    }
    std::printf("%s at (%.6g, %.6g, %.6g) m, forces by icf\n", robot.name.c_str(), pose.r[0],
                pose.r[1], pose.r[2]);
    std::printf("%5s %9s %10s %12s %11s %12s\n", "cable", "f_N", "length_m", "unstretched",
                "l-l0_mm", "k_N_per_m");
    for (int i = 0; i < model.m; i++) {
        std::printf("%5d %9.4f %10.6f %12.6f %11.4f %12.1f\n", i + 1, f[i], len[i],
                    s.unstretched_m[i], 1e3 * (len[i] - s.unstretched_m[i]), s.k[i]);
    }
    std::printf("K [N/m, N/rad; N m/m, N m/rad]:\n");
    for (int r = 0; r < 6; r++) {
        for (int c = 0; c < 6; c++) {
            std::printf(" %12.2f", K(r, c));
        }
        std::printf("\n");
    }
    std::printf("smallest eigenvalue (6 x 6, symmetric part): %.6g, direction (%.4f, %.4f, %.4f, "
                "%.4f, %.4f, %.4f)\n",
                all.value, all.direction[0], all.direction[1], all.direction[2], all.direction[3],
                all.direction[4], all.direction[5]);
    std::printf("smallest translational stiffness: %.6g N/m, direction (%.4f, %.4f, %.4f)\n",
                trans.value, trans.direction[0], trans.direction[1], trans.direction[2]);
    return 0;
}

} // namespace endless::cli
