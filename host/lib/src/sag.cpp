// Irvine's elastic catenary (sag.hpp).
#include "endless/host/sag.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "endless/host/error.hpp"

namespace endless
{

void catenary_point(const Catenary &c, double w, double ea, double s, double &x, double &z)
{
    const double H = c.h_n, V0 = c.v0_n;
    const double inv_ea = ea > 0 ? 1.0 / ea : 0.0;
    x = H * s * inv_ea + (H / w) * (std::asinh((V0 + w * s) / H) - std::asinh(V0 / H));
    z = (V0 * s + 0.5 * w * s * s) * inv_ea + (std::hypot(H, V0 + w * s) - std::hypot(H, V0)) / w;
}

Catenary solve_catenary(double dx, double dz, double f, double w, double ea)
{
    const double chord = std::hypot(dx, dz);
    if (!(dx >= 0) || !std::isfinite(dx) || !std::isfinite(dz) || !(chord >= 1e-6) || !(f > 0) ||
        !std::isfinite(f) || !(w > 0) || !std::isfinite(w) || !(ea >= 0) || !std::isfinite(ea)) {
        throw InputError("catenary: expected span dx >= 0, chord >= 1e-6 m, f > 0, w > 0, EA >= "
                         "0, found dx " +
                         std::to_string(dx) + " m, dz " + std::to_string(dz) + " m, f " +
                         std::to_string(f) + " N, w " + std::to_string(w) + " N/m, EA " +
                         std::to_string(ea) + " N");
    }
    if (dx < 1e-9 * chord) {
        throw InputError("catenary: a vertical cable does not sag (dx = " + std::to_string(dx) +
                         " m)");
    }
    // unknowns: the tension's angle at the platform end (H = f cos t, V0 = f sin t) and L0;
    // start from the straight cable
    double t = std::atan2(dz, dx);
    double l0 = ea > 0 ? chord / (1.0 + f / ea) : chord;
    Catenary c;
    c.chord_m = chord;
    auto residual = [&](double tt, double ll, double &rx, double &rz) {
        Catenary k;
        k.h_n = f * std::cos(tt);
        k.v0_n = f * std::sin(tt);
        catenary_point(k, w, ea, ll, rx, rz);
        rx -= dx;
        rz -= dz;
    };
    for (int it = 1; it <= 100; it++) {
        double rx, rz;
        residual(t, l0, rx, rz);
        if (std::hypot(rx, rz) < 1e-12 * (1.0 + chord)) {
            c.iterations = it;
            break;
        }
        // Jacobian by central differences of the closed form (2 x 2)
        const double ht = 1e-7, hl = 1e-7 * (1.0 + l0);
        double ax, az, bx, bz, cx, cz, dxx, dzz;
        residual(t + ht, l0, ax, az);
        residual(t - ht, l0, bx, bz);
        residual(t, l0 + hl, cx, cz);
        residual(t, l0 - hl, dxx, dzz);
        const double j11 = (ax - bx) / (2 * ht), j21 = (az - bz) / (2 * ht);
        const double j12 = (cx - dxx) / (2 * hl), j22 = (cz - dzz) / (2 * hl);
        const double det = j11 * j22 - j12 * j21;
        if (!(std::fabs(det) > 0) || !std::isfinite(det)) {
            throw InputError("catenary: singular Newton step");
        }
        double st = -(j22 * rx - j12 * rz) / det;
        double sl = -(-j21 * rx + j11 * rz) / det;
        // keep H > 0 (|t| < pi/2) and L0 > 0
        const double lim = 0.5 * (0.5 * M_PI - std::fabs(t));
        if (std::fabs(st) > lim) {
            sl *= lim / std::fabs(st);
            st = st > 0 ? lim : -lim;
        }
        t += st;
        l0 = std::max(0.5 * l0, l0 + sl);
        if (it == 100) {
            throw InputError(
                "catenary: no convergence in 100 iterations (f = " + std::to_string(f) +
                " N too low for w = " + std::to_string(w) + " N/m?)");
        }
    }
    c.h_n = f * std::cos(t);
    c.v0_n = f * std::sin(t);
    c.l0_m = l0;
    // largest distance from the chord: scan, then refine by golden section
    const double nx = -dz / chord, nz = dx / chord;
    auto dist = [&](double s) {
        double x, z;
        catenary_point(c, w, ea, s, x, z);
        return std::fabs(x * nx + z * nz);
    };
    const int n = 200;
    int best = 0;
    for (int j = 1; j < n; j++) {
        if (dist(l0 * j / n) > dist(l0 * best / n)) {
            best = j;
        }
    }
    double lo = l0 * std::max(0, best - 1) / n, hi = l0 * std::min(n, best + 1) / n;
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    for (int it = 0; it < 60; it++) {
        const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
        if (dist(a) > dist(b)) {
            hi = b;
        } else {
            lo = a;
        }
    }
    c.sag_m = dist(0.5 * (lo + hi));
    return c;
}

} // namespace endless

namespace endless
{

std::vector<double> cable_sags(const Robot &robot, const Eigen::Vector3d &r,
                               const endless_data_f64_t &data, const Eigen::VectorXd &f)
{
    const size_t m = robot.cables.size();
    if (f.size() != static_cast<Eigen::Index>(m)) {
        throw InputError("cable_sags: " + std::to_string(f.size()) + " forces for " +
                         std::to_string(m) + " cables");
    }
    std::vector<double> out(m, 0.0);
    for (size_t i = 0; i < m; i++) {
        const Cable &c = robot.cables[i];
        const double fi = f[static_cast<Eigen::Index>(i)];
        if (!(c.mass_per_m_kg > 0) || !(fi > 0)) {
            continue;
        }
        const Eigen::Vector3d p = r + Eigen::Vector3d(data.rb[i][0], data.rb[i][1], data.rb[i][2]);
        const Eigen::Vector3d d =
            Eigen::Vector3d(data.leave[i][0], data.leave[i][1], data.leave[i][2]) - p;
        const double dx = std::hypot(d.x(), d.y());
        if (dx < 1e-9 * d.norm()) {
            continue; // vertical: no sag
        }
        try {
            out[i] = solve_catenary(dx, d.z(), fi, 9.81 * c.mass_per_m_kg, c.ea_n).sag_m;
        } catch (const InputError &) {
            out[i] = std::numeric_limits<double>::infinity();
        }
    }
    return out;
}

} // namespace endless
