// Winch-drive simulator (winchsim.hpp): the drive side of docs/can-protocol.md.
#include "endless/host/winchsim.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

#include "endless/host/error.hpp"

#if defined(__linux__)
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#endif

namespace endless {

namespace {

// CiA 301 abort code for a write to a read-only object (not in the codec's short list)
constexpr uint32_t k_abort_read_only = 0x06010002u;
// CiA 402 statusword bits beyond the state pattern
constexpr uint16_t k_sw_remote = 0x0200u;
constexpr uint16_t k_sw_target_reached = 0x0400u;
constexpr uint16_t k_sw_following = 0x1000u; // CSP: drive follows the command value
// CiA 402 device type 0x1000: profile 402, servo drive
constexpr uint32_t k_device_type = 0x00020192u;

std::string hex(unsigned v, int width)
{
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%0*X", width, v);
    return buf;
}

long long parse_int(const std::string &v, const std::string &what, long long lo, long long hi)
{
    if (v.empty()) {
        throw InputError(what + ": expected a number, found nothing");
    }
    size_t used = 0;
    long long x = 0;
    try {
        x = std::stoll(v, &used, 0);
    } catch (const std::exception &) {
        used = 0;
    }
    if (used != v.size()) {
        throw InputError(what + ": expected a whole number, found '" + v + "'");
    }
    if (x < lo || x > hi) {
        throw InputError(what + ": " + v + " is out of range [" + std::to_string(lo) + ", " +
                         std::to_string(hi) + "]");
    }
    return x;
}

double parse_real(const std::string &v, const std::string &what, double lo, double hi)
{
    size_t used = 0;
    double x = 0;
    try {
        x = std::stod(v, &used);
    } catch (const std::exception &) {
        used = 0;
    }
    if (v.empty() || used != v.size() || !std::isfinite(x)) {
        throw InputError(what + ": expected a finite number, found '" + v + "'");
    }
    if (x < lo || x > hi) {
        std::ostringstream s;
        s << what << ": " << v << " is out of range [" << lo << ", " << hi << "]";
        throw InputError(s.str());
    }
    return x;
}

bool is_node_fault(SimFaultKind k)
{
    return k != SimFaultKind::garbage && k != SimFaultKind::error_frames;
}

endless_can_frame_t blank_frame(uint32_t id, uint8_t len)
{
    endless_can_frame_t f;
    std::memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    return f;
}

} // namespace

SimFault parse_winchsim_fault(const std::string &spec, const std::vector<std::string> &bus_names)
{
    const std::string what = "--fault '" + spec + "'";
    SimFault f;
    f.text = spec;
    const size_t colon = spec.find(':');
    const std::string kind = spec.substr(0, colon);
    if (kind == "heartbeat-stop") {
        f.kind = SimFaultKind::heartbeat_stop;
    } else if (kind == "emcy") {
        f.kind = SimFaultKind::emcy;
    } else if (kind == "silent") {
        f.kind = SimFaultKind::silent;
    } else if (kind == "late-tpdo") {
        f.kind = SimFaultKind::late_tpdo;
        f.delay_ms = 20.0;
    } else if (kind == "garbage") {
        f.kind = SimFaultKind::garbage;
    } else if (kind == "error-frames") {
        f.kind = SimFaultKind::error_frames;
    } else {
        throw InputError(what + ": unknown fault '" + kind +
                         "' (expected heartbeat-stop, emcy, silent, late-tpdo, garbage or error-frames)");
    }
    bool have_at = false, have_cycle = false;
    std::set<std::string> seen;
    if (colon != std::string::npos) {
        std::stringstream items(spec.substr(colon + 1));
        std::string item;
        while (std::getline(items, item, ',')) {
            const size_t eq = item.find('=');
            if (eq == std::string::npos || eq == 0) {
                throw InputError(what + ": expected key=value, found '" + item + "'");
            }
            const std::string key = item.substr(0, eq), val = item.substr(eq + 1);
            const std::string kw = what + ": " + key;
            if (!seen.insert(key).second) {
                throw InputError(kw + " given twice");
            }
            if (key == "node") {
                f.node = static_cast<int>(parse_int(val, kw, ENDLESS_CANOPEN_NODE_MIN, ENDLESS_CANOPEN_NODE_MAX));
            } else if (key == "bus") {
                auto it = std::find(bus_names.begin(), bus_names.end(), val);
                if (it != bus_names.end()) {
                    f.bus = static_cast<int>(it - bus_names.begin());
                } else {
                    f.bus = static_cast<int>(parse_int(val, kw + " (a bus index or name)", 0,
                                                       static_cast<long long>(bus_names.size()) - 1));
                }
            } else if (key == "at") {
                f.at_s = parse_real(val, kw, 0.0, 1e6);
                have_at = true;
            } else if (key == "cycle") {
                f.cycle = parse_int(val, kw, 1, std::numeric_limits<int32_t>::max());
                have_cycle = true;
            } else if (key == "for") {
                f.for_s = parse_real(val, kw, 0.0, 1e6);
            } else if (key == "code" && f.kind == SimFaultKind::emcy) {
                f.code = static_cast<uint16_t>(parse_int(val, kw, 1, 0xFFFF));
            } else if (key == "delay" && f.kind == SimFaultKind::late_tpdo) {
                f.delay_ms = parse_real(val, kw, 0.0, 10000.0);
            } else if (key == "count" &&
                       (f.kind == SimFaultKind::garbage || f.kind == SimFaultKind::error_frames)) {
                f.count = static_cast<int>(parse_int(val, kw, 1, 64));
            } else if (key == "seed" && f.kind == SimFaultKind::garbage) {
                f.seed = static_cast<uint32_t>(parse_int(val, kw, 0, 0xFFFFFFFFll));
            } else {
                throw InputError(what + ": key '" + key + "' does not apply to " + kind);
            }
        }
    }
    if (have_at && have_cycle) {
        throw InputError(what + ": give at= or cycle=, not both");
    }
    if (!have_at && !have_cycle) {
        f.at_s = 0.0;
    }
    if (is_node_fault(f.kind) && f.node == 0) {
        throw InputError(what + ": " + kind + " needs node=N");
    }
    if (!is_node_fault(f.kind) && f.node != 0) {
        throw InputError(what + ": " + kind + " acts on a bus: give bus=B, not node=");
    }
    if (f.kind == SimFaultKind::emcy && f.for_s >= 0.0) {
        throw InputError(what + ": emcy happens once; for= does not apply");
    }
    return f;
}

void validate_winchsim_config(const WinchSimConfig &c)
{
    if (c.buses.empty()) {
        throw InputError("no bus to simulate");
    }
    if (c.drives.empty()) {
        throw InputError("no drive to simulate");
    }
    if (!(c.lag_s > 0.0) || !std::isfinite(c.lag_s) || c.lag_s > 10.0) {
        throw InputError("lag must be in (0, 10] s");
    }
    if (!std::isfinite(c.torque_permille_per_m) || c.torque_permille_per_m < 0) {
        throw InputError("torque gain must be finite and >= 0");
    }
    std::set<std::pair<int, int>> ids;
    for (size_t i = 0; i < c.drives.size(); ++i) {
        const auto &d = c.drives[i];
        const std::string w = "drive " + std::to_string(i) + " (bus " +
                              std::to_string(d.bus) + ", node " + std::to_string(d.node) + ")";
        if (d.bus < 0 || d.bus >= static_cast<int>(c.buses.size())) {
            throw InputError(w + ": bus index out of range");
        }
        if (d.node < ENDLESS_CANOPEN_NODE_MIN || d.node > ENDLESS_CANOPEN_NODE_MAX) {
            throw InputError(w + ": node id must be 1..127");
        }
        if (!ids.insert({d.bus, d.node}).second) {
            throw InputError(w + ": node id used twice on that bus");
        }
        for (double v : {d.counts_per_m, d.max_speed_mps, d.max_accel_mps2}) {
            if (!(v > 0.0) || !std::isfinite(v)) {
                throw InputError(w + ": counts per metre, speed and acceleration limits must be finite and > 0");
            }
        }
    }
    for (const auto &f : c.faults) {
        const std::string w = "--fault '" + f.text + "'";
        if (f.bus >= static_cast<int>(c.buses.size())) {
            throw InputError(w + ": bus " + std::to_string(f.bus) + " is not simulated");
        }
        if (is_node_fault(f.kind)) {
            bool found = false;
            for (const auto &d : c.drives) {
                found = found || (d.node == f.node && (f.bus < 0 || d.bus == f.bus));
            }
            if (!found) {
                throw InputError(w + ": no simulated drive has node " + std::to_string(f.node) +
                                 (f.bus >= 0 ? " on bus " + c.buses[static_cast<size_t>(f.bus)] : ""));
            }
        }
    }
}

WinchSim::WinchSim(WinchSimConfig config, double t0_s) : cfg_(std::move(config)), t_now_s_(t0_s)
{
    validate_winchsim_config(cfg_);
    for (const auto &dc : cfg_.drives) {
        Drive d;
        d.cfg = dc;
        d.heartbeat_ms = cfg_.heartbeat_ms;
        drives_.push_back(d);
    }
    for (const auto &f : cfg_.faults) {
        FaultState s;
        s.spec = f;
        faults_.push_back(s);
        if (f.kind == SimFaultKind::garbage) {
            rng_ = f.seed * 2654435761u + 1u;
        }
    }
    bus_syncs_.assign(cfg_.buses.size(), 0);
}

void WinchSim::set_initial_position(size_t i, double pos_cnt)
{
    Drive &d = drives_.at(i);
    d.pos_cnt = pos_cnt;
    d.target_cnt = static_cast<int32_t>(std::lround(pos_cnt));
}

int WinchSim::find_drive(int bus, uint8_t node) const
{
    for (size_t i = 0; i < drives_.size(); ++i) {
        if (drives_[i].cfg.bus == bus && drives_[i].cfg.node == node) {
            return static_cast<int>(i);
        }
    }
    return -1;
}

const WinchSim::FaultState *WinchSim::active_node_fault(size_t drive, SimFaultKind kind) const
{
    const Drive &d = drives_[drive];
    for (const auto &f : faults_) {
        if (f.active && f.spec.kind == kind && f.spec.node == d.cfg.node &&
            (f.spec.bus < 0 || f.spec.bus == d.cfg.bus)) {
            return &f;
        }
    }
    return nullptr;
}

bool WinchSim::node_fault(size_t drive, SimFaultKind kind) const
{
    return active_node_fault(drive, kind) != nullptr;
}

void WinchSim::log(const std::string &line)
{
    log_.push_back(line);
}

void WinchSim::send(int bus, const endless_can_frame_t &f)
{
    out_.push_back(SimOutFrame{bus, f});
    ++stats_.tx;
}

void WinchSim::send_from(size_t drive, const endless_can_frame_t &f)
{
    if (!node_fault(drive, SimFaultKind::silent)) {
        send(drives_[drive].cfg.bus, f);
    }
}

void WinchSim::boot(size_t i, double t_s)
{
    Drive &d = drives_[i];
    d.nmt = ENDLESS_CANOPEN_HB_BOOTUP;
    endless_can_frame_t f;
    if (endless_canopen_encode_heartbeat(d.cfg.node, ENDLESS_CANOPEN_HB_BOOTUP, &f) == ENDLESS_OK) {
        send_from(i, f);
    }
    d.nmt = ENDLESS_CANOPEN_HB_PREOP;
    d.booted = true;
    d.next_heartbeat_s = t_s + d.heartbeat_ms * 1e-3;
}

uint16_t WinchSim::statusword(const Drive &d) const
{
    uint16_t sw = static_cast<uint16_t>(endless_cia402_statusword_of(d.state) | k_sw_remote);
    if (d.state == ENDLESS_CIA402_OPERATION_ENABLED) {
        if (std::fabs(d.target_cnt - d.pos_cnt) < 0.5 * d.cfg.counts_per_m * 1e-3 &&
            std::fabs(d.vel_cnt_s) < 1e-3 * d.cfg.counts_per_m) {
            sw |= k_sw_target_reached;
        }
        if (d.mode == ENDLESS_CANOPEN_MODE_CSP) {
            sw |= k_sw_following;
        }
    }
    return sw;
}

void WinchSim::enter_fault(size_t i, uint16_t code, const std::string &why)
{
    Drive &d = drives_[i];
    d.emcy_code = code;
    d.error_register |= 0x01u;
    const bool moving = std::fabs(d.vel_cnt_s) > 0.0;
    d.state = moving ? ENDLESS_CIA402_FAULT_REACTION_ACTIVE : ENDLESS_CIA402_FAULT;
    endless_canopen_emcy_t e{};
    e.error_code = code;
    e.error_register = d.error_register;
    endless_can_frame_t f;
    if (endless_canopen_encode_emcy(d.cfg.node, &e, &f) == ENDLESS_OK) {
        send_from(i, f);
    }
    log("bus " + cfg_.buses[static_cast<size_t>(d.cfg.bus)] + " node " + std::to_string(d.cfg.node) +
        ": EMCY " + hex(code, 4) + ", fault (" + why + ")");
}

void WinchSim::on_nmt(int bus, const endless_can_frame_t &f, double t_s)
{
    uint8_t cmd = 0, node = 0;
    if (endless_canopen_decode_nmt(&f, &cmd, &node) != ENDLESS_OK) {
        ++stats_.unknown;
        return;
    }
    for (size_t i = 0; i < drives_.size(); ++i) {
        Drive &d = drives_[i];
        if (d.cfg.bus != bus || (node != 0 && node != d.cfg.node) || node_fault(i, SimFaultKind::silent)) {
            continue;
        }
        switch (cmd) {
        case ENDLESS_CANOPEN_NMT_START:
            d.nmt = ENDLESS_CANOPEN_HB_OPERATIONAL;
            break;
        case ENDLESS_CANOPEN_NMT_STOP:
            d.nmt = ENDLESS_CANOPEN_HB_STOPPED;
            break;
        case ENDLESS_CANOPEN_NMT_PREOP:
            d.nmt = ENDLESS_CANOPEN_HB_PREOP;
            break;
        case ENDLESS_CANOPEN_NMT_RESET:
            // application reset: the drive's objects come back to their boot values
            d.state = ENDLESS_CIA402_SWITCH_ON_DISABLED;
            d.prev_cw = 0;
            d.mode = 0;
            d.vel_cnt_s = 0.0;
            d.target_cnt = static_cast<int32_t>(std::lround(d.pos_cnt));
            d.torque_offset = 0;
            d.error_register = 0;
            d.emcy_code = 0;
            d.heartbeat_ms = cfg_.heartbeat_ms;
            boot(i, t_s);
            break;
        case ENDLESS_CANOPEN_NMT_RESET_COMM:
            boot(i, t_s);
            break;
        default:
            break;
        }
    }
}

void WinchSim::on_sdo(size_t i, const endless_can_frame_t &f)
{
    Drive &d = drives_[i];
    if (d.nmt != ENDLESS_CANOPEN_HB_PREOP && d.nmt != ENDLESS_CANOPEN_HB_OPERATIONAL) {
        return; // stopped: SDO is off
    }
    uint8_t node = 0, to_drive = 0;
    endless_sdo_t req{};
    if (endless_canopen_decode_sdo(&f, &node, &to_drive, &req) != ENDLESS_OK || !to_drive) {
        ++stats_.unknown;
        return;
    }
    endless_sdo_t rsp{};
    rsp.index = req.index;
    rsp.subindex = req.subindex;
    auto abort_with = [&](uint32_t code) {
        rsp.cmd = ENDLESS_SDO_ABORT;
        rsp.value = code;
    };
    auto answer = [&](uint8_t size, uint32_t value) {
        rsp.cmd = ENDLESS_SDO_UPLOAD_RSP;
        rsp.size = size;
        rsp.value = size == 4 ? value : (value & ((1u << (8 * size)) - 1u));
    };
    const bool write = req.cmd == ENDLESS_SDO_DOWNLOAD_REQ;
    if (req.cmd == ENDLESS_SDO_ABORT) {
        return; // the client gave up: nothing to answer
    }
    if (!write && req.cmd != ENDLESS_SDO_UPLOAD_REQ) {
        abort_with(ENDLESS_CANOPEN_SDO_ABORT_COMMAND);
    } else {
        // object table: (index, sub, size, writable)
        struct Obj {
            uint16_t index;
            uint8_t sub;
            uint8_t size;
            bool writable;
        };
        static const Obj k_objects[] = {
            {0x1000, 0, 4, false},
            {0x1001, 0, 1, false},
            {ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER, 0, 2, true},
            {ENDLESS_CANOPEN_OD_CONTROLWORD, 0, 2, true},
            {ENDLESS_CANOPEN_OD_STATUSWORD, 0, 2, false},
            {ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, true},
            {0x6061, 0, 1, false},
            {ENDLESS_CANOPEN_OD_POSITION_ACTUAL, 0, 4, false},
            {ENDLESS_CANOPEN_OD_RATED_TORQUE, 0, 4, false},
            {ENDLESS_CANOPEN_OD_TORQUE_ACTUAL, 0, 2, false},
            {ENDLESS_CANOPEN_OD_TARGET_POSITION, 0, 4, true},
            {ENDLESS_CANOPEN_OD_TORQUE_OFFSET, 0, 2, true},
            {ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 1, 1, true},
            {ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 2, 1, true},
        };
        const Obj *obj = nullptr;
        bool index_known = false;
        for (const auto &o : k_objects) {
            if (o.index == req.index) {
                index_known = true;
                if (o.sub == req.subindex) {
                    obj = &o;
                }
            }
        }
        if (obj == nullptr) {
            abort_with(index_known ? ENDLESS_CANOPEN_SDO_ABORT_NO_SUBINDEX : ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT);
        } else if (write && !obj->writable) {
            abort_with(k_abort_read_only);
        } else if (write && req.size != obj->size) {
            abort_with(ENDLESS_CANOPEN_SDO_ABORT_LENGTH);
        } else if (write) {
            const uint32_t v = req.value;
            bool ok = true;
            switch (req.index) {
            case ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER:
                d.heartbeat_ms = static_cast<uint16_t>(v);
                d.next_heartbeat_s = t_now_s_ + d.heartbeat_ms * 1e-3;
                break;
            case ENDLESS_CANOPEN_OD_CONTROLWORD: {
                const uint16_t cw = static_cast<uint16_t>(v);
                d.state = endless_cia402_next(d.state, d.prev_cw, cw);
                d.prev_cw = cw;
                break;
            }
            case ENDLESS_CANOPEN_OD_MODE_OF_OPERATION:
                d.mode = static_cast<int8_t>(v);
                break;
            case ENDLESS_CANOPEN_OD_TARGET_POSITION:
                d.target_cnt = static_cast<int32_t>(v);
                break;
            case ENDLESS_CANOPEN_OD_TORQUE_OFFSET: {
                const int16_t t = static_cast<int16_t>(v);
                ok = t >= -ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX && t <= ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX;
                if (ok) {
                    d.torque_offset = t;
                }
                break;
            }
            case ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD:
                if (req.subindex == 1) {
                    d.interp_period = static_cast<uint8_t>(v);
                } else {
                    d.interp_exp = static_cast<int8_t>(v);
                }
                break;
            default:
                break;
            }
            if (ok) {
                rsp.cmd = ENDLESS_SDO_DOWNLOAD_RSP;
            } else {
                abort_with(ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE);
            }
        } else {
            switch (req.index) {
            case 0x1000: answer(4, k_device_type); break;
            case 0x1001: answer(1, d.error_register); break;
            case ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER: answer(2, d.heartbeat_ms); break;
            case ENDLESS_CANOPEN_OD_CONTROLWORD: answer(2, d.prev_cw); break;
            case ENDLESS_CANOPEN_OD_STATUSWORD: answer(2, statusword(d)); break;
            case ENDLESS_CANOPEN_OD_MODE_OF_OPERATION:
            case 0x6061: answer(1, static_cast<uint8_t>(d.mode)); break;
            case ENDLESS_CANOPEN_OD_POSITION_ACTUAL:
                answer(4, static_cast<uint32_t>(static_cast<int32_t>(std::lround(d.pos_cnt))));
                break;
            case ENDLESS_CANOPEN_OD_RATED_TORQUE: answer(4, d.cfg.rated_torque_mnm); break;
            case ENDLESS_CANOPEN_OD_TORQUE_ACTUAL: answer(2, 0); break;
            case ENDLESS_CANOPEN_OD_TARGET_POSITION: answer(4, static_cast<uint32_t>(d.target_cnt)); break;
            case ENDLESS_CANOPEN_OD_TORQUE_OFFSET:
                answer(2, static_cast<uint16_t>(d.torque_offset));
                break;
            case ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD:
                answer(1, req.subindex == 1 ? d.interp_period : static_cast<uint8_t>(d.interp_exp));
                break;
            default: abort_with(ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT); break;
            }
        }
    }
    endless_can_frame_t out;
    if (endless_canopen_encode_sdo(d.cfg.node, 0, &rsp, &out) == ENDLESS_OK) {
        send_from(i, out);
    }
}

void WinchSim::on_rpdo(size_t i, const endless_can_frame_t &f)
{
    Drive &d = drives_[i];
    if (d.nmt != ENDLESS_CANOPEN_HB_OPERATIONAL) {
        return;
    }
    uint8_t node = 0;
    endless_canopen_rpdo1_t v{};
    if (endless_canopen_decode_rpdo1(&f, &node, &v) != ENDLESS_OK ||
        v.torque_offset_permille < -ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX ||
        v.torque_offset_permille > ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX) {
        ++stats_.rpdo_bad;
        return;
    }
    const endless_cia402_state_t before = d.state;
    d.state = endless_cia402_next(d.state, d.prev_cw, v.controlword);
    if ((d.prev_cw & 0x80u) == 0 && (v.controlword & 0x80u) != 0 && before == ENDLESS_CIA402_FAULT) {
        // fault reset: the error is gone
        d.error_register = 0;
        d.emcy_code = 0;
        endless_canopen_emcy_t e{};
        endless_can_frame_t out;
        if (endless_canopen_encode_emcy(d.cfg.node, &e, &out) == ENDLESS_OK) {
            send_from(i, out);
        }
        log("bus " + cfg_.buses[static_cast<size_t>(d.cfg.bus)] + " node " + std::to_string(d.cfg.node) +
            ": fault reset");
    }
    d.prev_cw = v.controlword;
    if (d.state == ENDLESS_CIA402_OPERATION_ENABLED && d.mode == ENDLESS_CANOPEN_MODE_CSP) {
        const double step_limit = d.cfg.max_speed_mps * d.cfg.counts_per_m * 0.1;
        if (std::fabs(v.target_pos_cnt - d.pos_cnt) > step_limit) {
            ++stats_.target_jumps;
        }
    }
    d.target_cnt = v.target_pos_cnt;
    d.torque_offset = v.torque_offset_permille;
}

void WinchSim::step_motion(Drive &d, double dt)
{
    const double vmax = d.cfg.max_speed_mps * d.cfg.counts_per_m;
    const double amax = d.cfg.max_accel_mps2 * d.cfg.counts_per_m;
    double v_want = 0.0;
    if (d.state == ENDLESS_CIA402_OPERATION_ENABLED && d.mode == ENDLESS_CANOPEN_MODE_CSP) {
        // exact discretisation of the first-order lag toward the target
        const double next = d.target_cnt + (d.pos_cnt - d.target_cnt) * std::exp(-dt / cfg_.lag_s);
        v_want = (next - d.pos_cnt) / dt;
        // never faster than what can still stop at the target with amax (no overshoot):
        const double dist = std::fabs(d.target_cnt - d.pos_cnt);
        const double h = 0.5 * amax * dt;
        const double v_brake = -h + std::sqrt(h * h + 2.0 * amax * dist);
        v_want = std::copysign(std::min(std::fabs(v_want), v_brake), v_want);
    }
    // everything else brakes: quick stop, fault reaction, disabled states
    const double dv = std::clamp(v_want - d.vel_cnt_s, -amax * dt, amax * dt);
    d.vel_cnt_s = std::clamp(d.vel_cnt_s + dv, -vmax, vmax);
    d.pos_cnt += d.vel_cnt_s * dt;
    const bool stopped = std::fabs(d.vel_cnt_s) < 1e-9;
    if (d.state == ENDLESS_CIA402_QUICK_STOP_ACTIVE && stopped) {
        d.state = ENDLESS_CIA402_SWITCH_ON_DISABLED; // quick stop option code 2
    } else if (d.state == ENDLESS_CIA402_FAULT_REACTION_ACTIVE && stopped) {
        d.state = ENDLESS_CIA402_FAULT;
    }
    if (d.state != ENDLESS_CIA402_OPERATION_ENABLED && d.state != ENDLESS_CIA402_QUICK_STOP_ACTIVE &&
        d.state != ENDLESS_CIA402_FAULT_REACTION_ACTIVE && stopped) {
        d.vel_cnt_s = 0.0;
    }
}

void WinchSim::bus_noise(int bus)
{
    for (auto &fs : faults_) {
        if (!fs.active || (fs.spec.bus >= 0 && fs.spec.bus != bus)) {
            continue;
        }
        for (int k = 0; k < fs.spec.count; ++k) {
            rng_ = rng_ * 1664525u + 1013904223u;
            const uint32_t r = rng_;
            endless_can_frame_t f = blank_frame(0, 0);
            if (fs.spec.kind == SimFaultKind::error_frames) {
                static const uint32_t k_classes[] = {ENDLESS_CAN_ERR_PROT, ENDLESS_CAN_ERR_CRTL,
                                                     ENDLESS_CAN_ERR_BUSERROR, ENDLESS_CAN_ERR_ACK};
                f.flags = ENDLESS_CAN_FLAG_ERR;
                f.id = k_classes[(r >> 8) % 4];
                f.len = 8;
                send(bus, f);
            } else if (fs.spec.kind == SimFaultKind::garbage) {
                // half: ids no drive or master of endless uses; half: drive ids with a
                // wrong length (a truncated TPDO, an empty heartbeat, a short EMCY)
                if ((r >> 4) & 1u) {
                    static const uint32_t k_unused[] = {0x07Fu, 0x100u, 0x2FFu, 0x3A5u, 0x47Eu, 0x555u, 0x6FFu, 0x7EFu};
                    f.id = k_unused[(r >> 8) % 8];
                    f.len = static_cast<uint8_t>((r >> 12) % 9);
                } else {
                    std::vector<size_t> on_bus;
                    for (size_t i = 0; i < drives_.size(); ++i) {
                        if (drives_[i].cfg.bus == bus) {
                            on_bus.push_back(i);
                        }
                    }
                    const uint8_t node = on_bus.empty() ? 1 : drives_[on_bus[(r >> 8) % on_bus.size()]].cfg.node;
                    switch ((r >> 12) % 3) {
                    case 0: f.id = ENDLESS_CANOPEN_ID_TPDO1 + node; f.len = 3; break;
                    case 1: f.id = ENDLESS_CANOPEN_ID_HEARTBEAT + node; f.len = 0; break;
                    default: f.id = ENDLESS_CANOPEN_ID_EMCY + node; f.len = 2; break;
                    }
                }
                for (uint8_t b = 0; b < f.len; ++b) {
                    rng_ = rng_ * 1664525u + 1013904223u;
                    f.data[b] = static_cast<uint8_t>(rng_ >> 24);
                }
                send(bus, f);
            }
        }
    }
}

void WinchSim::update_faults(int sync_bus, double t_s)
{
    for (auto &fs : faults_) {
        const SimFault &s = fs.spec;
        if (!fs.started) {
            bool due = false;
            if (s.cycle >= 0) {
                due = sync_bus >= 0 && (s.bus < 0 || s.bus == sync_bus) &&
                      bus_syncs_[static_cast<size_t>(sync_bus)] >= s.cycle;
            } else {
                due = first_sync_s_ >= 0.0 && t_s - first_sync_s_ >= s.at_s - 1e-9;
            }
            if (!due) {
                continue;
            }
            fs.started = true;
            fs.active = true;
            fs.started_s = t_s;
            ++stats_.faults_started;
            log("fault '" + s.text + "' starts");
            if (s.kind == SimFaultKind::emcy) {
                for (size_t i = 0; i < drives_.size(); ++i) {
                    if (drives_[i].cfg.node == s.node && (s.bus < 0 || drives_[i].cfg.bus == s.bus)) {
                        enter_fault(i, s.code, "injected");
                    }
                }
                fs.active = false;
            }
        } else if (fs.active && s.for_s >= 0.0 && t_s - fs.started_s >= s.for_s) {
            fs.active = false;
            log("fault '" + s.text + "' ends");
        }
    }
}

void WinchSim::on_sync(int bus, double t_s)
{
    ++stats_.syncs;
    if (first_sync_s_ < 0.0) {
        first_sync_s_ = t_s;
    }
    ++bus_syncs_[static_cast<size_t>(bus)];
    update_faults(bus, t_s);
    for (size_t i = 0; i < drives_.size(); ++i) {
        Drive &d = drives_[i];
        if (d.cfg.bus != bus || d.nmt != ENDLESS_CANOPEN_HB_OPERATIONAL) {
            continue;
        }
        // the step is the SYNC interval, bounded so that a stall does not teleport the winch
        const double dt = d.last_sync_s < 0.0 ? 1e-3 : std::clamp(t_s - d.last_sync_s, 1e-4, 0.05);
        d.last_sync_s = t_s;
        step_motion(d, dt);
        endless_canopen_tpdo1_t v{};
        v.statusword = statusword(d);
        v.actual_pos_cnt = static_cast<int32_t>(std::lround(d.pos_cnt));
        double torque = 0.0;
        if (d.state == ENDLESS_CIA402_OPERATION_ENABLED || d.state == ENDLESS_CIA402_QUICK_STOP_ACTIVE) {
            torque = d.torque_offset + cfg_.torque_permille_per_m * (d.target_cnt - d.pos_cnt) / d.cfg.counts_per_m;
        }
        v.torque_actual_permille = static_cast<int16_t>(std::lround(std::clamp(
            torque, -double(ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX), double(ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX))));
        endless_can_frame_t f;
        if (endless_canopen_encode_tpdo1(d.cfg.node, &v, 0, &f) != ENDLESS_OK) {
            continue;
        }
        const FaultState *late = active_node_fault(i, SimFaultKind::late_tpdo);
        if (late != nullptr && !node_fault(i, SimFaultKind::silent)) {
            delayed_.push_back(Delayed{t_s + late->spec.delay_ms * 1e-3, SimOutFrame{bus, f}});
        } else {
            send_from(i, f);
        }
    }
    bus_noise(bus);
}

void WinchSim::receive(int bus, const endless_can_frame_t &frame, double t_s)
{
    poll(t_s);
    ++stats_.rx;
    if (bus < 0 || bus >= static_cast<int>(cfg_.buses.size())) {
        return;
    }
    endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
    uint8_t node = 0;
    if (endless_canopen_classify(&frame, &kind, &node) != ENDLESS_OK) {
        ++stats_.unknown;
        return;
    }
    switch (kind) {
    case ENDLESS_CANOPEN_KIND_NMT:
        on_nmt(bus, frame, t_s);
        return;
    case ENDLESS_CANOPEN_KIND_SYNC:
        on_sync(bus, t_s);
        return;
    case ENDLESS_CANOPEN_KIND_RPDO1:
    case ENDLESS_CANOPEN_KIND_SDO_RX: {
        const int i = find_drive(bus, node);
        if (i < 0) {
            return; // a node this simulator does not hold (another simulator may)
        }
        if (node_fault(static_cast<size_t>(i), SimFaultKind::silent)) {
            return;
        }
        if (kind == ENDLESS_CANOPEN_KIND_RPDO1) {
            on_rpdo(static_cast<size_t>(i), frame);
        } else {
            on_sdo(static_cast<size_t>(i), frame);
        }
        return;
    }
    case ENDLESS_CANOPEN_KIND_TPDO1:
    case ENDLESS_CANOPEN_KIND_SDO_TX:
    case ENDLESS_CANOPEN_KIND_HEARTBEAT:
    case ENDLESS_CANOPEN_KIND_EMCY:
    case ENDLESS_CANOPEN_KIND_ERROR:
        return; // other drives' traffic (or our own echo): nothing for a drive to do
    default:
        ++stats_.unknown;
        return;
    }
}

void WinchSim::poll(double t_s)
{
    t_now_s_ = std::max(t_now_s_, t_s);
    if (!booted_) {
        booted_ = true;
        for (size_t i = 0; i < drives_.size(); ++i) {
            boot(i, t_now_s_);
        }
    }
    update_faults(-1, t_now_s_);
    while (!delayed_.empty() && delayed_.front().due_s <= t_now_s_) {
        out_.push_back(delayed_.front().frame);
        ++stats_.tx;
        delayed_.pop_front();
    }
    for (size_t i = 0; i < drives_.size(); ++i) {
        Drive &d = drives_[i];
        if (!d.booted || d.heartbeat_ms == 0) {
            continue;
        }
        if (t_now_s_ + 1e-9 >= d.next_heartbeat_s) {
            // a late poll sends one heartbeat, not a burst
            d.next_heartbeat_s = std::max(d.next_heartbeat_s + d.heartbeat_ms * 1e-3, t_now_s_);
            if (node_fault(i, SimFaultKind::heartbeat_stop)) {
                continue;
            }
            endless_can_frame_t f;
            if (endless_canopen_encode_heartbeat(d.cfg.node, d.nmt, &f) == ENDLESS_OK) {
                send_from(i, f);
            }
        }
    }
}

double WinchSim::next_due_s() const
{
    double t = std::numeric_limits<double>::infinity();
    if (!booted_) {
        return t_now_s_;
    }
    if (!delayed_.empty()) {
        t = delayed_.front().due_s;
    }
    for (const auto &d : drives_) {
        if (d.booted && d.heartbeat_ms != 0) {
            t = std::min(t, d.next_heartbeat_s);
        }
    }
    for (const auto &f : faults_) {
        if (!f.started && f.spec.cycle < 0 && first_sync_s_ >= 0.0) {
            t = std::min(t, first_sync_s_ + f.spec.at_s);
        } else if (f.active && f.spec.for_s >= 0.0) {
            t = std::min(t, f.started_s + f.spec.for_s);
        }
    }
    return t;
}

std::vector<SimOutFrame> WinchSim::take_output()
{
    std::vector<SimOutFrame> out;
    out.swap(out_);
    return out;
}

std::vector<std::string> WinchSim::take_log()
{
    std::vector<std::string> out;
    out.swap(log_);
    return out;
}

// ---- SocketCAN ------------------------------------------------------------------------------

#if defined(__linux__)

namespace {

double monotonic_s()
{
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Socket {
    int fd = -1;
    std::string name;
    bool err_write_failed = false;
    ~Socket()
    {
        if (fd >= 0) {
            close(fd);
        }
    }
};

void open_socket(Socket &s, const std::string &ifname)
{
    s.name = ifname;
    s.fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (s.fd < 0) {
        throw Error(ifname + ": cannot open a CAN socket: " + std::strerror(errno) +
                    (errno == EAFNOSUPPORT ? " (this kernel has no SocketCAN: use the HIL VM, scripts/hil-vm)" : ""));
    }
    if (ifname.size() >= IFNAMSIZ) {
        throw InputError("interface name '" + ifname + "' is too long");
    }
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, ifname.c_str(), ifname.size() + 1);
    if (ioctl(s.fd, SIOCGIFINDEX, &ifr) < 0) {
        throw Error("interface " + ifname + ": " + std::strerror(errno));
    }
    const int on = 1;
    setsockopt(s.fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on); // classic-only kernels: fine
    const can_err_mask_t err_mask = CAN_ERR_MASK;
    setsockopt(s.fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(s.fd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) < 0) {
        throw Error("bind " + ifname + ": " + std::strerror(errno));
    }
}

bool to_endless(const canfd_frame &in, ssize_t n, endless_can_frame_t &out)
{
    std::memset(&out, 0, sizeof out);
    if (n == static_cast<ssize_t>(CAN_MTU)) {
        if (in.len > 8) {
            return false;
        }
    } else if (n == static_cast<ssize_t>(CANFD_MTU)) {
        if (in.len > ENDLESS_CAN_MAX_DLEN) {
            return false;
        }
        out.flags |= ENDLESS_CAN_FLAG_FD;
        if (in.flags & CANFD_BRS) {
            out.flags |= ENDLESS_CAN_FLAG_BRS;
        }
    } else {
        return false;
    }
    if (in.can_id & CAN_ERR_FLAG) {
        out.flags |= ENDLESS_CAN_FLAG_ERR;
        out.id = in.can_id & CAN_ERR_MASK;
    } else {
        if (in.can_id & CAN_RTR_FLAG) {
            out.flags |= ENDLESS_CAN_FLAG_RTR;
        }
        out.id = in.can_id & ((in.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
    }
    out.len = in.len;
    std::memcpy(out.data, in.data, in.len);
    return true;
}

} // namespace

WinchSimStats run_winchsim(WinchSim &sim, const std::vector<std::string> &interfaces,
                           volatile int *stop, double duration_s, bool quiet)
{
    std::vector<Socket> socks(interfaces.size());
    for (size_t b = 0; b < interfaces.size(); ++b) {
        open_socket(socks[b], interfaces[b]);
    }
    const double t0 = monotonic_s();
    std::vector<pollfd> pfds(socks.size());
    for (size_t b = 0; b < socks.size(); ++b) {
        pfds[b] = pollfd{socks[b].fd, POLLIN, 0};
    }
    auto flush = [&]() {
        for (const auto &o : sim.take_output()) {
            Socket &s = socks[static_cast<size_t>(o.bus)];
            canfd_frame f{};
            size_t mtu = CAN_MTU;
            if (o.frame.flags & ENDLESS_CAN_FLAG_ERR) {
                f.can_id = CAN_ERR_FLAG | (o.frame.id & CAN_ERR_MASK);
            } else {
                f.can_id = o.frame.id & CAN_SFF_MASK;
                if (o.frame.flags & ENDLESS_CAN_FLAG_FD) {
                    mtu = CANFD_MTU;
                    f.flags = (o.frame.flags & ENDLESS_CAN_FLAG_BRS) ? CANFD_BRS : 0;
                }
            }
            f.len = o.frame.len;
            std::memcpy(f.data, o.frame.data, o.frame.len);
            if (write(s.fd, &f, mtu) != static_cast<ssize_t>(mtu)) {
                if ((o.frame.flags & ENDLESS_CAN_FLAG_ERR) && !s.err_write_failed) {
                    s.err_write_failed = true;
                    if (!quiet) {
                        std::fprintf(stderr, "winchsim: %s does not take error frames from user space (%s): not injected\n",
                                     s.name.c_str(), std::strerror(errno));
                    }
                }
                // ENOBUFS and friends: a drive whose frame got lost, as on a real bus
            }
        }
        for (const auto &line : sim.take_log()) {
            if (!quiet) {
                std::fprintf(stderr, "winchsim: %s\n", line.c_str());
            }
        }
    };
    sim.poll(monotonic_s());
    flush();
    while (!*stop) {
        const double now = monotonic_s();
        if (duration_s > 0.0 && now - t0 >= duration_s) {
            break;
        }
        double wait_s = std::min(sim.next_due_s() - now, 0.05);
        if (duration_s > 0.0) {
            wait_s = std::min(wait_s, t0 + duration_s - now);
        }
        const int timeout_ms = wait_s <= 0.0 ? 0 : static_cast<int>(std::ceil(wait_s * 1e3));
        const int n = ::poll(pfds.data(), pfds.size(), timeout_ms);
        if (n < 0 && errno != EINTR) {
            throw Error(std::string("poll: ") + std::strerror(errno));
        }
        for (size_t b = 0; n > 0 && b < socks.size(); ++b) {
            if (!(pfds[b].revents & POLLIN)) {
                continue;
            }
            for (int k = 0; k < 256; ++k) { // bounded drain per wake-up
                canfd_frame in{};
                const ssize_t got = read(socks[b].fd, &in, sizeof in);
                if (got < 0) {
                    break;
                }
                endless_can_frame_t f;
                if (to_endless(in, got, f)) {
                    sim.receive(static_cast<int>(b), f, monotonic_s());
                }
                flush();
            }
        }
        sim.poll(monotonic_s());
        flush();
    }
    return sim.stats();
}

#else

WinchSimStats run_winchsim(WinchSim &, const std::vector<std::string> &, volatile int *, double, bool)
{
    throw Error("winchsim: SocketCAN needs Linux");
}

#endif

} // namespace endless
