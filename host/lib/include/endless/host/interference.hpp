// Cable-cable interference (Perreault et al., the paper's eq. 5-9): the geometric collision
// regions of every cable pair, a numeric cross-check by segment distances, interference maps
// over the frame box and the interference-free total-orientation workspace.
//
// Model: cable i is the segment from the platform anchor p_i = r + R b_i to the base anchor
// a_i (world frame, metres), with diameter Robot::cable_diameter_m. A cable over a pulley
// (docs/cable-model.md) starts at its leave point instead in the numeric tests
// (cables_cross, pair_interferes and the numeric maps, so the image's interference-free
// map); the geometric regions (pair_region, pair_region_contains, the geometric map) keep
// the fixed a_i their closed forms need. Every function here is
// host-only; none keeps state between calls. Definitions, derivations and measured
// accuracy and times: docs/interference.md.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"

namespace endless
{

// ---------------------------------------------------------------------------------------
// Orientation sets read as motions

// A turn about the world z axis after a fixed tilt: R(phi) = Rz(phi) * tilt, phi in [lo, hi].
struct YawArc {
    Eigen::Matrix3d tilt = Eigen::Matrix3d::Identity();
    double lo = 0, hi = 0;       // [rad], lo <= hi; lo == hi: a single orientation
    bool full_turn = false;      // the arc is the whole circle (hi - lo = 2 pi)
    std::vector<double> samples; // the set's yaw angles on this arc, ascending [rad]
    double max_gap = 0;          // largest angle between neighbouring samples on the arc [rad]
};

// The set's orientations grouped by (roll, pitch); each group's yaw angles, sorted, are read
// as the motion through them: one arc from the first to the last angle, closed into a full
// turn when the angles are equally spaced around the circle (yaw:N). A group of one angle is
// a single orientation. Throws InputError for an empty set.
std::vector<YawArc> yaw_arcs(const OrientationSet &set);

// ---------------------------------------------------------------------------------------
// Pairs and fixed-orientation regions

enum class AnchorShare { none, base, platform }; // a_i = a_j / b_i = b_j (within 1e-12 m)
AnchorShare shared_anchor(const Robot &robot, int i, int j);

// {apex + lambda u + nu v : lambda, nu >= 0}; u unit; v unit, or zero for a ray.
struct Wedge {
    Eigen::Vector3d apex = Eigen::Vector3d::Zero(), u = Eigen::Vector3d::Zero(),
                    v = Eigen::Vector3d::Zero();
    bool is_ray() const { return v.isZero(); }
};

enum class RegionKind {
    wedges,    // the two triangles T+ and T- of eq. 6-7 (and 9: T- has its apex at a_i - R b_j)
    rays,      // shared anchor, or a_ij parallel to b_ij in the same sense: two rays
    everywhere // a_ij antiparallel to b_ij: the cables cross at every position off one line
};

// Positions r of the platform origin where cables i and j (zero thickness) touch, for the
// fixed rotation R: r in plus or minus. With a_ij = (a_j - a_i)/|.| and b_ij = R (b_j - b_i)/|.|,
//   plus  = { a_j - R b_i + lambda a_ij + nu b_ij },   minus = { a_i - R b_j - lambda a_ij - nu
//   b_ij }.
// A shared base anchor (a_ij undefined) leaves the rays along +-b_ij, a shared platform
// anchor the rays along +-a_ij; parallel a_ij, b_ij (|a_ij x b_ij| < 1e-9) in the same sense
// the rays along +-a_ij (the four anchors collinear); antiparallel: everywhere.
// Throws InputError for indices out of range, i == j, or two identical cables.
struct PairRegion {
    int i = 0, j = 0;
    RegionKind kind = RegionKind::wedges;
    Wedge plus, minus;
};
PairRegion pair_region(const Robot &robot, int i, int j, const Eigen::Matrix3d &R);

// The part of a wedge inside a box: a convex polygon (>= 3 vertices, in order), for a ray a
// segment (2 points); empty when they do not meet.
std::vector<Eigen::Vector3d> clip_wedge(const Wedge &w, const Box &box);

// Triangles of every pair's wedges (rays and "everywhere" left out) for each rotation,
// clipped to the box: the regions of eq. 6-7, or for a sampled turn those of eq. 8-9.
Mesh region_mesh(const Robot &robot, const std::vector<Eigen::Matrix3d> &rotations, const Box &box);

// Cross-section of the swept regions of eq. 8-9 with the plane x[axis] = value (axis 0, 1, 2):
// for each pair, wedge and pair of neighbouring samples of each arc, the quadrilateral
// between the two sections of the wedge (a segment each) inside the box; a quadrilateral
// may degenerate to a triangle. Points are in plane coordinates: the two other axes in
// increasing order (y = 0: (x, z)). Throws InputError for a bad axis.
struct SectionPolygon {
    int i = 0, j = 0;
    double yaw_lo = 0, yaw_hi = 0; // [rad]
    std::vector<Eigen::Vector2d> points;
};
std::vector<SectionPolygon> region_section(const Robot &robot, const OrientationSet &set, int axis,
                                           double value, const Box &box);

// ---------------------------------------------------------------------------------------
// Point tests

// Do the zero-thickness segments [p_i, a_i] and [p_j, a_j] (a: the leave point over a
// pulley) meet for rotation R? True when
// their distance is <= tol_m. Meant for hand-built cases: for a fixed R the set of such
// positions has zero volume.
bool cables_cross(const Robot &robot, int i, int j, const Eigen::Vector3d &r,
                  const Eigen::Matrix3d &R, double tol_m = 1e-9);

// The geometric membership test of the swept region (eq. 8-9, continuous in phi): is there a
// phi in the arc at which the four anchors a_i, a_j, r + R b_i, r + R b_j are coplanar and the
// two segments cross? Coplanarity is g(phi) = k0 + kc cos phi + ks sin phi = 0 (closed-form
// roots); the crossing is checked at each root. Pairs sharing an anchor use the thickened
// line of interference_shared_pair (same rule as the numeric test). `phi_out` (optional)
// receives the yaw of a crossing found.
bool pair_region_contains(const Robot &robot, int i, int j, const Eigen::Vector3d &r,
                          const YawArc &arc, double anchor_zone_m, double *phi_out = nullptr);

// Where cable c's free segment to the platform anchor p (world) starts: the pulley's leave
// point (the construction of cable_plant.hpp), a_i without a pulley or where p has no path.
Eigen::Vector3d cable_leave_point(const Cable &c, const Eigen::Vector3d &p);

// Robust minimum distance between the segments [p0, p1] and [q0, q1] [m] (either may have
// zero length).
double segment_distance(const Eigen::Vector3d &p0, const Eigen::Vector3d &p1,
                        const Eigen::Vector3d &q0, const Eigen::Vector3d &q1);

// Numeric test of one pair at one pose. Cables without a shared anchor interfere when the
// distance of their axes is < cable diameter d. Cables that share an anchor touch near it by
// design: on two rays from the anchor at angle theta the contact reaches d / sin(theta)
// (theta <= 90 deg) from it; that neighbourhood is excluded, but never more than
// anchor_zone_m, so they interfere when d / sin(theta) > anchor_zone_m (they run along each
// other) and both cables are longer than anchor_zone_m. `margin_m` widens the test (for a
// cell and an interval of angles): distance < d + margin, or the angle test with each
// cable end displaced by up to margin_m.
bool pair_interferes(const Robot &robot, int i, int j, const Eigen::Vector3d &r,
                     const Eigen::Matrix3d &R, double anchor_zone_m, double margin_m = 0);

// ---------------------------------------------------------------------------------------
// Maps

enum class CellRule {
    centre, // a cell is set when some pair interferes at its centre for some orientation
    cell    // ... at some point of the cell (conservative: distance < d + cell half-diagonal)
};

struct InterferenceSpec {
    OrientationSet orientations;
    GridSpec grid;              // cell [m] and box (all zero: the robot's frame); early_exit unused
    double anchor_zone_m = 0.1; // largest excluded contact zone at a shared anchor [m], > 0
    int threads = 1;            // >= 1
    bool progress = false;      // progress bar on stderr
};

// Every check a map computation can fail, run before any work: at least 2 cables, anchor
// zone in (0, 10] m, cable diameter in [0, anchor zone), threads 1..1024, a non-empty
// orientation set the arcs can describe, a grid of 1 to 2e8 cells. Throws InputError.
void check_spec(const Robot &robot, const InterferenceSpec &spec);

struct InterferenceMap {
    std::string method;              // "geometric", "numeric-centre", "numeric-cell"
    std::vector<unsigned char> grid; // 1 byte per cell, x fastest (as WorkspaceResult::grid)
    Eigen::Vector3i dims = Eigen::Vector3i::Zero();
    GridSpec grid_spec; // with the box resolved
    long cells_set = 0;
    double volume_m3 = 0;
    std::vector<std::pair<int, int>> pairs; // every pair checked (i < j), 0-based
    std::vector<long> pair_cells;           // cells where that pair interferes
    long evaluations = 0;                   // geometric: point tests; numeric: segment distances
    double seconds = 0, cpu_seconds = 0;
    int threads = 1;
};

// Grid exactly as grid_workspace builds it (cell centres box.min + (i + 1/2) cell,
// floor(len / cell) cells per axis). Geometric: pair_region_contains at each centre over
// every arc (its rule is CellRule::centre). Numeric: pair_interferes at the set's
// orientations, with the margin that covers the arc between neighbouring samples
// (|b_i,xy| + |b_j,xy|) * gap / 2, plus for CellRule::cell the cell's half-diagonal; the
// distance is 1-Lipschitz in r, so blocks of cells are cleared from one test at their centre.
// Neither depends on spec.threads. Throws InputError for bad settings.
InterferenceMap geometric_interference_map(const Robot &robot, const InterferenceSpec &spec);
InterferenceMap numeric_interference_map(const Robot &robot, const InterferenceSpec &spec,
                                         CellRule rule);

// Cells where two maps of the same grid differ. A differing cell is "at the border" when one
// of its 26 neighbours has the other state in `reference`. Throws InputError when the grids
// differ in size.
struct MapComparison {
    long both = 0, neither = 0;
    long only_reference = 0, only_other = 0;
    long only_reference_border = 0, only_other_border = 0; // of those, at the border
    long far() const
    {
        return only_reference + only_other - only_reference_border - only_other_border;
    }
};
MapComparison compare_maps(const InterferenceMap &reference, const InterferenceMap &other);

// Boundary faces of the set cells of a byte grid (x fastest), outward counter-clockwise.
Mesh cell_boundary_mesh(const std::vector<unsigned char> &grid, const Eigen::Vector3i &dims,
                        const Eigen::Vector3d &origin, double cell);

// The interference-free total-orientation workspace: workspace cells minus interference
// cells, with volumes, meshes and the clearance: the smallest distance between the centres
// of a workspace cell and an interference cell [m] (0 when they overlap, the points then
// being one overlapping cell; -1 when either set is empty). Throws InputError when the workspace is
// not a grid result of the same grid.
struct InterferenceFree {
    long workspace_cells = 0, interference_cells = 0, overlap_cells = 0, free_cells = 0;
    double workspace_m3 = 0, interference_m3 = 0, free_m3 = 0;
    double clearance_m = -1;
    // centres of a workspace cell and an interference cell that are clearance_m apart
    Eigen::Vector3d clearance_workspace = Eigen::Vector3d::Zero();
    Eigen::Vector3d clearance_interference = Eigen::Vector3d::Zero();
    std::vector<unsigned char> free_grid;
    Mesh free_mesh, interference_mesh;
};
InterferenceFree interference_free(const WorkspaceResult &workspace, const InterferenceMap &map);

// The closest two cables without a shared anchor come over the given positions and the
// set's orientations: the smallest axis distance minus the diameter [m] (negative:
// interference), the pair (0-based), position and yaw where it occurs. Exact over the
// samples (Lipschitz bounds in phi skip samples that cannot beat the best so far).
// distance_m = +inf when there are no positions or no such pair.
struct CableClearance {
    double distance_m = 0;
    int i = -1, j = -1;
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    double yaw = 0, roll = 0, pitch = 0;
    long evaluations = 0;
};
CableClearance min_cable_clearance(const Robot &robot, const std::vector<Eigen::Vector3d> &points,
                                   const OrientationSet &set, int threads = 1);

} // namespace endless
