// Robot images end to end: `endless pack` -> the C parser gives back the robot and the maps
// the host library computes (every cell), the C queries agree with the host grids at every
// cell centre and at random positions, the --c-array source compiles with the C compiler and
// parses, bad command lines exit 2 with one line and leave no file, and the images of
// tests/data/image/golden (written by the C++ writer the C writer replaced) come out again
// byte for byte, from `endless pack` and from encode_image.
#include <sys/wait.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "check.hpp"
#include "endless/host/certify.hpp"
#include "endless/host/error.hpp"
#include "endless/host/image.hpp"
#include "endless/host/interference.hpp"
#include "endless/host/output.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"
#include "endless/image.h"
#include "endless/kinematics.h"

namespace fs = std::filesystem;
using endless::test::slurp;
using namespace endless;

namespace
{

const std::string k_src = ENDLESS_SOURCE_DIR;

struct Run {
    int rc = -1;
    std::string out, err;
};

Run cli(const std::string &args, const std::string &dir)
{
    const std::string o = dir + "/cli.out", e = dir + "/cli.err";
    const std::string cmd = std::string(ENDLESS_CLI) + " " + args + " >" + o + " 2>" + e;
    const int st = std::system(cmd.c_str());
    Run r;
    r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.out = slurp(o);
    r.err = slurp(e);
    fs::remove(o);
    fs::remove(e);
    return r;
}

// the host's own maps of the same settings, 1 byte per cell
struct HostMaps {
    std::vector<unsigned char> ws, freecells;
    Eigen::Vector3i dims;
};

HostMaps host_maps(const Robot &robot, const std::string &orient, double cell)
{
    WorkspaceSpec ws;
    ws.method = PackSpec{}.method;
    ws.orientations = OrientationSet::parse(orient);
    ws.wrenches = WrenchSet::single(robot.wrench);
    ws.threads = 2;
    GridSpec g;
    g.cell = cell;
    const WorkspaceResult w = grid_workspace(robot, ws, g);
    InterferenceSpec is;
    is.orientations = ws.orientations;
    is.grid = g;
    is.threads = 2;
    const InterferenceMap m = numeric_interference_map(robot, is, CellRule::cell);
    HostMaps h;
    h.ws = w.grid;
    h.dims = w.grid_dims;
    for (unsigned char c : m.grid) {
        h.freecells.push_back(c ? 0 : 1);
    }
    return h;
}

size_t idx(const Eigen::Vector3i &n, int i, int j, int k)
{
    return static_cast<size_t>(i) +
           static_cast<size_t>(n.x()) * (static_cast<size_t>(j) + static_cast<size_t>(n.y()) * k);
}

// the documented query rule, from the host grids: the cells whose centres are the 8 grid
// nodes around p (docs/robot-image.md)
endless_image_pos_t host_verdict(const HostMaps &h, const Eigen::Vector3d &origin, double cell,
                                 const Eigen::Vector3d &p)
{
    int lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
        const double u = (p[a] - origin[a]) / cell;
        if (!(u >= 0 && u <= h.dims[a] - 1)) {
            return ENDLESS_IMAGE_POS_OUTSIDE_FRAME;
        }
        lo[a] = std::min(static_cast<int>(std::floor(u)), std::max(h.dims[a] - 2, 0));
        hi[a] = h.dims[a] >= 2 ? lo[a] + 1 : lo[a];
    }
    bool ws = true, fr = true;
    for (int k = lo[2]; k <= hi[2]; k++) {
        for (int j = lo[1]; j <= hi[1]; j++) {
            for (int i = lo[0]; i <= hi[0]; i++) {
                ws = ws && h.ws[idx(h.dims, i, j, k)];
                fr = fr && h.freecells[idx(h.dims, i, j, k)];
            }
        }
    }
    return !ws   ? ENDLESS_IMAGE_POS_NOT_WORKSPACE
           : !fr ? ENDLESS_IMAGE_POS_INTERFERENCE
                 : ENDLESS_IMAGE_POS_OK;
}

