// Bad input tried as an attacker would (issue 18), one case per finding, through the `endless`
// CLI: no file destroyed, no hang, no silent wrong answer, every refusal one line and exit 2
// before the work. The output rules are those of docs/output.md.
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/interference.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"

namespace fs = std::filesystem;
using endless::test::slurp;

namespace
{

const std::string k_src = ENDLESS_SOURCE_DIR;
const std::string k_z12 = k_src + "/robots/z12.json";

struct Run {
    int rc = -1;
    std::string out, err;
};

// `prefix` runs in the same shell first (ulimit, trap)
Run cli(const std::string &args, const std::string &dir, const std::string &prefix = "")
{
    const std::string o = dir + "/.cli.out", e = dir + "/.cli.err";
    const std::string cmd = "cd '" + dir + "' && " + prefix + " " + ENDLESS_CLI + " " + args +
                            " >" + o + " 2>" + e + " </dev/null";
    const int st = std::system(("sh -c \"" + cmd + "\"").c_str());
    Run r;
    r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.out = slurp(o);
    r.err = slurp(e);
    fs::remove(o);
    fs::remove(e);
    return r;
}

bool one_line(const std::string &s)
{
    return !s.empty() && s.find('\n') == s.size() - 1;
}

// exit 2, one line containing `needle`
void refused(const Run &r, const std::string &needle, const std::string &what)
{
    CHECK_MSG(r.rc == 2, what + ": exit " + std::to_string(r.rc) + " (" + r.err + ")");
    CHECK_MSG(one_line(r.err), what + ": one line: " + r.err);
    CHECK_MSG(r.err.find(needle) != std::string::npos, what + ": '" + needle + "' in: " + r.err);
}

void write(const std::string &path, const std::string &text)
{
    std::ofstream(path, std::ios::binary) << text;
}

// nothing named NAME.tmp.* (a staging directory or temporary file) beside `dir/name`
bool no_staging_left(const std::string &dir)
{
    for (const auto &e : fs::directory_iterator(dir)) {
        if (e.path().filename().string().find(".tmp.") != std::string::npos) {
            return false;
        }
    }
    return true;
}

const char k_pack_quick[] = " --grid 0.5 --orientation yaw:4 --quiet";

// 1: a device, a FIFO or a symlink as the output is written through / followed, never replaced
void f01_devices(const std::string &t)
{
    const std::string n = t + "/null";
    const bool have_dev = ::mknod(n.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0;
    if (have_dev) {
        Run r = cli("robot z12 -o null", t);
        struct stat st {
        };
        CHECK_MSG(r.rc == 0, "robot -o device: " + r.err);
        CHECK(::stat(n.c_str(), &st) == 0 && S_ISCHR(st.st_mode));
        r = cli("pack " + k_z12 + " -o null" + k_pack_quick, t);
        CHECK_MSG(r.rc == 0, "pack -o device: " + r.err);
        CHECK(::stat(n.c_str(), &st) == 0 && S_ISCHR(st.st_mode));
    } else {
        std::printf("f01: no mknod here (not root): the device part is skipped\n");
    }
    // a FIFO: what a reader gets is the robot file, and the FIFO stays
    const std::string fifo = t + "/fifo";
    CHECK(::mkfifo(fifo.c_str(), 0666) == 0);
    const std::string got = t + "/from-fifo.json";
    // bounded, and off the test's own stdout/stderr (CTest waits for whatever holds them)
    const int reader = std::system(
        ("timeout 60 cat '" + fifo + "' >'" + got + "' 2>/dev/null </dev/null &").c_str());
    CHECK(reader == 0);
    Run r = cli("robot z12 -o fifo", t);
    CHECK_MSG(r.rc == 0, "robot -o fifo: " + r.err);
    for (int k = 0; k < 200 && slurp(got).find("\n}") == std::string::npos; k++) {
        ::usleep(50000); // the reader writes after the writer closed: wait for it (no timing check)
    }
    struct stat st {
    };
    CHECK(::lstat(fifo.c_str(), &st) == 0 && S_ISFIFO(st.st_mode));
    const Run ref = cli("robot z12", t);
    CHECK_MSG(slurp(got) == ref.out, "the FIFO's reader got the robot file");
    // a symlink is followed: the link stays, its target holds the file
    fs::create_directory(t + "/real");
    fs::create_symlink("real/z12.json", t + "/link.json");
    r = cli("robot z12 -o link.json", t);
    CHECK_MSG(r.rc == 0, "robot -o symlink: " + r.err);
    CHECK(fs::is_symlink(t + "/link.json"));
    CHECK(slurp(t + "/real/z12.json") == ref.out);
    // `-` is standard output for pack as for robot
    r = cli("pack " + k_z12 + " -o -" + k_pack_quick, t);
    CHECK_MSG(r.rc == 0 && r.out.compare(0, 4, "ENDL") == 0,
              "pack -o - writes the image to stdout");
    CHECK(!fs::exists(t + "/-"));
    // anything else is refused before the work: a socket, a directory
    refused(cli("robot z12 -o real", t), "a directory", "robot -o DIR");
    CHECK(no_staging_left(t));
}

// 2: an output that is an input (by device and inode, not by the text of the path)
void f02_same_file(const std::string &t)
{
    fs::copy_file(k_z12, t + "/in.json");
    const std::string before = slurp(t + "/in.json");
    refused(cli("pack in.json -o in.json" + std::string(k_pack_quick), t), "the same file as",
            "pack -o INPUT");
    refused(cli("pack in.json -o x.img --c-array in.json" + std::string(k_pack_quick), t),
            "the same file as", "pack --c-array INPUT");
    fs::create_hard_link(t + "/in.json", t + "/hard.json");
    refused(cli("pack in.json -o hard.json" + std::string(k_pack_quick), t), "the same file as",
            "pack -o HARDLINK-TO-INPUT");
    fs::create_directory(t + "/out");
    refused(
        cli("pack in.json -o out/s2.img --c-array ./out/../out/s2.img" + std::string(k_pack_quick),
            t),
        "the same file as", "pack -o X --c-array X spelt differently");
    CHECK(slurp(t + "/in.json") == before);
    CHECK(!fs::exists(t + "/x.img") && !fs::exists(t + "/out/s2.img"));
    // an input inside the output directory would be replaced with it
    fs::create_directory(t + "/ws");
    fs::copy_file(k_z12, t + "/ws/report.json");
    refused(cli("workspace ws/report.json --grid 0.5 --orientation yaw:4 -o ws", t),
            "holds the input", "workspace -o DIR holding the robot file");
    CHECK(slurp(t + "/ws/report.json") == before);
}

// 8: a directory of outputs is replaced as a whole or not at all
void f08_partial_output(const std::string &t)
{
    const std::string ws = "workspace " + k_z12 + " --hull depth=1 --orientation yaw:4 --quiet";
    Run r = cli(ws + " -o d", t);
    CHECK_MSG(r.rc == 0, "workspace: " + r.err);
    const std::string report = slurp(t + "/d/report.json");
    const std::string stl = slurp(t + "/d/mesh.stl");
    // a write fails after the computation (file size limit as a stand-in for a full disk):
    // the old directory stays as it was, no new file beside the old report, no staging left
    const std::string full = "trap '' XFSZ; ulimit -f 1;";
    r = cli("workspace " + k_z12 + " --hull depth=2 --orientation yaw:4 --quiet -o d", t, full);
    CHECK_MSG(r.rc == 1, "workspace on a full disk fails: " + r.err);
    CHECK(slurp(t + "/d/report.json") == report && slurp(t + "/d/mesh.stl") == stl);
    CHECK(no_staging_left(t));
    // a new directory: none is left at all
    r = cli("workspace " + k_z12 + " --hull depth=2 --orientation yaw:4 --quiet -o new", t, full);
    CHECK_MSG(r.rc == 1, "workspace into a new dir on a full disk fails: " + r.err);
    CHECK(!fs::exists(t + "/new"));
    CHECK(no_staging_left(t));
    // a directory holding something else is refused (it would be replaced), before the work
    fs::create_directory(t + "/mine");
    write(t + "/mine/notes.txt", "keep me");
    refused(cli(ws + " -o mine", t), "holds 'notes.txt'", "workspace -o DIR with other files");
    CHECK(slurp(t + "/mine/notes.txt") == "keep me");
}

// 11 (part): a hull run into an old grid directory leaves no stale points.csv
void f11_stale_points(const std::string &t)
{
    Run r = cli("workspace " + k_z12 + " --grid 0.5 --orientation yaw:4 --quiet -o d", t);
    CHECK_MSG(r.rc == 0 && fs::exists(t + "/d/points.csv"), "grid run: " + r.err);
    r = cli("workspace " + k_z12 + " --hull depth=1 --orientation yaw:4 --quiet -o d", t);
    CHECK_MSG(r.rc == 0, "hull run: " + r.err);
    CHECK_MSG(!fs::exists(t + "/d/points.csv"), "no stale points.csv after a hull run");
    // a repeated -o is refused like every other repeated option
    refused(cli("robot z12 -o a.json -o b.json", t), "-o given twice", "repeated -o");
    refused(cli("workspace " + k_z12 + " --grid 0.5 --quiet --quiet -o d", t),
            "--quiet given twice", "repeated flag");
    refused(cli("pack " + k_z12 + " -o a.img --c-symbol x" + k_pack_quick, t),
            "--c-symbol names the array of --c-array", "--c-symbol without --c-array");
}

// 9 (part): an unwritable -o is refused before the work, exit 2
void f09_refused_first(const std::string &t)
{
    const auto t0 = std::chrono::steady_clock::now();
    refused(cli("pack " + k_z12 + " -o /proc/x", t), "-o /proc/x", "pack -o /proc/x");
    fs::create_symlink("missing/dir/x.img", t + "/dangling");
    refused(cli("pack " + k_z12 + " -o dangling", t), "-o dangling", "pack -o dangling symlink");
    refused(cli("workspace " + k_z12 + " --grid 0.05 -o /proc/x", t), "-o /proc/x",
            "workspace -o /proc/x");
    (void)t0;
}

// a robot file like z12.json with one change (python-free: a text substitution)
std::string z12_with(const std::string &t, const std::string &name, const std::string &from,
                     const std::string &to)
{
    std::string text = slurp(k_z12);
    const size_t at = text.find(from);
    CHECK_MSG(at != std::string::npos, "z12.json holds '" + from + "'");
    if (at != std::string::npos) {
        text.replace(at, from.size(), to);
    }
    write(t + "/" + name, text);
    return name;
}

// Guards a case against the old code's hangs: a CPU-time limit turns one into a failure.
const char k_cpu_guard[] = "ulimit -t 120;";

// 3: an orientation range of 1e300 rad: refused, and the interval search ends anyway
void f03_hang(const std::string &t)
{
    refused(cli("interference " + k_z12 + " --grid 0.5 --orientation range:yaw=0:1e300:5 -o d", t,
                k_cpu_guard),
            "outside [-12.5664, 12.5664] rad", "interference, a 1e300 rad range");
    refused(cli("pack " + k_z12 + " --grid 0.5 --orientation range:yaw=0:1e300:5 -o x.img", t,
                k_cpu_guard),
            "outside [-12.5664, 12.5664] rad", "pack, a 1e300 rad range");
    refused(cli("pack " + k_z12 + " --grid 0.5 --orientation range:yaw=-12:12:5 -o x.img", t),
            "spans more than 4 pi", "pack, a range over 4 pi");
    // the library takes such a set (no parser in between): the recursion is bounded
    endless::Robot robot = endless::load_robot(k_z12);
    endless::InterferenceSpec is;
    is.orientations.spec = "yaw 0 .. 1e300";
    for (int k = 0; k < 5; k++) {
        endless::Orientation o;
        o.yaw = 2.5e299 * k;
        is.orientations.items.push_back(o);
    }
    is.grid.cell = 0.5;
    const endless::InterferenceMap m =
        endless::numeric_interference_map(robot, is, endless::CellRule::centre);
    CHECK(m.cells_set >= 0 && m.grid.size() > 0);
}

// 4: a hull radius of 1e15 m: refused (it overflowed a long and gave volume 0 with exit 0)
void f04_overflow(const std::string &t)
{
    refused(cli("workspace " + k_z12 + " --hull radius=1e15 --orientation yaw:12 -o d", t),
            "radius: expected a length in [0, 1000] m", "workspace --hull radius=1e15");
    CHECK(!fs::exists(t + "/d"));
    endless::Robot robot = endless::load_robot(k_z12);
    endless::WorkspaceSpec spec;
    spec.orientations = endless::OrientationSet::parse("yaw:12");
    endless::HullSpec h;
    h.depth = 1;
    h.max_radius = 1e15;
    CHECK_THROWS(endless::InputError, endless::hull_workspace(robot, spec, h),
                 "expected at most 1e12");
}

// 5: inspect reads what the header declares (at most 64 MiB), not the whole input
void f05_bounded_read(const std::string &t)
{
    // a memory limit turns the old unbounded read into a failure (ASan reserves more than it)
#ifdef ENDLESS_TEST_SANITIZED
    const std::string mem = k_cpu_guard;
#else
    const std::string mem = std::string(k_cpu_guard) + " ulimit -v 1000000;";
#endif
    refused(cli("inspect /dev/zero", t, mem), "bad magic", "inspect /dev/zero");
    // a 3 GB sparse file behind a valid header of 100 bytes
    Run r = cli("pack " + k_z12 + " -o z.img" + std::string(k_pack_quick), t);
    CHECK_MSG(r.rc == 0, "pack: " + r.err);
    std::string img = slurp(t + "/z.img").substr(0, 24);
    img[12] = 100, img[13] = img[14] = img[15] = 0;
    write(t + "/big.img", img);
    fs::resize_file(t + "/big.img", 3ull << 30);
    refused(cli("inspect big.img", t, mem), "big.img", "inspect of a 3 GB file");
    img[12] = 0, img[13] = 0, img[14] = 0, img[15] = 0x10; // 256 MiB declared
    write(t + "/huge.img", img);
    refused(cli("inspect huge.img", t, mem), "more than the 64 MiB endless-fw reads",
            "inspect of a header declaring 256 MiB");
    refused(cli("inspect missing.img", t), "cannot open: No such file or directory",
            "inspect gives the errno");
}

// 6: an enormous grid is refused with its estimate unless --force
void f06_huge_grid(const std::string &t)
{
    const Run r =
        cli("workspace " + k_z12 + " --grid 0.003 --orientation yaw:12 -o d", t, k_cpu_guard);
    refused(r, "pose evaluations", "workspace --grid 0.003");
    CHECK_MSG(r.err.find("--force") != std::string::npos && r.err.find("GB") != std::string::npos,
              "the estimate and --force in: " + r.err);
    CHECK(!fs::exists(t + "/d"));
    refused(cli("pack " + k_z12 + " --grid 0.01 --orientation yaw:3000 -o x.img", t, k_cpu_guard),
            "give --force", "pack at 1 cm with 3000 yaw angles");
    refused(
        cli("interference " + k_z12 + " --grid 0.01 --orientation yaw:360 -o d", t, k_cpu_guard),
        "give --force", "interference at 1 cm");
}

// 7: forces with 100000 orientations writes a plot rsvg-convert reads (exit 0)
void f07_forces_many(const std::string &t)
{
    const Run r = cli("forces " + k_z12 + " --at 0,0,1.5 --orientation yaw:100000 --quiet -o d", t);
    CHECK_MSG(r.rc == 0, "forces yaw:100000: exit " + std::to_string(r.rc) + ": " + r.err);
    CHECK(fs::exists(t + "/d/forces.png") && fs::file_size(t + "/d/forces.png") > 0);
    CHECK_MSG(fs::exists(t + "/d/forces.svg") && fs::file_size(t + "/d/forces.svg") < 2000000,
              "the SVG stays small");
    refused(
        cli("forces " + k_z12 + " --at 0,0,1.5 --orientation range:roll=0:1:1000,yaw=0:1:2000 -o e",
            t),
        "at most 1e6", "forces with 2e6 orientations");
}

// 9: what the image cannot hold is refused before the maps, by JSON path, value and range
void f09_image_fields(const std::string &t)
{
    struct Bad {
        std::string from, to, needle;
    };
    const Bad bad[] = {
        {"\"mass_kg\": 0.0", "\"mass_kg\": 2e6", "platform.mass_kg: 2e+06 is outside [0, 1e+06]"},
        {"\"wrench\": [0.0,", "\"wrench\": [2e9,", "wrench[0]: 2e+09 is outside"},
        {"\"drum_radius_m\": 0.05", "\"drum_radius_m\": 11",
         "cables[0].winch.drum_radius_m: 11 is outside (0, 10]"},
        {"\"gear_ratio\": 10.0", "\"gear_ratio\": 2e6", "cables[0].winch.gear_ratio: 2e+06"},
        {"\"rate_hz\": 500.0", "\"rate_hz\": 2e5",
         "control.rate_hz: 200000 is outside (0, 100000]"},
        {"\"heartbeat_timeout_ms\": 100.0", "\"heartbeat_timeout_ms\": 2e6",
         "control.heartbeat_timeout_ms"},
        {"\"name\": \"endless-z12\"", "\"name\": \"z\\u00e9\"",
         "name: expected 1 to 31 printable ASCII"},
    };
    int k = 0;
    for (const auto &b : bad) {
        const std::string f = z12_with(t, "bad" + std::to_string(k++) + ".json", b.from, b.to);
        refused(cli("pack " + f + " -o x.img", t, k_cpu_guard), b.needle, "pack " + b.to);
    }
    refused(cli("pack " + k_z12 + " --orientation range:yaw=1:0:5 -o x.img", t, k_cpu_guard),
            "a robot image needs A <= B", "pack, a reversed range");
    CHECK(!fs::exists(t + "/x.img"));
}

// 10: control characters and huge values in names and messages
void f10_names_values(const std::string &t)
{
    refused(cli("robot check " + z12_with(t, "nul.json", "\"endless-z12\"", "\"a\\u0000b\""), t),
            "name: expected 1 to 31 printable ASCII characters, found 'a\\x00b'",
            "a NUL in the name");
    refused(cli("robot z12 --name 'a\nb'", t), "--name: expected 1 to 31 printable ASCII",
            "a newline in --name");
    const std::string long_name(10u << 20, 'n');
    write(t + "/long.json", slurp(k_z12).replace(slurp(k_z12).find("endless-z12"), 11, long_name));
    Run r = cli("robot check long.json", t);
    refused(r, "printable ASCII", "a 10 MB name");
    CHECK_MSG(r.err.size() < 300,
              "the message stays short: " + std::to_string(r.err.size()) + " bytes");
    r = cli("interference " +
                z12_with(t, "thick.json", "\"cable_diameter_m\": 0.004",
                         "\"cable_diameter_m\": 1e300") +
                " -o d",
            t, k_cpu_guard);
    refused(r, "1e+300", "a 1e300 m cable");
    CHECK_MSG(r.err.size() < 300 && r.err.find("--anchor-zone") == std::string::npos,
              "short, and no blame on --anchor-zone: " + r.err);
}

// 11: one set of option rules across the commands
void f11_consistency(const std::string &t)
{
    refused(cli("reproduce --threads 1025 -o r", t), "--threads: expected 1 to 1024",
            "reproduce takes the same --threads range");
    refused(cli("workspace " + k_z12 + " --grid 0.5 --dykstra-tol 1e-3 -o d", t),
            "--dykstra-tol applies to --method dykstra only", "--dykstra-tol with icf");
}

// 12: messages that say what is wrong
void f12_messages(const std::string &t)
{
    refused(
        cli("workspace " + k_z12 + " --grid 0.5 --method dykstra --dykstra-iter 99999999999 -o d",
            t),
        "99999999999 is out of range", "--dykstra-iter 99999999999");
    refused(cli("workspace " + k_z12 + " --hull --orientation yaw:12 -o d", t),
            "--hull needs a value, found the option --orientation", "--hull followed by an option");
    write(t + "/empty.lcm", "");
    refused(cli("plot empty.lcm -o p", t), "empty file", "plot of an empty file");
    refused(cli("winchsim --robot " + k_z12 + " --can vcan0 --start 1e300,0,0", t),
            "outside the frame", "winchsim --start 1e300,0,0");
    refused(cli("winchsim --robot " + k_z12 + " --can vcan0 --start 0,0,9", t), "outside the frame",
            "winchsim --start above the frame");
}

// 13: angles with units, printed in the unit given
void f13_units(const std::string &t)
{
    refused(cli("forces " + k_z12 + " --at 0,0,1.5 --orientation rpy:0,0,90 -o d", t),
            "write e.g. 90deg for degrees", "rpy:0,0,90 (90 rad)");
    Run r = cli("forces " + k_z12 + " --at 0,0,1.5 --orientation range:yaw=0deg:90deg:3 -o d", t);
    CHECK_MSG(r.rc == 0, "range in degrees: " + r.err);
    CHECK_MSG(r.out.find(" deg)") != std::string::npos, "printed in degrees: " + r.out);
    const std::string csv = slurp(t + "/d/forces.csv");
    CHECK_MSG(csv.find(",1.5707963267948") != std::string::npos,
              "the CSV column is in rad: " + csv);
    r = cli("forces " + k_z12 + " --at 0,0,1.5 --orientation yaw:4 -o e", t);
    CHECK_MSG(r.rc == 0 && r.out.find(" rad)") != std::string::npos &&
                  r.out.find(" deg") == std::string::npos,
              "plain angles are printed in radians: " + r.out);
    r = cli("forces " + k_z12 + " --at 0,0,1.5 --orientation rpy:0,0,1.5708rad -o f", t);
    CHECK_MSG(r.rc == 0, "rpy with rad: " + r.err);
}

} // namespace

int main(int argc, char **argv)
{
    using namespace endless::test;
    if (!select_cases(argc, argv)) {
        return 2;
    }
    struct Case {
        const char *name;
        void (*fn)(const std::string &);
    };
    const Case cases[] = {
        {"f01_devices", f01_devices},
        {"f02_same_file", f02_same_file},
        {"f08_partial_output", f08_partial_output},
        {"f09_refused_first", f09_refused_first},
        {"f11_stale_points", f11_stale_points},
        {"f03_hang", f03_hang},
        {"f04_overflow", f04_overflow},
        {"f05_bounded_read", f05_bounded_read},
        {"f06_huge_grid", f06_huge_grid},
        {"f07_forces_many", f07_forces_many},
        {"f09_image_fields", f09_image_fields},
        {"f10_names_values", f10_names_values},
        {"f11_consistency", f11_consistency},
        {"f12_messages", f12_messages},
        {"f13_units", f13_units},
    };
    for (const auto &c : cases) {
        run(c.name, [&] {
            const std::string t = temp_dir(c.name);
            c.fn(t);
            fs::remove_all(t);
        });
    }
    return finish();
}
