// Robot descriptions (host/lib/src/robot_json.cpp, docs/robot-format.md) and `endless robot`:
// exact round trips, the committed robots/*.json (loadable, and byte-identical to what the
// CLI generates, so they never drift), one case per kind of bad input with the message it
// must give, and the CLI's exit codes, stderr and atomic output.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

#include <nlohmann/json.hpp>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/robot.hpp"

namespace fs = std::filesystem;
using endless::InputError;
using endless::Robot;
using Json = nlohmann::ordered_json;

namespace
{

const std::string k_src = ENDLESS_SOURCE_DIR;
const std::string k_cli = ENDLESS_CLI;
std::string g_tmp; // per-run temporary directory

// The commands that produced robots/*.json (also in docs/robot-format.md).
struct Shipped {
    const char *file;
    const char *args;
};
const Shipped k_shipped[] = {
    {"z9.json", "z9"},
    {"z12.json", "z12"},
    {"z12-interference.json", "z12 --hP 0.2 --name endless-z12-interference"},
    {"cube8.json", "cube8"},
};

std::string read_file(const std::string &path)
{
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_text(const std::string &path, const std::string &text)
{
    std::ofstream out(path, std::ios::binary);
    out << text;
}

// ---------------------------------------------------------------------------------------
// field-by-field equality, naming the first difference

bool same(const Robot &a, const Robot &b, std::string &diff)
{
    auto d = [&diff](const std::string &what) {
        diff = what;
        return false;
    };
    if (a.name != b.name) {
        return d("name");
    }
    if (a.cables.size() != b.cables.size()) {
        return d("cables.size");
    }
    for (size_t i = 0; i < a.cables.size(); i++) {
        const auto &x = a.cables[i], &y = b.cables[i];
        const std::string p = "cables[" + std::to_string(i) + "]";
        if (x.base != y.base) {
            return d(p + ".base");
        }
        if (x.platform != y.platform) {
            return d(p + ".platform");
        }
        if (x.f_min != y.f_min) {
            return d(p + ".f_min");
        }
        if (x.f_max != y.f_max) {
            return d(p + ".f_max");
        }
        const auto &u = x.winch, &v = y.winch;
        if (u.bus != v.bus) {
            return d(p + ".winch.bus");
        }
        if (u.node != v.node) {
            return d(p + ".winch.node");
        }
        if (u.drum_radius_m != v.drum_radius_m) {
            return d(p + ".winch.drum_radius_m");
        }
        if (u.gear_ratio != v.gear_ratio) {
            return d(p + ".winch.gear_ratio");
        }
        if (u.encoder_counts_per_rev != v.encoder_counts_per_rev) {
            return d(p + ".winch.encoder_counts_per_rev");
        }
        if (u.rated_torque_nm != v.rated_torque_nm) {
            return d(p + ".winch.rated_torque_nm");
        }
        if (u.max_speed_mps != v.max_speed_mps) {
            return d(p + ".winch.max_speed_mps");
        }
        if (u.max_accel_mps2 != v.max_accel_mps2) {
            return d(p + ".winch.max_accel_mps2");
        }
        if (u.brake.mode != v.brake.mode || u.brake.engage_ms != v.brake.engage_ms ||
            u.brake.release_ms != v.brake.release_ms) {
            return d(p + ".winch.brake");
        }
        const endless::ForceMonitor &fu = u.force_monitor, &fv = v.force_monitor;
        if (fu.given != fv.given || fu.slack_margin_n != fv.slack_margin_n ||
            fu.overload_margin_n != fv.overload_margin_n || fu.filter_ms != fv.filter_ms) {
            return d(p + ".winch.force_monitor");
        }
    }
    if (a.platform_mass_kg != b.platform_mass_kg) {
        return d("platform.mass_kg");
    }
    if (a.platform_com != b.platform_com) {
        return d("platform.com");
    }
    if (a.wrench != b.wrench) {
        return d("wrench");
    }
    if (a.frame.min != b.frame.min) {
        return d("frame.min");
    }
    if (a.frame.max != b.frame.max) {
        return d("frame.max");
    }
    if (a.cable_diameter_m != b.cable_diameter_m) {
        return d("cable_diameter_m");
    }
    if (a.buses.size() != b.buses.size()) {
        return d("buses.size");
    }
    for (size_t k = 0; k < a.buses.size(); k++) {
        const std::string p = "buses[" + std::to_string(k) + "]";
        if (a.buses[k].name != b.buses[k].name) {
            return d(p + ".name");
        }
        if (a.buses[k].bitrate != b.buses[k].bitrate) {
            return d(p + ".bitrate");
        }
        if (a.buses[k].fd != b.buses[k].fd) {
            return d(p + ".fd");
        }
    }
    const auto &c = a.control, &e = b.control;
    if (c.rate_hz != e.rate_hz) {
        return d("control.rate_hz");
    }
    if (c.max_cable_speed_mps != e.max_cable_speed_mps) {
        return d("control.max_cable_speed_mps");
    }
    if (c.tracking_tolerance_m != e.tracking_tolerance_m) {
        return d("control.tracking_tolerance_m");
    }
    if (c.heartbeat_timeout_ms != e.heartbeat_timeout_ms) {
        return d("control.heartbeat_timeout_ms");
    }
    if (c.bus_load_limit != e.bus_load_limit) {
        return d("control.bus_load_limit");
    }
    return true;
}

#define CHECK_SAME(a, b)                                                                           \
    do {                                                                                           \
        std::string diff_;                                                                         \
        bool ok_ = same((a), (b), diff_);                                                          \
        CHECK_MSG(ok_, std::string(#a " == " #b ": first difference in ") + diff_);                \
    } while (0)

void round_trip(const Robot &r)
{
    const std::string text = endless::robot_to_json(r);
    const Robot back = endless::parse_robot(text, "round-trip");
    CHECK_SAME(r, back);
    CHECK(endless::robot_to_json(back) == text);
}

void test_round_trip()
{
    round_trip(endless::make_z12({}));
    round_trip(endless::make_z9({}));
    round_trip(endless::make_cube8(0.5, 250.0));

    // every field away from its default, with values that need all 17 digits
    Robot r = endless::make_z12({});
    r.name = "z12 \"odd\" name \\ ~"; // printable ASCII only (issue 18: no \xc3\xa9)
    for (size_t i = 0; i < r.cables.size(); i++) {
        auto &c = r.cables[i];
        c.base += Eigen::Vector3d(0.1 + 0.2, 1.0 / 3.0, -1e-300);
        c.platform *= std::sqrt(2.0);
        c.f_min = 0.1 * static_cast<double>(i);
        c.f_max = 123.456789012345678 + static_cast<double>(i);
        c.winch.drum_radius_m = 0.0321;
        c.winch.gear_ratio = 7.5;
        c.winch.encoder_counts_per_rev = 2147483647;
        c.winch.rated_torque_nm = 0.3;
        c.winch.max_speed_mps = 2.25;
        c.winch.max_accel_mps2 = 12.0;
        c.winch.brake.mode = static_cast<endless::Brake::Mode>(i % 3);
        if (i % 3 != 0) {
            c.winch.brake.engage_ms = static_cast<int>(10 * i);
            c.winch.brake.release_ms = 2000;
        }
        if (i % 2 == 1) {
            c.winch.force_monitor = {true, c.f_min / 3.0, 0.0, 0.5 + 1.0 / 3.0};
        }
    }
    r.platform_mass_kg = 1.75;
    r.platform_com = Eigen::Vector3d(0.01, -0.02, 0.25);
    r.wrench << 1, -2, -9.81 * 1.75, 0.1, -0.2, 1e-17;
    r.frame.min = Eigen::Vector3d(-2.5, -2.5, -0.1);
    r.frame.max = Eigen::Vector3d(2.5, 2.5, 3.3);
    r.cable_diameter_m = 0.0;
    r.buses[1].name = "vcan1";
    r.buses[1].bitrate = 500000;
    r.buses[2].fd = true;
    r.control.rate_hz = 2000.0;
    r.control.max_cable_speed_mps = 0.25;
    r.control.tracking_tolerance_m = 0.002;
    r.control.heartbeat_timeout_ms = 50.0;
    r.control.bus_load_limit = 1.0;
    round_trip(r);
}

// ---------------------------------------------------------------------------------------
// the committed robots

void test_shipped()
{
    size_t n = 0;
    for (const auto &entry : fs::directory_iterator(k_src + "/robots")) {
        if (entry.path().extension() != ".json") {
            continue;
        }
        n++;
        const std::string path = entry.path().string();
        Robot r;
        endless::test::run(path.c_str(), [&] { r = endless::load_robot(path); });
        CHECK_MSG(r.cables.size() >= 7, path + " loads");
    }
    CHECK(n >= 4);

    CHECK_SAME(endless::load_robot(k_src + "/robots/z12.json"), endless::make_z12({}));
    CHECK_SAME(endless::load_robot(k_src + "/robots/z9.json"), endless::make_z9({}));
    CHECK_SAME(endless::load_robot(k_src + "/robots/cube8.json"), endless::make_cube8());
    endless::ZParams p;
    p.hP = 0.2;
    Robot zi = endless::make_z12(p);
    zi.name = "endless-z12-interference";
    CHECK_SAME(endless::load_robot(k_src + "/robots/z12-interference.json"), zi);

    // the paper's Z12 (reference/README.md): corners, layers and platform anchors
    const Robot z = endless::load_robot(k_src + "/robots/z12.json");
    CHECK(z.cables.size() == 12);
    CHECK(z.cables[0].base == Eigen::Vector3d(-2, 2, 3));
    CHECK(z.cables[6].base == Eigen::Vector3d(2, -2, 2));
    CHECK(z.cables[11].base == Eigen::Vector3d(-2, -2, 0));
    CHECK(z.cables[2].platform == Eigen::Vector3d(0.3, 0, 0.5));
    CHECK(z.cables[5].platform == Eigen::Vector3d(0, 0, 0.3));
    CHECK(z.cables[9].platform == Eigen::Vector3d(0, 0, 0));
    CHECK(z.cables[4].f_min == 1.0 && z.cables[4].f_max == 10.0);
    CHECK(z.wrench.isZero(0.0));
    CHECK(z.frame.volume() == 48.0);
}

// ---------------------------------------------------------------------------------------
// bad input: the exact line, or the parts it must contain

const std::string k_file = "robots/z12.json";

Json z12_doc()
{
    return Json::parse(endless::robot_to_json(endless::make_z12({})));
}

std::string error_of(const std::string &text)
{
    try {
        (void)endless::parse_robot(text, k_file);
    } catch (const InputError &e) {
        return e.what();
    } catch (const std::exception &e) {
        return std::string("wrong exception type: ") + e.what();
    }
    return "(no exception)";
}

// the message must be one line, name the file and equal `expected` (exactly, or as a prefix
// when `prefix` is set)
void expect_error(const std::string &text, const std::string &expected, bool prefix = false,
                  int line = __builtin_LINE())
{
    const std::string got = error_of(text);
    const bool ok = prefix ? got.compare(0, expected.size(), expected) == 0 : got == expected;
    endless::test::check(ok && got.find('\n') == std::string::npos, __FILE__, line,
                         "expected '" + expected + (prefix ? "...'" : "'") + ", got '" + got + "'");
}

template <class F> std::string mutate(F f)
{
    Json j = z12_doc();
    f(j);
    return j.dump(2);
}

void test_bad_input()
{
    const std::string F = k_file + ": ";

    // the brief's examples, exactly
    expect_error(mutate([](Json &j) { j["cables"][3]["f_min"] = -1; }),
                 F + "cables[3].f_min: expected a number >= 0, found -1");
    expect_error(mutate([](Json &j) {
                     j["cables"][2].erase("f_min");
                     j["cables"][2]["fmin"] = 1;
                 }),
                 F + "cables[2]: unknown field 'fmin' (did you mean 'f_min'?)");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["base"] = {1.0, 2.0};
                 }),
                 F + "cables[0].base: expected an array of 3 finite numbers, found an array of 2");
    expect_error("[1, 2]", F + "expected a JSON object at the top level, found array");
    expect_error("\"z12\"", F + "expected a JSON object at the top level, found string");
    expect_error(mutate([](Json &j) { j["cables"][5].erase("f_max"); }),
                 F + "cables[5]: missing field 'f_max'");

    // malformed JSON: line and column of the offending character
    const std::string bad_value =
        "{\n  \"name\": \"x\",\n  \"cables\": [\n    {\"base\": [1, 2, x]}\n  ]\n}\n";
    expect_error(bad_value, F + "invalid JSON at line 4, column 21: syntax error", true);
    expect_error("{\n  \"name\": \"x\",\n}\n", F + "invalid JSON at line 3, column 1:", true);
    expect_error("{\n  \"name\": \"x\"", F + "invalid JSON at line 2, column 14:", true);
    expect_error("", F + "invalid JSON at line 1, column 1:", true);
    expect_error("{} {}", F + "invalid JSON at line 1, column 4:", true);
    expect_error("// comment\n{}", F + "invalid JSON at line 1, column 1:", true);
    // NaN and infinity are not JSON; a number overflowing a double is refused at its start
    expect_error("{\"name\": NaN}", F + "invalid JSON at line 1, column 10:", true);
    expect_error("{\"name\": -Infinity}", F + "invalid JSON at line 1, column 11:", true);
    expect_error("{\n  \"x\": [1,\n  1e400]}",
                 F + "invalid JSON at line 3, column 3: number overflow parsing '1e400'");
    // the token nlohmann quotes is clipped to its last 40 characters, other bytes as \xNN (the
    // fuzzer found 150 tabs before a 0xFF byte giving a 1322-byte message)
    expect_error(
        "{\"cables\": " + std::string(150, '\t') + "\xff}",
        F + "invalid JSON at line 1, column 162: syntax error while parsing value - "
            "invalid literal; last read: '...U+0009><U+0009><U+0009><U+0009><U+0009>\\xFF'");
    expect_error("{\"x\": 1" + std::string(2000, '0') + "e400}",
                 F + "invalid JSON at line 1, column 7: number overflow parsing '..." +
                     std::string(36, '0') + "e400'");
    {
        std::string t = z12_doc().dump(2);
        const std::string key = "\"f_max\": 10.0";
        t.replace(t.find(key), key.size(), "\"f_max\": -1e999");
        const std::string got = error_of(t);
        CHECK_MSG(got.find("invalid JSON at line") != std::string::npos &&
                      got.find("number overflow parsing '-1e999'") != std::string::npos,
                  got);
    }
    // duplicate keys would silently lose one value
    {
        std::string t = z12_doc().dump(2);
        const std::string key = "\"f_min\": 1.0,";
        t.insert(t.find(key), key + " ");
        expect_error(t, F + "cables[0]: duplicate field 'f_min'");
    }

    // wrong types
    expect_error(mutate([](Json &j) { j["cables"][0]["f_min"] = "1"; }),
                 F + "cables[0].f_min: expected a number >= 0, found string \"1\"");
    expect_error(mutate([](Json &j) { j["cables"][1]["f_max"] = nullptr; }),
                 F + "cables[1].f_max: expected a number in [f_min + 0.001, 30000] = [1.001, "
                     "30000], found null");
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"]["node"] = 1.0; }),
                 F + "cables[0].winch.node: expected a CANopen node id, an integer in 1..127, "
                     "found 1.0");
    expect_error(mutate([](Json &j) { j["cables"][0]["base"][1] = "2"; }),
                 F + "cables[0].base[1]: expected a number, found string \"2\"");
    expect_error(mutate([](Json &j) { j["cables"][0]["base"][2] = 5000; }),
                 F + "cables[0].base[2]: expected a number in [-1000, 1000] (m), found 5000");
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"] = true; }),
                 F + "cables[0].winch: expected a winch object, found true");
    expect_error(mutate([](Json &j) { j["name"] = 12; }),
                 F + "name: expected a non-empty string, found 12");
    expect_error(mutate([](Json &j) { j["name"] = ""; }),
                 F + "name: expected a non-empty string, found string \"\"");
    expect_error(mutate([](Json &j) { j["buses"][0]["fd"] = 0; }),
                 F + "buses[0].fd: expected true or false, found 0");
    expect_error(mutate([](Json &j) { j["platform"]["mass_kg"] = -0.5; }),
                 F + "platform.mass_kg: expected a number >= 0, found -0.5");
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"]["gear_ratio"] = 0; }),
                 F + "cables[0].winch.gear_ratio: expected a number > 0, found 0");
    {
        // a "-0" keeps its sign in the message (issue 18: it was shown as 0)
        std::string t = mutate([](Json &j) { j["cables"][0]["winch"]["gear_ratio"] = 12345; });
        t.replace(t.find("12345"), 5, "-0");
        expect_error(t, F + "cables[0].winch.gear_ratio: expected a number > 0, found -0");
    }
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"]["encoder_counts_per_rev"] = 40.5; }),
                 F + "cables[0].winch.encoder_counts_per_rev: expected an integer in "
                     "1..2147483647, found 40.5");
    expect_error(
        mutate([](Json &j) { j["cables"][0]["winch"]["encoder_counts_per_rev"] = 2147483648u; }),
        F + "cables[0].winch.encoder_counts_per_rev: expected an integer in "
            "1..2147483647, found 2147483648");

    // node ids: 1..127, unique per bus (the same id on another bus is fine)
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"]["node"] = 0; }),
                 F + "cables[0].winch.node: expected a CANopen node id, an integer in 1..127, "
                     "found 0");
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"]["node"] = 128; }),
                 F + "cables[0].winch.node: expected a CANopen node id, an integer in 1..127, "
                     "found 128");
    expect_error(mutate([](Json &j) { j["cables"][6]["winch"]["node"] = 2; }),
                 F + "cables[6].winch.node: expected a node id not yet used on bus 1 ('can1'), "
                     "found 2 (also cables[5])");
    CHECK_MSG(error_of(mutate([](Json &j) {
                  j["cables"][4]["winch"]["bus"] = 0;
                  j["cables"][4]["winch"]["node"] = 5;
              })) == "(no exception)",
              "a fifth drive on bus 0 with a new node id loads");

    // bus index and buses
    expect_error(mutate([](Json &j) { j["cables"][11]["winch"]["bus"] = 3; }),
                 F + "cables[11].winch.bus: expected a bus index in 0..2 (buses[] has 3), found 3");
    expect_error(mutate([](Json &j) { j["cables"][0]["winch"]["bus"] = -1; }),
                 F + "cables[0].winch.bus: expected a bus index in 0..2 (buses[] has 3), found -1");
    expect_error(mutate([](Json &j) { j["buses"][1]["bitrate"] = 0; }),
                 F + "buses[1].bitrate: expected a bitrate in bit/s, an integer > 0, found 0");
    expect_error(mutate([](Json &j) { j["buses"][1]["bitrate"] = 5e5; }),
                 F + "buses[1].bitrate: expected a bitrate in bit/s, an integer > 0, "
                     "found 500000.0");
    expect_error(mutate([](Json &j) { j["buses"][2]["name"] = "can0"; }),
                 F + "buses[2].name: duplicate bus name 'can0' (also buses[0])");
    expect_error(mutate([](Json &j) { j["buses"][0]["name"] = "a very long name"; }),
                 F + "buses[0].name: expected a network interface name", true);
    expect_error(mutate([](Json &j) { j["buses"] = Json::array(); }),
                 F + "buses: expected an array of 1 or more bus objects, found an array of 0");

    // frame, wrench, control
    expect_error(mutate([](Json &j) { j["frame"]["max"][2] = 0.0; }),
                 F + "frame.max[2]: expected a number > frame.min[2] = 0, found 0.0");
    expect_error(mutate([](Json &j) { j["frame"]["min"][0] = 3; }),
                 F + "frame.max[0]: expected a number > frame.min[0] = 3, found 2.0");
    expect_error(mutate([](Json &j) {
                     j["wrench"] = {0, 0, -9.81};
                 }),
                 F + "wrench: expected an array of 6 finite numbers, found an array of 3");
    expect_error(mutate([](Json &j) { j["control"]["bus_load_limit"] = 1.5; }),
                 F + "control.bus_load_limit: expected a number in (0, 1], found 1.5");
    expect_error(mutate([](Json &j) { j["control"]["bus_load_limit"] = 0; }),
                 F + "control.bus_load_limit: expected a number in (0, 1], found 0");
    expect_error(mutate([](Json &j) { j["control"].erase("rate_hz"); }),
                 F + "control: missing field 'rate_hz'");
    expect_error(mutate([](Json &j) { j["control"]["rate_hz"] = -1000; }),
                 F + "control.rate_hz: expected a number > 0, found -1000");
    expect_error(mutate([](Json &j) { j["cable_diameter_m"] = -0.004; }),
                 F + "cable_diameter_m: expected a number >= 0, found -0.004");

    // top level
    expect_error(mutate([](Json &j) { j.erase("control"); }), F + "missing field 'control'");
    expect_error(mutate([](Json &j) { j["version"] = 1; }), F + "unknown field 'version'");
    CHECK_MSG(error_of(mutate([](Json &j) {
                  j.erase("wrench");
                  j.erase("cable_diameter_m");
              })) == "(no exception)",
              "wrench and cable_diameter_m are optional");
    {
        Json j = z12_doc();
        j.erase("wrench");
        j.erase("cable_diameter_m");
        const Robot r = endless::parse_robot(j.dump(), k_file);
        CHECK(r.wrench.isZero(0.0));
        CHECK(r.cable_diameter_m == 0.004);
    }

    // cable count and geometry
    expect_error(mutate([](Json &j) {
                     while (j["cables"].size() > 6) {
                         j["cables"].erase(j["cables"].size() - 1);
                     }
                 }),
                 F + "cables: expected an array of 7 to 16 cables, found an array of 6");
    expect_error(mutate([](Json &j) {
                     for (int k = 0; k < 5; k++) {
                         j["cables"].push_back(j["cables"][k]);
                     }
                 }),
                 F + "cables: expected an array of 7 to 16 cables, found an array of 17");
    expect_error(mutate([](Json &j) { j["cables"] = Json::object(); }),
                 F + "cables: expected an array of 7 to 16 cables, found an object");
    // coincident anchors: the core's validation, prefixed with the file
    expect_error(mutate([](Json &j) {
                     j["cables"][7]["base"] = j["cables"][4]["base"];
                     j["cables"][7]["platform"] = j["cables"][4]["platform"];
                 }),
                 F + "cables[4]: same base and platform anchors as cables[7]");
    // f_min above f_max, and a band narrower than the core allows
    expect_error(mutate([](Json &j) { j["cables"][1]["f_min"] = 20; }),
                 F + "cables[1].f_max: expected a number in [f_min + 0.001, 30000] = [20.001, "
                     "30000], found 10.0");
    expect_error(mutate([](Json &j) { j["cables"][1]["f_max"] = 1.0005; }),
                 F + "cables[1].f_max: expected a number in [f_min + 0.001, 30000]", true);
    expect_error(mutate([](Json &j) { j["cables"][1]["f_max"] = 30001; }),
                 F + "cables[1].f_max: expected a number in [f_min + 0.001, 30000]", true);
}

