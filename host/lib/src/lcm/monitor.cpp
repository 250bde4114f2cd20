// Telemetry monitor (monitor.hpp): decoding, validation, gap/late accounting, CSV, the
// check summary and the live view.
#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "endless/host/error.hpp"
#include "endless/host/monitor.hpp"
#include "telemetry_fields.hpp"

#include "endless/protocol/canopen.h"
#include "endless/protocol/events.h"

namespace endless
{

namespace
{

// "RUNNING (4)": the names of the protocol library (endless/protocol/events.h)
std::string state_name(int state)
{
    return std::string(endless_fw_state_str(static_cast<endless_fw_state_t>(state))) + " (" +
           std::to_string(state) + ")";
}
std::string drive_name(int state)
{
    return endless_cia402_state_str(static_cast<endless_cia402_state_t>(state));
}
std::string event_name(int code)
{
    return std::string(endless_fw_event_str(static_cast<endless_fw_event_code_t>(code))) + " (" +
           std::to_string(code) + ")";
}

constexpr size_t k_max_problems = 20;
constexpr size_t k_recent_events = 6;
constexpr int k_array_cables = 16; // the .lcm arrays' size (ENDLESS_MAX_CABLES)

std::string fmt(const char *f, double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

bool finite_all(const double *v, int n)
{
    for (int i = 0; i < n; i++) {
        if (!std::isfinite(v[i])) {
            return false;
        }
    }
    return true;
}
bool finite_all(const float *v, int n)
{
    for (int i = 0; i < n; i++) {
        if (!std::isfinite(v[i])) {
            return false;
        }
    }
    return true;
}

std::string csv_quote(const std::string &s)
{
    std::string out = "\"";
    for (char c : s) {
        if (c == '"') {
            out += "\"\"";
        } else if (c == '\n' || c == '\r') {
            out += ' ';
        } else {
            out += c;
        }
    }
    return out + "\"";
}

// The CLI stages these files (outfile.hpp StagedFiles): written in place here, a FIFO or a
// device included, and renamed by the caller when the run succeeded.
FILE *open_csv_file(const std::string &path)
{
    FILE *f = std::fopen(path.c_str(), "w");
    if (f == nullptr) {
        throw Error(path + ": cannot create: " + std::strerror(errno));
    }
    return f;
}

void finish_csv_file(FILE *&f, const std::string &path, bool failed)
{
    if (f == nullptr) {
        return;
    }
    const bool ok = std::fflush(f) == 0 && !failed;
    const bool closed = std::fclose(f) == 0;
    f = nullptr;
    if (!ok || !closed) {
        throw Error(path + ": write failed");
    }
}

} // namespace

Channels channels_for_prefix(const std::string &prefix)
{
    for (char c : prefix) {
        const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                        (c >= '0' && c <= '9') || c == '_' || c == '.' || c == '/' || c == '-';
        if (!ok) {
            throw InputError("--channel: '" + prefix +
                             "': only letters, digits and _ . / - allowed");
        }
    }
    if (prefix.empty()) {
        throw InputError(
            "--channel: expected a non-empty prefix (channels are PREFIX_TELEMETRY, PREFIX_EVENT)");
    }
    if (prefix.size() + 10 > 63) {
        throw InputError("--channel: '" + prefix + "': too long (channels are at most 63 bytes)");
    }
    Channels ch;
    ch.telemetry = prefix + "_TELEMETRY";
    ch.event = prefix + "_EVENT";
    return ch;
}

CheckSpec parse_check_spec(const std::string &text)
{
    CheckSpec s;
    bool have_rate = false, have_duration = false;
    size_t start = 0;
    while (start <= text.size()) {
        size_t comma = text.find(',', start);
        if (comma == std::string::npos) {
            comma = text.size();
        }
        const std::string item = text.substr(start, comma - start);
        start = comma + 1;
        const size_t eq = item.find('=');
        if (eq == std::string::npos) {
            throw InputError(
                "--check: '" + item +
                "': expected KEY=VALUE (rate, min-fraction, duration, late-ms, max-missing, wait)");
        }
        const std::string key = item.substr(0, eq), val = item.substr(eq + 1);
        char *end = nullptr;
        errno = 0;
        const double v = std::strtod(val.c_str(), &end);
        if (val.empty() || *end != '\0' || errno != 0 || !std::isfinite(v)) {
            throw InputError("--check: " + key + ": expected a number, found '" + val + "'");
        }
        if (key == "rate") {
            if (!(v > 0)) {
                throw InputError("--check: rate: expected a rate > 0 Hz, found " + val);
            }
            s.rate_hz = v;
            have_rate = true;
        } else if (key == "min-fraction") {
            if (!(v > 0 && v <= 1)) {
                throw InputError("--check: min-fraction: expected a value in (0, 1], found " + val);
            }
            s.min_fraction = v;
        } else if (key == "duration") {
            if (!(v > 0)) {
                throw InputError("--check: duration: expected a duration > 0 s, found " + val);
            }
            s.duration_s = v;
            have_duration = true;
        } else if (key == "late-ms") {
            if (!(v > 0)) {
                throw InputError("--check: late-ms: expected a time > 0 ms, found " + val);
            }
            s.late_ms = v;
        } else if (key == "max-missing") {
            if (!(v >= 0) || v != std::floor(v) || v > 1e15) {
                throw InputError("--check: max-missing: expected an integer >= 0, found " + val);
            }
            s.max_missing = static_cast<int64_t>(v);
        } else if (key == "wait") {
            if (!(v >= 0)) {
                throw InputError("--check: wait: expected a time >= 0 s, found " + val);
            }
            s.wait_s = v;
        } else {
            throw InputError("--check: unknown key '" + key +
                             "' (known: rate, min-fraction, duration, late-ms, max-missing, wait)");
        }
        if (comma == text.size()) {
            break;
        }
    }
    if (!have_rate || !have_duration) {
        throw InputError("--check: '" + text + "': rate=HZ and duration=S are required");
    }
    return s;
}

std::string decode_telemetry(const void *data, size_t size, telemetry_t &t)
{
    if (size > 0x7FFFFFFFu || t.decode(data, 0, static_cast<int>(size)) < 0) {
        return "cannot decode " + std::to_string(size) +
               " bytes as endless.telemetry_t (wrong type fingerprint or truncated)";
    }
    if (t.n_cables < 1 || t.n_cables > k_array_cables) {
        return "n_cables " + std::to_string(t.n_cables) + " outside 1.." +
               std::to_string(k_array_cables);
    }
    if (t.decimation < 1) {
        return "decimation " + std::to_string(t.decimation) + " < 1";
    }
    if (t.cycle < 0) {
        return "cycle " + std::to_string(t.cycle) + " < 0";
    }
    const int n = t.n_cables;
    const bool finite = std::isfinite(t.t_traj_s) && finite_all(t.position_cmd_m, 3) &&
                        finite_all(t.rpy_cmd_rad, 3) && finite_all(t.position_est_m, 3) &&
                        finite_all(t.rpy_est_rad, 3) && std::isfinite(t.tracking_error_m) &&
                        finite_all(t.length_cmd_m, n) && finite_all(t.length_meas_m, n) &&
                        finite_all(t.cable_speed_mps, n) && finite_all(t.force_n, n) &&
                        std::isfinite(t.f_min_n) && std::isfinite(t.f_max_n);
    if (!finite) {
        return "a non-finite value (NaN or infinity) in cycle " + std::to_string(t.cycle);
    }
    return "";
}

std::string decode_event(const void *data, size_t size, event_t &e)
{
    if (size > 0x7FFFFFFFu || e.decode(data, 0, static_cast<int>(size)) < 0) {
        return "cannot decode " + std::to_string(size) +
               " bytes as endless.event_t (wrong type fingerprint or truncated)";
    }
    if (!std::isfinite(e.value) || !std::isfinite(e.limit)) {
        return "event of cycle " + std::to_string(e.cycle) + ": non-finite value or limit";
    }
    return "";
}

// ---------------------------------------------------------------------------------------
// CSV

std::string telemetry_csv_header(int n_cables)
{
    std::string h = "recv_utime";
    for (const auto &f : telemetry_scalar_fields()) {
        for (int k = 0; k < f.count; k++) {
            h += ',';
            h += f.column(k);
        }
    }
    h += ",missing_before,late";
    for (int i = 0; i < n_cables; i++) {
        for (const auto &f : telemetry_cable_fields()) {
            h += ',';
            h += f.column(i);
        }
    }
    return h + '\n';
}

std::string telemetry_csv_row(int64_t recv_utime, const telemetry_t &t, int n_cables,
                              int64_t missing_before, bool late)
{
    std::string r = std::to_string(recv_utime);
    for (const auto &f : telemetry_scalar_fields()) {
        for (int k = 0; k < f.count; k++) {
            r += ',';
            r += f.format(t, k);
        }
    }
    r += ',' + std::to_string(missing_before) + (late ? ",1" : ",0");
    for (int i = 0; i < n_cables; i++) {
        for (const auto &f : telemetry_cable_fields()) {
            r += ',';
            r += f.format(t, i);
        }
    }
    return r + '\n';
}

std::string event_csv_header()
{
    return "recv_utime,utime,cycle,code,severity,state,cable,bus,node,value,limit,text\n";
}

std::string event_csv_row(int64_t recv_utime, const event_t &e)
{
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%" PRId64 ",%" PRId64 ",%" PRId64 ",%d,%d,%d,%d,%d,%d,%.17g,%.17g,", recv_utime,
                  e.utime, e.cycle, e.code, e.severity, e.state, e.cable, e.bus, e.node, e.value,
                  e.limit);
    return buf + csv_quote(e.text) + '\n';
}

// ---------------------------------------------------------------------------------------
// Monitor

Monitor::Monitor(Channels channels, double late_ms) : ch_(std::move(channels)), late_ms_(late_ms) {}

Monitor::~Monitor()
{
    // not closed by close_csv (an exception on the way): the caller removes the staged files
    if (csv_ != nullptr) {
        std::fclose(csv_);
    }
    if (ev_csv_ != nullptr) {
        std::fclose(ev_csv_);
    }
}

void Monitor::open_csv(const std::string &path, const std::string &events_path)
{
    if (!path.empty()) {
        csv_ = open_csv_file(path);
        csv_path_ = path;
    }
    if (!events_path.empty()) {
        ev_csv_ = open_csv_file(events_path);
        ev_csv_path_ = events_path;
        if (std::fputs(event_csv_header().c_str(), ev_csv_) < 0) {
            csv_failed_ = true;
        }
    }
}

void Monitor::close_csv()
{
    if (csv_ != nullptr && n_cables_ == 0) {
        // no telemetry: the header still says what the columns would have been
        if (std::fputs(telemetry_csv_header(0).c_str(), csv_) < 0) {
            csv_failed_ = true;
        }
    }
    const bool failed = csv_failed_;
    finish_csv_file(csv_, csv_path_, failed);
    finish_csv_file(ev_csv_, ev_csv_path_, failed);
}

void Monitor::set_window(double duration_s)
{
    window_us_ = duration_s > 0 ? static_cast<int64_t>(std::llround(duration_s * 1e6)) : 0;
}

void Monitor::problem(const std::string &what)
{
    if (problems_.size() < k_max_problems) {
        problems_.push_back(what);
    }
}

void Monitor::handle(int64_t recv_utime, const std::string &channel, const void *data, size_t size)
{
    if (done_) {
        return;
    }
    if (window_us_ > 0 && counts_.telemetry > 0 &&
        recv_utime - counts_.first_recv_utime > window_us_) {
        done_ = true;
        return;
    }
    if (channel == ch_.telemetry) {
        telemetry(recv_utime, data, size);
    } else if (channel == ch_.event) {
        event(recv_utime, data, size);
    }
}

void Monitor::telemetry(int64_t recv_utime, const void *data, size_t size)
{
    telemetry_t t;
    const std::string why = decode_telemetry(data, size, t);
    if (!why.empty()) {
        counts_.malformed++;
        problem("malformed telemetry after cycle " +
                (last_ ? std::to_string(last_->cycle) : std::string("(none)")) + ": " + why);
        return;
    }
    if (n_cables_ == 0) {
        n_cables_ = t.n_cables;
        if (csv_ != nullptr && std::fputs(telemetry_csv_header(n_cables_).c_str(), csv_) < 0) {
            csv_failed_ = true;
        }
    } else if (t.n_cables != n_cables_) {
        counts_.malformed++;
        problem("malformed telemetry of cycle " + std::to_string(t.cycle) +
                ": n_cables changed from " + std::to_string(n_cables_) + " to " +
                std::to_string(t.n_cables));
        return;
    }
    int64_t missing_before = 0;
    if (last_) {
        const int64_t expected = last_->cycle + last_->decimation;
        if (t.cycle <= last_->cycle) {
            counts_.out_of_order++;
            problem("cycle " + std::to_string(t.cycle) + " received after cycle " +
                    std::to_string(last_->cycle) + " (duplicate or out of order)");
            return;
        }
        if (t.cycle > expected) {
            const int64_t d = last_->decimation;
            missing_before = (t.cycle - last_->cycle + d - 1) / d - 1;
            counts_.gaps++;
            counts_.missing += missing_before;
            problem("cycle " + std::to_string(t.cycle) + ": " + std::to_string(missing_before) +
                    " message(s) missing (cycle " + std::to_string(last_->cycle) + " -> " +
                    std::to_string(t.cycle) + ", decimation " + std::to_string(d) + ")");
        }
    }
    const int64_t latency = recv_utime - t.utime;
    const bool late = static_cast<double>(latency) > late_ms_ * 1000.0;
    if (late) {
        counts_.late++;
        problem("cycle " + std::to_string(t.cycle) + ": late, received " +
                fmt("%.1f", static_cast<double>(latency) / 1000.0) + " ms after its utime");
    }
    if (counts_.telemetry == 0) {
        counts_.first_recv_utime = recv_utime;
        counts_.latency_max_us = latency;
    }
    counts_.latency_max_us = std::max(counts_.latency_max_us, latency);
    counts_.last_recv_utime = recv_utime;
    counts_.telemetry++;
    if (csv_ != nullptr &&
        std::fputs(telemetry_csv_row(recv_utime, t, n_cables_, missing_before, late).c_str(),
                   csv_) < 0) {
        csv_failed_ = true;
    }
    rate_window_.emplace_back(recv_utime, t.cycle);
    while (rate_window_.size() > 2 && recv_utime - rate_window_.front().first > 1000000) {
        rate_window_.pop_front();
    }
    last_ = t;
    if (csv_failed_) {
        throw Error(csv_path_ + ": write failed");
    }
}

void Monitor::event(int64_t recv_utime, const void *data, size_t size)
{
    event_t e;
    const std::string why = decode_event(data, size, e);
    if (!why.empty()) {
        counts_.malformed++;
        problem("malformed event: " + why);
        return;
    }
    counts_.events++;
    events_.push_back(e);
    if (events_.size() > k_recent_events) {
        events_.pop_front();
    }
    if (ev_csv_ != nullptr && std::fputs(event_csv_row(recv_utime, e).c_str(), ev_csv_) < 0) {
        csv_failed_ = true;
    }
    if (csv_failed_) {
        throw Error(ev_csv_path_ + ": write failed");
    }
}

CheckResult Monitor::check(const CheckSpec &spec) const
{
    const MonitorCounts &c = counts_;
    const double expected = spec.rate_hz * spec.duration_s;
    const double fraction = expected > 0 ? static_cast<double>(c.telemetry) / expected : 0;
    std::vector<std::string> fails;
    if (c.telemetry == 0) {
        fails.push_back("no telemetry on " + ch_.telemetry);
    } else if (fraction < spec.min_fraction) {
        fails.push_back("too few messages");
    }
    if (c.missing > spec.max_missing) {
        fails.push_back("missing");
    }
    if (c.malformed > 0) {
        fails.push_back("malformed");
    }
    if (c.late > 0) {
        fails.push_back("late");
    }
    if (c.out_of_order > 0) {
        fails.push_back("out of order");
    }
    const double span_s = static_cast<double>(c.last_recv_utime - c.first_recv_utime) / 1e6;
    const double rate =
        (c.telemetry > 1 && span_s > 0) ? static_cast<double>(c.telemetry - 1) / span_s : 0;
    CheckResult r;
    r.pass = fails.empty();
    std::string head = r.pass ? "check PASS: " : "check FAIL (";
    if (!r.pass) {
        for (size_t i = 0; i < fails.size(); i++) {
            head += (i ? ", " : "") + fails[i];
        }
        head += "): ";
    }
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%" PRId64
                  " telemetry messages in %.3f s (%.2f Hz; expected %.0f at %g Hz: fraction %.3f, "
                  "min %g), missing %" PRId64 " in %" PRId64 " gap(s) (allowed %" PRId64
                  "), malformed %" PRId64 ", late %" PRId64
                  " (> %g ms; max latency %.3f ms), out of order %" PRId64 ", events %" PRId64,
                  c.telemetry, span_s, rate, expected, spec.rate_hz, fraction, spec.min_fraction,
                  c.missing, c.gaps, spec.max_missing, c.malformed, c.late, spec.late_ms,
                  static_cast<double>(c.latency_max_us) / 1000.0, c.out_of_order, c.events);
    r.line = head + buf;
    return r;
}

