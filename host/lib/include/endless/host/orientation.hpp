// Orientation sets for total-orientation / inclusion workspaces.
//
// Spec grammar (CLI --orientation):
//   constant                    identity only
//   rpy:R,P,Y                   one orientation, radians
//   yaw:N                       N yaw angles phi_k = -pi + 2 pi k / N, k = 0..N-1 (the
//                               reference grid of ../shared/reference/README.md)
//   range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N   every combination, each axis optional
//                               (missing = 0), N >= 1 points from A to B inclusive (N = 1: A)
// Angles in radians; a malformed spec throws InputError naming the spec and the problem.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace endless {

struct Orientation {
    double roll = 0, pitch = 0, yaw = 0;
    Eigen::Matrix3d R() const; // Rz(yaw) Ry(pitch) Rx(roll), as endless_rot_from_rpy_f64
};

struct OrientationSet {
    std::string spec;
    std::vector<Orientation> items;
    static OrientationSet parse(const std::string &spec);
};

} // namespace endless
