// endless winchsim: CiA 402 winch drives on SocketCAN (host/lib winchsim.hpp).
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/winchsim.hpp"
#include "endless/image.h"
#include "endless/kinematics.h"

namespace endless::cli
{

namespace
{

const char k_usage[] =
    "usage: endless winchsim (--image ROBOT.img | --robot ROBOT.json) [OPTIONS]\n"
    "\n"
    "Simulates the robot's winch drives as CANopen / CiA 402 slaves on SocketCAN interfaces\n"
    "(vcan in the HIL tests): NMT, heartbeat, SDO server, CSP following on SYNC with the\n"
    "winch's speed and acceleration limits and a first-order lag, TPDO1, EMCY; injected\n"
    "faults. Runs until SIGTERM / SIGINT (or --duration), then prints one summary line.\n"
    "\n"
    "  --image FILE        robot image (endless pack): winches, bus map\n"
    "  --robot FILE        or the robot description (robots/*.json)\n"
    "  --can LIST          interfaces, comma-separated, for the robot's buses in their order\n"
    "                      (as endless-fw's --can; fewer: the first buses only), or BUS=IFACE\n"
    "                      items with BUS a bus name or index of the robot\n"
    "                      (default: every bus, on interfaces of the bus's name)\n"
    "  --nodes LIST        node ids to simulate on those buses: N, A-B, comma-separated\n"
    "                      (default: every node of the robot on them)\n"
    "  --start X,Y,Z[,YAW] platform pose the drives' positions start from [m, rad]\n"
    "                      (default: the centre of the frame box, yaw 0): the cable lengths\n"
    "                      there, over the pulleys and unstretched at f_min when the robot\n"
    "                      has them (docs/cable-model.md)\n"
    "  --fault SPEC        inject a fault (repeatable):\n"
    "                        heartbeat-stop:node=N | emcy:node=N[,code=0xHHHH] | silent:node=N\n"
    "                        | late-tpdo:node=N[,delay=MS] | frozen:node=N\n"
    "                        | garbage[:count=N,seed=N]\n"
    "                        | error-frames[:count=N]\n"
    "                      each with [,bus=B][,at=SECONDS | ,cycle=N][,for=SECONDS]; at= counts\n"
    "                      from the first SYNC, cycle= counts SYNCs on the bus (from 1)\n"
    "  --offsets LIST      each drive's count at zero cable length, one integer per cable\n"
    "                      of the robot in its order, |n| <= 2^30 (default 0 each): the\n"
    "                      un-homed drives a calibration (endless-fw --calibrate) references\n"
    "  --lag-ms MS         time constant of the position loop (default 10)\n"
    "  --heartbeat-ms MS   heartbeat period at boot, 0x1017 (default 50; 0 = off)\n"
    "  --plant ROBOT       the robot the drives move (robot file or image with elastic\n"
    "                      cables, ea_n): each SYNC the drums' counts give the unstretched\n"
    "                      lengths, the platform's static equilibrium the tensions, and each\n"
    "                      drive reports its cable's tension as torque actual 0x6077\n"
    "                      (docs/cable-model.md, \"The drives' own cable model\")\n"
    "  --plant-log FILE    CSV of each cycle's equilibrium: pose, targets, positions, tensions\n"
    "  --duration S        stop after S seconds (default: run until a signal)\n"
    "  --quiet             no log lines (the summary line stays)\n"
    "  --help              this text\n"
    "\n"
    "Exit status: 0 after a signal or --duration, 1 a socket failure, 2 bad input.\n";

volatile int g_winchsim_stop = 0;
extern "C" void winchsim_on_signal(int)
{
    g_winchsim_stop = 1;
}

std::vector<uint8_t> read_all(const std::string &path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        throw InputError(path + ": cannot open: " + std::strerror(errno));
    }
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(in),
                                std::istreambuf_iterator<char>());
}

