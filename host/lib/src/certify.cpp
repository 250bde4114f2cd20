// Certified workspace maps (see certify.hpp; the derivation of the bound: docs/workspace.md).
#include "stopwatch.hpp"
#include "endless/host/certify.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "endless/host/error.hpp"
#include "endless/host/outfile.hpp"
#include "endless/host/output.hpp"
#include "endless/host/parallel.hpp"

namespace endless
{

namespace
{

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d rot_z(double yaw)
{
    const double c = std::cos(yaw), s = std::sin(yaw);
    Eigen::Matrix3d R;
    R << c, -s, 0, s, c, 0, 0, 0, 1;
    return R;
}

// Ry(pitch) Rx(roll): the tilt, applied before the yaw (Orientation::R).
Eigen::Matrix3d tilt_matrix(double roll, double pitch)
{
    Orientation o;
    o.roll = roll;
    o.pitch = pitch;
    o.yaw = 0.0;
    return o.R();
}

// The pose-dependent part of the bounds, computed once per piece centre (r0, yaw0): per cable
// the length |v_i0| and the derivative J_i (6 x 4) of the column a_i with respect to
// (x, y, z, yaw); Jbar = sum_i fbar_i J_i, the derivative of the wrench of the mid forces.
struct Local {
    std::vector<double> len0;
    std::vector<Eigen::Matrix<double, 6, 1>> a; // the columns a_i at the centre
    std::vector<Eigen::Matrix<double, 6, 4>> J;
    Eigen::Matrix<double, 6, 4> Jbar = Eigen::Matrix<double, 6, 4>::Zero();
};

constexpr int kMaxCables = 64;
constexpr int kForcePasses = 1; // reweighting steps of the forces of Lemma 4

// The force certificate's data at a piece centre for one wrench (Geometry::forces).
struct ForceData {
    bool ok = false;
    Eigen::VectorXd f0, s, zn;                  // forces, slacks to the limits, |z_i|
    Eigen::Matrix<double, 6, 4> Jf;             // sum_i f0_i J_i
    Eigen::Matrix<double, Eigen::Dynamic, 4> C; // rows z_i^T J_f
    Eigen::MatrixXd P0;                         // Z^T, m x 6
    double p2 = 0, r0 = 0, e0 = 0;              // >= |Z^T|_2^2; |M0 f0 + w|; |M0 Z^T - I|_F
};

// Per-cable data of the bound for one tilt.
struct Geometry {
    int m = 0;
    Eigen::Matrix3d tilt = Eigen::Matrix3d::Identity();
    std::vector<Eigen::Vector3d> base, q; // q_i = tilt b_i
    std::vector<double> qxy, qn, F;       // |q_i,xy|, |b_i|, max(|f_min|, |f_max|)
    std::vector<double> fbar, fdel;       // (f_min + f_max) / 2, (f_max - f_min) / 2

    Geometry(const Robot &robot, double roll, double pitch)
    {
        m = static_cast<int>(robot.cables.size());
        if (m > kMaxCables) {
            throw InputError("certify: more than " + std::to_string(kMaxCables) + " cables");
        }
        tilt = tilt_matrix(roll, pitch);
        for (const Cable &c : robot.cables) {
            base.push_back(c.base);
            const Eigen::Vector3d qi = tilt * c.platform;
            q.push_back(qi);
            qxy.push_back(std::hypot(qi.x(), qi.y()));
            qn.push_back(qi.norm());
            F.push_back(std::max(std::fabs(c.f_min), std::fabs(c.f_max)));
            fbar.push_back(0.5 * (c.f_min + c.f_max));
            fdel.push_back(0.5 * (c.f_max - c.f_min));
        }
    }

    Local local(const Eigen::Vector3d &r0, double yaw0) const
    {
        Local L;
        const double c = std::cos(yaw0), s = std::sin(yaw0);
        for (size_t i = 0; i < static_cast<size_t>(m); i++) {
            const Eigen::Vector3d rq(c * q[i].x() - s * q[i].y(), s * q[i].x() + c * q[i].y(),
                                     q[i].z());
            const Eigen::Vector3d v = base[i] - r0 - rq;
            const double n = v.norm();
            L.len0.push_back(n);
            Eigen::Matrix<double, 6, 4> J = Eigen::Matrix<double, 6, 4>::Zero();
            Eigen::Matrix<double, 6, 1> a = Eigen::Matrix<double, 6, 1>::Zero();
            if (n > 0.0) {
                const Eigen::Vector3d u = v / n;
                a << u, rq.cross(u);
                const Eigen::Vector3d dq(-rq.y(), rq.x(), 0.0); // d(R q)/d yaw = e_z x R q
                for (int k = 0; k < 4; k++) {
                    Eigen::Vector3d dv =
                        k < 3 ? Eigen::Vector3d(-Eigen::Vector3d::Unit(k)) : Eigen::Vector3d(-dq);
                    const Eigen::Vector3d du = (dv - u * u.dot(dv)) / n;
                    Eigen::Vector3d dm = rq.cross(du);
                    if (k == 3) {
                        dm += dq.cross(u);
                    }
                    J.col(k) << du, dm;
                }
            }
            L.Jbar += fbar[i] * J;
            L.J.push_back(J);
            L.a.push_back(a);
        }
        return L;
    }

