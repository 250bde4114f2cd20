// The drive simulator without sockets: frames in through WinchSim::receive, out through
// take_output (host/lib winchsim.hpp). Every frame is made and read with the firmware's
// codec (endless/protocol/canopen.h), so the two sides agree on the bytes.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "../../host/analysis/check.hpp"
#include "endless/protocol/canopen.h"
#include "endless/host/error.hpp"
#include "endless/host/winchsim.hpp"
#include "endless/kinematics.h"

using namespace endless;

namespace
{

WinchSimConfig two_drives()
{
    WinchSimConfig c;
    c.buses = {"vcan0", "vcan1"};
    SimDriveConfig a;
    a.bus = 0;
    a.node = 1;
    a.counts_per_m = 10000.0;
    a.max_speed_mps = 0.5;
    a.max_accel_mps2 = 2.0;
    SimDriveConfig b = a;
    b.node = 2;
    SimDriveConfig d = a;
    d.bus = 1;
    d.node = 1;
    c.drives = {a, b, d};
    c.lag_s = 0.01;
    c.heartbeat_ms = 50;
    return c;
}

endless_can_frame_t nmt(uint8_t cmd, uint8_t node)
{
    endless_can_frame_t f;
    endless_canopen_encode_nmt(cmd, node, &f);
    return f;
}

endless_can_frame_t sync_frame()
{
    endless_can_frame_t f;
    endless_canopen_encode_sync(0, &f);
    return f;
}

endless_can_frame_t rpdo(uint8_t node, uint16_t cw, int32_t target, int16_t torque = 0)
{
    endless_canopen_rpdo1_t v{cw, target, torque};
    endless_can_frame_t f;
    endless_canopen_encode_rpdo1(node, &v, 0, &f);
    return f;
}

endless_can_frame_t sdo(uint8_t node, endless_sdo_cmd_t cmd, uint16_t index, uint8_t sub,
                        uint8_t size, uint32_t value)
{
    endless_sdo_t v{cmd, index, sub, size, value};
    endless_can_frame_t f;
    endless_canopen_encode_sdo(node, 1, &v, &f);
    return f;
}

struct Seen {
    std::vector<SimOutFrame> frames;
    int count(endless_canopen_kind_t kind, int bus = -1, int node = -1) const
    {
        int n = 0;
        for (const auto &o : frames) {
            endless_canopen_kind_t k;
            uint8_t nd = 0;
            endless_canopen_classify(&o.frame, &k, &nd);
            n += k == kind && (bus < 0 || o.bus == bus) && (node < 0 || nd == node);
        }
        return n;
    }
    // the TPDO1 of (bus, node) in this batch; false when there is none
    bool tpdo(int bus, int node, endless_canopen_tpdo1_t &v) const
    {
        for (const auto &o : frames) {
            uint8_t nd = 0;
            endless_canopen_tpdo1_t t;
            if (o.bus == bus && endless_canopen_decode_tpdo1(&o.frame, &nd, &t) == ENDLESS_OK &&
                nd == node) {
                v = t;
                return true;
            }
        }
        return false;
    }
};

Seen take(WinchSim &s)
{
    return Seen{s.take_output()};
}

// one control cycle of a master on bus 0 and 1: RPDOs to every node, then SYNC
Seen cycle(WinchSim &s, double &t, uint16_t cw, int32_t target, double dt = 0.01)
{
    t += dt;
    for (int bus = 0; bus < 2; ++bus) {
        for (uint8_t node = 1; node <= (bus == 0 ? 2 : 1); ++node) {
            s.receive(bus, rpdo(node, cw, target), t);
        }
        s.receive(bus, sync_frame(), t);
    }
    return take(s);
}

// endless's PDO1 layout, written as the firmware's start-up does (the drive's factory mapping
// differs)
void map_pdos(WinchSim &s, int bus, uint8_t node, double t)
{
    for (int tx = 0; tx < 2; ++tx) {
        for (uint8_t k = 0; k < ENDLESS_CANOPEN_PDO1_CONFIG_STEPS; ++k) {
            endless_sdo_t w;
            (void)endless_canopen_pdo1_config(node, tx, 1, k, &w);
            s.receive(bus, sdo(node, w.cmd, w.index, w.subindex, w.size, w.value), t);
        }
    }
}

void enable(WinchSim &s, double &t, int32_t target)
{
    s.receive(0, nmt(ENDLESS_CANOPEN_NMT_START, 0), t);
    s.receive(1, nmt(ENDLESS_CANOPEN_NMT_START, 0), t);
    for (uint8_t node = 1; node <= 2; ++node) {
        s.receive(
            0, sdo(node, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8),
            t);
    }
    s.receive(1, sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8),
              t);
    map_pdos(s, 0, 1, t);
    map_pdos(s, 0, 2, t);
    map_pdos(s, 1, 1, t);
    take(s);
    cycle(s, t, ENDLESS_CIA402_CW_SHUTDOWN, target);
    cycle(s, t, ENDLESS_CIA402_CW_SWITCH_ON, target);
    cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, target);
}

