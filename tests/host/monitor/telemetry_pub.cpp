// Test publisher of the monitor tests: the known sequence of sequence.hpp, live on an LCM
// URL at its rate, or written into an LCM log file, with an optional gap, malformed message
// and event.
//
//   telemetry_pub (--url URL | --log FILE) [--count N] [--rate HZ] [--decimation D]
//                 [--cables M] [--channel PREFIX] [--gap-at K --gap-len L]
//                 [--malformed-after K] [--event-after K] [--start-delay S]
//
// Messages k in [K, K + L) are not sent; a truncated message follows message K of
// --malformed-after; an event (code 7) follows message K of --event-after. In a log, the
// receive time of a message is its utime + 1 ms. Exit 0, or 2 with one line on bad input.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include <lcm/lcm-cpp.hpp>

#include "endless/host/lcmlog.hpp"
#include "sequence.hpp"

namespace
{

long long number(const char *opt, const char *text)
{
    char *end = nullptr;
    const long long v = std::strtoll(text, &end, 10);
    if (*text == '\0' || *end != '\0' || v < 0) {
        std::fprintf(stderr, "telemetry_pub: %s: expected an integer >= 0, found '%s'\n", opt,
                     text);
        std::exit(2);
    }
    return v;
}

} // namespace

int main(int argc, char **argv)
{
    std::string url, log, prefix = "ENDLESS";
    long long count = 100, gap_at = -1, gap_len = 0, malformed_after = -1, event_after = -1,
              delay_ms = 0;
    endless::test::SequenceSpec s;
    for (int i = 1; i < argc; i++) {
        const std::string a = argv[i];
        if (i + 1 >= argc) {
            std::fprintf(stderr, "telemetry_pub: %s needs a value (or is unknown)\n", a.c_str());
            return 2;
        }
        const char *v = argv[++i];
        if (a == "--url") {
            url = v;
        } else if (a == "--log") {
            log = v;
        } else if (a == "--channel") {
            prefix = v;
        } else if (a == "--count") {
            count = number("--count", v);
        } else if (a == "--rate") {
            s.rate_hz = static_cast<double>(number("--rate", v));
        } else if (a == "--decimation") {
            s.decimation = static_cast<int>(number("--decimation", v));
        } else if (a == "--cables") {
            s.n_cables = static_cast<int>(number("--cables", v));
        } else if (a == "--gap-at") {
            gap_at = number("--gap-at", v);
        } else if (a == "--gap-len") {
            gap_len = number("--gap-len", v);
        } else if (a == "--malformed-after") {
            malformed_after = number("--malformed-after", v);
        } else if (a == "--event-after") {
            event_after = number("--event-after", v);
        } else if (a == "--start-delay") {
            delay_ms = number("--start-delay (ms)", v);
        } else {
            std::fprintf(stderr, "telemetry_pub: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    if (url.empty() == log.empty() || s.rate_hz <= 0 || s.decimation < 1 || s.n_cables < 1 ||
        s.n_cables > 16) {
        std::fprintf(
            stderr,
            "telemetry_pub: give one of --url or --log; rate, decimation >= 1, cables 1..16\n");
        return 2;
    }
    const std::string tch = prefix + "_TELEMETRY", ech = prefix + "_EVENT";
    std::unique_ptr<lcm::LCM> lcm;
    std::unique_ptr<endless::LcmLogWriter> writer;
    if (!log.empty()) {
        writer = std::make_unique<endless::LcmLogWriter>(log);
    } else {
        lcm = std::make_unique<lcm::LCM>(url);
        if (!lcm->good()) {
            std::fprintf(stderr, "telemetry_pub: cannot open LCM URL '%s'\n", url.c_str());
            return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    }
    const auto start = std::chrono::steady_clock::now();
    const auto wall0 = std::chrono::duration_cast<std::chrono::microseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
    if (lcm) {
        s.utime0 = wall0; // live: utime is the real send time, as the firmware's would be
    }
    auto send = [&](const std::string &ch, int64_t utime, const std::vector<uint8_t> &b) {
        if (writer) {
            writer->write(utime + 1000, ch, b.data(), b.size());
        } else if (lcm->publish(ch, b.data(), static_cast<unsigned>(b.size())) != 0) {
            std::fprintf(stderr, "telemetry_pub: publish failed\n");
            std::exit(1);
        }
    };
    for (long long k = 0; k < count; k++) {
        if (lcm) {
            std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<int64_t>(
                                                      static_cast<double>(k) * 1e6 / s.rate_hz)));
        }
        const endless::telemetry_t t = endless::test::sequence_message(s, k);
        if (!(k >= gap_at && k < gap_at + gap_len)) {
            send(tch, t.utime, endless::test::encode(t));
        }
        if (k == malformed_after) {
            send(tch, t.utime, endless::test::malformed_bytes(s));
        }
        if (k == event_after) {
            send(ech, t.utime,
                 endless::test::encode(
                     endless::test::sequence_event(s, k, "force of cable 4 above f_max")));
        }
    }
    if (writer) {
        writer->close();
    }
    return 0;
}
