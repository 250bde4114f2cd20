// Workspace analysis: meshes, the hull method, the grid, outputs and `endless workspace`.
// Reference figures: ../shared/reference/README.md ("Exact reference on a grid" and the
// WireLib hull table). Printed lines starting with "ref:" are the comparisons the docs quote.
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

#include "check.hpp"
#include "endless/forces.h"
#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/output.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"
#include "endless/kinematics.h"

using namespace endless;
namespace fs = std::filesystem;

namespace
{

Robot z12(double f_max)
{
    ZParams p;
    p.f_max = f_max;
    return make_z12(p);
}

WorkspaceSpec spec_of(Method m, const std::string &orientations, int threads = 1)
{
    WorkspaceSpec s;
    s.method = m;
    s.orientations = OrientationSet::parse(orientations);
    s.threads = threads;
    return s;
}

// The reference grid: cell 0.2 m over the frame [-2, 2] x [-2, 2] x [0, 3], yaw:24, w = 0.
GridSpec reference_grid()
{
    GridSpec g;
    g.cell = 0.2;
    return g;
}

Mesh unit_cube()
{
    Mesh m;
    for (int k = 0; k < 8; k++) {
        m.vertices.emplace_back(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    }
    // two triangles per face, counter-clockwise from outside
    const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                          {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (const auto &t : f) {
        m.triangles.emplace_back(t[0], t[1], t[2]);
    }
    return m;
}

bool near(double a, double b, double tol)
{
    return std::fabs(a - b) <= tol;
}

std::string fmt(const char *f, double a, double b = 0, double c = 0, double d = 0)
{
    char buf[256];
    std::snprintf(buf, sizeof buf, f, a, b, c, d);
    return buf;
}

// -- meshes ---------------------------------------------------------------------------------

void test_mesh_volume()
{
    Mesh cube = unit_cube();
    CHECK(near(cube.volume(), 1.0, 1e-12));
    for (auto &v : cube.vertices) {
        v = 2.0 * v + Eigen::Vector3d(-5, 3, 7); // volume is translation invariant
    }
    CHECK(near(cube.volume(), 8.0, 1e-9));
    Box b = cube.bbox();
    CHECK(b.min.isApprox(Eigen::Vector3d(-5, 3, 7)) && b.max.isApprox(Eigen::Vector3d(-3, 5, 9)));
    for (auto &t : cube.triangles) {
        std::swap(t[1], t[2]); // inside out: negative
    }
    CHECK(near(cube.volume(), -8.0, 1e-9));

    Mesh oct = unit_sphere_mesh(0); // octahedron |x| + |y| + |z| <= 1
    CHECK(oct.vertices.size() == 6 && oct.triangles.size() == 8);
    CHECK(near(oct.volume(), 4.0 / 3.0, 1e-12));
    CHECK(Mesh{}.volume() == 0.0 && Mesh{}.bbox().volume() == 0.0);
}

void test_sphere_subdivision()
{
    const size_t expect_v[] = {6, 18, 66, 258, 1026};
    double last = 0;
    for (int d = 0; d <= 4; d++) {
        Mesh s = unit_sphere_mesh(d);
        CHECK_MSG(s.vertices.size() == expect_v[d],
                  fmt("depth %g: %g vertices", d, double(s.vertices.size())));
        CHECK(s.triangles.size() == size_t(8) << (2 * d));
        double worst = 0;
        for (const auto &v : s.vertices) {
            worst = std::max(worst, std::fabs(v.norm() - 1.0));
        }
        CHECK(worst < 1e-12);
        // closed and consistently oriented: every directed edge once, its reverse once
        std::vector<std::pair<int, int>> edges;
        for (const auto &t : s.triangles) {
            for (int k = 0; k < 3; k++) {
                edges.emplace_back(t[k], t[(k + 1) % 3]);
            }
        }
        std::sort(edges.begin(), edges.end());
        bool manifold = std::adjacent_find(edges.begin(), edges.end()) == edges.end();
        for (const auto &e : edges) {
            manifold = manifold && std::binary_search(edges.begin(), edges.end(),
                                                      std::make_pair(e.second, e.first));
        }
        CHECK_MSG(manifold, fmt("depth %g: closed, oriented", d));
        const double v = s.volume();
        CHECK(v > last && v < 4.0 / 3.0 * M_PI); // inscribed: grows towards the sphere
        last = v;
    }
    CHECK(near(last, 4.0 / 3.0 * M_PI, 0.02 * 4.0 / 3.0 * M_PI));
    CHECK(unit_sphere_mesh(3).vertices.size() == 258);
    CHECK(unit_sphere_mesh(4).vertices.size() == 1026);
    CHECK_THROWS(InputError, unit_sphere_mesh(-1), "depth");
    CHECK_THROWS(InputError, unit_sphere_mesh(11), "depth");
}

// -- orientations and criteria --------------------------------------------------------------

void test_orientation_handling()
{
    const Robot robot = z12(10);
    PoseEvaluator ev(robot, Method::icf);
    WorkspaceSpec total = spec_of(Method::icf, "yaw:24");
    WorkspaceSpec incl = total;
    incl.criterion = Criterion::inclusion;
    int n_total = 0, n_incl = 0, agree = 0, n = 0;
    for (double x = -1.5; x <= 1.5; x += 0.25) {
        for (double z = 0.25; z <= 2.8; z += 0.25) {
            const Eigen::Vector3d r(x, 0.3 * x, z);
            bool all = true, any = false;
            for (const auto &o : total.orientations.items) {
                const bool ok = ev.evaluate(r, o.R(), Wrench::Zero()).feasible;
                all = all && ok;
                any = any || ok;
            }
            const bool t = position_in_workspace(ev, r, total);
            const bool i = position_in_workspace(ev, r, incl);
            agree += (t == all) && (i == any);
            n_total += t;
            n_incl += i;
            n++;
        }
    }
    CHECK_MSG(agree == n, fmt("criteria agree with the plain loops at %g of %g points", agree, n));
    CHECK(n_total > 0 && n_total < n_incl);

    // one orientation: both criteria are the same test; yaw:1 is phi = -pi, not the identity
    WorkspaceSpec one = spec_of(Method::icf, "rpy:0,0,0.7");
    WorkspaceSpec one_i = one;
    one_i.criterion = Criterion::inclusion;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    CHECK(OrientationSet::parse("rpy:0,0,0.7").items[0].R().isApprox(R, 1e-14));
    CHECK(near(OrientationSet::parse("yaw:1").items[0].yaw, -M_PI, 1e-15));
    CHECK(OrientationSet::parse("yaw:24").items.size() == 24);
    int same = 0, m = 0;
    for (double x = -1.5; x <= 1.5; x += 0.5) {
        const Eigen::Vector3d r(x, -0.2, 1.2);
        same += position_in_workspace(ev, r, one) == position_in_workspace(ev, r, one_i);
        same += position_in_workspace(ev, r, one) == ev.evaluate(r, R, Wrench::Zero()).feasible;
        m += 2;
    }
    CHECK(same == m);

    WorkspaceSpec empty = total;
    empty.orientations.items.clear();
    CHECK_THROWS(InputError, position_in_workspace(ev, Eigen::Vector3d(0, 0, 1.5), empty), "empty");

    // grid: total-orientation cells are a subset of inclusion cells, and of constant-orientation
    // ones
    GridSpec g;
    g.cell = 0.4;
    const WorkspaceResult gt = grid_workspace(robot, total, g);
    const WorkspaceResult gi = grid_workspace(robot, incl, g);
    const WorkspaceResult gc = grid_workspace(robot, spec_of(Method::icf, "constant"), g);
    bool subset = gt.grid.size() == gi.grid.size() && gt.grid.size() == gc.grid.size();
    for (size_t k = 0; subset && k < gt.grid.size(); k++) {
        subset = !gt.grid[k] || (gi.grid[k] && gc.grid[k]);
    }
    CHECK(subset);
    CHECK(gt.volume_m3 < gi.volume_m3 && gt.volume_m3 < gc.volume_m3);

    // hull: inclusion border beyond the total one
    HullSpec h;
    h.depth = 1;
    h.tolerance = 1e-3;
    const WorkspaceResult ht = hull_workspace(robot, total, h);
    const WorkspaceResult hi = hull_workspace(robot, incl, h);
    CHECK(ht.volume_m3 > 0 && ht.volume_m3 < hi.volume_m3);
    std::printf("orientations: grid 0.4 m total %.3f, inclusion %.3f, constant %.3f m^3; hull "
                "depth 1 total %.3f, inclusion %.3f m^3\n",
                gt.volume_m3, gi.volume_m3, gc.volume_m3, ht.volume_m3, hi.volume_m3);
}

// -- grid against the exact reference -------------------------------------------------------

// Every ICF-accepted (cell, orientation) of the grid passes the C core's independent check:
// bounds exactly and |A^T f + w| <= 1e-6.
long verify_icf_cells(const Robot &robot, const WorkspaceResult &res, const WorkspaceSpec &spec)
{
    PoseEvaluator ev(robot, Method::icf);
    const endless_model_f64_t model = robot.model();
    endless_data_f64_t data;
    endless_data_init_f64(&model, &data, nullptr);
    long bad = 0;
    for (const auto &r : res.points) {
        for (const auto &o : spec.orientations.items) {
            const Eigen::Matrix3d R = o.R();
            const PoseResult pr = ev.evaluate(r, R, Wrench::Zero());
            endless_pose_f64_t pose;
            for (int k = 0; k < 3; k++) {
                pose.r[k] = r[k];
                for (int j = 0; j < 3; j++) {
                    pose.R[3 * k + j] = R(k, j);
                }
            }
            const double w[6] = {0, 0, 0, 0, 0, 0};
            if (!pr.feasible || pr.forces.size() != model.m ||
                endless_ik_f64(&model, &pose, &data) != ENDLESS_OK ||
                endless_fd_verify_f64(&model, &data, w, pr.forces.data(), 1e-6, nullptr) !=
                    ENDLESS_OK) {
                bad++;
            }
        }
    }
    return bad;
}

bool exact_available(const Robot &robot)
{
    try {
        PoseEvaluator ev(robot, Method::exact);
        (void)ev.evaluate(Eigen::Vector3d(0, 0, 1.5), Eigen::Matrix3d::Identity(), Wrench::Zero());
        return true;
    } catch (const std::exception &) {
        return false;
    }
}

// The nearest grid warm-starts ICF along each position's walk over the orientations
// (PoseEvaluator::feasible_warm): its cells must be those of the cold verdict of every
// (cell, orientation), PoseEvaluator::feasible, in a plain loop, for both criteria.
void test_grid_nearest_warm()
{
    const Robot robot = z12(10);
    PoseEvaluator ev(robot, Method::nearest);
    for (Criterion c : {Criterion::total, Criterion::inclusion}) {
        WorkspaceSpec spec = spec_of(Method::nearest, "yaw:36", 2);
        spec.criterion = c;
        GridSpec g = reference_grid();
#ifdef ENDLESS_TEST_SANITIZED
        g.cell = 0.4; // the sanitizer build: 750 cells instead of 6000
#endif
        const WorkspaceResult res = grid_workspace(robot, spec, g);
        long agree = 0, in = 0;
        const Eigen::Vector3i n = res.grid_dims;
        for (int k = 0; k < n.z(); k++) {
            for (int j = 0; j < n.y(); j++) {
                for (int i = 0; i < n.x(); i++) {
                    const Eigen::Vector3d r =
                        res.grid_spec.box.min +
                        res.grid_spec.cell * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
                    bool all = true, any = false;
                    for (const auto &o : spec.orientations.items) {
                        const bool ok = ev.feasible(r, o.R(), Wrench::Zero());
                        all = all && ok;
                        any = any || ok;
                    }
                    const bool want = c == Criterion::total ? all : any;
                    const size_t idx = static_cast<size_t>(i + n.x() * (j + n.y() * k));
                    agree += (res.grid[idx] != 0) == want;
                    in += want;
                }
            }
        }
        CHECK_MSG(agree == static_cast<long>(res.grid.size()),
                  fmt("nearest grid: %g of %g cells as the plain loop", agree, res.grid.size()));
        CHECK(in > static_cast<long>(res.grid.size()) / 12);
    }
}

void test_grid_reference()
{
    struct Ref {
        double f_max, exact, icf, cf;
    };
    const Ref refs[] = {{10, 8.352, 8.160, 0.480}, {100, 25.952, 21.472, 2.752}};
    for (const Ref &ref : refs) {
        const Robot robot = z12(ref.f_max);
        const WorkspaceSpec icf = spec_of(Method::icf, "yaw:24", 2);
        const WorkspaceSpec cf = spec_of(Method::cf, "yaw:24", 2);
        const WorkspaceResult ri = grid_workspace(robot, icf, reference_grid());
        const WorkspaceResult rc = grid_workspace(robot, cf, reference_grid());
        CHECK(ri.grid_dims == Eigen::Vector3i(20, 20, 15) && ri.grid.size() == 6000);
        CHECK(ri.points.size() == size_t(ri.feasible_points));
        CHECK(near(ri.volume_m3, ri.feasible_points * 0.008, 1e-12));
        // the boundary faces enclose exactly the in-cells
        CHECK_MSG(near(ri.mesh.volume(), ri.volume_m3, 1e-9),
                  fmt("boundary mesh volume %g, cells %g", ri.mesh.volume(), ri.volume_m3));
        CHECK(near(rc.mesh.volume(), rc.volume_m3, 1e-9));
        bool cf_in_icf = true;
        for (size_t k = 0; k < ri.grid.size(); k++) {
            cf_in_icf = cf_in_icf && (!rc.grid[k] || ri.grid[k]);
        }
        CHECK_MSG(cf_in_icf && rc.volume_m3 <= ri.volume_m3, "CF cells are ICF cells");
        const long bad = verify_icf_cells(robot, ri, icf);
        CHECK_MSG(bad == 0, fmt("f_max %g: %g ICF-accepted poses fail endless_fd_verify_f64",
                                ref.f_max, bad));
        std::printf(
            "ref: grid 0.2 m yaw:24 f_max %g: ICF %.3f m^3 (reference %.3f, %+.2f %%), CF %.3f m^3 "
            "(reference %.3f); %.3f s / %.3f s on 2 threads\n",
            ref.f_max, ri.volume_m3, ref.icf, 100 * (ri.volume_m3 / ref.icf - 1), rc.volume_m3,
            ref.cf, ri.seconds, rc.seconds);
        // CF is unique: the same cells. The core's ICF gives up when a reduced system loses
        // rank; the reference's rank-checked ICF keeps a few more cells (measured: 998 vs 1020
        // cells at f_max 10, 2649 vs 2684 at 100; every cell the exact method accepts and the
        // core's ICF rejects fails on a rank loss, or at f_max 100 also on too few cables):
        // assert at most 3 % below the reference, never above.
        CHECK_MSG(near(rc.volume_m3, ref.cf, 1e-9),
                  fmt("CF %g vs reference %g", rc.volume_m3, ref.cf));
        CHECK_MSG(ri.volume_m3 <= ref.icf + 1e-9 && ri.volume_m3 >= 0.97 * ref.icf,
                  fmt("ICF %g vs reference %g", ri.volume_m3, ref.icf));

        if (!exact_available(robot)) {
            std::printf(
                "ref: exact method not available: acceptance test (exact %.3f m^3) skipped\n",
                ref.exact);
            continue;
        }
#ifdef ENDLESS_TEST_SANITIZED
        if (ref.f_max > 10) { // about 1 s in Release, minutes in the sanitizer build
            std::printf("ref: exact f_max %g skipped in the sanitizer build\n", ref.f_max);
            continue;
        }
#endif
        const WorkspaceSpec ex = spec_of(Method::exact, "yaw:24", 2);
        const WorkspaceResult re = grid_workspace(robot, ex, reference_grid());
        bool icf_in_exact = true;
        for (size_t k = 0; k < ri.grid.size(); k++) {
            icf_in_exact = icf_in_exact && (!ri.grid[k] || re.grid[k]);
        }
        CHECK_MSG(icf_in_exact, "every ICF cell is an exact cell");
        CHECK_MSG(near(re.volume_m3, ref.exact, 0.005 * ref.exact),
                  fmt("f_max %g: exact %g m^3, reference %g m^3 (0.5 %%)", ref.f_max, re.volume_m3,
                      ref.exact));
        std::printf(
            "ref: grid 0.2 m yaw:24 f_max %g: exact %.3f m^3 (reference %.3f, %+.2f %%), %.2f s\n",
            ref.f_max, re.volume_m3, ref.exact, 100 * (re.volume_m3 / ref.exact - 1), re.seconds);
    }
}

// -- hull ------------------------------------------------------------------------------------

void test_hull_reference()
{
    const Robot robot = z12(10);
    HullSpec h; // depth 3, tol 1e-4, centre (0, 0, 1.5)
    const WorkspaceSpec cf = spec_of(Method::cf, "yaw:36");
    const WorkspaceSpec icf = spec_of(Method::icf, "yaw:36");
    const WorkspaceResult rc = hull_workspace(robot, cf, h);
    const WorkspaceResult ri = hull_workspace(robot, icf, h);
    CHECK(rc.mesh.vertices.size() == 258 && rc.mesh.triangles.size() == 512);
    CHECK(rc.feasible_points == 258 && rc.method_used == "hull");
    CHECK(near(ri.volume_m3, ri.mesh.volume(), 1e-12));
    CHECK_MSG(rc.volume_m3 > 0 && rc.volume_m3 < ri.volume_m3, "hull: CF < ICF");
    std::printf(
        "ref: hull depth 3 yaw:36 tol 1e-4 f_max 10: CF %.3f m^3 (WireLib 0.429), ICF %.3f m^3 "
        "(WireLib 7.654); %.3f s / %.3f s, %ld / %ld evaluations\n",
        rc.volume_m3, ri.volume_m3, rc.seconds, ri.seconds, rc.evaluations, ri.evaluations);
    // loose: the same method, and WireLib's ICF accepts some poses ours rejects
    CHECK(near(rc.volume_m3, 0.429, 0.05 * 0.429));
    CHECK(near(ri.volume_m3, 7.654, 0.05 * 7.654));

    // every vertex is a tested workspace position; two tolerance steps further out is not,
    // except where the ray ends at the frame box. CF's region is monotone along the rays, so
    // that holds at every vertex; ICF's total-orientation region flickers near its border
    // (rank losses of the reduced system at isolated poses), so a ray may stop at a gap.
    auto border = [&](const WorkspaceResult &res, const WorkspaceSpec &s, int &in, int &out) {
        PoseEvaluator ev(robot, s.method);
        in = out = 0;
        for (const auto &v : res.mesh.vertices) {
            in += position_in_workspace(ev, v, s);
            const Eigen::Vector3d further = v + 2 * h.tolerance * (v - h.center).normalized();
            out += !robot.frame.contains(further) || !position_in_workspace(ev, further, s);
        }
    };
    int in = 0, out = 0;
    border(rc, cf, in, out);
    CHECK_MSG(in == 258 && out == 258,
              fmt("CF: %g of 258 vertices in, %g with the outside 2 tol further", in, out));
    border(ri, icf, in, out);
    CHECK_MSG(in == 258 && out >= 0.9 * 258,
              fmt("ICF: %g of 258 vertices in, %g with the outside 2 tol further", in, out));
    CHECK(ri.bbox.min.z() >= robot.frame.min.z() && ri.bbox.max.z() <= robot.frame.max.z());

    // bad settings and a centre outside the workspace
    HullSpec bad = h;
    bad.center = Eigen::Vector3d(1.9, 1.9, 0.1);
    CHECK_THROWS(InputError, hull_workspace(robot, cf, bad), "is not in the workspace");
    bad.center = Eigen::Vector3d(0, 0, 5);
    CHECK_THROWS(InputError, hull_workspace(robot, cf, bad), "outside the frame box");
    bad = h;
    bad.tolerance = 0;
    CHECK_THROWS(InputError, hull_workspace(robot, cf, bad), "tolerance");
    WorkspaceSpec zero_threads = cf;
    zero_threads.threads = 0;
    CHECK_THROWS(InputError, hull_workspace(robot, zero_threads, h), "threads");

    // a search radius instead of the frame box
    HullSpec ball = h;
    ball.depth = 2;
    ball.max_radius = 0.05;
    const WorkspaceResult rb = hull_workspace(robot, icf, ball);
    CHECK(near(rb.volume_m3, unit_sphere_mesh(2).volume() * 0.05 * 0.05 * 0.05, 1e-12));
}

// -- threads -----------------------------------------------------------------------------------

void test_threads()
{
    const Robot robot = z12(100);
    GridSpec g = reference_grid();
    g.cell = 0.25;
    const WorkspaceResult g1 = grid_workspace(robot, spec_of(Method::icf, "yaw:12", 1), g);
    const WorkspaceResult g2 = grid_workspace(robot, spec_of(Method::icf, "yaw:12", 2), g);
    const WorkspaceResult g3 = grid_workspace(robot, spec_of(Method::icf, "yaw:12", 3), g);
    CHECK(g1.grid == g2.grid && g1.grid == g3.grid && g1.volume_m3 == g3.volume_m3);
    CHECK(g1.points == g2.points && g1.mesh.triangles == g2.mesh.triangles);
    CHECK(g1.threads == 1 && g2.threads == 2 && g3.threads == 3);
    GridSpec ne = g;
    ne.early_exit = false;
    const WorkspaceResult gn = grid_workspace(robot, spec_of(Method::icf, "yaw:12", 2), ne);
    CHECK(gn.grid == g1.grid && gn.evaluations > g1.evaluations);
    CHECK(gn.evaluations == 12L * long(gn.grid.size()));

    HullSpec h;
    h.depth = 2;
    const WorkspaceResult h1 = hull_workspace(robot, spec_of(Method::icf, "yaw:36", 1), h);
    const WorkspaceResult h2 = hull_workspace(robot, spec_of(Method::icf, "yaw:36", 2), h);
    CHECK(h1.mesh.vertices == h2.mesh.vertices && h1.volume_m3 == h2.volume_m3);

    // a wrench box: feasible for every vertex implies feasible for its corners alone
    WorkspaceSpec box = spec_of(Method::icf, "yaw:12", 2);
    box.wrenches.lo << -1, -1, -2, 0, 0, 0;
    box.wrenches.hi << 1, 1, 0, 0, 0, 0;
    const WorkspaceResult gb = grid_workspace(robot, box, g);
    bool subset = true;
    for (size_t k = 0; k < gb.grid.size(); k++) {
        subset = subset && (!gb.grid[k] || g1.grid[k]);
    }
    CHECK(subset && gb.volume_m3 < g1.volume_m3 && gb.volume_m3 > 0);
    WorkspaceSpec wrong = box;
    wrong.wrenches.lo[0] = 2;
    CHECK_THROWS(InputError, grid_workspace(robot, wrong, g), "lo <= hi");
    GridSpec tiny = g;
    tiny.box.min = Eigen::Vector3d(0, 0, 0);
    tiny.box.max = Eigen::Vector3d(0.1, 1, 1);
    CHECK_THROWS(InputError, grid_workspace(robot, box, tiny), "one cell");
}

// -- files -------------------------------------------------------------------------------------

using endless::test::slurp;
std::string temp_dir()
{
    return endless::test::temp_dir("ws");
}

void test_outputs()
{
    const std::string dir = temp_dir();
    Mesh cube = unit_cube();
    write_stl(dir + "/c.stl", cube, "cube");
    const std::string stl = slurp(dir + "/c.stl");
    CHECK(stl.size() == 84 + 50 * 12 && stl.compare(0, 5, "solid") != 0);
    uint32_t n = 0;
    std::memcpy(&n, stl.data() + 80, 4);
    CHECK(n == 12);
    float first[12];
    std::memcpy(first, stl.data() + 84, sizeof first); // normal, then three vertices
    CHECK(first[2] == -1.0f && first[3] == 0.0f);      // triangle (0, 2, 1) on z = 0 faces down

    write_ply(dir + "/c.ply", cube);
    const std::string ply = slurp(dir + "/c.ply");
    CHECK(ply.find("element vertex 8\n") != std::string::npos &&
          ply.find("element face 12\n") != std::string::npos &&
          ply.find("\n3 0 2 1\n") != std::string::npos);

    write_points_csv(dir + "/p.csv", {{0.1, -0.2, 1.5}, {1, 2, 3}});
    CHECK(slurp(dir + "/p.csv") == "x_m,y_m,z_m\n0.1,-0.2,1.5\n1,2,3\n");

    Mesh broken = cube;
    broken.triangles.emplace_back(0, 1, 99);
    CHECK_THROWS(Error, write_stl(dir + "/b.stl", broken, "x"), "triangle index");
    CHECK(!fs::exists(dir + "/b.stl"));
    CHECK_THROWS(Error, write_points_csv(dir + "/missing/p.csv", {}), "missing/p.csv");

    const Robot robot = z12(10);
    WorkspaceSpec s = spec_of(Method::cf, "yaw:12");
    GridSpec g;
    g.cell = 0.5;
    const WorkspaceResult r = grid_workspace(robot, s, g);
    const std::string js = workspace_report_json(robot, s, r);
    for (const char *key :
         {"\"robot\"", "\"endless-z12\"", "\"method\": \"cf\"", "\"yaw:12\"", "\"count\": 12",
          "\"criterion\": \"total\"", "\"wrench_set\"", "\"grid\"", "\"cell_m\": 0.5",
          "\"volume_m3\"", "\"bbox\"", "\"poses_tested\"", "\"evaluations\"", "\"feasible_points\"",
          "\"dykstra_nonconverged\"", "\"seconds\"", "\"cpu_seconds\"", "\"threads\": 1",
          "\"peak_rss_kb\""}) {
        CHECK_MSG(js.find(key) != std::string::npos, std::string("report has ") + key);
    }
    fs::remove_all(dir);
}

// -- the CLI -----------------------------------------------------------------------------------

int run_cli(const std::string &args, const std::string &err_file)
{
    const std::string cmd =
        std::string(ENDLESS_CLI) + " workspace " + args + " >/dev/null 2>" + err_file;
    const int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void test_cli()
{
    const std::string dir = temp_dir();
    const std::string robot = dir + "/z12.json";
    save_robot(z12(10), robot);
    const std::string err = dir + "/stderr.txt";

    // hull: report, STL and PLY
    int rc = run_cli(robot +
                         " --orientation yaw:36 --method cf --hull depth=3,tol=1e-4,center=0:0:1.5 "
                         "--threads 2 -o " +
                         dir + "/hull --quiet",
                     err);
    CHECK_MSG(rc == 0, "hull run exits 0: " + slurp(err));
    const std::string rep = slurp(dir + "/hull/report.json");
    CHECK(rep.find("\"workspace\": \"hull\"") != std::string::npos &&
          rep.find("\"vertices\": 258") != std::string::npos &&
          rep.find("\"threads\": 2") != std::string::npos);
    CHECK(fs::file_size(dir + "/hull/mesh.stl") == 84 + 50 * 512);
    CHECK(slurp(dir + "/hull/mesh.ply").find("element vertex 258") != std::string::npos);
    CHECK(!fs::exists(dir + "/hull/points.csv"));

    // grid with force overrides, a wrench and a nested output directory
    rc = run_cli(robot +
                     " --orientation yaw:12 --method icf --fmax 100 --grid cell=0.5 "
                     "--wrench 0,0,-1,0,0,0 -o " +
                     dir + "/a/b/grid",
                 err);
    CHECK_MSG(rc == 0, "grid run exits 0: " + slurp(err));
    const std::string csv = slurp(dir + "/a/b/grid/points.csv");
    CHECK(csv.compare(0, 12, "x_m,y_m,z_m\n") == 0 && csv.size() > 20);
    const std::string grep = slurp(dir + "/a/b/grid/report.json");
    CHECK(grep.find("\"f_max_n\": 100.0") != std::string::npos &&
          grep.find("-1.0") != std::string::npos);
    for (const char *f : {"report.json", "mesh.stl", "mesh.ply", "points.csv"}) {
        CHECK(fs::exists(dir + "/a/b/grid/" + f));
    }
    for (const auto &e : fs::directory_iterator(dir + "/a/b/grid")) {
        CHECK_MSG(e.path().filename().string().find(".tmp") == std::string::npos,
                  "no temporary left");
    }

    // --certify: the three-valued map, one byte per cell, counts as in the report
    rc = run_cli(robot + " --certify --grid 0.5 --orientation yaw:36 -o " + dir + "/cert --quiet",
                 err);
    CHECK_MSG(rc == 0, "certified run exits 0: " + slurp(err));
    const std::string tri = slurp(dir + "/cert/certified.u8");
    const std::string crep = slurp(dir + "/cert/report.json");
    CHECK_MSG(tri.size() == 8 * 8 * 6, "certified.u8: one byte per cell");
    const long n_out = std::count(tri.begin(), tri.end(), '\0');
    CHECK_MSG(crep.find("\"outside_cells\": " + std::to_string(n_out)) != std::string::npos &&
                  crep.find("\"full_turn\": true") != std::string::npos,
              "report counts the outside cells: " + crep);
    long rows = -1;
    for (char ch : slurp(dir + "/cert/witnesses.csv")) {
        rows += ch == '\n' ? 1 : 0;
    }
    CHECK_MSG(rows == n_out, "one witness per outside cell");

    // bad input: exit 2, one line "endless workspace: ...", no output directory
    const std::string out = " -o " + dir + "/bad";
    const std::string ok = robot + " --hull depth=2";
    const std::vector<std::pair<std::string, std::string>> bad = {
        {robot + " --hull depth=2 --method lp" + out, "unknown method"},
        {robot + " --hull depth=2 --orientation yaw:0" + out, "orientation"},
        {robot + " --hull depth=2 --orientation spin:3" + out, "orientation"},
        {robot + " --hull depth=x" + out, "depth"},
        {robot + " --hull depth=2,tol=0" + out, "tol"},
        {robot + " --hull depth=2,center=0:0" + out, "center"},
        {robot + " --hull depth=2,colour=red" + out, "unknown key"},
        {robot + " --grid 0.1x" + out, "--grid"},
        {robot + " --grid -0.1" + out, "cell size"},
        {robot + " --grid 0.2 --hull depth=2" + out, "exclude"},
        {robot + out, "expected --hull"},
        {dir + "/nope.json --hull depth=2" + out, "nope.json"},
        {ok + " --threads 0" + out, "--threads"},
        {ok + " --threads two" + out, "--threads"},
        {ok + " --fmax abc" + out, "--fmax"},
        {ok + " --fmin 20" + out, "fmin"},
        {ok + " --criterion some" + out, "--criterion"},
        {ok + " --wrench 1,2,3" + out, "--wrench"},
        {ok + " --wrench-box 0,0,0,0,0,0:1,1,1,1,1" + out, "--wrench-box"},
        {ok + " --wrench-box 1,0,0,0,0,0:0,0,0,0,0,0" + out, "LO <= HI"},
        {ok + " --dykstra-tol -1" + out, "--dykstra-tol"},
        {ok + " --frobnicate" + out, "unknown option"},
        {ok, "expected -o"},
        {ok + " -o " + robot + "/sub", "not a directory"},
        {robot + " --hull depth=2,center=1.9:1.9:0.1" + out, "not in the workspace"},
        {robot + " --hull depth=2,center=0:0:9" + out, "outside the frame box"},
        {ok + " --certify" + out, "--certify needs --grid"},
        {robot + " --grid 0.5 --certify --method exact" + out, "does not apply to --certify"},
        {robot + " --grid 0.5 --certify-evals 10" + out, "applies to --certify only"},
        {robot + " --grid 0.5 --certify --certify-depth 11" + out, "--certify-depth"},
        {robot + " --grid 0.5 --certify --orientation rpy:0.1,0,0 --criterion total" + out,
         "does not apply"},
        {robot + " --grid 0.5 --certify --orientation range:roll=0:0.1:2" + out,
         "varies roll or pitch"},
        {"--hull depth=2" + out, "robot file"},
    };
    for (const auto &b : bad) {
        rc = run_cli(b.first, err);
        const std::string msg = slurp(err);
        const bool one_line =
            msg.rfind("endless workspace: ", 0) == 0 && msg.find('\n') == msg.size() - 1;
        CHECK_MSG(rc == 2 && one_line && msg.find(b.second) != std::string::npos,
                  "'" + b.first + "': exit " + std::to_string(rc) + ", stderr '" + msg + "'");
        CHECK_MSG(!fs::exists(dir + "/bad"), "no output for '" + b.first + "'");
    }
    rc = run_cli("--help", err);
    CHECK(rc == 0);
    fs::remove_all(dir);
}

} // namespace

int main()
{
    using endless::test::run;
    const auto t0 = std::chrono::steady_clock::now();
    run("mesh_volume", test_mesh_volume);
    run("sphere_subdivision", test_sphere_subdivision);
    run("orientation_handling", test_orientation_handling);
    run("grid_reference", test_grid_reference);
    run("grid_nearest_warm", test_grid_nearest_warm);
    run("hull_reference", test_hull_reference);
    run("threads", test_threads);
    run("outputs", test_outputs);
    run("cli", test_cli);
    std::printf("test_workspace: %.1f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return endless::test::finish();
}