void test_boot_and_heartbeat()
{
    WinchSim s(two_drives());
    s.poll(0.0);
    Seen boot = take(s);
    CHECK_MSG(boot.count(ENDLESS_CANOPEN_KIND_HEARTBEAT) == 3, "one boot-up heartbeat per drive");
    for (const auto &o : boot.frames) {
        uint8_t node = 0, state = 0xFF;
        CHECK_MSG(endless_canopen_decode_heartbeat(&o.frame, &node, &state) == ENDLESS_OK &&
                      state == ENDLESS_CANOPEN_HB_BOOTUP,
                  "boot-up state 0x00");
    }
    s.poll(0.049);
    CHECK_MSG(take(s).frames.empty(), "nothing before the heartbeat period");
    s.poll(0.050);
    Seen hb = take(s);
    CHECK_MSG(hb.count(ENDLESS_CANOPEN_KIND_HEARTBEAT) == 3, "heartbeat after 50 ms");
    uint8_t node = 0, state = 0;
    endless_canopen_decode_heartbeat(&hb.frames[0].frame, &node, &state);
    CHECK_MSG(state == ENDLESS_CANOPEN_HB_PREOP, "pre-operational after boot");
    CHECK_MSG(std::fabs(s.next_due_s() - 0.1) < 1e-9, "next heartbeat due at 100 ms");
    s.receive(0, nmt(ENDLESS_CANOPEN_NMT_START, 2), 0.06);
    CHECK_MSG(s.drive_nmt(1) == ENDLESS_CANOPEN_HB_OPERATIONAL &&
                  s.drive_nmt(0) == ENDLESS_CANOPEN_HB_PREOP,
              "NMT start of node 2 starts node 2 only");
    s.receive(0, nmt(ENDLESS_CANOPEN_NMT_START, 0), 0.07);
    CHECK_MSG(s.drive_nmt(0) == ENDLESS_CANOPEN_HB_OPERATIONAL &&
                  s.drive_nmt(2) == ENDLESS_CANOPEN_HB_PREOP,
              "NMT start all on bus 0 leaves bus 1 alone");
    take(s);
    // SDO write of 0x1017 changes the period
    s.receive(0, sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER, 0, 2, 20),
              0.08);
    take(s);
    int beats = 0;
    for (double t = 0.081; t < 0.1805; t += 0.001) {
        s.poll(t);
        beats += take(s).count(ENDLESS_CANOPEN_KIND_HEARTBEAT, 0, 1);
    }
    CHECK_MSG(beats == 5, "20 ms heartbeat: 5 in 100 ms, got " + std::to_string(beats));
}

void test_sdo_server()
{
    WinchSim s(two_drives());
    s.poll(0.0);
    take(s);
    auto ask = [&](const endless_can_frame_t &f, endless_sdo_t &rsp) {
        s.receive(0, f, 0.01);
        Seen r = take(s);
        for (const auto &o : r.frames) {
            uint8_t node = 0, to_drive = 1;
            if (endless_canopen_decode_sdo(&o.frame, &node, &to_drive, &rsp) == ENDLESS_OK &&
                !to_drive && node == 1) {
                return true;
            }
        }
        return false;
    };
    endless_sdo_t r{};
    CHECK_MSG(
        ask(sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8), r) &&
            r.cmd == ENDLESS_SDO_DOWNLOAD_RSP,
        "write 0x6060 = 8 confirmed");
    CHECK_MSG(ask(sdo(1, ENDLESS_SDO_UPLOAD_REQ, 0x6061, 0, 0, 0), r) &&
                  r.cmd == ENDLESS_SDO_UPLOAD_RSP && r.value == 8,
              "0x6061 shows mode 8");
    CHECK_MSG(ask(sdo(1, ENDLESS_SDO_UPLOAD_REQ, ENDLESS_CANOPEN_OD_STATUSWORD, 0, 0, 0), r) &&
                  endless_cia402_decode_statusword(static_cast<uint16_t>(r.value)) ==
                      ENDLESS_CIA402_SWITCH_ON_DISABLED,
              "statusword after boot: switch on disabled");
    CHECK_MSG(ask(sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_STATUSWORD, 0, 2, 0), r) &&
                  r.cmd == ENDLESS_SDO_ABORT && r.value == 0x06010002u,
              "statusword is read-only");
    CHECK_MSG(ask(sdo(1, ENDLESS_SDO_UPLOAD_REQ, 0x2345, 0, 0, 0), r) &&
                  r.cmd == ENDLESS_SDO_ABORT && r.value == ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT,
              "unknown object aborts");
    CHECK_MSG(
        ask(sdo(1, ENDLESS_SDO_UPLOAD_REQ, ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 3, 0, 0), r) &&
            r.cmd == ENDLESS_SDO_ABORT && r.value == ENDLESS_CANOPEN_SDO_ABORT_NO_SUBINDEX,
        "unknown subindex aborts");
    CHECK_MSG(
        ask(sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_TORQUE_OFFSET, 0, 2, 0xF000), r) &&
            r.cmd == ENDLESS_SDO_ABORT && r.value == ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE,
        "torque offset -4096 per mille refused");
    CHECK_MSG(
        ask(sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_TARGET_POSITION, 0, 2, 5), r) &&
            r.cmd == ENDLESS_SDO_ABORT && r.value == ENDLESS_CANOPEN_SDO_ABORT_LENGTH,
        "target position written with 2 bytes: length abort");
    CHECK_MSG(ask(sdo(1, ENDLESS_SDO_UPLOAD_REQ, ENDLESS_CANOPEN_OD_RATED_TORQUE, 0, 0, 0), r) &&
                  r.value == 2000,
              "rated torque 2000 mN m");
}

