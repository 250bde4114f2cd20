// endless reproduce --quick: every file is written, the tables hold every method, the
// numbers keep the paper's ordering; bad arguments exit 2 and write nothing.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <sys/wait.h>

#include "check.hpp"

namespace
{

int run(const std::string &cmd)
{
    int rc = std::system((cmd + " >/dev/null 2>/tmp/endless-test-reproduce.err").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

bool exists(const std::string &p)
{
    struct stat st;
    return ::stat(p.c_str(), &st) == 0;
}

using endless::test::slurp;

} // namespace

int main()
{
    char tmpl[] = "/tmp/endless-test-reproduce-XXXXXX";
    const std::string tmp = ::mkdtemp(tmpl);
    const std::string cli = ENDLESS_CLI;
    endless::test::run("quick reproduction", [&] {
        const std::string out = tmp + "/docs";
        CHECK(run(cli + " reproduce --quick --quiet -o " + out) == 0);
        for (const char *f : {"reproduction.md", "reproduction.json", "figures/fig3-forces.png",
                              "figures/fig3-forces.svg", "figures/fig4-hull.png",
                              "figures/section-xz.png", "figures/section-xy.png"}) {
            CHECK_MSG(exists(out + "/" + f), std::string("missing ") + f);
        }
        const std::string md = slurp(out + "/reproduction.md");
        for (const char *m :
             {"| cf | 10 |", "| icf | 100 |", "| dykstra | 10 |", "| exact | 100 |"}) {
            CHECK_MSG(md.find(m) != std::string::npos, std::string("table row ") + m);
        }
        const auto j = nlohmann::json::parse(slurp(out + "/reproduction.json"));
        for (double fmax : {10.0, 100.0}) {
            double v[4] = {0, 0, 0, 0};
            for (const auto &h : j["hull"]) {
                if (h["f_max_N"].get<double>() != fmax) {
                    continue;
                }
                const std::string m = h["method"];
                const int k = m == "cf" ? 0 : m == "icf" ? 1 : m == "dykstra" ? 2 : 3;
                v[k] = h["volume_m3"].get<double>();
            }
            CHECK_MSG(v[0] > 0 && v[0] < v[1], "hull: CF below ICF");
            CHECK_MSG(v[1] <= v[3] * 1.02, "hull: ICF not above exact");
            CHECK_MSG(v[2] <= v[3] * 1.02, "hull: Dykstra not above exact");
            double g[3] = {0, 0, 0};
            for (const auto &r : j["grid"]) {
                if (r["f_max_N"].get<double>() != fmax) {
                    continue;
                }
                const std::string m = r["method"];
                g[m == "cf" ? 0 : m == "icf" ? 1 : 2] = r["volume_m3"].get<double>();
            }
            CHECK_MSG(g[0] <= g[1] && g[1] <= g[2], "grid: CF <= ICF <= exact");
        }
    });
    endless::test::run("bad arguments", [&] {
        const std::string out = tmp + "/bad";
        CHECK(run(cli + " reproduce --threads 0 -o " + out) == 2);
        CHECK(run(cli + " reproduce --bogus -o " + out) == 2);
        CHECK(run(cli + " reproduce extra -o " + out) == 2);
        CHECK(!exists(out));
        CHECK(run(cli + " reproduce --help") == 0);
    });
    (void)std::system(("rm -rf '" + tmp + "'").c_str());
    return endless::test::finish();
}