// every truncation and every single-byte corruption of a valid file is an InputError naming
// the file (never another exception, a crash or a half-loaded robot)
void test_corruption()
{
    const std::string text = read_file(k_src + "/robots/z12.json");
    long bad = 0, loaded = 0;
    for (size_t n = 0; n + 1 < text.size(); n++) { // all but the final newline
        const std::string msg = error_of(text.substr(0, n));
        if (msg.rfind(k_file + ": invalid JSON at line ", 0) != 0) {
            bad++;
        }
    }
    CHECK_MSG(bad == 0, std::to_string(bad) + " truncations without a line/column message");
    bad = 0;
    const char subst[] = {'x', '"', ',', '}', ']', '-', '9', '\0', '\xff'};
    for (size_t n = 0; n < text.size(); n += 3) {
        for (char c : subst) {
            std::string t = text;
            t[n] = c;
            const std::string msg = error_of(t);
            if (msg == "(no exception)") {
                loaded++;
            } else if (msg.rfind(k_file + ": ", 0) != 0 || msg.find('\n') != std::string::npos) {
                bad++;
            }
        }
    }
    CHECK_MSG(bad == 0, std::to_string(bad) + " corruptions with a bad message");
    CHECK(loaded > 0); // e.g. a digit changed into another digit
}

