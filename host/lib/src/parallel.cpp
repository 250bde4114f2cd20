// parallel_for (parallel.hpp): one pool and one progress report for every long host run.
#include "endless/host/parallel.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace endless
{

namespace
{

using Clock = std::chrono::steady_clock;

std::string duration_text(double s)
{
    char buf[32];
    if (!(s >= 0) || s > 360000) {
        return "?";
    }
    const long t = static_cast<long>(s + 0.5);
    if (t >= 3600) {
        std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
    } else if (t >= 60) {
        std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
    } else {
        std::snprintf(buf, sizeof buf, "%lds", t);
    }
    return buf;
}

class Reporter
{
  public:
    Reporter(const char *label, long units)
        : label_(label), units_(units), tty_(::isatty(STDERR_FILENO) != 0), t0_(Clock::now()),
          last_line_(t0_)
    {
    }
    void update(long done, bool final)
    {
        const auto now = Clock::now();
        const double elapsed = std::chrono::duration<double>(now - t0_).count();
        const int pct = units_ > 0 ? static_cast<int>(100 * done / units_) : 100;
        const double left = done > 0 ? elapsed * static_cast<double>(units_ - done) / done : -1;
        if (tty_) {
            if (pct == shown_ && !final && now - last_line_ < std::chrono::seconds(1)) {
                return;
            }
            shown_ = pct;
            last_line_ = now;
            const int width = 30, fill = pct * width / 100;
            std::fprintf(stderr, "\r%s [%s%s] %3d%% %ld/%ld, %s %s   %s", label_,
                         std::string(static_cast<size_t>(fill), '#').c_str(),
                         std::string(static_cast<size_t>(width - fill), '.').c_str(), pct, done,
                         units_,
                         final ? duration_text(elapsed).c_str() : duration_text(left).c_str(),
                         final ? "taken" : "left", final ? "\n" : "");
        } else {
            // a log, a pipe, CI: a line now and then, none for a short run
            if (final || now - last_line_ < std::chrono::seconds(10)) {
                return;
            }
            last_line_ = now;
            std::fprintf(stderr, "%s: %d%% (%ld/%ld), %s left\n", label_, pct, done, units_,
                         duration_text(left).c_str());
        }
        std::fflush(stderr);
    }
    void abandon()
    {
        if (tty_) {
            std::fprintf(stderr, "\n");
        }
    }

  private:
    const char *label_;
    long units_;
    bool tty_;
    Clock::time_point t0_, last_line_;
    int shown_ = -1;
};

} // namespace

void parallel_for(int threads, bool progress, const char *label, long units,
                  const std::function<void(int worker, long unit)> &work)
{
    std::atomic<long> next{0}, done{0};
    std::atomic<bool> stop{false};
    std::exception_ptr error;
    std::mutex mu;
    std::condition_variable cv;
    int running = threads;
    auto body = [&](int t) {
        try {
            for (;;) {
                const long u = next.fetch_add(1);
                if (u >= units || stop) {
                    break;
                }
                work(t, u);
                done++;
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(mu);
            if (!error) {
                error = std::current_exception();
            }
            stop = true;
        }
        std::lock_guard<std::mutex> lock(mu);
        running--;
        cv.notify_all();
    };
    if (threads <= 1 && !progress) {
        body(0);
    } else {
        Reporter rep(label, units);
        std::vector<std::thread> pool;
        pool.reserve(static_cast<size_t>(threads));
        for (int t = 0; t < threads; t++) {
            pool.emplace_back(body, t);
        }
        {
            std::unique_lock<std::mutex> lock(mu);
            while (running > 0) {
                cv.wait_for(lock, std::chrono::milliseconds(100));
                if (progress && running > 0) {
                    lock.unlock();
                    rep.update(done.load(), false);
                    lock.lock();
                }
            }
        }
        for (auto &th : pool) {
            th.join();
        }
        if (progress && !error) {
            rep.update(done.load(), true);
        } else if (progress) {
            rep.abandon();
        }
    }
    if (error) {
        std::rethrow_exception(error);
    }
}

} // namespace endless