void test_round_trip(const std::string &dir)
{
    // Z12 with h_P = 0.2 (interference-free inside its workspace at fine cells) on a smaller
    // frame, so that a 15 cm grid with 72 yaw angles has cells of every kind and stays quick
    Robot robot = load_robot(k_src + "/robots/z12-interference.json");
    robot.frame.min = Eigen::Vector3d(-1.2, -1.2, 0.4);
    robot.frame.max = Eigen::Vector3d(1.2, 1.2, 2.8);
    // section 9 too: brakes of both master-commanded kinds and a force monitor
    robot.cables[1].winch.brake = {endless::Brake::Mode::controlword, 120, 80};
    robot.cables[2].winch.brake = {endless::Brake::Mode::output, 2000, 0};
    robot.cables[3].winch.force_monitor = {true, 0.25, 1.0 / 3.0, 12.5};
    const std::string robot_file = dir + "/zs.json";
    save_robot(robot, robot_file);
    const std::string img_file = dir + "/z12.img";
    const Run r = cli("pack '" + robot_file +
                          "' --grid 0.15 --orientation yaw:72 --threads 2 -o '" + img_file + "'",
                      dir);
    // stderr not a terminal: at most progress lines ("grid: 42% (...)", docs/output.md)
    bool only_progress = true;
    for (size_t at = 0; at < r.err.size();) {
        const size_t nl = r.err.find('\n', at);
        const std::string line =
            r.err.substr(at, nl == std::string::npos ? std::string::npos : nl - at);
        only_progress = only_progress && line.find("% (") != std::string::npos;
        at = nl == std::string::npos ? r.err.size() : nl + 1;
    }
    CHECK_MSG(r.rc == 0 && only_progress, "pack exits 0: " + r.err);
    CHECK_MSG(r.out.find("bytes") != std::string::npos &&
                  r.out.find("16 x 16 x 16") != std::string::npos,
              "pack prints a summary: " + r.out);
    const std::string bytes = slurp(img_file);
    const endless_image_t img = parse_image(bytes, img_file);

    // the robot: every field, through the robot file's own serialisation
    CHECK_MSG(robot_to_json(image_robot(img)) == robot_to_json(robot),
              "the image holds the robot file exactly");
    CHECK(img.brake[1].mode == ENDLESS_IMAGE_BRAKE_CONTROLWORD && img.brake[1].engage_ms == 120 &&
          img.brake[2].mode == ENDLESS_IMAGE_BRAKE_OUTPUT && img.force_monitor[3].given == 1 &&
          img.force_monitor[3].overload_margin_n == 1.0 / 3.0 && img.force_monitor[4].given == 0);
    const Run ins = cli("inspect '" + img_file + "'", dir);
    CHECK_MSG(ins.rc == 0 &&
                  ins.out.find("brake by controlword: engage 120 ms, release 80 ms") !=
                      std::string::npos &&
                  ins.out.find("brake by 0x60FE:1: engage 2000 ms") != std::string::npos &&
                  ins.out.find("force monitor: slack below 0.75 N") != std::string::npos,
              "inspect shows section 9: " + ins.out);
    const endless_model_f64_t m = robot.model();
    CHECK(img.model.m == m.m);
    bool same_model = true;
    for (int i = 0; i < m.m; i++) {
        for (int a = 0; a < 3; a++) {
            same_model = same_model && img.model.base[i][a] == m.base[i][a] &&
                         img.model.platform[i][a] == m.platform[i][a];
        }
        same_model =
            same_model && img.model.f_min[i] == m.f_min[i] && img.model.f_max[i] == m.f_max[i];
    }
    CHECK_MSG(same_model, "model equal bit for bit");

    // the orientation set expands to the host's
    const OrientationSet set = OrientationSet::parse("yaw:72");
    const uint32_t n = img.orientation.n[0] * img.orientation.n[1] * img.orientation.n[2];
    CHECK(n == set.items.size());
    bool same_set = true;
    for (uint32_t k = 0; k < n; k++) {
        double rpy[3];
        same_set = same_set &&
                   endless_image_orientation_at(&img.orientation, k, rpy) == ENDLESS_OK &&
                   rpy[0] == set.items[k].roll && rpy[1] == set.items[k].pitch &&
                   rpy[2] == set.items[k].yaw;
    }
    CHECK_MSG(same_set, "orientation set equal");

    // the maps: every cell, against the host library's maps computed here
    const HostMaps h = host_maps(robot, "yaw:72", 0.15);
    CHECK(img.workspace.nx == h.dims.x() && img.workspace.ny == h.dims.y() &&
          img.workspace.nz == h.dims.z());
    long differ = 0, ws_set = 0, fr_set = 0;
    for (int k = 0; k < h.dims.z(); k++) {
        for (int j = 0; j < h.dims.y(); j++) {
            for (int i = 0; i < h.dims.x(); i++) {
                const size_t b = idx(h.dims, i, j, k);
                const int w = endless_image_map_bit(&img.workspace, i, j, k);
                const int f = endless_image_map_bit(&img.interference, i, j, k);
                differ += (w != h.ws[b]) + (f != h.freecells[b]);
                ws_set += w;
                fr_set += f;
            }
        }
    }
    CHECK_MSG(differ == 0, std::to_string(differ) + " cells differ between image and host");
    const long cells = static_cast<long>(h.ws.size());
    CHECK_MSG(ws_set > 0 && ws_set < cells && fr_set > 0 && fr_set < cells,
              "both maps have set and clear cells (" + std::to_string(ws_set) + ", " +
                  std::to_string(fr_set) + " of " + std::to_string(cells) + ")");

    // queries: every cell centre, and random positions over (and a little beyond) the frame
    const Eigen::Vector3d origin(img.workspace.origin_m[0], img.workspace.origin_m[1],
                                 img.workspace.origin_m[2]);
    const double cell = img.workspace.cell_m;
    long disagree = 0, ok = 0, tested = 0;
    auto check_at = [&](const Eigen::Vector3d &p) {
        endless_image_pos_t v;
        const double q[3] = {p.x(), p.y(), p.z()};
        if (endless_image_check_position(&img, q, &v) != ENDLESS_OK) {
            disagree++;
            return;
        }
        disagree += v != host_verdict(h, origin, cell, p);
        ok += v == ENDLESS_IMAGE_POS_OK;
        tested++;
    };
    for (int k = 0; k < h.dims.z(); k++) {
        for (int j = 0; j < h.dims.y(); j++) {
            for (int i = 0; i < h.dims.x(); i++) {
                check_at(origin + cell * Eigen::Vector3d(i, j, k));
            }
        }
    }
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(-0.2, 1.2);
    for (int s = 0; s < 20000; s++) {
        const Eigen::Vector3d t(U(rng), U(rng), U(rng));
        check_at(robot.frame.min + t.cwiseProduct(robot.frame.max - robot.frame.min));
    }
    CHECK_MSG(disagree == 0, std::to_string(disagree) + " of " + std::to_string(tested) +
                                 " query verdicts differ from the host grids");
    CHECK_MSG(ok > 0, "some positions are accepted");

    // a whole path: the first offending sample is reported
    std::vector<std::array<double, 3>> path;
    for (int k = 0; k < h.dims.z(); k++) {
        for (int j = 0; j < h.dims.y(); j++) {
            for (int i = 0; i < h.dims.x(); i++) {
                const Eigen::Vector3d p = origin + cell * Eigen::Vector3d(i, j, k);
                path.push_back({p.x(), p.y(), p.z()});
            }
        }
    }
    size_t first = 0, want = path.size();
    for (size_t s = 0; s < path.size() && want == path.size(); s++) {
        if (host_verdict(h, origin, cell, Eigen::Vector3d(path[s][0], path[s][1], path[s][2])) !=
            ENDLESS_IMAGE_POS_OK) {
            want = s;
        }
    }
    endless_image_pos_t v;
    CHECK(endless_image_check_path(&img, reinterpret_cast<const double(*)[3]>(path.data()),
                                   path.size(), &first, &v) == ENDLESS_OK);
    CHECK_MSG(first == want,
              "path: first bad sample " + std::to_string(first) + ", host " + std::to_string(want));

    // inspect verifies and prints
    const Run in = cli("inspect '" + img_file + "' --bench 10", dir);
    CHECK_MSG(in.rc == 0 && in.out.find("valid robot image") != std::string::npos &&
                  in.out.find("worst-case load 57 %") != std::string::npos &&
                  in.out.find("us per parse") != std::string::npos,
              "inspect: " + in.out + in.err);
}

