// endless pack / endless inspect: the robot image the firmware is configured from
// (docs/robot-image.md).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/image.hpp"
#include "endless/host/output.hpp"

namespace endless::cli
{

namespace
{

const char k_pack_usage[] =
    "usage: endless pack ROBOT.json -o ROBOT.img [OPTIONS]\n"
    "\n"
    "Compute the workspace map (every orientation of the set, the robot's wrench) and the\n"
    "interference-free map on the frame's grid and write the robot image the firmware reads\n"
    "(docs/robot-image.md). The image is checked with the C parser before it is written.\n"
    "\n"
    "  --grid CELL          cell size [m] in [0.01, 10] (default 0.05); the maps cover the frame\n"
    "  --orientation SPEC   constant | rpy:R,P,Y | yaw:N | range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N\n"
    "                       (angles 90deg, 1.5708rad or plain radians, within 4 pi;\n"
    "                       default yaw:360, a full turn)\n"
    "  --fmin N, --fmax N   override every cable's force limits [N]\n"
    "  --method M           force distribution of the workspace map: cf | icf | dykstra |\n"
    "                       exact | nearest (default nearest)\n"
    "  --anchor-zone L      contact zone excluded at a shared anchor [m] (default 0.1)\n"
    "  --threads N          worker threads (default 1)\n"
    "  --certify            also the certified map (every pose of a cell proved feasible at\n"
    "                       every yaw of the set's interval, yaw:N = the full turn;\n"
    "                       docs/workspace.md): the image carries its inside cells (section\n"
    "                       10) and the firmware then accepts only those\n"
    "  --certify-depth D    octant splits of a cell at most (default 2)\n"
    "  --certify-evals N    capacity margins per cell at most, then undecided (default 20000)\n"
    "  --certify-map FILE   also the three-valued map: one byte per cell, x fastest (0 outside,\n"
    "                       1 inside, 2 undecided)\n"
    "  --certify-box X0:Y0:Z0:X1:Y1:Z1  certify only the cells whose centre lies in this box\n"
    "                       (the others stay undecided: the firmware refuses them)\n"
    "  -o FILE              the image ('-': standard output; docs/output.md)\n"
    "  --c-array FILE       also a C source holding the image (for MCU builds)\n"
    "  --c-symbol NAME      its array name (default endless_robot_image)\n"
    "  --force              run a grid the estimate refuses (docs/output.md)\n"
    "  --quiet              no progress and no summary\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 ok, 2 bad input (one line on stderr, no file written), 1 other failure.\n";

const char k_inspect_usage[] =
    "usage: endless inspect ROBOT.img [--bench [N]]\n"
    "\n"
    "Verify a robot image with the firmware's parser (magic, version, sizes, CRC, every field,\n"
    "the model, the maps against the frame) and print what it holds.\n"
    "\n"
    "  --bench N            also time N parses (default 0: none) and print the time per parse\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 valid, 2 bad input or an image the parser refuses (one line), 1 other.\n";

// The largest image endless-fw reads (its MAX_IMAGE_BYTES); pack writes none larger.
constexpr size_t k_max_image_bytes = 64u << 20;

// Reads at most what the image's header declares (and never more than 64 MiB), so that
// /dev/zero or a huge file is refused after its header, not after filling the memory.
std::string read_image_file(const std::string &path)
{
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        throw InputError(path + ": cannot open: " + std::strerror(errno));
    }
    struct stat st;
    if (::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) {
        ::close(fd);
        throw InputError(path + ": is a directory");
    }
    std::string s;
    size_t want = 24; // the header first
    for (;;) {
        while (s.size() < want) {
            char buf[65536];
            const ssize_t n = ::read(fd, buf, std::min(sizeof buf, want - s.size()));
            if (n < 0 && errno == EINTR) {
                continue;
            }
            if (n < 0) {
                const int e = errno;
                ::close(fd);
                throw InputError(path + ": read error: " + std::strerror(e));
            }
            if (n == 0) {
                break;
            }
            s.append(buf, static_cast<size_t>(n));
        }
        if (want != 24 || s.size() < 24 || s.compare(0, 8, ENDLESS_IMAGE_MAGIC, 8) != 0) {
            break; // the parser names what is wrong with a short or foreign header
        }
        uint32_t total = 0;
        for (int b = 3; b >= 0; b--) {
            total = (total << 8) | static_cast<unsigned char>(s[12 + static_cast<size_t>(b)]);
        }
        if (total > k_max_image_bytes) {
            ::close(fd);
            throw InputError(path + ": the header declares " + std::to_string(total) +
                             " bytes, more than the 64 MiB endless-fw reads");
        }
        want = std::max<size_t>(total, 24) + 1; // one more byte shows a longer file
    }
    ::close(fd);
    return s;
}

void check_field(const std::string &src, const std::string &path, double v, double lo, double hi,
                 bool above_lo)
{
    if (!(v <= hi && (above_lo ? v > lo : v >= lo))) {
        throw InputError(src + ": " + path + ": " + short_value(v) + " is outside " +
                         (above_lo ? "(" : "[") + short_value(lo) + ", " + short_value(hi) +
                         "], the range a robot image holds (docs/robot-image.md)");
    }
}

// The image's field ranges (common/src/image.c), by the robot file's JSON paths, so that a
// robot the image cannot hold is refused before the maps are computed.
void check_image_fields(const Robot &r, const std::string &src)
{
    check_field(src, "platform.mass_kg", r.platform_mass_kg, 0, 1e6, false);
    for (int k = 0; k < 6; k++) {
        check_field(src, "wrench[" + std::to_string(k) + "]", r.wrench[k], -1e9, 1e9, false);
    }
    check_field(src, "cable_diameter_m", r.cable_diameter_m, 0, 1, false);
    for (size_t i = 0; i < r.cables.size(); i++) {
        const Winch &w = r.cables[i].winch;
        const std::string p = "cables[" + std::to_string(i) + "].winch.";
        check_field(src, p + "drum_radius_m", w.drum_radius_m, 0, 10, true);
        check_field(src, p + "gear_ratio", w.gear_ratio, 0, 1e6, true);
        check_field(src, p + "rated_torque_nm", w.rated_torque_nm, 0, 1e6, true);
        check_field(src, p + "max_speed_mps", w.max_speed_mps, 0, 100, true);
        check_field(src, p + "max_accel_mps2", w.max_accel_mps2, 0, 1e4, true);
    }
    const Control &c = r.control;
    check_field(src, "control.rate_hz", c.rate_hz, 0, 1e5, true);
    check_field(src, "control.max_cable_speed_mps", c.max_cable_speed_mps, 0, 100, true);
    check_field(src, "control.tracking_tolerance_m", c.tracking_tolerance_m, 0, 10, true);
    check_field(src, "control.heartbeat_timeout_ms", c.heartbeat_timeout_ms, 0, 1e6, true);
    check_field(src, "control.bus_load_limit", c.bus_load_limit, 0, 1, true);
}

// The image describes a range axis by its ends, lowest first.
void check_image_ranges(const OrientationSet &set)
{
    const char *axis[3] = {"roll", "pitch", "yaw"};
    if (set.spec.compare(0, 6, "range:") != 0 || set.items.size() < 2) {
        return;
    }
    const Orientation &first = set.items.front(), &last = set.items.back();
    const double lo[3] = {first.roll, first.pitch, first.yaw};
    const double hi[3] = {last.roll, last.pitch, last.yaw};
    for (int a = 0; a < 3; a++) {
        if (hi[a] < lo[a]) {
            throw InputError("--orientation " + short_value(set.spec) + ": " + axis[a] +
                             " runs from " + set.format_angle(lo[a]) + " down to " +
                             set.format_angle(hi[a]) + "; a robot image needs A <= B");
        }
    }
}

long set_bits(const endless_image_map_t &m)
{
    long n = 0;
    for (uint32_t k = 0; k < m.nz; k++) {
        for (uint32_t j = 0; j < m.ny; j++) {
            for (uint32_t i = 0; i < m.nx; i++) {
                n += endless_image_map_bit(&m, i, j, k);
            }
        }
    }
    return n;
}

} // namespace