// What the simulator needs of a robot, from an image or a robot file.
struct Source {
    std::vector<std::string> buses;
    struct W {
        int bus;
        int node;
        double counts_per_m, max_speed, max_accel, rated_torque_nm;
        Eigen::Vector3d base, platform;
        // the brake (image section 9, the robot file's winch.brake): the drive's brake model
        uint8_t brake_mode;
        uint16_t brake_engage_ms, brake_release_ms;
        double permille_per_n; // drive torque per cable force (docs/can-protocol.md)
    };
    std::vector<W> winches;
    Eigen::Vector3d frame_min, frame_max;
    endless_model_f64_t model{}; // anchors and pulleys (image section 11 / the robot file)
    std::vector<double> ea_n;    // per cable E A [N], 0 = rigid
    std::vector<double> f_min_n; // per cable
    Eigen::Matrix<double, 6, 1> wrench = Eigen::Matrix<double, 6, 1>::Zero();
};

// The unstretched cable lengths [m] at a pose (yaw about z): the core's pulley-aware length
// l, at f_min, l / (1 + f_min / EA) (docs/cable-model.md), what the drives hold before motion.
std::vector<double> start_lengths(const Source &s, const Eigen::Vector3d &r, double yaw)
{
    endless_data_f64_t data;
    endless_model_fault_t mf{};
    if (endless_data_init_f64(&s.model, &data, &mf) != ENDLESS_OK) {
        throw InputError("cables[" + std::to_string(mf.cable) +
                         "]: " + endless_model_field_str(mf.field) + " is invalid");
    }
    endless_pose_f64_t pose{};
    for (int k = 0; k < 3; k++) {
        pose.r[k] = r[k];
    }
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            pose.R[3 * a + b] = R(a, b);
        }
    }
    if (endless_ik_f64(&s.model, &pose, &data) != ENDLESS_OK) {
        throw InputError("--start: no cable lengths at this pose (a platform anchor on its base "
                         "anchor or inside its pulley)");
    }
    std::vector<double> out;
    for (int i = 0; i < s.model.m; i++) {
        const double ea = s.ea_n[static_cast<size_t>(i)];
        const double f = s.f_min_n[static_cast<size_t>(i)];
        out.push_back(ea > 0.0 ? data.length[i] / (1.0 + f / ea) : data.length[i]);
    }
    return out;
}

double counts_per_m(double cpr, double gear, double radius)
{
    return cpr * gear / (2.0 * M_PI * radius);
}

Source from_image(const std::string &path)
{
    const std::vector<uint8_t> buf = read_all(path);
    static endless_image_t img; // large; one per process
    endless_image_fault_t fault{};
    const endless_status_t st = endless_image_parse(buf.data(), buf.size(), &img, &fault);
    if (st != ENDLESS_OK) {
        std::string where = fault.field[0] ? std::string(" in ") + fault.field : std::string();
        throw InputError(path + ": robot image refused: " + endless_image_error_str(fault.reason) +
                         where + " (byte " + std::to_string(fault.offset) + ")");
    }
    Source s;
    for (unsigned b = 0; b < img.n_buses; ++b) {
        s.buses.emplace_back(img.buses[b].name);
    }
    for (unsigned i = 0; i < img.model.m; ++i) {
        const endless_image_winch_t &w = img.winch[i];
        s.winches.push_back(
            {w.bus, w.node, counts_per_m(w.encoder_counts_per_rev, w.gear_ratio, w.drum_radius_m),
             w.max_speed_mps, w.max_accel_mps2, w.rated_torque_nm,
             Eigen::Vector3d(img.model.base[i][0], img.model.base[i][1], img.model.base[i][2]),
             Eigen::Vector3d(img.model.platform[i][0], img.model.platform[i][1],
                             img.model.platform[i][2]),
             img.brake[i].mode, img.brake[i].engage_ms, img.brake[i].release_ms,
             w.drum_radius_m / w.gear_ratio / w.rated_torque_nm * 1000.0});
    }
    s.frame_min = Eigen::Vector3d(img.frame_min_m[0], img.frame_min_m[1], img.frame_min_m[2]);
    s.frame_max = Eigen::Vector3d(img.frame_max_m[0], img.frame_max_m[1], img.frame_max_m[2]);
    s.model = img.model;
    for (int k = 0; k < 6; ++k) {
        s.wrench[k] = img.wrench[k];
    }
    for (unsigned i = 0; i < img.model.m; ++i) {
        s.ea_n.push_back(img.ea_n[i]);
        s.f_min_n.push_back(img.model.f_min[i]);
    }
    return s;
}