void test_enable_and_follow()
{
    WinchSim s(two_drives());
    double t = 0.0;
    s.poll(t);
    s.set_initial_position(0, 20000.0);
    // RPDOs before NMT start are ignored
    s.receive(0, rpdo(1, ENDLESS_CIA402_CW_SHUTDOWN, 20000), t);
    CHECK_MSG(s.drive_state(0) == ENDLESS_CIA402_SWITCH_ON_DISABLED,
              "RPDO ignored in pre-operational");
    s.receive(0, nmt(ENDLESS_CANOPEN_NMT_START, 0), t);
    s.receive(1, nmt(ENDLESS_CANOPEN_NMT_START, 0), t);
    for (uint8_t node = 1; node <= 2; ++node) {
        s.receive(
            0, sdo(node, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8),
            t);
    }
    s.receive(1, sdo(1, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8),
              t);
    map_pdos(s, 0, 1, t);
    map_pdos(s, 0, 2, t);
    map_pdos(s, 1, 1, t);
    take(s);
    const endless_cia402_state_t want[] = {ENDLESS_CIA402_READY_TO_SWITCH_ON,
                                           ENDLESS_CIA402_SWITCHED_ON,
                                           ENDLESS_CIA402_OPERATION_ENABLED};
    const uint16_t cws[] = {ENDLESS_CIA402_CW_SHUTDOWN, ENDLESS_CIA402_CW_SWITCH_ON,
                            ENDLESS_CIA402_CW_ENABLE_OPERATION};
    for (int k = 0; k < 3; ++k) {
        Seen c = cycle(s, t, cws[k], 20000);
        endless_canopen_tpdo1_t v{};
        CHECK_MSG(c.tpdo(0, 1, v) && endless_cia402_decode_statusword(v.statusword) == want[k],
                  std::string("TPDO statusword after controlword step ") + std::to_string(k));
        CHECK_MSG(c.count(ENDLESS_CANOPEN_KIND_TPDO1) == 3, "one TPDO per drive per SYNC");
    }
    endless_canopen_tpdo1_t v{};
    Seen c = cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 20000);
    CHECK_MSG(c.tpdo(0, 1, v) && v.actual_pos_cnt == 20000, "holds the start position");
    // a 0.1 m step: speed 0.5 m/s = 5000 cnt/s, accel 2 m/s^2 = 20000 cnt/s^2
    double vmax_seen = 0.0, prev_v = 0.0, amax_seen = 0.0;
    for (int k = 0; k < 100; ++k) {
        cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 21000);
        const double vel = s.drive_velocity_cnt_s(0);
        vmax_seen = std::max(vmax_seen, std::fabs(vel));
        amax_seen = std::max(amax_seen, std::fabs(vel - prev_v) / 0.01);
        prev_v = vel;
    }
    CHECK_MSG(vmax_seen <= 5000.0 + 1e-6, "speed limit kept: " + std::to_string(vmax_seen));
    CHECK_MSG(vmax_seen > 4000.0, "the step is fast enough to reach the speed limit");
    CHECK_MSG(amax_seen <= 20000.0 + 1e-6, "acceleration limit kept: " + std::to_string(amax_seen));
    CHECK_MSG(std::fabs(s.drive_position_cnt(0) - 21000.0) < 1.0, "reaches the target");
    // CSP interpolation with velocity feed-forward: a slow ramp is followed without lag (the
    // first-order lag acts on the error only, which the ramp's start left)
    for (int k = 1; k <= 50; ++k) {
        cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 21000 + 10 * k); // 1000 cnt/s
    }
    const double lag = 21500.0 - s.drive_position_cnt(0);
    CHECK_MSG(std::fabs(lag) < 2.0, "ramp followed without lag: " + std::to_string(lag));
    // torque actual: offset plus stiffness x following error; with no cable load the offset
    // drives the winch out past the target (position loop of finite stiffness)
    t += 0.01;
    s.receive(0, rpdo(1, ENDLESS_CIA402_CW_ENABLE_OPERATION, 21500, 321), t);
    s.receive(0, sync_frame(), t);
    c = take(s);
    const bool got = c.tpdo(0, 1, v);
    // 1e4 per mille per metre at 10000 counts/m: 1 per mille per count
    const double expect = 321.0 + 1e4 * (21500.0 - s.drive_position_cnt(0)) / 10000.0;
    CHECK_MSG(got && std::fabs(v.torque_actual_permille - expect) <= 1.0 &&
                  s.drive_position_cnt(0) > 21500.0 && v.torque_actual_permille < 321,
              "torque actual from the offset: " + std::to_string(v.torque_actual_permille));
    // a malformed RPDO changes nothing
    endless_can_frame_t bad = rpdo(1, ENDLESS_CIA402_CW_QUICK_STOP, 0);
    bad.len = 3;
    s.receive(0, bad, t);
    CHECK_MSG(s.stats().rpdo_bad == 1 && s.drive_state(0) == ENDLESS_CIA402_OPERATION_ENABLED &&
                  s.drive_target_cnt(0) == 21500,
              "RPDO of length 3 counted and ignored");
    // quick stop: decelerate, then switch on disabled
    cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 23000);
    cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 23000);
    CHECK_MSG(std::fabs(s.drive_velocity_cnt_s(0)) > 100.0, "moving before the quick stop");
    c = cycle(s, t, ENDLESS_CIA402_CW_QUICK_STOP, 23000);
    CHECK_MSG(c.tpdo(0, 1, v) && endless_cia402_decode_statusword(v.statusword) ==
                                     ENDLESS_CIA402_QUICK_STOP_ACTIVE,
              "quick stop active while decelerating");
    for (int k = 0; k < 50; ++k) {
        cycle(s, t, ENDLESS_CIA402_CW_QUICK_STOP, 23000);
    }
    CHECK_MSG(s.drive_state(0) == ENDLESS_CIA402_SWITCH_ON_DISABLED &&
                  s.drive_velocity_cnt_s(0) == 0.0,
              "stopped and switch on disabled after the quick stop");
    CHECK_MSG(s.drive_position_cnt(0) < 23000.0 - 100.0,
              "stopped short of the target (it did not follow it)");
}