int cmd_pack(const std::vector<std::string> &argv)
{
    const Args args(argv,
                    {"grid", "orientation", "fmin", "fmax", "anchor-zone", "threads", "output",
                     "c-array", "c-symbol", "method", "certify-depth", "certify-evals",
                     "certify-map", "certify-box"},
                    {"quiet", "help", "force", "certify"});
    if (args.flag("help")) {
        std::fputs(k_pack_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");
    PackSpec spec;
    spec.cell = args.number("grid", 0.05);
    if (!(spec.cell >= 0.01 && spec.cell <= 10)) {
        throw InputError("--grid: expected a cell size in [0.01, 10] m, found " +
                         *args.get("grid"));
    }
    spec.orientations = OrientationSet::parse(args.get_or("orientation", "yaw:360"));
    (void)image_orientation(spec.orientations);
    spec.method = parse_method(args.get_or("method", "nearest"));
    check_image_ranges(spec.orientations);
    spec.anchor_zone_m = args.number("anchor-zone", spec.anchor_zone_m);
    spec.threads = args.integer("threads", 1);
    spec.certify = args.flag("certify");
    if (spec.certify) {
        (void)YawSet::from(spec.orientations); // a set it cannot certify is refused now
    }
    certify_options(args, spec.certify, spec.certify_depth, spec.certify_evals,
                    {"certify-map", "certify-box"});
    if (const auto cb = args.get("certify-box")) {
        const auto b = parse_numbers(*cb, ':', 6, "--certify-box");
        spec.certify_box.min = Eigen::Vector3d(b[0], b[1], b[2]);
        spec.certify_box.max = Eigen::Vector3d(b[3], b[4], b[5]);
        if (!(spec.certify_box.min.array() < spec.certify_box.max.array()).all()) {
            throw InputError("--certify-box: expected X0 < X1, Y0 < Y1, Z0 < Z1, found '" + *cb +
                             "'");
        }
    }
    const auto out = args.get("output");
    if (!out) {
        throw InputError("expected -o FILE (the image)");
    }
    const auto cert_out = args.get("certify-map");
    OutputFile cert_file;
    if (cert_out) {
        cert_file = OutputFile(*cert_out, "--certify-map");
    }
    const OutputFile image_out(*out, "-o");
    const auto c_out = args.get("c-array");
    OutputFile c_file;
    if (c_out) {
        c_file = OutputFile(*c_out, "--c-array");
    } else if (args.get("c-symbol")) {
        throw InputError("--c-symbol names the array of --c-array, which was not given");
    }
    {
        std::vector<FileRole> files = {{"the robot file", args.positionals()[0], false},
                                       {"-o", *out, true}};
        if (c_out) {
            files.push_back({"--c-array", *c_out, true});
        }
        if (cert_out) {
            files.push_back({"--certify-map", *cert_out, true});
        }
        refuse_same_files(files);
    }
    const std::string symbol = args.get_or("c-symbol", "endless_robot_image");
    (void)image_c_array("", symbol, ""); // a bad symbol is refused before the work
    const Robot robot = load_robot_with_limits(args, args.positionals()[0]);
    // every check the image or the maps can fail, before any work
    check_image_limits(robot);
    check_image_fields(robot, args.positionals()[0]);
    {
        InterferenceSpec is;
        is.orientations = spec.orientations;
        is.grid.cell = spec.cell;
        is.grid.box = robot.frame;
        is.anchor_zone_m = spec.anchor_zone_m;
        is.threads = spec.threads;
        check_spec(robot, is);
        double cells = 1;
        for (int a = 0; a < 3; a++) { // the image's 16-bit dimensions
            const double c =
                std::floor((robot.frame.max[a] - robot.frame.min[a]) / spec.cell + 1e-9);
            if (!(c >= 1 && c <= 65535)) {
                throw InputError("--grid: the frame must be 1 to 65535 cells along each axis");
            }
            cells *= c;
        }
        // two maps (three with --certify) of a bit per cell, the rest of the image is a few kB
        const double image_bytes = (spec.certify ? 3 : 2) * std::ceil(cells / 8) + 65536;
        if (image_bytes > static_cast<double>(k_max_image_bytes)) {
            throw InputError("--grid " + short_value(spec.cell) + ": an image of about " +
                             short_value(image_bytes / (1 << 20)) +
                             " MiB, more than the 64 MiB endless-fw reads (a larger cell)");
        }
        refuse_huge_run(estimate_grid_run(robot, spec.orientations, is.grid, 2, 8),
                        args.flag("force"), "--grid");
    }
    spec.progress = progress_wanted(args);

    const auto t0 = std::chrono::steady_clock::now();
    const PackResult res = pack_image(robot, spec);
    const double total_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::string c_text;
    if (c_out) {
        c_text = image_c_array(res.image, symbol,
                               "robot image of " + robot.name + " written by `endless pack`: " +
                                   std::to_string(res.image.size()) + " bytes, grid " +
                                   args.get_or("grid", "0.05") + " m, orientation " +
                                   spec.orientations.spec + " (docs/robot-image.md)");
    }
    image_out.write(res.image);
    if (c_out) {
        c_file.write(c_text);
    }
    if (cert_out) {
        cert_file.write(std::string(res.certified.state.begin(), res.certified.state.end()));
    }
    // with an output on standard output the summary goes to stderr
    FILE *const summary = image_out.kind() == OutputFile::Kind::standard_output ||
                                  (c_out && c_file.kind() == OutputFile::Kind::standard_output)
                              ? stderr
                              : stdout;
    if (!args.flag("quiet")) {
        const double v = std::pow(spec.cell, 3);
        const Eigen::Vector3i &n = res.maps.dims;
        const size_t map_bytes = (res.maps.workspace.size() + 7) / 8;
        std::fprintf(
            summary,
            "%s: %s, %zu bytes (2 maps of %zu bytes); grid %g m, %d x %d x %d = %zu cells; "
            "orientation %s (%zu); workspace %.3f m^3 (%ld cells), interference-free "
            "%.3f m^3, both %.3f m^3; workspace %.1f s, interference %.1f s, total %.1f s\n",
            robot.name.c_str(), out->c_str(), res.image.size(), map_bytes, spec.cell, n.x(), n.y(),
            n.z(), res.maps.workspace.size(), spec.orientations.spec.c_str(),
            spec.orientations.items.size(), res.workspace_cells * v, res.workspace_cells,
            res.free_cells * v, res.both_cells * v, res.workspace_seconds, res.interference_seconds,
            total_s);
        if (spec.certify) {
            const CertifiedMap &cm = res.certified;
            std::fprintf(summary,
                         "certified: inside %.3f m^3 (%ld cells), outside %ld, undecided %ld "
                         "cells; %ld margins, %.1f s\n",
                         cm.inside * v, cm.inside, cm.outside, cm.undecided, cm.evaluations,
                         cm.seconds);
        }
    }
    return 0;
}

int cmd_inspect(const std::vector<std::string> &argv)
{
    const Args args(argv, {"bench"}, {"help"});
    if (args.flag("help")) {
        std::fputs(k_inspect_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot image (ROBOT.img)");
    const int bench = args.integer("bench", 0);
    if (bench < 0 || bench > 100000000) {
        throw InputError("--bench: expected 0 to 100000000 parses, found " + *args.get("bench"));
    }
    const std::string path = args.positionals()[0];
    const std::string bytes = read_image_file(path);
    const endless_image_t img = parse_image(bytes, path);

    std::printf(
        "%s: valid robot image, format version %u, %zu bytes, CRC-32 0x%08x\n", path.c_str(),
        img.version, bytes.size(),
        endless_image_crc32(reinterpret_cast<const uint8_t *>(bytes.data()), bytes.size() - 4));
    std::printf("robot %s: %d cables, %d buses, frame [%g, %g, %g] .. [%g, %g, %g] m, cable "
                "diameter %g m, platform %g kg\n",
                img.robot_name, img.model.m, img.n_buses, img.frame_min_m[0], img.frame_min_m[1],
                img.frame_min_m[2], img.frame_max_m[0], img.frame_max_m[1], img.frame_max_m[2],
                img.cable_diameter_m, img.platform_mass_kg);
    for (int b = 0; b < img.n_buses; b++) {
        int drives = 0;
        for (int i = 0; i < img.model.m; i++) {
            drives += img.winch[i].bus == b;
        }
        // worst case per cycle: an RPDO and a TPDO of 135 bits per drive plus a 55-bit SYNC
        const double load = (270.0 * drives + 55.0) * img.control.rate_hz / img.buses[b].bitrate;
        std::printf("bus %s: %u bit/s%s, %d drives, worst-case load %.0f %% at %g Hz\n",
                    img.buses[b].name, img.buses[b].bitrate, img.buses[b].fd ? " (CAN FD)" : "",
                    drives, 100.0 * load, img.control.rate_hz);
    }
    for (int i = 0; i < img.model.m; i++) {
        const endless_image_winch_t &w = img.winch[i];
        std::printf("cable %2d: base [%g, %g, %g] m, platform [%g, %g, %g] m, f %g..%g N, bus %s "
                    "node %u\n",
                    i + 1, img.model.base[i][0], img.model.base[i][1], img.model.base[i][2],
                    img.model.platform[i][0], img.model.platform[i][1], img.model.platform[i][2],
                    img.model.f_min[i], img.model.f_max[i], img.buses[w.bus].name, w.node);
        // section 9, when the cable has more than the defaults
        static const char *const modes[3] = {"drive", "controlword", "0x60FE:1"};
        const endless_image_brake_t &br = img.brake[i];
        if (br.mode != ENDLESS_IMAGE_BRAKE_DRIVE && br.mode <= ENDLESS_IMAGE_BRAKE_OUTPUT) {
            std::printf("          brake by %s: engage %u ms, release %u ms\n", modes[br.mode],
                        br.engage_ms, br.release_ms);
        }
        const endless_image_force_monitor_t &fm = img.force_monitor[i];
        if (fm.given) {
            std::printf("          force monitor: slack below %g N, overload above %g N, filter "
                        "%g ms\n",
                        img.model.f_min[i] - fm.slack_margin_n,
                        img.model.f_max[i] + fm.overload_margin_n, fm.filter_ms);
        }
    }
    std::printf("control: %g Hz, cable speed <= %g m/s, tracking tolerance %g m, heartbeat "
                "timeout %g ms, bus load limit %g\n",
                img.control.rate_hz, img.control.max_cable_speed_mps,
                img.control.tracking_tolerance_m, img.control.heartbeat_timeout_ms,
                img.control.bus_load_limit);
    const endless_image_orientation_t &o = img.orientation;
    std::printf("orientation set: %u x %u x %u (roll, pitch, yaw), yaw [%g, %g] rad%s\n", o.n[0],
                o.n[1], o.n[2], o.min_rad[2], o.max_rad[2], o.full_turn[2] ? " full turn" : "");
    const endless_image_map_t &m = img.workspace;
    const double v = m.cell_m * m.cell_m * m.cell_m;
    const long ws = set_bits(img.workspace), fr = set_bits(img.interference);
    std::printf("maps: cell %g m, %u x %u x %u cells, %u bytes each; workspace %ld cells (%.3f "
                "m^3), interference-free %ld cells (%.3f m^3)\n",
                m.cell_m, m.nx, m.ny, m.nz,
                static_cast<unsigned>((static_cast<uint32_t>(m.nx) * m.ny * m.nz + 7) / 8), ws,
                ws * v, fr, fr * v);
    if (img.certified.bits != NULL) {
        const long ce = set_bits(img.certified);
        std::printf("certified map: %ld cells (%.3f m^3) certified inside\n", ce, ce * v);
    }
    if (bench > 0) {
        endless_image_t view;
        const auto t0 = std::chrono::steady_clock::now();
        int bad = 0;
        for (int k = 0; k < bench; k++) {
            bad += endless_image_parse(reinterpret_cast<const uint8_t *>(bytes.data()),
                                       bytes.size(), &view, nullptr) != ENDLESS_OK;
        }
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (bad != 0) {
            throw Error("bench: a parse failed");
        }
        std::printf("bench: %d parses of %zu bytes, %.1f us per parse (%.1f ns per byte)\n", bench,
                    bytes.size(), 1e6 * s / bench,
                    1e9 * s / bench / static_cast<double>(bytes.size()));
    }
    return 0;
}

} // namespace endless::cli
