// Cable-cable interference: Perreault regions, segment distances, maps (see interference.hpp
// and docs/interference.md).
#include "stopwatch.hpp"
#include "endless/host/interference.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <exception>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <utility>

#include "endless/host/cable_plant.hpp"
#include "endless/host/error.hpp"
#include "endless/host/parallel.hpp"

namespace endless
{

namespace
{

constexpr double k_pi = 3.14159265358979323846;
constexpr double k_two_pi = 2.0 * k_pi;
constexpr double k_inf = std::numeric_limits<double>::infinity();

using V3 = Eigen::Vector3d;

using detail::Stopwatch;

// Rz(phi) v from cos and sin
inline V3 rot_z(double c, double s, const V3 &v)
{
    return {c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z()};
}

inline double xy_norm(const V3 &v)
{
    return std::hypot(v.x(), v.y());
}

void check_pair(const Robot &robot, int i, int j)
{
    const int m = static_cast<int>(robot.cables.size());
    if (i < 0 || j < 0 || i >= m || j >= m || i == j) {
        std::ostringstream s;
        s << "cable pair (" << i << ", " << j << "): expected two different indices in [0, " << m
          << "), found (" << i << ", " << j << ")";
        throw InputError(s.str());
    }
}

bool same_point(const V3 &a, const V3 &b)
{
    return (a - b).cwiseAbs().maxCoeff() <= 1e-12;
}

// ---------------------------------------------------------------------------------------
// Pair data prepared once per map

struct ArcData {
    YawArc arc;
    std::vector<double> c, s; // cos / sin of the samples
};

struct PairData {
    size_t index = 0; // in the list of pairs
    int i = 0, j = 0;
    AnchorShare share = AnchorShare::none;
    V3 ai, aj, A; // A = a_j - a_i
    // per arc: tilted platform anchors, their difference and b_i x db
    std::vector<V3> bi, bj, db, w;
    std::vector<double> lphi; // |b_i,xy| + |b_j,xy|: Lipschitz bound of the distance in phi [m/rad]
    std::vector<double> bxy_max; // max(|b_i,xy|, |b_j,xy|)
};

std::vector<ArcData> arc_data(const OrientationSet &set)
{
    std::vector<ArcData> out;
    for (auto &a : yaw_arcs(set)) {
        ArcData d;
        d.arc = a;
        for (double phi : a.samples) {
            d.c.push_back(std::cos(phi));
            d.s.push_back(std::sin(phi));
        }
        out.push_back(std::move(d));
    }
    return out;
}

std::vector<PairData> pair_data(const Robot &robot, const std::vector<ArcData> &arcs)
{
    std::vector<PairData> out;
    const int m = static_cast<int>(robot.cables.size());
    for (int i = 0; i < m; i++) {
        for (int j = i + 1; j < m; j++) {
            PairData p;
            p.index = out.size();
            p.i = i;
            p.j = j;
            p.share = shared_anchor(robot, i, j);
            p.ai = robot.cables[static_cast<size_t>(i)].base;
            p.aj = robot.cables[static_cast<size_t>(j)].base;
            p.A = p.aj - p.ai;
            for (const auto &a : arcs) {
                const V3 bi = a.arc.tilt * robot.cables[static_cast<size_t>(i)].platform;
                const V3 bj = a.arc.tilt * robot.cables[static_cast<size_t>(j)].platform;
                p.bi.push_back(bi);
                p.bj.push_back(bj);
                p.db.push_back(bj - bi);
                p.w.push_back(bi.cross(bj - bi));
                p.lphi.push_back(xy_norm(bi) + xy_norm(bj));
                p.bxy_max.push_back(std::max(xy_norm(bi), xy_norm(bj)));
            }
            out.push_back(std::move(p));
        }
    }
    return out;
}

double asin1(double x)
{
    return std::asin(std::min(1.0, std::max(0.0, x)));
}

// Shared-anchor rule at one pose: anchor c, free ends ei, ej; margin m [m] displaces the ends.
bool shared_rule(const V3 &c, const V3 &ei, const V3 &ej, double theta_c, double zone, double m)
{
    const V3 ui = ei - c, uj = ej - c;
    const double li = ui.norm(), lj = uj.norm();
    if (std::min(li, lj) + m <= zone) {
        return false;
    }
    if (li <= m || lj <= m) {
        return true; // an end within the margin of the anchor: no angle bound
    }
    const double theta = std::atan2(ui.cross(uj).norm(), ui.dot(uj));
    return theta < theta_c + asin1(m / li) + asin1(m / lj);
}

struct SharedPose {
    V3 c, ei, ej;
};

inline SharedPose shared_pose(const PairData &p, size_t a, const V3 &r, double cs, double sn)
{
    SharedPose sp;
    if (p.share == AnchorShare::base) {
        sp.c = p.ai;
        sp.ei = r + rot_z(cs, sn, p.bi[a]);
        sp.ej = r + rot_z(cs, sn, p.bj[a]);
    } else {
        sp.c = r + rot_z(cs, sn, p.bi[a]);
        sp.ei = p.ai;
        sp.ej = p.aj;
    }
    return sp;
}

struct Tally {
    long evaluations = 0;
    // per pair and arc: the sample that last found interference; a full turn is scanned from
    // there (neighbouring cells usually interfere near the same yaw)
    std::vector<size_t> hint;
    size_t arcs = 0;
    size_t *slot(size_t pair, size_t arc)
    {
        const size_t i = pair * arcs + arc;
        return i < hint.size() ? &hint[i] : nullptr;
    }
};

inline double pair_distance(const PairData &p, size_t a, const V3 &r, double cs, double sn)
{
    return segment_distance(r + rot_z(cs, sn, p.bi[a]), p.ai, r + rot_z(cs, sn, p.bj[a]), p.aj);
}

// Does the distance drop below thr somewhere on [f0, f1] (values v0, v1 at the ends)? Branch
// and bound on the Lipschitz bound min >= (v0 + v1 - L (f1 - f0)) / 2, resolved to 1e-9 m.
// Bounded: yaw is periodic, so an interval is searched over at most one turn, and past
// k_max_depth halvings (an interval of 2 pi / 2^48, far below the 1e-9 m resolution of any
// robot the model accepts) the answer is the conservative "yes".
constexpr int k_max_depth = 48;

bool dips_below(const PairData &p, size_t a, const V3 &r, double f0, double v0, double f1,
                double v1, double thr, Tally &tally, int depth = 0)
{
    const double L = p.lphi[a];
    if (v0 < thr || v1 < thr) {
        return true;
    }
    if (thr <= 0) {
        return false; // a distance is never negative
    }
    if (f1 - f0 > k_two_pi) {
        f1 = f0 + k_two_pi; // the same pose as f0
        v1 = v0;
    }
    if (0.5 * (v0 + v1 - L * (f1 - f0)) >= thr || L * (f1 - f0) < 1e-9) {
        return false;
    }
    if (depth >= k_max_depth) {
        return true;
    }
    const double fm = 0.5 * (f0 + f1);
    const double vm = pair_distance(p, a, r, std::cos(fm), std::sin(fm));
    tally.evaluations++;
    return dips_below(p, a, r, f0, v0, fm, vm, thr, tally, depth + 1) ||
           dips_below(p, a, r, fm, vm, f1, v1, thr, tally, depth + 1);
}

// 1: every cell centre within rho of r is set by this pair; 0: none is; -1: undecided.
// A centre is set when the distance drops below thr = d + m_cell for some phi of an arc
// (m_cell: 0 for CellRule::centre, the half-diagonal for CellRule::cell). Samples decide
// what they can; with rho = 0 the arcs next to a sample within L gap / 2 of thr are searched.
int classify_general(const PairData &p, const std::vector<ArcData> &arcs, const V3 &r, double rho,
                     double d, double m_cell, Tally &tally)
{
    const double thr = d + m_cell;
    bool mixed = false;
    for (size_t a = 0; a < arcs.size(); a++) {
        const ArcData &ad = arcs[a];
        const double lo = thr - rho, hi = thr + rho + p.lphi[a] * ad.arc.max_gap / 2;
        const auto &S = ad.arc.samples;
        const size_t n = S.size();
        size_t *hint = tally.slot(p.index, a);
        const size_t start = ad.arc.full_turn && hint ? *hint % n : 0;
        size_t m = 0; // samples done, from `start` on (cyclic on a full turn)
        while (m < n) {
            const size_t k = (start + m) % n;
            const double v = pair_distance(p, a, r, ad.c[k], ad.s[k]);
            tally.evaluations++;
            if (v < lo) {
                if (hint) {
                    *hint = k;
                }
                return 1;
            }
            double target = mixed ? lo : hi;
            if (v < hi) {
                if (rho > 0) {
                    mixed = true;
                    if (lo <= 0) {
                        return -1;
                    }
                    target = lo;
                } else if (p.lphi[a] > 0 && n > 1) {
                    // between the samples on either side
                    for (int side = -1; side <= 1; side += 2) {
                        if (!ad.arc.full_turn &&
                            ((side < 0 && k == 0) || (side > 0 && k + 1 == n))) {
                            continue;
                        }
                        const size_t k2 = side < 0 ? (k + n - 1) % n : (k + 1) % n;
                        double f2 = S[k2];
                        if (side < 0 && k2 > k) {
                            f2 -= k_two_pi;
                        } else if (side > 0 && k2 < k) {
                            f2 += k_two_pi;
                        }
                        const double v2 = pair_distance(p, a, r, ad.c[k2], ad.s[k2]);
                        tally.evaluations++;
                        const bool dip = side < 0
                                             ? dips_below(p, a, r, f2, v2, S[k], v, thr, tally)
                                             : dips_below(p, a, r, S[k], v, f2, v2, thr, tally);
                        if (dip) {
                            if (hint) {
                                *hint = k;
                            }
                            return 1;
                        }
                    }
                }
            }
            if (p.lphi[a] <= 0) {
                break; // the distance does not depend on phi
            }
            // samples within `allow` of this one cannot reach the target (Lipschitz in phi)
            const double allow = (v - target) / p.lphi[a];
            if (ad.arc.full_turn) {
                const double steps = std::floor(allow / ad.arc.max_gap * (1 - 1e-12));
                m += 1 +
                     (steps > 0 ? static_cast<size_t>(std::min(steps, static_cast<double>(n))) : 0);
            } else {
                size_t m2 = m + 1;
                while (m2 < n && S[m2] - S[m] <= allow) {
                    m2++;
                }
                m = m2;
            }
        }
    }
    return mixed ? -1 : 0;
}

int classify_shared(const PairData &p, const std::vector<ArcData> &arcs, const V3 &r, double rho,
                    double theta_c, double zone, double m_cell, Tally &tally)
{
    bool mixed = false;
    for (size_t a = 0; a < arcs.size(); a++) {
        const ArcData &ad = arcs[a];
        const double m = m_cell + p.bxy_max[a] * ad.arc.max_gap / 2;
        const size_t n = ad.arc.samples.size();
        for (size_t k = 0; k < n; k++) {
            const SharedPose sp = shared_pose(p, a, r, ad.c[k], ad.s[k]);
            tally.evaluations++;
            if (rho <= 0) {
                if (shared_rule(sp.c, sp.ei, sp.ej, theta_c, zone, m)) {
                    return 1;
                }
                continue;
            }
            // some cell centre within rho may pass: the rule with the ends displaced by rho + m
            if (shared_rule(sp.c, sp.ei, sp.ej, theta_c, zone, m + rho)) {
                mixed = true;
                break;
            }
        }
        if (mixed) {
            break;
        }
    }
    return mixed ? -1 : 0;
}

// The exact swept-region test of one general pair on one arc.
struct GeoTest {
    const PairData &p;
    size_t a;
    const ArcData &ad;

