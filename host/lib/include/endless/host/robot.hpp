// Robot description (robots/*.json): loader, writer, parametric generators.
//
// Format (docs/robot-format.md): one JSON object
//   { "name": str, "cables": [ { "base": [x,y,z], "platform": [x,y,z], "f_min": N, "f_max": N,
//       "pulley": { "axis": [x,y,z] unit, "radius_m": [0.001, 1] }   (optional)
//       "ea_n": [1, 1e9]                                              (optional, E A [N])
//       "mass_per_m_kg": (0, 10]                                      (optional, kg/m)
//       "winch": { "bus": int, "node": 1..127, "drum_radius_m": >0, "gear_ratio": >0,
//                  "encoder_counts_per_rev": int>0, "rated_torque_nm": >0,
//                  "max_speed_mps": >0, "max_accel_mps2": >0,
//                  "drive": { ... }  (optional: the drive profile, docs/robot-format.md),
//                  "brake": { ... }, "force_monitor": { ... }  (optional: image section 9) } }, ...
//                  ],
//     "platform": { "mass_kg": >=0, "com": [x,y,z] },
//     "wrench": [fx,fy,fz,mx,my,mz]            (optional, default zero: the paper's choice)
//     "frame": { "min": [x,y,z], "max": [x,y,z] },
//     "cable_diameter_m": >=0                  (optional, default 0.004)
//     "buses": [ { "name": str, "bitrate": int, "fd": bool,
//                  "fd_data_bitrate": int (optional, FD buses, >= bitrate) } ],
//     "control": { "rate_hz": >0, "max_cable_speed_mps": >0, "tracking_tolerance_m": >0,
//                  "heartbeat_timeout_ms": >0, "bus_load_limit": (0,1] } }
// Every field is required unless marked optional; unknown fields are errors. Geometry is
// checked with the C core (endless_model_validate_f64): 7..ENDLESS_MAX_CABLES cables, finite
// values, 0 <= f_min < f_max, no duplicate cable. Nothing is half-loaded: a load either
// returns a complete Robot or throws InputError naming file, JSON path, expected and found.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "endless/model.h"

