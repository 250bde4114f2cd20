// endless: host tools for cable-driven parallel robots.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "cli.hpp"
#include "endless/host/error.hpp"

namespace
{

using endless::cli::CommandInfo;

const CommandInfo k_commands[] = {
    {"robot", "write a robot description of the paper's Z9 / Z12 families (or an 8-cable robot)",
     endless::cli::cmd_robot},
    {"workspace", "total-orientation workspace: hull or grid, any force distribution method",
     endless::cli::cmd_workspace},
    {"forces", "force distribution along a turn at one position (CSV and plot, paper Fig. 3)",
     endless::cli::cmd_forces},
    {"interference",
     "cable-cable interference regions and maps, interference-free workspace (Fig. 5)",
     endless::cli::cmd_interference},
    {"reproduce", "regenerate docs/reproduction.md: the paper's Table 2 and figures beside ours",
     endless::cli::cmd_reproduce},
    {"monitor",
     "endless-fw's LCM telemetry: live view, CSV, stream check (--check), LCM logs (--log)",
     endless::cli::cmd_monitor},
    {"plot",
     "plots of a recorded run (LCM log or monitor CSV): forces, tracking error, loop latency",
     endless::cli::cmd_plot},
    {"pack",
     "write the robot image the firmware reads: model, limits, buses, workspace and interference "
     "maps",
     endless::cli::cmd_pack},
    {"inspect", "verify a robot image with the firmware's parser and print what it holds",
     endless::cli::cmd_inspect},
    {"kinematics",
     "inverse kinematics at one pose: lengths, pulley wrap, leave points, structure matrix",
     endless::cli::cmd_kinematics},
    {"stiffness", "platform stiffness at one pose: K = A^T diag(k) A + geometric term, eigen",
     endless::cli::cmd_stiffness},
    {"design", "design synthesis: families of 7- and 8-cable endless robots, one design's score",
     endless::cli::cmd_design},
    {"winchsim",
     "simulated CiA 402 winch drives on SocketCAN (vcan) with fault injection, for HIL tests",
     endless::cli::cmd_winchsim},
};

void usage(FILE *to)
{
    std::fprintf(
        to,
        "usage: endless SUBCOMMAND [OPTIONS]   (endless SUBCOMMAND --help for its options)\n\n");
    for (const auto &c : k_commands) {
        std::fprintf(to, "  %-10s %s\n", c.name, c.summary);
    }
}

} // namespace

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    const std::string sub = argv[1];
    if (sub == "--help" || sub == "-h" || sub == "help") {
        usage(stdout);
        return 0;
    }
    std::vector<std::string> rest(argv + 2, argv + argc);
    for (const auto &c : k_commands) {
        if (sub != c.name) {
            continue;
        }
        try {
            return c.run(rest);
        } catch (const endless::InputError &e) {
            std::fprintf(stderr, "endless %s: %s\n", c.name, e.what());
            return 2;
        } catch (const std::exception &e) {
            std::fprintf(stderr, "endless %s: %s\n", c.name, e.what());
            return 1;
        }
    }
    std::fprintf(stderr, "endless: unknown subcommand '%s'\n", sub.c_str());
    usage(stderr);
    return 2;
}
