// hil_canlog_check: decode a candump-style frame log (hil_canlog, candump -L) and check that
// it is valid CiA 402 traffic of the endless master.
//
//   hil_canlog_check [OPTIONS] LOG
//
// Always checked:
//   - every line parses; every frame of the master (NMT, SYNC, RPDO1, SDO request) decodes
//     with the firmware's codec (endless/protocol/canopen.h); SYNC has no data
//   - SYNC once per cycle per bus: after the first RPDO of a bus, no SYNC comes without an
//     RPDO since the previous one, no node gets two RPDOs in one cycle (so every RPDO went
//     out before its cycle's SYNC), and the SYNC counts of the buses differ by at most one
//   - controlwords are CiA 402 commands (0x00, 0x02, 0x06, 0x07, 0x0F, 0x80) and each node
//     goes 0x06 -> 0x07 -> 0x0F: 0x0F only after 0x07, 0x07 only after 0x06 (or 0x0F)
//   - torque offsets in [-1000, 1000] per mille; target positions >= 0
// Options:
//   --max-cnt C         every target position <= C counts
//   --max-step-cnt S    consecutive targets of a node differ by at most S counts (but for a
//                       target sent with shutdown 0x06 or disable voltage 0x00: the power
//                       stage goes off, nothing follows it)
//   --nodes-per-bus N   every cycle carries exactly N RPDOs (one per node)
//   --buses N           exactly N buses carry SYNC
//   --require-enabled   every node that got an RPDO was commanded 0x0F
//   --require-quick-stop  every node commanded 0x0F was later commanded 0x02
//   --no-motion         no node's target ever changes and no 0x0F is sent
//   --min-cycles N      at least N SYNCs on every bus
//   --final-cw CW       the last controlword of every node is CW (e.g. 0x06 after a
//                       controlled stop)
//   --no-quick-stop     no node is ever commanded 0x02
//   --brakes MS         every node's brake is commanded by the master (controlword bit 14
//                       or 0x60FE:1 bit 0; bit 14 is set aside for the other checks anyway):
//                       the first release of any brake comes after every node reported
//                       OPERATION ENABLED; at the end, every brake is applied (and stays so)
//                       while every node's position actual stood still (its last 3 TPDOs
//                       at most 1 count apart in turn), no target moves from the first of
//                       those applies,
//                       and the first switch-off (0x06 or 0x00) of any node comes at least
//                       MS ms after the last apply
//   --strict            drive frames (TPDO1, EMCY, heartbeat, SDO response) must decode too
//   --image IMG         the robot image of the run: every cycle in which each drive of the
//                       cycle (at least 7 of them: more cables than the pose has degrees of
//                       freedom) is commanded enable operation must be the IK of one pose:
//                       the pose fitted to the cycle's target lengths (least squares, the C
//                       core's IK, endless_ik_f64) leaves no cable more than --ik-tol-m off;
//                       and from one such cycle to the next every target steps within the
//                       winch's speed limit (+1 count) and its step changes within the
//                       acceleration limit (+2 counts), at the image's rate. A cycle is the
//                       RPDOs up to the next one of a node already seen; (bus name, node)
//                       pairs map to the image's cables by the image's bus names
//   --lost-bus NAME     a bus that went away during the run: left out of the SYNC-count
//                       comparison, of --final-cw and of --require-quick-stop (nothing can
//                       reach its drives after it went; the IK check takes the cycles in
//                       which the other drives are at least 7)
//   --ik-tol-m T        the IK tolerance of --image (default 1e-4 m, 0.1 mm)
//   --standstill N      with --image: in the last N enabled cycles no target moves by more
//                       than 1 count from the previous one (the platform stands still before
//                       the drives are switched off; the firmware's own standstill test,
//                       on the measured positions, allows the same count)
//   --verbose           the controlword sequence of every node
// Prints one summary line ("canlog-check: LOG: ok ..." or "... FAILED, N problems") after
// at most 20 problem lines "LOG:LINE: what". Exit 0 valid, 1 invalid, 2 usage or
// unreadable file.
#include <algorithm>
#include <cmath>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "endless/fw/winch.h"
#include "endless/image.h"
#include "endless/kinematics.h"
#include "endless/linalg.h"
#include "endless/protocol/canopen.h"

