// Minimal checks for the C++ analysis tests: each failed check prints file:line and the
// message; finish() prints "N passed, M failed" and returns the exit code.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace endless::test
{

struct Counter {
    long passed = 0, failed = 0;
};
inline Counter &counter()
{
    static Counter c;
    return c;
}
inline void check(bool ok, const char *file, int line, const std::string &msg)
{
    if (ok) {
        counter().passed++;
    } else {
        counter().failed++;
        std::fprintf(stderr, "%s:%d: check failed: %s\n", file, line, msg.c_str());
    }
}
// The cases run() runs: every one, those named by `--only A,B,...`, or all but those named by
// `--except A,B,...` (select_cases), so that CMake can register a long test as several that
// CTest runs in parallel (tests/host/analysis/CMakeLists.txt: the part `*` is `--except` the
// others, so a new case always runs). `--list` prints the selected cases ("listed case: NAME")
// instead of running them.
struct Selection {
    std::vector<std::string> only, except, seen;
    bool list = false;
};
inline Selection &selection()
{
    static Selection s;
    return s;
}
inline long &cases_run()
{
    static long n = 0;
    return n;
}
// Reads `--only A,B,...`, `--except A,B,...` and `--list` from the command line; returns false
// (after a message) on anything else or on both --only and --except.
inline bool select_cases(int argc, char **argv)
{
    Selection &sel = selection();
    for (int i = 1; i < argc; i++) {
        const std::string a = argv[i];
        if ((a == "--only" || a == "--except") && i + 1 < argc) {
            std::stringstream ss(argv[++i]);
            std::string n;
            while (std::getline(ss, n, ',')) {
                if (!n.empty()) {
                    (a == "--only" ? sel.only : sel.except).push_back(n);
                }
            }
        } else if (a == "--list") {
            sel.list = true;
        } else {
            std::fprintf(
                stderr,
                "usage: %s [--only CASE,... | --except CASE,...] [--list] (unexpected '%s')\n",
                argv[0], a.c_str());
            return false;
        }
    }
    if (!sel.only.empty() && !sel.except.empty()) {
        std::fprintf(stderr, "%s: --only and --except exclude each other\n", argv[0]);
        return false;
    }
    return true;
}
// run a named case (when selected), turning an unexpected exception into a failure
inline void run(const char *name, const std::function<void()> &body)
{
    Selection &sel = selection();
    sel.seen.push_back(name);
    auto named = [&](const std::vector<std::string> &v) {
        return std::find(v.begin(), v.end(), std::string(name)) != v.end();
    };
    if ((!sel.only.empty() && !named(sel.only)) || named(sel.except)) {
        return;
    }
    if (sel.list) {
        std::printf("listed case: %s\n", name);
        return;
    }
    cases_run()++;
    const auto t0 = std::chrono::steady_clock::now();
    try {
        body();
    } catch (const std::exception &e) {
        counter().failed++;
        std::fprintf(stderr, "%s: unexpected exception: %s\n", name, e.what());
    }
    std::printf("case %s: %.1f s\n", name,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}
// whole file as a string ("" if it cannot be read)
inline std::string slurp(const std::string &path)
{
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}
// a new empty directory under the system's temporary directory
inline std::string temp_dir(const std::string &tag)
{
    std::string t =
        (std::filesystem::temp_directory_path() / ("endless-" + tag + "-XXXXXX")).string();
    if (mkdtemp(t.data()) == nullptr) {
        throw std::runtime_error("mkdtemp failed");
    }
    return t;
}
inline int finish()
{
    // a selection naming a case that does not exist must not pass by running nothing
    const Selection &sel = selection();
    for (const auto *names : {&sel.only, &sel.except}) {
        for (const std::string &n : *names) {
            if (std::find(sel.seen.begin(), sel.seen.end(), n) == sel.seen.end()) {
                counter().failed++;
                std::fprintf(stderr, "%s names case '%s', which does not exist\n",
                             names == &sel.only ? "--only" : "--except", n.c_str());
            }
        }
    }
    std::printf("%ld passed, %ld failed\n", counter().passed, counter().failed);
    return counter().failed == 0 ? 0 : 1;
}

} // namespace endless::test

#define CHECK(cond) ::endless::test::check((cond), __FILE__, __LINE__, #cond)
#define CHECK_MSG(cond, msg) ::endless::test::check((cond), __FILE__, __LINE__, (msg))
// expect `expr` to throw an exception of type T whose message contains `needle`
#define CHECK_THROWS(T, expr, needle)                                                              \
    do {                                                                                           \
        bool thrown_ = false;                                                                      \
        std::string what_;                                                                         \
        try {                                                                                      \
            (void)(expr);                                                                          \
        } catch (const T &e_) {                                                                    \
            thrown_ = true;                                                                        \
            what_ = e_.what();                                                                     \
        }                                                                                          \
        ::endless::test::check(thrown_ &&what_.find(needle) != std::string::npos, __FILE__,        \
                               __LINE__,                                                           \
                               std::string(#expr " should throw containing '") + (needle) +        \
                                   "', got '" + what_ + "'");                                      \
    } while (0)