void test_files_and_writer()
{
    // missing and unreadable files
    const std::string missing = g_tmp + "/no-such.json";
    CHECK_THROWS(InputError, endless::load_robot(missing),
                 missing + ": cannot open: No such file or directory");
    CHECK_THROWS(InputError, endless::load_robot(g_tmp), g_tmp + ": cannot read: Is a directory");
    // a bad file names its path
    const std::string bad = g_tmp + "/bad.json";
    Json j = z12_doc();
    j["cables"][3]["f_min"] = -1;
    write_text(bad, j.dump(2));
    CHECK_THROWS(InputError, endless::load_robot(bad),
                 bad + ": cables[3].f_min: expected a number >= 0, found -1");

    // nothing half-loaded: a failed load leaves the destination as it was
    Robot r = endless::make_cube8();
    try {
        r = endless::load_robot(bad);
    } catch (const InputError &) {
    }
    CHECK_SAME(r, endless::make_cube8());

    // the writer refuses what the reader would refuse, and writes nothing
    Robot nan = endless::make_z12({});
    nan.cables[2].f_min = std::nan("");
    CHECK_THROWS(InputError, endless::robot_to_json(nan),
                 "cables[2].f_min: expected a finite number, found nan");
    const std::string out = g_tmp + "/never.json";
    CHECK_THROWS(InputError, endless::save_robot(nan, out), out + ": cables[2].f_min");
    Robot dup = endless::make_z12({});
    dup.cables[3].base = dup.cables[2].base;
    CHECK_THROWS(InputError, endless::save_robot(dup, out),
                 out + ": cables[2]: same base and platform anchors as cables[3]");
    Robot utf = endless::make_z12({});
    utf.name = "bad \xff name";
    CHECK_THROWS(InputError, endless::save_robot(utf, out), out + ": name");
    CHECK(!fs::exists(out));

    // save and load
    const std::string good = g_tmp + "/z9.json";
    endless::save_robot(endless::make_z9({}), good);
    CHECK_SAME(endless::load_robot(good), endless::make_z9({}));
    CHECK(read_file(good) == endless::robot_to_json(endless::make_z9({})));
}

