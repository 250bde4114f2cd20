// Total-orientation and inclusion workspaces: hull method and grid (see workspace.hpp).
#include "stopwatch.hpp"
#include "endless/host/workspace.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <utility>

#include "endless/host/error.hpp"
#include "endless/host/sag.hpp"
#include "endless/host/stiffness.hpp"
#include "endless/host/parallel.hpp"

namespace endless
{

double Mesh::volume() const
{
    double v6 = 0.0;
    for (const auto &t : triangles) {
        const Eigen::Vector3d &a = vertices[static_cast<size_t>(t[0])];
        const Eigen::Vector3d &b = vertices[static_cast<size_t>(t[1])];
        const Eigen::Vector3d &c = vertices[static_cast<size_t>(t[2])];
        v6 += a.dot(b.cross(c));
    }
    return v6 / 6.0;
}

Box Mesh::bbox() const
{
    Box b;
    if (vertices.empty()) {
        return b;
    }
    b.min = vertices.front();
    b.max = vertices.front();
    for (const auto &v : vertices) {
        b.min = b.min.cwiseMin(v);
        b.max = b.max.cwiseMax(v);
    }
    return b;
}

namespace
{

using detail::Stopwatch;

std::string fmt_point(const Eigen::Vector3d &p)
{
    std::ostringstream s;
    s << "(" << p.x() << "," << p.y() << "," << p.z() << ")";
    return s.str();
}

// Orientation indices in coarse-to-fine order (van der Corput over the index range): for a
// sampled turn the first few tests spread over the whole circle, so an infeasible position
// is usually rejected after one or two evaluations, and the hull's per-orientation search
// meets the binding orientation early.
std::vector<int> coarse_to_fine(int n)
{
    std::vector<int> order;
    order.reserve(static_cast<size_t>(n));
    std::vector<char> seen(static_cast<size_t>(n), 0);
    int bits = 0;
    while ((1L << bits) < n) {
        bits++;
    }
    const long p = 1L << bits;
    for (long j = 0; j < p; j++) {
        long rev = 0;
        for (int b = 0; b < bits; b++) {
            if ((j >> b) & 1L) {
                rev |= 1L << (bits - 1 - b);
            }
        }
        const int k = static_cast<int>((rev * n) / p);
        if (!seen[static_cast<size_t>(k)]) {
            seen[static_cast<size_t>(k)] = 1;
            order.push_back(k);
        }
    }
    return order;
}

// The cable-model criteria at one pose for the distribution f (WorkspaceSpec).
bool cable_criteria(const Robot &robot, const endless_model_f64_t &model, const WorkspaceSpec &spec,
                    const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Eigen::VectorXd &f)
{
    endless_data_f64_t data;
    endless_pose_f64_t pose;
    for (int a = 0; a < 3; a++) {
        pose.r[a] = r[a];
        for (int b = 0; b < 3; b++) {
            pose.R[3 * a + b] = R(a, b);
        }
    }
    if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK ||
        endless_ik_f64(&model, &pose, &data) != ENDLESS_OK) {
        return false;
    }
    if (spec.min_stiffness_npm > 0) {
        const Stiffness s = platform_stiffness(robot, model, pose, data, f);
        if (!(smallest_eigen(s.total().block<3, 3>(0, 0)).value >= spec.min_stiffness_npm)) {
            return false;
        }
    }
    if (spec.max_sag_m > 0) {
        for (double sag : cable_sags(robot, r, data, f)) {
            if (!(sag <= spec.max_sag_m)) {
                return false;
            }
        }
    }
    return true;
}

void check_cable_criteria(const Robot &robot, const WorkspaceSpec &spec)
{
    if (!(spec.min_stiffness_npm >= 0) || !std::isfinite(spec.min_stiffness_npm) ||
        !(spec.max_sag_m >= 0) || !std::isfinite(spec.max_sag_m)) {
        throw InputError("min stiffness and max sag: expected finite numbers >= 0");
    }
    for (size_t i = 0; i < robot.cables.size(); i++) {
        if (spec.min_stiffness_npm > 0 && !(robot.cables[i].ea_n > 0)) {
            throw InputError("cables[" + std::to_string(i) +
                             "].ea_n: the minimum-stiffness criterion needs every cable's EA");
        }
    }
}

// position_test's order: the first kWalkCoarse orientations of coarse_to_fine (spread over
// the set, they reject most positions outside the workspace at once), then the others in the
// set's own order (for a turn: neighbouring yaws, so each warm-starts from the last one's
// clamp set, PoseEvaluator::feasible_warm).
constexpr int kWalkCoarse = 16;

// What every thread shares: rotations (in test order), wrenches, criterion.
struct Problem {
    std::vector<Eigen::Matrix3d> rot; // coarse_to_fine order
    std::vector<int> walk;            // indices into rot: position_test's order
    std::vector<Wrench> wrenches;     // the vertices of spec.wrenches, computed once
    Criterion criterion = Criterion::total;
    bool early_exit = true;
    // the cable-model criteria (spec.min_stiffness_npm, spec.max_sag_m), when one is set
    const Robot *robot = nullptr;
    const WorkspaceSpec *spec = nullptr;
    endless_model_f64_t model{};

