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

#if defined(ENDLESS_HOST_SOCKETCAN)
#include <poll.h>
#include <time.h>

#include "canframe.h"
#include "socketcan.h"
#endif

namespace endless
{

namespace
{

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

uint64_t to_us(double t_s)
{
    return t_s <= 0.0 ? 0u : static_cast<uint64_t>(std::llround(t_s * 1e6));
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
    } else if (kind == "frozen") {
        f.kind = SimFaultKind::frozen;
    } else if (kind == "garbage") {
        f.kind = SimFaultKind::garbage;
    } else if (kind == "error-frames") {
        f.kind = SimFaultKind::error_frames;
    } else {
        throw InputError(what + ": unknown fault '" + kind +
                         "' (expected heartbeat-stop, emcy, silent, late-tpdo, frozen, garbage or "
                         "error-frames)");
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
                f.node = static_cast<int>(
                    parse_int(val, kw, ENDLESS_CANOPEN_NODE_MIN, ENDLESS_CANOPEN_NODE_MAX));
            } else if (key == "bus") {
                auto it = std::find(bus_names.begin(), bus_names.end(), val);
                if (it != bus_names.end()) {
                    f.bus = static_cast<int>(it - bus_names.begin());
                } else {
                    f.bus =
                        static_cast<int>(parse_int(val, kw + " (a bus index or name)", 0,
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
        const std::string w = "drive " + std::to_string(i) + " (bus " + std::to_string(d.bus) +
                              ", node " + std::to_string(d.node) + ")";
        if (d.bus < 0 || d.bus >= static_cast<int>(c.buses.size())) {
            throw InputError(w + ": bus index out of range");
        }
        if (d.node < ENDLESS_CANOPEN_NODE_MIN || d.node > ENDLESS_CANOPEN_NODE_MAX) {
            throw InputError(w + ": node id must be 1..127");
        }
        if (!ids.insert({d.bus, d.node}).second) {
            throw InputError(w + ": node id used twice on that bus");
        }
        if (d.brake_mode > ENDLESS_DRIVE_BRAKE_OUTPUT) {
            throw InputError(w + ": brake mode must be 0 (the drive's), 1 (controlword) or 2 "
                                 "(0x60FE:1)");
        }
        for (double v : {d.counts_per_m, d.max_speed_mps, d.max_accel_mps2}) {
            if (!(v > 0.0) || !std::isfinite(v)) {
                throw InputError(
                    w + ": counts per metre, speed and acceleration limits must be finite and > 0");
            }
        }
    }
    if (c.plant) {
        const SimPlantConfig &p = *c.plant;
        const size_t n = c.drives.size();
        if (p.cables.size() != n || p.counts_per_m.size() != n || p.home_cnt.size() != n ||
            p.permille_per_n.size() != n) {
            throw InputError("plant: " + std::to_string(p.cables.size()) + " cables for " +
                             std::to_string(n) +
                             " drives (the plant needs every drive of its robot)");
        }
        for (size_t i = 0; i < n; ++i) {
            if (!(p.counts_per_m[i] > 0.0) || !std::isfinite(p.counts_per_m[i]) ||
                !std::isfinite(p.home_cnt[i]) || !(p.permille_per_n[i] > 0.0) ||
                !std::isfinite(p.permille_per_n[i])) {
                throw InputError("plant: cable " + std::to_string(i + 1) +
                                 ": counts per metre and per mille per newton must be finite "
                                 "and > 0, the home count finite");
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
                throw InputError(
                    w + ": no simulated drive has node " + std::to_string(f.node) +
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
        endless_drive_config_t c;
        endless_drive_config_default(&c, dc.node);
        c.counts_per_m = dc.counts_per_m;
        c.max_speed_mps = dc.max_speed_mps;
        c.max_accel_mps2 = dc.max_accel_mps2;
        c.rated_torque_mnm = dc.rated_torque_mnm;
        c.lag_s = cfg_.lag_s;
        c.heartbeat_ms = cfg_.heartbeat_ms;
        c.torque_permille_per_m = cfg_.torque_permille_per_m;
        c.brake_mode = dc.brake_mode;
        c.brake_engage_ms = dc.brake_engage_ms;
        c.brake_release_ms = dc.brake_release_ms;
        if (endless_drive_init(&d.c, &c, 0.0) != ENDLESS_OK) {
            throw InputError("drive (bus " + std::to_string(dc.bus) + ", node " +
                             std::to_string(dc.node) +
                             "): the reference drive refuses its configuration");
        }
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
    if (cfg_.plant) {
        plant_ =
            std::make_unique<CablePlant>(cfg_.plant->cables, cfg_.plant->wrench, cfg_.plant->start);
    }
}

void WinchSim::solve_plant(double t_s, bool row)
{
    const SimPlantConfig &p = *cfg_.plant;
    std::vector<double> l0(drives_.size());
    for (size_t i = 0; i < drives_.size(); ++i) {
        l0[i] = (drives_[i].c.pos_cnt - p.home_cnt[i]) / p.counts_per_m[i];
    }
    const PlantSolve st = plant_->solve(l0);
    ++stats_.plant_solves;
    if (!st.converged) {
        if (stats_.plant_unconverged == 0) {
            log("plant: no equilibrium within " + std::to_string(CablePlant::k_max_iterations) +
                " steps (residual " + short_value(st.residual_n) + " N, " +
                short_value(st.residual_nm) +
                " N m); the tensions of the best pose found load the drives");
        }
        ++stats_.plant_unconverged;
    }
    plant_solved_ = true;
    if (row && plant_sink_) {
        SimPlantRow r;
        r.t_s = t_s;
        for (const auto &d : drives_) {
            r.target_cnt.push_back(d.synced_target_cnt);
            r.pos_cnt.push_back(d.c.pos_cnt);
        }
        r.pose = plant_->pose();
        r.tension_n = plant_->tension_n();
        r.solve = st;
        plant_sink_(r);
    }
}

void WinchSim::set_initial_position(size_t i, double pos_cnt)
{
    Drive &d = drives_.at(i);
    d.c.pos_cnt = pos_cnt;
    d.c.target_cnt = static_cast<int32_t>(std::lround(pos_cnt));
    plant_solved_ = false;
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

void WinchSim::apply_hooks()
{
    for (size_t i = 0; i < drives_.size(); ++i) {
        endless_drive_faults_t &h = drives_[i].c.fault;
        h.silent = active_node_fault(i, SimFaultKind::silent) != nullptr;
        h.heartbeat_stop = active_node_fault(i, SimFaultKind::heartbeat_stop) != nullptr;
        h.frozen = active_node_fault(i, SimFaultKind::frozen) != nullptr;
        const FaultState *late = active_node_fault(i, SimFaultKind::late_tpdo);
        h.late_tpdo_us =
            late != nullptr ? static_cast<uint32_t>(std::llround(late->spec.delay_ms * 1e3)) : 0u;
    }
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

std::string WinchSim::who(size_t i) const
{
    const Drive &d = drives_[i];
    return "bus " + cfg_.buses[static_cast<size_t>(d.cfg.bus)] + " node " +
           std::to_string(d.cfg.node);
}

endless_status_t WinchSim::with_drive(size_t i, const endless_can_frame_t *frame, double t_s)
{
    Drive &d = drives_[i];
    endless_can_frame_t buf[ENDLESS_DRIVE_LATE_MAX + 2];
    endless_drive_tx_t tx{buf, ENDLESS_DRIVE_LATE_MAX + 2, 0};
    const endless_drive_stats_t before = d.c.stats;
    if (plant_) {
        if (!plant_solved_) {
            solve_plant(t_s, false);
        }
        d.c.load_permille = plant_->tension_n()[i] * cfg_.plant->permille_per_n[i];
    } else {
        // the cable carries the force the master's feed-forward asks for, and a cable only
        // pulls: a feed-forward of the wrong sign leaves a following error (drive.h, "load")
        d.c.load_permille = std::fabs(static_cast<double>(d.c.torque_offset_permille));
    }
    endless_status_t st = endless_drive_poll(&d.c, to_us(t_s), &tx);
    if (frame != nullptr && st == ENDLESS_OK) {
        st = endless_drive_receive(&d.c, frame, to_us(t_s), &tx);
    }
    for (uint32_t k = 0; k < tx.n; ++k) {
        send(d.cfg.bus, buf[k]);
    }
    stats_.rpdo_bad += d.c.stats.rpdo_bad - before.rpdo_bad;
    stats_.target_jumps += d.c.stats.target_jumps - before.target_jumps;
    stats_.moved_braked += d.c.stats.moved_braked - before.moved_braked;
    stats_.unbraked_off += d.c.stats.unbraked_off - before.unbraked_off;
    if (d.c.stats.fault_resets != before.fault_resets) {
        log(who(i) + ": fault reset");
    }
    return st;
}

void WinchSim::enter_fault(size_t i, uint16_t code, const std::string &why)
{
    Drive &d = drives_[i];
    endless_can_frame_t buf[1];
    endless_drive_tx_t tx{buf, 1, 0};
    if (endless_drive_emcy(&d.c, code, &tx) == ENDLESS_OK && tx.n == 1) {
        send(d.cfg.bus, buf[0]);
    }
    log(who(i) + ": EMCY " + hex(code, 4) + ", fault (" + why + ")");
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
                    static const uint32_t k_unused[] = {0x07Fu, 0x100u, 0x2FFu, 0x3A5u,
                                                        0x47Eu, 0x555u, 0x6FFu, 0x7EFu};
                    f.id = k_unused[(r >> 8) % 8];
                    f.len = static_cast<uint8_t>((r >> 12) % 9);
                } else {
                    std::vector<size_t> on_bus;
                    for (size_t i = 0; i < drives_.size(); ++i) {
                        if (drives_[i].cfg.bus == bus) {
                            on_bus.push_back(i);
                        }
                    }
                    const uint8_t node =
                        on_bus.empty() ? 1 : drives_[on_bus[(r >> 8) % on_bus.size()]].cfg.node;
                    switch ((r >> 12) % 3) {
                    case 0:
                        f.id = ENDLESS_CANOPEN_ID_TPDO1 + node;
                        f.len = 3;
                        break;
                    case 1:
                        f.id = ENDLESS_CANOPEN_ID_HEARTBEAT + node;
                        f.len = 0;
                        break;
                    default:
                        f.id = ENDLESS_CANOPEN_ID_EMCY + node;
                        f.len = 2;
                        break;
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
                    if (drives_[i].cfg.node == s.node &&
                        (s.bus < 0 || drives_[i].cfg.bus == s.bus)) {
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
    apply_hooks();
}

void WinchSim::on_sync(int bus, const endless_can_frame_t &frame, double t_s)
{
    ++stats_.syncs;
    if (first_sync_s_ < 0.0) {
        first_sync_s_ = t_s;
    }
    ++bus_syncs_[static_cast<size_t>(bus)];
    update_faults(bus, t_s);
    for (size_t i = 0; i < drives_.size(); ++i) {
        if (drives_[i].cfg.bus == bus) {
            drives_[i].synced_target_cnt = drives_[i].c.target_cnt;
            with_drive(i, &frame, t_s);
        }
    }
    if (plant_ && bus + 1 == static_cast<int>(cfg_.buses.size())) {
        // the drums moved: the platform settles before the next cycle's steps read the
        // tensions (settle(), once the drives' answers to this SYNC are out)
        plant_pending_ = true;
        plant_pending_t_s_ = t_s;
    }
    bus_noise(bus);
}

void WinchSim::settle()
{
    if (plant_pending_) {
        plant_pending_ = false;
        solve_plant(plant_pending_t_s_, true);
    }
}

void WinchSim::receive(int bus, const endless_can_frame_t &frame, double t_s)
{
    settle();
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
    case ENDLESS_CANOPEN_KIND_NMT: {
        bool bad = false;
        for (size_t i = 0; i < drives_.size(); ++i) {
            if (drives_[i].cfg.bus == bus) { // a silent drive's hook ignores it
                bad = with_drive(i, &frame, t_now_s_) == ENDLESS_E_RANGE || bad;
            }
        }
        uint8_t cmd = 0, target = 0;
        if (bad || endless_canopen_decode_nmt(&frame, &cmd, &target) != ENDLESS_OK) {
            ++stats_.unknown;
        }
        return;
    }
    case ENDLESS_CANOPEN_KIND_SYNC: on_sync(bus, frame, t_now_s_); return;
    case ENDLESS_CANOPEN_KIND_RPDO1:
    case ENDLESS_CANOPEN_KIND_SDO_RX: {
        const int i = find_drive(bus, node);
        if (i < 0) {
            return; // a node this simulator does not hold (another simulator may)
        }
        const endless_status_t st = with_drive(static_cast<size_t>(i), &frame, t_now_s_);
        if (st == ENDLESS_E_RANGE && kind == ENDLESS_CANOPEN_KIND_SDO_RX) {
            ++stats_.unknown;
        }
        return;
    }
    case ENDLESS_CANOPEN_KIND_TPDO1:
    case ENDLESS_CANOPEN_KIND_SDO_TX:
    case ENDLESS_CANOPEN_KIND_HEARTBEAT:
    case ENDLESS_CANOPEN_KIND_EMCY:
    case ENDLESS_CANOPEN_KIND_ERROR:
        return; // other drives' traffic (or our own echo): nothing for a drive to do
    default: ++stats_.unknown; return;
    }
}

void WinchSim::poll(double t_s)
{
    t_now_s_ = std::max(t_now_s_, t_s);
    if (!booted_) {
        booted_ = true;
        for (size_t i = 0; i < drives_.size(); ++i) {
            with_drive(i, nullptr, t_now_s_); // boot-up heartbeat
        }
    }
    update_faults(-1, t_now_s_);
    for (size_t i = 0; i < drives_.size(); ++i) {
        with_drive(i, nullptr, t_now_s_); // held-back TPDOs, heartbeats
    }
}

double WinchSim::next_due_s() const
{
    double t = std::numeric_limits<double>::infinity();
    if (!booted_) {
        return t_now_s_;
    }
    for (const auto &d : drives_) {
        const uint64_t due = endless_drive_next_due_us(&d.c);
        if (due != UINT64_MAX) {
            t = std::min(t, static_cast<double>(due) * 1e-6);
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

#if defined(ENDLESS_HOST_SOCKETCAN)

namespace
{

double monotonic_s()
{
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// One bus: the SocketCAN adapter of the firmware's Linux port, without a node filter.
struct Socket {
    endless_socketcan_t s{};
    bool err_write_failed = false;
    Socket() { s.fd = -1; }
    Socket(const Socket &) = delete;
    Socket &operator=(const Socket &) = delete;
    ~Socket() { endless_socketcan_close(&s); }
};

void open_socket(Socket &sock, const std::string &ifname)
{
    if (ifname.empty() || ifname.size() >= IFNAMSIZ) {
        throw InputError("interface name '" + ifname + "' is empty or too long");
    }
    int err = 0;
    if (endless_socketcan_open(&sock.s, ifname.c_str(), nullptr, 0, 0, &err) != ENDLESS_OK) {
        throw Error(ifname + ": cannot open a CAN socket: " + std::strerror(err) +
                    (err == EAFNOSUPPORT
                         ? " (this kernel has no SocketCAN: use the HIL VM, scripts/hil-vm)"
                         : ""));
    }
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
        pfds[b] = pollfd{socks[b].s.fd, POLLIN, 0};
    }
    auto flush = [&]() {
        for (const auto &o : sim.take_output()) {
            Socket &s = socks[static_cast<size_t>(o.bus)];
            canfd_frame f{};
            int fd = 0, again = 0;
            if (endless_port_frame_to_linux(&o.frame, &f, &fd) != ENDLESS_OK) {
                continue;
            }
            if (endless_socketcan_send(&s.s, &f, fd, &again) != ENDLESS_OK) {
                if ((o.frame.flags & ENDLESS_CAN_FLAG_ERR) && !again && !s.err_write_failed) {
                    s.err_write_failed = true;
                    if (!quiet) {
                        std::fprintf(stderr,
                                     "winchsim: %s does not take error frames from user space "
                                     "(%s): not injected\n",
                                     s.s.name,
                                     std::strerror(static_cast<int>(s.s.stats.last_errno)));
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
            // POLLERR: an interface set down (ENETDOWN) reports its error until a read takes
            // it; not reading it would make this loop spin (the lost-bus HIL scenario)
            if (!(pfds[b].revents & (POLLIN | POLLERR))) {
                continue;
            }
            for (int k = 0; k < 256; ++k) { // bounded drain per wake-up
                canfd_frame in{};
                int fd = 0, got = 0;
                const endless_status_t st = endless_socketcan_recv(&socks[b].s, &in, &fd, &got);
                if (st != ENDLESS_OK || !got) {
                    break;
                }
                endless_can_frame_t f;
                if (got && endless_port_frame_from_linux(&in, fd, &f) == ENDLESS_OK) {
                    sim.receive(static_cast<int>(b), f, monotonic_s());
                }
                flush();
                sim.settle(); // after the answers went out: not in a SYNC's response time
            }
        }
        sim.poll(monotonic_s());
        flush();
    }
    return sim.stats();
}

#else

WinchSimStats run_winchsim(WinchSim &, const std::vector<std::string> &, volatile int *, double,
                           bool)
{
    throw Error("winchsim: SocketCAN needs Linux (this build has no endless_fw_socketcan)");
}

#endif

} // namespace endless