// ---------------------------------------------------------------------------------------
// the CLI

struct Run {
    int rc = -1;
    std::string out, err;
};

Run cli(const std::string &args)
{
    const std::string o = g_tmp + "/stdout.txt", e = g_tmp + "/stderr.txt";
    const std::string cmd = "'" + k_cli + "' robot " + args + " >'" + o + "' 2>'" + e + "'";
    const int st = std::system(cmd.c_str());
    Run r;
    r.rc = (st != -1 && WIFEXITED(st)) ? WEXITSTATUS(st) : -1;
    r.out = read_file(o);
    r.err = read_file(e);
    fs::remove(o);
    fs::remove(e);
    return r;
}

// files in the temporary directory, to find leftovers of a failed write
std::vector<std::string> tmp_files()
{
    std::vector<std::string> v;
    for (const auto &entry : fs::directory_iterator(g_tmp)) {
        v.push_back(entry.path().filename().string());
    }
    return v;
}

void expect_bad_cli(const std::string &args, const std::string &needle, int line = __builtin_LINE())
{
    const std::string target = g_tmp + "/out.json";
    const auto before = tmp_files();
    const Run r = cli(args);
    const bool one_line =
        !r.err.empty() && r.err.back() == '\n' && r.err.find('\n') == r.err.size() - 1;
    endless::test::check(r.rc == 2, __FILE__, line,
                         "endless robot " + args + ": exit " + std::to_string(r.rc));
    endless::test::check(one_line && r.err.rfind("endless robot: ", 0) == 0 &&
                             r.err.find(needle) != std::string::npos,
                         __FILE__, line,
                         "endless robot " + args + ": stderr '" + r.err +
                             "' should be one line "
                             "'endless robot: ...' containing '" +
                             needle + "'");
    endless::test::check(r.out.empty(), __FILE__, line, "endless robot " + args + ": no stdout");
    endless::test::check(!fs::exists(target) && tmp_files() == before, __FILE__, line,
                         "endless robot " + args + ": no output file and no leftovers");
}