    bool crossing(const V3 &r, double cs, double sn) const
    {
        const V3 pi = r + rot_z(cs, sn, p.bi[a]);
        const V3 pj = r + rot_z(cs, sn, p.bj[a]);
        const V3 di = pi - p.ai, dj = pj - p.aj;
        const V3 n = di.cross(dj);
        const double nn = n.squaredNorm();
        if (nn <= 1e-20 * di.squaredNorm() * dj.squaredNorm()) {
            // parallel cables: they meet only when collinear and overlapping
            return segment_distance(pi, p.ai, pj, p.aj) <= 1e-9;
        }
        const double t = p.A.cross(dj).dot(n) / nn;
        const double s = p.A.cross(di).dot(n) / nn;
        return t >= 0 && t <= 1 && s >= 0 && s <= 1;
    }

    bool in_arc(double phi) const
    {
        if (ad.arc.full_turn) {
            return true;
        }
        double x = std::fmod(phi - ad.arc.lo, k_two_pi);
        if (x < 0) {
            x += k_two_pi;
        }
        return x <= ad.arc.hi - ad.arc.lo + 1e-12 || x >= k_two_pi - 1e-12;
    }

    bool contains(const V3 &r, double *phi_out) const
    {
        const V3 &db = p.db[a], &w = p.w[a];
        const V3 q = r - p.ai;
        const V3 u1 = p.A.cross(q);
        const double k0 = u1.z() * db.z() + p.A.z() * w.z();
        const double kc = u1.x() * db.x() + u1.y() * db.y() + p.A.x() * w.x() + p.A.y() * w.y();
        const double ks = u1.y() * db.x() - u1.x() * db.y() + p.A.y() * w.x() - p.A.x() * w.y();
        const double scale =
            p.A.norm() * db.norm() * (q.norm() + p.bi[a].norm() + p.A.norm()) + 1e-300;
        const double rho = std::hypot(kc, ks);
        if (rho <= 1e-12 * scale) {
            if (std::fabs(k0) > 1e-12 * scale) {
                return false; // never coplanar
            }
            // coplanar at every phi (a_ij and b_ij both along z): check the arc's samples,
            // one when both platform anchors lie on the axis of the turn
            const size_t n = p.lphi[a] > 0 ? ad.c.size() : std::min<size_t>(1, ad.c.size());
            for (size_t k = 0; k < n; k++) {
                if (crossing(r, ad.c[k], ad.s[k])) {
                    if (phi_out) {
                        *phi_out = ad.arc.samples[k];
                    }
                    return true;
                }
            }
            return false;
        }
        double x = -k0 / rho;
        if (x > 1 + 1e-12 || x < -1 - 1e-12) {
            return false;
        }
        x = std::min(1.0, std::max(-1.0, x));
        const double sa = std::sqrt(std::max(0.0, 1 - x * x));
        const double cp = kc / rho, sp = ks / rho;
        for (int sign = -1; sign <= 1; sign += 2) {
            // phi = psi + sign * acos(x)
            const double cs = cp * x - sign * sp * sa;
            const double sn = sp * x + sign * cp * sa;
            if (!ad.arc.full_turn || phi_out) {
                const double phi = std::atan2(sn, cs);
                if (!in_arc(phi)) {
                    continue;
                }
                if (crossing(r, cs, sn)) {
                    if (phi_out) {
                        *phi_out = phi;
                    }
                    return true;
                }
            } else if (crossing(r, cs, sn)) {
                return true;
            }
            if (sa == 0) {
                break; // tangent: one root
            }
        }
        return false;
    }
};

// Grid as grid_workspace builds it
struct Grid {
    GridSpec spec;
    Eigen::Vector3i n = Eigen::Vector3i::Zero();
    size_t cells = 0;
    V3 centre(int i, int j, int k) const
    {
        return spec.box.min + spec.cell * V3(i + 0.5, j + 0.5, k + 0.5);
    }
    size_t index(int i, int j, int k) const
    {
        return static_cast<size_t>(i) +
               static_cast<size_t>(n.x()) *
                   (static_cast<size_t>(j) + static_cast<size_t>(n.y()) * static_cast<size_t>(k));
    }
};

Grid make_grid(const Robot &robot, const GridSpec &g)
{
    if (!(g.cell > 0) || !std::isfinite(g.cell)) {
        throw InputError("grid cell: expected a number > 0");
    }
    Grid out;
    out.spec = g;
    if (out.spec.box.min.isZero() && out.spec.box.max.isZero()) {
        out.spec.box = robot.frame;
    }
    if (!out.spec.box.min.allFinite() || !out.spec.box.max.allFinite()) {
        throw InputError("grid box: expected finite coordinates");
    }
    double cells = 1;
    for (int a = 0; a < 3; a++) {
        const double len = out.spec.box.max[a] - out.spec.box.min[a];
        const double c = std::floor(len / g.cell + 1e-9);
        if (!(c >= 1)) {
            std::ostringstream s;
            s << "grid: the box is not at least one cell (" << g.cell << " m) wide along each axis";
            throw InputError(s.str());
        }
        cells *= c;
        out.n[a] = c > 2e9 ? 0 : static_cast<int>(c);
    }
    if (cells > 2e9) {
        std::ostringstream s;
        s << "grid: " << cells << " cells, expected at most 2e9 (choose a larger cell)";
        throw InputError(s.str());
    }
    out.cells = static_cast<size_t>(cells);
    return out;
}

// Chunks of at most 16^3 cells, the units of parallel work
struct Chunk {
    Eigen::Vector3i lo, hi;
};
std::vector<Chunk> chunks(const Grid &g)
{
    constexpr int k_side = 16;
    std::vector<Chunk> out;
    for (int k = 0; k < g.n.z(); k += k_side) {
        for (int j = 0; j < g.n.y(); j += k_side) {
            for (int i = 0; i < g.n.x(); i += k_side) {
                Chunk c;
                c.lo = {i, j, k};
                c.hi = {std::min(i + k_side, g.n.x()), std::min(j + k_side, g.n.y()),
                        std::min(k + k_side, g.n.z())};
                out.push_back(c);
            }
        }
    }
    return out;
}

// Octree over a block of cells for the given pairs (indices into `pairs`).
struct Octree {
    const Grid &g;
    const std::vector<PairData> &pairs;
    const std::vector<ArcData> &arcs;
    double d, m_cell, theta_c, zone;
    std::vector<unsigned char> &grid; // the map (this block's cells only are written)
    std::vector<long> &pair_cells;    // per pair
    Tally &tally;

