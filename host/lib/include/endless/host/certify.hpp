// Certified workspace maps: every pose of a cell proved wrench-feasible at every yaw of a closed
// interval (up to the full turn), or one region of the cell proved infeasible, or undecided.
//
// The criterion (derivation: docs/workspace.md, "Certified maps"): for a pose p0 with capacity
// margin m0 (hyperplane shifting, PoseEvaluator::capacity_margin) and a region P of poses
// around it, shift_bound() gives H >= max over P and over unit wrench directions c of
// |h_Z(p)(c) - h_Z(p0)(c)|, the change of the support function of the available wrench set.
// Then m0 - H > slack proves every pose of P feasible, and m0 + H < -slack proves every pose of
// P infeasible (the facet of p0 that gives m0 separates -w from Z(p) too). Before the margin, a
// piece is tried with the force certificate (force_certificate(): forces that balance w at
// every pose of P, bounded per cable). A cell is split in yaw and in space until each piece is
// decided or the depth limit is reached; the cell's centre (first) and corners (when left
// undecided) are checked at the sampled yaw angles of the set for a witness.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"

namespace endless
{

// Orientations of a certified map: a fixed tilt (roll, pitch) and a closed yaw interval
// [yaw_lo, yaw_hi]; full_turn: the whole circle.
struct YawSet {
    double roll = 0, pitch = 0;
    double yaw_lo = 0, yaw_hi = 0;
    bool full_turn = false;
    std::vector<double> samples; // the yaw angles of the set: the sampled check of a cell
    // yaw:N -> the full turn at tilt 0 (N is ignored: every yaw is proved); constant; rpy:R,P,Y
    // (the one yaw Y); range:roll=A:A:1,pitch=B:B:1,yaw=C:D:N (the interval [C, D]). Throws
    // InputError for a set whose roll or pitch varies (only yaw is certified continuously).
    static YawSet from(const OrientationSet &set);
};

struct CertifySpec {
    double cell = 0.05; // [m]; the grid of grid_workspace: centres min + (i + 1/2) cell
    Box box;            // default (all zero): the robot's frame
    Box only;           // default (all zero): every cell; else only the cells whose centre lies
                        // in it are certified, the others stay undecided (not computed)
    YawSet yaw;
    WrenchSet wrenches;           // every vertex is certified
    int max_depth = 2;            // octant splits of a cell at most (2: pieces of cell / 4)
    long max_evaluations = 20000; // margin evaluations per cell; past them: undecided
    double slack = 1e-6;          // [N or N m] a margin must clear (rounding of the facets)
    int threads = 1;
    bool progress = false;
};

enum CertState : unsigned char { cert_outside = 0, cert_inside = 1, cert_undecided = 2 };

// A region of poses proved infeasible for one wrench vertex: positions |r - center|_inf <=
// half (per axis), yaw in [yaw - dyaw, yaw + dyaw] (half = 0, dyaw = 0: the one pose).
struct CertWitness {
    long cell = -1; // i + nx (j + ny k)
    Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
    double yaw = 0, dyaw = 0;
    Wrench wrench = Wrench::Zero();
    double margin = 0; // at (center, yaw)
    double bound = 0;  // shift_bound over the region: margin + bound < -slack
};

struct CertifiedMap {
    Box box;
    double cell = 0;
    Eigen::Vector3i dims = Eigen::Vector3i::Zero();
    std::vector<unsigned char> state;   // CertState per cell, x fastest
    std::vector<CertWitness> witnesses; // one per outside cell, in cell order
    long inside = 0, outside = 0, undecided = 0;
    long evaluations = 0; // capacity margins computed (pose x wrench vertex)
    long tests = 0;       // sampled feasibility tests (pose x wrench vertex)
    double seconds = 0, cpu_seconds = 0;
    int threads = 1;
};

// H: an upper bound of |h_Z(p)(c) - h_Z(p0)(c)| over every unit c in wrench space and every
// pose p = (r, Rz(yaw) Ry(pitch) Rx(roll)) with |r - r0|_inf <= half (per axis) and
// |yaw - yaw0| <= dyaw, where p0 = (r0, yaw0) and h_Z is the support function of the available
// wrench set {A^T f : f_min <= f <= f_max}. Infinity when a cable can reach zero length in the
// region. Cheap (O(m)); docs/workspace.md derives it. The smaller of the two bounds below.
double shift_bound(const Robot &robot, const Eigen::Vector3d &r0, double roll, double pitch,
                   double yaw0, const Eigen::Vector3d &half, double dyaw);

// Both bounds of the same quantity: lipschitz adds every cable's worst change of its column
// (Lemma 2), taylor the first-order change of the mid-force wrench and of the columns plus
// their second-order remainders (Lemma 3). Each alone is an upper bound.
struct ShiftBounds {
    double lipschitz = 0, taylor = 0;
    double best() const { return lipschitz < taylor ? lipschitz : taylor; }
};
ShiftBounds shift_bounds(const Robot &robot, const Eigen::Vector3d &r0, double roll, double pitch,
                         double yaw0, const Eigen::Vector3d &half, double dyaw);

// The force certificate (Lemma 4 of docs/workspace.md) of the same region for the wrench w:
// forces f0 at p0 with M0 f0 = -w (M = [a_i], 6 x m), a right inverse P0 of M0 (m x 6) and
// per cable bound_i >= |f_i(p) - f0_i| for the corrected forces
// f(p) = f0 - P0 (M(p) P0)^-1 (M(p) f0 + w), which balance w at every pose of the region.
// room = min_i (min(f0_i - f_min,i, f_max,i - f0_i) - bound_i): > 0 proves the region feasible.
// ok = false: no bound (M0 nearly rank deficient, a cable of zero length, or too large a region).
struct ForceCertificate {
    bool ok = false;
    Eigen::VectorXd f0, bound;
    Eigen::MatrixXd P0;
    double room = 0;
};
ForceCertificate force_certificate(const Robot &robot, const Eigen::Vector3d &r0, double roll,
                                   double pitch, double yaw0, const Eigen::Vector3d &half,
                                   double dyaw, const Wrench &w);

// The three-valued map over spec.box (default the frame) with spec.cell cells. Throws
// InputError for bad settings (as grid_workspace), an Error from the evaluator is rethrown.
// The result does not depend on spec.threads.
CertifiedMap certify_workspace(const Robot &robot, const CertifySpec &spec);

// The files of `endless workspace --certify` (docs/workspace.md): report.json, certified.u8 (one
// CertState byte per cell, x fastest), witnesses.csv (one row per outside cell) and points.csv
// (the centres of the inside cells), written atomically into dir (ending in '/').
void write_certified(const std::string &dir, const Robot &robot, const std::string &orientations,
                     const CertifySpec &spec, const CertifiedMap &map);

} // namespace endless