void test_emcy_and_fault_reset()
{
    WinchSimConfig c = two_drives();
    c.faults.push_back(parse_winchsim_fault("emcy:node=2,bus=vcan0,cycle=10,code=0x7500", c.buses));
    WinchSim s(c);
    double t = 0.0;
    s.poll(t);
    enable(s, t, 0); // 3 cycles
    bool emcy_seen = false;
    for (int k = 0; k < 6; ++k) {
        Seen o = cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0);
        for (const auto &f : o.frames) {
            uint8_t node = 0;
            endless_canopen_emcy_t e{};
            if (endless_canopen_decode_emcy(&f.frame, &node, &e) == ENDLESS_OK) {
                CHECK_MSG(!emcy_seen && k == 6 && node == 2 && e.error_code == 0x7500 &&
                              e.error_register != 0,
                          "one EMCY 0x7500 from node 2 at the 10th SYNC (k " + std::to_string(k) +
                              ")");
                emcy_seen = true;
            }
        }
    }
    Seen o = cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0); // 10th SYNC
    endless_canopen_emcy_t e{};
    uint8_t node = 0;
    for (const auto &f : o.frames) {
        if (endless_canopen_decode_emcy(&f.frame, &node, &e) == ENDLESS_OK) {
            emcy_seen = node == 2 && e.error_code == 0x7500;
        }
    }
    CHECK_MSG(emcy_seen, "EMCY 0x7500 from node 2 at the 10th SYNC");
    CHECK_MSG(s.drive_state(1) == ENDLESS_CIA402_FAULT, "node 2 in fault");
    CHECK_MSG(s.drive_state(0) == ENDLESS_CIA402_OPERATION_ENABLED &&
                  s.drive_state(2) == ENDLESS_CIA402_OPERATION_ENABLED,
              "the other drives run on");
    endless_canopen_tpdo1_t v{};
    o = cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0);
    CHECK_MSG(o.tpdo(0, 2, v) &&
                  endless_cia402_decode_statusword(v.statusword) == ENDLESS_CIA402_FAULT,
              "statusword reports fault");
    // fault reset edge, then the enable sequence again
    o = cycle(s, t, ENDLESS_CIA402_CW_FAULT_RESET, 0);
    bool reset_emcy = false;
    for (const auto &f : o.frames) {
        if (endless_canopen_decode_emcy(&f.frame, &node, &e) == ENDLESS_OK && node == 2 &&
            e.error_code == 0) {
            reset_emcy = true;
        }
    }
    CHECK_MSG(reset_emcy, "EMCY error reset (0x0000) after the fault reset");
    CHECK_MSG(s.drive_state(1) == ENDLESS_CIA402_SWITCH_ON_DISABLED,
              "fault reset -> switch on disabled");
    cycle(s, t, ENDLESS_CIA402_CW_SHUTDOWN, 0);
    cycle(s, t, ENDLESS_CIA402_CW_SWITCH_ON, 0);
    cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0);
    CHECK_MSG(s.drive_state(1) == ENDLESS_CIA402_OPERATION_ENABLED, "re-enabled after the reset");
    CHECK_MSG(s.stats().faults_started == 1, "the fault happened once");
}

void test_heartbeat_stop_and_silent()
{
    WinchSimConfig c = two_drives();
    c.faults.push_back(parse_winchsim_fault("heartbeat-stop:node=1,bus=0,at=0.1", c.buses));
    c.faults.push_back(parse_winchsim_fault("silent:node=1,bus=1,at=0.1,for=0.2", c.buses));
    WinchSim s(c);
    double t = 0.0;
    s.poll(t);
    enable(s, t, 0);
    int hb_n1_b0 = 0, hb_n2_b0 = 0, tpdo_b1 = 0;
    for (int k = 0; k < 20; ++k) { // 0.2 s after the fault start
        Seen o = cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0);
        if (k >= 8) {
            hb_n1_b0 += o.count(ENDLESS_CANOPEN_KIND_HEARTBEAT, 0, 1);
            hb_n2_b0 += o.count(ENDLESS_CANOPEN_KIND_HEARTBEAT, 0, 2);
            tpdo_b1 +=
                o.count(ENDLESS_CANOPEN_KIND_TPDO1, 1) + o.count(ENDLESS_CANOPEN_KIND_HEARTBEAT, 1);
        }
    }
    CHECK_MSG(hb_n1_b0 == 0, "no heartbeat from bus 0 node 1 after at=0.1");
    CHECK_MSG(hb_n2_b0 >= 2, "bus 0 node 2 still beats");
    CHECK_MSG(tpdo_b1 == 0, "silent drive sends nothing");
    CHECK_MSG(s.drive_state(0) == ENDLESS_CIA402_OPERATION_ENABLED,
              "heartbeat-stop leaves the drive running");
    int back = 0;
    for (int k = 0; k < 15; ++k) {
        back +=
            cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0).count(ENDLESS_CANOPEN_KIND_TPDO1, 1);
    }
    CHECK_MSG(back > 0, "silent for=0.2: the drive answers again");
    bool ended = false;
    for (const auto &l : s.take_log()) {
        ended = ended || l.find("ends") != std::string::npos;
    }
    CHECK_MSG(ended, "the log says when the fault ends");
}

// frozen: the winch stops following while the drive stays enabled and keeps reporting (a
// stalled motor: the master's tracking monitor has to see it); the other drive follows
void test_frozen()
{
    WinchSimConfig c = two_drives();
    c.faults.push_back(parse_winchsim_fault("frozen:node=1,bus=0,cycle=5", c.buses));
    WinchSim s(c);
    double t = 0.0;
    s.poll(t);
    s.set_initial_position(0, 20000.0);
    s.set_initial_position(1, 20000.0);
    enable(s, t, 20000);
    cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 20000); // 4th SYNC
    int tpdo1 = 0;
    for (int k = 0; k < 100; ++k) { // from the 5th SYNC: frozen; targets 1 count per cycle on
        tpdo1 += cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 20001 + k)
                     .count(ENDLESS_CANOPEN_KIND_TPDO1, 0, 1);
    }
    CHECK_MSG(std::fabs(s.drive_position_cnt(0) - 20000.0) < 1.0, "frozen winch does not follow");
    CHECK_MSG(std::fabs(s.drive_position_cnt(1) - 20100.0) < 5.0, "the other winch follows");
    CHECK_MSG(s.drive_state(0) == ENDLESS_CIA402_OPERATION_ENABLED, "frozen drive stays enabled");
    CHECK_MSG(tpdo1 == 100, "frozen drive keeps sending its TPDO every SYNC");
}