Source from_robot(const std::string &path)
{
    const Robot r = load_robot(path);
    Source s;
    for (const auto &b : r.buses) {
        s.buses.push_back(b.name);
    }
    for (const auto &c : r.cables) {
        const Winch &w = c.winch;
        s.winches.push_back(
            {w.bus, w.node, counts_per_m(w.encoder_counts_per_rev, w.gear_ratio, w.drum_radius_m),
             w.max_speed_mps, w.max_accel_mps2, w.rated_torque_nm, c.base, c.platform,
             static_cast<uint8_t>(w.brake.mode), static_cast<uint16_t>(w.brake.engage_ms),
             static_cast<uint16_t>(w.brake.release_ms),
             w.drum_radius_m / w.gear_ratio / w.rated_torque_nm * 1000.0});
    }
    s.frame_min = r.frame.min;
    s.frame_max = r.frame.max;
    s.model = r.model();
    s.wrench = r.wrench;
    for (const auto &c : r.cables) {
        s.ea_n.push_back(c.ea_n);
        s.f_min_n.push_back(c.f_min);
    }
    return s;
}

std::set<int> parse_nodes(const std::string &text)
{
    std::set<int> out;
    for (const std::string &part : split(text, ',')) {
        const size_t dash = part.find('-');
        const std::string what = "--nodes '" + text + "'";
        int lo = 0, hi = 0;
        if (dash == std::string::npos) {
            lo = hi = static_cast<int>(parse_number(part, what));
        } else {
            lo = static_cast<int>(parse_number(part.substr(0, dash), what));
            hi = static_cast<int>(parse_number(part.substr(dash + 1), what));
        }
        if (lo < 1 || hi > 127 || lo > hi ||
            std::to_string(lo) + (dash == std::string::npos ? "" : "-" + std::to_string(hi)) !=
                part) {
            throw InputError(what + ": '" + part +
                             "' is not a node id 1..127 or a range A-B of them");
        }
        for (int n = lo; n <= hi; ++n) {
            out.insert(n);
        }
    }
    return out;
}

// The plant (--plant FILE): the physical robot behind the drives, from a robot file or an
// image of its own (it may differ from the one the drives and the firmware were given: the
// cable-model scenario hangs the cable model behind a plain image). Its drum conversion is
// its own; the home counts are the drives' (--offsets).
SimPlantConfig plant_config(const std::string &path, const Source &drives,
                            const WinchSimConfig &cfg, const std::vector<double> &offset,
                            const Eigen::Vector3d &start, double yaw)
{
    const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
    const Source p = json ? from_robot(path) : from_image(path);
    if (p.winches.size() != drives.winches.size() || cfg.drives.size() != drives.winches.size()) {
        throw InputError("--plant " + path + ": " + std::to_string(p.winches.size()) +
                         " cables, and " + std::to_string(cfg.drives.size()) + " of the " +
                         std::to_string(drives.winches.size()) +
                         " drives simulated: the plant needs every drive of its robot "
                         "(no --nodes, every bus in --can)");
    }
    SimPlantConfig pc;
    for (size_t i = 0; i < p.winches.size(); ++i) {
        const int k = static_cast<int>(i);
        PlantCable c;
        for (int a = 0; a < 3; ++a) {
            c.base[a] = p.model.base[k][a];
            c.platform[a] = p.model.platform[k][a];
            c.pulley_axis[a] = p.model.pulley_axis[k][a];
        }
        c.pulley = p.model.pulley[k] != 0u;
        c.pulley_radius_m = p.model.pulley_radius_m[k];
        c.ea_n = p.ea_n[i];
        if (!(c.ea_n > 0.0)) {
            throw InputError("--plant " + path + ": cable " + std::to_string(i + 1) +
                             " has no E A (ea_n): a plant needs elastic cables");
        }
        pc.cables.push_back(c);
        pc.counts_per_m.push_back(p.winches[i].counts_per_m);
        pc.home_cnt.push_back(offset[i]);
        pc.permille_per_n.push_back(p.winches[i].permille_per_n);
    }
    pc.wrench = p.wrench;
    pc.start.r = start;
    pc.start.q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    return pc;
}

