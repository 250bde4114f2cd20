// The frame-log checker (hil_canlog_check.cpp) on logs made here: a valid master's traffic
// passes, and each rule it enforces fails on a log that breaks exactly that rule.
#define HIL_CANLOG_CHECK_NO_MAIN
#include "hil_canlog_check.cpp"

#include "../../host/analysis/check.hpp"

namespace
{

std::string line(const std::string &iface, const endless_can_frame_t &f, double t)
{
    char buf[300];
    int n = std::snprintf(buf, sizeof buf, "(%.6f) %s ", t, iface.c_str());
    if (f.flags & ENDLESS_CAN_FLAG_ERR) {
        n += std::snprintf(buf + n, sizeof buf - n, "%08X#", 0x20000000u | f.id);
    } else {
        n += std::snprintf(buf + n, sizeof buf - n, "%03X#", f.id);
    }
    for (int i = 0; i < f.len; ++i) {
        n += std::snprintf(buf + n, sizeof buf - n, "%02X", f.data[i]);
    }
    return std::string(buf) + "\n";
}

struct Log {
    std::string text;
    double t = 100.0;
    void add(const std::string &iface, const endless_can_frame_t &f)
    {
        text += line(iface, f, t += 0.0001);
    }
    void rpdo(const std::string &iface, uint8_t node, uint16_t cw, int32_t target,
              int16_t torque = 100)
    {
        endless_canopen_rpdo1_t v{cw, target, torque};
        endless_can_frame_t f{};
        if (endless_canopen_encode_rpdo1(node, &v, 0, &f) != ENDLESS_OK) {
            // what the codec refuses to make (a bad torque offset): the bytes by hand
            v.torque_offset_permille = 0;
            endless_canopen_encode_rpdo1(node, &v, 0, &f);
            f.data[6] = static_cast<uint8_t>(static_cast<uint16_t>(torque) & 0xFFu);
            f.data[7] = static_cast<uint8_t>(static_cast<uint16_t>(torque) >> 8);
        }
        add(iface, f);
    }
    void sync(const std::string &iface)
    {
        endless_can_frame_t f;
        endless_canopen_encode_sync(0, &f);
        add(iface, f);
    }
    void tpdo(const std::string &iface, uint8_t node, uint16_t sw, int32_t pos)
    {
        endless_canopen_tpdo1_t v{sw, pos, 0};
        endless_can_frame_t f;
        endless_canopen_encode_tpdo1(node, &v, 0, &f);
        add(iface, f);
    }
    // one cycle on both buses, nodes 1 and 2
    void cycle(uint16_t cw, int32_t target)
    {
        for (const char *b : {"can0", "can1"}) {
            rpdo(b, 1, cw, target);
            rpdo(b, 2, cw, target);
            sync(b);
            tpdo(b, 1, 0x0237, target);
            tpdo(b, 2, 0x0237, target);
        }
    }
};

// the traffic of a master that starts, enables, moves and quick-stops
Log nominal()
{
    Log l;
    endless_can_frame_t f;
    for (const char *b : {"can0", "can1"}) {
        endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_START, 0, &f);
        l.add(b, f);
        endless_sdo_t s{ENDLESS_SDO_DOWNLOAD_REQ, 0x6060, 0, 1, 8};
        endless_canopen_encode_sdo(1, 1, &s, &f);
        l.add(b, f);
        s.cmd = ENDLESS_SDO_DOWNLOAD_RSP;
        endless_canopen_encode_sdo(1, 0, &s, &f);
        l.add(b, f);
        endless_canopen_encode_heartbeat(1, ENDLESS_CANOPEN_HB_OPERATIONAL, &f);
        l.add(b, f);
    }
    l.cycle(ENDLESS_CIA402_CW_SHUTDOWN, 1000);
    l.cycle(ENDLESS_CIA402_CW_SWITCH_ON, 1000);
    for (int k = 0; k < 20; ++k) {
        l.cycle(ENDLESS_CIA402_CW_ENABLE_OPERATION, 1000 + 50 * k);
    }
    l.cycle(ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    return l;
}

Result run(const std::string &text, const Options &o)
{
    std::istringstream in(text);
    return check(in, "log", o);
}

bool mentions(const Result &r, const std::string &needle)
{
    for (const auto &p : r.problems) {
        if (p.find(needle) != std::string::npos) {
            return true;
        }
    }
    return false;
}

Options strict_all()
{
    Options o;
    o.max_cnt = 5000;
    o.max_step_cnt = 60;
    o.nodes_per_bus = 2;
    o.buses = 2;
    o.require_enabled = true;
    o.require_quick_stop = true;
    o.min_cycles = 20;
    o.strict = true;
    return o;
}

void test_valid()
{
    const Result r = run(nominal().text, strict_all());
    CHECK_MSG(r.problem_count == 0,
              "nominal log passes: " + (r.problems.empty() ? std::string() : r.problems[0]));
    CHECK_MSG(r.rpdo == 2 * 2 * 23 && r.tpdo == 2 * 2 * 23 && r.sdo == 2 && r.nmt == 2, "counts");
    CHECK_MSG(r.buses.at("can0").syncs == 23 && r.buses.at("can1").syncs == 23,
              "23 cycles per bus");
}

void test_each_rule_fails()
{
    Options o = strict_all();
    Log l = nominal();
    l.sync("can0");
    Result r = run(l.text, o);
    CHECK_MSG(mentions(r, "two SYNCs in one cycle"), "double SYNC found");

    l = nominal();
    l.rpdo("can1", 1, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.rpdo("can1", 1, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.sync("can1");
    r = run(l.text, o);
    CHECK_MSG(mentions(r, "two RPDOs in one cycle"), "RPDO after its SYNC found");

    Log e;
    e.cycle(ENDLESS_CIA402_CW_SHUTDOWN, 1000);
    e.cycle(ENDLESS_CIA402_CW_ENABLE_OPERATION, 1000);
    r = run(e.text, Options{});
    CHECK_MSG(mentions(r, "not preceded by 0x0006 -> 0x0007"), "0x06 -> 0x0F without 0x07 found");
    // transition 16: quick stop 0x0002, then enable operation 0x000F directly (QUICK STOP
    // ACTIVE with 0x605A = 6) is a valid re-enable
    l = nominal();
    l.cycle(ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.cycle(ENDLESS_CIA402_CW_ENABLE_OPERATION, 1950);
    r = run(l.text, o);
    CHECK_MSG(!mentions(r, "not preceded by"), "0x02 -> 0x0F (transition 16) refused");
    Log e2;
    e2.cycle(ENDLESS_CIA402_CW_SWITCH_ON, 1000);
    r = run(e2.text, Options{});
    CHECK_MSG(mentions(r, "switch on 0x0007 not after shutdown"), "0x07 first found");

    l = nominal();
    l.cycle(ENDLESS_CIA402_CW_QUICK_STOP, 1950 + 61);
    r = run(l.text, o);
    CHECK_MSG(mentions(r, "target jumps by 61"), "a 61-count step over the limit found");
    l = nominal();
    l.cycle(ENDLESS_CIA402_CW_SHUTDOWN, 1950 + 500);
    r = run(l.text, o);
    CHECK_MSG(!mentions(r, "target jumps"), "a switch-off frame's target is not a step");

    l = nominal();
    l.cycle(ENDLESS_CIA402_CW_QUICK_STOP, -5);
    r = run(l.text, Options{});
    CHECK_MSG(mentions(r, "target position -5"), "negative target found");
    l = nominal();
    l.cycle(ENDLESS_CIA402_CW_QUICK_STOP, 1990);
    o.max_cnt = 1980;
    r = run(l.text, o);
    CHECK_MSG(mentions(r, "target position 1990 counts out of [0, 1980]"),
              "target over --max-cnt found");
    o = strict_all();

    Options nm;
    nm.no_motion = true;
    r = run(nominal().text, nm);
    CHECK_MSG(mentions(r, "where no motion was expected"), "motion found under --no-motion");
    Log still;
    still.cycle(ENDLESS_CIA402_CW_SHUTDOWN, 1000);
    still.cycle(ENDLESS_CIA402_CW_SWITCH_ON, 1000);
    r = run(still.text, nm);
    CHECK_MSG(r.problem_count == 0, "no motion: a still log passes");

    l = nominal();
    l.rpdo("can0", 1, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.rpdo("can0", 2, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.sync("can0");
    l.rpdo("can0", 1, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.rpdo("can0", 2, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.sync("can0");
    r = run(l.text, o);
    CHECK_MSG(mentions(r, "SYNC counts of the buses differ by 2"),
              "one bus with two extra SYNCs found");

    l = nominal();
    l.rpdo("can0", 1, ENDLESS_CIA402_CW_QUICK_STOP, 1950);
    l.sync("can0");
    r = run(l.text, o);
    CHECK_MSG(mentions(r, "cycle with 1 RPDOs, expected 2"), "a cycle missing a node found");

    l = nominal();
    l.rpdo("can0", 1, 0x001F, 1950);
    r = run(l.text, Options{});
    CHECK_MSG(mentions(r, "controlword 0x001F"), "unknown controlword found");

    l = nominal();
    l.rpdo("can0", 1, ENDLESS_CIA402_CW_QUICK_STOP, 1950, 1001);
    r = run(l.text, Options{});
    CHECK_MSG(mentions(r, "torque offset 1001"), "torque offset over 1000 found");

    l = nominal();
    l.text += "(1.0) can0 2010203\n";
    r = run(l.text, Options{});
    CHECK_MSG(mentions(r, "log:" + std::to_string(std::count(l.text.begin(), l.text.end(), '\n')) +
                              ": unreadable"),
              "unreadable line found with its line number");

    l = nominal();
    l.text += "(1.0) can0 201#0F00\n";
    r = run(l.text, Options{});
    CHECK_MSG(mentions(r, "RPDO1 0x201 does not decode (length 2)"), "short RPDO found");

    Options req = strict_all();
    Log partial;
    partial.cycle(ENDLESS_CIA402_CW_SHUTDOWN, 1000);
    partial.cycle(ENDLESS_CIA402_CW_SWITCH_ON, 1000);
    r = run(partial.text, req);
    CHECK_MSG(mentions(r, "never commanded enable operation"), "--require-enabled");
    CHECK_MSG(mentions(r, "2 SYNCs, expected at least 20"), "--min-cycles");
    Log noqs = nominal();
    noqs.text = noqs.text.substr(0, noqs.text.rfind("can0 201#0200")); // drop the quick stop cycle
    noqs.text = noqs.text.substr(0, noqs.text.rfind('\n') + 1);
    r = run(noqs.text, req);
    CHECK_MSG(mentions(r, "never commanded quick stop"), "--require-quick-stop");
    Options fin;
    fin.final_cw = ENDLESS_CIA402_CW_SHUTDOWN;
    fin.no_quick_stop = true;
    r = run(nominal().text, fin);
    CHECK_MSG(mentions(r, "last controlword 0x0002, expected 0x0006") &&
                  mentions(r, "was commanded quick stop"),
              "--final-cw and --no-quick-stop");
    Log shut = nominal();
    shut.cycle(ENDLESS_CIA402_CW_SHUTDOWN, 1950);
    fin.no_quick_stop = false;
    r = run(shut.text, fin);
    CHECK_MSG(r.problem_count == 0, "--final-cw 0x06 passes after a shutdown");
}

void test_drive_garbage_and_errors()
{
    Log l = nominal();
    endless_can_frame_t f{};
    f.id = ENDLESS_CANOPEN_ID_TPDO1 + 1;
    f.len = 3;
    l.add("can1", f);
    f.id = 0x555;
    f.len = 2;
    l.add("can1", f);
    f.flags = ENDLESS_CAN_FLAG_ERR;
    f.id = ENDLESS_CAN_ERR_PROT;
    f.len = 8;
    l.add("can1", f);
    Result r = run(l.text, Options{});
    CHECK_MSG(r.problem_count == 0 && r.malformed_drive == 1 && r.unknown == 1 && r.errors == 1,
              "garbage from drives counted, not a failure by default");
    Options s;
    s.strict = true;
    r = run(l.text, s);
    CHECK_MSG(mentions(r, "TPDO1 0x181 does not decode") && mentions(r, "0x555"),
              "--strict fails on them");
}

// brakes: node 1 by controlword bit 14, node 2 by 0x60FE:1, on both buses
void braked_cycle(Log &l, uint16_t cw, bool brake, int32_t target, uint16_t sw)
{
    for (const char *b : {"can0", "can1"}) {
        l.rpdo(b, 1, static_cast<uint16_t>(cw | (brake ? ENDLESS_CIA402_CW_BRAKE : 0u)), target);
        l.rpdo(b, 2, cw, target);
        l.sync(b);
        l.tpdo(b, 1, sw, target);
        l.tpdo(b, 2, sw, target);
    }
}

void output_brake(Log &l, uint32_t value)
{
    for (const char *b : {"can0", "can1"}) {
        endless_sdo_t s{ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_DIGITAL_OUTPUTS, 1, 4, value};
        endless_can_frame_t f;
        endless_canopen_encode_sdo(2, 1, &s, &f);
        l.add(b, f);
    }
}

struct BrakedRun {
    bool release_early = false, no_standstill = false, move_braked = false;
    int engaged_cycles = 10; // 1 ms each
};

Log braked(const BrakedRun &k)
{
    Log l;
    const uint16_t en = ENDLESS_CIA402_CW_ENABLE_OPERATION;
    braked_cycle(l, ENDLESS_CIA402_CW_SHUTDOWN, true, 1000, 0x0231);
    braked_cycle(l, ENDLESS_CIA402_CW_SWITCH_ON, true, 1000, 0x0233);
    if (k.release_early) {
        output_brake(l, 0);
    }
    braked_cycle(l, en, true, 1000, 0x0237);
    braked_cycle(l, en, true, 1000, 0x0237);
    if (!k.release_early) {
        output_brake(l, 0);
    }
    for (int c = 0; c < 10; ++c) {
        braked_cycle(l, en, false, 1000 + 50 * c, 0x0237);
    }
    for (int c = 0; c < (k.no_standstill ? 0 : 4); ++c) {
        braked_cycle(l, en, false, 1450, 0x0237);
    }
    output_brake(l, ENDLESS_CANOPEN_DO_BRAKE);
    for (int c = 0; c < k.engaged_cycles; ++c) {
        braked_cycle(l, en, true, k.move_braked && c == 3 ? 1451 : 1450, 0x0237);
    }
    braked_cycle(l, ENDLESS_CIA402_CW_SHUTDOWN, true, 1450, 0x0233);
    return l;
}

void test_brakes()
{
    Options o;
    o.brakes_ms = 9;
    o.require_enabled = true;
    o.nodes_per_bus = 2;
    Result r = run(braked({}).text, o);
    CHECK_MSG(r.problem_count == 0,
              "braked run passes: " + (r.problems.empty() ? std::string() : r.problems[0]));
    BrakedRun k;
    k.release_early = true;
    CHECK_MSG(mentions(run(braked(k).text, o), "released before every drive reported"),
              "a release before enable found");
    k = {};
    k.engaged_cycles = 5;
    CHECK_MSG(mentions(run(braked(k).text, o), "expected at least 9 ms (the engage time)"),
              "a switch-off before the engage time found");
    k = {};
    k.no_standstill = true;
    CHECK_MSG(mentions(run(braked(k).text, o), "brake applied while the winch moved"),
              "a brake applied in motion found");
    k = {};
    k.move_braked = true;
    CHECK_MSG(mentions(run(braked(k).text, o), "target moves while the brakes are applied"),
              "a motion against the brakes found");
    CHECK_MSG(mentions(run(nominal().text, o), "no brake command"), "an unbraked node found");
    // without --brakes, bit 14 is set aside and nothing about brakes is checked
    r = run(braked(k).text, Options{});
    CHECK_MSG(r.problem_count == 0, "bit 14 passes the CiA 402 checks: " +
                                        (r.problems.empty() ? std::string() : r.problems[0]));
}

// --image: a motion of the Z12 image's platform, every cycle the IK of one pose (the core's
// IK, converted with the firmware's winch conversion), decelerated to rest and held, then
// switched off; and each way of breaking the IK check
struct Motion {
    const Geometry &g;
    Log l;
    endless_data_f64_t *d = new endless_data_f64_t;
    std::map<int, std::pair<std::string, int>> where; // cable -> (bus, node)
    explicit Motion(const Geometry &geo) : g(geo)
    {
        endless_data_init_f64(&g.model, d, nullptr);
        for (const auto &[k, c] : g.cable) {
            where[c] = k;
        }
    }
    Motion(const Motion &) = delete;
    Motion &operator=(const Motion &) = delete;
    ~Motion() { delete d; }
    // one cycle at pose (x, y, z, roll, pitch, yaw); off_m added to cable `bad`'s length;
    // buses named in `skip` get nothing (a lost bus)
    void cycle(const double p[6], uint16_t cw, int bad = -1, double off_m = 0.0,
               const std::string &skip = "")
    {
        endless_pose_f64_t pose;
        pose.r[0] = p[0];
        pose.r[1] = p[1];
        pose.r[2] = p[2];
        endless_rot_from_rpy_f64(p[3], p[4], p[5], pose.R);
        CHECK_MSG(endless_ik_f64(&g.model, &pose, d) == ENDLESS_OK, "the test's pose has an IK");
        std::set<std::string> buses;
        for (int i = 0; i < g.m; ++i) {
            const auto &[bus, node] = where[i];
            buses.insert(bus);
            if (bus == skip) {
                continue;
            }
            int32_t cnt = 0;
            endless_fw_winch_counts(&g.winch[i], d->length[i] + (i == bad ? off_m : 0.0), &cnt);
            l.rpdo(bus, static_cast<uint8_t>(node), cw, cnt);
        }
        for (const auto &b : buses) {
            if (b != skip) {
                l.sync(b);
            }
        }
    }
};

// the platform from the frame's centre along x: accelerate at a, cruise at v, then (stop_at
// cycles in) decelerate at a to rest (sudden: at once) and hold `hold` cycles (no_stop: switch
// off while cruising); then shutdown.
// Returns the log; bad/off_m/at_cycle: one cable off in one cycle; lost: a bus that vanishes
// halfway
std::string motion_log(const Geometry &g, bool sudden = false, int hold = 8, int bad = -1,
                       double off_m = 0.0, int at_cycle = -1, const std::string &lost = "",
                       bool no_stop = false)
{
    Motion mo(g);
    double amin = 1e9;
    for (int i = 0; i < g.m; ++i) {
        amin = std::min(amin, (g.amax_cnt[i] - 2.0) / (g.winch[i].counts_per_m * g.dt_s * g.dt_s));
    }
    const double a = 0.25 * amin, v = 0.05, dt = g.dt_s;
    double p[6] = {g.start[0], g.start[1], g.start[2], 0.0, 0.0, 0.0};
    for (int k = 0; k < 2; ++k) {
        mo.cycle(p, k == 0 ? ENDLESS_CIA402_CW_SHUTDOWN : ENDLESS_CIA402_CW_SWITCH_ON);
    }
    double speed = 0.0;
    int k = 0;
    const int cruise_end = static_cast<int>(v / a / dt) + 40;
    bool stopping = false;
    int held = 0;
    for (; held < hold && !(no_stop && k == cruise_end); ++k) {
        if (k >= cruise_end) {
            stopping = true;
        }
        if (stopping) {
            speed = sudden ? 0.0 : std::max(0.0, speed - a * dt);
        } else {
            speed = std::min(v, speed + a * dt);
        }
        p[0] += speed * dt;
        held += stopping && speed == 0.0;
        const std::string skip = (!lost.empty() && k > cruise_end / 2) ? lost : "";
        mo.cycle(p, ENDLESS_CIA402_CW_ENABLE_OPERATION, k == at_cycle ? bad : -1, off_m, skip);
    }
    mo.cycle(p, ENDLESS_CIA402_CW_SHUTDOWN, -1, 0.0, lost);
    return mo.l.text;
}

void test_ik(const char *image)
{
    Geometry g;
    std::string why;
    CHECK_MSG(load_geometry(image, g, why), "the Z12 image loads: " + why);
    if (!g.loaded) {
        return;
    }
    Options o;
    o.standstill = 5;
    o.final_cw = ENDLESS_CIA402_CW_SHUTDOWN;
    o.no_quick_stop = true;
    auto run_g = [&](const std::string &text, const Options &opt) {
        std::istringstream in(text);
        return check(in, "log", opt, &g);
    };
    Result r = run_g(motion_log(g), o);
    CHECK_MSG(r.problem_count == 0, "a decelerated stop of IK poses passes: " +
                                        (r.problems.empty() ? std::string() : r.problems[0]));
    CHECK_MSG(r.ik_checked > 50 && r.ik_err_max_m < 2e-5 && r.ik_still_end >= 5,
              "every enabled cycle checked, within counts' rounding, at rest at the end");
    r = run_g(motion_log(g, false, 8, 4, 3e-4, 30), o);
    CHECK_MSG(r.problem_count >= 1 && mentions(r, "no pose's IK"),
              "one cable 0.3 mm off in one cycle: not the IK of one pose");
    r = run_g(motion_log(g, false, 8, 4, 5e-5, 30), o);
    CHECK_MSG(!mentions(r, "no pose's IK"), "0.05 mm off: within the 0.1 mm tolerance");
    r = run_g(motion_log(g, true), o);
    CHECK_MSG(mentions(r, "acceleration limit"), "a stop at once: beyond the acceleration limit");
    r = run_g(motion_log(g, false, 8, -1, 0.0, -1, "", true), o);
    CHECK_MSG(mentions(r, "not at rest"), "switched off while moving: not at rest");
    r = run_g(motion_log(g, false, 4), o);
    CHECK_MSG(r.problem_count == 0 && r.ik_still_end >= 5, "4 cycles held after the ramp: enough");
    Options lost = o;
    lost.lost_bus = "can2";
    r = run_g(motion_log(g, false, 8, -1, 0.0, -1, "can2"), lost);
    CHECK_MSG(r.problem_count == 0, "can2 lost halfway, the other 8 cables stop as one pose: " +
                                        (r.problems.empty() ? std::string() : r.problems[0]));
    r = run_g(motion_log(g, false, 8, -1, 0.0, -1, "can2"), o);
    CHECK_MSG(mentions(r, "SYNC counts of the buses differ") && mentions(r, "last controlword"),
              "without --lost-bus: the SYNC counts and can2's last controlword fail");
    r = run_g(motion_log(g, false, 8, 4, 3e-4, 60, "can2"), lost);
    CHECK_MSG(mentions(r, "no pose's IK"), "the IK check still works on the remaining cables");
    Log stray;
    stray.rpdo("can7", 1, ENDLESS_CIA402_CW_SHUTDOWN, 1000);
    r = run_g(stray.text, Options{});
    CHECK_MSG(mentions(r, "no cable of the image") && mentions(r, "no cycle with every drive"),
              "a node the image does not have; no cycle to check");
    Geometry none;
    CHECK_MSG(!load_geometry("/nonexistent.img", none, why) &&
                  why.find("cannot open") != std::string::npos,
              "a missing image is named");
}

} // namespace

int main(int argc, char **argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: test_canlog_check Z12_IMAGE\n");
        return 2;
    }
    endless::test::run("valid log", test_valid);
    endless::test::run("each rule", test_each_rule_fails);
    endless::test::run("garbage", test_drive_garbage_and_errors);
    endless::test::run("brakes", test_brakes);
    endless::test::run("IK of one pose (--image)", [&] { test_ik(argv[1]); });
    return endless::test::finish();
}
