// endless kinematics: the core's inverse kinematics at one pose, per cable (pulley model
// included, docs/cable-model.md).
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"
#include "endless/kinematics.h"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless kinematics ROBOT.json --at X,Y,Z [--orientation rpy:R,P,Y] [--json]\n"
    "\n"
    "Inverse kinematics of the C core at one pose: per cable the length (wrap arc on the\n"
    "pulley + free segment), the free length, the wrap and swivel angles, the leave point,\n"
    "the unit vector from the platform anchor to the leave point and the structure-matrix\n"
    "column [u; R b x u] (the gradient of the length). Without a pulley the length is the\n"
    "free length and the leave point is the base anchor (docs/cable-model.md).\n"
    "\n"
    "  --at X,Y,Z              platform position [m] (required)\n"
    "  --orientation rpy:R,P,Y roll, pitch, yaw (90deg, 1.5708rad or plain radians;\n"
    "                          default constant: R = identity)\n"
    "  --json                  one JSON object on stdout instead of the table\n"
    "  --help                  this text\n"
    "\n"
    "Exit status: 0 done, 1 no inverse kinematics at this pose (a platform anchor on its\n"
    "base anchor or inside its pulley), 2 bad input.\n";

} // namespace

// shared by endless kinematics and endless stiffness: --at and --orientation (one pose)
endless_pose_f64_t parse_one_pose(const Args &args)
{
    const auto at = args.get("at");
    if (!at) {
        throw InputError("expected --at X,Y,Z (platform position in m)");
    }
    const auto p = parse_list(*at, 3, "--at");
    const OrientationSet set = OrientationSet::parse(args.get_or("orientation", "constant"));
    if (set.items.size() != 1) {
        throw InputError("--orientation " + short_value(set.spec) + ": expected one orientation (" +
                         "constant or rpy:R,P,Y), found " + std::to_string(set.items.size()));
    }
    const Eigen::Matrix3d R = set.items[0].R();
    endless_pose_f64_t pose;
    for (int k = 0; k < 3; k++) {
        pose.r[k] = p[static_cast<size_t>(k)];
        for (int j = 0; j < 3; j++) {
            pose.R[3 * k + j] = R(k, j);
        }
    }
    return pose;
}

int cmd_kinematics(const std::vector<std::string> &argv)
{
    const Args args(argv, {"at", "orientation"}, {"json", "help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");
    const endless_pose_f64_t pose = parse_one_pose(args);
    const Robot robot = load_robot(args.positionals()[0]);
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t data;
    if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK) {
        throw InputError("the robot's model failed validation");
    }
    const endless_status_t st = endless_ik_f64(&model, &pose, &data);
    if (st != ENDLESS_OK) {
        std::fprintf(stderr, "endless kinematics: no inverse kinematics at this pose: %s\n",
                     endless_status_str(st));
        return 1;
    }
    const int m = model.m;
    if (args.flag("json")) {
        nlohmann::json doc = nlohmann::json::object();
        doc["robot"] = robot.name;
        doc["position_m"] = {pose.r[0], pose.r[1], pose.r[2]};
        nlohmann::json cables = nlohmann::json::array();
        for (int i = 0; i < m; i++) {
            nlohmann::json c = nlohmann::json::object();
            c["cable"] = i + 1;
            c["pulley"] = model.pulley[i] != 0;
            c["length_m"] = data.length[i];
            c["free_length_m"] = data.free_length[i];
            c["wrap_rad"] = data.wrap[i];
            c["swivel_rad"] = data.swivel[i];
            c["leave_m"] = {data.leave[i][0], data.leave[i][1], data.leave[i][2]};
            c["u"] = {data.u[i][0], data.u[i][1], data.u[i][2]};
            nlohmann::json col = nlohmann::json::array();
            for (int k = 0; k < 6; k++) {
                col.push_back(data.at[k][i]);
            }
            c["column"] = col;
            cables.push_back(c);
        }
        doc["cables"] = cables;
        std::printf("%s\n", doc.dump(1).c_str());
        return 0;
    }
    std::printf("%s at (%.6g, %.6g, %.6g) m\n", robot.name.c_str(), pose.r[0], pose.r[1],
                pose.r[2]);
    std::printf("%5s %10s %10s %9s %9s %29s %26s %44s\n", "cable", "length_m", "free_m", "wrap_rad",
                "swivel", "leave point [m]", "u", "column [u; Rb x u]");
    for (int i = 0; i < m; i++) {
        std::printf("%5d %10.6f %10.6f %9.5f %9.5f (%8.5f,%8.5f,%8.5f) (%7.4f,%7.4f,%7.4f)", i + 1,
                    data.length[i], data.free_length[i], data.wrap[i], data.swivel[i],
                    data.leave[i][0], data.leave[i][1], data.leave[i][2], data.u[i][0],
                    data.u[i][1], data.u[i][2]);
        std::printf(" (");
        for (int k = 0; k < 6; k++) {
            std::printf("%s%7.4f", k ? "," : "", data.at[k][i]);
        }
        std::printf(")\n");
    }
    return 0;
}

} // namespace endless::cli