    // Per cable over the piece (half, dyaw) around the centre of L: alpha_i >= |a_i - a_i0|
    // (Lemma 2) and K_i / 2 >= the second-order remainder of a_i (Lemma 3). False when a cable
    // can reach zero length on the piece.
    bool cable_bounds(const Local &L, const Eigen::Vector3d &half, double dyaw, double *alpha,
                      double *K) const
    {
        const double hn = half.norm(), d = std::fabs(dyaw);
        // |Rz(y) q - Rz(y0) q| = 2 |sin((y - y0) / 2)| |q_xy| <= rot |q_xy|
        const double rot = 2.0 * std::sin(0.5 * std::min(d, kPi));
        for (size_t i = 0; i < static_cast<size_t>(m); i++) {
            const double e = rot * qxy[i];     // moves of the anchor R b_i
            const double sv = hn + e;          // moves of v_i = a_i - r - R b_i
            const double rho = L.len0[i] - sv; // cable length >= rho
            if (!(rho > 0.0)) {
                return false;
            }
            const double du = std::min(2.0, sv / rho); // |u_i - u_i0|
            const double dm = e + qn[i] * du;          // |R b x u - R0 b x u0|
            alpha[i] = std::sqrt(du * du + dm * dm);
            const double v1 = hn + d * qxy[i];                         // |v_i'|
            const double v2 = d * d * qxy[i];                          // |v_i''|
            const double u1 = v1 / rho;                                // |u_i'|
            const double u2 = v2 / rho + 3.0 * v1 * v1 / (rho * rho);  // |u_i''|
            const double m2 = v2 + 2.0 * d * qxy[i] * u1 + qn[i] * u2; // |(q x u)''|
            K[i] = std::sqrt(u2 * u2 + m2 * m2);
        }
        return true;
    }

    // shift_bound with this tilt, Lemma 2 (docs/workspace.md, "Certified maps"): every cable's
    // worst change of its column.
    double lipschitz(const Local &L, const Eigen::Vector3d &half, double dyaw) const
    {
        double alpha[kMaxCables], K[kMaxCables];
        if (!cable_bounds(L, half, dyaw, alpha, K)) {
            return std::numeric_limits<double>::infinity();
        }
        double H = 0.0;
        for (size_t i = 0; i < static_cast<size_t>(m); i++) {
            H += F[i] * alpha[i];
        }
        // rounding of the sums above: far below the slack of a certificate
        return H * (1.0 + 1e-12);
    }

    // The first-order bound, Lemma 3 (docs/workspace.md): the change of the mid-force wrench
    // and of each cable's column to first order (largest at a vertex of the box), plus the
    // second-order remainders of the columns.
    double taylor(const Local &L, const Eigen::Vector3d &half, double dyaw) const
    {
        double alpha[kMaxCables], K[kMaxCables];
        if (!cable_bounds(L, half, dyaw, alpha, K)) {
            return std::numeric_limits<double>::infinity();
        }
        const double d = std::fabs(dyaw);
        double rem = 0.0;
        for (size_t i = 0; i < static_cast<size_t>(m); i++) {
            rem += 0.5 * F[i] * K[i];
        }
        double T = 0.0; // convex in the step: its largest value is at a vertex (8 up to sign)
        for (int o = 0; o < 8; o++) {
            const Eigen::Vector4d v((o & 1) ? half.x() : -half.x(), (o & 2) ? half.y() : -half.y(),
                                    (o & 4) ? half.z() : -half.z(), d);
            double t = (L.Jbar * v).norm();
            for (size_t i = 0; i < static_cast<size_t>(m); i++) {
                t += fdel[i] * (L.J[i] * v).norm();
            }
            T = std::max(T, t);
        }
        return (T + rem) * (1.0 + 1e-12);
    }

