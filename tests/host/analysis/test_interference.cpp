// Cable-cable interference: hand-built cases, the geometric regions against the numeric
// segment distances on Z12 (h_P 0.2 and 0.3) and the 8-cable robot, maps, meshes, the
// interference-free workspace and `endless interference`.
//   test_interference          the test suite
//   test_interference --bench [THREADS]  the timed full run (Z12, 5 cm, 360 yaw angles,
//                                        2 threads by default), every map <= 10 s
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "check.hpp"
#include "endless/host/error.hpp"
#include "endless/host/interference.hpp"
#include "endless/host/output.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"
#include "endless/kinematics.h"

namespace
{

using namespace endless;
namespace fs = std::filesystem;
using V3 = Eigen::Vector3d;

constexpr double k_pi = 3.14159265358979323846;

Eigen::Matrix3d Rz(double phi)
{
    return Eigen::AngleAxisd(phi, V3::UnitZ()).toRotationMatrix();
}

// A robot of the given cables only (the interference functions need no force model)
Robot pair_robot(const V3 &a1, const V3 &b1, const V3 &a2, const V3 &b2)
{
    Robot r;
    r.name = "pair";
    r.cables.resize(2);
    r.cables[0].base = a1;
    r.cables[0].platform = b1;
    r.cables[1].base = a2;
    r.cables[1].platform = b2;
    r.frame.min = V3(-2, -2, 0);
    r.frame.max = V3(2, 2, 3);
    return r;
}

YawArc single(double phi)
{
    YawArc a;
    a.lo = a.hi = phi;
    a.samples = {phi};
    return a;
}

YawArc full_turn(int n)
{
    return yaw_arcs(OrientationSet::parse("yaw:" + std::to_string(n))).front();
}

Robot z12(double hP)
{
    ZParams p;
    p.hP = hP;
    return make_z12(p);
}

// Non-crossed 8-cable robot: each platform corner goes to the frame corner on its side
Robot box8()
{
    Robot r = make_cube8();
    for (auto &c : r.cables) {
        c.platform = V3(0.1 * (c.base.x() > 0 ? 1 : -1), 0.1 * (c.base.y() > 0 ? 1 : -1),
                        c.base.z() > 1 ? 0.1 : -0.1);
    }
    r.name = "box8";
    return r;
}

InterferenceSpec spec_of(const std::string &orientation, double cell, int threads = 2)
{
    InterferenceSpec s;
    s.orientations = OrientationSet::parse(orientation);
    s.grid.cell = cell;
    s.threads = threads;
    return s;
}

// x = apex + l u + n v with l, n >= 0 (least squares in the wedge's plane)?
bool in_wedge(const Wedge &w, const V3 &x, double tol)
{
    Eigen::Matrix<double, 3, 2> M;
    M.col(0) = w.u;
    M.col(1) = w.v;
    const Eigen::Vector2d ln = M.colPivHouseholderQr().solve(x - w.apex);
    return (M * ln - (x - w.apex)).norm() < tol && ln.minCoeff() > -tol;
}

// -- segment distance and orientation arcs ----------------------------------------------------

void test_segment_distance()
{
    const V3 o = V3::Zero();
    CHECK(segment_distance(V3(-1, 0, 0), V3(1, 0, 0), V3(0, -1, 0), V3(0, 1, 0)) < 1e-15);
    CHECK(std::fabs(segment_distance(V3(-1, 0, 0), V3(1, 0, 0), V3(0, -1, 0.3), V3(0, 1, 0.3)) -
                    0.3) < 1e-15);
    // closest points at end points: segments that would cross if longer
    CHECK(std::fabs(segment_distance(V3(0, 0, 0), V3(1, 0, 0), V3(2, -1, 0), V3(2, 1, 0)) - 1.0) <
          1e-15);
    // parallel, overlapping and disjoint
    CHECK(std::fabs(segment_distance(V3(0, 0, 0), V3(2, 0, 0), V3(1, 0.5, 0), V3(3, 0.5, 0)) -
                    0.5) < 1e-15);
    CHECK(std::fabs(segment_distance(V3(0, 0, 0), V3(1, 0, 0), V3(2, 0, 0), V3(3, 0, 0)) - 1.0) <
          1e-15);
    // zero-length segments
    CHECK(std::fabs(segment_distance(o, o, V3(1, 1, 0), V3(1, 1, 0)) - std::sqrt(2.0)) < 1e-15);
    CHECK(std::fabs(segment_distance(V3(0, 1, 0), V3(0, 1, 0), V3(-1, 0, 0), V3(1, 0, 0)) - 1.0) <
          1e-15);
    // nearly parallel: against a dense brute force
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst = 0;
    for (int t = 0; t < 300; t++) {
        const V3 p0(u(rng), u(rng), u(rng)), d(u(rng), u(rng), u(rng));
        const V3 p1 = p0 + d, q0 = V3(u(rng), u(rng), u(rng));
        const V3 q1 =
            q0 + d +
            1e-9 * (t % 3 == 0 ? V3(u(rng), u(rng), u(rng)) : V3(u(rng), 0, 0)) * (t % 2 ? 1 : 1e6);
        double brute = 1e9;
        for (int a = 0; a <= 400; a++) {
            const V3 x = p0 + (a / 400.0) * (p1 - p0);
            const V3 e = q1 - q0;
            const double s = std::min(1.0, std::max(0.0, (x - q0).dot(e) / e.squaredNorm()));
            brute = std::min(brute, (q0 + s * e - x).norm());
        }
        const double dd = segment_distance(p0, p1, q0, q1);
        CHECK_MSG(dd <= brute + 1e-12, "segment distance is a true minimum");
        worst = std::max(worst, brute - dd);
    }
    CHECK_MSG(worst < 1e-4, "brute force within its step of the exact minimum");
}

void test_arcs()
{
    const auto a = yaw_arcs(OrientationSet::parse("yaw:360"));
    CHECK(a.size() == 1 && a[0].full_turn && a[0].samples.size() == 360);
    CHECK(std::fabs(a[0].max_gap - 2 * k_pi / 360) < 1e-12 &&
          std::fabs(a[0].hi - a[0].lo - 2 * k_pi) < 1e-12);
    const auto b = yaw_arcs(OrientationSet::parse("range:yaw=0:1:11"));
    CHECK(b.size() == 1 && !b[0].full_turn && b[0].lo == 0 && std::fabs(b[0].hi - 1) < 1e-12 &&
          std::fabs(b[0].max_gap - 0.1) < 1e-12);
    const auto c = yaw_arcs(OrientationSet::parse("constant"));
    CHECK(c.size() == 1 && c[0].samples.size() == 1 && c[0].max_gap == 0 && !c[0].full_turn);
    const auto d = yaw_arcs(OrientationSet::parse("range:roll=0:0.2:2,yaw=-1:1:3"));
    CHECK(d.size() == 2 && d[0].samples.size() == 3 && d[1].samples.size() == 3);
    CHECK((d[1].tilt - Eigen::AngleAxisd(0.2, V3::UnitX()).toRotationMatrix()).norm() < 1e-12);
    OrientationSet empty;
    empty.spec = "none";
    CHECK_THROWS(InputError, yaw_arcs(empty), "empty");
}

// -- hand-built cases --------------------------------------------------------------------------

void test_crossing_pair()
{
    // cable 1 through X at its middle, cable 2 through X at 60 % of its length from the base
    const V3 X(0.03, -0.02, 1.01), a1(-1.0, 0.13, 2.07), a2(0.11, -1.03, 1.97);
    const V3 p1 = X + (X - a1), p2 = X + 0.6 * (X - a2);
    const V3 r0(0.31, 0.27, 0.05);
    const Robot rb = pair_robot(a1, p1 - r0, a2, p2 - r0);
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();

    CHECK(cables_cross(rb, 0, 1, r0, I));
    CHECK(!cables_cross(rb, 0, 1, r0 + V3(0, 0, 0.01), I));
    const PairRegion pr = pair_region(rb, 0, 1, I);
    CHECK(pr.kind == RegionKind::wedges);
    CHECK_MSG(in_wedge(pr.plus, r0, 1e-12) != in_wedge(pr.minus, r0, 1e-12),
              "r0 in exactly one triangle");
    // eq. 6 and 9: the apexes
    CHECK((pr.plus.apex - (a2 - (p1 - r0))).norm() < 1e-15 &&
          (pr.minus.apex - (a1 - (p2 - r0))).norm() < 1e-15);

    double phi = 9;
    CHECK(pair_region_contains(rb, 0, 1, r0, single(0.0), 0.1, &phi) && std::fabs(phi) < 1e-9);
    CHECK(pair_region_contains(rb, 0, 1, r0, full_turn(360), 0.1, &phi) && std::fabs(phi) < 1e-9);
    CHECK(!pair_region_contains(rb, 0, 1, r0 + V3(0, 0, 0.01), single(0.0), 0.1));
    // off the plane by 1 cm: the turn brings the plane back, with the crossing somewhere else
    CHECK(pair_region_contains(rb, 0, 1, r0 + V3(0, 0, 0.01), full_turn(360), 0.1, &phi) &&
          std::fabs(phi) > 1e-6 && cables_cross(rb, 0, 1, r0 + V3(0, 0, 0.01), Rz(phi), 1e-9));

    // numeric: diameter 4 mm
    CHECK(pair_interferes(rb, 0, 1, r0, I, 0.1));
    const V3 n = (p1 - a1).cross(p2 - a2).normalized();
    // moving the platform by s along n moves the crossing points of the cables by s / 2 and
    // s / 1.6: they separate by s / 8
    CHECK(pair_interferes(rb, 0, 1, r0 + 0.03 * n, I, 0.1));
    CHECK(!pair_interferes(rb, 0, 1, r0 + 0.034 * n, I, 0.1));
    CHECK(pair_interferes(rb, 0, 1, r0 + 0.05 * n, I, 0.1, 0.003));

    // maps over a box whose middle cell is centred on r0, one orientation
    InterferenceSpec s = spec_of("constant", 0.1, 1);
    s.grid.box.min = r0 - V3(0.55, 0.55, 0.55);
    s.grid.box.max = r0 + V3(0.55, 0.55, 0.55);
    const InterferenceMap g = geometric_interference_map(rb, s);
    const InterferenceMap nc = numeric_interference_map(rb, s, CellRule::centre);
    const InterferenceMap nx = numeric_interference_map(rb, s, CellRule::cell);
    const size_t mid = 5 + 11 * (5 + 11 * 5);
    CHECK(g.dims == Eigen::Vector3i(11, 11, 11) && g.grid[mid] && nc.grid[mid] && nx.grid[mid]);
    const MapComparison c = compare_maps(g, nc);
    CHECK_MSG(c.only_reference == 0, "every geometric cell found numerically");
    // the cell rule sets every cell the triangle passes through; a 0.1 m cell of a plane
    // section has many of them
    CHECK(nx.cells_set > 20 && nx.cells_set > nc.cells_set);
    std::printf("crossing pair: geometric %ld, numeric centre %ld, numeric cell %ld cells\n",
                g.cells_set, nc.cells_set, nx.cells_set);
}

void test_shared_anchors()
{
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    { // shared platform anchor
        const V3 a1(-2, 0.3, 3), a2(2, -0.2, 2.5), b(0, 0, 0.2);
        const Robot rb = pair_robot(a1, b, a2, b);
        CHECK(shared_anchor(rb, 0, 1) == AnchorShare::platform);
        const V3 r(0.1, 0.2, 1);
        CHECK(segment_distance(r + b, a1, r + b, a2) == 0); // they touch at the anchor...
        CHECK(!pair_interferes(rb, 0, 1, r, I, 0.1));       // ... by design
        CHECK(!pair_region_contains(rb, 0, 1, r, full_turn(360), 0.1));
        const PairRegion pr = pair_region(rb, 0, 1, I);
        CHECK(pr.kind == RegionKind::rays && pr.plus.is_ray() && pr.minus.is_ray());
        // on the ray beyond a2 the cables lie along each other
        const V3 on = pr.plus.apex + 0.5 * pr.plus.u;
        CHECK(pair_interferes(rb, 0, 1, on, I, 0.1));
        CHECK(pair_region_contains(rb, 0, 1, on, single(0.0), 0.1));
        const V3 on2 = pr.minus.apex + 0.3 * pr.minus.u;
        CHECK(pair_interferes(rb, 0, 1, on2, I, 0.1));
        // a few degrees off the line: contact reaches d / sin(theta) < 0.1 m from the anchor
        CHECK(!pair_interferes(rb, 0, 1, on + V3(0, 0, 0.05), I, 0.1));
    }
    { // shared base anchor
        const V3 a(0, 0, 3), b1(0.2, 0, 0), b2(-0.1, 0.15, 0);
        const Robot rb = pair_robot(a, b1, a, b2);
        CHECK(shared_anchor(rb, 0, 1) == AnchorShare::base);
        const V3 r(0.3, 0.2, 1);
        CHECK(!pair_interferes(rb, 0, 1, r, I, 0.1));
        const PairRegion pr = pair_region(rb, 0, 1, I);
        CHECK(pr.kind == RegionKind::rays);
        const V3 on = pr.plus.apex + 1.0 * pr.plus.u;
        CHECK(pair_interferes(rb, 0, 1, on, I, 0.1));
        InterferenceSpec s = spec_of("yaw:72", 0.1, 1);
        s.grid.box.min = V3(-1, -1, 0.5);
        s.grid.box.max = V3(1, 1, 2);
        const InterferenceMap g = geometric_interference_map(rb, s);
        const InterferenceMap n = numeric_interference_map(rb, s, CellRule::centre);
        CHECK_MSG(g.cells_set == n.cells_set && compare_maps(g, n).far() == 0,
                  "shared pairs: the same rule in both methods");
    }
    { // Z12: the pairs of a layer share their platform anchor; never flagged in the middle
        const Robot rb = z12(0.2);
        InterferenceSpec s = spec_of("yaw:360", 0.1);
        s.grid.box.min = V3(-1.4, -1.4, 0.5);
        s.grid.box.max = V3(1.4, 1.4, 2.2);
        const InterferenceMap n = numeric_interference_map(rb, s, CellRule::cell);
        const InterferenceMap g = geometric_interference_map(rb, s);
        long shared_cells = 0;
        for (size_t k = 0; k < n.pairs.size(); k++) {
            if (shared_anchor(rb, n.pairs[k].first, n.pairs[k].second) != AnchorShare::none) {
                shared_cells += n.pair_cells[k] + g.pair_cells[k];
            }
        }
        CHECK_MSG(shared_cells == 0, "no shared-anchor pair flagged around the workspace");
    }
}

void test_parallel_pairs()
{
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(-1.5, 1.5), uz(0.2, 2.5);
    { // antiparallel: the cables cross at every position
        const Robot rb = pair_robot(V3(-1, 0, 3), V3(0.1, 0, 0), V3(1, 0, 3), V3(-0.1, 0, 0));
        CHECK(pair_region(rb, 0, 1, I).kind == RegionKind::everywhere);
        CHECK(pair_region(rb, 0, 1, Rz(0.5)).kind == RegionKind::wedges);
        int crossed = 0, geo = 0, num = 0, turn = 0;
        for (int t = 0; t < 100; t++) {
            const V3 r(ux(rng), ux(rng), uz(rng));
            crossed += cables_cross(rb, 0, 1, r, I, 1e-9);
            geo += pair_region_contains(rb, 0, 1, r, single(0.0), 0.1);
            num += pair_interferes(rb, 0, 1, r, I, 0.1);
            turn += pair_region_contains(rb, 0, 1, r, full_turn(36), 0.1);
        }
        CHECK(crossed == 100 && geo == 100 && num == 100 && turn == 100);
        // a turn that avoids the antiparallel yaw
        CHECK(!pair_region_contains(rb, 0, 1, V3(0.2, 0.1, 1),
                                    yaw_arcs(OrientationSet::parse("range:yaw=0.4:1:7")).front(),
                                    0.1));
    }
    { // parallel in the same sense: never, away from the line of the anchors
        const Robot rb = pair_robot(V3(-1, 0, 3), V3(-0.1, 0, 0), V3(1, 0, 3), V3(0.1, 0, 0));
        const PairRegion pr = pair_region(rb, 0, 1, I);
        CHECK(pr.kind == RegionKind::rays);
        int geo = 0, num = 0;
        for (int t = 0; t < 100; t++) {
            const V3 r(ux(rng), ux(rng), uz(rng));
            geo += pair_region_contains(rb, 0, 1, r, single(0.0), 0.1);
            num += pair_interferes(rb, 0, 1, r, I, 0.1);
        }
        CHECK(geo == 0 && num == 0);
        // on the ray (all four anchors collinear, the segments overlap)
        CHECK(cables_cross(rb, 0, 1, pr.plus.apex + 0.2 * pr.plus.u, I, 1e-12));
    }
    { // Z12: a_ij and b_ij both vertical for the middle and lower cables of a corner
        const Robot rb = z12(0.2);
        for (double phi : {0.0, 1.0, 2.5}) {
            CHECK(pair_region(rb, 4, 8, Rz(phi)).kind == RegionKind::rays);
        }
        CHECK(!pair_region_contains(rb, 4, 8, V3(0, 0, 1), full_turn(360), 0.1));
    }
}

void test_free_box8()
{ // a non-crossed 8-cable robot at constant orientation: no two cables meet
    const Robot rb = box8();
    InterferenceSpec s = spec_of("constant", 0.1);
    s.grid.box.min = V3(-1.5, -1.5, 0.5);
    s.grid.box.max = V3(1.5, 1.5, 2.5);
    const InterferenceMap g = geometric_interference_map(rb, s);
    const InterferenceMap n = numeric_interference_map(rb, s, CellRule::cell);
    CHECK(g.cells_set == 0 && n.cells_set == 0);
    std::vector<V3> pts;
    for (double x = -1.4; x <= 1.4; x += 0.2) {
        for (double z = 0.6; z <= 2.4; z += 0.2) {
            pts.emplace_back(x, 0.3 * x, z);
        }
    }
    const CableClearance cc = min_cable_clearance(rb, pts, s.orientations, 2);
    CHECK(cc.distance_m > 0.05 && cc.i >= 0);
}

// The workspace and interference maps of the Z robots: 0.1 m grid, 72 yaw angles, 2 threads
// (three cases, so that CTest can run them in parallel: minutes each in the sanitizer build).
struct FreeSetup {
    InterferenceSpec s = spec_of("yaw:72", 0.1);
    WorkspaceSpec w;
    GridSpec gs;
    FreeSetup()
    {
        w.orientations = s.orientations;
        w.threads = 2;
        gs.cell = 0.1;
    }
};

void test_free_z12_hp02()
{ // Z12 with h_P = 0.2 (the paper's Fig. 5): workspace and interference region separate
    const FreeSetup f;
    const Robot rb = z12(0.2);
    const WorkspaceResult ws = grid_workspace(rb, f.w, f.gs);
    const InterferenceMap g = geometric_interference_map(rb, f.s);
    const InterferenceMap n = numeric_interference_map(rb, f.s, CellRule::cell);
    const InterferenceFree fg = interference_free(ws, g), fn = interference_free(ws, n);
    CHECK(ws.feasible_points > 1000 && g.cells_set > 1000);
    CHECK(fg.overlap_cells == 0 && fg.clearance_m > 0.25);
    CHECK(fn.overlap_cells == 0 && fn.clearance_m >= 0.1 - 1e-9 &&
          fn.free_cells == fn.workspace_cells);
    CHECK(std::fabs(fn.free_mesh.volume() - fn.free_m3) < 1e-9);
    const CableClearance cc = min_cable_clearance(rb, ws.points, f.s.orientations, 2);
    CHECK(cc.distance_m > 0.05);
    std::printf(
        "Z12 h_P 0.2 (0.1 m, yaw:72): W %ld cells, I %ld / %ld cells, clearance %.3f / %.3f m, "
        "cables at least %.3f m apart in W\n",
        fn.workspace_cells, g.cells_set, n.cells_set, fg.clearance_m, fn.clearance_m,
        cc.distance_m);
}

void test_free_z9()
{ // the Z9 too, with h_P = 0.2 (not with Table 1's 0.3: docs/interference.md)
    const FreeSetup f;
    ZParams p9;
    p9.hP = 0.2;
    const Robot r9 = make_z9(p9);
    const WorkspaceResult ws9 = grid_workspace(r9, f.w, f.gs);
    const InterferenceFree f9 = interference_free(ws9, geometric_interference_map(r9, f.s));
    CHECK(ws9.feasible_points > 100 && f9.interference_cells > 100 && f9.overlap_cells == 0 &&
          f9.clearance_m > 0.2);
    CHECK(min_cable_clearance(r9, ws9.points, f.s.orientations, 2).distance_m > 0.05);
}

void test_free_z12_hp03()
{ // ... and at h_P = 0.3 workspace and interference region are not separate
    const FreeSetup f;
    const Robot r3 = z12(0.3);
    const WorkspaceResult ws3 = grid_workspace(r3, f.w, f.gs);
    const InterferenceFree f3 = interference_free(ws3, geometric_interference_map(r3, f.s));
    CHECK(f3.overlap_cells > 0 && f3.clearance_m == 0);
    const CableClearance c3 = min_cable_clearance(r3, ws3.points, f.s.orientations, 2);
    CHECK(c3.distance_m < 0);
}

// -- the two methods on the paper's robots ---------------------------------------------------

struct Agreement {
    MapComparison thick, thin;
};

Agreement agreement(const std::string &what, Robot rb, const std::string &orientation, double cell)
{
    const InterferenceSpec s = spec_of(orientation, cell);
    const InterferenceMap g = geometric_interference_map(rb, s);
    const InterferenceMap n = numeric_interference_map(rb, s, CellRule::centre);
    Robot thin = rb;
    thin.cable_diameter_m = 1e-6;
    const InterferenceMap n0 = numeric_interference_map(thin, s, CellRule::centre);
    Agreement a{compare_maps(g, n), compare_maps(g, n0)};
    std::printf(
        "%s, %s, %.2f m: geometric %ld cells (%.2f s); numeric d = %.0f mm: %ld cells (%.2f s), "
        "%ld only geometric, %ld only numeric (%ld at the border, %ld farther); "
        "d = 1 um: %ld cells, %ld + %ld differ (%ld farther)\n",
        what.c_str(), orientation.c_str(), cell, g.cells_set, g.seconds, 1e3 * rb.cable_diameter_m,
        n.cells_set, n.seconds, a.thick.only_reference, a.thick.only_other,
        a.thick.only_other_border + a.thick.only_reference_border, a.thick.far(), n0.cells_set,
        a.thin.only_reference, a.thin.only_other, a.thin.far());
    CHECK_MSG(a.thin.far() == 0, what + ": zero-thickness disagreements only at the border");
    CHECK_MSG(a.thick.only_reference == 0, what + ": the numeric map contains the geometric one");
    return a;
}

void test_agreement_z12()
{
    // The acceptance settings (5 cm, 360 yaw angles) in the Release pass; the sanitizer build
    // (ENDLESS_TEST_SANITIZED) checks the same properties on a 10 cm grid with 90 angles,
    // which its instrumented code runs in a fraction of the time.
    // (The 8-cable robot, test_agreement_cube8, interferes in every cell on a full turn:
    // nothing to prune, so the sanitizer build gives it a coarser grid still.)
#ifndef ENDLESS_TEST_SANITIZED
    const double cell = 0.05;
    const char *turn = "yaw:360";
#else
    const double cell = 0.1;
    const char *turn = "yaw:90";
#endif
    const double per_05 = std::pow(0.05 / cell, 3); // cell counts scale with the cell volume
    for (double hP : {0.2, 0.3}) {
        const Agreement a =
            agreement("Z12 h_P " + std::to_string(hP).substr(0, 3), z12(hP), turn, cell);
        CHECK(a.thick.far() == 0 && a.thick.both > 40000 * per_05);
        CHECK(a.thin.only_reference + a.thin.only_other <= 10);
    }
}

void test_agreement_cube8()
{
#ifndef ENDLESS_TEST_SANITIZED
    const double cell8 = 0.05;
    const char *turn8 = "yaw:360";
#else
    const double cell8 = 0.25;
    const char *turn8 = "yaw:36";
#endif
    const Agreement c = agreement("cube8", make_cube8(), turn8, cell8);
    CHECK(c.thick.far() == 0 && c.thick.neither == 0); // crossed pairs cross everywhere at some yaw
    // a turn that keeps clear of the yaw angles where crossed pairs cross everywhere
    const Agreement c2 = agreement("cube8", make_cube8(), "range:yaw=0.1:0.5:41", cell8);
    CHECK(c2.thin.both + c2.thin.only_other + c2.thin.only_reference <
          1000 * std::pow(0.05 / cell8, 3));
}

void test_threads_and_rules()
{
    const Robot rb = z12(0.3);
    // the same checks on a coarser grid in the sanitizer build (the numeric maps test a whole
    // yaw arc per cell and pair: 294 s there with 0.1 m cells at -O0, 102 s at -O1)
#ifndef ENDLESS_TEST_SANITIZED
    const double cell = 0.1;
#else
    const double cell = 0.2;
#endif
    InterferenceSpec s1 = spec_of("yaw:90", cell, 1), s2 = spec_of("yaw:90", cell, 3);
    const InterferenceMap a = numeric_interference_map(rb, s1, CellRule::cell);
    const InterferenceMap b = numeric_interference_map(rb, s2, CellRule::cell);
    const InterferenceMap c = geometric_interference_map(rb, s1);
    const InterferenceMap d = geometric_interference_map(rb, s2);
    CHECK(a.grid == b.grid && a.pair_cells == b.pair_cells && c.grid == d.grid && b.threads == 3);
    // the cell rule is conservative: every point of a cell, sampled
    const InterferenceMap centre = numeric_interference_map(rb, s1, CellRule::centre);
    CHECK(compare_maps(centre, a).only_reference == 0 && a.cells_set > centre.cells_set);
    const auto arcs = yaw_arcs(s1.orientations);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    int missed = 0, tested = 0;
    for (int t = 0; t < 20000; t++) {
        const Eigen::Vector3i &n = a.dims;
        const Eigen::Vector3i c3(static_cast<int>(rng() % static_cast<unsigned>(n.x())),
                                 static_cast<int>(rng() % static_cast<unsigned>(n.y())),
                                 static_cast<int>(rng() % static_cast<unsigned>(n.z())));
        const size_t idx = static_cast<size_t>(c3.x() + n.x() * (c3.y() + n.y() * c3.z()));
        if (a.grid[idx]) {
            continue;
        }
        const V3 r = a.grid_spec.box.min +
                     cell * (c3.cast<double>() + V3(0.5 + u(rng), 0.5 + u(rng), 0.5 + u(rng)));
        const double phi = arcs[0].lo + (arcs[0].hi - arcs[0].lo) * (u(rng) + 0.5);
        tested++;
        for (int i = 0; i < 12; i++) {
            for (int j = i + 1; j < 12; j++) {
                missed += pair_interferes(rb, i, j, r, Rz(phi), s1.anchor_zone_m);
            }
        }
    }
    // (about 60 % of the cells are clear at 0.1 m, fewer at 0.2 m)
    CHECK_MSG(missed == 0 && tested > (cell < 0.15 ? 10000 : 4000),
              "no interference anywhere in a clear cell, at any yaw: " + std::to_string(missed) +
                  " interfering of " + std::to_string(tested) + " samples");

    CHECK_THROWS(InputError, numeric_interference_map(rb, spec_of("yaw:4", -1), CellRule::centre),
                 "cell");
    InterferenceSpec bad = spec_of("yaw:4", 0.5);
    bad.anchor_zone_m = 0;
    CHECK_THROWS(InputError, geometric_interference_map(rb, bad), "anchor zone");
    bad = spec_of("yaw:4", 0.5, 0);
    CHECK_THROWS(InputError, geometric_interference_map(rb, bad), "threads");
    CHECK_THROWS(InputError, pair_region(rb, 3, 3, Eigen::Matrix3d::Identity()), "cable pair");
    CHECK_THROWS(
        InputError,
        compare_maps(a, numeric_interference_map(rb, spec_of("yaw:4", 0.5), CellRule::centre)),
        "same size");
}

// -- exports -----------------------------------------------------------------------------------

void test_exports()
{
    const Robot rb = z12(0.2);
    // every triangle of the region mesh: the cables cross at its centroid
    std::vector<Eigen::Matrix3d> rots;
    for (int k = 0; k < 12; k++) {
        rots.push_back(Rz(-k_pi + 2 * k_pi * k / 12));
    }
    const Mesh m = region_mesh(rb, rots, rb.frame);
    CHECK(m.triangles.size() > 100);
    // region_mesh goes rotation by rotation, pair by pair: recompute each wedge's polygon
    int checked = 0, crossed = 0;
    for (const auto &R : rots) {
        for (int i = 0; i < 12; i++) {
            for (int j = i + 1; j < 12; j++) {
                const PairRegion pr = pair_region(rb, i, j, R);
                if (pr.kind != RegionKind::wedges) {
                    continue;
                }
                for (const Wedge *w : {&pr.plus, &pr.minus}) {
                    const auto poly = clip_wedge(*w, rb.frame);
                    if (poly.size() < 3) {
                        continue;
                    }
                    V3 c = V3::Zero();
                    for (const auto &p : poly) {
                        c += p / static_cast<double>(poly.size());
                        CHECK(rb.frame.contains(p + 1e-9 * (V3(0, 0, 1.5) - p)));
                    }
                    checked++;
                    crossed += cables_cross(rb, i, j, c, R, 1e-9);
                }
            }
        }
    }
    CHECK(checked > 20 && crossed == checked);

    // a plane that cuts the regions (near a corner): the midpoints of each section segment cross
    const auto polys = region_section(rb, OrientationSet::parse("yaw:72"), 0, -1.7, rb.frame);
    CHECK(polys.size() > 50);
    int mids = 0, ok = 0;
    for (const auto &p : polys) {
        CHECK(p.points.size() == 4);
        const Eigen::Vector2d mid = 0.5 * (p.points[0] + p.points[1]); // the section at yaw_lo
        const V3 r(-1.7, mid.x(), mid.y());
        mids++;
        ok += cables_cross(rb, p.i, p.j, r, Rz(p.yaw_lo), 1e-9);
    }
    CHECK(mids > 0 && ok == mids);
    CHECK(region_section(rb, OrientationSet::parse("yaw:72"), 1, 0.0, rb.frame)
              .empty()); // y = 0 misses them
    CHECK_THROWS(InputError, region_section(rb, OrientationSet::parse("yaw:4"), 3, 0.0, rb.frame),
                 "axis");

    // rays and a wedge inside a box
    Box b;
    b.min = V3(0, 0, 0);
    b.max = V3(1, 1, 1);
    const auto seg = clip_wedge({V3(-1, 0.5, 0.5), V3(1, 0, 0), V3::Zero()}, b);
    CHECK(seg.size() == 2 && (seg[0] - V3(0, 0.5, 0.5)).norm() < 1e-12 &&
          (seg[1] - V3(1, 0.5, 0.5)).norm() < 1e-12);
    CHECK(clip_wedge({V3(-1, 2, 0.5), V3(1, 0, 0), V3::Zero()}, b).empty());
    const auto quad = clip_wedge({V3(0.5, 0.5, 0.5), V3(1, 0, 0), V3(0, 1, 0)}, b);
    double area = 0;
    for (size_t k = 1; k + 1 < quad.size(); k++) {
        area += 0.5 * (quad[k] - quad[0]).cross(quad[k + 1] - quad[0]).norm();
    }
    CHECK(quad.size() == 4 && std::fabs(area - 0.25) < 1e-12);

    // boundary meshes
    std::vector<unsigned char> one(27, 0);
    one[13] = 1;
    const Mesh c1 = cell_boundary_mesh(one, Eigen::Vector3i(3, 3, 3), V3(0, 0, 0), 0.5);
    CHECK(c1.triangles.size() == 12 && c1.vertices.size() == 8 &&
          std::fabs(c1.volume() - 0.125) < 1e-12);
    one[14] = 1;
    const Mesh c2 = cell_boundary_mesh(one, Eigen::Vector3i(3, 3, 3), V3(0, 0, 0), 0.5);
    CHECK(c2.triangles.size() == 20 && std::fabs(c2.volume() - 0.25) < 1e-12);
    CHECK_THROWS(InputError, cell_boundary_mesh(one, Eigen::Vector3i(2, 3, 3), V3::Zero(), 0.5),
                 "size");
}

// -- the CLI -----------------------------------------------------------------------------------

using endless::test::slurp;
std::string temp_dir()
{
    return endless::test::temp_dir("intf");
}

int run_cli(const std::string &args, const std::string &err_file)
{
    const std::string cmd =
        std::string(ENDLESS_CLI) + " interference " + args + " >/dev/null 2>" + err_file;
    const int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void test_cli()
{
    const std::string dir = temp_dir();
    const std::string robot = dir + "/z12.json";
    save_robot(z12(0.2), robot);
    const std::string err = dir + "/stderr.txt";
    int rc = run_cli(
        robot + " --orientation yaw:24 --grid 0.25 --threads 2 -o " + dir + "/out --quiet", err);
    CHECK_MSG(rc == 0, "run exits 0: " + slurp(err));
    const std::string rep = slurp(dir + "/out/report.json");
    for (const char *key :
         {"\"pairs\"", "\"checked\": 66", "\"geometric\"", "\"numeric_cell\"", "\"agreement\"",
          "\"interference_free\"", "\"clearance_m\"", "\"timings\"", "\"settings\"", "\"yaw:24\"",
          "\"cable_clearance_in_workspace\""}) {
        CHECK_MSG(rep.find(key) != std::string::npos, std::string("report has ") + key);
    }
    for (const char *f :
         {"report.json", "interference.stl", "interference.ply", "free.stl", "free.ply",
          "regions.stl", "section-y0.json", "fig5-xz.svg", "fig5-xz.png", "fig5-xz-lateral.svg",
          "fig5-xz-lateral.png", "fig5-xy.svg", "fig5-xy.png", "regions.ply", "regions.svg",
          "regions.png"}) {
        CHECK_MSG(fs::exists(dir + "/out/" + f), std::string("wrote ") + f);
    }
    for (const auto &e : fs::directory_iterator(dir + "/out")) {
        CHECK_MSG(e.path().filename().string().find(".tmp") == std::string::npos,
                  "no temporary left");
    }

    const std::string out = " -o " + dir + "/bad";
    const std::vector<std::pair<std::string, std::string>> bad = {
        {dir + "/nope.json" + out, "nope.json"},
        {robot + " --grid 0.1x" + out, "--grid"},
        {robot + " --grid 0" + out, "cell size"},
        {robot + " --grid cell=0.1,box=0:0:0:1:1" + out, "box"},
        {robot + " --orientation yaw:0" + out, "orientation"},
        {robot + " --orientation tumble" + out, "orientation"},
        {robot + " --method lp" + out, "method"},
        {robot + " --threads 0" + out, "--threads"},
        {robot + " --anchor-zone -1" + out, "--anchor-zone"},
        {robot + " --diameter 0.5" + out, "--diameter"},
        {robot + " --region-yaw 0" + out, "--region-yaw"},
        {robot + " --fmin 20" + out, "fmin"},
        {robot + " --colour red" + out, "unknown option"},
        {robot, "expected -o"},
        {robot + " -o " + robot + "/sub", "not a directory"},
        {"-o " + dir + "/bad", "robot file"},
    };
    for (const auto &b : bad) {
        rc = run_cli(b.first, err);
        const std::string msg = slurp(err);
        const bool one_line =
            msg.rfind("endless interference: ", 0) == 0 && msg.find('\n') == msg.size() - 1;
        CHECK_MSG(rc == 2 && one_line && msg.find(b.second) != std::string::npos,
                  "'" + b.first + "': exit " + std::to_string(rc) + ", stderr '" + msg + "'");
        CHECK_MSG(!fs::exists(dir + "/bad"), "no output for '" + b.first + "'");
    }
    CHECK(run_cli("--help", err) == 0);
    fs::remove_all(dir);
}

// -- benchmark ---------------------------------------------------------------------------------

int bench(int threads)
{
    for (double hP : {0.2, 0.3}) {
        const Robot rb = z12(hP);
        const InterferenceSpec s = spec_of("yaw:360", 0.05, threads);
        const InterferenceMap g = geometric_interference_map(rb, s);
        const InterferenceMap nc = numeric_interference_map(rb, s, CellRule::centre);
        const InterferenceMap nx = numeric_interference_map(rb, s, CellRule::cell);
        std::printf(
            "bench Z12 h_P %.1f, 5 cm, yaw:360, %d thread(s): geometric %.2f s (%ld cells), "
            "numeric centre %.2f s (%ld), numeric cell %.2f s (%ld)\n",
            hP, threads, g.seconds, g.cells_set, nc.seconds, nc.cells_set, nx.seconds,
            nx.cells_set);
        CHECK(g.seconds <= 10 && nc.seconds <= 10 && nx.seconds <= 10);
    }
    return endless::test::finish();
}

// -- interference from the leave point (pulleys, docs/cable-model.md) -------------------------

// golden-section minimum of a convex function on [0, 1]
template <class F> double golden_min(F f)
{
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double a = 0, b = 1, c = b - g * (b - a), d = a + g * (b - a);
    double fc = f(c), fd = f(d);
    for (int k = 0; k < 80; ++k) {
        if (fc < fd) {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    return std::min({f(0.0), f(1.0), fc, fd});
}

// Over random poses of robots/z12-cable.json, every pair without a shared anchor: the
// segments from the platform anchors to the leave points of the core's pulley kinematics
// (endless_ik_f64, not the construction interference.cpp uses), their distance by nested
// golden-section search (|p(s) - q(t)| is convex in (s, t)); pair_interferes must switch
// exactly there (margins just below and above the distance minus d), and cables_cross too.
void test_leave_point()
{
    const Robot robot =
        endless::load_robot(std::string(ENDLESS_SOURCE_DIR) + "/robots/z12-cable.json");
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t data;
    CHECK(endless_data_init_f64(&model, &data, nullptr) == ENDLESS_OK);
    std::mt19937 rng(19);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int m = static_cast<int>(robot.cables.size());
    const double d = robot.cable_diameter_m;
    int pairs = 0, moved = 0;
    double worst = 0.0, shift_max = 0.0;
    for (int k = 0; k < 12; ++k) {
        const Eigen::Vector3d r(0.8 * u(rng), 0.8 * u(rng), 1.5 + 0.6 * u(rng));
        const Eigen::Matrix3d R = (Eigen::AngleAxisd(3.0 * u(rng), Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(0.1 * u(rng), Eigen::Vector3d::UnitY()))
                                      .toRotationMatrix();
        endless_pose_f64_t pose{};
        for (int a = 0; a < 3; ++a) {
            pose.r[a] = r[a];
            for (int b = 0; b < 3; ++b) {
                pose.R[3 * a + b] = R(a, b);
            }
        }
        CHECK(endless_ik_f64(&model, &pose, &data) == ENDLESS_OK);
        for (int i = 0; i < m; ++i) {
            for (int j = i + 1; j < m; ++j) {
                if (endless::shared_anchor(robot, i, j) != endless::AnchorShare::none) {
                    continue;
                }
                const Eigen::Vector3d pi = r + R * robot.cables[static_cast<size_t>(i)].platform;
                const Eigen::Vector3d pj = r + R * robot.cables[static_cast<size_t>(j)].platform;
                const Eigen::Vector3d qi(data.leave[i][0], data.leave[i][1], data.leave[i][2]);
                const Eigen::Vector3d qj(data.leave[j][0], data.leave[j][1], data.leave[j][2]);
                const double dist = golden_min([&](double s) {
                    const Eigen::Vector3d x = pi + s * (qi - pi);
                    return golden_min([&](double t) { return (x - pj - t * (qj - pj)).norm(); });
                });
                const double straight =
                    endless::segment_distance(pi, robot.cables[static_cast<size_t>(i)].base, pj,
                                              robot.cables[static_cast<size_t>(j)].base);
                shift_max = std::max(shift_max, std::fabs(straight - dist));
                moved += std::fabs(straight - dist) > 1e-5;
                const bool below =
                    endless::pair_interferes(robot, i, j, r, R, 0.1, dist - d - 1e-6);
                const bool above =
                    endless::pair_interferes(robot, i, j, r, R, 0.1, dist - d + 1e-6);
                CHECK_MSG(!below && above, "pair " + std::to_string(i) + "-" + std::to_string(j) +
                                               " switches at the leave-point distance " +
                                               std::to_string(dist));
                CHECK(!endless::cables_cross(robot, i, j, r, R, dist - 1e-6) &&
                      endless::cables_cross(robot, i, j, r, R, dist + 1e-6));
                worst = std::max(
                    worst,
                    std::fabs(
                        endless::segment_distance(
                            pi,
                            endless::cable_leave_point(robot.cables[static_cast<size_t>(i)], pi),
                            pj,
                            endless::cable_leave_point(robot.cables[static_cast<size_t>(j)], pj)) -
                        dist));
                pairs++;
            }
        }
    }
    std::printf("    leave point: %d pairs, |distance - search| <= %.1e m; the pulleys move %d "
                "distances, by up to %.1f mm from the base-anchor segments\n",
                pairs, worst, moved, 1e3 * shift_max);
    CHECK(worst < 1e-7);
    CHECK_MSG(moved > pairs / 4, "the leave point matters for many pairs");
}

} // namespace

int main(int argc, char **argv)
{
    if (argc > 1 && std::string(argv[1]) == "--bench") {
        return bench(argc > 2 ? std::atoi(argv[2]) : 2);
    }
    using endless::test::run;
    if (!endless::test::select_cases(argc, argv)) {
        return 2;
    }
    const auto t0 = std::chrono::steady_clock::now();
    run("segment_distance", test_segment_distance);
    run("arcs", test_arcs);
    run("crossing_pair", test_crossing_pair);
    run("shared_anchors", test_shared_anchors);
    run("parallel_pairs", test_parallel_pairs);
    run("free_box8", test_free_box8);
    run("free_z12_hp02", test_free_z12_hp02);
    run("free_z9", test_free_z9);
    run("free_z12_hp03", test_free_z12_hp03);
    run("agreement_z12", test_agreement_z12);
    run("agreement_cube8", test_agreement_cube8);
    run("threads_and_rules", test_threads_and_rules);
    run("exports", test_exports);
    run("leave_point", test_leave_point);
    run("cli", test_cli);
    std::printf("test_interference: %.1f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return endless::test::finish();
}