void test_c_array(const std::string &dir)
{
    const std::string img_file = dir + "/c8.img", c_file = dir + "/c8_image.c";
    const Run r = cli("pack '" + k_src + "/robots/cube8.json' --grid 0.5 --orientation constant " +
                          "--fmax 50 -o '" + img_file + "' --c-array '" + c_file +
                          "' --c-symbol cube8_image --quiet",
                      dir);
    CHECK_MSG(r.rc == 0 && r.out.empty() && r.err.empty(), "pack --c-array: " + r.err);
    const std::string bytes = slurp(img_file);
    const endless_image_t img = parse_image(bytes, img_file);
    CHECK(img.model.f_max[3] == 50.0);
    // a program linking the generated source and the parser library, built by the C compiler
    const std::string main_c = dir + "/main.c";
    write_file_atomic(
        main_c,
        "#include <stdio.h>\n#include \"endless/image.h\"\n"
        "extern const uint8_t cube8_image[];\nextern const size_t cube8_image_size;\n"
        "int main(void) {\n  endless_image_t img;\n  endless_image_fault_t f;\n"
        "  if (endless_image_parse(cube8_image, cube8_image_size, &img, &f) != ENDLESS_OK) {\n"
        "    printf(\"refused: %s\\n\", f.field);\n    return 1;\n  }\n"
        "  printf(\"%zu %08x %s %d\\n\", cube8_image_size,\n"
        "         (unsigned)endless_image_crc32(cube8_image, cube8_image_size), img.robot_name, "
        "img.model.m);\n"
        "  return 0;\n}\n");
    const std::string exe = dir + "/c8prog";
    const std::string cc =
        std::string(ENDLESS_C_COMPILER) + " -std=c11 -Wall -Wextra -Werror -I'" +
        ENDLESS_INCLUDE_DIR + "' -DENDLESS_MAX_CABLES=" + std::to_string(ENDLESS_MAX_CABLES) +
        " '" + main_c + "' '" + c_file + "' '" + ENDLESS_IMAGE_LIB + "' '" + ENDLESS_CORE_F64_LIB +
        "' '" + ENDLESS_BASE_LIB + "' -lm -o '" + exe + "' 2>'" + dir + "/cc.err'";
    CHECK_MSG(std::system(cc.c_str()) == 0,
              "the --c-array source compiles: " + slurp(dir + "/cc.err"));
    const std::string run = "'" + exe + "' >'" + dir + "/prog.out'";
    CHECK(std::system(run.c_str()) == 0);
    char want[128];
    std::snprintf(want, sizeof want, "%zu %08x cube8 8\n", bytes.size(),
                  static_cast<unsigned>(endless_image_crc32(
                      reinterpret_cast<const uint8_t *>(bytes.data()), bytes.size())));
    CHECK_MSG(slurp(dir + "/prog.out") == want,
              "the linked array is the image: " + slurp(dir + "/prog.out") + " vs " + want);
}