    Problem(const Robot &r, const WorkspaceSpec &s)
        : wrenches(s.wrenches.vertices()), criterion(s.criterion)
    {
        check_cable_criteria(r, s);
        if (s.min_stiffness_npm > 0 || s.max_sag_m > 0) {
            robot = &r;
            spec = &s;
            model = r.model();
        }
        const int n = static_cast<int>(s.orientations.items.size());
        if (n == 0) {
            throw InputError("the orientation set is empty");
        }
        rot.reserve(static_cast<size_t>(n));
        const std::vector<int> order = coarse_to_fine(n);
        std::vector<int> at(static_cast<size_t>(n));
        for (int k : order) {
            at[static_cast<size_t>(k)] = static_cast<int>(rot.size());
            rot.push_back(s.orientations.items[static_cast<size_t>(k)].R());
        }
        const int coarse = std::min(n, kWalkCoarse);
        walk.reserve(static_cast<size_t>(n));
        for (int i = 0; i < coarse; i++) {
            walk.push_back(i);
        }
        for (int k = 0; k < n; k++) {
            if (at[static_cast<size_t>(k)] >= coarse) {
                walk.push_back(at[static_cast<size_t>(k)]);
            }
        }
    }
    int size() const { return static_cast<int>(rot.size()); }

    // Orientation k feasible at r for every wrench (stops at the first infeasible one); warm:
    // PoseEvaluator::feasible_warm, started from the last pose ev accepted
    bool feasible(PoseEvaluator &ev, const Eigen::Vector3d &r, int k, bool warm = false) const
    {
        const Eigen::Matrix3d &R = rot[static_cast<size_t>(k)];
        for (const Wrench &w : wrenches) {
            if (robot == nullptr) {
                if (!(warm ? ev.feasible_warm(r, R, w) : ev.feasible(r, R, w))) {
                    return false;
                }
                continue;
            }
            const PoseResult res = ev.evaluate(r, R, w);
            if (!res.feasible || res.forces.size() != static_cast<Eigen::Index>(model.m) ||
                !cable_criteria(*robot, model, *spec, r, R, res.forces)) {
                return false;
            }
        }
        return true;
    }
};

// Position test with early exit. `hint` is the orientation that decided the previous test of
// this thread (failed for total, succeeded for inclusion); it is tried first, which changes
// only the cost, never the answer.
bool position_test(PoseEvaluator &ev, const Problem &pb, const Eigen::Vector3d &r, int &hint)
{
    const int n = pb.size();
    const bool total = pb.criterion == Criterion::total;
    bool any = false, all = true;
    const int first = hint;
    ev.reset_warm();
    for (int i = -1; i < n; i++) {
        const int k = i < 0 ? first : pb.walk[static_cast<size_t>(i)];
        if (k < 0 || k >= n || (i >= 0 && k == first)) {
            continue;
        }
        const bool ok = pb.feasible(ev, r, k, true);
        any = any || ok;
        all = all && ok;
        if (total && !ok) {
            hint = k;
            if (pb.early_exit) {
                return false;
            }
        }
        if (!total && ok) {
            hint = k;
            if (pb.early_exit) {
                return true;
            }
        }
    }
    return total ? all : any;
}

std::vector<PoseEvaluator> make_evaluators(const Robot &robot, const WorkspaceSpec &spec, int n)
{
    std::vector<PoseEvaluator> evs;
    evs.reserve(static_cast<size_t>(n));
    // a workspace needs yes/no only: exact skips the force search of hyperplane-proved poses
    // (unless a cable-model criterion needs the distribution)
    ExactOptions exact;
    exact.forces = spec.min_stiffness_npm > 0 || spec.max_sag_m > 0; // the criteria need them
    for (int t = 0; t < n; t++) {
        evs.emplace_back(robot, spec.method, spec.dykstra, exact);
    }
    return evs;
}

void check_spec(const WorkspaceSpec &spec)
{
    if (spec.threads < 1 || spec.threads > 1024) {
        throw InputError("threads: expected 1 to 1024, found " + std::to_string(spec.threads));
    }
    if (spec.orientations.items.empty()) {
        throw InputError("the orientation set is empty");
    }
    for (int k = 0; k < 6; k++) {
        if (!std::isfinite(spec.wrenches.lo[k]) || !std::isfinite(spec.wrenches.hi[k]) ||
            spec.wrenches.lo[k] > spec.wrenches.hi[k]) {
            throw InputError("wrench set: expected finite bounds with lo <= hi in every component");
        }
    }
}

void finish_counts(WorkspaceResult &res, const std::vector<PoseEvaluator> &evs)
{
    for (const auto &ev : evs) {
        res.evaluations += ev.evaluations();
        res.dykstra_nonconverged += ev.dykstra_nonconverged();
    }
}

// Border search along one ray for the total criterion. Radii are indices j (radius j * h);
// index 0 is the centre, which is in the workspace. With f_k(j) "orientation k feasible at
// j", the border is min_k T_k, T_k the transition of f_k. Each orientation is tested at the
// current candidate J only, and searched (bisection, or galloping down from J once a
// candidate exists) only when it fails there: about N + log2(L / h) evaluations per ray
// instead of N log2(L / h) for a bisection on the position test. The loop ends when every
// orientation has been found feasible at the final J, so the vertex is a tested workspace
// position even where some f_k is not monotone along the ray.
struct RaySearch {
    PoseEvaluator &ev;
    const Problem &pb;
    Eigen::Vector3d c, d;
    double h = 0;
    std::vector<long> probed; // radii indices tested (for poses_tested)
    std::vector<long> ok_at;  // per orientation: index where it was last found feasible

