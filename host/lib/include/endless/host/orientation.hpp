// Orientation sets for total-orientation / inclusion workspaces.
//
// Spec grammar (CLI --orientation):
//   constant                    identity only
//   rpy:R,P,Y                   one orientation, radians
//   yaw:N                       N yaw angles phi_k = -pi + 2 pi k / N, k = 0..N-1 (the
//                               reference grid of ../shared/reference/README.md)
//   range:roll=A:B:N,pitch=A:B:N,yaw=A:B:N   every combination, each axis optional
//                               (missing = 0), N >= 1 points from A to B inclusive (N = 1: A)
// Angles: `90deg`, `1.5708rad`, or a plain number in radians; each in [-4 pi, 4 pi] and a
// range's span at most 4 pi (a larger one means nothing more, and a unit slip such as
// rpy:0,0,90 is refused with a hint). A malformed spec throws InputError naming the spec and
// the problem.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace endless
{

struct Orientation {
    double roll = 0, pitch = 0, yaw = 0;
    Eigen::Matrix3d R() const; // Rz(yaw) Ry(pitch) Rx(roll), as endless_rot_from_rpy_f64
};

struct OrientationSet {
    std::string spec;
    std::vector<Orientation> items;
    bool degrees = false; // the spec gave its angles in degrees: print them so
    static OrientationSet parse(const std::string &spec);
    // an angle [rad] in the spec's unit: "90 deg" or "1.571 rad"
    std::string format_angle(double rad) const;
};

// One angle with an optional unit (`90deg`, `1.5708rad`, plain = rad) -> radians; throws
// InputError("WHAT: ...") for a malformed, non-finite or out-of-range (|a| > limit_rad) value.
// `degrees` (optional) is set when the unit was deg.
double parse_angle(const std::string &text, const std::string &what, double limit_rad,
                   bool *degrees = nullptr);

} // namespace endless