    // Lemma 4 (docs/workspace.md, "The force certificate"): at the piece centre (M0 = [a_i0]),
    // forces f0 with M0 f0 = -w, a right inverse P0 = Z^T of M0 and what the bound of the
    // correction needs. ok = false when M0 is (nearly) rank deficient.
    ForceData forces(const Local &L, const Wrench &w) const
    {
        ForceData D;
        Eigen::Matrix<double, 6, Eigen::Dynamic> M0(6, m);
        Eigen::VectorXd fb(m);
        for (int i = 0; i < m; i++) {
            M0.col(i) = L.a[static_cast<size_t>(i)];
            fb[i] = fbar[static_cast<size_t>(i)];
        }
        // P0 = Z^T, Z = G0^-1 M0 (G0 = M0 M0^T): the least-norm right inverse of M0. The forces:
        // f0 = fbar - Z_W^T (M0 fbar + w), Z_W = (M0 W M0^T)^-1 M0 W, the least change from fbar
        // weighted by W; reweighting steps (an l_8 fit) keep the cables with the least slack
        // nearest to fbar. Lemma 4 needs only M0 f0 = -w and M0 P0 = I (both checked below).
        Eigen::VectorXd wt = Eigen::VectorXd::Ones(m);
        Eigen::Matrix<double, 6, Eigen::Dynamic> Z(6, m);
        for (int pass = 0; pass < kForcePasses; pass++) {
            const Eigen::Matrix<double, 6, 6> G = M0 * wt.asDiagonal() * M0.transpose();
            const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(G);
            if (es.info() != Eigen::Success ||
                !(es.eigenvalues()[0] > 1e-9 * es.eigenvalues()[5])) {
                if (pass == 0) {
                    return D;
                }
                break; // keep the forces of the last step
            }
            const Eigen::Matrix<double, 6, 6> Gi = es.eigenvectors() *
                                                   es.eigenvalues().cwiseInverse().asDiagonal() *
                                                   es.eigenvectors().transpose();
            const Eigen::Matrix<double, 6, Eigen::Dynamic> ZW = Gi * M0 * wt.asDiagonal();
            if (pass == 0) {
                Z = ZW;
            }
            D.f0 = fb - ZW.transpose() * (M0 * fb + w);
            for (int i = 0; i < m; i++) {
                const double x = std::fabs(D.f0[i] - fb[i]) / std::max(1e-12, fdel[size_t(i)]);
                wt[i] = std::pow(x + 0.05, -6.0);
            }
            wt /= wt.maxCoeff();
        }
        // |P0|_2^2 = lambda_max(Z Z^T), P0 = Z^T; inflated for its rounding
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> ez(Z * Z.transpose());
        D.p2 = ez.eigenvalues()[5] * (1.0 + 1e-10);
        D.r0 = (M0 * D.f0 + w).norm(); // the rounding residual of the balance at the centre
        D.e0 = (M0 * Z.transpose() - Eigen::Matrix<double, 6, 6>::Identity()).norm(); // of M0 P0
        D.s.resize(m);
        D.zn.resize(m);
        D.Jf.setZero();
        for (int i = 0; i < m; i++) {
            const size_t k = static_cast<size_t>(i);
            D.s[i] = std::min(D.f0[i] - (fbar[k] - fdel[k]), (fbar[k] + fdel[k]) - D.f0[i]);
            D.zn[i] = Z.col(i).norm();
            D.Jf += D.f0[i] * L.J[k];
        }
        D.C = Z.transpose() * D.Jf;
        D.P0 = Z.transpose();
        D.ok = true;
        return D;
    }