namespace
{

struct Options {
    long long max_cnt = -1;
    long long max_step_cnt = -1;
    int nodes_per_bus = 0;
    int buses = 0;
    bool require_enabled = false;
    bool require_quick_stop = false;
    bool no_motion = false;
    long long min_cycles = 0;
    int final_cw = -1;
    bool no_quick_stop = false;
    bool strict = false;
    bool verbose = false;
    long long brakes_ms = -1;
    std::string image; // --image: the IK check of every enabled cycle
    double ik_tol_m = 1e-4;
    int standstill = 0;
    std::string lost_bus;
};

// The geometry of --image: the model, each cable's winch conversion and limits, and which
// (bus name, node) is which cable.
struct Geometry {
    bool loaded = false;
    endless_model_f64_t model{};
    int m = 0;
    double dt_s = 0.0;
    endless_fw_winch_t winch[ENDLESS_MAX_CABLES]{};
    double vmax_cnt[ENDLESS_MAX_CABLES]{}; // counts per cycle
    double amax_cnt[ENDLESS_MAX_CABLES]{}; // counts per cycle per cycle
    std::map<std::pair<std::string, int>, int> cable;
    double start[3]{}; // the first fit's warm start: the frame box's centre
};

// The RPDOs of one cycle, per cable: the k-th RPDO of every node belongs to cycle k (each
// node gets one per cycle from the same first cycle on: checked by --nodes-per-bus), which
// does not depend on the order in which the logger read the buses.
struct IkCycle {
    int32_t target[ENDLESS_MAX_CABLES]{};
    bool have[ENDLESS_MAX_CABLES]{};
    bool all_enabled = true;
    long long line = 0; // the log line of the cycle's first RPDO
};

// a brake command of the master: apply or release, where and when
struct BrakeEvent {
    bool apply = false;
    double t = 0.0;
    std::string where;
    bool still = false; // the node's last 3 position actuals: at most 1 count per step
};

// the firmware's standstill: each TPDO's position at most one count from the one before
bool standing(const std::vector<int32_t> &pos)
{
    if (pos.size() < 3) {
        return false;
    }
    for (size_t k = 1; k < pos.size(); ++k) {
        const long long d = static_cast<long long>(pos[k]) - pos[k - 1];
        if (d > 1 || d < -1) {
            return false;
        }
    }
    return true;
}

struct NodeState {
    std::vector<uint16_t> cws; // distinct consecutive controlwords
    bool have_target = false;
    int32_t first_target = 0, last_target = 0;
    bool enabled = false, quick_stop_after_enable = false;
    long long rpdos = 0;
    // brakes (--brakes)
    bool cw_brake = false, out_brake = false; // commanded by bit 14 / by 0x60FE:1
    bool brake_bit = false;                   // bit 14 in the last RPDO
    std::vector<BrakeEvent> brake;
    bool seen_enabled = false;     // a TPDO reported OPERATION ENABLED
    double enabled_t = 0.0;        // the first one
    std::vector<int32_t> last_pos; // the last 3 position actuals
    bool off = false;              // switched off after being enabled
    double off_t = 0.0;
    std::string off_where;
    std::vector<double> moves; // times of the RPDOs whose target differs from the last one
};

struct BusState {
    long long syncs = 0;
    bool cyclic = false;        // an RPDO has been seen
    std::set<uint8_t> in_cycle; // nodes with an RPDO since the last SYNC
    long long cycle_rpdos = 0;
    std::map<uint8_t, NodeState> nodes;
};

struct Result {
    std::vector<std::string> problems;
    long long problem_count = 0;
    long long frames = 0, rpdo = 0, tpdo = 0, emcy = 0, heartbeat = 0, sdo = 0, nmt = 0, errors = 0,
              malformed_drive = 0, unknown = 0;
    std::map<std::string, BusState> buses;
    std::vector<IkCycle> ik_cycles;                            // with --image
    std::map<std::pair<std::string, int>, long long> ik_index; // RPDOs per (bus, node) so far
    long long ik_checked = 0, ik_still_end = 0;
    double ik_err_max_m = 0.0;
};

void problem(Result &r, const std::string &where, const std::string &what)
{
    ++r.problem_count;
    if (r.problems.size() < 20) {
        r.problems.push_back(where + ": " + what);
    }
}

int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

// "(T) IFACE ID#DATA" -> frame; false with a reason
bool parse_line(const std::string &line, std::string &iface, endless_can_frame_t &f,
                std::string &why)
{
    std::istringstream in(line);
    std::string ts, body;
    if (!(in >> ts >> iface >> body) || ts.size() < 3 || ts.front() != '(' || ts.back() != ')') {
        why = "expected '(TIME) IFACE ID#DATA'";
        return false;
    }
    std::memset(&f, 0, sizeof f);
    const size_t hash = body.find('#');
    if (hash == std::string::npos || hash == 0 || hash > 8) {
        why = "no ID#DATA in '" + body + "'";
        return false;
    }
    uint32_t id = 0;
    for (size_t i = 0; i < hash; ++i) {
        const int v = hexval(body[i]);
        if (v < 0) {
            why = "bad identifier '" + body.substr(0, hash) + "'";
            return false;
        }
        id = id * 16u + static_cast<uint32_t>(v);
    }
    size_t p = hash + 1;
    if (hash == 8 && (id & 0x20000000u)) { // error frame
        f.flags |= ENDLESS_CAN_FLAG_ERR;
        id &= 0x1FFFFFFFu;
    } else if (hash != 3) {
        why = "extended identifier '" + body.substr(0, hash) + "' (endless uses 11-bit ids)";
        return false;
    }
    f.id = id;
    if (p < body.size() && body[p] == 'R') {
        f.flags |= ENDLESS_CAN_FLAG_RTR;
        return true;
    }
    size_t max = 8;
    if (p < body.size() && body[p] == '#') { // CAN FD: ##F
        if (p + 1 >= body.size() || hexval(body[p + 1]) < 0) {
            why = "CAN FD frame without its flags digit";
            return false;
        }
        f.flags |= ENDLESS_CAN_FLAG_FD;
        if (hexval(body[p + 1]) & 1) {
            f.flags |= ENDLESS_CAN_FLAG_BRS;
        }
        p += 2;
        max = ENDLESS_CAN_MAX_DLEN;
    }
    const size_t nhex = body.size() - p;
    if (nhex % 2 != 0 || nhex / 2 > max) {
        why = "data of " + std::to_string(nhex) + " hex digits";
        return false;
    }
    for (size_t i = 0; i < nhex / 2; ++i) {
        const int hi = hexval(body[p + 2 * i]), lo = hexval(body[p + 2 * i + 1]);
        if (hi < 0 || lo < 0) {
            why = "bad data byte";
            return false;
        }
        f.data[i] = static_cast<uint8_t>(hi * 16 + lo);
    }
    f.len = static_cast<uint8_t>(nhex / 2);
    return true;
}

bool known_cw(uint16_t cw)
{
    return cw == ENDLESS_CIA402_CW_DISABLE_VOLTAGE || cw == ENDLESS_CIA402_CW_QUICK_STOP ||
           cw == ENDLESS_CIA402_CW_SHUTDOWN || cw == ENDLESS_CIA402_CW_SWITCH_ON ||
           cw == ENDLESS_CIA402_CW_ENABLE_OPERATION || cw == ENDLESS_CIA402_CW_FAULT_RESET;
}

std::string hex(unsigned v, int w)
{
    char b[16];
    std::snprintf(b, sizeof b, "0x%0*X", w, v);
    return b;
}

void on_sync(Result &r, BusState &b, const Options &o, const std::string &where)
{
    ++b.syncs;
    if (b.cyclic) {
        if (b.cycle_rpdos == 0) {
            problem(r, where,
                    "SYNC without an RPDO since the previous SYNC (two SYNCs in one cycle)");
        }
        if (o.nodes_per_bus > 0 && b.cycle_rpdos != o.nodes_per_bus) {
            problem(r, where,
                    "cycle with " + std::to_string(b.cycle_rpdos) + " RPDOs, expected " +
                        std::to_string(o.nodes_per_bus));
        }
    }
    b.in_cycle.clear();
    b.cycle_rpdos = 0;
}

void on_rpdo(Result &r, BusState &b, const Options &o, const endless_can_frame_t &f, double t,
             const std::string &where)
{
    uint8_t node = 0;
    endless_canopen_rpdo1_t v{};
    if (endless_canopen_decode_rpdo1(&f, &node, &v) != ENDLESS_OK) {
        problem(r, where,
                "RPDO1 " + hex(f.id, 3) + " does not decode (length " + std::to_string(f.len) +
                    ")");
        return;
    }
    ++r.rpdo;
    b.cyclic = true;
    ++b.cycle_rpdos;
    if (!b.in_cycle.insert(node).second) {
        problem(r, where,
                "node " + std::to_string(node) +
                    " got two RPDOs in one cycle (an RPDO after its SYNC)");
    }
    NodeState &n = b.nodes[node];
    ++n.rpdos;
    const bool brake_bit = (v.controlword & ENDLESS_CIA402_CW_BRAKE) != 0u;
    if (brake_bit != n.brake_bit || (brake_bit && n.rpdos == 1)) {
        n.cw_brake = true;
        n.brake.push_back({brake_bit, t, where, standing(n.last_pos)});
    }
    n.brake_bit = brake_bit;
    const uint16_t cw = static_cast<uint16_t>(v.controlword & ~ENDLESS_CIA402_CW_BRAKE);
    if (n.enabled && !n.off &&
        (cw == ENDLESS_CIA402_CW_SHUTDOWN || cw == ENDLESS_CIA402_CW_DISABLE_VOLTAGE)) {
        n.off = true;
        n.off_t = t;
        n.off_where = where;
    }
    if (cw == ENDLESS_CIA402_CW_ENABLE_OPERATION) {
        n.off = false;
    }
    if (!known_cw(cw)) {
        problem(r, where,
                "node " + std::to_string(node) + ": controlword " + hex(cw, 4) +
                    " is not a CiA 402 command endless sends");
    } else if (n.cws.empty() || n.cws.back() != cw) {
        const uint16_t prev = n.cws.empty() ? 0xFFFFu : n.cws.back();
        if (cw == ENDLESS_CIA402_CW_ENABLE_OPERATION) {
            // the enable sequence, or transition 16 out of QUICK STOP ACTIVE (the drive
            // stays there with 0x605A = 6: docs/can-protocol.md), which re-enables directly
            const bool ok = (prev == ENDLESS_CIA402_CW_SWITCH_ON && n.cws.size() >= 2 &&
                             n.cws[n.cws.size() - 2] == ENDLESS_CIA402_CW_SHUTDOWN) ||
                            prev == ENDLESS_CIA402_CW_QUICK_STOP;
            if (!ok) {
                problem(r, where,
                        "node " + std::to_string(node) +
                            ": enable operation 0x000F not preceded by 0x0006 -> 0x0007 or by "
                            "quick stop 0x0002");
            }
            n.enabled = true;
        } else if (cw == ENDLESS_CIA402_CW_SWITCH_ON && prev != ENDLESS_CIA402_CW_SHUTDOWN &&
                   prev != ENDLESS_CIA402_CW_ENABLE_OPERATION) {
            problem(r, where,
                    "node " + std::to_string(node) +
                        ": switch on 0x0007 not after shutdown 0x0006");
        } else if (cw == ENDLESS_CIA402_CW_QUICK_STOP && n.enabled) {
            n.quick_stop_after_enable = true;
        }
        n.cws.push_back(cw);
    }
    if (v.torque_offset_permille < -ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX ||
        v.torque_offset_permille > ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX) {
        problem(r, where,
                "node " + std::to_string(node) + ": torque offset " +
                    std::to_string(v.torque_offset_permille) + " per mille out of [-1000, 1000]");
    }
    const int32_t tgt = v.target_pos_cnt;
    if (tgt < 0 || (o.max_cnt >= 0 && tgt > o.max_cnt)) {
        problem(r, where,
                "node " + std::to_string(node) + ": target position " + std::to_string(tgt) +
                    " counts out of [0, " +
                    (o.max_cnt >= 0 ? std::to_string(o.max_cnt) : std::string("int32")) + "]");
    }
    // a target sent with shutdown 0x06 or disable voltage 0x00 switches the power stage off:
    // no drive follows it (the firmware's switch-off sends the measured position, which a
    // winch that stopped following has left behind); the step rule is about what is followed
    const bool power_off = (cw & ~ENDLESS_CIA402_CW_BRAKE) == ENDLESS_CIA402_CW_SHUTDOWN ||
                           (cw & ~ENDLESS_CIA402_CW_BRAKE) == ENDLESS_CIA402_CW_DISABLE_VOLTAGE;
    if (n.have_target) {
        const long long step = static_cast<long long>(tgt) - n.last_target;
        if (o.max_step_cnt >= 0 && !power_off &&
            (step > o.max_step_cnt || -step > o.max_step_cnt)) {
            problem(r, where,
                    "node " + std::to_string(node) + ": target jumps by " + std::to_string(step) +
                        " counts in one cycle (limit " + std::to_string(o.max_step_cnt) + ")");
        }
        if (o.no_motion && tgt != n.first_target) {
            problem(r, where,
                    "node " + std::to_string(node) + ": target moves (" +
                        std::to_string(n.first_target) + " -> " + std::to_string(tgt) +
                        ") where no motion was expected");
        }
    } else {
        n.have_target = true;
        n.first_target = tgt;
    }
    if (n.rpdos > 1 && tgt != n.last_target) {
        n.moves.push_back(t);
    }
    n.last_target = tgt;
    if (o.no_motion && cw == ENDLESS_CIA402_CW_ENABLE_OPERATION) {
        problem(r, where,
                "node " + std::to_string(node) +
                    ": enable operation sent where no motion was expected");
    }
}

// --brakes: the order of brakes, enable and switch-off over every node that got RPDOs
void check_brakes(Result &r, const Options &o, const std::string &end)
{
    double last_enabled = -1.0, first_release = -1.0, first_final = -1.0, last_final = -1.0;
    double first_off = -1.0;
    std::string release_where, last_final_who, first_off_where;
    for (auto &[iface, b] : r.buses) {
        for (auto &[node, n] : b.nodes) {
            if (n.rpdos == 0) {
                continue;
            }
            const std::string who = iface + " node " + std::to_string(node);
            if (n.brake.empty()) {
                problem(r, end, who + ": no brake command (controlword bit 14 or 0x60FE:1)");
                continue;
            }
            if (!n.seen_enabled) {
                problem(r, end, who + ": no TPDO reported OPERATION ENABLED");
            } else {
                last_enabled = std::max(last_enabled, n.enabled_t);
            }
            for (const BrakeEvent &e : n.brake) {
                if (!e.apply) {
                    if (first_release < 0.0 || e.t < first_release) {
                        first_release = e.t;
                        release_where = e.where;
                    }
                    break;
                }
            }
            const BrakeEvent &fin = n.brake.back();
            if (!fin.apply) {
                problem(r, fin.where, who + ": the brake is released at the end");
                continue;
            }
            if (!fin.still) {
                problem(r, fin.where,
                        who + ": brake applied while the winch moved (more than 1 count "
                              "between its last 3 position actuals)");
            }
            first_final = first_final < 0.0 ? fin.t : std::min(first_final, fin.t);
            if (fin.t > last_final) {
                last_final = fin.t;
                last_final_who = who;
            }
            if (!n.off) {
                problem(r, end, who + ": never switched off (0x06 or 0x00) after enable");
            } else if (first_off < 0.0 || n.off_t < first_off) {
                first_off = n.off_t;
                first_off_where = n.off_where;
            }
        }
    }
    if (first_release >= 0.0 && first_release <= last_enabled) {
        problem(r, release_where,
                "a brake is released before every drive reported OPERATION ENABLED (the last "
                "one " +
                    std::to_string(last_enabled - first_release) + " s later)");
    }
    for (auto &[iface, b] : r.buses) {
        for (auto &[node, n] : b.nodes) {
            for (double t : n.moves) {
                if (first_final >= 0.0 && t >= first_final && (!n.off || t < n.off_t)) {
                    problem(r, end,
                            iface + " node " + std::to_string(node) +
                                ": target moves while the brakes are applied");
                    break;
                }
            }
        }
    }
    if (first_off >= 0.0 && last_final >= 0.0) {
        const double waited_ms = (first_off - last_final) * 1000.0;
        if (waited_ms < static_cast<double>(o.brakes_ms)) {
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          "switched off %.1f ms after the last brake was applied (%s), expected "
                          "at least %lld ms (the engage time)",
                          waited_ms, last_final_who.c_str(), o.brakes_ms);
            problem(r, first_off_where, buf);
        }
    }
}