void test_late_tpdo_garbage_error_frames()
{
    WinchSimConfig c = two_drives();
    c.faults.push_back(parse_winchsim_fault("late-tpdo:node=2,delay=15,cycle=5", c.buses));
    c.faults.push_back(parse_winchsim_fault("garbage:bus=1,count=4,seed=7,cycle=5", c.buses));
    c.faults.push_back(parse_winchsim_fault("error-frames:bus=vcan1,count=2,cycle=5", c.buses));
    WinchSim s(c);
    double t = 0.0;
    s.poll(t);
    enable(s, t, 0);
    cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0);          // 4th
    Seen o = cycle(s, t, ENDLESS_CIA402_CW_ENABLE_OPERATION, 0); // 5th: faults start
    endless_canopen_tpdo1_t v{};
    CHECK_MSG(!o.tpdo(0, 2, v) && o.tpdo(0, 1, v), "node 2's TPDO held back, node 1's sent");
    s.poll(t + 0.010);
    CHECK_MSG(!take(s).tpdo(0, 2, v), "not yet after 10 ms");
    CHECK_MSG(std::fabs(s.next_due_s() - (t + 0.015)) < 1e-9, "next due: the delayed TPDO");
    s.poll(t + 0.015);
    CHECK_MSG(take(s).tpdo(0, 2, v), "sent 15 ms after its SYNC");
    int garbage = 0, errors = 0, on_bus0 = 0;
    for (const auto &f : o.frames) {
        endless_canopen_kind_t kind;
        uint8_t node = 0;
        endless_canopen_classify(&f.frame, &kind, &node);
        if (f.frame.flags & ENDLESS_CAN_FLAG_ERR) {
            ++errors;
            on_bus0 += f.bus == 0;
            continue;
        }
        endless_canopen_tpdo1_t t1;
        endless_canopen_emcy_t e;
        uint8_t st = 0;
        const bool valid = endless_canopen_decode_tpdo1(&f.frame, &node, &t1) == ENDLESS_OK ||
                           endless_canopen_decode_emcy(&f.frame, &node, &e) == ENDLESS_OK ||
                           endless_canopen_decode_heartbeat(&f.frame, &node, &st) == ENDLESS_OK;
        if (f.bus == 1 && (!valid || kind == ENDLESS_CANOPEN_KIND_UNKNOWN)) {
            ++garbage;
        }
        on_bus0 += f.bus == 0 && !valid;
    }
    CHECK_MSG(garbage == 4, "4 garbage frames on bus 1, none decodes as drive traffic: " +
                                std::to_string(garbage));
    CHECK_MSG(errors == 2, "2 error frames on bus 1");
    CHECK_MSG(on_bus0 == 0, "bus 0 clean");
}

void test_fault_specs()
{
    const std::vector<std::string> buses = {"can0", "can1"};
    SimFault f = parse_winchsim_fault("emcy:node=3,at=2.5", buses);
    CHECK_MSG(f.kind == SimFaultKind::emcy && f.node == 3 && f.at_s == 2.5 && f.bus == -1 &&
                  f.code == 0x2310,
              "emcy spec");
    f = parse_winchsim_fault("garbage:bus=can1", buses);
    CHECK_MSG(f.bus == 1 && f.at_s == 0.0 && f.count == 2, "garbage on can1 from the first SYNC");
    const char *bad[] = {"meteor:node=1",
                         "emcy",
                         "emcy:node=0",
                         "emcy:node=128",
                         "emcy:node=1,at=1,cycle=2",
                         "emcy:node=1,for=2",
                         "garbage:node=1",
                         "late-tpdo:node=1,delay=-1",
                         "silent:node=1,bus=can7",
                         "emcy:node=1,at=nan",
                         "emcy:node=1,node=2",
                         "heartbeat-stop:node=1,code=5",
                         "frozen",
                         "frozen:node=1,delay=5",
                         "emcy:node=1,x"};
    for (const char *spec : bad) {
        bool threw = false;
        try {
            parse_winchsim_fault(spec, buses);
        } catch (const InputError &e) {
            threw = std::string(e.what()).find(spec) != std::string::npos;
        }
        CHECK_MSG(threw, std::string("refused, naming the spec: ") + spec);
    }
    WinchSimConfig c = two_drives();
    c.drives[1].node = 1; // duplicate on bus 0
    bool threw = false;
    try {
        WinchSim s(c);
    } catch (const InputError &) {
        threw = true;
    }
    CHECK_MSG(threw, "duplicate node on a bus refused");
    c = two_drives();
    c.faults.push_back(parse_winchsim_fault("emcy:node=9", c.buses));
    threw = false;
    try {
        WinchSim s(c);
    } catch (const InputError &e) {
        threw = std::string(e.what()).find("node 9") != std::string::npos;
    }
    CHECK_MSG(threw, "fault on a node nobody simulates refused");
}