    // min_i (s_i - B_i): B_i bounds |f_i(p) - f0_i| over the piece for the corrected forces
    // f(p) = f0 - P0 (M(p) P0)^-1 (M(p) f0 + w), which balance w at every pose p of the piece.
    // > slack proves every pose of the piece feasible for w. -infinity: no bound.
    double force_room(const Local &L, const ForceData &D, const Eigen::Vector3d &half, double dyaw,
                      double *bounds = nullptr) const
    {
        double alpha[kMaxCables], K[kMaxCables];
        if (!D.ok || !cable_bounds(L, half, dyaw, alpha, K)) {
            return -std::numeric_limits<double>::infinity();
        }
        const double d = std::fabs(dyaw);
        double rhoW = D.r0, eps2 = 0.0;
        for (int i = 0; i < m; i++) {
            rhoW += 0.5 * std::fabs(D.f0[i]) * K[i];
            eps2 += alpha[i] * alpha[i];
        }
        double maxJ = 0.0; // |J_f step| is convex: largest at a vertex
        for (int o = 0; o < 8; o++) {
            const Eigen::Vector4d v((o & 1) ? half.x() : -half.x(), (o & 2) ? half.y() : -half.y(),
                                    (o & 4) ? half.z() : -half.z(), d);
            maxJ = std::max(maxJ, (D.Jf * v).norm());
        }
        double gz = 0.0; // |E P0|_2 <= sum_i |a_i - a_i0| |z_i|, E = M(p) - M0
        for (int i = 0; i < m; i++) {
            gz += alpha[i] * D.zn[i];
        }
        const double gamma = std::min(gz, std::sqrt(eps2 * D.p2)) + D.e0; // >= |M(p) P0 - I|_2
        if (!(gamma < 1.0)) {
            return -std::numeric_limits<double>::infinity();
        }
        const double ymax = (maxJ + rhoW) / (1.0 - gamma); // >= |y|, y = (M(p) P0)^-1 r(p)
        double room = std::numeric_limits<double>::infinity();
        for (int i = 0; i < m; i++) {
            const double lin = std::fabs(D.C(i, 0)) * half.x() + std::fabs(D.C(i, 1)) * half.y() +
                               std::fabs(D.C(i, 2)) * half.z() + std::fabs(D.C(i, 3)) * d;
            const double B = (lin + D.zn[i] * (rhoW + gamma * ymax)) * (1.0 + 1e-12);
            room = std::min(room, D.s[i] - B);
            if (bounds != nullptr) {
                bounds[i] = B;
            }
        }
        return room;
    }

    double bound(const Local &L, const Eigen::Vector3d &half, double dyaw) const
    {
        return std::min(lipschitz(L, half, dyaw), taylor(L, half, dyaw));
    }
};

struct Item {
    Eigen::Vector3d center, half;
    double ya, yb;
    int depth;
};

class CellCertifier
{
  public:
    CellCertifier(const Robot &robot, const CertifySpec &spec, const Geometry &geo)
        : spec_(spec), geo_(geo), ev_(robot, Method::exact), vertices_(spec.wrenches.vertices())
    {
    }

    long tests = 0; // sampled feasibility tests (PoseEvaluator::feasible)

    // The state of the cell centred at c with half-width h; the witness when outside. First the
    // sampled check of the centre (the yaw angles of the set), then the subdivision, then, for a
    // cell left undecided, the sampled check of its 8 corners.
    CertState run(const Eigen::Vector3d &c, double h, CertWitness &witness, long &evals)
    {
        const Eigen::Vector3d half = Eigen::Vector3d::Constant(h);
        if (sampled_witness(c, half, witness, evals)) {
            return cert_outside;
        }
        const CertState s = descend(c, half, witness, evals);
        if (s != cert_undecided) {
            return s;
        }
        for (int o = 0; o < 8; o++) {
            const Eigen::Vector3d sgn((o & 1) ? 1.0 : -1.0, (o & 2) ? 1.0 : -1.0,
                                      (o & 4) ? 1.0 : -1.0);
            if (sampled_witness(c + sgn.cwiseProduct(half), Eigen::Vector3d::Zero(), witness,
                                evals)) {
                return cert_outside;
            }
        }
        return cert_undecided;
    }

    // True with a witness if the pose r is infeasible at one of the sampled yaw angles of the
    // set with margin < -slack. The witness region is the largest scaled copy of (room_half,
    // one sample step in yaw, inside the interval) around the pose that the bound proves.
    bool sampled_witness(const Eigen::Vector3d &r, const Eigen::Vector3d &room_half,
                         CertWitness &witness, long &evals)
    {
        const YawSet &ys = spec_.yaw;
        const double step =
            ys.samples.size() > 1 ? (ys.yaw_hi - ys.yaw_lo) / double(ys.samples.size()) : 0.0;
        for (double yaw : ys.samples) {
            const Eigen::Matrix3d R = rot_z(yaw) * geo_.tilt;
            for (size_t v = 0; v < vertices_.size(); v++) {
                tests++;
                if (ev_.feasible(r, R, vertices_[v])) {
                    continue;
                }
                const double m = ev_.capacity_margin(r, R, vertices_[v]);
                evals++;
                if (!(m < -spec_.slack)) {
                    continue; // within the slack of the border: not a witness
                }
                double d = step;
                if (!ys.full_turn) {
                    d = std::max(0.0, std::min({d, yaw - ys.yaw_lo, ys.yaw_hi - yaw}));
                }
                make_witness(r, room_half, yaw, d, v, m, geo_.local(r, yaw), witness);
                return true;
            }
        }
        return false;
    }