void test_cli()
{
    const std::string T = g_tmp + "/out.json";
    // writes and regenerates the shipped robots byte for byte
    for (const auto &s : k_shipped) {
        const std::string out = g_tmp + "/" + s.file;
        const Run r = cli(std::string(s.args) + " -o '" + out + "'");
        CHECK_MSG(r.rc == 0 && r.err.empty() && r.out.empty(),
                  std::string("endless robot ") + s.args + ": " + r.err);
        CHECK_MSG(read_file(out) == read_file(k_src + "/robots/" + s.file),
                  std::string("robots/") + s.file + " differs from `endless robot " + s.args +
                      "`: regenerate it (docs/robot-format.md)");
        fs::remove(out);
    }
    {
        const Run r = cli("z12 -o '" + T + "'");
        CHECK(r.rc == 0);
        CHECK_SAME(endless::load_robot(T), endless::make_z12({}));
        fs::remove(T);
    }
    // standard output, with no -o or with -o -
    {
        const std::string ref = read_file(k_src + "/robots/z12.json");
        CHECK(cli("z12").out == ref);
        CHECK(cli("z12 -o -").out == ref);
    }
    // every option
    {
        const Run r = cli("z9 --rB 3 --rP 0.25 --HB 4 --hB 2.5 --HP 0.6 --hP 0.2 --fmin 2 "
                          "--fmax 100 --name test-z9 -o '" +
                          T + "'");
        CHECK_MSG(r.rc == 0, r.err);
        endless::ZParams p{3, 0.25, 4, 2.5, 0.6, 0.2, 2, 100};
        Robot want = endless::make_z9(p);
        want.name = "test-z9";
        CHECK_SAME(endless::load_robot(T), want);
        fs::remove(T);
        const Run c = cli("cube8 --fmin 0.5 --fmax=50 -o '" + T + "'");
        CHECK_MSG(c.rc == 0, c.err);
        CHECK_SAME(endless::load_robot(T), endless::make_cube8(0.5, 50));
        fs::remove(T);
    }
    // check
    {
        const Run r = cli("check '" + k_src + "/robots/z12.json'");
        CHECK_MSG(r.rc == 0, r.err);
        CHECK_MSG(r.out == k_src + "/robots/z12.json: endless-z12, 12 cables on 3 buses, frame "
                                   "[-2, 2] x [-2, 2] x [0, 3] m, f in [1, 10] N\n",
                  r.out);
    }
    // help
    {
        const Run r = cli("--help");
        CHECK(r.rc == 0 && r.out.rfind("usage: endless robot", 0) == 0 && r.err.empty());
        CHECK(cli("z12 --help").rc == 0);
    }

    // bad input: exit 2, one line, nothing written
    expect_bad_cli("z12 --rB abc -o '" + T + "'", "--rB: expected a finite number, found 'abc'");
    expect_bad_cli("z12 --rB -1 -o '" + T + "'", "--rB: expected a length in (0, 1000] m");
    expect_bad_cli("z12 --rB 0 -o '" + T + "'", "--rB");
    expect_bad_cli("z12 --rB nan -o '" + T + "'", "--rB");
    expect_bad_cli("z12 --rB 1e999 -o '" + T + "'", "--rB");
    expect_bad_cli("z12 --hB 3 -o '" + T + "'", "--hB: expected a height below HB = 3 m");
    expect_bad_cli("z12 --hP 0.6 -o '" + T + "'", "--hP: expected a height below HP = 0.5 m");
    expect_bad_cli("z12 --fmin -1 -o '" + T + "'", "--fmin");
    expect_bad_cli("z12 --fmin 10 --fmax 5 -o '" + T + "'", "--fmax");
    expect_bad_cli("z12 --name '' -o '" + T + "'", "--name");
    expect_bad_cli("z12 --bogus 1 -o '" + T + "'", "unknown option --bogus");
    expect_bad_cli("z12 -x -o '" + T + "'", "unknown option -x");
    expect_bad_cli("z12 --rB", "--rB needs a value");
    expect_bad_cli("z13 -o '" + T + "'", "unknown robot family 'z13'");
    expect_bad_cli("", "expected a robot family");
    expect_bad_cli("z12 z9 -o '" + T + "'", "expected one robot family");
    expect_bad_cli("cube8 --rB 2 -o '" + T + "'", "--rB does not apply to cube8");
    expect_bad_cli("cube8 --hP 0.2 -o '" + T + "'", "--hP does not apply to cube8");
    expect_bad_cli("z12 -o '" + g_tmp + "/no-dir/z12.json'", "does not exist");
    expect_bad_cli("z12 -o '" + g_tmp + "'", "is a directory");
    expect_bad_cli("z12 -o ''", "-o: expected a file name");
    expect_bad_cli("z12 -o '" + k_src + "/robots/z12.json/x.json'", "is not a directory");
    expect_bad_cli("check", "expected check FILE");
    expect_bad_cli("check '" + g_tmp + "/missing.json'", "cannot open: No such file or directory");
    expect_bad_cli("check '" + k_src + "/robots/z12.json' -o '" + T + "'", "-o does not apply");
    {
        const std::string bad = g_tmp + "/bad.json";
        const Run r = cli("check '" + bad + "'");
        const std::string want =
            "endless robot: " + bad + ": cables[3].f_min: expected a number >= 0, found -1\n";
        CHECK_MSG(r.rc == 2 && r.err == want, r.err);
    }
    // a failed run leaves an existing file as it was
    {
        const std::string keep = g_tmp + "/keep.json";
        write_text(keep, "old\n");
        const Run r = cli("z12 --rB -1 -o '" + keep + "'");
        CHECK(r.rc == 2);
        CHECK(read_file(keep) == "old\n");
        const Run ok = cli("z12 -o '" + keep + "'");
        CHECK(ok.rc == 0 && read_file(keep) == read_file(k_src + "/robots/z12.json"));
        fs::remove(keep);
    }
}

} // namespace

