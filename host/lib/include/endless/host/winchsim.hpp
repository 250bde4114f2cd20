// Winch-drive simulator: CiA 402 drives as CANopen slaves (the drive side of
// docs/can-protocol.md), used by `endless winchsim` and the HIL scenarios (tests/system/hil/).
//
// WinchSim is the protocol and motion logic without sockets: frames go in through receive()
// with the time they arrived, time advances through poll(), and every frame the drives send
// comes out of take_output() with its bus. The SocketCAN loop (run_winchsim) is a thin layer
// on top; the unit tests (tests/host/test_winchsim.cpp) drive the class directly.
//
// Each simulated drive is the reference CiA 402 drive of the protocol library
// (endless/protocol/drive.h: NMT, heartbeat, SDO server, PDOs, the CSP lag model, EMCY, quick
// stop) with lag_s, the heartbeat period and the torque gain of WinchSimConfig. WinchSim adds
// the bus (routing by bus and node), the schedule of the injected faults (it sets the drive's
// hooks while a fault is active) and the bus-level faults (garbage, error frames).
//
// Injected faults (--fault SPEC, parse_winchsim_fault): see the grammar there.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "endless/host/cable_plant.hpp"

#include "endless/protocol/canopen.h"
#include "endless/protocol/drive.h"

namespace endless
{

// One simulated drive: where it sits and how its winch moves.
struct SimDriveConfig {
    int bus = 0;                      // index into WinchSimConfig::buses
    uint8_t node = 1;                 // CANopen node id 1..127, unique per bus
    double counts_per_m = 130379.7;   // encoder counts per metre of cable (gear * cpr / (2 pi r))
    double max_speed_mps = 1.0;       // cable speed limit, > 0
    double max_accel_mps2 = 5.0;      // > 0
    uint32_t rated_torque_mnm = 2000; // 0x6076 [mN m]
    uint8_t brake_mode = ENDLESS_DRIVE_BRAKE_AUTO; // who applies the brake (drive.h)
    uint16_t brake_engage_ms = 0;                  // from the command to a holding brake
    uint16_t brake_release_ms = 0;                 // from the command to an open brake
};

enum class SimFaultKind {
    heartbeat_stop, // the heartbeat producer stops (the drive otherwise runs on)
    emcy,           // EMCY with `code`, fault reaction, FAULT
    silent,         // the drive stops answering: no TPDO, heartbeat, SDO or EMCY
    late_tpdo,      // every TPDO1 goes out delay_ms after its SYNC
    frozen,         // the winch stops following its target (brakes to a stand, as a stalled
                    // motor); the drive reports and answers as usual, still enabled
    garbage,        // per SYNC on the bus: `count` frames endless does not use, or drive
                    // frames of the wrong length (seeded, reproducible)
    error_frames    // per SYNC on the bus: `count` error frames (where the interface allows)
};

// One injected fault. It starts at the first SYNC at or after `at_s` seconds counted from
// the first SYNC the simulator saw on any bus, or at the `cycle`-th SYNC (1-based) on its
// bus; it lasts `for_s` seconds (< 0: for ever). emcy happens once when it starts.
struct SimFault {
    SimFaultKind kind = SimFaultKind::emcy;
    int bus = -1;           // bus index; -1 = every bus (node faults: the node's buses)
    int node = 0;           // node id, 0 for the bus faults (garbage, error_frames)
    double at_s = -1.0;     // trigger time, or < 0 when cycle is used
    int64_t cycle = -1;     // trigger cycle, or < 0 when at_s is used
    double for_s = -1.0;    // duration [s], < 0 = for ever
    uint16_t code = 0x2310; // EMCY error code (0x2310: continuous over-current)
    double delay_ms = 0.0;  // late_tpdo
    int count = 2;          // garbage / error_frames per SYNC
    uint32_t seed = 1;      // garbage
    std::string text;       // the SPEC as given (messages)
};

// The robot behind the drives (optional, `endless winchsim --plant`): once per cycle (after
// the SYNC of the last bus) the simulator turns every drum's position into its cable's unstretched
// length with the plant's own conversion, l0 = (pos - home) / counts_per_m, solves the platform's
// equilibrium (CablePlant) and loads each drive with its cable's tension, load = f permille_per_n:
// the torque actual 0x6077 the drive reports is then the tension the cable carries (drive.h,
// "load"), where without a plant it echoes the master's feed-forward.
struct SimPlantConfig {
    std::vector<PlantCable> cables; // one per drive, in the order of WinchSimConfig::drives
    Eigen::Matrix<double, 6, 1> wrench = Eigen::Matrix<double, 6, 1>::Zero();
    PlantPose start;                    // first guess of the equilibrium
    std::vector<double> counts_per_m;   // per drive, > 0
    std::vector<double> home_cnt;       // per drive: the count at zero cable length
    std::vector<double> permille_per_n; // per drive: drum radius / gear / rated torque x 1000
};

// One equilibrium, after the SYNC of the last bus (once per control cycle).
struct SimPlantRow {
    double t_s = 0.0;
    std::vector<int32_t> target_cnt; // the target each drive stepped towards at its SYNC
    std::vector<double> pos_cnt;     // and position (the one the plant was solved for)
    PlantPose pose;
    std::vector<double> tension_n;
    PlantSolve solve;
};

struct WinchSimConfig {
    std::vector<std::string> buses; // interface names, by bus index
    std::vector<SimDriveConfig> drives;
    double lag_s = 0.01;                  // first-order lag of the position loop, > 0
    uint16_t heartbeat_ms = 50;           // 0x1017 at boot (0 = no heartbeat until written)
    double torque_permille_per_m = 1.0e4; // position loop stiffness (torque per following error)
    std::vector<SimFault> faults;
    std::optional<SimPlantConfig> plant;
};

// "KIND[:key=value,...]" with KIND heartbeat-stop | emcy | silent | late-tpdo | garbage |
// error-frames and keys node=N (required for the node faults), bus=B (a bus index or
// name), at=SECONDS or cycle=N (one of them, default at=0), for=SECONDS, code=0xHHHH
// (emcy), delay=MS (late-tpdo, default 20), count=N (garbage/error-frames, 1..64,
// default 2), seed=N (garbage). bus_names resolve bus=NAME. Throws InputError naming the
// SPEC and the part that is wrong.
SimFault parse_winchsim_fault(const std::string &spec, const std::vector<std::string> &bus_names);

// Validates a configuration: at least one bus and drive, unique (bus, node), node ids
// 1..127, positive finite limits, faults naming existing buses and nodes, a plant with one
// cable and a finite conversion per drive (its cables: CablePlant's checks). Throws
// InputError saying which entry is wrong.
void validate_winchsim_config(const WinchSimConfig &config);

// A frame the simulator sends, on its bus.
struct SimOutFrame {
    int bus = 0;
    endless_can_frame_t frame{};
};

// Counters of one run (reported by the CLI at exit).
struct WinchSimStats {
    uint64_t rx = 0;       // frames received
    uint64_t tx = 0;       // frames sent
    uint64_t syncs = 0;    // SYNC frames received (all buses)
    uint64_t rpdo_bad = 0; // RPDO1 frames of a wrong length or with a torque offset out of range
    uint64_t unknown = 0;  // frames of ids the drives do not use
    uint64_t faults_started = 0;
    uint64_t target_jumps = 0;      // RPDOs whose target differed from the drive's position by
                                    // more than 2 cycles at the speed limit while enabled
    uint64_t moved_braked = 0;      // SYNCs whose target moved against a closed (closing) brake
    uint64_t unbraked_off = 0;      // SYNCs with the power off, the brake open and a load
    uint64_t plant_solves = 0;      // equilibria solved (with a plant)
    uint64_t plant_unconverged = 0; // of them: not within the residual tolerance
};

class WinchSim
{
  public:
    // Throws InputError (validate_winchsim_config). t0_s: the start time (boot-up heartbeats
    // are sent at the first poll).
    explicit WinchSim(WinchSimConfig config, double t0_s = 0.0);

