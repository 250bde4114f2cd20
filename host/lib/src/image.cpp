// The host's wrappers of the C robot image writer and parser (endless/image.h,
// docs/robot-image.md).
#include "endless/host/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "endless/host/error.hpp"

namespace endless
{

namespace
{

constexpr double k_pi = 3.14159265358979323846;

// the C writer's map: origin at the centre of cell (0, 0, 0), bits packed from the cells
void fill_map(endless_image_map_t &m, std::vector<uint8_t> &bits, const Robot &robot,
              const ImageMaps &maps, const std::vector<unsigned char> &cells)
{
    for (int a = 0; a < 3; a++) {
        m.origin_m[a] = robot.frame.min[a] + 0.5 * maps.cell;
    }
    m.cell_m = maps.cell;
    m.nx = static_cast<uint16_t>(maps.dims.x());
    m.ny = static_cast<uint16_t>(maps.dims.y());
    m.nz = static_cast<uint16_t>(maps.dims.z());
    bits.assign((cells.size() + 7) / 8, 0);
    if (endless_image_bits_from_cells(cells.data(), cells.size(), bits.data(), bits.size()) !=
        ENDLESS_OK) {
        throw Error("maps: cannot pack the map bits");
    }
    m.bits = bits.data();
}

void copy_name(char *dst, size_t cap, const std::string &s)
{
    std::memset(dst, 0, cap);
    std::memcpy(dst, s.data(), std::min(s.size(), cap - 1));
}

} // namespace

endless_image_orientation_t image_orientation(const OrientationSet &set)
{
    endless_image_orientation_t o{};
    for (int a = 0; a < 3; a++) {
        o.n[a] = 1;
    }
    const std::string &spec = set.spec;
    const std::string what = "orientation '" + spec + "'";
    auto count16 = [&](long n) {
        if (n < 1 || n > 65535) {
            throw InputError(what + ": a robot image holds at most 65535 angles per axis");
        }
        return static_cast<uint16_t>(n);
    };
    if (spec == "constant") {
        // identity
    } else if (spec.rfind("yaw:", 0) == 0) {
        o.min_rad[2] = -k_pi;
        o.max_rad[2] = k_pi;
        o.n[2] = count16(static_cast<long>(set.items.size()));
        o.full_turn[2] = 1;
    } else if (spec.rfind("rpy:", 0) == 0) {
        if (set.items.size() != 1) {
            throw InputError(what + ": expected one orientation");
        }
        const Orientation &q = set.items[0];
        const double v[3] = {q.roll, q.pitch, q.yaw};
        for (int a = 0; a < 3; a++) {
            o.min_rad[a] = o.max_rad[a] = v[a];
        }
    } else if (spec.rfind("range:", 0) == 0) {
        std::stringstream ss(spec.substr(6));
        std::string part;
        while (std::getline(ss, part, ',')) {
            const size_t eq = part.find('=');
            const std::string axis = part.substr(0, eq);
            const int a = axis == "roll" ? 0 : axis == "pitch" ? 1 : 2;
            double lo = 0, hi = 0;
            long n = 0;
            if (std::sscanf(part.c_str() + eq + 1, "%lf:%lf:%ld", &lo, &hi, &n) != 3) {
                throw InputError(what + ": cannot read '" + part + "'");
            }
            o.min_rad[a] = lo;
            o.max_rad[a] = n == 1 ? lo : hi;
            o.n[a] = count16(n);
        }
    } else {
        throw InputError(what + ": not an orientation set a robot image can hold");
    }
    // the firmware expands the set with endless_image_orientation_at: it must be the host's
    const size_t total = static_cast<size_t>(o.n[0]) * o.n[1] * o.n[2];
    if (total != set.items.size()) {
        throw InputError(what + ": the image's description gives " + std::to_string(total) +
                         " orientations, the set has " + std::to_string(set.items.size()));
    }
    for (size_t k = 0; k < total; k++) {
        double rpy[3];
        if (endless_image_orientation_at(&o, static_cast<uint32_t>(k), rpy) != ENDLESS_OK ||
            rpy[0] != set.items[k].roll || rpy[1] != set.items[k].pitch ||
            rpy[2] != set.items[k].yaw) {
            throw InputError(what + ": orientation " + std::to_string(k) +
                             " differs from the image's description of the set");
        }
    }
    return o;
}

void check_image_limits(const Robot &robot)
{
    if (robot.name.empty() || robot.name.size() > 31) {
        throw InputError("robot name '" + robot.name + "': a robot image holds 1 to 31 characters");
    }
    if (robot.buses.empty() || robot.buses.size() > ENDLESS_IMAGE_MAX_BUSES) {
        throw InputError("buses: a robot image holds 1 to " +
                         std::to_string(ENDLESS_IMAGE_MAX_BUSES) + " buses, found " +
                         std::to_string(robot.buses.size()));
    }
    for (const auto &b : robot.buses) {
        if (b.name.empty() || b.name.size() >= ENDLESS_IMAGE_BUS_NAME_LEN) {
            throw InputError("bus name '" + b.name + "': a robot image holds 1 to 15 characters");
        }
    }
}

std::string encode_image(const Robot &robot, const OrientationSet &set, const ImageMaps &maps)
{
    const endless_image_orientation_t orient = image_orientation(set);
    check_image_limits(robot);
    const size_t cells = static_cast<size_t>(maps.dims.x()) * maps.dims.y() * maps.dims.z();
    if ((maps.dims.array() < 1).any() || (maps.dims.array() > 65535).any() ||
        maps.workspace.size() != cells || maps.free.size() != cells) {
        throw InputError("maps: dimensions and cell counts do not match");
    }
    (void)robot.model(); // throws InputError naming the cable

    // the image's view of the robot, serialised by the C writer (endless_image_write)
    endless_image_t img{};
    copy_name(img.robot_name, sizeof img.robot_name, robot.name);
    img.model.m = static_cast<uint8_t>(robot.cables.size());
    for (size_t i = 0; i < robot.cables.size(); i++) {
        const Cable &c = robot.cables[i];
        for (int a = 0; a < 3; a++) {
            img.model.base[i][a] = c.base[a];
            img.model.platform[i][a] = c.platform[a];
        }
        img.model.f_min[i] = c.f_min;
        img.model.f_max[i] = c.f_max;
        // section 11 (cable model): written by endless_image_write when a cable has either
        if (c.pulley) {
            img.model.pulley[i] = 1;
            for (int a = 0; a < 3; a++) {
                img.model.pulley_axis[i][a] = c.pulley_axis[a];
            }
            img.model.pulley_radius_m[i] = c.pulley_radius_m;
        }
        img.ea_n[i] = c.ea_n;
        endless_image_winch_t &w = img.winch[i];
        w.bus = static_cast<uint8_t>(c.winch.bus);
        w.node = static_cast<uint8_t>(c.winch.node);
        w.drum_radius_m = c.winch.drum_radius_m;
        w.gear_ratio = c.winch.gear_ratio;
        w.encoder_counts_per_rev = static_cast<int32_t>(c.winch.encoder_counts_per_rev);
        w.rated_torque_nm = c.winch.rated_torque_nm;
        w.max_speed_mps = c.winch.max_speed_mps;
        w.max_accel_mps2 = c.winch.max_accel_mps2;
        const DriveProfile &dp = c.winch.drive;
        endless_image_drive_t &d = img.drive[i];
        if (dp.check_identity) {
            d.id_check = ENDLESS_IMAGE_ID_VENDOR | ENDLESS_IMAGE_ID_PRODUCT;
            d.vendor_id = dp.vendor_id;
            d.product_code = dp.product_code;
            if (dp.check_revision) {
                d.id_check |= ENDLESS_IMAGE_ID_REVISION;
                d.revision = dp.revision;
            }
            if (dp.check_serial) {
                d.id_check |= ENDLESS_IMAGE_ID_SERIAL;
                d.serial = dp.serial;
            }
        }
        d.polarity =
            static_cast<uint8_t>((dp.reverse_position ? ENDLESS_IMAGE_REVERSE_POSITION : 0u) |
                                 (dp.reverse_torque ? ENDLESS_IMAGE_REVERSE_TORQUE : 0u));
        d.rpdo_type = static_cast<uint8_t>(dp.rpdo_type);
        d.tpdo_type = static_cast<uint8_t>(dp.tpdo_type);
        d.home_cnt = dp.home_cnt;
        if (dp.sdo.size() > ENDLESS_IMAGE_DRIVE_MAX_SDO) {
            throw InputError("cables[" + std::to_string(i) +
                             "].winch.drive.sdo: a robot image holds at most " +
                             std::to_string(ENDLESS_IMAGE_DRIVE_MAX_SDO) + " SDO writes, found " +
                             std::to_string(dp.sdo.size()));
        }
        d.n_sdo = static_cast<uint8_t>(dp.sdo.size());
        for (size_t k = 0; k < dp.sdo.size(); k++) {
            d.sdo[k] = {dp.sdo[k].index, dp.sdo[k].subindex, dp.sdo[k].size, dp.sdo[k].value};
        }
        // section 9 (the C writer checks the ranges and names the field)
        const Brake &br = c.winch.brake;
        img.brake[i].mode = static_cast<uint8_t>(br.mode);
        img.brake[i].engage_ms = static_cast<uint16_t>(std::clamp(br.engage_ms, 0, 65535));
        img.brake[i].release_ms = static_cast<uint16_t>(std::clamp(br.release_ms, 0, 65535));
        const ForceMonitor &fm = c.winch.force_monitor;
        if (fm.given) {
            img.force_monitor[i] = {1u, fm.slack_margin_n, fm.overload_margin_n, fm.filter_ms};
        }
    }
    img.n_buses = static_cast<uint8_t>(robot.buses.size());
    for (size_t b = 0; b < robot.buses.size(); b++) {
        copy_name(img.buses[b].name, sizeof img.buses[b].name, robot.buses[b].name);
        img.buses[b].bitrate = static_cast<uint32_t>(robot.buses[b].bitrate);
        img.buses[b].fd = robot.buses[b].fd ? 1 : 0;
        img.buses[b].fd_data_bitrate = static_cast<uint32_t>(robot.buses[b].fd_data_bitrate);
    }
    img.control.rate_hz = robot.control.rate_hz;
    img.control.max_cable_speed_mps = robot.control.max_cable_speed_mps;
    img.control.tracking_tolerance_m = robot.control.tracking_tolerance_m;
    img.control.heartbeat_timeout_ms = robot.control.heartbeat_timeout_ms;
    img.control.bus_load_limit = robot.control.bus_load_limit;
    img.platform_mass_kg = robot.platform_mass_kg;
    for (int a = 0; a < 3; a++) {
        img.platform_com_m[a] = robot.platform_com[a];
        img.frame_min_m[a] = robot.frame.min[a];
        img.frame_max_m[a] = robot.frame.max[a];
    }
    for (int a = 0; a < 6; a++) {
        img.wrench[a] = robot.wrench[a];
    }
    img.cable_diameter_m = robot.cable_diameter_m;
    img.orientation = orient;
    std::vector<uint8_t> ws_bits, if_bits;
    fill_map(img.workspace, ws_bits, robot, maps, maps.workspace);
    fill_map(img.interference, if_bits, robot, maps, maps.free);
    std::vector<uint8_t> cert_bits;
    if (!maps.certified.empty()) {
        fill_map(img.certified, cert_bits, robot, maps, maps.certified);
    }

    size_t size = 0;
    if (endless_image_write_size(&img, &size) != ENDLESS_OK) {
        throw InputError("maps: dimensions and cell counts do not match");
    }
    std::string bytes(size, '\0');
    size_t len = 0;
    endless_image_fault_t fault;
    // what the firmware would refuse is never written (the C writer parses its result)
    if (endless_image_write(&img, reinterpret_cast<uint8_t *>(&bytes[0]), bytes.size(), &len,
                            &fault) != ENDLESS_OK) {
        throw InputError(std::string("robot image refused by the parser: ") +
                         endless_image_error_str(fault.reason) + ": " + fault.field);
    }
    bytes.resize(len);
    return bytes;
}

PackResult pack_image(const Robot &robot, const PackSpec &spec)
{
    PackResult res;
    WorkspaceSpec ws;
    ws.method = spec.method;
    ws.orientations = spec.orientations;
    ws.criterion = Criterion::total;
    ws.wrenches = WrenchSet::single(robot.wrench);
    ws.threads = spec.threads;
    ws.progress = spec.progress;
    GridSpec grid;
    grid.cell = spec.cell;
    grid.box = robot.frame;
    grid.early_exit = true;
    (void)image_orientation(spec.orientations); // refuse before the long part
    const WorkspaceResult w = grid_workspace(robot, ws, grid);

    InterferenceSpec is;
    is.orientations = spec.orientations;
    is.grid = grid;
    is.anchor_zone_m = spec.anchor_zone_m;
    is.threads = spec.threads;
    is.progress = spec.progress;
    const InterferenceMap m = numeric_interference_map(robot, is, CellRule::cell);
    if (m.dims != w.grid_dims || m.grid.size() != w.grid.size()) {
        throw Error("pack: the workspace and interference grids differ");
    }
    res.maps.cell = spec.cell;
    res.maps.dims = w.grid_dims;
    res.maps.workspace = w.grid;
    res.maps.free.resize(m.grid.size());
    for (size_t k = 0; k < m.grid.size(); k++) {
        res.maps.free[k] = m.grid[k] ? 0 : 1;
        res.workspace_cells += w.grid[k] ? 1 : 0;
        res.free_cells += res.maps.free[k];
        res.both_cells += (w.grid[k] && res.maps.free[k]) ? 1 : 0;
    }
    res.workspace_seconds = w.seconds;
    res.interference_seconds = m.seconds;
    if (spec.certify) {
        CertifySpec cs;
        cs.cell = spec.cell;
        cs.box = robot.frame;
        cs.yaw = YawSet::from(spec.orientations);
        cs.wrenches = WrenchSet::single(robot.wrench);
        cs.max_depth = spec.certify_depth;
        cs.max_evaluations = spec.certify_evals;
        cs.only = spec.certify_box;
        cs.threads = spec.threads;
        cs.progress = spec.progress;
        res.certified = certify_workspace(robot, cs);
        if (res.certified.dims != w.grid_dims) {
            throw Error("pack: the workspace and certified grids differ");
        }
        res.maps.certified.resize(res.certified.state.size());
        for (size_t k = 0; k < res.certified.state.size(); k++) {
            res.maps.certified[k] = res.certified.state[k] == cert_inside ? 1 : 0;
        }
    }
    res.image = encode_image(robot, spec.orientations, res.maps);
    return res;
}

std::string image_c_array(const std::string &image, const std::string &symbol,
                          const std::string &comment)
{
    bool ok = !symbol.empty() && !(symbol[0] >= '0' && symbol[0] <= '9') && symbol.size() <= 64;
    for (char ch : symbol) {
        ok = ok && ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_');
    }
    if (!ok) {
        throw InputError("C symbol '" + symbol +
                         "': expected a C identifier of at most 64 characters");
    }
    std::string out;
    out += "/* " + comment + " */\n";
    out += "#include <stddef.h>\n#include <stdint.h>\n\n";
    out += "extern const uint8_t " + symbol + "[" + std::to_string(image.size()) + "];\n";
    out += "extern const size_t " + symbol + "_size;\n\n";
    out += "const uint8_t " + symbol + "[" + std::to_string(image.size()) + "] = {\n";
    char b[8];
    for (size_t k = 0; k < image.size(); k++) {
        std::snprintf(b, sizeof b, "0x%02x,", static_cast<unsigned char>(image[k]));
        out += (k % 16 == 0) ? "    " : " ";
        out += b;
        if (k % 16 == 15 || k + 1 == image.size()) {
            out += "\n";
        }
    }
    out += "};\n";
    out += "const size_t " + symbol + "_size = sizeof " + symbol + ";\n";
    return out;
}

endless_image_t parse_image(const std::string &bytes, const std::string &source)
{
    endless_image_t img;
    endless_image_fault_t fault;
    if (endless_image_parse(reinterpret_cast<const uint8_t *>(bytes.data()), bytes.size(), &img,
                            &fault) != ENDLESS_OK) {
        throw InputError(source + ": " + endless_image_error_str(fault.reason) + ": " +
                         fault.field + " (byte " + std::to_string(fault.offset) + ")");
    }
    return img;
}

Robot image_robot(const endless_image_t &img)
{
    Robot r;
    r.name = img.robot_name;
    for (int i = 0; i < img.model.m; i++) {
        Cable c;
        c.base = Eigen::Vector3d(img.model.base[i][0], img.model.base[i][1], img.model.base[i][2]);
        c.platform = Eigen::Vector3d(img.model.platform[i][0], img.model.platform[i][1],
                                     img.model.platform[i][2]);
        c.f_min = img.model.f_min[i];
        c.f_max = img.model.f_max[i];
        c.pulley = img.model.pulley[i] != 0;
        if (c.pulley) {
            c.pulley_axis =
                Eigen::Vector3d(img.model.pulley_axis[i][0], img.model.pulley_axis[i][1],
                                img.model.pulley_axis[i][2]);
            c.pulley_radius_m = img.model.pulley_radius_m[i];
        }
        c.ea_n = img.ea_n[i];
        const endless_image_winch_t &w = img.winch[i];
        c.winch.bus = w.bus;
        c.winch.node = w.node;
        c.winch.drum_radius_m = w.drum_radius_m;
        c.winch.gear_ratio = w.gear_ratio;
        c.winch.encoder_counts_per_rev = w.encoder_counts_per_rev;
        c.winch.rated_torque_nm = w.rated_torque_nm;
        c.winch.max_speed_mps = w.max_speed_mps;
        c.winch.max_accel_mps2 = w.max_accel_mps2;
        const endless_image_drive_t &d = img.drive[i];
        DriveProfile &dp = c.winch.drive;
        dp.check_identity = (d.id_check & ENDLESS_IMAGE_ID_VENDOR) != 0;
        dp.vendor_id = d.vendor_id;
        dp.product_code = d.product_code;
        dp.check_revision = (d.id_check & ENDLESS_IMAGE_ID_REVISION) != 0;
        dp.revision = d.revision;
        dp.check_serial = (d.id_check & ENDLESS_IMAGE_ID_SERIAL) != 0;
        dp.serial = d.serial;
        dp.reverse_position = (d.polarity & ENDLESS_IMAGE_REVERSE_POSITION) != 0;
        dp.reverse_torque = (d.polarity & ENDLESS_IMAGE_REVERSE_TORQUE) != 0;
        dp.rpdo_type = d.rpdo_type == 0 ? 1 : d.rpdo_type;
        dp.tpdo_type = d.tpdo_type == 0 ? 1 : d.tpdo_type;
        dp.home_cnt = d.home_cnt;
        for (uint8_t k = 0; k < d.n_sdo; k++) {
            dp.sdo.push_back({d.sdo[k].index, d.sdo[k].subindex, d.sdo[k].size, d.sdo[k].value});
        }
        const endless_image_brake_t &b = img.brake[i];
        c.winch.brake.mode = static_cast<Brake::Mode>(b.mode <= 2u ? b.mode : 0u);
        c.winch.brake.engage_ms = b.engage_ms;
        c.winch.brake.release_ms = b.release_ms;
        const endless_image_force_monitor_t &fm = img.force_monitor[i];
        if (fm.given) {
            c.winch.force_monitor = {true, fm.slack_margin_n, fm.overload_margin_n, fm.filter_ms};
        }
        r.cables.push_back(c);
    }
    r.platform_mass_kg = img.platform_mass_kg;
    r.platform_com =
        Eigen::Vector3d(img.platform_com_m[0], img.platform_com_m[1], img.platform_com_m[2]);
    for (int k = 0; k < 6; k++) {
        r.wrench[k] = img.wrench[k];
    }
    r.frame.min = Eigen::Vector3d(img.frame_min_m[0], img.frame_min_m[1], img.frame_min_m[2]);
    r.frame.max = Eigen::Vector3d(img.frame_max_m[0], img.frame_max_m[1], img.frame_max_m[2]);
    r.cable_diameter_m = img.cable_diameter_m;
    for (int b = 0; b < img.n_buses; b++) {
        CanBus bus;
        bus.name = img.buses[b].name;
        bus.bitrate = static_cast<int>(img.buses[b].bitrate);
        bus.fd = img.buses[b].fd != 0;
        bus.fd_data_bitrate = static_cast<int>(img.buses[b].fd_data_bitrate);
        r.buses.push_back(bus);
    }
    r.control.rate_hz = img.control.rate_hz;
    r.control.max_cable_speed_mps = img.control.max_cable_speed_mps;
    r.control.tracking_tolerance_m = img.control.tracking_tolerance_m;
    r.control.heartbeat_timeout_ms = img.control.heartbeat_timeout_ms;
    r.control.bus_load_limit = img.control.bus_load_limit;
    return r;
}

} // namespace endless
