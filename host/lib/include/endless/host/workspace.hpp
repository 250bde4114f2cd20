// Total-orientation and inclusion workspaces: hull method and grid.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"

namespace endless {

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
    WrenchSet wrenches;      // default: the robot's wrench
    int threads = 1;         // >= 1
    bool progress = false;   // progress bar on stderr
};

struct HullSpec {
    int depth = 3;                       // subdivided octahedron: 4 * 4^depth + 2 vertices (3: 258, 4: 1026)
    double tolerance = 1e-4;             // bisection accuracy along each ray [m]
    Eigen::Vector3d center{0, 0, 1.5};   // must be inside the workspace
    double max_radius = 0;               // 0: up to the frame box
};

struct GridSpec {
    double cell = 0.05;    // [m]; cell centres min + (i + 1/2) cell
    Box box;               // default (all zero): the robot's frame
    bool early_exit = true;
};

struct WorkspaceResult {
    std::string method_used;     // "hull" or "grid"
    double volume_m3 = 0;
    Box bbox;
    long poses_tested = 0;       // positions evaluated
    long evaluations = 0;        // pose x orientation x wrench evaluations
    long feasible_points = 0;    // grid: cells in; hull: vertices
    long dykstra_nonconverged = 0;
    double seconds = 0;          // wall time
    double cpu_seconds = 0;
    int threads = 1;
    Mesh mesh;                                   // hull: the star-shaped mesh; grid: boundary faces of the in-cells
    std::vector<Eigen::Vector3d> points;         // grid: centres of the cells in the workspace
    std::vector<unsigned char> grid;             // grid: 1 byte per cell, x fastest
    Eigen::Vector3i grid_dims = Eigen::Vector3i::Zero();
    GridSpec grid_spec;
    HullSpec hull_spec;
};

// Is position r in the workspace (every / some orientation feasible for every wrench)?
bool position_in_workspace(PoseEvaluator &ev, const Eigen::Vector3d &r, const WorkspaceSpec &spec);

WorkspaceResult hull_workspace(const Robot &robot, const WorkspaceSpec &spec, const HullSpec &hull);
WorkspaceResult grid_workspace(const Robot &robot, const WorkspaceSpec &spec, const GridSpec &grid);

} // namespace endless
