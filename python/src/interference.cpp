// Cable-cable interference (regions, maps, the interference-free workspace, clearance) and
// robot images (pack, inspect).
#include <cstring>

#include "common.hpp"
#include "endless/host/image.hpp"
#include "endless/host/interference.hpp"

namespace endless::py
{

namespace
{

struct Image {
    nb::bytes data;
    uint32_t version = 0, crc32 = 0;
    Robot robot;
    RowsX3 orientations;
    double cell_m = 0;
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    Array<uint8_t> workspace, free;
};

Array<uint8_t> image_map(const endless_image_map_t &map)
{
    Out<uint8_t> out({map.nz, map.ny, map.nx});
    size_t q = 0;
    for (uint32_t k = 0; k < map.nz; k++) {
        for (uint32_t j = 0; j < map.ny; j++) {
            for (uint32_t i = 0; i < map.nx; i++) {
                out.data()[q++] = static_cast<uint8_t>(endless_image_map_bit(&map, i, j, k));
            }
        }
    }
    return out.release();
}

Image inspect(nb::bytes data, const std::string &source)
{
    const std::string bytes(data.c_str(), data.size());
    const endless_image_t img = parse_image(bytes, source);
    Image out;
    out.data = data;
    out.version = img.version;
    uint32_t crc = 0;
    std::memcpy(&crc, bytes.data() + bytes.size() - 4, 4);
    out.crc32 = crc;
    out.robot = image_robot(img);
    const uint32_t n =
        static_cast<uint32_t>(img.orientation.n[0]) * img.orientation.n[1] * img.orientation.n[2];
    out.orientations.resize(n, 3);
    for (uint32_t k = 0; k < n; k++) {
        double rpy[3];
        (void)endless_image_orientation_at(&img.orientation, k, rpy);
        out.orientations.row(k) << rpy[0], rpy[1], rpy[2];
    }
    out.cell_m = img.workspace.cell_m;
    out.origin = Eigen::Vector3d(img.workspace.origin_m[0], img.workspace.origin_m[1],
                                 img.workspace.origin_m[2]);
    out.workspace = image_map(img.workspace);
    out.free = image_map(img.interference);
    return out;
}

CellRule parse_rule(const std::string &rule, bool &geometric)
{
    geometric = rule == "geometric";
    if (rule == "geometric" || rule == "cell") {
        return CellRule::cell;
    }
    if (rule == "centre") {
        return CellRule::centre;
    }
    throw InputError("rule: expected geometric, centre or cell, found '" + rule + "'");
}

} // namespace

void bind_interference(nb::module_ &m)
{
    nb::class_<InterferenceMap>(m, "InterferenceMap", "Cells where two cables interfere.")
        .def_ro("method", &InterferenceMap::method,
                "'geometric', 'numeric-centre' or 'numeric-cell'.")
        .def_prop_ro(
            "grid", [](const InterferenceMap &r) { return grid_array(r.grid, r.dims); },
            nb::rv_policy::reference, "(nz, ny, nx) uint8, 1 = some pair interferes in the cell.")
        .def_prop_ro(
            "cell", [](const InterferenceMap &r) { return r.grid_spec.cell; }, "Cell size [m].")
        .def_prop_ro(
            "box", [](const InterferenceMap &r) { return box_rows(r.grid_spec.box); },
            "(2, 3) the box the cells cover [m].")
        .def_ro("cells_set", &InterferenceMap::cells_set)
        .def_ro("volume_m3", &InterferenceMap::volume_m3, "[m^3]")
        .def_ro("pairs", &InterferenceMap::pairs, "Every pair checked (i < j, 0-based).")
        .def_ro("pair_cells", &InterferenceMap::pair_cells, "Cells where that pair interferes.")
        .def_ro("evaluations", &InterferenceMap::evaluations)
        .def_ro("seconds", &InterferenceMap::seconds, "Wall time [s].");
    nb::class_<InterferenceFree>(m, "InterferenceFree", "Workspace cells minus interference cells.")
        .def_ro("workspace_cells", &InterferenceFree::workspace_cells)
        .def_ro("interference_cells", &InterferenceFree::interference_cells)
        .def_ro("overlap_cells", &InterferenceFree::overlap_cells)
        .def_ro("free_cells", &InterferenceFree::free_cells)
        .def_ro("workspace_m3", &InterferenceFree::workspace_m3)
        .def_ro("interference_m3", &InterferenceFree::interference_m3)
        .def_ro("free_m3", &InterferenceFree::free_m3)
        .def_ro("clearance_m", &InterferenceFree::clearance_m,
                "Smallest distance between the centres of a workspace cell and an interference "
                "cell [m]; 0 when they overlap, -1 when either is empty.")
        .def_ro("clearance_workspace", &InterferenceFree::clearance_workspace, "(3,) [m]")
        .def_ro("clearance_interference", &InterferenceFree::clearance_interference, "(3,) [m]")
        .def_ro("free_mesh", &InterferenceFree::free_mesh)
        .def_ro("interference_mesh", &InterferenceFree::interference_mesh);
    nb::class_<CableClearance>(m, "CableClearance", "The closest two cables come.")
        .def_ro("distance_m", &CableClearance::distance_m,
                "Smallest axis distance minus the diameter [m] (< 0: interference; inf: no pair "
                "or no position).")
        .def_ro("i", &CableClearance::i)
        .def_ro("j", &CableClearance::j)
        .def_ro("r", &CableClearance::r, "(3,) position [m].")
        .def_ro("roll", &CableClearance::roll, "[rad]")
        .def_ro("pitch", &CableClearance::pitch, "[rad]")
        .def_ro("yaw", &CableClearance::yaw, "[rad]")
        .def_ro("evaluations", &CableClearance::evaluations);
    nb::class_<PackResult>(m, "PackResult", "A robot image and its maps.")
        .def_prop_ro(
            "image", [](const PackResult &r) { return nb::bytes(r.image.data(), r.image.size()); },
            "The image bytes (docs/robot-image.md).")
        .def_prop_ro(
            "workspace",
            [](const PackResult &r) { return grid_array(r.maps.workspace, r.maps.dims); },
            nb::rv_policy::reference, "(nz, ny, nx) uint8, 1 = in the total-orientation workspace.")
        .def_prop_ro(
            "free", [](const PackResult &r) { return grid_array(r.maps.free, r.maps.dims); },
            nb::rv_policy::reference, "(nz, ny, nx) uint8, 1 = free of interference.")
        .def_prop_ro(
            "cell", [](const PackResult &r) { return r.maps.cell; }, "[m]")
        .def_ro("workspace_cells", &PackResult::workspace_cells)
        .def_ro("free_cells", &PackResult::free_cells)
        .def_ro("both_cells", &PackResult::both_cells);
    nb::class_<Image>(m, "Image", "A parsed robot image (`endless inspect`).")
        .def_ro("data", &Image::data)
        .def_ro("version", &Image::version)
        .def_ro("crc32", &Image::crc32)
        .def_ro("robot", &Image::robot)
        .def_ro("orientations", &Image::orientations, "(K, 3) roll, pitch, yaw [rad].")
        .def_ro("cell_m", &Image::cell_m)
        .def_ro("origin", &Image::origin, "(3,) centre of cell (0, 0, 0) [m].")
        .def_ro("workspace", &Image::workspace, nb::rv_policy::reference,
                "(nz, ny, nx) uint8 workspace map.")
        .def_ro("free", &Image::free, nb::rv_policy::reference,
                "(nz, ny, nx) uint8 interference-free map.");

    m.def(
        "interference_map",
        [](const Robot &robot, const OrientationSet &orientations, double cell,
           const std::optional<std::array<Vec3, 2>> &box, double anchor_zone_m,
           const std::string &rule, int threads) {
            InterferenceSpec spec;
            spec.orientations = orientations;
            spec.grid.cell = cell;
            spec.grid.box = box_of(box, "box");
            spec.anchor_zone_m = anchor_zone_m;
            check_threads(threads);
            spec.threads = threads;
            bool geometric = false;
            const CellRule r = parse_rule(rule, geometric);
            nb::gil_scoped_release release;
            return geometric ? geometric_interference_map(robot, spec)
                             : numeric_interference_map(robot, spec, r);
        },
        nb::arg("robot"), nb::arg("orientations"), nb::arg("cell") = 0.05,
        nb::arg("box") = nb::none(), nb::arg("anchor_zone_m") = 0.1, nb::arg("rule") = "cell",
        nb::arg("threads") = 1,
        "Interference map on the workspace grid (cell [m], box (2, 3) [m] or None: the frame). "
        "rule 'geometric': the swept regions at each centre; 'centre' / 'cell': numeric "
        "distance test at the centre / anywhere in the cell (conservative). anchor_zone_m: "
        "largest excluded contact zone at a shared anchor [m]. GIL released.");
    m.def(
        "interference_free",
        [](const WorkspaceResult &ws, const InterferenceMap &map) {
            nb::gil_scoped_release release;
            return interference_free(ws, map);
        },
        nb::arg("workspace"), nb::arg("map"),
        "The interference-free workspace of a grid() result and a map of the same grid.");
    m.def(
        "cable_clearance",
        [](const Robot &robot, const Positions &points, const OrientationSet &orientations,
           int threads) {
            check_threads(threads);
            std::vector<Eigen::Vector3d> pts(points.shape(0));
            for (size_t i = 0; i < pts.size(); i++) {
                pts[i] = Eigen::Vector3d(points(i, 0), points(i, 1), points(i, 2));
            }
            nb::gil_scoped_release release;
            return min_cable_clearance(robot, pts, orientations, threads);
        },
        nb::arg("robot"), nb::arg("points"), nb::arg("orientations"), nb::arg("threads") = 1,
        "The closest two cables without a shared anchor come over positions (N, 3) [m] and the "
        "set's orientations.");
    const char *region_doc = "Triangles of every pair's interference wedges (eq. 6-7) for each "
                             "orientation (a set, or (K, 3, 3) rotation matrices), clipped to "
                             "box ((2, 3) [m], None: the frame).";
    m.def(
        "region_mesh",
        [](const Robot &robot, const OrientationSet &orientations,
           const std::optional<std::array<Vec3, 2>> &box) {
            std::vector<Eigen::Matrix3d> rots;
            for (const auto &o : orientations.items) {
                rots.push_back(o.R());
            }
            return region_mesh(robot, rots, box ? box_of(box, "box") : robot.frame);
        },
        nb::arg("robot"), nb::arg("orientations"), nb::arg("box") = nb::none(), region_doc);
    m.def(
        "region_mesh",
        [](const Robot &robot,
           nb::ndarray<const double, nb::shape<-1, 3, 3>, nb::c_contig, nb::device::cpu> rotations,
           const std::optional<std::array<Vec3, 2>> &box) {
            std::vector<Eigen::Matrix3d> rots(rotations.shape(0));
            for (size_t k = 0; k < rots.size(); k++) {
                for (int i = 0; i < 3; i++) {
                    for (int j = 0; j < 3; j++) {
                        rots[k](i, j) = rotations(k, i, j);
                    }
                }
                if (!rots[k].allFinite()) {
                    throw InputError("rotations[" + std::to_string(k) +
                                     "]: expected finite numbers");
                }
            }
            return region_mesh(robot, rots, box ? box_of(box, "box") : robot.frame);
        },
        nb::arg("robot"), nb::arg("rotations"), nb::arg("box") = nb::none(), region_doc);
    m.def(
        "pack",
        [](const Robot &robot, const OrientationSet &orientations, double cell,
           double anchor_zone_m, int threads, const std::string &method) {
            check_threads(threads);
            PackSpec spec;
            spec.method = parse_method(method);
            spec.orientations = orientations;
            spec.cell = cell;
            spec.anchor_zone_m = anchor_zone_m;
            spec.threads = threads;
            (void)image_orientation(orientations);
            check_image_limits(robot);
            nb::gil_scoped_release release;
            return pack_image(robot, spec);
        },
        nb::arg("robot"), nb::arg("orientations"), nb::arg("cell") = 0.05,
        nb::arg("anchor_zone_m") = 0.1, nb::arg("threads") = 1, nb::arg("method") = "nearest",
        "The robot image the firmware reads (`endless pack`): the workspace map by `method` "
        "(default nearest, exact; as `endless pack --method`) and the conservative interference "
        "map over the frame with cells of `cell` [m].");
    m.def("inspect", &inspect, nb::arg("data"), nb::arg("source") = "<bytes>",
          "Parse and check a robot image (`endless inspect`); InputError('SOURCE: REASON: FIELD "
          "(byte OFFSET)') as the CLI.");
}

} // namespace endless::py
