// Cable elasticity and platform stiffness (docs/cable-model.md).
//
// Cable i is a linear spring along its whole length from the base anchor a_i (wrap arc on the
// pulley included, the part between winch and a_i not): f_i = EA_i (l_i - l0_i) / l0_i for the
// geometric length l_i of the core's inverse kinematics and the unstretched length l0_i, so
// its stiffness along the length is k_i = EA_i / l0_i. Platform stiffness at a pose, for a
// small displacement dx = [dr; dtheta] (translation [m], rotation [rad] about world axes) at
// fixed unstretched lengths: dw = -K dx for the cables' wrench w = A^T f, with
//   K = A^T diag(k) A  -  sum_i f_i d(column_i)/dx        (elastic + geometric term),
// the columns [u_i; R b_i x u_i] of the core (pulley-aware: the leave point moves with the
// swivel angle).
#pragma once

#include <Eigen/Core>

#include "endless/kinematics.h"
#include "endless/host/robot.hpp"

namespace endless
{

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Unstretched length for a planned force: l0 = l / (1 + f / EA) [m]; always <= l, so the
// winch reels in l - l0 = l f / (EA + f) more than the geometric length. ea_n <= 0 (rigid)
// gives l. Throws InputError for f < 0 or a non-finite argument.
double unstretched_length(double length_m, double force_n, double ea_n);

struct Stiffness {
    Matrix6d elastic = Matrix6d::Zero();   // A^T diag(k) A
    Matrix6d geometric = Matrix6d::Zero(); // - sum f_i d(column_i)/dx
    Matrix6d total() const { return elastic + geometric; }
    Eigen::VectorXd k; // per cable EA / l0 [N/m]
    Eigen::VectorXd unstretched_m;
};

// At a pose after endless_ik_f64(model, pose, data) succeeded, for cable forces f [N] (m
// values, >= 0) and the robot's EA per cable. Throws InputError when a cable has no ea_n or
// a size does not match.
Stiffness platform_stiffness(const Robot &robot, const endless_model_f64_t &model,
                             const endless_pose_f64_t &pose, const endless_data_f64_t &data,
                             const Eigen::VectorXd &f);

// Smallest eigenvalue of the symmetric part (K + K^T) / 2 and its unit eigenvector.
struct EigenMin {
    double value = 0;
    Eigen::VectorXd direction;
};
EigenMin smallest_eigen(const Eigen::MatrixXd &K);

} // namespace endless