  private:
    void push_octants(const Item &it)
    {
        const Eigen::Vector3d h2 = 0.5 * it.half;
        for (int o = 0; o < 8; o++) {
            const Eigen::Vector3d sgn((o & 1) ? 1.0 : -1.0, (o & 2) ? 1.0 : -1.0,
                                      (o & 4) ? 1.0 : -1.0);
            stack_.push_back({it.center + sgn.cwiseProduct(h2), h2, it.ya, it.yb, it.depth + 1});
        }
    }

    // The forces of the force certificate at the centre of L, per wrench vertex.
    void prepare_forces(const Local &L)
    {
        fd_.clear();
        for (const Wrench &w : vertices_) {
            fd_.push_back(geo_.forces(L, w));
        }
    }

    // The force certificate's room over the piece (prepare_forces first), the smallest over the
    // wrench vertices.
    double force_room(const Local &L, const Eigen::Vector3d &half, double d) const
    {
        double room = std::numeric_limits<double>::infinity();
        for (const ForceData &D : fd_) {
            room = std::min(room, geo_.force_room(L, D, half, d));
        }
        return room;
    }

    // The witness of the pose (r, yaw) infeasible for vertex v with margin m0 < -slack: the
    // largest scaled copy of (half, d) around it with m0 + bound < -slack.
    void make_witness(const Eigen::Vector3d &r, const Eigen::Vector3d &half, double yaw, double d,
                      size_t v, double m0, const Local &L, CertWitness &witness) const
    {
        witness.center = r;
        witness.yaw = yaw;
        witness.wrench = vertices_[v];
        witness.margin = m0;
        const double H = geo_.bound(L, half, d);
        if (m0 + H < -spec_.slack) {
            witness.half = half;
            witness.dyaw = d;
            witness.bound = H;
            return;
        }
        double ok = 0.0, bad = 1.0;
        for (int k = 0; k < 14; k++) {
            const double mid = 0.5 * (ok + bad);
            if (m0 + geo_.bound(L, mid * half, mid * d) < -spec_.slack) {
                ok = mid;
            } else {
                bad = mid;
            }
        }
        witness.half = ok * half;
        witness.dyaw = ok * d;
        witness.bound = ok > 0.0 ? geo_.bound(L, ok * half, ok * d) : 0.0;
    }

