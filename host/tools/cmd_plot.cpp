// endless plot: plots of a recorded run (an LCM log of lcm-logger or a CSV of endless
// monitor): forces with the [f_min, f_max] band, tracking error, loop latency histogram.
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/outfile.hpp"

#ifdef ENDLESS_HAVE_MONITOR
#include "endless/host/monitor.hpp"
#endif

namespace endless::cli
{

namespace
{
const char k_usage[] =
    "usage: endless plot FILE -o DIR [--channel PREFIX] [--title TEXT] [--quiet]\n"
    "\n"
    "FILE is an LCM log (lcm-logger; telemetry on PREFIX_TELEMETRY) or a telemetry CSV of\n"
    "endless monitor --csv. Writes DIR/forces.svg/.png (every cable's force over time, the\n"
    "[f_min, f_max] band shaded), DIR/tracking.svg/.png (tracking error over time) and\n"
    "DIR/latency.svg/.png (histogram of the loop's wake-up latency).\n"
    "\n"
    "  -o DIR            output directory (created if missing)\n"
    "  --channel PREFIX  channel prefix in a log (default ENDLESS)\n"
    "  --title TEXT      plot title prefix (default: the file name)\n"
    "  --quiet           no summary line\n"
    "\n"
    "Exit status: 0 written, 1 failure, 2 bad input (nothing written).\n";
} // namespace

int cmd_plot(const std::vector<std::string> &argv)
{
    Args args(argv, {"output", "channel", "title"}, {"quiet", "help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "input file");
    const std::string dir = output_dir(args);
    OutputDir odir(
        dir, "-o",
        {"forces.svg", "forces.png", "tracking.svg", "tracking.png", "latency.svg", "latency.png"},
        {args.positionals()[0]});
#ifndef ENDLESS_HAVE_MONITOR
    throw Error("this build has no LCM (configured with ENDLESS_WITH_LCM=OFF)");
#else
    const std::string path = args.positionals()[0];
    const Channels ch = channels_for_prefix(args.get_or("channel", "ENDLESS"));
    const std::vector<telemetry_t> run = load_telemetry(path, ch.telemetry);
    const size_t slash = path.find_last_of('/');
    const std::string title =
        args.get_or("title", slash == std::string::npos ? path : path.substr(slash + 1));
    const auto written = write_telemetry_plots(run, odir.stage(), title);
    odir.commit();
    const std::string out = dir + (dir.back() == '/' ? "" : "/");
    if (!args.flag("quiet")) {
        std::printf("%zu telemetry messages plotted:", run.size());
        for (const auto &w : written) {
            std::printf(" %s%s.svg/.png", out.c_str(), w.c_str());
        }
        std::printf("\n");
    }
    return 0;
#endif
}

} // namespace endless::cli
