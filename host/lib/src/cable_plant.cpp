// The drives' own cable model (cable_plant.hpp).
#include "endless/host/cable_plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/Cholesky>

#include "endless/host/error.hpp"

namespace endless
{

namespace
{

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

bool finite3(const Eigen::Vector3d &v)
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// torque rows weigh as forces at this lever arm in the line search's norm
constexpr double k_arm_m = 0.1;

double merit(const Vec6 &r)
{
    return r.head<3>().squaredNorm() + r.tail<3>().squaredNorm() / (k_arm_m * k_arm_m);
}

} // namespace

bool plant_cable_path(const PlantCable &c, const Eigen::Vector3d &p, CablePath *path)
{
    if (!c.pulley) {
        const Eigen::Vector3d d = c.base - p;
        const double l = d.norm();
        if (!(l > 0.0)) {
            return false;
        }
        *path = CablePath{l, 0.0, c.base, d / l};
        return true;
    }
    const Eigen::Vector3d &w = c.pulley_axis;
    const double rp = c.pulley_radius_m;
    const Eigen::Vector3d v = p - c.base;
    const double vw = v.dot(w);
    const Eigen::Vector3d perp = v - vw * w;
    const double n = perp.norm();
    // p on the axis: every swivel angle gives the same path; take one
    const Eigen::Vector3d e = n > 1e-12 ? Eigen::Vector3d(perp / n) : w.unitOrthogonal();
    // p in the pulley's plane, coordinates along e and w from the pulley's centre a + rp e
    const double pe = v.dot(e) - rp, pw = vw;
    const double dist = std::hypot(pe, pw);
    if (!(dist > rp * (1.0 + 1e-12))) {
        return false;
    }
    // a sits at angle pi; the wrap turns towards -w (growing angle) until the first angle
    // whose tangent reaches p: beta - alpha, cos(alpha) = rp / dist
    const double beta = std::atan2(pw, pe), alpha = std::acos(rp / dist);
    double from_a = std::remainder(M_PI - beta, 2.0 * M_PI); // the angle of a from beta
    if (std::fabs(from_a) <= alpha) {
        // a already sees p without cutting into the pulley: no wrap
        const Eigen::Vector3d d = c.base - p;
        *path = CablePath{d.norm(), 0.0, c.base, d / d.norm()};
        return true;
    }
    double wrap = std::fmod(beta - alpha - M_PI, 2.0 * M_PI);
    if (wrap < 0.0) {
        wrap += 2.0 * M_PI;
    }
    const double theta = M_PI + wrap;
    const Eigen::Vector3d centre = c.base + rp * e;
    const Eigen::Vector3d q = centre + rp * (std::cos(theta) * e + std::sin(theta) * w);
    const Eigen::Vector3d d = q - p;
    const double free_m = d.norm();
    *path = CablePath{rp * wrap + free_m, wrap, q, d / free_m};
    return true;
}

CablePlant::CablePlant(std::vector<PlantCable> cables, const Vec6 &wrench, const PlantPose &start)
    : cables_(std::move(cables)), wrench_(wrench), pose_(start)
{
    if (cables_.empty()) {
        throw InputError("cable plant: no cable");
    }
    for (size_t i = 0; i < cables_.size(); ++i) {
        const PlantCable &c = cables_[i];
        const std::string w = "cable plant: cable " + std::to_string(i + 1) + ": ";
        if (!finite3(c.base) || !finite3(c.platform)) {
            throw InputError(w + "an anchor is not finite");
        }
        if (!(c.ea_n > 0.0) || !std::isfinite(c.ea_n)) {
            throw InputError(w + "E A must be finite and > 0 (got " + short_value(c.ea_n) +
                             " N): a rigid cable has no elastic equilibrium");
        }
        if (c.pulley && (!(c.pulley_radius_m > 0.0) || !std::isfinite(c.pulley_radius_m) ||
                         !finite3(c.pulley_axis) || std::fabs(c.pulley_axis.norm() - 1.0) > 1e-9)) {
            throw InputError(w + "the pulley needs a radius > 0 and a unit axis");
        }
    }
    if (!wrench_.allFinite() || !finite3(start.r) || !start.q.coeffs().allFinite()) {
        throw InputError("cable plant: the wrench and the start pose must be finite");
    }
    pose_.q.normalize();
    tension_.assign(cables_.size(), 0.0);
}

bool CablePlant::residual(const PlantPose &x, const std::vector<double> &l0_m, Vec6 *res,
                          std::vector<double> *f) const
{
    double energy = 0.0;
    return evaluate(x, l0_m, res, f, &energy, nullptr);
}

bool CablePlant::evaluate(const PlantPose &x, const std::vector<double> &l0_m, Vec6 *res,
                          std::vector<double> *f, double *energy_j, Mat6 *K) const
{
    double energy = 0.0;
    if (K != nullptr) {
        K->setZero();
    }
    const Eigen::Matrix3d R = x.q.toRotationMatrix();
    Vec6 sum = wrench_;
    for (size_t i = 0; i < cables_.size(); ++i) {
        const Eigen::Vector3d rb = R * cables_[i].platform;
        CablePath path;
        if (!plant_cable_path(cables_[i], x.r + rb, &path)) {
            return false;
        }
        const double stretch = std::max(0.0, path.length_m - l0_m[i]);
        const double fi = cables_[i].ea_n * stretch / l0_m[i];
        energy += 0.5 * fi * stretch;
        Vec6 a;
        a << path.unit, rb.cross(path.unit);
        sum += fi * a;
        if (K != nullptr && stretch > 0.0) {
            K->noalias() += (cables_[i].ea_n / l0_m[i]) * a * a.transpose();
        }
        if (f != nullptr) {
            (*f)[i] = fi;
        }
    }
    *res = sum;
    *energy_j = energy;
    return true;
}

PlantSolve CablePlant::solve(const std::vector<double> &l0_m)
{
    PlantSolve out;
    if (l0_m.size() != cables_.size()) {
        throw InputError("cable plant: " + std::to_string(l0_m.size()) + " lengths for " +
                         std::to_string(cables_.size()) + " cables");
    }
    for (double l0 : l0_m) {
        if (!(l0 > 0.0) || !std::isfinite(l0)) {
            return out;
        }
    }
    // drums that moved less than changes the tensions by the tolerance (EA dl0 / l0, the
    // platform held) leave the last equilibrium: a drive settling onto its target moves
    // by ever smaller amounts
    double df_max = std::numeric_limits<double>::infinity();
    if (last_converged_ && last_l0_.size() == l0_m.size()) {
        df_max = 0.0;
        for (size_t i = 0; i < l0_m.size(); ++i) {
            df_max = std::max(df_max, cables_[i].ea_n * std::fabs(l0_m[i] - last_l0_[i]) / l0_m[i]);
        }
    }
    if (df_max < k_tol_n) {
        out.converged = true;
        out.residual_n = last_.residual_n;
        out.residual_nm = last_.residual_nm;
        return out;
    }
    std::vector<double> f(cables_.size(), 0.0);
    Vec6 res;
    Mat6 K;
    double energy = 0.0;
    if (!evaluate(pose_, l0_m, &res, &f, &energy, &K)) {
        return out;
    }
    double m = merit(res);
    for (out.iterations = 0; out.iterations < k_max_iterations; ++out.iterations) {
        if (res.head<3>().norm() <= k_tol_n && res.tail<3>().norm() <= k_tol_nm) {
            out.converged = true;
            break;
        }
        // K (of the taut cables at the current pose) came with the residual
        // Levenberg term: a small fraction of K's scale keeps a singular K (slack cables)
        // solvable without changing a regular step measurably; it grows when no step along
        // the direction is accepted
        const double scale = K.trace() / 6.0 + 1.0;
        bool better = false;
        for (double mu = 1e-12 * scale; mu < 1e3 * scale && !better; mu *= 1e3) {
            const Vec6 step = (K + mu * Mat6::Identity()).ldlt().solve(res);
            if (!step.allFinite()) {
                continue;
            }
            // accepted: a lower residual, or a lower potential energy (elastic energy minus the
            // work of the applied wrench along the step; the residual is minus its gradient,
            // and K + mu I is positive definite, so the step descends it: the global part)
            const double descent = res.dot(step);
            double t = 1.0;
            for (int h = 0; h < 20 && !better; ++h, t *= 0.5) {
                PlantPose trial;
                trial.r = pose_.r + t * step.head<3>();
                const Eigen::Vector3d dtheta = t * step.tail<3>();
                const double angle = dtheta.norm();
                trial.q =
                    angle > 0.0
                        ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, dtheta / angle)) * pose_.q
                        : pose_.q;
                trial.q.normalize();
                Vec6 r2;
                Mat6 K2;
                double e2 = 0.0;
                std::vector<double> f2(cables_.size(), 0.0);
                if (!evaluate(trial, l0_m, &r2, &f2, &e2, &K2)) {
                    continue;
                }
                const double work = t * wrench_.dot(step);
                if (merit(r2) < m || e2 - energy - work < -1e-4 * t * descent) {
                    pose_ = trial;
                    res = r2;
                    f.swap(f2);
                    m = merit(r2);
                    energy = e2;
                    K = K2;
                    better = true;
                }
            }
        }
        if (!better) {
            break; // no step along Newton's direction lowers the residual: as good as it gets
        }
    }
    out.converged =
        out.converged || (res.head<3>().norm() <= k_tol_n && res.tail<3>().norm() <= k_tol_nm);
    out.residual_n = res.head<3>().norm();
    out.residual_nm = res.tail<3>().norm();
    tension_ = f;
    last_l0_ = l0_m;
    last_converged_ = out.converged;
    last_ = out;
    return out;
}

} // namespace endless
