// The simulated robot behind the simulated drives (`endless winchsim --plant`): a platform
// hung on elastic cables over swivelling pulleys, in static equilibrium for the unstretched
// lengths the drums hold (docs/cable-model.md, "The drives' own cable model").
//
// Cable i pulls the platform anchor p_i = r + R b_i towards its leave point q_i with
//   f_i = EA_i max(0, l_i(x) - l0_i) / l0_i,
// l_i the length over the pulley (wrap arc + free segment). The pose x = (r, R) solves
//   sum_i f_i a_i + w = 0,   a_i = [u_i ; (R b_i) x u_i],  u_i = (q_i - p_i) / |q_i - p_i|,
// w the applied wrench (force, torque about the platform origin, world frame). The pulley
// geometry is this file's own closed form, not the C core's (common/src/kinematics.c), so
// that the drives and the firmware do not share the model they are checked with.
//
// Newton's method from the previous pose, with the elastic stiffness K = sum k_i a_i a_i^T
// (k_i = EA_i / l0_i of the taut cables, the geometric term left out: it is f / EA of K,
// about 1e-3 here) as the Jacobian, a Levenberg term that grows where K is singular, and a
// halving line search that takes a step lowering the residual or the potential energy
// (elastic energy minus the wrench's work, whose minus gradient the residual is); at most
// CablePlant::k_max_iterations steps. Host only (Eigen).
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace endless
{

// One cable of the plant: anchors and the optional pulley at the base anchor.
struct PlantCable {
    Eigen::Vector3d base = Eigen::Vector3d::Zero();     // a_i, world [m]
    Eigen::Vector3d platform = Eigen::Vector3d::Zero(); // b_i, platform frame [m]
    bool pulley = false;
    Eigen::Vector3d pulley_axis = Eigen::Vector3d::UnitZ(); // unit, world
    double pulley_radius_m = 0.0;                           // > 0 with a pulley
    double ea_n = 0.0;                                      // E A [N], > 0
};

// The cable's path from its base anchor to a platform anchor p (world).
struct CablePath {
    double length_m = 0.0;                           // wrap arc + free segment
    double wrap_rad = 0.0;                           // 0 without a pulley
    Eigen::Vector3d leave = Eigen::Vector3d::Zero(); // where the free segment starts
    Eigen::Vector3d unit = Eigen::Vector3d::Zero();  // from p towards the leave point
};

// Closed form: the pulley swivels into the plane of its axis and p, its centre is one radius
// from a_i in that plane, the cable wraps from a_i to the tangent point towards p. Returns
// false (the path untouched) when p lies on a_i or inside the pulley.
bool plant_cable_path(const PlantCable &c, const Eigen::Vector3d &p, CablePath *path);

struct PlantPose {
    Eigen::Vector3d r = Eigen::Vector3d::Zero();           // [m], world
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity(); // platform to world
};

struct PlantSolve {
    bool converged = false;
    int iterations = 0;
    double residual_n = 0.0;  // |force residual| [N]
    double residual_nm = 0.0; // |torque residual| [N m]
};

class CablePlant
{
  public:
    static constexpr int k_max_iterations = 40;
    static constexpr double k_tol_n = 1e-5;  // force residual [N]
    static constexpr double k_tol_nm = 1e-6; // torque residual [N m]

    // Throws InputError for an empty cable list, EA <= 0 or a non-finite value, a pulley
    // with a radius <= 0 or an axis that is not a unit vector.
    CablePlant(std::vector<PlantCable> cables, const Eigen::Matrix<double, 6, 1> &wrench,
               const PlantPose &start);

    // Equilibrium for the unstretched lengths l0 [m] (one per cable, > 0), from the pose of
    // the last solve (or the start). When it does not converge within k_max_iterations the
    // best pose found stays (the result says so); a non-finite or non-positive l0 leaves the
    // pose and tensions untouched and returns converged = false, iterations = 0. Lengths
    // that change no tension by k_tol_n (EA |l0 - l0_last| / l0) from the last converged
    // solve keep it (0 iterations).
    PlantSolve solve(const std::vector<double> &l0_m);

    // sum f_i a_i + w at a pose for unstretched lengths l0 (the residual solve drives to 0);
    // tensions [N] into *f when not null. Returns false where a cable has no path.
    bool residual(const PlantPose &x, const std::vector<double> &l0_m,
                  Eigen::Matrix<double, 6, 1> *res, std::vector<double> *f) const;

    const PlantPose &pose() const { return pose_; }
    const std::vector<double> &tension_n() const { return tension_; }
    size_t cable_count() const { return cables_.size(); }

  private:
    bool evaluate(const PlantPose &x, const std::vector<double> &l0_m,
                  Eigen::Matrix<double, 6, 1> *res, std::vector<double> *f, double *energy_j,
                  Eigen::Matrix<double, 6, 6> *K) const;

    std::vector<PlantCable> cables_;
    Eigen::Matrix<double, 6, 1> wrench_;
    PlantPose pose_;
    std::vector<double> tension_;
    std::vector<double> last_l0_; // of the last solve, which converged when last_converged_
    bool last_converged_ = false;
    PlantSolve last_;
};

} // namespace endless