void test_reset_node()
{
    WinchSim s(two_drives());
    double t = 0.0;
    s.poll(t);
    enable(s, t, 0);
    CHECK_MSG(s.drive_state(2) == ENDLESS_CIA402_OPERATION_ENABLED, "enabled");
    s.receive(1, nmt(ENDLESS_CANOPEN_NMT_RESET, 1), t);
    Seen o = take(s);
    CHECK_MSG(o.count(ENDLESS_CANOPEN_KIND_HEARTBEAT, 1, 1) == 1, "boot-up after reset node");
    CHECK_MSG(s.drive_state(2) == ENDLESS_CIA402_SWITCH_ON_DISABLED &&
                  s.drive_nmt(2) == ENDLESS_CANOPEN_HB_PREOP,
              "reset node: pre-operational, switch on disabled");
    CHECK_MSG(s.drive_state(0) == ENDLESS_CIA402_OPERATION_ENABLED, "other bus untouched");
}

// ---- the plant (cable_plant.hpp) ------------------------------------------------------------

// Eight cables from the corners of a 4 x 3 x 3 m frame to a 0.2 m platform, six of them over
// pulleys with tilted axes (the two without keep the straight-cable branch tested).
std::vector<PlantCable> plant_cables()
{
    std::vector<PlantCable> c;
    int k = 0;
    for (double z : {0.0, 3.0}) {
        for (double sx : {-1.0, 1.0}) {
            for (double sy : {-1.0, 1.0}) {
                PlantCable p;
                p.base = Eigen::Vector3d(2.0 * sx, 1.5 * sy, z);
                p.platform = Eigen::Vector3d(0.1 * sx, 0.1 * sy, z > 0 ? 0.1 : -0.1);
                p.pulley = k % 4 != 3;
                p.pulley_axis =
                    Eigen::Vector3d(0.3 * sx, -0.2 * sy, z > 0 ? 1.0 : -1.0).normalized();
                p.pulley_radius_m = 0.02 + 0.005 * k;
                p.ea_n = 20000.0 + 1000.0 * k;
                c.push_back(p);
                ++k;
            }
        }
    }
    return c;
}

// The same robot in the C core's model, whose pulley code is not the plant's.
struct CoreIk {
    endless_model_f64_t model{};
    endless_data_f64_t data{};
    explicit CoreIk(const std::vector<PlantCable> &cables)
    {
        model.m = static_cast<uint8_t>(cables.size());
        for (size_t i = 0; i < cables.size(); ++i) {
            for (int a = 0; a < 3; ++a) {
                model.base[i][a] = cables[i].base[a];
                model.platform[i][a] = cables[i].platform[a];
                model.pulley_axis[i][a] = cables[i].pulley_axis[a];
            }
            model.pulley[i] = cables[i].pulley ? 1 : 0;
            model.pulley_radius_m[i] = cables[i].pulley_radius_m;
            model.f_min[i] = 0.0;
            model.f_max[i] = 100.0;
        }
        endless_model_fault_t mf{};
        CHECK_MSG(endless_data_init_f64(&model, &data, &mf) == ENDLESS_OK, "core model valid");
    }
    bool at(const PlantPose &x)
    {
        endless_pose_f64_t p{};
        const Eigen::Matrix3d R = x.q.toRotationMatrix();
        for (int a = 0; a < 3; ++a) {
            p.r[a] = x.r[a];
            for (int b = 0; b < 3; ++b) {
                p.R[3 * a + b] = R(a, b);
            }
        }
        return endless_ik_f64(&model, &p, &data) == ENDLESS_OK;
    }
};

PlantPose pose_at(double x, double y, double z, double roll, double pitch, double yaw)
{
    PlantPose p;
    p.r = Eigen::Vector3d(x, y, z);
    p.q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
    return p;
}

void test_plant_path()
{
    const std::vector<PlantCable> cables = plant_cables();
    CoreIk core(cables);
    double dl_max = 0.0, du_max = 0.0, fd_max = 0.0, wrap_max = 0.0;
    for (int j = 0; j < 40; ++j) {
        const PlantPose x = pose_at(-0.8 + 0.04 * j, 0.5 - 0.025 * j, 0.6 + 0.05 * j,
                                    0.2 - 0.01 * j, -0.15 + 0.008 * j, -2.0 + 0.1 * j);
        CHECK_MSG(core.at(x), "core IK at pose " + std::to_string(j));
        const Eigen::Matrix3d R = x.q.toRotationMatrix();
        for (size_t i = 0; i < cables.size(); ++i) {
            const Eigen::Vector3d p = x.r + R * cables[i].platform;
            CablePath path;
            CHECK(plant_cable_path(cables[i], p, &path));
            dl_max = std::max(dl_max, std::fabs(path.length_m - core.data.length[i]));
            wrap_max = std::max(wrap_max, path.wrap_rad);
            for (int a = 0; a < 3; ++a) {
                du_max = std::max(du_max, std::fabs(path.unit[a] - core.data.u[i][a]));
                // the unit vector is minus the gradient of the length at the platform anchor
                const double h = 1e-6;
                CablePath plus, minus;
                CHECK(plant_cable_path(cables[i], p + h * Eigen::Vector3d::Unit(a), &plus) &&
                      plant_cable_path(cables[i], p - h * Eigen::Vector3d::Unit(a), &minus));
                const double grad = (plus.length_m - minus.length_m) / (2 * h);
                fd_max = std::max(fd_max, std::fabs(grad + path.unit[a]));
            }
        }
    }
    std::printf("    plant path vs the core: |dl| <= %.2e m, |du| <= %.2e, finite differences "
                "<= %.2e, wraps up to %.2f rad\n",
                dl_max, du_max, fd_max, wrap_max);
    CHECK_MSG(dl_max < 1e-9, "lengths agree with the core's pulley model");
    CHECK_MSG(du_max < 1e-9, "unit vectors agree with the core's");
    CHECK_MSG(fd_max < 1e-6, "unit = -d length / d p");
    CHECK_MSG(wrap_max > 0.5, "the poses wrap the pulleys");
    PlantCable c = cables[0];
    CablePath path;
    CHECK_MSG(
        !plant_cable_path(c, c.base + c.pulley_radius_m * c.pulley_axis.unitOrthogonal(), &path),
        "a platform anchor on the pulley has no path");
}