    // The subdivision of the box (c, half) over the yaw interval of the set (docs/workspace.md,
    // "Subdivision").
    CertState descend(const Eigen::Vector3d &c, const Eigen::Vector3d &half, CertWitness &witness,
                      long &evals)
    {
        stack_.clear();
        const YawSet &ys = spec_.yaw;
        stack_.push_back({c, half, ys.yaw_lo, ys.yaw_hi, 0});
        const int max_depth = spec_.max_depth;
        const long budget = spec_.max_evaluations;
        bool undecided = false;
        long n = 0, steps = 0; // margins; pieces decided by the force certificate
        while (!stack_.empty()) {
            const Item it = stack_.back();
            stack_.pop_back();
            if (n >= budget || steps >= 10 * budget) {
                undecided = true;
                break;
            }
            const double y0 = 0.5 * (it.ya + it.yb), d = 0.5 * (it.yb - it.ya);
            const Local L = geo_.local(it.center, y0);
            if (!undecided) { // the force certificate first (Lemma 4): no margin needed
                prepare_forces(L);
                steps++;
                const double fr = force_room(L, it.half, d);
                if (fr > spec_.slack) {
                    continue; // every pose of the piece is feasible
                }
                if (force_room(L, it.half, 0.0) > spec_.slack) {
                    double ok = 0.0, bad = d; // the largest yaw half-width it proves
                    for (int k = 0; k < 14; k++) {
                        const double mid = 0.5 * (ok + bad);
                        if (force_room(L, it.half, mid) > spec_.slack) {
                            ok = mid;
                        } else {
                            bad = mid;
                        }
                    }
                    if (ok > 1e-9 * std::max(1.0, d)) {
                        stack_.push_back({it.center, it.half, it.ya, y0 - ok, it.depth});
                        stack_.push_back({it.center, it.half, y0 + ok, it.yb, it.depth});
                        continue;
                    }
                }
            }
            const Eigen::Matrix3d R = rot_z(y0) * geo_.tilt;
            double m0 = std::numeric_limits<double>::infinity();
            size_t worst = 0;
            for (size_t v = 0; v < vertices_.size(); v++) {
                const double mv = ev_.capacity_margin(it.center, R, vertices_[v]);
                n++;
                if (std::isnan(mv)) { // IK failed: the piece decides nothing
                    m0 = mv;
                    break;
                }
                if (mv < m0) {
                    m0 = mv;
                    worst = v;
                }
                if (!(mv >= -spec_.slack)) {
                    break;
                }
            }
            if (std::isnan(m0)) {
                undecided = true;
                continue;
            }
            if (undecided && !(m0 < -spec_.slack)) {
                continue; // the cell cannot be inside any more: only a witness is looked for
            }
            const double H = geo_.bound(L, it.half, d);
            if (m0 < -spec_.slack) {
                make_witness(it.center, it.half, y0, d, worst, m0, L, witness);
                evals += n;
                return cert_outside;
            }
            if (m0 - H > spec_.slack) {
                continue; // every pose of the piece is feasible
            }
            const double H0 = geo_.bound(L, it.half, 0.0);
            const double room = m0 - spec_.slack;
            const bool can_split = it.depth < max_depth;
            // Yaw steps cost about 1 / (room - H0) samples; the 8 octants 8 / (room - H0 / 2):
            // splitting pays when H0 > 14/15 room.
            if (H0 >= room || (can_split && H0 > (14.0 / 15.0) * room)) {
                if (!can_split) {
                    undecided = true;
                    continue;
                }
                push_octants(it);
                continue;
            }
            // the largest yaw half-width this sample proves: bound(d*) < room, bisection
            double ok = 0.0, bad = d;
            for (int k = 0; k < 14; k++) {
                const double mid = 0.5 * (ok + bad);
                if (geo_.bound(L, it.half, mid) < room) {
                    ok = mid;
                } else {
                    bad = mid;
                }
            }
            if (!(ok > 1e-9)) {
                undecided = true;
                continue;
            }
            stack_.push_back({it.center, it.half, it.ya, y0 - ok, it.depth});
            stack_.push_back({it.center, it.half, y0 + ok, it.yb, it.depth});
        }
        evals += n;
        return undecided ? cert_undecided : cert_inside;
    }