void test_orientations()
{
    for (const char *spec : {"constant", "rpy:0.1,-0.2,0.3", "yaw:360", "yaw:1", "range:yaw=-1:1:5",
                             "range:roll=-0.1:0.1:3,pitch=0.2:0.2:1,yaw=0:3:4"}) {
        const OrientationSet set = OrientationSet::parse(spec);
        const endless_image_orientation_t o = image_orientation(set);
        bool same = o.n[0] * o.n[1] * o.n[2] == set.items.size();
        for (size_t k = 0; same && k < set.items.size(); k++) {
            double rpy[3];
            same = endless_image_orientation_at(&o, static_cast<uint32_t>(k), rpy) == ENDLESS_OK &&
                   rpy[0] == set.items[k].roll && rpy[1] == set.items[k].pitch &&
                   rpy[2] == set.items[k].yaw;
        }
        CHECK_MSG(same, std::string("orientation set ") + spec + " round trips");
    }
    CHECK_THROWS(InputError, image_orientation(OrientationSet::parse("yaw:70000")), "65535");
}

void expect_bad(const std::string &args, const std::string &needle, const std::string &dir,
                const std::string &cmd)
{
    const Run r = cli(args, dir);
    const bool one_line =
        r.err.rfind("endless " + cmd + ": ", 0) == 0 && r.err.find('\n') == r.err.size() - 1;
    CHECK_MSG(r.rc == 2 && one_line && r.err.find(needle) != std::string::npos,
              "'" + args + "': exit " + std::to_string(r.rc) + ", stderr '" + r.err + "'");
}

