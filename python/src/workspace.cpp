// Workspaces: hull and grid, results as arrays, meshes and volumes.
#include <nanobind/stl/variant.h>

#include <variant>

#include "common.hpp"
#include "endless/host/output.hpp"
#include "endless/host/workspace.hpp"

namespace endless::py
{

namespace
{

using Tri = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
// One wrench (6,), or a box of wrenches [lo, hi] (2, 6) as --wrench-box LO:HI of the CLI.
using WrenchArg = std::optional<std::variant<Vec6, std::array<Vec6, 2>>>;

WrenchSet wrench_set(const Robot &robot, const WrenchArg &w)
{
    if (!w || std::holds_alternative<Vec6>(*w)) {
        return WrenchSet::single(
            wrench_or(robot, w ? std::optional<Vec6>(std::get<Vec6>(*w)) : std::nullopt));
    }
    const auto &box = std::get<std::array<Vec6, 2>>(*w);
    WrenchSet ws;
    ws.lo = wrench_or(robot, box[0]);
    ws.hi = wrench_or(robot, box[1]);
    for (int k = 0; k < 6; k++) {
        if (ws.lo[k] > ws.hi[k]) {
            throw InputError("wrench-box: expected LO <= HI in every component");
        }
    }
    return ws;
}

Tri triangles(const Mesh &mesh)
{
    Tri t(static_cast<Eigen::Index>(mesh.triangles.size()), 3);
    for (size_t i = 0; i < mesh.triangles.size(); i++) {
        t.row(static_cast<Eigen::Index>(i)) = mesh.triangles[i].transpose();
    }
    return t;
}

WorkspaceSpec workspace_spec(const Robot &robot, const OrientationSet &orientations,
                             const std::string &method, const std::string &criterion,
                             const WrenchArg &wrench, int threads, double dykstra_tol,
                             int dykstra_iter)
{
    WorkspaceSpec spec;
    spec.method = parse_method(method);
    spec.orientations = orientations;
    spec.criterion = parse_criterion(criterion);
    check_threads(threads);
    spec.threads = threads;
    spec.dykstra = dykstra_options(dykstra_tol, dykstra_iter);
    spec.wrenches = wrench_set(robot, wrench);
    {
        PoseEvaluator probe(robot, spec.method, spec.dykstra);
    } // as the CLI, before any work
    return spec;
}

} // namespace

void bind_workspace(nb::module_ &m)
{
    nb::class_<Mesh>(m, "Mesh", "A triangle mesh, counter-clockwise seen from outside.")
        .def_prop_ro(
            "vertices", [](const Mesh &mesh) { return rows(mesh.vertices); },
            "(V, 3) vertices [m].")
        .def_prop_ro("triangles", &triangles, "(T, 3) vertex indices (int32).")
        .def_prop_ro("volume", &Mesh::volume, "Signed volume by the divergence theorem [m^3].")
        .def_prop_ro(
            "bbox", [](const Mesh &mesh) { return box_rows(mesh.bbox()); },
            "(2, 3) bounding box [m].")
        .def(
            "write_ply", [](const Mesh &mesh, const std::string &path) { write_ply(path, mesh); },
            nb::arg("path"),
            "ASCII PLY [m], as the CLI writes mesh.ply (atomically); Error on I/O failure.")
        .def(
            "write_stl",
            [](const Mesh &mesh, const std::string &path, const std::string &name) {
                write_stl(path, mesh, name);
            },
            nb::arg("path"), nb::arg("name") = "",
            "Binary STL [m], as the CLI writes mesh.stl (atomically); Error on I/O failure.");

    nb::class_<WorkspaceResult>(m, "Workspace", "A total-orientation (or inclusion) workspace.")
        .def_ro("method_used", &WorkspaceResult::method_used, "'hull' or 'grid'.")
        .def_ro("volume_m3", &WorkspaceResult::volume_m3,
                "Volume [m^3] (as the CLI's "
                "report.json).")
        .def_prop_ro(
            "bbox", [](const WorkspaceResult &r) { return box_rows(r.bbox); },
            "(2, 3) bounding box [m].")
        .def_ro("poses_tested", &WorkspaceResult::poses_tested, "Positions evaluated.")
        .def_ro("evaluations", &WorkspaceResult::evaluations,
                "Pose x orientation x wrench evaluations.")
        .def_ro("feasible_points", &WorkspaceResult::feasible_points,
                "grid: cells in; hull: vertices.")
        .def_ro("dykstra_nonconverged", &WorkspaceResult::dykstra_nonconverged)
        .def_ro("seconds", &WorkspaceResult::seconds, "Wall time [s].")
        .def_ro("cpu_seconds", &WorkspaceResult::cpu_seconds, "CPU time [s].")
        .def_ro("threads", &WorkspaceResult::threads)
        .def_ro("mesh", &WorkspaceResult::mesh,
                "hull: the star-shaped mesh; grid: the boundary faces of the cells in.")
        .def_prop_ro(
            "points", [](const WorkspaceResult &r) { return rows(r.points); },
            "grid: (P, 3) centres of the cells in the workspace [m].")
        .def_prop_ro(
            "grid", [](const WorkspaceResult &r) { return grid_array(r.grid, r.grid_dims); },
            nb::rv_policy::reference,
            "grid: (nz, ny, nx) uint8, 1 = cell in; cell (i, j, k) has centre box[0] + "
            "((i, j, k) + 1/2) cell.")
        .def_prop_ro(
            "cell", [](const WorkspaceResult &r) { return r.grid_spec.cell; },
            "grid: cell size [m].")
        .def_prop_ro(
            "box", [](const WorkspaceResult &r) { return box_rows(r.grid_spec.box); },
            "grid: (2, 3) the box the cells cover [m].");

    m.def(
        "hull",
        [](const Robot &robot, const OrientationSet &orientations, const std::string &method,
           int depth, double tolerance, const Vec3 &center, double max_radius,
           const std::string &criterion, const WrenchArg &wrench, int threads, double dykstra_tol,
           int dykstra_iter) {
            const WorkspaceSpec spec = workspace_spec(robot, orientations, method, criterion,
                                                      wrench, threads, dykstra_tol, dykstra_iter);
            HullSpec h;
            h.depth = depth;
            h.tolerance = tolerance;
            h.center = vec(center);
            h.max_radius = max_radius;
            nb::gil_scoped_release release;
            return hull_workspace(robot, spec, h);
        },
        nb::arg("robot"), nb::arg("orientations"), nb::arg("method") = "icf", nb::arg("depth") = 3,
        nb::arg("tolerance") = 1e-4, nb::arg("center") = Vec3{0, 0, 1.5},
        nb::arg("max_radius") = 0.0, nb::arg("criterion") = "total", nb::arg("wrench") = nb::none(),
        nb::arg("threads") = 1, nb::arg("dykstra_tol") = 1e-6, nb::arg("dykstra_iter") = 5000,
        "Hull method (`endless workspace --hull`): rays from `center` [m] through the vertices of "
        "a subdivided octahedron (depth: 4 * 4^depth + 2 vertices), the border found to "
        "`tolerance` [m] along each, up to max_radius [m] (0: the frame box). wrench: (6,) [N, N "
        "m], "
        "or a box (2, 6) lo, hi whose vertices must all be feasible; None: the robot's. GIL "
        "released.");
    m.def(
        "grid",
        [](const Robot &robot, const OrientationSet &orientations, const std::string &method,
           double cell, const std::optional<std::array<Vec3, 2>> &box, bool early_exit,
           const std::string &criterion, const WrenchArg &wrench, int threads, double dykstra_tol,
           int dykstra_iter) {
            const WorkspaceSpec spec = workspace_spec(robot, orientations, method, criterion,
                                                      wrench, threads, dykstra_tol, dykstra_iter);
            GridSpec g;
            g.cell = cell;
            g.box = box_of(box, "box");
            g.early_exit = early_exit;
            nb::gil_scoped_release release;
            return grid_workspace(robot, spec, g);
        },
        nb::arg("robot"), nb::arg("orientations"), nb::arg("method") = "icf",
        nb::arg("cell") = 0.05, nb::arg("box") = nb::none(), nb::arg("early_exit") = true,
        nb::arg("criterion") = "total", nb::arg("wrench") = nb::none(), nb::arg("threads") = 1,
        nb::arg("dykstra_tol") = 1e-6, nb::arg("dykstra_iter") = 5000,
        "Grid (`endless workspace --grid`): every cell centre of `box` ((2, 3) [m], None: the "
        "robot's frame) with cells of `cell` [m]; volume = cells in x cell^3. wrench as hull(). "
        "GIL "
        "released.");
    m.def("unit_sphere_mesh", &unit_sphere_mesh, nb::arg("depth"),
          "The hull's start mesh: 4 * 4^depth + 2 vertices on the unit sphere.");
}

} // namespace endless::py