    bool feas(int k, long j)
    {
        probed.push_back(j);
        const Eigen::Vector3d r = c + (static_cast<double>(j) * h) * d;
        return pb.feasible(ev, r, k);
    }

    long total(long jmax)
    {
        const int n = pb.size();
        ok_at.assign(static_cast<size_t>(n), -1);
        long J = jmax;
        bool have_candidate = false;
        bool changed = true;
        while (changed) {
            changed = false;
            for (int k = 0; k < n; k++) {
                if (ok_at[static_cast<size_t>(k)] == J) {
                    continue;
                }
                if (J == 0 || feas(k, J)) { // the centre was tested before the rays
                    ok_at[static_cast<size_t>(k)] = J;
                    continue;
                }
                long lo = 0, hi = J; // f_k(lo) known true (centre), f_k(hi) false
                const long known = ok_at[static_cast<size_t>(k)];
                if (known >= 0 && known < J) {
                    lo = known;
                }
                if (have_candidate) {
                    // the new transition is usually just below J: gallop down
                    long step = 1;
                    while (hi - step > lo) {
                        const long p = hi - step;
                        if (feas(k, p)) {
                            lo = p;
                            break;
                        }
                        hi = p;
                        step *= 2;
                    }
                }
                while (hi - lo > 1) {
                    const long mid = lo + (hi - lo) / 2;
                    if (feas(k, mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                J = lo;
                ok_at[static_cast<size_t>(k)] = J;
                have_candidate = true;
                changed = true;
            }
        }
        return J;
    }

    bool pos(long j, int &hint)
    {
        probed.push_back(j);
        return position_test(ev, pb, c + (static_cast<double>(j) * h) * d, hint);
    }

    // Inclusion (or any criterion): bisection on the position test.
    long bisect(long jmax, int &hint)
    {
        if (pos(jmax, hint)) {
            return jmax;
        }
        long lo = 0, hi = jmax;
        while (hi - lo > 1) {
            const long mid = lo + (hi - lo) / 2;
            if (pos(mid, hint)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        return lo;
    }

    long distinct_probes()
    {
        std::sort(probed.begin(), probed.end());
        const long n = std::unique(probed.begin(), probed.end()) - probed.begin();
        probed.clear();
        return n;
    }
};

// Distance from c (inside the box) to the box boundary along unit direction d.
double ray_to_box(const Box &box, const Eigen::Vector3d &c, const Eigen::Vector3d &d)
{
    double t = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; a++) {
        if (d[a] > 1e-15) {
            t = std::min(t, (box.max[a] - c[a]) / d[a]);
        } else if (d[a] < -1e-15) {
            t = std::min(t, (box.min[a] - c[a]) / d[a]);
        }
    }
    return std::max(0.0, t);
}

} // namespace

bool position_in_workspace(PoseEvaluator &ev, const Eigen::Vector3d &r, const WorkspaceSpec &spec)
{
    const bool total = spec.criterion == Criterion::total;
    if (spec.orientations.items.empty()) {
        throw InputError("the orientation set is empty");
    }
    if (spec.min_stiffness_npm > 0 || spec.max_sag_m > 0) {
        throw InputError("position_in_workspace: the cable-model criteria need the robot "
                         "(grid_workspace, hull_workspace)");
    }
    for (const auto &o : spec.orientations.items) {
        const bool ok = ev.evaluate(r, o.R(), spec.wrenches).feasible;
        if (total && !ok) {
            return false;
        }
        if (!total && ok) {
            return true;
        }
    }
    return total;
}

Mesh unit_sphere_mesh(int depth)
{
    if (depth < 0 || depth > 10) {
        throw InputError("hull depth: expected 0 to 10, found " + std::to_string(depth));
    }
    Mesh m;
    m.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int sx = 0; sx < 2; sx++) {
        for (int sy = 0; sy < 2; sy++) {
            for (int sz = 0; sz < 2; sz++) {
                const int X = sx, Y = 2 + sy, Z = 4 + sz;
                // (X, Y, Z) is counter-clockwise from outside when the octant has an even
                // number of negative axes
                if ((sx + sy + sz) % 2 == 0) {
                    m.triangles.emplace_back(X, Y, Z);
                } else {
                    m.triangles.emplace_back(Y, X, Z);
                }
            }
        }
    }
    for (int level = 0; level < depth; level++) {
        std::map<std::pair<int, int>, int> mid;
        auto midpoint = [&](int a, int b) {
            const auto key = std::make_pair(std::min(a, b), std::max(a, b));
            auto it = mid.find(key);
            if (it != mid.end()) {
                return it->second;
            }
            const int idx = static_cast<int>(m.vertices.size());
            m.vertices.push_back(
                (m.vertices[static_cast<size_t>(a)] + m.vertices[static_cast<size_t>(b)])
                    .normalized());
            mid.emplace(key, idx);
            return idx;
        };
        std::vector<Eigen::Vector3i> next;
        next.reserve(m.triangles.size() * 4);
        for (const auto &t : m.triangles) {
            const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]),
                      ca = midpoint(t[2], t[0]);
            next.emplace_back(t[0], ab, ca);
            next.emplace_back(ab, t[1], bc);
            next.emplace_back(ca, bc, t[2]);
            next.emplace_back(ab, bc, ca);
        }
        m.triangles.swap(next);
    }
    return m;
}

WorkspaceResult hull_workspace(const Robot &robot, const WorkspaceSpec &spec, const HullSpec &hull)
{
    const Stopwatch sw;
    check_spec(spec);
    if (!(hull.tolerance > 0) || !std::isfinite(hull.tolerance)) {
        throw InputError("hull tolerance: expected a number > 0");
    }
    if (!hull.center.allFinite()) {
        throw InputError("hull centre: expected finite coordinates");
    }
    if (!(hull.max_radius >= 0) || !std::isfinite(hull.max_radius)) {
        throw InputError("hull max_radius: expected a number >= 0 (0: up to the frame box)");
    }
    if (hull.max_radius == 0 && !robot.frame.contains(hull.center)) {
        throw InputError("hull centre " + fmt_point(hull.center) + " is outside the frame box " +
                         fmt_point(robot.frame.min) + " - " + fmt_point(robot.frame.max));
    }
    { // the step count of a ray, L / tol, must stay far from the integer range (a radius of
        // 1e15 m at 1e-4 m overflowed a long and gave a volume of 0)
        const double longest =
            hull.max_radius > 0 ? hull.max_radius : (robot.frame.max - robot.frame.min).norm();
        if (!(longest / hull.tolerance <= 1e12)) {
            char buf[200];
            std::snprintf(
                buf, sizeof buf,
                "hull: a ray of %.3g m at tol %.3g m is %.3g steps, expected at most 1e12 "
                "(a smaller radius or a larger tol)",
                longest, hull.tolerance, longest / hull.tolerance);
            throw InputError(buf);
        }
    }
    const Mesh sphere = unit_sphere_mesh(hull.depth);
    const Problem pb(robot, spec);
    const int nrays = static_cast<int>(sphere.vertices.size());
    const int threads = std::min(spec.threads, nrays);
    std::vector<PoseEvaluator> evs = make_evaluators(robot, spec, threads);

    WorkspaceResult res;
    res.method_used = "hull";
    res.hull_spec = hull;
    res.threads = threads;
    {
        int hint = -1;
        res.poses_tested++;
        if (!position_test(evs[0], pb, hull.center, hint)) {
            throw InputError("hull centre " + fmt_point(hull.center) + " is not in the workspace");
        }
    }

    std::vector<double> radius(static_cast<size_t>(nrays), 0.0);
    std::vector<long> probes(static_cast<size_t>(nrays), 0);
    std::vector<int> hints(static_cast<size_t>(threads), -1); // per worker, across its rays
    parallel_for(threads, spec.progress, "hull", nrays, [&](int t, long unit) {
        const size_t i = static_cast<size_t>(unit);
        RaySearch rs{
            evs[static_cast<size_t>(t)], pb, hull.center, Eigen::Vector3d::Zero(), 0.0, {}, {}};
        int &hint = hints[static_cast<size_t>(t)];
        {
            rs.d = sphere.vertices[i];
            const double L =
                hull.max_radius > 0 ? hull.max_radius : ray_to_box(robot.frame, hull.center, rs.d);
            const long n = std::max(1L, static_cast<long>(std::ceil(L / hull.tolerance - 1e-9)));
            rs.h = L / static_cast<double>(n);
            long j = 0;
            if (L > 0) {
                j = spec.criterion == Criterion::total ? rs.total(n) : rs.bisect(n, hint);
            }
            radius[i] = static_cast<double>(j) * rs.h;
            probes[i] = rs.distinct_probes();
        }
    });

    res.mesh.triangles = sphere.triangles;
    res.mesh.vertices.resize(sphere.vertices.size());
    for (size_t i = 0; i < sphere.vertices.size(); i++) {
        res.mesh.vertices[i] = hull.center + radius[i] * sphere.vertices[i];
        res.poses_tested += probes[i];
    }
    res.volume_m3 = res.mesh.volume();
    res.bbox = res.mesh.bbox();
    res.feasible_points = nrays;
    finish_counts(res, evs);
    res.seconds = sw.wall();
    res.cpu_seconds = sw.cpu();
    return res;
}

namespace
{

// Faces of the in-cells that border an out-cell or the grid's edge, as two triangles each,
// counter-clockwise from outside; corners shared through a hash of their grid index.
Mesh boundary_mesh(const std::vector<unsigned char> &in, const Eigen::Vector3i &n,
                   const Eigen::Vector3d &origin, double cell)
{
    Mesh mesh;
    std::unordered_map<long long, int> corner;
    const long long cx = n.x() + 1, cy = n.y() + 1;
    auto vertex = [&](const Eigen::Vector3i &p) {
        const long long key = p.x() + cx * (p.y() + cy * static_cast<long long>(p.z()));
        auto it = corner.find(key);
        if (it != corner.end()) {
            return it->second;
        }
        const int idx = static_cast<int>(mesh.vertices.size());
        mesh.vertices.push_back(origin + cell * p.cast<double>());
        corner.emplace(key, idx);
        return idx;
    };
    auto at = [&](int i, int j, int k) {
        if (i < 0 || j < 0 || k < 0 || i >= n.x() || j >= n.y() || k >= n.z()) {
            return false;
        }
        return in[static_cast<size_t>(i + static_cast<long>(n.x()) *
                                              (j + static_cast<long>(n.y()) * k))] != 0;
    };
    for (int k = 0; k < n.z(); k++) {
        for (int j = 0; j < n.y(); j++) {
            for (int i = 0; i < n.x(); i++) {
                if (!at(i, j, k)) {
                    continue;
                }
                const Eigen::Vector3i c(i, j, k);
                for (int a = 0; a < 3; a++) {
                    for (int s = 0; s < 2; s++) {
                        Eigen::Vector3i nb = c;
                        nb[a] += s ? 1 : -1;
                        if (at(nb.x(), nb.y(), nb.z())) {
                            continue;
                        }
                        // quad in the plane x_a = c_a + s; e_b x e_c = e_a for cyclic (a, b, c)
                        const int b = (a + 1) % 3, cc = (a + 2) % 3;
                        Eigen::Vector3i q[4] = {c, c, c, c};
                        for (auto &p : q) {
                            p[a] += s;
                        }
                        q[1][b] += 1;
                        q[2][b] += 1;
                        q[2][cc] += 1;
                        q[3][cc] += 1;
                        int v[4];
                        for (int z = 0; z < 4; z++) {
                            v[z] = vertex(q[z]);
                        }
                        if (s) {
                            mesh.triangles.emplace_back(v[0], v[1], v[2]);
                            mesh.triangles.emplace_back(v[0], v[2], v[3]);
                        } else {
                            mesh.triangles.emplace_back(v[0], v[2], v[1]);
                            mesh.triangles.emplace_back(v[0], v[3], v[2]);
                        }
                    }
                }
            }
        }
    }
    return mesh;
}

} // namespace

WorkspaceResult grid_workspace(const Robot &robot, const WorkspaceSpec &spec, const GridSpec &grid)
{
    const Stopwatch sw;
    check_spec(spec);
    if (!(grid.cell > 0) || !std::isfinite(grid.cell)) {
        throw InputError("grid cell: expected a number > 0");
    }
    GridSpec gs = grid;
    if (gs.box.min.isZero() && gs.box.max.isZero()) {
        gs.box = robot.frame;
    }
    if (!gs.box.min.allFinite() || !gs.box.max.allFinite()) {
        throw InputError("grid box: expected finite coordinates");
    }
    Eigen::Vector3i n;
    double cells = 1;
    for (int a = 0; a < 3; a++) {
        const double len = gs.box.max[a] - gs.box.min[a];
        const double c = std::floor(len / gs.cell + 1e-9);
        if (!(c >= 1)) {
            std::ostringstream s;
            s << "grid: the box " << fmt_point(gs.box.min) << " - " << fmt_point(gs.box.max)
              << " is not at least one cell (" << gs.cell << " m) wide along each axis";
            throw InputError(s.str());
        }
        cells *= c;
        n[a] = c > 2e9 ? 0 : static_cast<int>(c);
    }
    if (cells > 2e9) {
        std::ostringstream s;
        s << "grid: " << cells << " cells, expected at most 2e9 (choose a larger cell)";
        throw InputError(s.str());
    }
    Problem pb(robot, spec);
    pb.early_exit = gs.early_exit;
    const long rows = static_cast<long>(n.y()) * n.z();
    const int threads = static_cast<int>(std::min<long>(spec.threads, rows));
    std::vector<PoseEvaluator> evs = make_evaluators(robot, spec, threads);

    WorkspaceResult res;
    res.method_used = "grid";
    res.grid_spec = gs;
    res.grid_dims = n;
    res.threads = threads;
    res.grid.assign(static_cast<size_t>(cells), 0);

    std::vector<int> hints(static_cast<size_t>(threads), -1); // per worker, across its rows
    parallel_for(threads, spec.progress, "grid", rows, [&](int t, long row) {
        PoseEvaluator &ev = evs[static_cast<size_t>(t)];
        int &hint = hints[static_cast<size_t>(t)];
        {
            const int j = static_cast<int>(row % n.y()), k = static_cast<int>(row / n.y());
            const size_t base = static_cast<size_t>(row) * static_cast<size_t>(n.x());
            for (int i = 0; i < n.x(); i++) {
                const Eigen::Vector3d r =
                    gs.box.min + gs.cell * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
                res.grid[base + static_cast<size_t>(i)] = position_test(ev, pb, r, hint) ? 1 : 0;
            }
        }
    });

    res.poses_tested = static_cast<long>(cells);
    for (int k = 0; k < n.z(); k++) {
        for (int j = 0; j < n.y(); j++) {
            for (int i = 0; i < n.x(); i++) {
                const size_t idx = static_cast<size_t>(i + static_cast<long>(n.x()) *
                                                               (j + static_cast<long>(n.y()) * k));
                if (res.grid[idx]) {
                    res.points.push_back(gs.box.min +
                                         gs.cell * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
                }
            }
        }
    }
    res.feasible_points = static_cast<long>(res.points.size());
    res.volume_m3 = static_cast<double>(res.feasible_points) * gs.cell * gs.cell * gs.cell;
    res.mesh = boundary_mesh(res.grid, n, gs.box.min, gs.cell);
    res.bbox = res.mesh.bbox();
    finish_counts(res, evs);
    res.seconds = sw.wall();
    res.cpu_seconds = sw.cpu();
    return res;
}

RunEstimate estimate_grid_run(const Robot &robot, const OrientationSet &set, const GridSpec &grid,
                              double passes, double bytes_per_cell)
{
    const Box b = grid.box.min.isZero() && grid.box.max.isZero() ? robot.frame : grid.box;
    RunEstimate e;
    e.cells = 1;
    for (int a = 0; a < 3; a++) {
        e.cells *= std::max(1.0, std::floor((b.max[a] - b.min[a]) / grid.cell + 1e-9));
    }
    e.evaluations = e.cells * static_cast<double>(set.items.size()) * passes;
    e.bytes = e.cells * bytes_per_cell;
    e.seconds = e.evaluations * 1.2e-6; // ICF, one thread (docs/benchmarks.md)
    return e;
}

void refuse_huge_run(const RunEstimate &e, bool force, const std::string &what)
{
    const double max_evaluations = 1e10, max_bytes = 8.0 * (1u << 30);
    if (force || (e.evaluations <= max_evaluations && e.bytes <= max_bytes)) {
        return;
    }
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "%s: %.3g cells, up to %.3g pose evaluations (about %.3g h on one thread) and "
                  "%.3g GB of memory; refused above 1e10 evaluations or 8 GiB: choose a larger "
                  "cell or fewer orientations, or give --force",
                  what.c_str(), e.cells, e.evaluations, e.seconds / 3600, e.bytes / 1e9);
    throw InputError(buf);
}

} // namespace endless