    void mark(const Eigen::Vector3i &lo, const Eigen::Vector3i &hi, size_t pair)
    {
        for (int k = lo.z(); k < hi.z(); k++) {
            for (int j = lo.y(); j < hi.y(); j++) {
                for (int i = lo.x(); i < hi.x(); i++) {
                    grid[g.index(i, j, k)] = 1;
                }
            }
        }
        pair_cells[pair] +=
            static_cast<long>(hi.x() - lo.x()) * (hi.y() - lo.y()) * (hi.z() - lo.z());
    }

    void run(const Eigen::Vector3i &lo, const Eigen::Vector3i &hi,
             const std::vector<size_t> &active)
    {
        if (active.empty()) {
            return;
        }
        const Eigen::Vector3i ext = hi - lo;
        const V3 c = g.spec.box.min + g.spec.cell * 0.5 * (lo + hi).cast<double>();
        const double rho =
            0.5 * g.spec.cell * (ext - Eigen::Vector3i::Ones()).cast<double>().norm();
        std::vector<size_t> undecided;
        for (size_t pi : active) {
            const PairData &p = pairs[pi];
            const int cls = p.share == AnchorShare::none
                                ? classify_general(p, arcs, c, rho, d, m_cell, tally)
                                : classify_shared(p, arcs, c, rho, theta_c, zone, m_cell, tally);
            if (cls == 1) {
                mark(lo, hi, pi);
            } else if (cls == -1) {
                undecided.push_back(pi);
            }
        }
        if (undecided.empty() || rho <= 0) {
            return;
        }
        Eigen::Vector3i mid;
        for (int a = 0; a < 3; a++) {
            mid[a] = ext[a] > 1 ? lo[a] + ext[a] / 2 : hi[a];
        }
        for (int oz = 0; oz < 2; oz++) {
            for (int oy = 0; oy < 2; oy++) {
                for (int ox = 0; ox < 2; ox++) {
                    const int o[3] = {ox, oy, oz};
                    Eigen::Vector3i l2, h2;
                    bool empty = false;
                    for (int a = 0; a < 3; a++) {
                        l2[a] = o[a] ? mid[a] : lo[a];
                        h2[a] = o[a] ? hi[a] : mid[a];
                        empty = empty || l2[a] >= h2[a];
                    }
                    if (!empty) {
                        run(l2, h2, undecided);
                    }
                }
            }
        }
    }
};

InterferenceMap finish_map(const char *method, const Grid &g, const std::vector<PairData> &pairs,
                           std::vector<unsigned char> &&grid, const std::vector<long> &pair_cells,
                           long evaluations, int threads, const Stopwatch &sw)
{
    InterferenceMap m;
    m.method = method;
    m.grid = std::move(grid);
    m.dims = g.n;
    m.grid_spec = g.spec;
    for (unsigned char c : m.grid) {
        m.cells_set += c ? 1 : 0;
    }
    m.volume_m3 = static_cast<double>(m.cells_set) * g.spec.cell * g.spec.cell * g.spec.cell;
    for (const auto &p : pairs) {
        m.pairs.emplace_back(p.i, p.j);
    }
    m.pair_cells = pair_cells;
    m.evaluations = evaluations;
    m.threads = threads;
    m.seconds = sw.wall();
    m.cpu_seconds = sw.cpu();
    return m;
}

// Sutherland-Hodgman: keep f(x) >= 0 (f affine)
std::vector<V3> clip_poly(const std::vector<V3> &poly, const std::function<double(const V3 &)> &f)
{
    std::vector<V3> out;
    const size_t n = poly.size();
    for (size_t k = 0; k < n; k++) {
        const V3 &a = poly[k], &b = poly[(k + 1) % n];
        const double fa = f(a), fb = f(b);
        if (fa >= 0) {
            out.push_back(a);
        }
        if ((fa >= 0) != (fb >= 0)) {
            const double t = fa / (fa - fb);
            out.push_back(a + t * (b - a));
        }
    }
    return out;
}

// The section of a convex polygon (or segment) with x[axis] = value: 0 or 2 points
std::vector<V3> slice(const std::vector<V3> &poly, int axis, double value)
{
    std::vector<V3> pts;
    const size_t n = poly.size();
    if (n < 2) {
        return pts;
    }
    const size_t edges = n == 2 ? 1 : n;
    for (size_t k = 0; k < edges; k++) {
        const V3 &a = poly[k], &b = poly[(k + 1) % n];
        const double fa = a[axis] - value, fb = b[axis] - value;
        if (fa == 0) {
            pts.push_back(a);
        }
        if ((fa < 0 && fb > 0) || (fa > 0 && fb < 0)) {
            pts.push_back(a + fa / (fa - fb) * (b - a));
        }
        if (n == 2 && fb == 0) {
            pts.push_back(b);
        }
    }
    if (pts.size() < 2) {
        return {};
    }
    // the two points farthest apart
    size_t bi = 0, bj = 1;
    double best = -1;
    for (size_t x = 0; x < pts.size(); x++) {
        for (size_t y = x + 1; y < pts.size(); y++) {
            const double dd = (pts[x] - pts[y]).squaredNorm();
            if (dd > best) {
                best = dd;
                bi = x;
                bj = y;
            }
        }
    }
    return {pts[bi], pts[bj]};
}

// Exact squared Euclidean distance transform of one line (Felzenszwalb-Huttenlocher); "no
// source" is a large finite value so that the parabola intersections stay finite.
constexpr double k_far = 1e20;
void edt_line(const std::vector<double> &f, std::vector<double> &dst, std::vector<int> &v,
              std::vector<double> &z, int n)
{
    auto sq = [](double x) { return x * x; };
    auto cut = [&](int q, int p) {
        return ((f[static_cast<size_t>(q)] + sq(q)) - (f[static_cast<size_t>(p)] + sq(p))) /
               (2.0 * (q - p));
    };
    int k = 0;
    v[0] = 0;
    z[0] = -k_inf;
    z[1] = k_inf;
    for (int q = 1; q < n; q++) {
        double s = cut(q, v[static_cast<size_t>(k)]);
        while (s <= z[static_cast<size_t>(k)]) {
            k--;
            s = cut(q, v[static_cast<size_t>(k)]);
        }
        k++;
        v[static_cast<size_t>(k)] = q;
        z[static_cast<size_t>(k)] = s;
        z[static_cast<size_t>(k) + 1] = k_inf;
    }
    k = 0;
    for (int q = 0; q < n; q++) {
        while (z[static_cast<size_t>(k) + 1] < q) {
            k++;
        }
        const int vk = v[static_cast<size_t>(k)];
        dst[static_cast<size_t>(q)] = sq(q - vk) + f[static_cast<size_t>(vk)];
    }
}

} // namespace

void check_spec(const Robot &robot, const InterferenceSpec &spec)
{
    if (robot.cables.size() < 2) {
        throw InputError("interference: expected a robot with at least 2 cables");
    }
    if (!(spec.anchor_zone_m > 0 && spec.anchor_zone_m <= 10)) {
        throw InputError("anchor zone (--anchor-zone): expected a length in (0, 10] m, found " +
                         short_value(spec.anchor_zone_m));
    }
    if (!(robot.cable_diameter_m >= 0 && robot.cable_diameter_m < spec.anchor_zone_m)) {
        throw InputError("cable diameter (cable_diameter_m or --diameter) " +
                         short_value(robot.cable_diameter_m) +
                         " m: expected a length in [0, anchor zone " +
                         short_value(spec.anchor_zone_m) + " m)");
    }
    if (spec.threads < 1 || spec.threads > 1024) {
        throw InputError("threads (--threads): expected 1 to 1024, found " +
                         std::to_string(spec.threads));
    }
    if (spec.orientations.items.empty()) {
        throw InputError("interference: the orientation set is empty");
    }
    (void)yaw_arcs(spec.orientations);
    const Grid g = make_grid(robot, spec.grid);
    if (g.cells > 200000000u) {
        throw InputError("grid: " + std::to_string(g.cells) +
                         " cells, expected at most 2e8 (choose a larger cell)");
    }
}

// ---------------------------------------------------------------------------------------

std::vector<YawArc> yaw_arcs(const OrientationSet &set)
{
    if (set.items.empty()) {
        throw InputError("orientation set '" + set.spec + "' is empty");
    }
    std::map<std::pair<double, double>, std::vector<double>> groups;
    std::vector<std::pair<double, double>> order;
    for (const auto &o : set.items) {
        const auto key = std::make_pair(o.roll, o.pitch);
        if (groups.find(key) == groups.end()) {
            order.push_back(key);
        }
        groups[key].push_back(o.yaw);
    }
    std::vector<YawArc> out;
    for (const auto &key : order) {
        std::vector<double> y = groups[key];
        std::sort(y.begin(), y.end());
        y.erase(std::unique(y.begin(), y.end()), y.end());
        YawArc a;
        Orientation o;
        o.roll = key.first;
        o.pitch = key.second;
        a.tilt = o.R();
        a.samples = y;
        a.lo = y.front();
        a.hi = y.back();
        const size_t n = y.size();
        if (n >= 2) {
            const double step = k_two_pi / static_cast<double>(n);
            bool uniform = true;
            for (size_t k = 0; k + 1 < n; k++) {
                uniform = uniform && std::fabs((y[k + 1] - y[k]) - step) <= 1e-9;
            }
            uniform = uniform && std::fabs((y.front() + k_two_pi - y.back()) - step) <= 1e-9;
            if (uniform) {
                a.full_turn = true;
                a.hi = a.lo + k_two_pi;
                a.max_gap = step;
            } else {
                for (size_t k = 0; k + 1 < n; k++) {
                    a.max_gap = std::max(a.max_gap, y[k + 1] - y[k]);
                }
            }
        }
        out.push_back(std::move(a));
    }
    return out;
}

AnchorShare shared_anchor(const Robot &robot, int i, int j)
{
    check_pair(robot, i, j);
    const Cable &ci = robot.cables[static_cast<size_t>(i)],
                &cj = robot.cables[static_cast<size_t>(j)];
    const bool base = same_point(ci.base, cj.base), plat = same_point(ci.platform, cj.platform);
    if (base && plat) {
        std::ostringstream s;
        s << "cables[" << i << "] and cables[" << j
          << "]: expected different anchors, found the same base and platform anchors";
        throw InputError(s.str());
    }
    return base ? AnchorShare::base : plat ? AnchorShare::platform : AnchorShare::none;
}

PairRegion pair_region(const Robot &robot, int i, int j, const Eigen::Matrix3d &R)
{
    const AnchorShare share = shared_anchor(robot, i, j);
    const Cable &ci = robot.cables[static_cast<size_t>(i)],
                &cj = robot.cables[static_cast<size_t>(j)];
    PairRegion pr;
    pr.i = i;
    pr.j = j;
    const V3 Rbi = R * ci.platform, Rbj = R * cj.platform;
    if (share == AnchorShare::base) {
        const V3 bij = (Rbj - Rbi).normalized();
        pr.kind = RegionKind::rays;
        pr.plus = {ci.base - Rbi, bij, V3::Zero()};
        pr.minus = {ci.base - Rbj, -bij, V3::Zero()};
        return pr;
    }
    const V3 aij = (cj.base - ci.base).normalized();
    if (share == AnchorShare::platform) {
        pr.kind = RegionKind::rays;
        pr.plus = {cj.base - Rbi, aij, V3::Zero()};
        pr.minus = {ci.base - Rbi, -aij, V3::Zero()};
        return pr;
    }
    const V3 bij = (Rbj - Rbi).normalized();
    pr.plus = {cj.base - Rbi, aij, bij};
    pr.minus = {ci.base - Rbj, -aij, -bij};
    pr.kind = RegionKind::wedges;
    if (aij.cross(bij).norm() < 1e-9) {
        pr.plus.v = V3::Zero();
        pr.minus.v = V3::Zero();
        pr.kind = aij.dot(bij) > 0 ? RegionKind::rays : RegionKind::everywhere;
    }
    return pr;
}

std::vector<V3> clip_wedge(const Wedge &w, const Box &box)
{
    if (w.is_ray()) {
        double t0 = 0, t1 = k_inf;
        for (int a = 0; a < 3; a++) {
            if (std::fabs(w.u[a]) < 1e-15) {
                if (w.apex[a] < box.min[a] || w.apex[a] > box.max[a]) {
                    return {};
                }
                continue;
            }
            double ta = (box.min[a] - w.apex[a]) / w.u[a], tb = (box.max[a] - w.apex[a]) / w.u[a];
            if (ta > tb) {
                std::swap(ta, tb);
            }
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
        }
        if (!(t0 <= t1) || !std::isfinite(t1)) {
            return {};
        }
        return {w.apex + t0 * w.u, w.apex + t1 * w.u};
    }
    const V3 nraw = w.u.cross(w.v);
    if (nraw.norm() < 1e-12) {
        return {};
    }
    const V3 n = nraw.normalized();
    const V3 bc = 0.5 * (box.min + box.max);
    const double half = (box.max - box.min).norm() + 1.0;
    const V3 c0 = bc - (bc - w.apex).dot(n) * n;
    const V3 e1 = w.u, e2 = n.cross(w.u);
    std::vector<V3> poly = {c0 - half * e1 - half * e2, c0 + half * e1 - half * e2,
                            c0 + half * e1 + half * e2, c0 - half * e1 + half * e2};
    for (int a = 0; a < 3 && !poly.empty(); a++) {
        poly = clip_poly(poly, [&](const V3 &x) { return x[a] - box.min[a]; });
        if (!poly.empty()) {
            poly = clip_poly(poly, [&](const V3 &x) { return box.max[a] - x[a]; });
        }
    }
    if (!poly.empty()) {
        poly = clip_poly(poly, [&](const V3 &x) { return (x - w.apex).cross(w.v).dot(n); });
    }
    if (!poly.empty()) {
        poly = clip_poly(poly, [&](const V3 &x) { return w.u.cross(x - w.apex).dot(n); });
    }
    if (poly.size() < 3) {
        return {};
    }
    return poly;
}

Mesh region_mesh(const Robot &robot, const std::vector<Eigen::Matrix3d> &rotations, const Box &box)
{
    Mesh mesh;
    const int m = static_cast<int>(robot.cables.size());
    for (const auto &R : rotations) {
        for (int i = 0; i < m; i++) {
            for (int j = i + 1; j < m; j++) {
                const PairRegion pr = pair_region(robot, i, j, R);
                if (pr.kind != RegionKind::wedges) {
                    continue;
                }
                for (const Wedge *w : {&pr.plus, &pr.minus}) {
                    const auto poly = clip_wedge(*w, box);
                    if (poly.size() < 3) {
                        continue;
                    }
                    const int base = static_cast<int>(mesh.vertices.size());
                    mesh.vertices.insert(mesh.vertices.end(), poly.begin(), poly.end());
                    for (size_t k = 1; k + 1 < poly.size(); k++) {
                        mesh.triangles.emplace_back(base, base + static_cast<int>(k),
                                                    base + static_cast<int>(k) + 1);
                    }
                }
            }
        }
    }
    return mesh;
}

std::vector<SectionPolygon> region_section(const Robot &robot, const OrientationSet &set, int axis,
                                           double value, const Box &box)
{
    if (axis < 0 || axis > 2) {
        throw InputError("section axis: expected 0 (x), 1 (y) or 2 (z), found " +
                         std::to_string(axis));
    }
    const int ax1 = axis == 0 ? 1 : 0, ax2 = axis == 2 ? 1 : 2;
    std::vector<SectionPolygon> out;
    const int m = static_cast<int>(robot.cables.size());
    for (const auto &arc : yaw_arcs(set)) {
        const size_t n = arc.samples.size();
        // sections per sample: [pair][wedge] -> segment
        std::vector<std::vector<std::vector<V3>>> secs(n);
        for (size_t k = 0; k < n; k++) {
            const Eigen::Matrix3d R =
                Eigen::AngleAxisd(arc.samples[k], V3::UnitZ()).toRotationMatrix() * arc.tilt;
            for (int i = 0; i < m; i++) {
                for (int j = i + 1; j < m; j++) {
                    const PairRegion pr = pair_region(robot, i, j, R);
                    for (const Wedge *w : {&pr.plus, &pr.minus}) {
                        secs[k].push_back(pr.kind == RegionKind::wedges
                                              ? slice(clip_wedge(*w, box), axis, value)
                                              : std::vector<V3>{});
                    }
                }
            }
        }
        const size_t steps = arc.full_turn ? n : (n >= 2 ? n - 1 : 0);
        for (size_t k = 0; k < steps; k++) {
            const size_t k2 = (k + 1) % n;
            size_t slot = 0;
            for (int i = 0; i < m; i++) {
                for (int j = i + 1; j < m; j++) {
                    for (int wdg = 0; wdg < 2; wdg++, slot++) {
                        const auto &s1 = secs[k][slot], &s2 = secs[k2][slot];
                        if (s1.size() != 2 || s2.size() != 2) {
                            continue;
                        }
                        V3 q0 = s2[0], q1 = s2[1];
                        if ((q0 - s1[0]).norm() + (q1 - s1[1]).norm() >
                            (q1 - s1[0]).norm() + (q0 - s1[1]).norm()) {
                            std::swap(q0, q1);
                        }
                        SectionPolygon sp;
                        sp.i = i;
                        sp.j = j;
                        sp.yaw_lo = arc.samples[k];
                        sp.yaw_hi = k2 == 0 ? arc.samples[0] + k_two_pi : arc.samples[k2];
                        for (const V3 *p : std::array<const V3 *, 4>{&s1[0], &s1[1], &q1, &q0}) {
                            sp.points.emplace_back((*p)[ax1], (*p)[ax2]);
                        }
                        out.push_back(std::move(sp));
                    }
                }
            }
        }
    }
    return out;
}

Eigen::Vector3d cable_leave_point(const Cable &c, const Eigen::Vector3d &p)
{
    if (!c.pulley) {
        return c.base;
    }
    PlantCable pc;
    pc.base = c.base;
    pc.pulley = true;
    pc.pulley_axis = c.pulley_axis;
    pc.pulley_radius_m = c.pulley_radius_m;
    CablePath path;
    // a platform anchor inside the pulley has no path: the segment then ends at a_i
    return plant_cable_path(pc, p, &path) ? path.leave : c.base;
}

bool cables_cross(const Robot &robot, int i, int j, const Eigen::Vector3d &r,
                  const Eigen::Matrix3d &R, double tol_m)
{
    check_pair(robot, i, j);
    const Cable &ci = robot.cables[static_cast<size_t>(i)],
                &cj = robot.cables[static_cast<size_t>(j)];
    const V3 pi = r + R * ci.platform, pj = r + R * cj.platform;
    return segment_distance(pi, cable_leave_point(ci, pi), pj, cable_leave_point(cj, pj)) <= tol_m;
}

bool pair_region_contains(const Robot &robot, int i, int j, const Eigen::Vector3d &r,
                          const YawArc &arc, double anchor_zone_m, double *phi_out)
{
    check_pair(robot, i, j);
    if (!(anchor_zone_m > 0)) {
        throw InputError("anchor zone: expected a length > 0 m");
    }
    ArcData ad;
    ad.arc = arc;
    for (double phi : arc.samples) {
        ad.c.push_back(std::cos(phi));
        ad.s.push_back(std::sin(phi));
    }
    const std::vector<ArcData> arcs = {ad};
    const std::vector<PairData> all = pair_data(robot, arcs);
    const int lo = std::min(i, j), hi = std::max(i, j);
    for (const auto &p : all) {
        if (p.i != lo || p.j != hi) {
            continue;
        }
        if (p.share != AnchorShare::none) {
            const double theta_c = asin1(robot.cable_diameter_m / anchor_zone_m);
            for (size_t k = 0; k < ad.c.size(); k++) {
                const SharedPose sp = shared_pose(p, 0, r, ad.c[k], ad.s[k]);
                if (shared_rule(sp.c, sp.ei, sp.ej, theta_c, anchor_zone_m,
                                p.bxy_max[0] * arc.max_gap / 2)) {
                    if (phi_out) {
                        *phi_out = arc.samples[k];
                    }
                    return true;
                }
            }
            return false;
        }
        return GeoTest{p, 0, ad}.contains(r, phi_out);
    }
    return false;
}

double segment_distance(const Eigen::Vector3d &p0, const Eigen::Vector3d &p1,
                        const Eigen::Vector3d &q0, const Eigen::Vector3d &q1)
{
    const V3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
    const double a = d1.squaredNorm(), e = d2.squaredNorm();
    auto point_seg = [](const V3 &x, const V3 &s0, const V3 &dir, double len2) {
        double t = len2 > 0 ? (x - s0).dot(dir) / len2 : 0.0;
        t = std::min(1.0, std::max(0.0, t));
        return (s0 + t * dir - x).squaredNorm();
    };
    // the minimum over the parameter square is at the interior stationary point or on an edge
    double best = std::min(std::min(point_seg(p0, q0, d2, e), point_seg(p1, q0, d2, e)),
                           std::min(point_seg(q0, p0, d1, a), point_seg(q1, p0, d1, a)));
    const double b = d1.dot(d2), c = d1.dot(r), f = d2.dot(r);
    const double denom = a * e - b * b;
    if (denom > 1e-14 * a * e && a > 0 && e > 0) {
        const double s = (b * f - c * e) / denom, t = (a * f - b * c) / denom;
        if (s > 0 && s < 1 && t > 0 && t < 1) {
            best = std::min(best, (r + s * d1 - t * d2).squaredNorm());
        }
    }
    return std::sqrt(best);
}

bool pair_interferes(const Robot &robot, int i, int j, const Eigen::Vector3d &r,
                     const Eigen::Matrix3d &R, double anchor_zone_m, double margin_m)
{
    const AnchorShare share = shared_anchor(robot, i, j);
    if (!(anchor_zone_m > 0)) {
        throw InputError("anchor zone: expected a length > 0 m");
    }
    const Cable &ci = robot.cables[static_cast<size_t>(i)],
                &cj = robot.cables[static_cast<size_t>(j)];
    const double d = robot.cable_diameter_m;
    const V3 pi = r + R * ci.platform, pj = r + R * cj.platform;
    if (share == AnchorShare::none) {
        return segment_distance(pi, cable_leave_point(ci, pi), pj, cable_leave_point(cj, pj)) <
               d + margin_m;
    }
    const double theta_c = asin1(d / anchor_zone_m);
    if (share == AnchorShare::base) {
        return shared_rule(ci.base, pi, pj, theta_c, anchor_zone_m, margin_m);
    }
    return shared_rule(pi, ci.base, cj.base, theta_c, anchor_zone_m, margin_m);
}

// sum the per-thread cell counts of each pair into pair_cells; returns the evaluations
static long merge_counts(const std::vector<std::vector<long>> &counts,
                         const std::vector<Tally> &tallies, std::vector<long> &pair_cells)
{
    pair_cells.assign(counts.empty() ? 0 : counts[0].size(), 0);
    long evals = 0;
    for (size_t t = 0; t < counts.size(); t++) {
        for (size_t p = 0; p < pair_cells.size(); p++) {
            pair_cells[p] += counts[t][p];
        }
        evals += tallies[t].evaluations;
    }
    return evals;
}

InterferenceMap geometric_interference_map(const Robot &robot, const InterferenceSpec &spec)
{
    const Stopwatch sw;
    check_spec(robot, spec);
    const Grid g = make_grid(robot, spec.grid);
    const std::vector<ArcData> arcs = arc_data(spec.orientations);
    const std::vector<PairData> pairs = pair_data(robot, arcs);
    const std::vector<Chunk> work = chunks(g);
    const int threads = std::max(1, std::min<int>(spec.threads, static_cast<int>(work.size())));
    std::vector<unsigned char> grid(g.cells, 0);
    std::vector<std::vector<long>> counts(static_cast<size_t>(threads),
                                          std::vector<long>(pairs.size(), 0));
    std::vector<Tally> tallies(static_cast<size_t>(threads));
    std::vector<size_t> general, shared;
    for (size_t p = 0; p < pairs.size(); p++) {
        (pairs[p].share == AnchorShare::none ? general : shared).push_back(p);
    }
    const double theta_c = asin1(robot.cable_diameter_m / spec.anchor_zone_m);
    parallel_for(
        threads, spec.progress, "interference (geometric)", static_cast<long>(work.size()),
        [&](int t, long u) {
            const Chunk &ch = work[static_cast<size_t>(u)];
            auto &cnt = counts[static_cast<size_t>(t)];
            Tally &tally = tallies[static_cast<size_t>(t)];
            for (int k = ch.lo.z(); k < ch.hi.z(); k++) {
                for (int j = ch.lo.y(); j < ch.hi.y(); j++) {
                    for (int i = ch.lo.x(); i < ch.hi.x(); i++) {
                        const V3 r = g.centre(i, j, k);
                        bool any = false;
                        for (size_t p : general) {
                            for (size_t a = 0; a < arcs.size(); a++) {
                                tally.evaluations++;
                                if (GeoTest{pairs[p], a, arcs[a]}.contains(r, nullptr)) {
                                    cnt[p]++;
                                    any = true;
                                    break;
                                }
                            }
                        }
                        if (any) {
                            grid[g.index(i, j, k)] = 1;
                        }
                    }
                }
            }
            Octree oct{g,    pairs, arcs, robot.cable_diameter_m, 0.0, theta_c, spec.anchor_zone_m,
                       grid, cnt,   tally};
            oct.run(ch.lo, ch.hi, shared);
        });
    std::vector<long> pair_cells;
    const long evals = merge_counts(counts, tallies, pair_cells);
    return finish_map("geometric", g, pairs, std::move(grid), pair_cells, evals, threads, sw);
}

InterferenceMap numeric_interference_map(const Robot &robot, const InterferenceSpec &spec,
                                         CellRule rule)
{
    const Stopwatch sw;
    check_spec(robot, spec);
    const Grid g = make_grid(robot, spec.grid);
    const std::vector<ArcData> arcs = arc_data(spec.orientations);
    const std::vector<PairData> pairs = pair_data(robot, arcs);
    const std::vector<Chunk> work = chunks(g);
    const int threads = std::max(1, std::min<int>(spec.threads, static_cast<int>(work.size())));
    std::vector<unsigned char> grid(g.cells, 0);
    std::vector<std::vector<long>> counts(static_cast<size_t>(threads),
                                          std::vector<long>(pairs.size(), 0));
    std::vector<Tally> tallies(static_cast<size_t>(threads));
    for (auto &t : tallies) {
        t.arcs = arcs.size();
        t.hint.assign(pairs.size() * arcs.size(), 0);
    }
    std::vector<size_t> all(pairs.size());
    for (size_t p = 0; p < pairs.size(); p++) {
        all[p] = p;
    }
    const double m_cell = rule == CellRule::cell ? 0.5 * std::sqrt(3.0) * g.spec.cell : 0.0;
    const double theta_c = asin1(robot.cable_diameter_m / spec.anchor_zone_m);
    parallel_for(threads, spec.progress, "interference (numeric)", static_cast<long>(work.size()),
                 [&](int t, long u) {
                     const Chunk &ch = work[static_cast<size_t>(u)];
                     Octree oct{g,
                                pairs,
                                arcs,
                                robot.cable_diameter_m,
                                m_cell,
                                theta_c,
                                spec.anchor_zone_m,
                                grid,
                                counts[static_cast<size_t>(t)],
                                tallies[static_cast<size_t>(t)]};
                     oct.run(ch.lo, ch.hi, all);
                 });
    std::vector<long> pair_cells;
    const long evals = merge_counts(counts, tallies, pair_cells);
    return finish_map(rule == CellRule::cell ? "numeric-cell" : "numeric-centre", g, pairs,
                      std::move(grid), pair_cells, evals, threads, sw);
}

MapComparison compare_maps(const InterferenceMap &reference, const InterferenceMap &other)
{
    if (reference.dims != other.dims || reference.grid.size() != other.grid.size()) {
        std::ostringstream s;
        s << "compare maps: expected grids of the same size, found " << reference.dims.transpose()
          << " and " << other.dims.transpose();
        throw InputError(s.str());
    }
    const Eigen::Vector3i n = reference.dims;
    auto at = [&](int i, int j, int k) {
        return reference.grid[static_cast<size_t>(i) +
                              static_cast<size_t>(n.x()) *
                                  (static_cast<size_t>(j) +
                                   static_cast<size_t>(n.y()) * static_cast<size_t>(k))] != 0;
    };
    MapComparison c;
    for (int k = 0; k < n.z(); k++) {
        for (int j = 0; j < n.y(); j++) {
            for (int i = 0; i < n.x(); i++) {
                const size_t idx = static_cast<size_t>(i) +
                                   static_cast<size_t>(n.x()) *
                                       (static_cast<size_t>(j) +
                                        static_cast<size_t>(n.y()) * static_cast<size_t>(k));
                const bool a = reference.grid[idx] != 0, b = other.grid[idx] != 0;
                if (a == b) {
                    (a ? c.both : c.neither)++;
                    continue;
                }
                bool border = false;
                for (int dz = -1; dz <= 1 && !border; dz++) {
                    for (int dy = -1; dy <= 1 && !border; dy++) {
                        for (int dx = -1; dx <= 1 && !border; dx++) {
                            const int x = i + dx, y = j + dy, z = k + dz;
                            if (x < 0 || y < 0 || z < 0 || x >= n.x() || y >= n.y() || z >= n.z()) {
                                continue;
                            }
                            border = at(x, y, z) != a;
                        }
                    }
                }
                if (a) {
                    c.only_reference++;
                    c.only_reference_border += border ? 1 : 0;
                } else {
                    c.only_other++;
                    c.only_other_border += border ? 1 : 0;
                }
            }
        }
    }
    return c;
}

Mesh cell_boundary_mesh(const std::vector<unsigned char> &grid, const Eigen::Vector3i &dims,
                        const Eigen::Vector3d &origin, double cell)
{
    Mesh mesh;
    const long nx = dims.x(), ny = dims.y(), nz = dims.z();
    if (static_cast<long>(grid.size()) != nx * ny * nz) {
        throw InputError("boundary mesh: grid size does not match its dimensions");
    }
    auto set = [&](long i, long j, long k) {
        return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz &&
               grid[static_cast<size_t>(i + nx * (j + ny * k))] != 0;
    };
    std::unordered_map<long, int> index;
    auto vertex = [&](const Eigen::Vector3i &c) {
        const long key = c.x() + (nx + 1) * (c.y() + (ny + 1) * static_cast<long>(c.z()));
        auto it = index.find(key);
        if (it != index.end()) {
            return it->second;
        }
        const int id = static_cast<int>(mesh.vertices.size());
        mesh.vertices.push_back(origin + cell * c.cast<double>());
        index.emplace(key, id);
        return id;
    };
    for (long k = 0; k < nz; k++) {
        for (long j = 0; j < ny; j++) {
            for (long i = 0; i < nx; i++) {
                if (!set(i, j, k)) {
                    continue;
                }
                const Eigen::Vector3i c(static_cast<int>(i), static_cast<int>(j),
                                        static_cast<int>(k));
                for (int a = 0; a < 3; a++) {
                    for (int s = -1; s <= 1; s += 2) {
                        Eigen::Vector3i nb = c;
                        nb[a] += s;
                        if (set(nb.x(), nb.y(), nb.z())) {
                            continue;
                        }
                        const int b = (a + 1) % 3, cc = (a + 2) % 3;
                        Eigen::Vector3i base = c;
                        if (s > 0) {
                            base[a] += 1;
                        }
                        Eigen::Vector3i v10 = base, v11 = base, v01 = base;
                        v10[b] += 1;
                        v11[b] += 1;
                        v11[cc] += 1;
                        v01[cc] += 1;
                        const int i00 = vertex(base), i10 = vertex(v10), i11 = vertex(v11),
                                  i01 = vertex(v01);
                        if (s > 0) {
                            mesh.triangles.emplace_back(i00, i10, i11);
                            mesh.triangles.emplace_back(i00, i11, i01);
                        } else {
                            mesh.triangles.emplace_back(i00, i11, i10);
                            mesh.triangles.emplace_back(i00, i01, i11);
                        }
                    }
                }
            }
        }
    }
    return mesh;
}

InterferenceFree interference_free(const WorkspaceResult &ws, const InterferenceMap &map)
{
    const bool same_box =
        (ws.grid_spec.box.min - map.grid_spec.box.min).cwiseAbs().maxCoeff() <= 1e-12 &&
        (ws.grid_spec.box.max - map.grid_spec.box.max).cwiseAbs().maxCoeff() <= 1e-12;
    if (ws.method_used != "grid" || ws.grid_dims != map.dims || ws.grid.size() != map.grid.size() ||
        std::fabs(ws.grid_spec.cell - map.grid_spec.cell) > 1e-12 || !same_box) {
        std::ostringstream s;
        s << "interference-free workspace: expected a grid workspace of the map's grid ("
          << map.dims.transpose() << " cells of " << map.grid_spec.cell << " m), found "
          << ws.method_used << " " << ws.grid_dims.transpose() << " cells of " << ws.grid_spec.cell
          << " m";
        throw InputError(s.str());
    }
    InterferenceFree f;
    const double cell = map.grid_spec.cell, v = cell * cell * cell;
    f.free_grid.assign(map.grid.size(), 0);
    for (size_t c = 0; c < map.grid.size(); c++) {
        const bool w = ws.grid[c] != 0, x = map.grid[c] != 0;
        f.workspace_cells += w;
        f.interference_cells += x;
        f.overlap_cells += w && x;
        f.free_grid[c] = w && !x;
        f.free_cells += f.free_grid[c];
    }
    f.workspace_m3 = static_cast<double>(f.workspace_cells) * v;
    f.interference_m3 = static_cast<double>(f.interference_cells) * v;
    f.free_m3 = static_cast<double>(f.free_cells) * v;
    f.free_mesh = cell_boundary_mesh(f.free_grid, map.dims, map.grid_spec.box.min, cell);
    f.interference_mesh = cell_boundary_mesh(map.grid, map.dims, map.grid_spec.box.min, cell);
    if (f.workspace_cells == 0 || f.interference_cells == 0) {
        return f;
    }
    const Eigen::Vector3i n3 = map.dims;
    auto centre = [&](size_t c) {
        const long i = static_cast<long>(c % static_cast<size_t>(n3.x()));
        const long j =
            static_cast<long>((c / static_cast<size_t>(n3.x())) % static_cast<size_t>(n3.y()));
        const long k =
            static_cast<long>(c / (static_cast<size_t>(n3.x()) * static_cast<size_t>(n3.y())));
        return Eigen::Vector3d(map.grid_spec.box.min +
                               cell * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
    };
    if (f.overlap_cells > 0) {
        f.clearance_m = 0;
        for (size_t c = 0; c < map.grid.size(); c++) {
            if (ws.grid[c] && map.grid[c]) {
                f.clearance_workspace = f.clearance_interference = centre(c);
                break;
            }
        }
        return f;
    }
    // squared distance (in cells) to the nearest interference cell, separable exact EDT
    const int n[3] = {map.dims.x(), map.dims.y(), map.dims.z()};
    std::vector<double> D(map.grid.size());
    for (size_t c = 0; c < D.size(); c++) {
        D[c] = map.grid[c] ? 0.0 : k_far;
    }
    const int nmax = std::max(n[0], std::max(n[1], n[2]));
    std::vector<double> fl(static_cast<size_t>(nmax)), dl(static_cast<size_t>(nmax)),
        z(static_cast<size_t>(nmax) + 1);
    std::vector<int> vv(static_cast<size_t>(nmax));
    const size_t stride[3] = {1, static_cast<size_t>(n[0]),
                              static_cast<size_t>(n[0]) * static_cast<size_t>(n[1])};
    for (int a = 0; a < 3; a++) {
        const int b = (a + 1) % 3, c2 = (a + 2) % 3;
        for (int ib = 0; ib < n[b]; ib++) {
            for (int ic = 0; ic < n[c2]; ic++) {
                const size_t base =
                    static_cast<size_t>(ib) * stride[b] + static_cast<size_t>(ic) * stride[c2];
                for (int q = 0; q < n[a]; q++) {
                    fl[static_cast<size_t>(q)] = D[base + static_cast<size_t>(q) * stride[a]];
                }
                edt_line(fl, dl, vv, z, n[a]);
                for (int q = 0; q < n[a]; q++) {
                    D[base + static_cast<size_t>(q) * stride[a]] = dl[static_cast<size_t>(q)];
                }
            }
        }
    }
    double best = k_inf;
    size_t at = 0;
    for (size_t c = 0; c < D.size(); c++) {
        if (ws.grid[c] && D[c] < 0.5 * k_far && D[c] < best) {
            best = D[c];
            at = c;
        }
    }
    f.clearance_m = std::sqrt(best) * cell;
    f.clearance_workspace = centre(at);
    double near = k_inf;
    for (size_t c = 0; c < map.grid.size(); c++) {
        if (map.grid[c]) {
            const double dd = (centre(c) - f.clearance_workspace).squaredNorm();
            if (dd < near) {
                near = dd;
                f.clearance_interference = centre(c);
            }
        }
    }
    return f;
}

CableClearance min_cable_clearance(const Robot &robot, const std::vector<Eigen::Vector3d> &points,
                                   const OrientationSet &set, int threads)
{
    if (threads < 1) {
        throw InputError("threads: expected an integer >= 1, found " + std::to_string(threads));
    }
    const std::vector<ArcData> arcs = arc_data(set);
    const std::vector<PairData> pairs = pair_data(robot, arcs);
    const double d = robot.cable_diameter_m;
    CableClearance best;
    best.distance_m = k_inf;
    std::mutex mu;
    std::atomic<long> evals{0};
    std::atomic<double> shared_best{k_inf};
    const long units = static_cast<long>(points.size());
    const int nt = std::max(1, std::min<int>(threads, static_cast<int>(std::max<long>(1, units))));
    parallel_for(nt, false, "clearance", units, [&](int, long u) {
        const V3 &r = points[static_cast<size_t>(u)];
        long ev = 0;
        double b = shared_best.load();
        for (const auto &p : pairs) {
            if (p.share != AnchorShare::none) {
                continue;
            }
            for (size_t a = 0; a < arcs.size(); a++) {
                const ArcData &ad = arcs[a];
                const auto &S = ad.arc.samples;
                size_t k = 0;
                while (k < S.size()) {
                    const V3 pi = r + rot_z(ad.c[k], ad.s[k], p.bi[a]);
                    const V3 pj = r + rot_z(ad.c[k], ad.s[k], p.bj[a]);
                    const double v = segment_distance(pi, p.ai, pj, p.aj) - d;
                    ev++;
                    if (v < b) {
                        std::lock_guard<std::mutex> lock(mu);
                        if (v < best.distance_m) {
                            best.distance_m = v;
                            best.i = p.i;
                            best.j = p.j;
                            best.r = r;
                            best.yaw = S[k];
                            const Eigen::Matrix3d &T = ad.arc.tilt;
                            best.pitch = std::asin(std::max(-1.0, std::min(1.0, -T(2, 0))));
                            best.roll = std::atan2(T(2, 1), T(2, 2));
                            shared_best = v;
                        }
                        b = best.distance_m;
                    }
                    if (p.lphi[a] <= 0) {
                        break;
                    }
                    const double allow = (v - b) / p.lphi[a];
                    size_t k2 = k + 1;
                    while (k2 < S.size() && S[k2] - S[k] <= allow) {
                        k2++;
                    }
                    k = k2;
                }
            }
        }
        evals += ev;
    });
    best.evaluations = evals.load();
    return best;
}

} // namespace endless