void test_cli_errors(const std::string &dir)
{
    const std::string robot = k_src + "/robots/z12.json";
    const std::string bad = dir + "/bad";
    fs::create_directories(bad);
    const std::string o = " -o '" + bad + "/x.img'";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"pack '" + dir + "/nope.json'" + o, "nope.json"},
        {"pack '" + robot + "' --grid 0.001" + o, "--grid"},
        {"pack '" + robot + "' --grid 5cm" + o, "--grid"},
        {"pack '" + robot + "' --orientation yaw:0" + o, "orientation"},
        {"pack '" + robot + "' --orientation yaw:70000" + o, "65535"},
        {"pack '" + robot + "' --orientation spin" + o, "orientation"},
        {"pack '" + robot + "' --threads 0" + o, "--threads"},
        {"pack '" + robot + "' --anchor-zone 0" + o, "--anchor-zone"},
        {"pack '" + robot + "' --fmin 20" + o, "fmin"},
        {"pack '" + robot + "' --colour red" + o, "unknown option"},
        {"pack '" + robot + "'", "expected -o"},
        {"pack '" + robot + "' '" + robot + "'" + o, "robot file"},
        {"pack" + o, "robot file"},
        {"pack '" + robot + "' -o '" + bad + "/no-dir/x.img'", "does not exist"},
        {"pack '" + robot + "' -o '" + bad + "'", "is a directory"},
        {"pack '" + robot + "'" + o + " --c-array '" + bad + "/x.img'", "same file"},
        {"pack '" + robot + "'" + o + " --c-array '" + bad + "/none/x.c'", "--c-array"},
        {"pack '" + robot + "'" + o + " --c-array '" + bad + "/x.c' --c-symbol 9lives",
         "C identifier"},
        {"inspect '" + dir + "/nope.img'", "cannot open"},
        {"inspect", "robot image"},
        {"inspect '" + bad + "'", "is a directory"},
        {"inspect '" + robot + "' --bench -1", "--bench"},
        {"inspect '" + robot + "'", "bad magic"},
    };
    for (const auto &c : cases) {
        expect_bad(c.first, c.second, dir, c.first.substr(0, c.first.find(' ')));
        CHECK_MSG(fs::is_empty(bad), "no file left by '" + c.first + "'");
    }
    { // a robot the format cannot hold is refused before the computation
        // (save_robot refuses such a name, so the file is made by hand)
        std::string text = robot_to_json(load_robot(robot));
        const size_t at = text.find("\"name\": \"");
        CHECK(at != std::string::npos);
        text.insert(at + 9, std::string(40, 'z'));
        write_file_atomic(dir + "/long-name.json", text);
        expect_bad("pack '" + dir + "/long-name.json'" + o, "1 to 31 printable ASCII characters",
                   dir, "pack");
        CHECK(fs::is_empty(bad));
        fs::remove(dir + "/long-name.json");
    }
    // a corrupted and a truncated image: one line naming the reason and the field
    const std::string good = slurp(dir + "/z12.img");
    std::string flipped = good;
    flipped[700] = static_cast<char>(flipped[700] ^ 4);
    write_file_atomic(bad + "/flip.img", flipped);
    expect_bad("inspect '" + bad + "/flip.img'", "CRC mismatch: crc32", dir, "inspect");
    write_file_atomic(bad + "/cut.img", good.substr(0, good.size() - 1));
    expect_bad("inspect '" + bad + "/cut.img'", "truncated image: header.total_size", dir,
               "inspect");
    CHECK(cli("pack --help", dir).rc == 0);
    CHECK(cli("inspect --help", dir).rc == 0);
    for (const auto &e : fs::directory_iterator(dir)) {
        CHECK_MSG(e.path().filename().string().find(".tmp") == std::string::npos,
                  "no temporary left: " + e.path().string());
    }
}

} // namespace