// Equilibrium against the core: forces f at a pose x give the wrench w = -A^T f and the
// unstretched lengths l0 = l / (1 + f / EA) from the core's lengths; the plant, started 5 cm
// and 0.1 rad away, must find x and f. Then lengths no pose was made for: the residual of
// the equilibrium recomputed from the core's lengths and structure matrix at the plant's pose.
void test_plant_equilibrium()
{
    const std::vector<PlantCable> cables = plant_cables();
    CoreIk core(cables);
    const PlantPose want = pose_at(0.3, -0.2, 1.4, 0.05, -0.04, 0.7);
    CHECK(core.at(want));
    const size_t m = cables.size();
    std::vector<double> f(m), l0(m);
    Eigen::Matrix<double, 6, 1> w = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < m; ++i) {
        f[i] = 2.0 + 0.7 * static_cast<double>(i);
        l0[i] = core.data.length[i] / (1.0 + f[i] / cables[i].ea_n);
        for (int k = 0; k < 6; ++k) {
            w[k] -= core.data.at[k][i] * f[i];
        }
    }
    CablePlant plant(cables, w, pose_at(0.35, -0.17, 1.37, 0.0, 0.05, 0.6));
    const PlantSolve st = plant.solve(l0);
    CHECK_MSG(st.converged, "converged in " + std::to_string(st.iterations) + " steps");
    const Eigen::Matrix3d dR =
        plant.pose().q.toRotationMatrix() * want.q.toRotationMatrix().transpose();
    const double dx = (plant.pose().r - want.r).norm();
    const double dang = Eigen::AngleAxisd(dR).angle();
    double df = 0.0;
    for (size_t i = 0; i < m; ++i) {
        df = std::max(df, std::fabs(plant.tension_n()[i] - f[i]));
    }
    std::printf("    equilibrium from 5 cm / 0.1 rad away: %d steps, |dx| %.2e m, %.2e rad, "
                "|df| %.2e N\n",
                st.iterations, dx, dang, df);
    CHECK_MSG(dx < 1e-8 && dang < 1e-8, "the pose the forces were made for");
    CHECK_MSG(df < 1e-5, "the forces the lengths were made for");

    // shorten cable 1 by 1 mm, lengthen cable 6 by 2 mm: a pose no one computed
    l0[0] -= 1e-3;
    l0[5] += 2e-3;
    const PlantSolve st2 = plant.solve(l0);
    CHECK_MSG(st2.converged, "converged after the length change");
    CHECK(core.at(plant.pose()));
    Eigen::Matrix<double, 6, 1> res = w;
    for (size_t i = 0; i < m; ++i) {
        const double fi = cables[i].ea_n * std::max(0.0, core.data.length[i] - l0[i]) / l0[i];
        CHECK_MSG(std::fabs(fi - plant.tension_n()[i]) < 1e-5, "tension " + std::to_string(i + 1));
        for (int k = 0; k < 6; ++k) {
            res[k] += core.data.at[k][i] * fi;
        }
    }
    const double moved = (plant.pose().r - want.r).norm();
    std::printf("    after a 1 mm / 2 mm change: moved %.2f mm, core residual %.2e N, %.2e N m\n",
                1e3 * moved, res.head<3>().norm(), res.tail<3>().norm());
    CHECK_MSG(moved > 1e-4, "the platform moved");
    CHECK_MSG(res.head<3>().norm() < 1e-5 && res.tail<3>().norm() < 1e-6,
              "in equilibrium by the core's structure matrix");
    // stiffness by finite differences: a length change moves the platform by about
    // K^-1 A^T diag(k) dl; here only its sign: a shorter cable 1 pulls harder
    CHECK_MSG(plant.tension_n()[0] > f[0], "cable 1 shortened: more tension");

    std::vector<double> bad = l0;
    bad[2] = std::nan("");
    const PlantPose before = plant.pose();
    const PlantSolve st3 = plant.solve(bad);
    CHECK_MSG(!st3.converged && st3.iterations == 0 && plant.pose().r == before.r,
              "a NaN length leaves the pose");
    bool threw = false;
    try {
        std::vector<PlantCable> rigid = cables;
        rigid[4].ea_n = 0.0;
        CablePlant p(rigid, w, want);
    } catch (const InputError &e) {
        threw = std::string(e.what()).find("cable 5") != std::string::npos;
    }
    CHECK_MSG(threw, "a rigid cable is refused, naming it");
}

