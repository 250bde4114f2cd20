// endless monitor: endless-fw's LCM telemetry live (or from an LCM log), CSV, and the
// stream check the HIL tests use (docs/telemetry.md).
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <string>
#include <unistd.h>
#include <vector>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/outfile.hpp"

#ifdef ENDLESS_HAVE_MONITOR
#include <lcm/lcm-cpp.hpp>
#include <sys/time.h>

#include "endless/host/lcmlog.hpp"
#include "endless/host/monitor.hpp"
#endif

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless monitor [--url URL] [--channel PREFIX] [--log FILE] [--csv FILE]\n"
    "                       [--check SPEC] [--duration S] [--quiet]\n"
    "\n"
    "Subscribes to endless-fw's telemetry (channel PREFIX_TELEMETRY) and events\n"
    "(PREFIX_EVENT); on a terminal it shows a live view refreshed 4 times a second. With --log it\n"
    "reads an LCM log file (lcm-logger) instead, using the logger's receive times.\n"
    "\n"
    "  --url URL        LCM URL (default: LCM's default, udpm://239.255.76.67:7667?ttl=0)\n"
    "  --channel PREFIX channel prefix, as endless-fw --channel (default ENDLESS)\n"
    "  --log FILE       read an LCM log instead of subscribing\n"
    "  --csv FILE       every telemetry message as a CSV row in FILE, every event in\n"
    "                   FILE less .csv plus -events.csv (both staged and renamed at the end;\n"
    "                   '-', a FIFO or a device: telemetry only, written through; docs/output.md)\n"
    "  --check SPEC     "
    "rate=HZ,duration=S[,min-fraction=0.95][,late-ms=100][,max-missing=0][,wait=10]:\n"
    "                   watch S seconds from the first telemetry message, print one summary\n"
    "                   line and exit 1 when too few messages arrived (fewer than\n"
    "                   min-fraction * HZ * S), more than max-missing were lost (cycle-counter\n"
    "                   gaps), any was malformed, out of order or received more than late-ms\n"
    "                   after its utime; live, give up after `wait` s without telemetry\n"
    "  --duration S     stop after S seconds (live; default: until SIGINT / SIGTERM)\n"
    "  --quiet          no live view and no summary (the check line is still printed)\n"
    "  --help           this text\n"
    "\n"
    "Exit status: 0 done (check passed), 1 check failed or another failure, 2 bad input.\n";

#ifdef ENDLESS_HAVE_MONITOR
volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int)
{
    g_stop = 1;
}

int64_t now_utime()
{
    struct timeval tv;
    gettimeofday(&tv, nullptr);
    return static_cast<int64_t>(tv.tv_sec) * 1000000 + tv.tv_usec;
}

std::string events_csv_path(const std::string &csv)
{
    const std::string stem = (csv.size() > 4 && csv.compare(csv.size() - 4, 4, ".csv") == 0)
                                 ? csv.substr(0, csv.size() - 4)
                                 : csv;
    return stem + "-events.csv";
}
#endif

} // namespace