// tests/data/image/golden/cases.txt: IMAGE ROBOT GRID ORIENTATION per line
void test_golden(const std::string &dir)
{
    const std::string gdir = k_src + "/tests/data/image/golden";
    std::stringstream cases(slurp(gdir + "/cases.txt"));
    std::string line;
    int n = 0;
    while (std::getline(cases, line)) {
        if (line.empty() || line[0] == '#') {
            continue;
        }
        std::stringstream ss(line);
        std::string img, robot, grid, orient;
        ss >> img >> robot >> grid >> orient;
        const std::string golden = slurp(gdir + "/" + img);
        CHECK_MSG(!golden.empty(), img + ": golden image readable");
        // the whole chain: maps computed again, written by the C writer (--method icf: the
        // goldens were packed when ICF made the workspace map; nearest is pack's default since)
        const Run r = cli("pack '" + k_src + "/" + robot + "' --grid " + grid + " --orientation '" +
                              orient + "' --method icf --quiet -o '" + dir + "/" + img + "'",
                          dir);
        CHECK_MSG(r.rc == 0, img + ": endless pack: " + r.err);
        CHECK_MSG(slurp(dir + "/" + img) == golden, img + ": endless pack writes the golden bytes");
        // encode_image alone, from the golden's own robot and maps (no workspace numerics)
        const endless_image_t view = parse_image(golden, img);
        ImageMaps maps;
        maps.cell = view.workspace.cell_m;
        maps.dims = Eigen::Vector3i(view.workspace.nx, view.workspace.ny, view.workspace.nz);
        for (int k = 0; k < maps.dims.z(); k++) {
            for (int j = 0; j < maps.dims.y(); j++) {
                for (int i = 0; i < maps.dims.x(); i++) {
                    maps.workspace.push_back(static_cast<unsigned char>(
                        endless_image_map_bit(&view.workspace, i, j, k)));
                    maps.free.push_back(static_cast<unsigned char>(
                        endless_image_map_bit(&view.interference, i, j, k)));
                }
            }
        }
        CHECK_MSG(encode_image(image_robot(view), OrientationSet::parse(orient), maps) == golden,
                  img + ": encode_image writes the golden bytes");
        n++;
    }
    CHECK_MSG(n >= 4, "cases.txt names the shipped robots");
}

