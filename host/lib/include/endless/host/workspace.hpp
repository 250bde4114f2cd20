// Total-orientation and inclusion workspaces: hull method and grid.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"

namespace endless
{

enum class Criterion { total, inclusion }; // every orientation feasible / at least one

struct Mesh {
    std::vector<Eigen::Vector3d> vertices;
    std::vector<Eigen::Vector3i> triangles; // counter-clockwise seen from outside
    double volume() const;                  // signed volume (divergence theorem), m^3
    Box bbox() const;
};

struct WorkspaceSpec {
    Method method = Method::icf;
    DykstraOptions dykstra;
    OrientationSet orientations;
    Criterion criterion = Criterion::total;
    WrenchSet wrenches;    // as given (default zero); the CLI uses the robot's wrench
    int threads = 1;       // >= 1
    bool progress = false; // progress bar on stderr
    // Cable-model criteria (docs/cable-model.md), each on top of wrench feasibility at every
    // orientation the criterion tests, for the force distribution the method finds there:
    // > 0: the smallest eigenvalue of the symmetric part of the translational 3 x 3 block of
    // the platform stiffness K (every cable needs an ea_n) at least this [N/m];
    double min_stiffness_npm = 0;
    // > 0: every cable with a mass per length sags at most this [m] (Irvine's catenary
    // between its leave point and the platform anchor; no catenary for the force: too much).
    double max_sag_m = 0;
};

struct HullSpec {
    int depth = 3;           // subdivided octahedron: 4 * 4^depth + 2 vertices (3: 258, 4: 1026)
    double tolerance = 1e-4; // bisection accuracy along each ray [m]
    Eigen::Vector3d center{0, 0, 1.5}; // must be inside the workspace
    double max_radius = 0;             // 0: up to the frame box
};

struct GridSpec {
    double cell = 0.05; // [m]; cell centres min + (i + 1/2) cell
    Box box;            // default (all zero): the robot's frame
    bool early_exit = true;
};

struct WorkspaceResult {
    std::string method_used; // "hull" or "grid"
    double volume_m3 = 0;
    Box bbox;
    long poses_tested = 0;    // positions evaluated
    long evaluations = 0;     // pose x orientation x wrench evaluations
    long feasible_points = 0; // grid: cells in; hull: vertices
    long dykstra_nonconverged = 0;
    double seconds = 0; // wall time
    double cpu_seconds = 0;
    int threads = 1;
    Mesh mesh; // hull: the star-shaped mesh; grid: boundary faces of the in-cells
    std::vector<Eigen::Vector3d> points; // grid: centres of the cells in the workspace
    std::vector<unsigned char> grid;     // grid: 1 byte per cell, x fastest
    Eigen::Vector3i grid_dims = Eigen::Vector3i::Zero();
    GridSpec grid_spec;
    HullSpec hull_spec;
};

// Is position r in the workspace (every / some orientation feasible for every wrench)?
// Total: stops at the first infeasible orientation; inclusion: at the first feasible one.
// Throws InputError for an empty orientation set.
bool position_in_workspace(PoseEvaluator &ev, const Eigen::Vector3d &r, const WorkspaceSpec &spec);

// The hull's start mesh: an octahedron whose triangles are split in four `depth` times, every
// vertex pushed onto the unit sphere; 4 * 4^depth + 2 vertices, 8 * 4^depth triangles,
// counter-clockwise seen from outside. depth in [0, 10], else InputError.
Mesh unit_sphere_mesh(int depth);

// Hull method: rays from hull.center through the vertices of unit_sphere_mesh(hull.depth);
// along each ray the border is searched on radii j * h, h = L / ceil(L / tolerance) <= tolerance,
// L = hull.max_radius, or (max_radius = 0) the distance from the centre to the frame box
// along the ray. Every vertex of the result is a tested position of the workspace, and the
// next radius outwards is not (for the binding orientation) unless the ray ended at L. Volume of
// the star-shaped mesh by the divergence theorem. Throws InputError for bad settings, a centre
// outside the frame box (max_radius = 0), or a centre that is not in the workspace.
// Grid: every cell centre min + (i + 1/2) cell of grid.box (default the robot's frame) is
// tested; volume = cells in x cell^3; mesh = boundary faces of the in-cells. The result does
// not depend on spec.threads. Throws InputError for bad settings.
// Both: spec.threads threads, each with its own PoseEvaluator; progress bar on stderr when
// spec.progress; an Error thrown by the evaluator (e.g. a method not available) is rethrown.
WorkspaceResult hull_workspace(const Robot &robot, const WorkspaceSpec &spec, const HullSpec &hull);
WorkspaceResult grid_workspace(const Robot &robot, const WorkspaceSpec &spec, const GridSpec &grid);

// What a grid run costs at most, before it starts: cells of the grid (box default: the
// frame), pose evaluations (cells x orientations x `passes`, an upper bound), memory
// (`bytes_per_cell` per cell) and the time those evaluations take at the ICF rate measured
// on this project's machine (docs/benchmarks.md). Overflow-safe (doubles throughout).
struct RunEstimate {
    double cells = 0, evaluations = 0, bytes = 0, seconds = 0;
};
RunEstimate estimate_grid_run(const Robot &robot, const OrientationSet &set, const GridSpec &grid,
                              double passes, double bytes_per_cell);
// Refuses (InputError starting with `what`, the estimate in the message) a run above 1e10
// pose evaluations or 8 GiB of memory unless `force` (--force).
void refuse_huge_run(const RunEstimate &e, bool force, const std::string &what);

} // namespace endless
