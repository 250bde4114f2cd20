// Cable elasticity and platform stiffness (stiffness.hpp, docs/cable-model.md).
#include "endless/host/stiffness.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>

#include "endless/host/error.hpp"

namespace endless
{

namespace
{

Eigen::Matrix3d skew(const Eigen::Vector3d &v)
{
    Eigen::Matrix3d s;
    s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return s;
}

Eigen::Vector3d vec3(const double *p)
{
    return Eigen::Vector3d(p[0], p[1], p[2]);
}

// d u / d p for the platform anchor p: -(I - u u^T) / s for a straight cable; with a pulley
// the leave point also turns with the swivel angle, d gamma = n . dp / h, which moves it by
// rho_L d gamma along n = w x e (orthogonal to the cable's plane): + (rho_L / h) n n^T / s.
Eigen::Matrix3d du_dp(const endless_model_f64_t &model, const endless_data_f64_t &data, int i,
                      const Eigen::Vector3d &p)
{
    const Eigen::Vector3d u = vec3(data.u[i]);
    const double s = data.free_length[i];
    Eigen::Matrix3d M = -(Eigen::Matrix3d::Identity() - u * u.transpose()) / s;
    if (model.pulley[i] == 0u) {
        return M;
    }
    const Eigen::Vector3d a = vec3(model.base[i]);
    const Eigen::Vector3d w = vec3(model.pulley_axis[i]);
    const Eigen::Vector3d d = p - a;
    const Eigen::Vector3d dp = d - d.dot(w) * w;
    const double h = dp.norm();
    if (!(h > 1e-9)) {
        return M; // on the axis: the swivel term is undefined (and the wrap is 0 there)
    }
    const Eigen::Vector3d e = dp / h;
    const Eigen::Vector3d n = w.cross(e);
    const double rho_l = (vec3(data.leave[i]) - a).dot(e);
    return M + (rho_l / h) * n * n.transpose() / s;
}

} // namespace

double unstretched_length(double length_m, double force_n, double ea_n)
{
    if (!std::isfinite(length_m) || !std::isfinite(force_n) || !std::isfinite(ea_n) ||
        force_n < 0) {
        throw InputError("unstretched length: expected finite length, force >= 0 and EA, found " +
                         std::to_string(length_m) + " m, " + std::to_string(force_n) + " N, " +
                         std::to_string(ea_n) + " N");
    }
    return ea_n > 0 ? length_m / (1.0 + force_n / ea_n) : length_m;
}

Stiffness platform_stiffness(const Robot &robot, const endless_model_f64_t &model,
                             const endless_pose_f64_t &pose, const endless_data_f64_t &data,
                             const Eigen::VectorXd &f)
{
    const int m = model.m;
    if (static_cast<int>(robot.cables.size()) != m || f.size() != m || data.ik_valid == 0) {
        throw InputError("stiffness: expected " + std::to_string(robot.cables.size()) +
                         " cables with valid kinematics and as many forces, found " +
                         std::to_string(f.size()) + " forces");
    }
    Stiffness out;
    out.k.resize(m);
    out.unstretched_m.resize(m);
    for (int i = 0; i < m; i++) {
        const double ea = robot.cables[static_cast<size_t>(i)].ea_n;
        if (!(ea > 0)) {
            throw InputError("cables[" + std::to_string(i) +
                             "].ea_n: the stiffness needs every cable's EA (N), found none");
        }
        out.unstretched_m[i] = unstretched_length(data.length[i], f[i], ea);
        out.k[i] = ea / out.unstretched_m[i];
        Vector6d col;
        for (int k = 0; k < 6; k++) {
            col[k] = data.at[k][i];
        }
        out.elastic += out.k[i] * col * col.transpose();

        const Eigen::Vector3d u = vec3(data.u[i]);
        const Eigen::Vector3d rb = vec3(data.rb[i]);
        const Eigen::Vector3d p = vec3(pose.r) + rb;
        const Eigen::Matrix3d M = du_dp(model, data, i, p);
        const Eigen::Matrix3d B = skew(rb);
        // dp = dr - B dtheta; d(Rb x u) = (dtheta x Rb) x u + B du
        Matrix6d D;
        D.block<3, 3>(0, 0) = M;
        D.block<3, 3>(0, 3) = -M * B;
        D.block<3, 3>(3, 0) = B * M;
        D.block<3, 3>(3, 3) =
            -B * M * B + rb * u.transpose() - u.dot(rb) * Eigen::Matrix3d::Identity();
        out.geometric -= f[i] * D;
    }
    return out;
}

EigenMin smallest_eigen(const Eigen::MatrixXd &K)
{
    const Eigen::MatrixXd S = 0.5 * (K + K.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
    EigenMin r;
    r.value = es.eigenvalues()[0];
    r.direction = es.eigenvectors().col(0);
    return r;
}

} // namespace endless
