// The `endless` command line: one function per subcommand, registered in endless.cpp.
// A subcommand parses its own arguments with Args and throws InputError for bad input
// (the dispatcher prints "endless SUBCOMMAND: <message>" and exits with 2).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"
#include "endless/kinematics.h"

namespace endless::cli
{

// Minimal option parser: --name VALUE, --name=VALUE, --flag, and positionals.
class Args
{
  public:
    // `valued`: options that take a value; `flags`: options without value.
    Args(const std::vector<std::string> &argv, const std::vector<std::string> &valued,
         const std::vector<std::string> &flags);
    bool flag(const std::string &name) const;
    std::optional<std::string> get(const std::string &name) const;
    std::string get_or(const std::string &name, const std::string &fallback) const;
    double number(const std::string &name, double fallback) const; // throws InputError
    int integer(const std::string &name, int fallback) const;      // throws InputError
    const std::vector<std::string> &positionals() const { return pos_; }
    // exactly n positionals, else InputError("expected N ..., got ...")
    void require_positionals(size_t n, const std::string &what) const;

  private:
    std::map<std::string, std::string> values_;
    std::map<std::string, bool> flags_;
    std::vector<std::string> pos_;
};

// "x,y,z" -> three numbers (throws InputError naming the option)
std::vector<double> parse_list(const std::string &text, size_t n, const std::string &option);

// Shared option parsing of the subcommands (options.cpp); every failure is an InputError
// whose message starts with `what`.
double parse_number(const std::string &text, const std::string &what); // finite
std::vector<std::string> split(const std::string &text, char sep);     // keeps empty fields
std::vector<double> parse_numbers(const std::string &text, char sep, size_t n,
                                  const std::string &what);
// CELL or cell=CELL[,box=X0:Y0:Z0:X1:Y1:Z1], cell in [min_cell_m, 100] m
GridSpec parse_grid(const std::string &text, double min_cell_m);
Wrench parse_wrench(const std::string &text, const std::string &what); // six numbers
// -o DIR, required; the directory itself is checked by OutputDir (outfile.hpp)
std::string output_dir(const Args &args);
// load_robot, then --fmin / --fmax (when given) applied to every cable and validated
Robot load_robot_with_limits(const Args &args, const std::string &path);

// progress on stderr unless --quiet: a bar on a terminal, else a line now and then (parallel.hpp)
bool progress_wanted(const Args &args);
// --certify-depth D (0 .. 10) and --certify-evals N (>= 1) into depth and evals (kept when
// absent); with certify false either one is refused ("applies to --certify only"), and so
// is every name in also_certify_only.
void certify_options(const Args &args, bool certify, int &depth, long &evals,
                     const std::vector<std::string> &also_certify_only = {});

using Command = int (*)(const std::vector<std::string> &argv);
struct CommandInfo {
    const char *name;
    const char *summary;
    Command run;
};

// Subcommands (each in its own cmd_*.cpp)
int cmd_robot(const std::vector<std::string> &argv);
int cmd_workspace(const std::vector<std::string> &argv);
int cmd_forces(const std::vector<std::string> &argv);
int cmd_reproduce(const std::vector<std::string> &argv);
int cmd_interference(const std::vector<std::string> &argv);
int cmd_monitor(const std::vector<std::string> &argv);    // cmd_monitor.cpp
int cmd_plot(const std::vector<std::string> &argv);       // cmd_plot.cpp
int cmd_pack(const std::vector<std::string> &argv);       // cmd_pack.cpp
int cmd_inspect(const std::vector<std::string> &argv);    // cmd_pack.cpp
int cmd_winchsim(const std::vector<std::string> &argv);   // cmd_winchsim.cpp
int cmd_kinematics(const std::vector<std::string> &argv); // cmd_kinematics.cpp
int cmd_stiffness(const std::vector<std::string> &argv);  // cmd_stiffness.cpp
int cmd_design(const std::vector<std::string> &argv);     // cmd_design.cpp
// --at X,Y,Z and --orientation constant|rpy:R,P,Y: one pose (cmd_kinematics.cpp)
endless_pose_f64_t parse_one_pose(const Args &args);

} // namespace endless::cli