// Section 10 (certified map): a version-1 image still parses (no certified map); `endless pack
// --certify` writes the map the library computes and the three-valued file; the position query
// refuses a cell the certified map lacks; a version-1 header with section 10 is refused.
void test_certified(const std::string &dir)
{
    const endless_image_t v1 =
        parse_image(slurp(k_src + "/tests/data/image/z12-small-v1.img"), "v1");
    CHECK_MSG(v1.version == 1 && v1.certified.bits == nullptr, "a version-1 image parses");

    const Robot robot = load_robot(k_src + "/robots/z12.json");
    const std::string img_file = dir + "/cert.img", map_file = dir + "/cert.u8";
    const Run r =
        cli("pack '" + k_src + "/robots/z12.json' --grid 0.5 --orientation yaw:36 --certify " +
                "--certify-map '" + map_file + "' --quiet -o '" + img_file + "'",
            dir);
    CHECK_MSG(r.rc == 0, "endless pack --certify: " + r.err);
    const std::string bytes = slurp(img_file), tri = slurp(map_file);
    const endless_image_t img = parse_image(bytes, "cert.img");
    CHECK_MSG(img.version == 2 && img.certified.bits != nullptr, "the image has a certified map");
    const long cells = long(img.workspace.nx) * img.workspace.ny * img.workspace.nz;
    CHECK_MSG(long(tri.size()) == cells, "one byte per cell in --certify-map");
    long mismatch = 0, bad_state = 0;
    for (long c = 0; c < long(tri.size()); c++) {
        const uint32_t i = uint32_t(c % img.workspace.nx),
                       j = uint32_t(c / img.workspace.nx % img.workspace.ny),
                       k = uint32_t(c / img.workspace.nx / img.workspace.ny);
        bad_state += tri[size_t(c)] > 2 ? 1 : 0;
        mismatch += (tri[size_t(c)] == cert_inside) !=
                    (endless_image_map_bit(&img.certified, i, j, k) != 0);
    }
    CHECK_MSG(bad_state == 0 && mismatch == 0, "the image's certified bits are the inside cells");
    CertifySpec cs;
    cs.cell = 0.5;
    cs.yaw = YawSet::from(OrientationSet::parse("yaw:36"));
    const CertifiedMap lib = certify_workspace(robot, cs);
    CHECK_MSG(std::string(lib.state.begin(), lib.state.end()) == tri,
              "pack's three-valued map is certify_workspace's");
    // only the cells whose centre lies in a box (--certify-box): the others stay undecided,
    // the rest as in the whole map
    CertifySpec part = cs;
    part.only.min = robot.frame.min + Eigen::Vector3d::Constant(0.9);
    part.only.max = robot.frame.max - Eigen::Vector3d::Constant(0.9);
    const CertifiedMap sub = certify_workspace(robot, part);
    long in_box = 0, sub_bad = 0;
    for (long c = 0; c < long(sub.state.size()); c++) {
        const Eigen::Vector3d ctr =
            sub.box.min + sub.cell * Eigen::Vector3d(double(c % sub.dims.x()) + 0.5,
                                                     double(c / sub.dims.x() % sub.dims.y()) + 0.5,
                                                     double(c / sub.dims.x() / sub.dims.y()) + 0.5);
        const bool inb = (ctr.array() >= part.only.min.array()).all() &&
                         (ctr.array() <= part.only.max.array()).all();
        in_box += inb ? 1 : 0;
        sub_bad += sub.state[size_t(c)] !=
                           (inb ? lib.state[size_t(c)] : static_cast<unsigned char>(cert_undecided))
                       ? 1
                       : 0;
    }
    CHECK_MSG(in_box > 0 && in_box < long(sub.state.size()) && sub_bad == 0,
              "a certify box: its cells as in the whole map, the others undecided (" +
                  std::to_string(sub_bad) + " differ)");
    expect_bad("pack '" + k_src + "/robots/z12.json' --grid 0.5 --certify --certify-box " +
                   "1:1:1:0:2:2 -o '" + dir + "/x.img'",
               "--certify-box: expected X0 < X1", dir, "pack");
    expect_bad("pack '" + k_src + "/robots/z12.json' --grid 0.5 --certify-box " +
                   "0:0:1:1:1:2 -o '" + dir + "/x.img'",
               "--certify-box applies to --certify only", dir, "pack");

    // the query: ws and free maps everywhere set, the certified map with one cell cleared
    ImageMaps maps;
    maps.cell = 0.5;
    maps.dims = Eigen::Vector3i(img.workspace.nx, img.workspace.ny, img.workspace.nz);
    maps.workspace.assign(size_t(cells), 1);
    maps.free.assign(size_t(cells), 1);
    maps.certified.assign(size_t(cells), 1);
    const std::string all = encode_image(robot, OrientationSet::parse("yaw:36"), maps);
    const Eigen::Vector3d p = robot.frame.min + Eigen::Vector3d(1.2, 1.2, 1.2);
    endless_image_pos_t v = ENDLESS_IMAGE_POS_OUTSIDE_FRAME;
    endless_image_t view = parse_image(all, "all");
    CHECK_MSG(endless_image_check_position(&view, p.data(), &v) == ENDLESS_OK &&
                  v == ENDLESS_IMAGE_POS_OK,
              "every map set: accepted");
    // p lies between the centres of cells 1 and 2 on each axis: clear cell (2, 2, 2)
    maps.certified[size_t(2 + maps.dims.x() * (2 + maps.dims.y() * 2))] = 0;
    const std::string one = encode_image(robot, OrientationSet::parse("yaw:36"), maps);
    view = parse_image(one, "one");
    CHECK_MSG(endless_image_check_position(&view, p.data(), &v) == ENDLESS_OK &&
                  v == ENDLESS_IMAGE_POS_NOT_CERTIFIED,
              "a cell not certified: refused (NOT_CERTIFIED)");
    maps.certified.clear(); // no section 10: the workspace and free maps decide
    // the view points into the image's bytes: keep them alive while it is read
    const std::string none = encode_image(robot, OrientationSet::parse("yaw:36"), maps);
    view = parse_image(none, "none");
    CHECK_MSG(view.certified.bits == nullptr &&
                  endless_image_check_position(&view, p.data(), &v) == ENDLESS_OK &&
                  v == ENDLESS_IMAGE_POS_OK,
              "no certified map: accepted");
    // version 1 with section 10: refused
    std::string old = one;
    old[8] = 1;
    const uint32_t crc =
        endless_image_crc32(reinterpret_cast<const uint8_t *>(old.data()), old.size() - 4);
    for (int b = 0; b < 4; b++) {
        old[old.size() - 4 + size_t(b)] = static_cast<char>((crc >> (8 * b)) & 0xffu);
    }
    CHECK_THROWS(InputError, parse_image(old, "v1+cert"), "sections[7].id");
    expect_bad("pack '" + k_src + "/robots/z12.json' --grid 0.5 --certify --orientation " +
                   "range:roll=0:0.1:2,yaw=0:1:3 -o '" + dir + "/x.img'",
               "varies roll or pitch", dir, "pack");
    expect_bad("pack '" + k_src + "/robots/z12.json' --grid 0.5 --certify-depth 1 -o '" + dir +
                   "/x.img'",
               "--certify-depth applies to --certify only", dir, "pack");
}