// --image: the model, the winch conversions and limits, (bus name, node) -> cable
bool load_geometry(const std::string &path, Geometry &g, std::string &why)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        why = path + ": cannot open";
        return false;
    }
    const std::vector<uint8_t> buf((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
    auto img = std::make_unique<endless_image_t>();
    endless_image_fault_t fault{};
    const endless_status_t st = endless_image_parse(buf.data(), buf.size(), img.get(), &fault);
    if (st != ENDLESS_OK) {
        why = path + ": not a robot image (" + endless_status_str(st) + ")";
        return false;
    }
    g.model = img->model;
    g.m = static_cast<int>(img->model.m);
    if (!(img->control.rate_hz > 0.0)) {
        why = path + ": control rate " + std::to_string(img->control.rate_hz) + " Hz";
        return false;
    }
    g.dt_s = 1.0 / img->control.rate_hz;
    for (int i = 0; i < g.m; ++i) {
        const endless_image_winch_t &w = img->winch[i];
        // the conversion only: any length bound the counts hold
        const double cpm = w.encoder_counts_per_rev * w.gear_ratio / (2.0 * M_PI * w.drum_radius_m);
        if (endless_fw_winch_init(&w, 1e9 / cpm, img->model.f_max[i], &g.winch[i]) != ENDLESS_OK ||
            endless_fw_winch_set_profile(&g.winch[i], &img->drive[i]) != ENDLESS_OK) {
            why = path + ": cable " + std::to_string(i + 1) + ": winch parameters refused";
            return false;
        }
        g.vmax_cnt[i] = w.max_speed_mps * g.winch[i].counts_per_m * g.dt_s + 1.0;
        g.amax_cnt[i] = w.max_accel_mps2 * g.winch[i].counts_per_m * g.dt_s * g.dt_s + 2.0;
        g.cable[{img->buses[w.bus].name, w.node}] = i;
    }
    for (int k = 0; k < 3; ++k) {
        g.start[k] = 0.5 * (img->frame_min_m[k] + img->frame_max_m[k]);
    }
    g.loaded = true;
    return true;
}

void ik_record(Result &r, const Geometry &g, const std::string &iface, const endless_can_frame_t &f,
               long long lineno, const std::string &where)
{
    uint8_t node = 0;
    endless_canopen_rpdo1_t v{};
    if (endless_canopen_decode_rpdo1(&f, &node, &v) != ENDLESS_OK) {
        return; // a problem already
    }
    const auto c = g.cable.find({iface, node});
    if (c == g.cable.end()) {
        problem(r, where, iface + " node " + std::to_string(node) + " is no cable of the image");
        return;
    }
    const long long k = r.ik_index[{iface, node}]++;
    if (k >= static_cast<long long>(r.ik_cycles.size())) {
        r.ik_cycles.resize(static_cast<size_t>(k) + 1);
        r.ik_cycles.back().line = lineno;
    }
    IkCycle &cy = r.ik_cycles[static_cast<size_t>(k)];
    cy.have[c->second] = true;
    cy.target[c->second] = v.target_pos_cnt;
    const uint16_t cw = static_cast<uint16_t>(v.controlword & ~ENDLESS_CIA402_CW_BRAKE);
    cy.all_enabled = cy.all_enabled && cw == ENDLESS_CIA402_CW_ENABLE_OPERATION;
}

// the pose (x, y, z, roll, pitch, yaw) whose IK is closest to len[] over the cables in have[]
// (Levenberg-Marquardt, numerical Jacobian of the core's IK), warm-started from p; returns the
// largest |IK length - len| at the result (infinity where the IK fails)
double fit_pose(const Geometry &g, endless_data_f64_t &d, const double len[], const bool have[],
                double p[6])
{
    auto residual = [&](const double q[6], double e[]) -> bool {
        endless_pose_f64_t pose;
        pose.r[0] = q[0];
        pose.r[1] = q[1];
        pose.r[2] = q[2];
        if (endless_rot_from_rpy_f64(q[3], q[4], q[5], pose.R) != ENDLESS_OK ||
            endless_ik_f64(&g.model, &pose, &d) != ENDLESS_OK) {
            return false;
        }
        for (int i = 0; i < g.m; ++i) {
            e[i] = have[i] ? d.length[i] - len[i] : 0.0;
        }
        return true;
    };
    auto cost = [&](const double e[]) {
        double c = 0.0;
        for (int i = 0; i < g.m; ++i) {
            c += e[i] * e[i];
        }
        return c;
    };
    double e[ENDLESS_MAX_CABLES], e2[ENDLESS_MAX_CABLES];
    if (!residual(p, e)) {
        return INFINITY;
    }
    double lambda = 1e-3;
    for (int it = 0; it < 50; ++it) {
        double J[ENDLESS_MAX_CABLES][6];
        for (int j = 0; j < 6; ++j) {
            double q[6];
            std::copy(p, p + 6, q);
            const double h = 1e-7;
            q[j] += h;
            if (!residual(q, e2)) {
                return INFINITY;
            }
            for (int i = 0; i < g.m; ++i) {
                J[i][j] = (e2[i] - e[i]) / h;
            }
        }
        Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
        for (int i = 0; i < g.m; ++i) {
            for (int j = 0; j < 6; ++j) {
                b(j) -= J[i][j] * e[i];
                for (int k = 0; k < 6; ++k) {
                    A(j, k) += J[i][j] * J[i][k];
                }
            }
        }
        bool better = false;
        for (int tries = 0; tries < 10 && !better; ++tries) {
            Eigen::Matrix<double, 6, 6> Ad = A;
            for (int j = 0; j < 6; ++j) {
                Ad(j, j) *= 1.0 + lambda;
            }
            const Eigen::Matrix<double, 6, 1> dx = Ad.ldlt().solve(b);
            double q[6];
            for (int j = 0; j < 6; ++j) {
                q[j] = p[j] + dx(j);
            }
            if (residual(q, e2) && cost(e2) < cost(e)) {
                std::copy(q, q + 6, p);
                std::copy(e2, e2 + g.m, e);
                lambda = std::max(lambda / 10.0, 1e-9);
                better = true;
            } else {
                lambda *= 10.0;
            }
        }
        if (!better || cost(e) < 1e-20) {
            break;
        }
    }
    double worst = 0.0;
    for (int i = 0; i < g.m; ++i) {
        worst = std::max(worst, std::fabs(e[i]));
    }
    return worst;
}

// after the log: every enabled cycle the IK of one pose, steps within the winches' limits,
// the last --standstill enabled cycles without motion
void ik_check(Result &r, const Geometry &g, const Options &o, const std::string &name)
{
    endless_data_f64_t *d = new endless_data_f64_t;
    std::unique_ptr<endless_data_f64_t> own(d);
    if (endless_data_init_f64(&g.model, d, nullptr) != ENDLESS_OK) {
        problem(r, name + ":end", "the image's model does not initialise");
        return;
    }
    double p[6] = {g.start[0], g.start[1], g.start[2], 0.0, 0.0, 0.0};
    const IkCycle *prev = nullptr;
    double prev_step[ENDLESS_MAX_CABLES]{};
    bool step_valid = false;
    long long still = 0;
    for (const IkCycle &cy : r.ik_cycles) {
        int n = 0;
        for (int i = 0; i < g.m; ++i) {
            n += cy.have[i];
        }
        const std::string where = name + ":" + std::to_string(cy.line);
        if (!cy.all_enabled || n < 7) {
            prev = nullptr;
            step_valid = false;
            continue;
        }
        double len[ENDLESS_MAX_CABLES]{};
        for (int i = 0; i < g.m; ++i) {
            if (cy.have[i]) {
                (void)endless_fw_winch_length(&g.winch[i], cy.target[i], &len[i]);
            }
        }
        const double err = fit_pose(g, *d, len, cy.have, p);
        ++r.ik_checked;
        r.ik_err_max_m = std::max(r.ik_err_max_m, std::isfinite(err) ? err : 1e300);
        if (!(err <= o.ik_tol_m)) {
            char b[160];
            std::snprintf(b, sizeof b,
                          "the cycle's targets are no pose's IK: a cable %.3g mm off the best "
                          "pose's (tolerance %.3g mm)",
                          err * 1e3, o.ik_tol_m * 1e3);
            problem(r, where, b);
            p[0] = g.start[0], p[1] = g.start[1], p[2] = g.start[2];
            p[3] = p[4] = p[5] = 0.0;
        }
        bool moved = false;
        if (prev != nullptr) {
            for (int i = 0; i < g.m; ++i) {
                if (!cy.have[i] || !prev->have[i]) {
                    continue;
                }
                const double step = static_cast<double>(cy.target[i]) - prev->target[i];
                moved = moved || std::fabs(step) > 1.0; // the firmware's standstill: +-1 count
                if (std::fabs(step) > g.vmax_cnt[i]) {
                    problem(r, where,
                            "cable " + std::to_string(i + 1) + ": target steps " +
                                std::to_string(static_cast<long long>(step)) +
                                " counts, beyond the winch's speed limit (" +
                                std::to_string(g.vmax_cnt[i]) + " counts per cycle)");
                }
                if (step_valid && std::fabs(step - prev_step[i]) > g.amax_cnt[i]) {
                    problem(r, where,
                            "cable " + std::to_string(i + 1) + ": step changes by " +
                                std::to_string(static_cast<long long>(step - prev_step[i])) +
                                " counts, beyond the winch's acceleration limit (" +
                                std::to_string(g.amax_cnt[i]) + " counts per cycle squared)");
                }
                prev_step[i] = step;
            }
            step_valid = true;
            still = moved ? 0 : still + 1;
        }
        prev = &cy;
    }
    if (r.ik_checked == 0) {
        problem(r, name + ":end", "--image: no cycle with every drive enabled to check");
    }
    // the trailing cycles at rest (steps within 1 count): one more than those steps
    r.ik_still_end = r.ik_checked > 0 ? still + 1 : 0;
    if (o.standstill > 0 && r.ik_still_end < o.standstill) {
        problem(r, name + ":end",
                "the last " + std::to_string(o.standstill) +
                    " enabled cycles are not at rest (within 1 count in the last " +
                    std::to_string(r.ik_still_end) + ")");
    }
}

Result check(std::istream &in, const std::string &name, const Options &o,
             const Geometry *g = nullptr)
{
    Result r;
    std::string line;
    long long lineno = 0;
    while (std::getline(in, line)) {
        ++lineno;
        if (line.empty()) {
            continue;
        }
        const std::string where = name + ":" + std::to_string(lineno);
        std::string iface, why;
        endless_can_frame_t f;
        if (!parse_line(line, iface, f, why)) {
            problem(r, where, "unreadable line: " + why);
            continue;
        }
        ++r.frames;
        const double t = std::strtod(line.c_str() + 1, nullptr); // "(T) ...", parsed above
        BusState &b = r.buses[iface];
        endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
        uint8_t node = 0;
        endless_canopen_classify(&f, &kind, &node);
        switch (kind) {
        case ENDLESS_CANOPEN_KIND_ERROR: ++r.errors; break;
        case ENDLESS_CANOPEN_KIND_SYNC:
            if (f.len != 0) {
                problem(r, where, "SYNC with " + std::to_string(f.len) + " data bytes");
            }
            on_sync(r, b, o, where);
            break;
        case ENDLESS_CANOPEN_KIND_RPDO1:
            on_rpdo(r, b, o, f, t, where);
            if (g != nullptr) {
                ik_record(r, *g, iface, f, lineno, where);
            }
            break;
        case ENDLESS_CANOPEN_KIND_NMT: {
            uint8_t cmd = 0, nd = 0;
            if (endless_canopen_decode_nmt(&f, &cmd, &nd) != ENDLESS_OK) {
                problem(r, where, "NMT frame does not decode");
            }
            ++r.nmt;
            break;
        }
        case ENDLESS_CANOPEN_KIND_SDO_RX: {
            uint8_t nd = 0, to = 0;
            endless_sdo_t v{};
            if (endless_canopen_decode_sdo(&f, &nd, &to, &v) != ENDLESS_OK) {
                problem(r, where, "SDO request " + hex(f.id, 3) + " does not decode");
            } else if (v.cmd == ENDLESS_SDO_DOWNLOAD_REQ &&
                       v.index == ENDLESS_CANOPEN_OD_DIGITAL_OUTPUTS && v.subindex == 1u) {
                NodeState &n = b.nodes[nd];
                n.out_brake = true;
                n.brake.push_back(
                    {(v.value & ENDLESS_CANOPEN_DO_BRAKE) != 0u, t, where, standing(n.last_pos)});
            }
            ++r.sdo;
            break;
        }
        case ENDLESS_CANOPEN_KIND_TPDO1: {
            endless_canopen_tpdo1_t v{};
            if (endless_canopen_decode_tpdo1(&f, &node, &v) == ENDLESS_OK) {
                ++r.tpdo;
                NodeState &n = b.nodes[node];
                if (!n.seen_enabled && endless_cia402_decode_statusword(v.statusword) ==
                                           ENDLESS_CIA402_OPERATION_ENABLED) {
                    n.seen_enabled = true;
                    n.enabled_t = t;
                }
                n.last_pos.push_back(v.actual_pos_cnt);
                if (n.last_pos.size() > 3) {
                    n.last_pos.erase(n.last_pos.begin());
                }
            } else {
                ++r.malformed_drive;
                if (o.strict) {
                    problem(r, where, "TPDO1 " + hex(f.id, 3) + " does not decode");
                }
            }
            break;
        }
        case ENDLESS_CANOPEN_KIND_EMCY: {
            endless_canopen_emcy_t v{};
            if (endless_canopen_decode_emcy(&f, &node, &v) == ENDLESS_OK) {
                ++r.emcy;
            } else {
                ++r.malformed_drive;
                if (o.strict) {
                    problem(r, where, "EMCY " + hex(f.id, 3) + " does not decode");
                }
            }
            break;
        }
        case ENDLESS_CANOPEN_KIND_HEARTBEAT: {
            uint8_t st = 0;
            if (endless_canopen_decode_heartbeat(&f, &node, &st) == ENDLESS_OK) {
                ++r.heartbeat;
            } else {
                ++r.malformed_drive;
                if (o.strict) {
                    problem(r, where, "heartbeat " + hex(f.id, 3) + " does not decode");
                }
            }
            break;
        }
        case ENDLESS_CANOPEN_KIND_SDO_TX: {
            uint8_t nd = 0, to = 0;
            endless_sdo_t v{};
            if (endless_canopen_decode_sdo(&f, &nd, &to, &v) != ENDLESS_OK) {
                ++r.malformed_drive;
                if (o.strict) {
                    problem(r, where, "SDO response " + hex(f.id, 3) + " does not decode");
                }
            }
            break;
        }
        default:
            ++r.unknown;
            if (o.strict) {
                problem(r, where, "frame " + hex(f.id, 3) + " of an id endless does not use");
            }
            break;
        }
    }
    const std::string end = name + ":end";
    long long lo = -1, hi = -1;
    int sync_buses = 0;
    for (auto &[iface, b] : r.buses) {
        const bool lost = iface == o.lost_bus;
        if (b.syncs > 0) {
            ++sync_buses;
            if (!lost) {
                lo = lo < 0 ? b.syncs : std::min(lo, b.syncs);
                hi = std::max(hi, b.syncs);
            }
        }
        if (b.syncs < o.min_cycles) {
            problem(r, end,
                    iface + ": " + std::to_string(b.syncs) + " SYNCs, expected at least " +
                        std::to_string(o.min_cycles));
        }
        for (auto &[node, n] : b.nodes) {
            if (n.rpdos == 0) {
                continue; // a node only heard from (TPDOs) or written to by SDO
            }
            const std::string who = iface + " node " + std::to_string(node);
            if (o.require_enabled && !n.enabled) {
                problem(r, end, who + " was never commanded enable operation 0x000F");
            }
            if (o.final_cw >= 0 && !lost && (n.cws.empty() || n.cws.back() != o.final_cw)) {
                problem(r, end,
                        who + ": last controlword " +
                            (n.cws.empty() ? std::string("none") : hex(n.cws.back(), 4)) +
                            ", expected " + hex(static_cast<unsigned>(o.final_cw), 4));
            }
            if (o.no_quick_stop) {
                for (uint16_t cw : n.cws) {
                    if (cw == ENDLESS_CIA402_CW_QUICK_STOP) {
                        problem(r, end, who + " was commanded quick stop 0x0002");
                        break;
                    }
                }
            }
            if (o.require_quick_stop && !lost && n.enabled && !n.quick_stop_after_enable) {
                problem(r, end, who + " was enabled but never commanded quick stop 0x0002");
            }
        }
    }
    if (o.brakes_ms >= 0) {
        check_brakes(r, o, end);
    }
    if (o.buses > 0 && sync_buses != o.buses) {
        problem(r, end,
                std::to_string(sync_buses) + " buses carry SYNC, expected " +
                    std::to_string(o.buses));
    }
    if (g != nullptr) {
        ik_check(r, *g, o, name);
    }
    if (hi - lo > 1) {
        problem(r, end,
                "SYNC counts of the buses differ by " + std::to_string(hi - lo) + " (from " +
                    std::to_string(lo) + " to " + std::to_string(hi) +
                    "): not once per cycle per bus");
    }
    return r;
}

} // namespace

