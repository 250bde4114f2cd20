// Certified workspace maps (see certify.hpp; the derivation of the bound: docs/workspace.md).
#include "stopwatch.hpp"
#include "endless/host/certify.hpp"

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
    std::vector<Eigen::Matrix<double, 6, 4>> J;
    Eigen::Matrix<double, 6, 4> Jbar = Eigen::Matrix<double, 6, 4>::Zero();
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
            if (n > 0.0) {
                const Eigen::Vector3d u = v / n;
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
        }
        return L;
    }

    // shift_bound with this tilt, Lemma 2 (docs/workspace.md, "Certified maps"): every cable's
    // worst change of its column.
    double lipschitz(const Local &L, const Eigen::Vector3d &half, double dyaw) const
    {
        const double half_norm = half.norm();
        // |Rz(y) q - Rz(y0) q| = 2 |sin((y - y0) / 2)| |q_xy| <= rot |q_xy|
        const double rot = 2.0 * std::sin(0.5 * std::min(std::fabs(dyaw), kPi));
        double H = 0.0;
        for (size_t i = 0; i < static_cast<size_t>(m); i++) {
            const double e = rot * qxy[i];     // moves of the anchor R b_i
            const double sv = half_norm + e;   // moves of v_i = a_i - r - R b_i
            const double rho = L.len0[i] - sv; // cable length >= rho
            if (!(rho > 0.0)) {
                return std::numeric_limits<double>::infinity();
            }
            const double du = std::min(2.0, sv / rho); // |u_i - u_i0|
            const double dm = e + qn[i] * du;          // |R b x u - R0 b x u0|
            H += F[i] * std::sqrt(du * du + dm * dm);
        }
        // rounding of the sums above: far below the slack of a certificate
        return H * (1.0 + 1e-12);
    }

    // The first-order bound, Lemma 3 (docs/workspace.md): the change of the mid-force wrench
    // and of each cable's column to first order (largest at a vertex of the box), plus the
    // second-order remainders of the columns.
    double taylor(const Local &L, const Eigen::Vector3d &half, double dyaw) const
    {
        const double hn = half.norm(), d = std::fabs(dyaw);
        const double rot = 2.0 * std::sin(0.5 * std::min(d, kPi));
        double rem = 0.0;
        for (size_t i = 0; i < static_cast<size_t>(m); i++) {
            const double rho = L.len0[i] - (hn + rot * qxy[i]); // |v_i| >= rho on the piece
            if (!(rho > 0.0)) {
                return std::numeric_limits<double>::infinity();
            }
            const double v1 = hn + d * qxy[i];                         // |v_i'|
            const double v2 = d * d * qxy[i];                          // |v_i''|
            const double u1 = v1 / rho;                                // |u_i'|
            const double u2 = v2 / rho + 3.0 * v1 * v1 / (rho * rho);  // |u_i''|
            const double m2 = v2 + 2.0 * d * qxy[i] * u1 + qn[i] * u2; // |(q x u)''|
            rem += 0.5 * F[i] * std::sqrt(u2 * u2 + m2 * m2);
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

    // The state of the cell centred at c with half-width h; the witness when outside.
    CertState run(const Eigen::Vector3d &c, double h, CertWitness &witness, long &evals)
    {
        stack_.clear();
        const YawSet &ys = spec_.yaw;
        stack_.push_back({c, Eigen::Vector3d::Constant(h), ys.yaw_lo, ys.yaw_hi, 0});
        bool undecided = false;
        long n = 0;
        while (!stack_.empty()) {
            const Item it = stack_.back();
            stack_.pop_back();
            if (n >= spec_.max_evaluations) {
                undecided = true;
                break;
            }
            const double y0 = 0.5 * (it.ya + it.yb), d = 0.5 * (it.yb - it.ya);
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
            const Local L = geo_.local(it.center, y0);
            const double H = geo_.bound(L, it.half, d);
            if (m0 < -spec_.slack) {
                witness.center = it.center;
                witness.yaw = y0;
                witness.wrench = vertices_[worst];
                witness.margin = m0;
                if (m0 + H < -spec_.slack) {
                    witness.half = it.half;
                    witness.dyaw = d;
                    witness.bound = H;
                } else { // the largest scaled piece around the pose that the bound proves
                    double ok = 0.0, bad = 1.0;
                    for (int k = 0; k < 14; k++) {
                        const double mid = 0.5 * (ok + bad);
                        if (m0 + geo_.bound(L, mid * it.half, mid * d) < -spec_.slack) {
                            ok = mid;
                        } else {
                            bad = mid;
                        }
                    }
                    witness.half = ok * it.half;
                    witness.dyaw = ok * d;
                    witness.bound = ok > 0.0 ? geo_.bound(L, ok * it.half, ok * d) : 0.0;
                }
                evals += n;
                return cert_outside;
            }
            if (m0 - H > spec_.slack) {
                continue; // every pose of the piece is feasible
            }
            const double H0 = geo_.bound(L, it.half, 0.0);
            const double room = m0 - spec_.slack;
            const bool can_split = it.depth < spec_.max_depth;
            // Yaw steps cost about 1 / (room - H0) samples; the 8 octants 8 / (room - H0 / 2):
            // splitting pays when H0 > 14/15 room.
            if (H0 >= room || (can_split && H0 > (14.0 / 15.0) * room)) {
                if (!can_split) {
                    undecided = true;
                    continue;
                }
                const Eigen::Vector3d h2 = 0.5 * it.half;
                for (int o = 0; o < 8; o++) {
                    const Eigen::Vector3d sgn((o & 1) ? 1.0 : -1.0, (o & 2) ? 1.0 : -1.0,
                                              (o & 4) ? 1.0 : -1.0);
                    stack_.push_back(
                        {it.center + sgn.cwiseProduct(h2), h2, it.ya, it.yb, it.depth + 1});
                }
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

  private:
    const CertifySpec &spec_;
    const Geometry &geo_;
    PoseEvaluator ev_;
    std::vector<Wrench> vertices_;
    std::vector<Item> stack_;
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
            out.state[static_cast<size_t>(idx)] = workers[static_cast<size_t>(t)].run(
                c, 0.5 * spec.cell, w, evals[static_cast<size_t>(t)]);
            w.cell = idx;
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
    for (long e : evals) {
        out.evaluations += e;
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