// the drive profile and the FD data bitrate: defaults, a full profile round-trips, bad values
void test_drive_profile()
{
    const std::string F = k_file + ": ";
    const endless::Robot plain = endless::parse_robot(z12_doc().dump(2), k_file);
    endless::test::check(plain.cables[0].winch.drive.is_default(), __FILE__, __LINE__,
                         "no \"drive\": the default profile");
    const std::string full = mutate([](Json &j) {
        j["buses"][0]["fd"] = true;
        j["buses"][0]["fd_data_bitrate"] = 5000000;
        j["cables"][1]["winch"]["drive"] = {
            {"identity",
             {{"vendor_id", "0x00454E44"}, {"product_code", 1026}, {"serial", "0x1002"}}},
            {"position_grows", "reeling_in"},
            {"tpdo_transmission_type", 2},
            {"home_cnt", -1000},
            {"sdo", {{{"index", "0x2010"}, {"subindex", 3}, {"size", 2}, {"value", 48879}}}}};
    });
    const endless::Robot r = endless::parse_robot(full, k_file);
    const endless::DriveProfile &d = r.cables[1].winch.drive;
    endless::test::check(d.check_identity && d.vendor_id == 0x454E44u && d.product_code == 0x402u &&
                             d.check_serial && d.serial == 0x1002u && !d.check_revision &&
                             d.reverse_position && !d.reverse_torque && d.tpdo_type == 2 &&
                             d.home_cnt == -1000 && d.sdo.size() == 1 && d.sdo[0].index == 0x2010 &&
                             d.sdo[0].value == 0xBEEFu && r.buses[0].fd_data_bitrate == 5000000,
                         __FILE__, __LINE__, "the profile as written");
    const endless::Robot back = endless::parse_robot(endless::robot_to_json(r), k_file);
    endless::test::check(
        back.cables[1].winch.drive.sdo == d.sdo && back.cables[1].winch.drive.serial == d.serial &&
            back.cables[1].winch.drive.reverse_position &&
            back.buses[0].fd_data_bitrate == 5000000 && back.cables[0].winch.drive.is_default(),
        __FILE__, __LINE__, "the profile round-trips");
    expect_error(mutate([](Json &j) {
                     j["cables"][2]["winch"]["drive"] = {{"position_grows", "up"}};
                 }),
                 F + "cables[2].winch.drive.position_grows: expected \"paying_out\" or "
                     "\"reeling_in\", found string \"up\"");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["drive"] = {{"identity", {{"vendor_id", 1}}}};
                 }),
                 F + "cables[0].winch.drive.identity: missing field 'product_code'");
    expect_error(
        mutate([](Json &j) {
            j["cables"][0]["winch"]["drive"] = {
                {"sdo", {{{"index", "0x1600"}, {"subindex", 1}, {"size", 4}, {"value", 0}}}}};
        }),
        F + "cables[0].winch.drive.sdo[0].index: expected an object index in 0x1000..0xFFFF, "
            "not a PDO object 0x1400..0x1BFF (the start-up configures the PDOs), found "
            "string \"0x1600\"");
    expect_error(
        mutate([](Json &j) {
            j["cables"][0]["winch"]["drive"] = {
                {"sdo", {{{"index", "0x2000"}, {"subindex", 0}, {"size", 1}, {"value", 256}}}}};
        }),
        F + "cables[0].winch.drive.sdo[0].value: expected an unsigned value of 1 bytes, "
            "0..255 (or a \"0x...\" string), found 256");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["drive"] = {{"tpdo_transmission_type", 255}};
                 }),
                 F + "cables[0].winch.drive.tpdo_transmission_type: expected a synchronous "
                     "transmission type, 1..240, found 255");
    expect_error(mutate([](Json &j) { j["buses"][0]["fd_data_bitrate"] = 5000000; }),
                 F + "buses[0].fd_data_bitrate: expected a data bitrate in bit/s >= bitrate "
                     "(1000000) on a bus with \"fd\": true, found 5000000");
}

