// Cable sag: Irvine's elastic catenary (docs/cable-model.md).
//
// A cable of weight w [N per m of unstretched length] and axial stiffness EA [N] hangs from
// the platform anchor (s = 0) to its leave point (s = L0, unstretched length), in the vertical
// plane through both: horizontal span dx >= 0, vertical span dz [m] (leave point minus
// platform anchor). With tension (H, V0 + w s) at arc s (H horizontal, V0 vertical at the
// platform end), the closed form is
//   x(s) = H s / EA + (H / w) (asinh((V0 + w s) / H) - asinh(V0 / H))
//   z(s) = (V0 s + w s^2 / 2) / EA + (sqrt(H^2 + (V0 + w s)^2) - sqrt(H^2 + V0^2)) / w.
// solve_catenary finds H, V0 and L0 for a given tension f = |(H, V0)| at the platform end
// (the force distribution's cable force) so that (x, z)(L0) = (dx, dz), by Newton's method.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "endless/host/robot.hpp"
#include "endless/kinematics.h"

namespace endless
{

struct Catenary {
    double h_n = 0;     // horizontal tension H [N]
    double v0_n = 0;    // vertical tension at the platform end [N] (up > 0)
    double l0_m = 0;    // unstretched length [m]
    double sag_m = 0;   // largest distance of the cable from the chord [m]
    double chord_m = 0; // |(dx, dz)|
    int iterations = 0;
};

// Throws InputError for dx < 0 or a chord below 1e-6 m, f, w or EA not finite and > 0 (EA may
// be 0: inextensible), or no convergence within 100 iterations (message says which).
Catenary solve_catenary(double dx_m, double dz_m, double f_n, double w_npm, double ea_n);

// The sag [m] of every cable at a pose after endless_ik_f64(model, pose, data) succeeded,
// for forces f (m values): the catenary between the platform anchor r + R b_i and the leave
// point for the cable's force; 0 for a cable without mass, a force <= 0 or a vertical chord;
// +inf where no catenary exists for the force (Newton did not converge).
std::vector<double> cable_sags(const Robot &robot, const Eigen::Vector3d &r,
                               const endless_data_f64_t &data, const Eigen::VectorXd &f);

// The point at unstretched arc s of a solved catenary (the closed form above).
void catenary_point(const Catenary &c, double w_npm, double ea_n, double s_m, double &x_m,
                    double &z_m);

} // namespace endless
