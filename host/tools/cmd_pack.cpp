// endless pack / endless inspect: the robot image the firmware is configured from
// (docs/robot-image.md).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>

#include "cli.hpp"
#include "endless/host/error.hpp"
#include "endless/host/image.hpp"
#include "endless/host/output.hpp"

namespace endless::cli {

namespace {

const char k_pack_usage[] =
    "usage: endless pack ROBOT.json -o ROBOT.img [OPTIONS]\n"
    "\n"
    "Compute the workspace map (every orientation of the set, the robot's wrench) and the\n"
    "interference-free map on the frame's grid and write the robot image the firmware reads\n"
    "(docs/robot-image.md). The image is checked with the C parser before it is written.\n"
    "\n"
    "  --grid CELL          cell size [m] in [0.01, 10] (default 0.05); the maps cover the frame\n"
    "  --orientation SPEC   constant | rpy:R,P,Y | yaw:N | range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N\n"
    "                       (radians; default yaw:360, a full turn)\n"
    "  --fmin N, --fmax N   override every cable's force limits [N]\n"
    "  --method M           force distribution of the workspace map: cf | icf | dykstra |\n"
    "                       exact | nearest (default nearest)\n"
    "  --anchor-zone L      contact zone excluded at a shared anchor [m] (default 0.1)\n"
    "  --threads N          worker threads (default 1)\n"
    "  -o FILE              the image (written atomically)\n"
    "  --c-array FILE       also a C source holding the image (for MCU builds)\n"
    "  --c-symbol NAME      its array name (default endless_robot_image)\n"
    "  --quiet              no progress bar and no summary\n"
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

// FILE's directory must exist and be writable, FILE must not be a directory: checked before
// the computation, so that bad input writes nothing.
void check_output_file(const std::string &path, const std::string &option)
{
    namespace fs = std::filesystem;
    if (path.empty()) {
        throw InputError(option + ": expected a file name");
    }
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        throw InputError(option + " " + path + ": is a directory");
    }
    fs::path dir = fs::path(path).parent_path();
    if (dir.empty()) {
        dir = ".";
    }
    if (!fs::is_directory(dir, ec)) {
        throw InputError(option + " " + path + ": " + dir.string() + " does not exist or is not a directory");
    }
    if (::access(dir.c_str(), W_OK | X_OK) != 0) {
        throw InputError(option + " " + path + ": " + dir.string() + " is not writable");
    }
}

std::string read_binary(const std::string &path)
{
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        throw InputError(path + ": is a directory");
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        throw InputError(path + ": cannot open");
    }
    std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) {
        throw InputError(path + ": read error");
    }
    return s;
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
                     "c-array", "c-symbol", "method"},
                    {"quiet", "help"});
    if (args.flag("help")) {
        std::fputs(k_pack_usage, stdout);
        return 0;
    }
    args.require_positionals(1, "one robot file (ROBOT.json)");
    PackSpec spec;
    spec.cell = args.number("grid", 0.05);
    if (!(spec.cell >= 0.01 && spec.cell <= 10)) {
        throw InputError("--grid: expected a cell size in [0.01, 10] m, found " + *args.get("grid"));
    }
    spec.orientations = OrientationSet::parse(args.get_or("orientation", "yaw:360"));
    (void)image_orientation(spec.orientations);
    spec.method = parse_method(args.get_or("method", "nearest"));
    spec.anchor_zone_m = args.number("anchor-zone", spec.anchor_zone_m);
    if (!(spec.anchor_zone_m > 0 && spec.anchor_zone_m <= 10)) {
        throw InputError("--anchor-zone: expected a length in (0, 10] m, found " +
                         *args.get("anchor-zone"));
    }
    spec.threads = args.integer("threads", 1);
    if (spec.threads < 1 || spec.threads > 1024) {
        throw InputError("--threads: expected 1 to 1024, found " + *args.get("threads"));
    }
    const auto out = args.get("output");
    if (!out) {
        throw InputError("expected -o FILE (the image)");
    }
    check_output_file(*out, "-o");
    const auto c_out = args.get("c-array");
    if (c_out) {
        check_output_file(*c_out, "--c-array");
        if (*c_out == *out) {
            throw InputError("--c-array: the same file as -o");
        }
    }
    const std::string symbol = args.get_or("c-symbol", "endless_robot_image");
    (void)image_c_array("", symbol, ""); // a bad symbol is refused before the work
    const Robot robot = load_robot_with_limits(args, args.positionals()[0]);
    check_image_limits(robot);
    if (!(robot.cable_diameter_m < spec.anchor_zone_m)) {
        throw InputError("--anchor-zone: expected more than the cable diameter (" +
                         std::to_string(robot.cable_diameter_m) + " m)");
    }
    {   // the grid must fit the image's 16-bit dimensions before any work starts
        for (int a = 0; a < 3; a++) {
            const double c = std::floor((robot.frame.max[a] - robot.frame.min[a]) / spec.cell + 1e-9);
            if (!(c >= 1 && c <= 65535)) {
                throw InputError("--grid: the frame must be 1 to 65535 cells along each axis");
            }
        }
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
    write_file_atomic(*out, res.image);
    if (c_out) {
        write_file_atomic(*c_out, c_text);
    }
    if (!args.flag("quiet")) {
        const double v = std::pow(spec.cell, 3);
        const Eigen::Vector3i &n = res.maps.dims;
        const size_t map_bytes = (res.maps.workspace.size() + 7) / 8;
        std::printf("%s: %s, %zu bytes (2 maps of %zu bytes); grid %g m, %d x %d x %d = %zu cells; "
                    "orientation %s (%zu); workspace %.3f m^3 (%ld cells), interference-free "
                    "%.3f m^3, both %.3f m^3; workspace %.1f s, interference %.1f s, total %.1f s\n",
                    robot.name.c_str(), out->c_str(), res.image.size(), map_bytes, spec.cell,
                    n.x(), n.y(), n.z(), res.maps.workspace.size(), spec.orientations.spec.c_str(),
                    spec.orientations.items.size(), res.workspace_cells * v, res.workspace_cells,
                    res.free_cells * v, res.both_cells * v, res.workspace_seconds,
                    res.interference_seconds, total_s);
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
    const std::string bytes = read_binary(path);
    const endless_image_t img = parse_image(bytes, path);

    std::printf("%s: valid robot image, format version %u, %zu bytes, CRC-32 0x%08x\n",
                path.c_str(), img.version, bytes.size(),
                endless_image_crc32(reinterpret_cast<const uint8_t *>(bytes.data()),
                                    bytes.size() - 4));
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
                    bytes.size(), 1e6 * s / bench, 1e9 * s / bench / static_cast<double>(bytes.size()));
    }
    return 0;
}

} // namespace endless::cli