int cmd_monitor(const std::vector<std::string> &argv)
{
    Args args(argv, {"url", "channel", "log", "csv", "check", "duration"}, {"quiet", "help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    if (!args.positionals().empty()) {
        throw InputError("unexpected argument '" + args.positionals()[0] +
                         "' (options only, see --help)");
    }
#ifndef ENDLESS_HAVE_MONITOR
    throw Error("this build has no LCM (configured with ENDLESS_WITH_LCM=OFF)");
#else
    const Channels ch = channels_for_prefix(args.get_or("channel", "ENDLESS"));
    std::optional<CheckSpec> spec;
    if (auto c = args.get("check")) {
        spec = parse_check_spec(*c);
    }
    double duration_s = 0;
    if (auto d = args.get("duration")) {
        duration_s = parse_number(*d, "--duration");
        if (!(duration_s > 0)) {
            throw InputError("--duration: expected a time > 0 s, found " + *d);
        }
    }
    const auto log = args.get("log");
    if (log && args.get("url")) {
        throw InputError("--log and --url exclude each other");
    }
    if (log && args.get("duration")) {
        throw InputError("--duration is for live runs; with --log use --check ...,duration=S");
    }
    const bool quiet = args.flag("quiet");
    Monitor monitor(ch, spec ? spec->late_ms : 100);
    if (spec) {
        monitor.set_window(spec->duration_s);
    }
    // the CSV targets are checked (and refused when one is the log) before anything is read
    std::vector<OutputFile> csv_files;
    if (auto csv = args.get("csv")) {
        csv_files.emplace_back(*csv, "--csv");
        if (csv_files[0].kind() == OutputFile::Kind::regular) {
            csv_files.emplace_back(events_csv_path(*csv), "--csv (events)");
        }
        std::vector<FileRole> files;
        if (log) {
            files.push_back({"--log", *log, false});
        }
        for (const auto &f : csv_files) {
            files.push_back({f.option(), f.path(), true});
        }
        refuse_same_files(files);
    }
    // CSV on standard output: no live view, the summary and the check line go to stderr
    const bool csv_stdout =
        !csv_files.empty() && csv_files[0].kind() == OutputFile::Kind::standard_output;
    FILE *const report = csv_stdout ? stderr : stdout;
    std::unique_ptr<LcmLogReader> reader;
    if (log) {
        reader = std::make_unique<LcmLogReader>(*log); // InputError before any file is written
    }
    std::unique_ptr<lcm::LCM> lcm;
    if (!log) {
        const std::string url = args.get_or("url", "");
        // LCM itself prints a line of its own for an unknown provider: refuse those first
        bool known = url.empty();
        for (const char *p : {"udpm://", "memq://", "file://", "tcpq://", "mpudpm://"}) {
            known = known || url.rfind(p, 0) == 0;
        }
        if (!known) {
            throw InputError(
                "--url '" + url +
                "': unknown LCM provider (udpm://, memq://, file://, tcpq://, mpudpm://)");
        }
        lcm = std::make_unique<lcm::LCM>(url);
        if (!lcm->good()) {
            throw InputError("--url '" + url + "': LCM cannot open it");
        }
        subscribe_monitor(*lcm, monitor);
    }
    std::unique_ptr<StagedFiles> staged;
    if (!csv_files.empty()) {
        staged = std::make_unique<StagedFiles>(csv_files);
        monitor.open_csv(staged->path(0), csv_files.size() > 1 ? staged->path(1) : "");
    }

    if (reader) {
        LcmLogEvent ev;
        while (!monitor.done() && reader->next(ev)) {
            monitor.handle(ev.utime, ev.channel, ev.data.data(), ev.data.size());
        }
    } else {
        std::signal(SIGINT, on_signal);
        std::signal(SIGTERM, on_signal);
        const bool view = !quiet && !csv_stdout && isatty(STDOUT_FILENO) != 0;
        const int64_t start = now_utime();
        int64_t next_view = start;
        while (g_stop == 0 && !monitor.done()) {
            const int64_t now = now_utime();
            if (duration_s > 0 && now - start >= static_cast<int64_t>(duration_s * 1e6)) {
                break;
            }
            if (spec && monitor.counts().telemetry == 0 &&
                now - start > static_cast<int64_t>(spec->wait_s * 1e6)) {
                break;
            }
            // a window that ends with the stream (the publisher stopped) ends here too
            if (spec && monitor.counts().telemetry > 0 &&
                now - monitor.counts().first_recv_utime >
                    static_cast<int64_t>(spec->duration_s * 1e6) + 500000) {
                break;
            }
            if (view && now >= next_view) {
                std::fputs(("\x1b[H\x1b[2J" + monitor.live_view(now)).c_str(), stdout);
                std::fflush(stdout);
                next_view = now + 250000;
            }
            if (lcm->handleTimeout(50) < 0 && g_stop == 0 && errno != EINTR) {
                throw Error(std::string("LCM receive failed: ") + std::strerror(errno));
            }
        }
    }
    monitor.close_csv();
    if (staged) {
        staged->commit();
    }

    const MonitorCounts &c = monitor.counts();
    if (spec) {
        const CheckResult r = monitor.check(*spec);
        std::fprintf(report, "%s\n", r.line.c_str());
        for (const auto &p : monitor.problems()) {
            std::fprintf(report, "  %s\n", p.c_str());
        }
        return r.pass ? 0 : 1;
    }
    if (!quiet) {
        std::fprintf(
            report,
            "%lld telemetry messages, missing %lld in %lld gap(s), malformed %lld, late %lld, "
            "out of order %lld, events %lld\n",
            static_cast<long long>(c.telemetry), static_cast<long long>(c.missing),
            static_cast<long long>(c.gaps), static_cast<long long>(c.malformed),
            static_cast<long long>(c.late), static_cast<long long>(c.out_of_order),
            static_cast<long long>(c.events));
        for (const auto &p : monitor.problems()) {
            std::fprintf(report, "  %s\n", p.c_str());
        }
    }
    return 0;
#endif
}

} // namespace endless::cli