// --plant-log FILE: one CSV row per equilibrium, held in memory as it is (about 400 bytes a
// row for 12 cables, 500 rows a second at Z12's rate) and formatted and written at the end
// to FILE.tmp, then renamed: neither number formatting nor file I/O while the drives answer
// the bus (in the HIL VM the simulator's CPU time counts against the real-time budget the
// firmware shares with it).
class PlantLog
{
  public:
    PlantLog(const std::string &path, size_t m) : path_(path), tmp_(path + ".tmp")
    {
        f_ = std::fopen(tmp_.c_str(), "w");
        if (f_ == nullptr) {
            throw InputError("--plant-log " + path + ": cannot write: " + std::strerror(errno));
        }
        std::fputs("t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,iterations,converged,residual_n,"
                   "residual_nm",
                   f_);
        for (const char *col : {"target_cnt_", "pos_cnt_", "tension_n_"}) {
            for (size_t i = 1; i <= m; ++i) {
                std::fprintf(f_, ",%s%zu", col, i);
            }
        }
        std::fputc('\n', f_);
    }
    PlantLog(const PlantLog &) = delete;
    PlantLog &operator=(const PlantLog &) = delete;
    ~PlantLog()
    {
        if (f_ != nullptr) {
            std::fclose(f_);
            std::remove(tmp_.c_str());
        }
    }
    void write(const SimPlantRow &r) { rows_.push_back(r); }
    void format(const SimPlantRow &r, std::string &out) const
    {
        // R = Rz(yaw) Ry(pitch) Rx(roll), as the telemetry's rpy_cmd_rad_*
        const Eigen::Matrix3d R = r.pose.q.toRotationMatrix();
        const double pitch = std::asin(std::max(-1.0, std::min(1.0, -R(2, 0))));
        const double roll = std::atan2(R(2, 1), R(2, 2)), yaw = std::atan2(R(1, 0), R(0, 0));
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.6f", r.t_s);
        out += buf;
        for (double v : {r.pose.r[0], r.pose.r[1], r.pose.r[2], roll, pitch, yaw}) {
            std::snprintf(buf, sizeof buf, ",%.9f", v);
            out += buf;
        }
        std::snprintf(buf, sizeof buf, ",%d,%d,%.3g,%.3g", r.solve.iterations,
                      r.solve.converged ? 1 : 0, r.solve.residual_n, r.solve.residual_nm);
        out += buf;
        for (int32_t t : r.target_cnt) {
            std::snprintf(buf, sizeof buf, ",%d", t);
            out += buf;
        }
        for (double p : r.pos_cnt) {
            std::snprintf(buf, sizeof buf, ",%.3f", p);
            out += buf;
        }
        for (double t : r.tension_n) {
            std::snprintf(buf, sizeof buf, ",%.6f", t);
            out += buf;
        }
        out += '\n';
    }
    void commit()
    {
        std::string text;
        for (const SimPlantRow &r : rows_) {
            format(r, text);
        }
        const bool ok = std::fwrite(text.data(), 1, text.size(), f_) == text.size();
        const bool closed = std::fclose(f_) == 0;
        f_ = nullptr;
        if (!ok || !closed || std::rename(tmp_.c_str(), path_.c_str()) != 0) {
            std::remove(tmp_.c_str());
            throw Error("--plant-log " + path_ + ": cannot write: " + std::strerror(errno));
        }
    }

