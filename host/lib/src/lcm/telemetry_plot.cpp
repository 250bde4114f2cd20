// Recorded runs for the plots: load_telemetry (LCM log or monitor CSV) and
// write_telemetry_plots (monitor.hpp).
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

#include "endless/host/error.hpp"
#include "endless/host/lcmlog.hpp"
#include "endless/host/monitor.hpp"
#include "endless/host/plot.hpp"
#include "telemetry_fields.hpp"

namespace endless
{

namespace
{

std::vector<std::string> split_csv_line(const std::string &line)
{
    std::vector<std::string> out;
    size_t start = 0;
    while (true) {
        const size_t comma = line.find(',', start);
        if (comma == std::string::npos) {
            out.push_back(line.substr(start));
            return out;
        }
        out.push_back(line.substr(start, comma - start));
        start = comma + 1;
    }
}

std::vector<telemetry_t> load_csv(const std::string &path)
{
    std::ifstream in(path);
    if (!in) {
        throw InputError(path + ": cannot open: " + std::strerror(errno));
    }
    std::string line;
    struct stat st;
    if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
        throw InputError(path + ": is a directory");
    }
    if (in.peek() == std::ifstream::traits_type::eof()) {
        throw InputError(path + ": empty file (neither an LCM log nor a telemetry CSV)");
    }
    if (!std::getline(in, line) || line.rfind("recv_utime,", 0) != 0) {
        throw InputError(path +
                         ": line 1: not a telemetry CSV of endless monitor (expected a header "
                         "starting with recv_utime,)");
    }
    if (!line.empty() && line.back() == '\r') {
        line.pop_back();
    }
    const std::vector<std::string> header = split_csv_line(line);
    std::map<std::string, size_t> col;
    for (size_t i = 0; i < header.size(); i++) {
        col[header[i]] = i;
    }
    struct Bound {
        const TelemetryField *f;
        int k;
        size_t column;
    };
    std::vector<Bound> bound;
    for (const auto &f : telemetry_scalar_fields()) {
        for (int k = 0; k < f.count; k++) {
            auto it = col.find(f.column(k));
            if (it == col.end()) {
                throw InputError(path + ": line 1: column " + f.column(k) + " missing");
            }
            bound.push_back({&f, k, it->second});
        }
    }
    int n_cables = 0;
    while (n_cables < 16 && col.count(telemetry_cable_fields().front().column(n_cables)) != 0) {
        n_cables++;
    }
    for (int i = 0; i < n_cables; i++) {
        for (const auto &f : telemetry_cable_fields()) {
            auto it = col.find(f.column(i));
            if (it == col.end()) {
                throw InputError(path + ": line 1: column " + f.column(i) + " missing");
            }
            bound.push_back({&f, i, it->second});
        }
    }
    std::vector<telemetry_t> run;
    long lineno = 1;
    while (std::getline(in, line)) {
        lineno++;
        if (!line.empty() && line.back() == '\r') {
            line.pop_back();
        }
        if (line.empty()) {
            continue;
        }
        const std::vector<std::string> cells = split_csv_line(line);
        if (cells.size() != header.size()) {
            throw InputError(path + ": line " + std::to_string(lineno) + ": " +
                             std::to_string(cells.size()) + " fields, the header has " +
                             std::to_string(header.size()));
        }
        telemetry_t t{};
        for (const auto &b : bound) {
            if (!b.f->parse(t, b.k, cells[b.column])) {
                throw InputError(path + ": line " + std::to_string(lineno) + ": " +
                                 b.f->column(b.k) + ": not a valid value: '" + cells[b.column] +
                                 "'");
            }
        }
        if (t.n_cables != n_cables) {
            throw InputError(path + ": line " + std::to_string(lineno) + ": n_cables " +
                             std::to_string(t.n_cables) + " but the header has " +
                             std::to_string(n_cables) + " cables");
        }
        run.push_back(t);
    }
    return run;
}

std::vector<telemetry_t> load_log(const std::string &path, const std::string &channel)
{
    LcmLogReader reader(path);
    LcmLogEvent ev;
    std::vector<telemetry_t> run;
    while (reader.next(ev)) {
        if (ev.channel != channel) {
            continue;
        }
        telemetry_t t;
        if (decode_telemetry(ev.data.data(), ev.data.size(), t).empty()) {
            run.push_back(t);
        }
    }
    return run;
}

// at most `n` evenly spread indices of [0, size)
std::vector<size_t> thin(size_t size, size_t n)
{
    std::vector<size_t> idx;
    if (size <= n) {
        for (size_t i = 0; i < size; i++) {
            idx.push_back(i);
        }
        return idx;
    }
    for (size_t j = 0; j < n; j++) {
        idx.push_back(j * (size - 1) / (n - 1));
    }
    return idx;
}

} // namespace