// The plant behind the drives: a drive enabled at the unstretched length for a force reports
// the tension as torque actual, -f permille_per_n, and the platform holds the pose.
void test_plant_drives()
{
    const std::vector<PlantCable> cables = plant_cables();
    CoreIk core(cables);
    const PlantPose want = pose_at(0.0, 0.0, 1.5, 0.0, 0.0, 0.3);
    CHECK(core.at(want));
    const size_t m = cables.size();
    WinchSimConfig c;
    c.buses = {"vcan0", "vcan1"};
    SimPlantConfig pc;
    pc.cables = cables;
    pc.start = pose_at(0.01, 0.0, 1.49, 0.0, 0.0, 0.28);
    std::vector<int32_t> target(m);
    std::vector<double> f(m);
    for (size_t i = 0; i < m; ++i) {
        SimDriveConfig d;
        d.bus = static_cast<int>(i % 2);
        d.node = static_cast<uint8_t>(1 + i / 2);
        d.counts_per_m = 130379.7;
        c.drives.push_back(d);
        f[i] = 3.0 + 0.5 * static_cast<double>(i);
        for (int k = 0; k < 6; ++k) {
            pc.wrench[k] -= core.data.at[k][i] * f[i];
        }
        pc.counts_per_m.push_back(d.counts_per_m);
        pc.home_cnt.push_back(1000.0 * static_cast<double>(i));
        pc.permille_per_n.push_back(2.5);
        target[i] = static_cast<int32_t>(std::lround(
            pc.home_cnt[i] + core.data.length[i] / (1.0 + f[i] / cables[i].ea_n) * d.counts_per_m));
    }
    c.plant = pc;
    WinchSim s(c);
    std::vector<SimPlantRow> rows;
    s.set_plant_sink([&rows](const SimPlantRow &r) { rows.push_back(r); });
    for (size_t i = 0; i < m; ++i) {
        s.set_initial_position(i, target[i]);
    }
    double t = 0.0;
    s.poll(t);
    for (int bus = 0; bus < 2; ++bus) {
        s.receive(bus, nmt(ENDLESS_CANOPEN_NMT_START, 0), t);
    }
    for (size_t i = 0; i < m; ++i) {
        const int bus = static_cast<int>(i % 2);
        const uint8_t node = static_cast<uint8_t>(1 + i / 2);
        s.receive(
            bus, sdo(node, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8),
            t);
        map_pdos(s, bus, node, t);
    }
    Seen last = take(s);
    for (uint16_t cw : {ENDLESS_CIA402_CW_SHUTDOWN, ENDLESS_CIA402_CW_SWITCH_ON,
                        ENDLESS_CIA402_CW_ENABLE_OPERATION, ENDLESS_CIA402_CW_ENABLE_OPERATION,
                        ENDLESS_CIA402_CW_ENABLE_OPERATION}) {
        for (int k = 0; k < 20; ++k) {
            t += 0.002;
            for (size_t i = 0; i < m; ++i) {
                s.receive(static_cast<int>(i % 2),
                          rpdo(static_cast<uint8_t>(1 + i / 2), cw, target[i],
                               static_cast<int16_t>(-std::lround(f[i] * 2.5))),
                          t);
            }
            for (int bus = 0; bus < 2; ++bus) {
                s.receive(bus, sync_frame(), t);
            }
            last = take(s);
        }
    }
    CHECK_MSG(!rows.empty() && rows.back().solve.converged, "the plant solved every cycle");
    CHECK_MSG(s.stats().plant_unconverged == 0, "no unconverged equilibrium");
    const double dx = (s.plant()->pose().r - want.r).norm();
    // one count of l0 is 7.7 um of cable, EA / l0 * 7.7 um ~ 0.1 N: the pose within tens of um
    CHECK_MSG(dx < 1e-4,
              "the platform at the pose the counts were made for: " + std::to_string(dx));
    for (size_t i = 0; i < m; ++i) {
        CHECK_MSG(std::fabs(s.plant()->tension_n()[i] - f[i]) < 0.5,
                  "cable " + std::to_string(i + 1) + " tension " +
                      std::to_string(s.plant()->tension_n()[i]) + " N, planned " +
                      std::to_string(f[i]));
        endless_canopen_tpdo1_t v{};
        CHECK_MSG(last.tpdo(static_cast<int>(i % 2), static_cast<uint8_t>(1 + i / 2), v) &&
                      std::abs(v.torque_actual_permille + std::lround(f[i] * 2.5)) <= 1,
                  "drive " + std::to_string(i + 1) + " reports the tension as torque actual: " +
                      std::to_string(v.torque_actual_permille));
    }
    // without a feed-forward the drive still reports what its cable pulls (without a plant
    // it would echo the zero offset): drive 1, offset 0, for 0.4 s
    for (int k = 0; k < 200; ++k) {
        t += 0.002;
        for (size_t i = 0; i < m; ++i) {
            const int16_t ff = i == 0 ? 0 : static_cast<int16_t>(-std::lround(f[i] * 2.5));
            s.receive(static_cast<int>(i % 2),
                      rpdo(static_cast<uint8_t>(1 + i / 2), ENDLESS_CIA402_CW_ENABLE_OPERATION,
                           target[i], ff),
                      t);
        }
        for (int bus = 0; bus < 2; ++bus) {
            s.receive(bus, sync_frame(), t);
        }
        last = take(s);
    }
    endless_canopen_tpdo1_t v{};
    const double f1 = s.plant()->tension_n()[0];
    CHECK_MSG(last.tpdo(0, 1, v) && f1 > 1.0 &&
                  std::abs(v.torque_actual_permille + std::lround(f1 * 2.5)) <= 1,
              "no feed-forward: torque actual " + std::to_string(v.torque_actual_permille) +
                  " for a tension of " + std::to_string(f1) + " N");
}

} // namespace

int main()
{
    endless::test::run("boot and heartbeat", test_boot_and_heartbeat);
    endless::test::run("SDO server", test_sdo_server);
    endless::test::run("enable and follow", test_enable_and_follow);
    endless::test::run("EMCY and fault reset", test_emcy_and_fault_reset);
    endless::test::run("heartbeat stop, silent", test_heartbeat_stop_and_silent);
    endless::test::run("frozen", test_frozen);
    endless::test::run("late TPDO, garbage, error frames", test_late_tpdo_garbage_error_frames);
    endless::test::run("fault specs", test_fault_specs);
    endless::test::run("reset node", test_reset_node);
    endless::test::run("plant: cable path", test_plant_path);
    endless::test::run("plant: equilibrium", test_plant_equilibrium);
    endless::test::run("plant: drives loaded by their cables", test_plant_drives);
    return endless::test::finish();
}