  private:
    std::string path_, tmp_;
    std::FILE *f_ = nullptr;
    std::vector<SimPlantRow> rows_;
};

} // namespace

int cmd_winchsim(const std::vector<std::string> &argv_in)
{
    // --fault repeats: take those out before the common parser sees the rest
    std::vector<std::string> fault_specs, argv;
    for (size_t i = 0; i < argv_in.size(); ++i) {
        const std::string &a = argv_in[i];
        if (a == "--fault") {
            if (i + 1 >= argv_in.size()) {
                throw InputError("--fault needs a SPEC");
            }
            fault_specs.push_back(argv_in[++i]);
        } else if (a.rfind("--fault=", 0) == 0) {
            fault_specs.push_back(a.substr(8));
        } else {
            argv.push_back(a);
        }
    }
    const Args args(argv,
                    {"image", "robot", "can", "nodes", "start", "offsets", "lag-ms", "heartbeat-ms",
                     "duration", "plant", "plant-log"},
                    {"quiet", "help"});
    if (args.flag("help")) {
        std::fputs(k_usage, stdout);
        return 0;
    }
    args.require_positionals(0, "arguments");
    const auto image = args.get("image");
    const auto robot = args.get("robot");
    if (image.has_value() == robot.has_value()) {
        throw InputError("give exactly one of --image FILE and --robot FILE (try --help)");
    }
    const Source src = image ? from_image(*image) : from_robot(*robot);

    // buses: robot bus index -> interface
    std::vector<int> robot_bus;
    std::vector<std::string> ifaces;
    if (const auto can = args.get("can")) {
        const std::vector<std::string> items = split(*can, ',');
        const bool mapped = can->find('=') != std::string::npos;
        if (!mapped && items.size() > src.buses.size()) {
            throw InputError("--can '" + *can + "': " + std::to_string(items.size()) +
                             " interfaces for a robot with " + std::to_string(src.buses.size()) +
                             " bus" + (src.buses.size() == 1 ? "" : "es"));
        }
        for (size_t k = 0; k < items.size(); ++k) {
            const std::string &item = items[k];
            const size_t eq = item.find('=');
            if (mapped && eq == std::string::npos) {
                throw InputError(
                    "--can '" + *can +
                    "': give every item as BUS=IFACE, or only interfaces in bus order");
            }
            int index = mapped ? -1 : static_cast<int>(k);
            const std::string bus = mapped ? item.substr(0, eq) : src.buses[k];
            for (size_t b = 0; mapped && b < src.buses.size(); ++b) {
                if (src.buses[b] == bus || std::to_string(b) == bus) {
                    index = static_cast<int>(b);
                }
            }
            if (index < 0) {
                std::string known;
                for (const auto &b : src.buses) {
                    known += (known.empty() ? "" : ", ") + b;
                }
                throw InputError("--can '" + *can + "': the robot has no bus '" + bus +
                                 "' (it has " + known + ")");
            }
            const std::string iface = mapped ? item.substr(eq + 1) : item;
            if (iface.empty() || iface.size() > 15) {
                throw InputError("--can '" + *can + "': bad interface name '" + iface + "'");
            }
            for (int rb : robot_bus) {
                if (rb == index) {
                    throw InputError("--can '" + *can + "': bus '" + bus + "' given twice");
                }
            }
            robot_bus.push_back(index);
            ifaces.push_back(iface);
        }
    } else {
        for (size_t b = 0; b < src.buses.size(); ++b) {
            robot_bus.push_back(static_cast<int>(b));
            ifaces.push_back(src.buses[b]);
        }
    }
    std::set<int> nodes;
    if (const auto n = args.get("nodes")) {
        nodes = parse_nodes(*n);
    }

    Eigen::Vector3d start = 0.5 * (src.frame_min + src.frame_max);
    double yaw = 0.0;
    if (const auto s = args.get("start")) {
        const std::vector<std::string> parts = split(*s, ',');
        if (parts.size() != 3 && parts.size() != 4) {
            throw InputError("--start '" + *s + "': expected X,Y,Z or X,Y,Z,YAW");
        }
        for (int k = 0; k < 3; ++k) {
            start[k] = parse_number(parts[static_cast<size_t>(k)], "--start");
        }
        if (parts.size() == 4) {
            yaw = parse_angle(parts[3], "--start YAW", 4 * M_PI);
        }
        for (int k = 0; k < 3; ++k) {
            if (!(start[k] >= src.frame_min[k] && start[k] <= src.frame_max[k])) {
                throw InputError("--start " + short_value(*s) + ": " + "xyz"[k] + " = " +
                                 short_value(start[k]) + " m is outside the frame [" +
                                 short_value(src.frame_min[k]) + ", " +
                                 short_value(src.frame_max[k]) + "] m");
            }
        }
    }
    const std::vector<double> start_len = start_lengths(src, start, yaw);

    std::vector<double> offset(src.winches.size(), 0.0);
    if (const auto o = args.get("offsets")) {
        const std::vector<std::string> parts = split(*o, ',');
        if (parts.size() != src.winches.size()) {
            throw InputError("--offsets " + short_value(*o) + ": " + std::to_string(parts.size()) +
                             " values, the robot has " + std::to_string(src.winches.size()) +
                             " cables");
        }
        for (size_t k = 0; k < parts.size(); ++k) {
            const double v = parse_number(parts[k], "--offsets");
            if (v != std::floor(v) || std::fabs(v) > 1073741824.0) {
                throw InputError("--offsets: value " + std::to_string(k + 1) + " '" + parts[k] +
                                 "' is not an integer in -2^30..2^30");
            }
            offset[k] = v;
        }
    }
    WinchSimConfig cfg;
    cfg.buses = ifaces;
    std::vector<double> initial;
    for (size_t wi = 0; wi < src.winches.size(); ++wi) {
        const Source::W &w = src.winches[wi];
        int sim_bus = -1;
        for (size_t b = 0; b < robot_bus.size(); ++b) {
            if (robot_bus[b] == w.bus) {
                sim_bus = static_cast<int>(b);
            }
        }
        if (sim_bus < 0 || (!nodes.empty() && !nodes.count(w.node))) {
            continue;
        }
        SimDriveConfig d;
        d.bus = sim_bus;
        d.node = static_cast<uint8_t>(w.node);
        d.counts_per_m = w.counts_per_m;
        d.max_speed_mps = w.max_speed;
        d.max_accel_mps2 = w.max_accel;
        d.rated_torque_mnm = static_cast<uint32_t>(std::lround(w.rated_torque_nm * 1000.0));
        d.brake_mode = w.brake_mode;
        d.brake_engage_ms = w.brake_engage_ms;
        d.brake_release_ms = w.brake_release_ms;
        cfg.drives.push_back(d);
        initial.push_back(start_len[wi] * w.counts_per_m + offset[wi]);
    }
    for (int n : nodes) {
        bool found = false;
        for (const auto &d : cfg.drives) {
            found = found || d.node == n;
        }
        if (!found) {
            throw InputError("--nodes: the robot has no node " + std::to_string(n) +
                             " on the simulated buses");
        }
    }
    if (cfg.drives.empty()) {
        throw InputError("no drive of the robot matches --can and --nodes");
    }
    const double lag_ms = args.number("lag-ms", 10.0);
    if (!(lag_ms > 0.0) || lag_ms > 10000.0) {
        throw InputError("--lag-ms: expected a time constant in (0, 10000] ms");
    }
    cfg.lag_s = lag_ms * 1e-3;
    const int hb = args.integer("heartbeat-ms", 50);
    if (hb < 0 || hb > 65535) {
        throw InputError("--heartbeat-ms " + std::to_string(hb) + ": expected 0..65535");
    }
    cfg.heartbeat_ms = static_cast<uint16_t>(hb);
    const double duration = args.number("duration", 0.0);
    if (duration < 0.0) {
        throw InputError("--duration: expected a number of seconds >= 0");
    }
    for (const auto &spec : fault_specs) {
        cfg.faults.push_back(parse_winchsim_fault(spec, ifaces));
    }
    const bool quiet = args.flag("quiet");
    const auto plant_log = args.get("plant-log");
    if (const auto plant = args.get("plant")) {
        cfg.plant = plant_config(*plant, src, cfg, offset, start, yaw);
    } else if (plant_log) {
        throw InputError("--plant-log needs --plant ROBOT");
    }

    WinchSim sim(cfg);
    std::unique_ptr<PlantLog> plog;
    if (plant_log) {
        plog = std::make_unique<PlantLog>(*plant_log, sim.drive_count());
        sim.set_plant_sink([&plog](const SimPlantRow &r) { plog->write(r); });
    }
    for (size_t i = 0; i < initial.size(); ++i) {
        sim.set_initial_position(i, initial[i]);
    }
    struct sigaction sa {
    };
    sa.sa_handler = winchsim_on_signal;
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    if (!quiet) {
        std::string list;
        for (size_t b = 0; b < ifaces.size(); ++b) {
            list += (b ? ", " : "") + ifaces[b];
        }
        std::fprintf(stderr, "winchsim: %zu drives on %s, %zu faults\n", cfg.drives.size(),
                     list.c_str(), cfg.faults.size());
    }
    const WinchSimStats st = run_winchsim(sim, ifaces, &g_winchsim_stop, duration, quiet);
    size_t enabled = 0, faulted = 0, braked = 0;
    for (size_t i = 0; i < sim.drive_count(); ++i) {
        enabled += sim.drive_state(i) == ENDLESS_CIA402_OPERATION_ENABLED;
        faulted += sim.drive_state(i) == ENDLESS_CIA402_FAULT;
        braked += sim.drive_brake_closed(i);
    }
    std::printf(
        "winchsim: rx %llu tx %llu sync %llu bad-rpdo %llu target-jumps %llu faults %llu; "
        "drives %zu enabled %zu fault %zu; brakes closed %zu moved-braked %llu unbraked-off "
        "%llu\n",
        static_cast<unsigned long long>(st.rx), static_cast<unsigned long long>(st.tx),
        static_cast<unsigned long long>(st.syncs), static_cast<unsigned long long>(st.rpdo_bad),
        static_cast<unsigned long long>(st.target_jumps),
        static_cast<unsigned long long>(st.faults_started), sim.drive_count(), enabled, faulted,
        braked, static_cast<unsigned long long>(st.moved_braked),
        static_cast<unsigned long long>(st.unbraked_off));
    if (sim.plant() != nullptr) {
        const PlantPose &x = sim.plant()->pose();
        const Eigen::Matrix3d R = x.q.toRotationMatrix();
        std::printf("winchsim: plant solves %llu unconverged %llu; last pose %.6f,%.6f,%.6f m "
                    "yaw %.6f rad\n",
                    static_cast<unsigned long long>(st.plant_solves),
                    static_cast<unsigned long long>(st.plant_unconverged), x.r[0], x.r[1], x.r[2],
                    std::atan2(R(1, 0), R(0, 0)));
    }
    if (plog) {
        plog->commit();
    }
    std::fflush(stdout);
    return 0;
}

} // namespace endless::cli