    const CertifySpec &spec_;
    const Geometry &geo_;
    PoseEvaluator ev_;
    std::vector<Wrench> vertices_;
    std::vector<Item> stack_;
    std::vector<ForceData> fd_;
};

} // namespace

YawSet YawSet::from(const OrientationSet &set)
{
    if (set.items.empty()) {
        throw InputError("certify: the orientation set '" + set.spec + "' is empty");
    }
    YawSet y;
    y.roll = set.items.front().roll;
    y.pitch = set.items.front().pitch;
    y.yaw_lo = y.yaw_hi = set.items.front().yaw;
    for (const Orientation &o : set.items) {
        if (o.roll != y.roll || o.pitch != y.pitch) {
            throw InputError("certify: the orientation set '" + set.spec +
                             "' varies roll or pitch; a certified map proves a yaw interval at "
                             "one tilt (constant, rpy:R,P,Y, yaw:N or range:...,yaw=A:B:N)");
        }
        y.yaw_lo = std::min(y.yaw_lo, o.yaw);
        y.yaw_hi = std::max(y.yaw_hi, o.yaw);
        y.samples.push_back(o.yaw);
    }
    if (set.spec.rfind("yaw:", 0) == 0) {
        y.full_turn = true;
        y.yaw_lo = -kPi;
        y.yaw_hi = kPi;
    }
    return y;
}

double shift_bound(const Robot &robot, const Eigen::Vector3d &r0, double roll, double pitch,
                   double yaw0, const Eigen::Vector3d &half, double dyaw)
{
    return shift_bounds(robot, r0, roll, pitch, yaw0, half, dyaw).best();
}

ShiftBounds shift_bounds(const Robot &robot, const Eigen::Vector3d &r0, double roll, double pitch,
                         double yaw0, const Eigen::Vector3d &half, double dyaw)
{
    const Geometry geo(robot, roll, pitch);
    const Local L = geo.local(r0, yaw0);
    return {geo.lipschitz(L, half.cwiseAbs(), dyaw), geo.taylor(L, half.cwiseAbs(), dyaw)};
}

ForceCertificate force_certificate(const Robot &robot, const Eigen::Vector3d &r0, double roll,
                                   double pitch, double yaw0, const Eigen::Vector3d &half,
                                   double dyaw, const Wrench &w)
{
    const Geometry geo(robot, roll, pitch);
    const Local L = geo.local(r0, yaw0);
    const ForceData D = geo.forces(L, w);
    ForceCertificate fc;
    if (!D.ok) {
        return fc;
    }
    std::vector<double> b(static_cast<size_t>(geo.m), 0.0);
    fc.room = geo.force_room(L, D, half.cwiseAbs(), dyaw, b.data());
    if (!std::isfinite(fc.room)) {
        return fc;
    }
    fc.ok = true;
    fc.f0 = D.f0;
    fc.P0 = D.P0;
    fc.bound = Eigen::Map<const Eigen::VectorXd>(b.data(), geo.m);
    return fc;
}

CertifiedMap certify_workspace(const Robot &robot, const CertifySpec &spec)
{
    const detail::Stopwatch sw;
    if (!(spec.cell > 0) || !std::isfinite(spec.cell)) {
        throw InputError("certify: cell: expected a number > 0");
    }
    if (spec.threads < 1) {
        throw InputError("certify: threads: expected >= 1");
    }
    if (spec.max_depth < 0 || spec.max_depth > 10) {
        throw InputError("certify: depth: expected 0 .. 10");
    }
    if (spec.max_evaluations < 1) {
        throw InputError("certify: evaluations: expected >= 1");
    }
    if (!(spec.slack >= 0) || !std::isfinite(spec.slack)) {
        throw InputError("certify: slack: expected a finite number >= 0");
    }
    const YawSet &ys = spec.yaw;
    if (!std::isfinite(ys.yaw_lo) || !std::isfinite(ys.yaw_hi) || ys.yaw_hi < ys.yaw_lo ||
        !std::isfinite(ys.roll) || !std::isfinite(ys.pitch)) {
        throw InputError("certify: the yaw interval must be finite with lo <= hi");
    }
    const bool restricted = !(spec.only.min.isZero() && spec.only.max.isZero());
    if (restricted && !(spec.only.min.array() < spec.only.max.array()).all()) {
        throw InputError("certify: the box of the certified cells must have min < max per axis");
    }
    CertifiedMap out;
    out.box = spec.box;
    if (out.box.min.isZero() && out.box.max.isZero()) {
        out.box = robot.frame;
    }
    out.cell = spec.cell;
    double cells = 1;
    for (int a = 0; a < 3; a++) {
        const double c = std::floor((out.box.max[a] - out.box.min[a]) / spec.cell + 1e-9);
        if (!(c >= 1) || c > 65535) {
            std::ostringstream s;
            s << "certify: the box is " << c << " cells along axis " << a
              << ", expected 1 .. 65535";
            throw InputError(s.str());
        }
        out.dims[a] = static_cast<int>(c);
        cells *= c;
    }
    if (cells > 2e9) {
        throw InputError("certify: more than 2e9 cells (choose a larger cell)");
    }
    const Geometry geo(robot, ys.roll, ys.pitch);
    const Eigen::Vector3i n = out.dims;
    const long rows = static_cast<long>(n.y()) * n.z();
    const int threads = static_cast<int>(std::min<long>(spec.threads, rows));
    std::vector<CellCertifier> workers;
    workers.reserve(static_cast<size_t>(threads));
    for (int t = 0; t < threads; t++) {
        workers.emplace_back(robot, spec, geo);
    }
    out.state.assign(static_cast<size_t>(cells), cert_undecided);
    std::vector<CertWitness> wit(static_cast<size_t>(cells));
    std::vector<long> evals(static_cast<size_t>(threads), 0);
    parallel_for(threads, spec.progress, "certify", rows, [&](int t, long row) {
        const int j = static_cast<int>(row % n.y()), k = static_cast<int>(row / n.y());
        for (int i = 0; i < n.x(); i++) {
            const long idx = i + static_cast<long>(n.x()) * row;
            const Eigen::Vector3d c =
                out.box.min + spec.cell * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
            if (restricted && !((c.array() >= spec.only.min.array()).all() &&
                                (c.array() <= spec.only.max.array()).all())) {
                continue; // not asked for: undecided
            }
            CertWitness &w = wit[static_cast<size_t>(idx)];
            w.cell = idx;
            out.state[static_cast<size_t>(idx)] = workers[static_cast<size_t>(t)].run(
                c, 0.5 * spec.cell, w, evals[static_cast<size_t>(t)]);
        }
    });
    for (size_t c = 0; c < out.state.size(); c++) {
        switch (out.state[c]) {
        case cert_inside: out.inside++; break;
        case cert_outside:
            out.outside++;
            out.witnesses.push_back(wit[c]);
            break;
        default: out.undecided++; break;
        }
    }
    for (int t = 0; t < threads; t++) {
        out.evaluations += evals[static_cast<size_t>(t)];
        out.tests += workers[static_cast<size_t>(t)].tests;
    }
    out.threads = threads;
    out.seconds = sw.wall();
    out.cpu_seconds = sw.cpu();
    return out;
}

void write_certified(const std::string &dir, const Robot &robot, const std::string &orientations,
                     const CertifySpec &spec, const CertifiedMap &map)
{
    using J = nlohmann::ordered_json;
    const double v = map.cell * map.cell * map.cell;
    std::vector<Eigen::Vector3d> points;
    const Eigen::Vector3i n = map.dims;
    for (size_t c = 0; c < map.state.size(); c++) {
        if (map.state[c] == cert_inside) {
            const long i = static_cast<long>(c) % n.x(), j = static_cast<long>(c) / n.x() % n.y(),
                       k = static_cast<long>(c) / n.x() / n.y();
            points.push_back(map.box.min + map.cell * Eigen::Vector3d(double(i) + 0.5,
                                                                      double(j) + 0.5,
                                                                      double(k) + 0.5));
        }
    }
    J rep;
    rep["robot"] = {{"name", robot.name}, {"cables", robot.cables.size()}};
    rep["orientations"] = {{"spec", orientations},
                           {"roll_rad", spec.yaw.roll},
                           {"pitch_rad", spec.yaw.pitch},
                           {"yaw_rad", {spec.yaw.yaw_lo, spec.yaw.yaw_hi}},
                           {"full_turn", spec.yaw.full_turn}};
    J lo = J::array(), hi = J::array();
    for (int k = 0; k < 6; k++) {
        lo.push_back(spec.wrenches.lo[k]);
        hi.push_back(spec.wrenches.hi[k]);
    }
    rep["wrench_set"] = {{"lo", lo}, {"hi", hi}, {"vertices", spec.wrenches.vertices().size()}};
    rep["grid"] = {{"cell_m", map.cell},
                   {"box",
                    {{"min", {map.box.min.x(), map.box.min.y(), map.box.min.z()}},
                     {"max", {map.box.max.x(), map.box.max.y(), map.box.max.z()}}}},
                   {"dims", {n.x(), n.y(), n.z()}},
                   {"cells", map.state.size()}};
    rep["certify"] = {{"max_depth", spec.max_depth},
                      {"max_evaluations", spec.max_evaluations},
                      {"slack", spec.slack}};
    rep["inside_cells"] = map.inside;
    rep["outside_cells"] = map.outside;
    rep["undecided_cells"] = map.undecided;
    rep["inside_m3"] = double(map.inside) * v;
    rep["undecided_m3"] = double(map.undecided) * v;
    rep["evaluations"] = map.evaluations;
    rep["sampled_tests"] = map.tests;
    rep["seconds"] = map.seconds;
    rep["cpu_seconds"] = map.cpu_seconds;
    rep["threads"] = map.threads;
    write_file_atomic(dir + "report.json", rep.dump(2) + "\n");
    write_file_atomic(dir + "certified.u8", std::string(map.state.begin(), map.state.end()));
    std::string csv = "cell,x_m,y_m,z_m,half_x_m,half_y_m,half_z_m,yaw_rad,dyaw_rad,fx,fy,fz,mx,my,"
                      "mz,margin,bound\n";
    char buf[64];
    for (const CertWitness &w : map.witnesses) {
        csv += std::to_string(w.cell);
        const double vals[] = {w.center.x(), w.center.y(), w.center.z(), w.half.x(),
                               w.half.y(),   w.half.z(),   w.yaw,        w.dyaw};
        for (double x : vals) {
            std::snprintf(buf, sizeof buf, ",%.17g", x);
            csv += buf;
        }
        for (int k = 0; k < 6; k++) {
            std::snprintf(buf, sizeof buf, ",%.17g", w.wrench[k]);
            csv += buf;
        }
        std::snprintf(buf, sizeof buf, ",%.9g,%.9g\n", w.margin, w.bound);
        csv += buf;
    }
    write_file_atomic(dir + "witnesses.csv", csv);
    write_points_csv(dir + "points.csv", points);
}

} // namespace endless