// Section 11 (cable model): `endless pack` of robots/z12-cable.json writes every cable's
// pulley and EA, the parser and image_robot give them back, and the core's lengths from the
// image are the robot file's; robots/z12.json's image carries no section 11.
void test_cable_model(const std::string &dir)
{
    const std::string img_file = dir + "/cable.img";
    const Run r = cli("pack '" + k_src + "/robots/z12-cable.json' --grid 0.5 --orientation yaw:8 " +
                          "--quiet -o '" + img_file + "'",
                      dir);
    CHECK_MSG(r.rc == 0, "endless pack robots/z12-cable.json: " + r.err);
    const std::string bytes = slurp(img_file);
    const endless_image_t img = parse_image(bytes, "cable.img");
    const Robot robot = load_robot(k_src + "/robots/z12-cable.json");
    CHECK_MSG(img.model.m == robot.cables.size(), "every cable");
    int same = 0;
    for (size_t i = 0; i < robot.cables.size(); i++) {
        const Cable &c = robot.cables[i];
        same += img.model.pulley[i] == 1 && c.pulley &&
                img.model.pulley_radius_m[i] == c.pulley_radius_m &&
                img.model.pulley_axis[i][0] == c.pulley_axis[0] &&
                img.model.pulley_axis[i][1] == c.pulley_axis[1] &&
                img.model.pulley_axis[i][2] == c.pulley_axis[2] && img.ea_n[i] == c.ea_n &&
                c.ea_n > 0.0;
    }
    CHECK_MSG(same == int(robot.cables.size()), "each cable's pulley and EA in section 11");
    const Robot back = image_robot(img);
    int back_same = 0;
    for (size_t i = 0; i < robot.cables.size(); i++) {
        back_same += back.cables[i].pulley &&
                     back.cables[i].pulley_axis == robot.cables[i].pulley_axis &&
                     back.cables[i].pulley_radius_m == robot.cables[i].pulley_radius_m &&
                     back.cables[i].ea_n == robot.cables[i].ea_n;
    }
    CHECK_MSG(back_same == int(robot.cables.size()), "image_robot gives them back");
    // the lengths the firmware computes from the image are the robot file's
    const endless_model_f64_t from_file = robot.model();
    endless_data_f64_t a, b;
    endless_data_init_f64(&from_file, &a, nullptr);
    endless_data_init_f64(&img.model, &b, nullptr);
    endless_pose_f64_t pose{};
    pose.r[2] = 1.5;
    pose.R[0] = pose.R[4] = pose.R[8] = 1.0;
    CHECK_MSG(endless_ik_f64(&from_file, &pose, &a) == ENDLESS_OK &&
                  endless_ik_f64(&img.model, &pose, &b) == ENDLESS_OK,
              "IK at the centre");
    bool lengths_same = true;
    for (int i = 0; i < img.model.m; i++) {
        lengths_same = lengths_same && a.length[i] == b.length[i] && b.wrap[i] > 0.0;
    }
    CHECK_MSG(lengths_same, "the image's pulley lengths are the robot file's");
    // a rigid, straight robot: no section 11
    const std::string plain = dir + "/plain.img";
    const Run p =
        cli("pack '" + k_src + "/robots/z12.json' --grid 0.5 --orientation yaw:8 --quiet -o '" +
                plain + "'",
            dir);
    CHECK_MSG(p.rc == 0, "endless pack robots/z12.json: " + p.err);
    const std::string pb = slurp(plain);
    const uint32_t count = uint32_t(uint8_t(pb[16])) | uint32_t(uint8_t(pb[17])) << 8;
    bool has11 = false;
    for (uint32_t k = 0; k < count; k++) {
        has11 = has11 || uint8_t(pb[24 + 16 * k]) == ENDLESS_IMAGE_SEC_CABLE;
    }
    CHECK_MSG(!has11 && count == 8, "robots/z12.json's image has the eight sections of before");
    const std::string cb = bytes;
    CHECK_MSG(cb.size() == pb.size() + 16 + 12 * ENDLESS_IMAGE_CABLE_MODEL_SIZE,
              "section 11 adds its table entry and 12 x 48 bytes");
}

int main()
{
    const std::string dir = endless::test::temp_dir("image");
    endless::test::run("round trip", [&] { test_round_trip(dir); });
    endless::test::run("c array", [&] { test_c_array(dir); });
    endless::test::run("orientations", [] { test_orientations(); });
    endless::test::run("cli errors", [&] { test_cli_errors(dir); });
    endless::test::run("golden", [&] { test_golden(dir); });
    endless::test::run("certified", [&] { test_certified(dir); });
    endless::test::run("cable model", [&] { test_cable_model(dir); });
    fs::remove_all(dir);
    return endless::test::finish();
}
