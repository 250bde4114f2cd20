// Wrench feasibility of a pose with every force distribution method.
//
//   cf       closed form (C core, endless_fd_cf_f64)
//   icf      improved closed form (C core, endless_fd_icf_f64, rank and residual checked)
//   dykstra  alternating projections onto {A^T f = -w} and the box [f_min, f_max], with
//            Dykstra's correction terms; tolerance and iteration cap from DykstraOptions;
//            non-convergence is a rejection and is counted
//   exact    hyperplane shifting (Bouchard et al.): the available wrench set
//            {A^T f : f in box} is a zonotope; w is feasible iff -w lies inside it; the
//            capacity margin is the signed distance of -w to its nearest facet (> 0 inside).
//            A rank-checked ICF success is used first as a sufficient test.
// Every accepted force vector satisfies the bounds and |A^T f + w|_inf <= 1e-6 N.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "endless/host/robot.hpp"

namespace endless {

enum class Method { cf, icf, dykstra, exact };
Method parse_method(const std::string &name); // throws InputError
const char *method_name(Method m);

struct DykstraOptions {
    double tolerance = 1e-6; // stop when the iterate moves less than this [N] and A^T f + w small
    int max_iterations = 5000;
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
    Eigen::VectorXd forces; // the distribution found (for the last wrench tested), if any
    double margin = 0.0;    // exact: capacity margin [N or N m]; others: 0
    int iterations = 0;     // dykstra: iterations used
    bool converged = true;  // dykstra
};

// One per thread: holds the C core's data and the method's scratch.
class PoseEvaluator {
public:
    PoseEvaluator(const Robot &robot, Method method, const DykstraOptions &dykstra = {});
    ~PoseEvaluator();
    PoseEvaluator(const PoseEvaluator &) = delete;
    PoseEvaluator &operator=(const PoseEvaluator &) = delete;
    PoseEvaluator(PoseEvaluator &&) noexcept;

    // Feasibility at position r [m] and rotation R for wrench w.
    PoseResult evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w);
    // For every vertex of a wrench set (stops at the first infeasible one).
    PoseResult evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const WrenchSet &ws);

    // Counters since construction.
    long evaluations() const;
    long dykstra_nonconverged() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace endless
