// Minimal checks for the C++ analysis tests: each failed check prints file:line and the
// message; finish() prints "N passed, M failed" and returns the exit code.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>

namespace endless::test {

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
// run a named case, turning an unexpected exception into a failure
inline void run(const char *name, const std::function<void()> &body)
{
    try {
        body();
    } catch (const std::exception &e) {
        counter().failed++;
        std::fprintf(stderr, "%s: unexpected exception: %s\n", name, e.what());
    }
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
    std::printf("%ld passed, %ld failed\n", counter().passed, counter().failed);
    return counter().failed == 0 ? 0 : 1;
}

} // namespace endless::test

#define CHECK(cond) ::endless::test::check((cond), __FILE__, __LINE__, #cond)
#define CHECK_MSG(cond, msg) ::endless::test::check((cond), __FILE__, __LINE__, (msg))
// expect `expr` to throw an exception of type T whose message contains `needle`
#define CHECK_THROWS(T, expr, needle)                                                          \
    do {                                                                                       \
        bool thrown_ = false;                                                                  \
        std::string what_;                                                                     \
        try {                                                                                  \
            (void)(expr);                                                                      \
        } catch (const T &e_) {                                                                \
            thrown_ = true;                                                                    \
            what_ = e_.what();                                                                 \
        }                                                                                      \
        ::endless::test::check(thrown_ && what_.find(needle) != std::string::npos, __FILE__,   \
                               __LINE__,                                                       \
                               std::string(#expr " should throw containing '") + (needle) +    \
                                   "', got '" + what_ + "'");                                  \
    } while (0)