    // The drive's position before the first motion [counts] (the cable length times
    // counts_per_m at the start pose, docs/can-protocol.md); also its target. Start-up.
    void set_initial_position(size_t i, double pos_cnt);
    // A frame that arrived on `bus` at time t_s (monotonic seconds, non-decreasing).
    void receive(int bus, const endless_can_frame_t &frame, double t_s);
    // With a plant: the equilibrium for the drums' positions after the last bus's SYNC, if
    // one is due (receive does it first as well; the socket loop calls it once the drives'
    // answers are sent, so that it stays out of a SYNC's response time).
    void settle();
    // Advance time: heartbeats, delayed TPDOs and fault timers due at or before t_s.
    void poll(double t_s);
    // The earliest time something is due (heartbeat, delayed TPDO), for the socket loop's
    // poll timeout; +inf when nothing is scheduled.
    double next_due_s() const;
    // Frames to send, in order; the queue is emptied.
    std::vector<SimOutFrame> take_output();
    // One line per notable thing that happened (fault started/ended, EMCY sent, state
    // changes into fault), emptied by the call.
    std::vector<std::string> take_log();

    const WinchSimStats &stats() const { return stats_; }
    size_t drive_count() const { return drives_.size(); }
    // Observers for tests and the CLI summary.
    endless_cia402_state_t drive_state(size_t i) const { return drives_.at(i).c.cia; }
    uint8_t drive_nmt(size_t i) const { return drives_.at(i).c.nmt; }
    double drive_position_cnt(size_t i) const { return drives_.at(i).c.pos_cnt; }
    double drive_velocity_cnt_s(size_t i) const { return drives_.at(i).c.vel_cnt_s; }
    int32_t drive_target_cnt(size_t i) const { return drives_.at(i).c.target_cnt; }
    bool drive_brake_closed(size_t i) const { return endless_drive_brake_closed(&drives_.at(i).c); }
    const SimDriveConfig &drive_config(size_t i) const { return drives_.at(i).cfg; }
    bool fault_active(size_t k) const { return faults_.at(k).active; }
    // The plant (nullptr without one) and a receiver of its rows (once per cycle).
    const CablePlant *plant() const { return plant_.get(); }
    void set_plant_sink(std::function<void(const SimPlantRow &)> sink)
    {
        plant_sink_ = std::move(sink);
    }