#ifndef HIL_CANLOG_CHECK_NO_MAIN
namespace
{
long long number(const char *opt, const char *v)
{
    char *e = nullptr;
    const long long x = std::strtoll(v, &e, 0);
    if (e == v || *e != '\0' || x < 0) {
        std::fprintf(stderr, "canlog-check: %s: expected a whole number >= 0, found '%s'\n", opt,
                     v);
        std::exit(2);
    }
    return x;
}

} // namespace

int main(int argc, char **argv)
{
    Options o;
    const char *path = nullptr;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> const char * {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "canlog-check: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--max-cnt") {
            o.max_cnt = number(argv[i], value());
        } else if (a == "--max-step-cnt") {
            o.max_step_cnt = number(argv[i], value());
        } else if (a == "--nodes-per-bus") {
            o.nodes_per_bus = static_cast<int>(number(argv[i], value()));
        } else if (a == "--buses") {
            o.buses = static_cast<int>(number(argv[i], value()));
        } else if (a == "--min-cycles") {
            o.min_cycles = number(argv[i], value());
        } else if (a == "--final-cw") {
            o.final_cw = static_cast<int>(number(argv[i], value()));
        } else if (a == "--lost-bus") {
            o.lost_bus = value();
        } else if (a == "--image") {
            o.image = value();
        } else if (a == "--ik-tol-m") {
            const char *v = value();
            char *e = nullptr;
            o.ik_tol_m = std::strtod(v, &e);
            if (e == v || *e != '\0' || !(o.ik_tol_m > 0.0) || !std::isfinite(o.ik_tol_m)) {
                std::fprintf(
                    stderr, "canlog-check: --ik-tol-m: expected a length > 0 [m], found '%s'\n", v);
                return 2;
            }
        } else if (a == "--standstill") {
            o.standstill = static_cast<int>(number(argv[i], value()));
        } else if (a == "--no-quick-stop") {
            o.no_quick_stop = true;
        } else if (a == "--require-enabled") {
            o.require_enabled = true;
        } else if (a == "--require-quick-stop") {
            o.require_quick_stop = true;
        } else if (a == "--no-motion") {
            o.no_motion = true;
        } else if (a == "--brakes") {
            o.brakes_ms = number(argv[i], value());
        } else if (a == "--strict") {
            o.strict = true;
        } else if (a == "--verbose") {
            o.verbose = true;
        } else if (a == "--help" || a == "-h") {
            std::printf("usage: hil_canlog_check [--max-cnt C] [--max-step-cnt S] [--nodes-per-bus "
                        "N] [--buses N]\n"
                        "       [--min-cycles N] [--require-enabled] [--require-quick-stop] "
                        "[--no-motion] [--strict]\n"
                        "       [--final-cw CW] [--no-quick-stop] [--brakes ENGAGE_MS]\n"
                        "       [--image IMG [--ik-tol-m T] [--standstill N]] [--lost-bus NAME]\n"
                        "       [--verbose] LOG\n");
            return 0;
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "canlog-check: unknown option '%s'\n", a.c_str());
            return 2;
        } else if (path == nullptr) {
            path = argv[i];
        } else {
            std::fprintf(stderr, "canlog-check: one LOG only\n");
            return 2;
        }
    }
    if (path == nullptr) {
        std::fprintf(stderr, "canlog-check: no LOG given (try --help)\n");
        return 2;
    }
    std::ifstream in(path);
    if (!in) {
        std::fprintf(stderr, "canlog-check: %s: cannot open\n", path);
        return 2;
    }
    Geometry geo;
    if (!o.image.empty()) {
        std::string why;
        if (!load_geometry(o.image, geo, why)) {
            std::fprintf(stderr, "canlog-check: --image %s\n", why.c_str());
            return 2;
        }
    } else if (o.standstill > 0) {
        std::fprintf(stderr, "canlog-check: --standstill needs --image\n");
        return 2;
    }
    const Result r = check(in, path, o, geo.loaded ? &geo : nullptr);
    for (const auto &p : r.problems) {
        std::printf("%s\n", p.c_str());
    }
    if (o.verbose) {
        for (const auto &[iface, b] : r.buses) {
            for (const auto &[node, n] : b.nodes) {
                if (n.rpdos == 0) {
                    continue;
                }
                std::string seq;
                for (uint16_t cw : n.cws) {
                    seq += " " + hex(cw, 2);
                }
                std::printf("  %s node %u: %lld RPDOs, controlwords%s\n", iface.c_str(), node,
                            n.rpdos, seq.c_str());
            }
        }
    }
    std::string ik;
    if (geo.loaded) {
        char b[160];
        std::snprintf(b, sizeof b,
                      ", IK of one pose in %lld enabled cycles (max %.3g mm off), %lld at rest at "
                      "the end",
                      r.ik_checked, r.ik_err_max_m * 1e3, r.ik_still_end);
        ik = b;
    }
    std::string sync;
    int cw_brakes = 0, out_brakes = 0;
    for (const auto &[iface, b] : r.buses) {
        if (b.syncs > 0) {
            sync += (sync.empty() ? "" : " ") + iface + "=" + std::to_string(b.syncs);
        }
        for (const auto &[node, n] : b.nodes) {
            cw_brakes += n.cw_brake;
            out_brakes += n.out_brake;
        }
    }
    if (o.brakes_ms >= 0) {
        std::printf("canlog-check: brakes: %d by controlword bit 14, %d by 0x60FE:1\n", cw_brakes,
                    out_brakes);
    }
    std::printf(
        "canlog-check: %s: %s: %lld frames, SYNC %s, RPDO %lld, TPDO %lld, EMCY %lld, heartbeat "
        "%lld, "
        "SDO %lld, NMT %lld, error frames %lld, malformed drive frames %lld, unknown %lld%s\n",
        path,
        r.problem_count ? ("FAILED, " + std::to_string(r.problem_count) + " problems").c_str()
                        : "ok",
        r.frames, sync.empty() ? "none" : sync.c_str(), r.rpdo, r.tpdo, r.emcy, r.heartbeat, r.sdo,
        r.nmt, r.errors, r.malformed_drive, r.unknown, ik.c_str());
    return r.problem_count ? 1 : 0;
}
#endif