namespace endless
{

// One extra SDO write of a drive profile (a vendor object).
struct DriveSdo {
    uint16_t index = 0;
    uint8_t subindex = 0;
    uint8_t size = 4; // bytes: 1, 2 or 4
    uint32_t value = 0;
    bool operator==(const DriveSdo &o) const
    {
        return index == o.index && subindex == o.subindex && size == o.size && value == o.value;
    }
};

// The drive of a winch as the firmware's start-up configures and checks it (image section 8).
// The default (every field as constructed) is what a robot file without "drive" gets.
struct DriveProfile {
    bool check_identity = false; // vendor id and product code compared with 0x1018:01/02
    uint32_t vendor_id = 0;
    uint32_t product_code = 0;
    bool check_revision = false; // 0x1018:03
    uint32_t revision = 0;
    bool check_serial = false; // 0x1018:04
    uint32_t serial = 0;
    bool reverse_position = false; // counts grow as the cable reels in
    bool reverse_torque = false;   // positive torque reels the cable in
    int rpdo_type = 1;             // RPDO1 transmission type 1..240
    int tpdo_type = 1;             // TPDO1 transmission type 1..240
    int32_t home_cnt = 0;          // the drive's count at zero cable length
    std::vector<DriveSdo> sdo;     // at most 8, written after the start-up objects
    bool is_default() const;
};

// The holding brake of a winch (image section 9). The default: the drive manages it.
struct Brake {
    enum class Mode {
        drive,
        controlword,
        output
    }; // who applies it: the drive, controlword
       // bit 14, or 0x60FE:1 bit 0
    Mode mode = Mode::drive;
    int engage_ms = 0;  // from the command to a holding brake, 0..2000; 0 with Mode::drive
    int release_ms = 0; // from the command to an open brake, 0..2000; 0 with Mode::drive
    bool is_default() const { return mode == Mode::drive && engage_ms == 0 && release_ms == 0; }
};

// The measured-force monitor of a cable (image section 9); not given: the firmware's defaults
// (ENDLESS_IMAGE_FM_DEFAULT_*). Given: every field set (a field the file leaves out gets its
// default value).
struct ForceMonitor {
    bool given = false;
    double slack_margin_n = 0.0;    // slack below f_min - margin: [0, f_min]
    double overload_margin_n = 0.0; // overload above f_max + margin: [0, f_max]
    double filter_ms = 0.0;         // low-pass time constant: [1000 / rate_hz, 1000]
};

struct Winch {
    int bus = 0;  // index into Robot::buses
    int node = 1; // CANopen node id 1..127, unique per bus
    double drum_radius_m = 0.05;
    double gear_ratio = 10.0;
    int32_t encoder_counts_per_rev = 4096;
    double rated_torque_nm = 2.0;
    double max_speed_mps = 1.0;
    double max_accel_mps2 = 5.0;
    DriveProfile drive;
    Brake brake;
    ForceMonitor force_monitor;
};

struct Cable {
    Eigen::Vector3d base = Eigen::Vector3d::Zero();     // a_i, world frame [m]
    Eigen::Vector3d platform = Eigen::Vector3d::Zero(); // b_i, platform frame [m]
    double f_min = 1.0;                                 // [N]
    double f_max = 10.0;                                // [N]
    Winch winch;
    // optional swivelling pulley at the base anchor (docs/cable-model.md)
    bool pulley = false;
    Eigen::Vector3d pulley_axis = Eigen::Vector3d::UnitZ(); // unit, world, a_i to the winch
    double pulley_radius_m = 0.0;
    double ea_n = 0.0;          // axial stiffness E A [N]; 0: rigid (absent in the file)
    double mass_per_m_kg = 0.0; // [kg/m]; 0: massless (absent in the file), no sag
};

struct CanBus {
    std::string name = "can0";
    int bitrate = 1000000;
    bool fd = false;
    int fd_data_bitrate = 0; // FD data phase [bit/s]; 0 = the nominal bitrate
};

struct Control {
    double rate_hz = 500.0; // 4 drives per 1 Mbit/s bus: (8 x 135 + 55) bit x 500 Hz = 57 %
    double max_cable_speed_mps = 0.5;
    double tracking_tolerance_m = 0.01;
    double heartbeat_timeout_ms = 100.0;
    double bus_load_limit = 0.7;
};

struct Box {
    Eigen::Vector3d min = Eigen::Vector3d::Zero();
    Eigen::Vector3d max = Eigen::Vector3d::Zero();
    double volume() const;
    bool contains(const Eigen::Vector3d &p) const;
};

using Wrench = Eigen::Matrix<double, 6, 1>;

struct Robot {
    std::string name;
    std::vector<Cable> cables;
    double platform_mass_kg = 0.0;
    Eigen::Vector3d platform_com = Eigen::Vector3d::Zero();
    Wrench wrench = Wrench::Zero(); // applied wrench (force, torque about the platform origin)
    Box frame;
    double cable_diameter_m = 0.004;
    std::vector<CanBus> buses;
    Control control;

    // The C core's model (throws InputError naming the cable and field when the core's
    // validation fails).
    endless_model_f64_t model() const;
    // Same force limits for every cable.
    void set_force_limits(double f_min, double f_max);
};

// A robot name is 1 to 31 printable ASCII characters (what a robot image holds); throws
// InputError("WHAT: expected ..., found ...") with the name shortened and escaped.
void check_robot_name(const std::string &name, const std::string &what);

// Load and validate; throws InputError("PATH: JSON.PATH: expected ..., found ...").
Robot load_robot(const std::string &path);
// Parse from a string; `source` names it in messages.
Robot parse_robot(const std::string &json_text, const std::string &source);
// Serialise (round-trips through parse_robot).
std::string robot_to_json(const Robot &robot);
// Write atomically (temporary file, then rename); throws Error on I/O failure.
void save_robot(const Robot &robot, const std::string &path);

// The families of the paper's Table 1. Winches on ceil(m / 4) buses named can0, can1, ...
// at 1 Mbit/s, four drives per bus, nodes 1..4; frame = bounding box of the base anchors.
struct ZParams {
    double rB = 2.0, rP = 0.3, HB = 3.0, hB = 2.0, HP = 0.5, hP = 0.3;
    double f_min = 1.0, f_max = 10.0;
};
Robot make_z9(const ZParams &p);
Robot make_z12(const ZParams &p);
// A classic 8-cable spatial robot of crossed type (base on the corners of a 4 x 4 x 3 m
// frame, platform a 0.2 m cube); same geometry as tests/support/robots.c.
Robot make_cube8(double f_min = 1.0, double f_max = 10.0);
// The generators' bus layout (ceil(m / 4) buses can0.., four drives per bus, nodes 1..4) and
// frame (the bounding box of the base anchors); also used by the design families (design.hpp).
void assign_buses(Robot &r);
void frame_from_base(Robot &r);

} // namespace endless
