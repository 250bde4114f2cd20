// Keep-up benchmark of endless monitor: a publisher thread sends the full 12-cable
// telemetry of sequence.hpp at 1 kHz (decimation 1) while the monitor (the library the CLI
// uses, with CSV output) receives it; prints what arrived, the gaps and the latency.
//
//   bench_monitor [--url URL] [--seconds S] [--rate HZ] [--cables M] [--no-csv]
//
// UDP multicast (the default URL) only inside a private network namespace:
//   tests/support/netns-run build/release/tests/host/monitor/bench_monitor --seconds 10
// memq:// runs publisher and monitor on one thread (publish, then handle), for the
// smoke test. Exit 0 when every message arrived in order, well formed, 1 otherwise.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "endless/host/monitor.hpp"
#include "sequence.hpp"

namespace
{

int64_t wall_us()
{
    return std::chrono::duration_cast<std::chrono::microseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
}
double thread_cpu_s()
{
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

struct Ctx {
    endless::Monitor *mon;
    std::vector<int64_t> latency_us;
};

void on_message(const lcm::ReceiveBuffer *rbuf, const std::string &channel, Ctx *ctx)
{
    if (rbuf->data_size >= 16) {
        const auto *p = static_cast<const uint8_t *>(rbuf->data) + 8; // after the type hash
        int64_t utime = 0;
        for (int i = 0; i < 8; i++) {
            utime = (utime << 8) | p[i];
        }
        ctx->latency_us.push_back(rbuf->recv_utime - utime);
    }
    ctx->mon->handle(rbuf->recv_utime, channel, rbuf->data, rbuf->data_size);
}

} // namespace

int main(int argc, char **argv)
{
    std::string url = "udpm://239.255.76.67:7667?ttl=0";
    double seconds = 10, rate = 1000;
    int cables = 12;
    bool csv = true;
    for (int i = 1; i < argc; i++) {
        const std::string a = argv[i];
        if (a == "--no-csv") {
            csv = false;
            continue;
        }
        if (i + 1 >= argc) {
            std::fprintf(stderr, "bench_monitor: %s needs a value\n", a.c_str());
            return 2;
        }
        const char *v = argv[++i];
        if (a == "--url") {
            url = v;
        } else if (a == "--seconds") {
            seconds = std::atof(v);
        } else if (a == "--rate") {
            rate = std::atof(v);
        } else if (a == "--cables") {
            cables = std::atoi(v);
        } else {
            std::fprintf(stderr, "bench_monitor: unknown option %s\n", a.c_str());
            return 2;
        }
    }
    if (!(seconds > 0) || !(rate > 0) || cables < 1 || cables > 16) {
        std::fprintf(stderr, "bench_monitor: --seconds > 0, --rate > 0, --cables 1..16\n");
        return 2;
    }
    const bool memq = url.rfind("memq://", 0) == 0;
    endless::test::SequenceSpec s;
    s.n_cables = cables;
    s.decimation = 1;
    s.rate_hz = rate;
    const auto count = static_cast<int64_t>(seconds * rate);

    lcm::LCM sub(url);
    if (!sub.good()) {
        std::fprintf(stderr, "bench_monitor: cannot open LCM URL '%s'\n", url.c_str());
        return 1;
    }
    endless::Monitor mon;
    Ctx ctx{&mon, {}};
    ctx.latency_us.reserve(static_cast<size_t>(count));
    sub.subscribeFunction("ENDLESS_TELEMETRY", &on_message, &ctx);
    const std::string csv_path = (std::filesystem::temp_directory_path() /
                                  ("bench-monitor-" + std::to_string(getpid()) + ".csv"))
                                     .string();
    if (csv) {
        mon.open_csv(csv_path, "");
    }

    std::atomic<bool> finished{false};
    size_t msg_bytes = 0;
    auto publish_all = [&](lcm::LCM &pub, bool interleave) {
        const auto start = std::chrono::steady_clock::now();
        for (int64_t k = 0; k < count; k++) {
            std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<int64_t>(
                                                      static_cast<double>(k) * 1e6 / rate)));
            endless::telemetry_t t = endless::test::sequence_message(s, k);
            t.utime = wall_us();
            const auto b = endless::test::encode(t);
            msg_bytes = b.size();
            pub.publish("ENDLESS_TELEMETRY", b.data(), static_cast<unsigned>(b.size()));
            if (interleave) {
                while (pub.handleTimeout(0) > 0) {
                }
            }
        }
        finished = true;
    };

    const double cpu0 = thread_cpu_s();
    const auto t0 = std::chrono::steady_clock::now();
    if (memq) {
        publish_all(sub, true);
    } else {
        lcm::LCM pub(url);
        if (!pub.good()) {
            std::fprintf(stderr, "bench_monitor: cannot open LCM URL '%s' for publishing\n",
                         url.c_str());
            return 1;
        }
        std::thread th([&] { publish_all(pub, false); });
        // receive until the publisher is done and nothing more arrives for 200 ms
        while (true) {
            const int r = sub.handleTimeout(200);
            if (r == 0 && finished) {
                break;
            }
            if (r < 0) {
                std::fprintf(stderr, "bench_monitor: LCM receive failed\n");
                break;
            }
        }
        th.join();
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = thread_cpu_s() - cpu0;
    if (csv) {
        mon.close_csv();
        std::filesystem::remove(csv_path);
    }

    const endless::MonitorCounts &c = mon.counts();
    std::vector<int64_t> lat = ctx.latency_us;
    std::sort(lat.begin(), lat.end());
    auto pct = [&](double p) {
        return lat.empty()
                   ? 0.0
                   : static_cast<double>(
                         lat[std::min(lat.size() - 1,
                                      static_cast<size_t>(p * static_cast<double>(lat.size())))]) /
                         1000.0;
    };
    std::printf("bench_monitor: %s, %d cables, %.0f Hz for %.1f s, %zu-byte messages%s: sent %lld, "
                "received %lld, "
                "missing %lld in %lld gap(s), malformed %lld, out of order %lld; latency p50 %.3f "
                "ms, p99 %.3f ms, "
                "max %.3f ms; receiving thread CPU %.1f %% of one core (%.1f us per message%s)\n",
                url.c_str(), cables, rate, seconds, msg_bytes, csv ? ", CSV on" : "",
                static_cast<long long>(count), static_cast<long long>(c.telemetry),
                static_cast<long long>(c.missing), static_cast<long long>(c.gaps),
                static_cast<long long>(c.malformed), static_cast<long long>(c.out_of_order),
                pct(0.5), pct(0.99), pct(1.0), 100.0 * cpu / wall,
                c.telemetry > 0 ? cpu / static_cast<double>(c.telemetry) * 1e6 : 0.0,
                memq ? ", publisher included" : "");
    const bool ok =
        c.telemetry == count && c.missing == 0 && c.malformed == 0 && c.out_of_order == 0;
    return ok ? 0 : 1;
}