std::vector<telemetry_t> load_telemetry(const std::string &path, const std::string &channel)
{
    std::vector<telemetry_t> run = is_lcm_log(path) ? load_log(path, channel) : load_csv(path);
    if (run.empty()) {
        throw InputError(path + ": no telemetry" +
                         (is_lcm_log(path) ? " on channel " + channel : ""));
    }
    return run;
}

std::vector<std::string> write_telemetry_plots(const std::vector<telemetry_t> &run,
                                               const std::string &dir, const std::string &title)
{
    if (run.empty()) {
        throw InputError("no telemetry to plot");
    }
    const int64_t t0 = run.front().utime;
    const std::vector<size_t> idx = thin(run.size(), 2000);
    auto time_s = [&](size_t i) { return static_cast<double>(run[i].utime - t0) / 1e6; };
    const int n = run.front().n_cables;
    std::vector<std::string> written;

    LinePlot forces;
    forces.title = title + ": cable forces";
    forces.xlabel = "time [s]";
    forces.ylabel = "force [N]";
    forces.band_lo = static_cast<double>(run.front().f_min_n);
    forces.band_hi = static_cast<double>(run.front().f_max_n);
    forces.band_label = "[f_min, f_max]";
    forces.subtitle = std::to_string(run.size()) + " messages, " + std::to_string(n) + " cables";
    for (int c = 0; c < n; c++) {
        Series s;
        s.label = "cable " + std::to_string(c + 1);
        for (size_t i : idx) {
            s.x.push_back(time_s(i));
            s.y.push_back(static_cast<double>(run[i].force_n[c]));
        }
        forces.series.push_back(std::move(s));
    }
    write_svg_and_png(dir + "forces", svg_line_plot(forces, 1000, 540));
    written.push_back("forces");

    LinePlot tracking;
    tracking.title = title + ": tracking error";
    tracking.xlabel = "time [s]";
    tracking.ylabel = "tracking error [mm]";
    Series te;
    te.label = "|cmd - est|";
    double te_max = 0;
    for (size_t i : idx) {
        te.x.push_back(time_s(i));
        te.y.push_back(run[i].tracking_error_m * 1e3);
    }
    for (const auto &t : run) {
        te_max = std::max(te_max, t.tracking_error_m * 1e3);
    }
    tracking.series.push_back(std::move(te));
    char sub[64];
    std::snprintf(sub, sizeof sub, "max %.2f mm, last %.2f mm", te_max,
                  run.back().tracking_error_m * 1e3);
    tracking.subtitle = sub;
    write_svg_and_png(dir + "tracking", svg_line_plot(tracking, 1000, 400));
    written.push_back("tracking");

    // histogram of the wake-up latency as a step outline over 1-2-5 sized bins
    int32_t lat_max = 0;
    for (const auto &t : run) {
        lat_max = std::max(lat_max, std::max<int32_t>(t.wake_latency_us, 0));
    }
    double bin = 1;
    while (static_cast<double>(lat_max) / bin > 50) {
        const double m = bin / std::pow(10.0, std::floor(std::log10(bin) + 1e-9));
        bin *= (m < 1.5 || m > 4.5) ? 2.0 : 2.5;
    }
    const size_t nbins = static_cast<size_t>(std::floor(static_cast<double>(lat_max) / bin)) + 1;
    std::vector<double> counts(nbins, 0);
    for (const auto &t : run) {
        const double v = static_cast<double>(std::max<int32_t>(t.wake_latency_us, 0));
        counts[std::min(nbins - 1, static_cast<size_t>(std::floor(v / bin)))] += 1;
    }
    LinePlot hist;
    hist.title = title + ": loop wake-up latency";
    hist.xlabel = "wake-up latency [us] (bin " + std::to_string(static_cast<long>(bin)) + " us)";
    hist.ylabel = "messages";
    hist.subtitle =
        "max " + std::to_string(lat_max) + " us over " + std::to_string(run.size()) + " messages";
    Series h;
    h.label = "count";
    for (size_t b = 0; b < nbins; b++) {
        h.x.push_back(static_cast<double>(b) * bin);
        h.y.push_back(counts[b]);
        h.x.push_back(static_cast<double>(b + 1) * bin);
        h.y.push_back(counts[b]);
    }
    h.x.push_back(static_cast<double>(nbins) * bin);
    h.y.push_back(0);
    h.x.insert(h.x.begin(), 0.0);
    h.y.insert(h.y.begin(), 0.0);
    hist.series.push_back(std::move(h));
    write_svg_and_png(dir + "latency", svg_line_plot(hist, 800, 450));
    written.push_back("latency");
    return written;
}

} // namespace endless