std::string Monitor::live_view(int64_t now_utime) const
{
    std::string v = "endless monitor: " + ch_.telemetry + ", " + ch_.event + "\n\n";
    char buf[512];
    const MonitorCounts &c = counts_;
    if (!last_) {
        v += "waiting for telemetry...\n";
    } else {
        const telemetry_t &t = *last_;
        double msg_rate = 0, cycle_rate = 0;
        if (rate_window_.size() >= 2) {
            const double dt =
                static_cast<double>(rate_window_.back().first - rate_window_.front().first) / 1e6;
            if (dt > 0) {
                msg_rate = static_cast<double>(rate_window_.size() - 1) / dt;
                cycle_rate =
                    static_cast<double>(rate_window_.back().second - rate_window_.front().second) /
                    dt;
            }
        }
        const double age_s = static_cast<double>(now_utime - c.last_recv_utime) / 1e6;
        std::snprintf(buf, sizeof buf,
                      "state %s   cycle %" PRId64
                      "   t %.3f s   %.1f msg/s, %.1f cycles/s (decimation %d)%s\n",
                      state_name(t.state).c_str(), t.cycle, t.t_traj_s, msg_rate, cycle_rate,
                      t.decimation, age_s > 1.0 ? "   NO TELEMETRY FOR > 1 s" : "");
        v += buf;
        std::snprintf(buf, sizeof buf,
                      "loop  period %d us   wake latency %d us (max %d)   compute %d us (max %d)   "
                      "overruns %" PRId64 "\n",
                      t.period_us, t.wake_latency_us, t.wake_latency_max_us, t.compute_us,
                      t.compute_max_us, t.overruns);
        v += buf;
        std::snprintf(buf, sizeof buf,
                      "CAN   tx %" PRId64 "   rx %" PRId64 "   error frames %" PRId64
                      "   ENOBUFS %" PRId64 "   buses %d\n",
                      t.can_tx_frames, t.can_rx_frames, t.can_error_frames, t.can_tx_enobufs,
                      t.n_buses);
        v += buf;
        std::snprintf(
            buf, sizeof buf,
            "pose  cmd (%.4f, %.4f, %.4f) m (%.2f, %.2f, %.2f) deg   est (%.4f, %.4f, %.4f) m   "
            "tracking error %.2f mm\n",
            t.position_cmd_m[0], t.position_cmd_m[1], t.position_cmd_m[2],
            t.rpy_cmd_rad[0] * 57.29577951308232, t.rpy_cmd_rad[1] * 57.29577951308232,
            t.rpy_cmd_rad[2] * 57.29577951308232, t.position_est_m[0], t.position_est_m[1],
            t.position_est_m[2], t.tracking_error_m * 1e3);
        v += buf;
        std::snprintf(buf, sizeof buf,
                      "\ncable  length cmd [m]  meas [m]  speed [m/s]  force [N] (%.1f..%.1f)  "
                      "statusword  drive\n",
                      static_cast<double>(t.f_min_n), static_cast<double>(t.f_max_n));
        v += buf;
        for (int i = 0; i < t.n_cables; i++) {
            const bool out = t.force_n[i] < t.f_min_n || t.force_n[i] > t.f_max_n;
            std::snprintf(buf, sizeof buf, "%5d  %14.4f  %8.4f  %11.4f  %9.2f%s  0x%04X      ",
                          i + 1, static_cast<double>(t.length_cmd_m[i]),
                          static_cast<double>(t.length_meas_m[i]),
                          static_cast<double>(t.cable_speed_mps[i]),
                          static_cast<double>(t.force_n[i]), out ? " OUT OF BAND" : "",
                          static_cast<unsigned>(static_cast<uint16_t>(t.statusword[i])));
            v += buf + drive_name(t.drive_state[i]) + "\n";
        }
    }
    std::snprintf(buf, sizeof buf,
                  "\nmessages %" PRId64 "   missing %" PRId64 " in %" PRId64
                  " gap(s)   malformed %" PRId64 "   late %" PRId64 "   out of order %" PRId64
                  "   events %" PRId64 "\n",
                  c.telemetry, c.missing, c.gaps, c.malformed, c.late, c.out_of_order, c.events);
    v += buf;
    if (!events_.empty()) {
        v += "\nlast events:\n";
        for (const auto &e : events_) {
            static const char *const severity[] = {"info", "warning", "FAULT"};
            std::snprintf(buf, sizeof buf, "  cycle %" PRId64 "  %s  ", e.cycle,
                          (e.severity >= 0 && e.severity <= 2) ? severity[e.severity] : "?");
            v += buf + event_name(e.code) + "  " + e.text.substr(0, 100) + "\n";
        }
    }
    if (!problems_.empty()) {
        v += "\nlast problem: " + problems_.back() + "\n";
    }
    return v;
}

// ---------------------------------------------------------------------------------------
// LCM subscription

namespace
{
void on_message(const lcm::ReceiveBuffer *rbuf, const std::string &channel, Monitor *m)
{
    m->handle(rbuf->recv_utime, channel, rbuf->data, rbuf->data_size);
}
} // namespace

void subscribe_monitor(lcm::LCM &lcm, Monitor &monitor)
{
    // exact channel names: LCM subscriptions are regular expressions, so quote them
    auto quote = [](const std::string &s) {
        std::string q;
        for (char c : s) {
            if (c == '.') {
                q += '\\';
            }
            q += c;
        }
        return q;
    };
    const Channels &ch = monitor.channels();
    lcm.subscribeFunction(quote(ch.telemetry), &on_message, &monitor);
    lcm.subscribeFunction(quote(ch.event), &on_message, &monitor);
}

} // namespace endless
