// Wrench feasibility of a pose with every force distribution method.
//
//   cf       closed form (C core, endless_fd_cf_f64)
//   icf      improved closed form (C core, endless_fd_icf_f64, rank and residual checked)
//   dykstra  alternating projections onto {A^T f = -w} and the box [f_min, f_max], with
//            Dykstra's correction terms; tolerance and iteration cap from DykstraOptions;
//            non-convergence is a rejection and is counted
//   nearest  the force vector nearest to the mid-range forces within the bounds and in
//            equilibrium (C core, endless_fd_nearest_f64: semi-smooth Newton, cold start,
//            infeasible only with a separating direction, a rank-deficient structure matrix
//            or at the iteration cap, ENDLESS_FD_NEAREST_MAX_ITER here, which is counted)
//   exact    hyperplane shifting (Bouchard et al.): the available wrench set
//            {A^T f : f in box} is a zonotope; w is feasible iff -w lies inside it; the
//            capacity margin is the signed distance of -w to its nearest facet (> 0 inside).
//            A rank-checked ICF success is used first as a sufficient test; when ICF fails
//            the facets decide and Dykstra is asked for a force vector (forces stay empty
//            when it finds none: the pose is still feasible). A structure matrix of rank
//            < 6 is infeasible.
// Every accepted force vector satisfies the bounds and |A^T f + w|_inf <= 1e-6 N.
// Algorithms, tolerances and measured times: docs/feasibility.md.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "endless/host/robot.hpp"

namespace endless
{

enum class Method { cf, icf, dykstra, exact, nearest };
Method parse_method(const std::string &name); // throws InputError
const char *method_name(Method m);

struct DykstraOptions {
    double tolerance = 1e-6; // stop when the iterate moves less than this [N] and A^T f + w small
    int max_iterations = 5000;
};

struct ExactOptions {
    // Compute the capacity margin also when ICF already proved the pose feasible (costs
    // the full facet enumeration, C(m, 5) normals, on every pose).
    bool margin_always = false;
    // Look for a force vector (Dykstra with DykstraOptions::tolerance, up to
    // force_iterations) when the facets proved a pose feasible that ICF could not solve; the
    // forces stay empty when it finds none (or when this is false): the pose is still
    // feasible. Workspace runs that only need yes/no save the time with forces = false.
    bool forces = true;
    int force_iterations = 50000; // >= 1
};

// A set of applied wrenches: one wrench, or an axis-aligned box given by its corners (the
// vertices are tested; a pose is feasible for the box iff it is for every vertex, since the
// feasible wrench set is convex).
struct WrenchSet {
    Wrench lo = Wrench::Zero(), hi = Wrench::Zero();
    static WrenchSet single(const Wrench &w);
    std::vector<Wrench> vertices() const; // 2^k for the k components with lo < hi
};

struct PoseResult {
    bool feasible = false;
    Eigen::VectorXd forces;  // the distribution found (for the last wrench tested), if any
    double margin = 0.0;     // exact: capacity margin [N or N m] if has_margin; others: 0
    bool has_margin = false; // exact: margin was computed (ICF failed, or margin_always)
    int iterations = 0;      // dykstra: iterations used; nearest: Newton steps
    bool converged = true;   // dykstra
};

// One per thread: holds the C core's data and the method's scratch.
class PoseEvaluator
{
  public:
    // Throws InputError for options out of range (Dykstra tolerance > 0, max_iterations >= 1,
    // force_iterations >= 1).
    PoseEvaluator(const Robot &robot, Method method, const DykstraOptions &dykstra = {});
    PoseEvaluator(const Robot &robot, Method method, const DykstraOptions &dykstra,
                  const ExactOptions &exact);
    ~PoseEvaluator();
    PoseEvaluator(const PoseEvaluator &) = delete;
    PoseEvaluator &operator=(const PoseEvaluator &) = delete;
    PoseEvaluator(PoseEvaluator &&) noexcept;

    // Feasibility at position r [m] and rotation R for wrench w.
    PoseResult evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w);
    // For every vertex of a wrench set (stops at the first infeasible one). exact: when
    // infeasible, the margin of the failing vertex; when feasible, the smallest margin over
    // the vertices if each had one (has_margin), which margin_always guarantees.
    PoseResult evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const WrenchSet &ws);
    // The verdict of evaluate(r, R, w).feasible without the forces. nearest: an ICF
    // distribution (verified in the core) proves the pose feasible, so ICF runs first and
    // nearest only where ICF fails: nearest's verdicts, and feasible also where nearest
    // would stop at its cap on a pose ICF solves; at ICF's cost on most poses
    // (docs/benchmarks.md, robot image).
    bool feasible(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w);
    // The same verdict along a sequence of neighbouring poses (a turn of one position).
    // nearest: ICF is started from the clamp set of the last distribution found here since
    // reset_warm() (endless_fd_icf_warm_f64), usually one solve instead of ICF's several;
    // its verified distribution proves the pose feasible, and when it finds none,
    // feasible() decides. Other methods: feasible().
    bool feasible_warm(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w);
    void reset_warm(); // the next feasible_warm starts ICF without a clamp set

    // Capacity margin of wrench w at the pose by hyperplane shifting alone, whatever the
    // method (no ICF shortcut) [N or N m]: > 0 strictly feasible, < 0 infeasible;
    // rank(A^T) < 6 gives minus the distance of -w to the range of A^T (0 if inside it).
    // NaN when the inverse kinematics fails (a cable of zero length, non-finite pose).
    double capacity_margin(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w);

    // Counters since construction.
    long evaluations() const;
    long dykstra_nonconverged() const; // Method::dykstra evaluations that hit the cap
    long exact_hyperplane() const;     // exact: evaluations decided by the facets (ICF failed)
    long exact_without_forces() const; // exact: feasible, but Dykstra gave no force vector
    long nearest_unresolved() const;   // nearest: evaluations that hit the iteration cap

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Convenience: one evaluator for one call (allocates; use PoseEvaluator in loops).
double capacity_margin(const Robot &robot, const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                       const Wrench &w);

} // namespace endless