  private:
    struct Drive {
        SimDriveConfig cfg;
        endless_drive_t c{};
        int32_t synced_target_cnt = 0; // the target of its last SYNC step
    };
    struct FaultState {
        SimFault spec;
        bool started = false;
        bool active = false;
        double started_s = 0.0;
    };
    int find_drive(int bus, uint8_t node) const;
    const FaultState *active_node_fault(size_t drive, SimFaultKind kind) const;
    void apply_hooks();
    void send(int bus, const endless_can_frame_t &f);
    // poll drive i to t_s, then hand it frame (if not null); its frames go out on its bus
    endless_status_t with_drive(size_t drive, const endless_can_frame_t *frame, double t_s);
    void on_sync(int bus, const endless_can_frame_t &frame, double t_s);
    void enter_fault(size_t drive, uint16_t code, const std::string &why);
    void update_faults(int sync_bus, double t_s);
    void bus_noise(int bus);
    std::string who(size_t drive) const;
    void log(const std::string &line);
    void solve_plant(double t_s, bool row);

    WinchSimConfig cfg_;
    std::vector<Drive> drives_;
    std::vector<FaultState> faults_;
    std::vector<int64_t> bus_syncs_;
    std::vector<SimOutFrame> out_;
    std::vector<std::string> log_;
    WinchSimStats stats_;
    double t_now_s_;
    double first_sync_s_ = -1.0;
    bool booted_ = false;
    uint32_t rng_ = 1;
    std::unique_ptr<CablePlant> plant_;
    std::function<void(const SimPlantRow &)> plant_sink_;
    bool plant_solved_ = false;
    bool plant_pending_ = false;
    double plant_pending_t_s_ = 0.0;
};

// The SocketCAN loop: one raw socket per bus (CAN FD frames accepted, error frames
// received and counted), the simulator fed with every frame, its output written back.
// Runs until *stop becomes non-zero (a signal handler sets it) or duration_s (> 0) passes.
// Writes the log lines to stderr unless quiet. Throws Error when a socket cannot be
// opened or bound (names the interface and the reason). Linux only.
WinchSimStats run_winchsim(WinchSim &sim, const std::vector<std::string> &interfaces,
                           volatile int *stop, double duration_s, bool quiet);

} // namespace endless
