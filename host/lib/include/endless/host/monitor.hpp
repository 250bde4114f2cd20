// Telemetry monitor: decodes endless-fw's LCM messages (common/lcmtypes/), checks the
// stream for missing (cycle-counter gaps), late, out-of-order and malformed messages,
// writes CSV, renders the live view, and loads logs or CSVs for the plots. Host only;
// target endless::monitor (built where LCM and its generated C++ types are, see
// host/CMakeLists.txt). docs/telemetry.md describes the channels, the check and the CSV.
#pragma once

#include <cstdint>
#include <cstdio>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "endless/event_t.hpp"
#include "endless/telemetry_t.hpp"

namespace lcm
{
class LCM;
}

namespace endless
{

// Channel names: PREFIX_TELEMETRY and PREFIX_EVENT (default prefix ENDLESS), as endless-fw's
// --channel PREFIX publishes them.
struct Channels {
    std::string telemetry = "ENDLESS_TELEMETRY";
    std::string event = "ENDLESS_EVENT";
};
// Throws InputError when the prefix is empty, makes a channel longer than LCM's 63 bytes
// or holds a character outside [A-Za-z0-9_./-].
Channels channels_for_prefix(const std::string &prefix);

// --check rate=HZ[,min-fraction=F][,duration=S][,late-ms=MS][,max-missing=N][,wait=S]
struct CheckSpec {
    double rate_hz = 0;         // expected telemetry message rate (loop rate / decimation)
    double min_fraction = 0.95; // received >= min_fraction * rate_hz * duration_s
    double duration_s = 0;      // window, from the first telemetry message received
    double late_ms = 100;       // a message is late when received more than this after its utime
    int64_t max_missing = 0;    // messages allowed lost in cycle-counter gaps
    double wait_s = 10;         // live: give up when no telemetry arrives within this
};
// Throws InputError naming the key and what was expected (rate and duration required, > 0;
// min-fraction in (0, 1]; late-ms > 0; max-missing >= 0; wait >= 0).
CheckSpec parse_check_spec(const std::string &text);

// Decode and validate one telemetry message. Returns "" when it is well formed, else why
// not (a decode failure, n_cables outside 1..16, decimation < 1, cycle < 0, a non-finite
// value among the meaningful fields).
std::string decode_telemetry(const void *data, size_t size, telemetry_t &out);
std::string decode_event(const void *data, size_t size, event_t &out);

struct MonitorCounts {
    int64_t telemetry = 0;    // well-formed telemetry messages in the window
    int64_t events = 0;       // well-formed events
    int64_t missing = 0;      // messages lost, from cycle-counter gaps
    int64_t gaps = 0;         // number of gaps
    int64_t malformed = 0;    // undecodable or invalid messages (telemetry or event)
    int64_t late = 0;         // telemetry received more than late_ms after its utime
    int64_t out_of_order = 0; // cycle not after the previous message's
    int64_t first_recv_utime = 0, last_recv_utime = 0; // [us] of the telemetry counted
    int64_t latency_max_us = 0; // max receive time - utime over the telemetry counted
};

struct CheckResult {
    bool pass = false;
    std::string line; // one summary line ("check PASS: ..." / "check FAIL: ...")
};

// Feed messages with handle(); the monitor keeps counts, the last telemetry message, the
// last events and the first problems, and writes CSV rows when CSV output is open.
class Monitor
{
  public:
    explicit Monitor(Channels channels = {}, double late_ms = 100);
    ~Monitor();
    Monitor(const Monitor &) = delete;
    Monitor &operator=(const Monitor &) = delete;

    // Telemetry to `path`, events to `events_path` ("" = none), written in place: the CLI
    // passes staged paths (outfile.hpp StagedFiles) and renames them after close_csv().
    // Throws Error naming the path.
    void open_csv(const std::string &path, const std::string &events_path);
    void close_csv(); // throws Error if a write failed

    // Only messages received within `duration_s` of the first telemetry message count
    // (0 = no window); later ones are ignored and done() turns true.
    void set_window(double duration_s);
    bool done() const { return done_; }

    // One message as received: recv_utime [us, CLOCK_REALTIME] is the receive time (the
    // logger's timestamp for a log). Messages on other channels are ignored. Never throws
    // for bad message content (it is counted); throws Error only when a CSV write fails.
    void handle(int64_t recv_utime, const std::string &channel, const void *data, size_t size);

    const Channels &channels() const { return ch_; }
    const MonitorCounts &counts() const { return counts_; }
    // the first problems, one line each ("cycle 120: 3 messages missing (cycle 100 -> 160)")
    const std::vector<std::string> &problems() const { return problems_; }
    const std::optional<telemetry_t> &last() const { return last_; }
    const std::deque<event_t> &recent_events() const { return events_; }

    CheckResult check(const CheckSpec &spec) const;
    // The live view (plain text with a final newline; the CLI clears the screen first).
    std::string live_view(int64_t now_utime) const;

  private:
    void problem(const std::string &what);
    void telemetry(int64_t recv_utime, const void *data, size_t size);
    void event(int64_t recv_utime, const void *data, size_t size);

    Channels ch_;
    double late_ms_;
    int64_t window_us_ = 0;
    bool done_ = false;
    MonitorCounts counts_;
    std::vector<std::string> problems_;
    std::optional<telemetry_t> last_;
    int n_cables_ = 0;
    std::deque<event_t> events_;
    std::deque<std::pair<int64_t, int64_t>> rate_window_; // (recv_utime, cycle) of the last second
    FILE *csv_ = nullptr, *ev_csv_ = nullptr;
    std::string csv_path_, ev_csv_path_;
    bool csv_failed_ = false;
};

// Subscribe `monitor` to its two channels on `lcm` (raw, the monitor decodes); every
// message handled by lcm.handle*() reaches Monitor::handle with LCM's receive time.
// The monitor must outlive the subscriptions (i.e. the lcm object or an unsubscribe).
void subscribe_monitor(lcm::LCM &lcm, Monitor &monitor);

// CSV header and row of a telemetry message with `n_cables` per-cable column groups;
// recv_utime, missing_before and late are the monitor's own columns.
std::string telemetry_csv_header(int n_cables);
std::string telemetry_csv_row(int64_t recv_utime, const telemetry_t &t, int n_cables,
                              int64_t missing_before, bool late);
std::string event_csv_header();
std::string event_csv_row(int64_t recv_utime, const event_t &e);

// A recorded run for the plots: every well-formed telemetry message on `channel` of an
// LCM log, or every row of a monitor CSV (detected by the content). Throws InputError
// naming the file (and line or byte offset) on bad input, or when it holds no telemetry.
std::vector<telemetry_t> load_telemetry(const std::string &path,
                                        const std::string &channel = "ENDLESS_TELEMETRY");

// Plots of a run into DIR (trailing '/' expected): forces.svg/png (every cable's force
// over time with the [f_min, f_max] band), tracking.svg/png (tracking error over time),
// latency.svg/png (histogram of the wake-up latency). Returns the base names written.
std::vector<std::string> write_telemetry_plots(const std::vector<telemetry_t> &run,
                                               const std::string &dir, const std::string &title);

} // namespace endless