// the brake and the measured-force monitor (image section 9): defaults, values round-trip,
// fields left out of force_monitor get the firmware's defaults, bad values
void test_brake_and_force_monitor()
{
    const std::string F = k_file + ": ";
    const endless::Robot plain = endless::parse_robot(z12_doc().dump(2), k_file);
    endless::test::check(plain.cables[0].winch.brake.is_default() &&
                             !plain.cables[0].winch.force_monitor.given,
                         __FILE__, __LINE__, "no \"brake\", no \"force_monitor\": the defaults");
    const std::string text = mutate([](Json &j) {
        j["cables"][0]["winch"]["brake"] = {
            {"mode", "controlword"}, {"engage_ms", 120}, {"release_ms", 80}};
        j["cables"][1]["winch"]["brake"] = {{"mode", "output"}, {"engage_ms", 2000}};
        j["cables"][2]["winch"]["brake"] = {{"mode", "drive"}};
        j["cables"][3]["winch"]["force_monitor"] = {
            {"slack_margin_n", 0.25}, {"overload_margin_n", 5}, {"filter_ms", 2}};
        j["cables"][4]["winch"]["force_monitor"] = Json::object();
    });
    const endless::Robot r = endless::parse_robot(text, k_file);
    const auto &w = r.cables;
    endless::test::check(w[0].winch.brake.mode == endless::Brake::Mode::controlword &&
                             w[0].winch.brake.engage_ms == 120 &&
                             w[0].winch.brake.release_ms == 80 &&
                             w[1].winch.brake.mode == endless::Brake::Mode::output &&
                             w[1].winch.brake.engage_ms == 2000 &&
                             w[1].winch.brake.release_ms == 0 && w[2].winch.brake.is_default(),
                         __FILE__, __LINE__, "the brakes as written");
    const endless::ForceMonitor &f3 = w[3].winch.force_monitor, &f4 = w[4].winch.force_monitor;
    endless::test::check(f3.given && f3.slack_margin_n == 0.25 && f3.overload_margin_n == 5.0 &&
                             f3.filter_ms == 2.0,
                         __FILE__, __LINE__, "the force monitor as written");
    endless::test::check(f4.given && f4.slack_margin_n == 0.5 * w[4].f_min &&
                             f4.overload_margin_n == 0.2 * w[4].f_max && f4.filter_ms == 20.0,
                         __FILE__, __LINE__, "an empty force_monitor: the firmware's defaults");
    const std::string canon = endless::robot_to_json(r);
    const Json cj = Json::parse(canon);
    endless::test::check(!cj["cables"][2]["winch"].contains("brake") &&
                             cj["cables"][1]["winch"]["brake"]["release_ms"] == 0 &&
                             cj["cables"][4]["winch"]["force_monitor"]["filter_ms"] == 20.0 &&
                             !cj["cables"][5]["winch"].contains("force_monitor"),
                         __FILE__, __LINE__,
                         "canonical output: defaults left out, given objects complete");
    round_trip(r);

    const std::string W = F + "cables[0].winch.";
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["brake"] = {{"mode", "auto"}};
                 }),
                 W + "brake.mode: expected \"drive\", \"controlword\" or \"output\", found "
                     "string \"auto\"");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["brake"] = {{"engage_ms", 10}};
                 }),
                 W + "brake: missing field 'mode'");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["brake"] = {{"mode", "output"}, {"engage_ms", 2001}};
                 }),
                 W + "brake.engage_ms: expected an integer in 0..2000 (ms), found 2001");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["brake"] = {{"mode", "output"}, {"release_ms", 1.5}};
                 }),
                 W + "brake.release_ms: expected an integer in 0..2000 (ms), found 1.5");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["brake"] = {{"mode", "drive"}, {"engage_ms", 50}};
                 }),
                 W + "brake.engage_ms: expected 0 or no field with \"mode\": \"drive\" (the "
                     "drive times its own brake), found 50");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["brake"] = {{"mode", "output"}, {"engage_s", 50}};
                 }),
                 W + "brake: unknown field 'engage_s' (did you mean 'engage_ms'?)");
    const std::string fmin = "1", fmax = "10"; // the Z12's force limits
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["force_monitor"] = {{"slack_margin_n", 1e6}};
                 }),
                 W + "force_monitor.slack_margin_n: expected a number in [0, f_min] = [0, " + fmin +
                     "] (N; the slack limit f_min - margin stays >= 0), found 1000000.0");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["force_monitor"] = {{"overload_margin_n", -1}};
                 }),
                 W + "force_monitor.overload_margin_n: expected a number in [0, f_max] = [0, " +
                     fmax + "] (N; the overload limit f_max + margin at most 2 f_max), found -1");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["force_monitor"] = {{"filter_ms", 1}};
                 }),
                 W + "force_monitor.filter_ms: expected a time constant in [2, 1000] ms (one loop "
                     "period at control.rate_hz = 500 up to 1 s), found 1");
    expect_error(mutate([](Json &j) {
                     j["control"]["rate_hz"] = 20;
                     j["cables"][0]["winch"]["force_monitor"] = Json::object();
                 }),
                 W + "force_monitor.filter_ms: expected a time constant in [50, 1000] ms (one "
                     "loop period at control.rate_hz = 20 up to 1 s), found the default 20: give "
                     "filter_ms");
    expect_error(mutate([](Json &j) {
                     j["cables"][0]["winch"]["force_monitor"] = {{"filter_ms", 0}};
                 }),
                 W + "force_monitor.filter_ms: expected a number > 0, found 0");
}

int main()
{
    std::string tmpl = (fs::temp_directory_path() / "endless-test-robot-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) {
        std::perror("mkdtemp");
        return 1;
    }
    g_tmp = tmpl;
    endless::test::run("round trip", test_round_trip);
    endless::test::run("shipped robots", test_shipped);
    endless::test::run("bad input", test_bad_input);
    endless::test::run("drive profile", test_drive_profile);
    endless::test::run("brake and force monitor", test_brake_and_force_monitor);
    endless::test::run("corruption", test_corruption);
    endless::test::run("files and writer", test_files_and_writer);
    endless::test::run("cli", test_cli);
    std::error_code ec;
    fs::remove_all(g_tmp, ec);
    return endless::test::finish();
}
