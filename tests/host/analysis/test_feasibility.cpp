// Force distribution methods of the host (feasibility.cpp) against an LP (GLPK simplex):
//   - hyperplane shifting (capacity margin) and the exact method agree with the LP on every
//     random pose except those within 1e-7 of the border of the available wrench set;
//   - CF-feasible is a subset of ICF-feasible, ICF- and Dykstra-feasible of exact-feasible;
//   - every force vector any method returns passes the core's verify (bounds exactly,
//     |A^T f + w|_inf <= 1e-6);
//   - the fast facet enumeration matches a brute-force one (FullPivLU kernel per subset);
//   - a wrench box infeasible although its centre is feasible, ICF's rank-5 poses of Z12, a
//     rank-deficient robot, the paper's Fig. 3 pose, a clearly infeasible wrench;
//   - Dykstra's kernels (AVX, fixed-size, general) are bit-identical to the plain loops;
//   - nearest (the core's semi-smooth Newton) agrees with the LP on random poses of Z12,
//     cube8 and a tilted cube8 with gravity (border |t*| < 1e-6 N not judged), its forces
//     verify and equal converged Dykstra's within 1e-6 N; it keeps every cell of the exact
//     method on the 0.2 m / 24-yaw grid; its forces are continuous along turns;
//   - certified maps (certify.hpp): shift_bound holds against the support function and the
//     capacity margin at random poses of random regions (and small steps: finite
//     differences); force_certificate's corrected forces balance the wrench and stay within
//     their bounds on the same regions; 100 000 random poses in certified-inside cells are
//     LP-feasible and 100 000
//     in the witness regions of certified-outside cells are LP-infeasible.
// Prints agreement counts and the time per evaluation of each method (docs/feasibility.md).
#include <glpk.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "check.hpp"
#include "endless/forces.h"
#include "endless/host/certify.hpp"
#include "endless/host/error.hpp"
#include "endless/host/feasibility.hpp"
#include "endless/host/orientation.hpp"
#include "endless/host/robot.hpp"
#include "endless/host/workspace.hpp"

using namespace endless;
using Clock = std::chrono::steady_clock;

namespace
{

constexpr double kBorder = 1e-7; // |capacity margin| below this: a border pose, not judged
constexpr double kLpTol = 1e-9;  // LP: feasible when the force margin t* >= -kLpTol [N]

double seconds_since(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The structure matrix A^T (6 x m) and the core's data at a pose, for independent checks.
struct Pose {
    endless_model_f64_t model;
    endless_data_f64_t data;
    explicit Pose(const Robot &robot) : model(robot.model())
    {
        if (endless_data_init_f64(&model, &data, nullptr) != ENDLESS_OK) {
            throw std::runtime_error("data_init");
        }
    }
    bool at(const Eigen::Vector3d &r, const Eigen::Matrix3d &R)
    {
        endless_pose_f64_t p;
        for (int k = 0; k < 3; k++) {
            p.r[k] = r[k];
            for (int j = 0; j < 3; j++) {
                p.R[3 * k + j] = R(k, j);
            }
        }
        return endless_ik_f64(&model, &p, &data) == ENDLESS_OK;
    }
    Eigen::MatrixXd AT() const
    {
        Eigen::MatrixXd M(6, model.m);
        for (int a = 0; a < 6; a++) {
            for (int i = 0; i < model.m; i++) {
                M(a, i) = data.at[a][i];
            }
        }
        return M;
    }
    // bounds exactly, |A^T f + w|_inf <= 1e-6
    bool verifies(const Eigen::VectorXd &f, const Wrench &w) const
    {
        if (f.size() != model.m) {
            return false;
        }
        return endless_fd_verify_f64(&model, &data, w.data(), f.data(), 1e-6, nullptr) ==
               ENDLESS_OK;
    }
};

// LP: maximise t subject to A^T f = -w, f_min + t <= f <= f_max - t. t* >= 0 iff -w is in
// the available wrench set; its sign agrees with the capacity margin's (both 0 on the border).
class Lp
{
  public:
    explicit Lp(int m) : m_(m)
    {
        lp_ = glp_create_prob();
        glp_set_obj_dir(lp_, GLP_MAX);
        glp_add_rows(lp_, 6 + 2 * m);
        glp_add_cols(lp_, m + 1);
        for (int i = 1; i <= m; i++) {
            glp_set_col_bnds(lp_, i, GLP_FR, 0.0, 0.0);
        }
        glp_set_obj_coef(lp_, m + 1, 1.0);
        for (int i = 0; i < m; i++) {
            int ind[3] = {0, i + 1, m + 1};
            double lo_row[3] = {0, 1.0, -1.0}, hi_row[3] = {0, 1.0, 1.0};
            glp_set_mat_row(lp_, 7 + i, 2, ind, lo_row);
            glp_set_mat_row(lp_, 7 + m + i, 2, ind, hi_row);
        }
        glp_init_smcp(&parm_);
        parm_.msg_lev = GLP_MSG_OFF;
    }
    ~Lp() { glp_delete_prob(lp_); }
    Lp(const Lp &) = delete;
    Lp &operator=(const Lp &) = delete;

    // returns false when GLPK fails (then t is NaN)
    bool solve(const Eigen::MatrixXd &AT, const Eigen::VectorXd &lo, const Eigen::VectorXd &hi,
               const Wrench &w, double &t)
    {
        std::vector<int> ind(m_ + 1);
        std::vector<double> val(m_ + 1);
        for (int a = 0; a < 6; a++) {
            for (int i = 0; i < m_; i++) {
                ind[i + 1] = i + 1;
                val[i + 1] = AT(a, i);
            }
            glp_set_mat_row(lp_, 1 + a, m_, ind.data(), val.data());
            glp_set_row_bnds(lp_, 1 + a, GLP_FX, -w[a], -w[a]);
        }
        double band = 1e300;
        for (int i = 0; i < m_; i++) {
            glp_set_row_bnds(lp_, 7 + i, GLP_LO, lo[i], 0.0);
            glp_set_row_bnds(lp_, 7 + m_ + i, GLP_UP, 0.0, hi[i]);
            band = std::min(band, 0.5 * (hi[i] - lo[i]));
        }
        // t >= -1e4 keeps the LP bounded below for a rank-deficient A^T as well
        glp_set_col_bnds(lp_, m_ + 1, GLP_DB, -1e4, band);
        glp_std_basis(lp_);
        t = std::nan("");
        if (glp_simplex(lp_, &parm_) != 0) {
            return false;
        }
        const int st = glp_get_status(lp_);
        if (st != GLP_OPT) {
            return false;
        }
        t = glp_get_obj_val(lp_);
        return true;
    }

  private:
    int m_;
    glp_prob *lp_;
    glp_smcp parm_;
};

// Brute-force hyperplane shifting: for every 5-subset, its normal from a FullPivLU kernel.
double brute_margin(const Eigen::MatrixXd &AT, const Eigen::VectorXd &lo, const Eigen::VectorXd &hi,
                    const Wrench &w)
{
    const int m = int(AT.cols());
    const Eigen::VectorXd mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    const Eigen::VectorXd g = AT * mid + w;
    double best = 1e300;
    std::vector<int> idx = {0, 1, 2, 3, 4};
    while (true) {
        Eigen::Matrix<double, 5, 6> S;
        for (int k = 0; k < 5; k++) {
            S.row(k) = AT.col(idx[k]).transpose();
        }
        Eigen::FullPivLU<Eigen::Matrix<double, 5, 6>> lu(S);
        lu.setThreshold(1e-10);
        if (lu.rank() == 5) {
            Eigen::Matrix<double, 6, 1> c = lu.kernel().col(0);
            c.normalize();
            const Eigen::VectorXd s = AT.transpose() * c;
            best = std::min(best, s.cwiseAbs().dot(half) - std::fabs(c.dot(g)));
        }
        int k = 4;
        while (k >= 0 && idx[k] == m - 5 + k) {
            k--;
        }
        if (k < 0) {
            break;
        }
        idx[k]++;
        for (int j = k + 1; j < 5; j++) {
            idx[j] = idx[j - 1] + 1;
        }
    }
    return best;
}

struct Timer {
    double seconds = 0;
    long calls = 0;
    double us() const { return calls ? 1e6 * seconds / double(calls) : 0.0; }
};

struct CaseStats {
    long poses = 0, lp_feasible = 0, border = 0, agree_margin = 0, agree_exact = 0;
    long disagree = 0, cf = 0, icf = 0, dyk = 0, exact = 0, dyk_miss = 0, dyk_nonconv = 0;
    long hyperplane = 0, exact_no_forces = 0, lp_fail = 0;
    long dyk_iter_feasible = 0, dyk_iter_infeasible = 0, dyk_max_iter = 0;
    double dyk_miss_margin = 0; // largest capacity margin of a pose Dykstra misses
    Timer t_cf, t_icf, t_dyk, t_exact, t_exact_hp, t_exact_nf, t_margin, t_lp;
};

template <class F> auto timed(Timer &t, F &&f)
{
    const auto t0 = Clock::now();
    auto r = f();
    t.seconds += seconds_since(t0);
    t.calls++;
    return r;
}

// Random poses of one robot and force range: position in the frame box shrunk by 0.1 m,
// yaw in [-pi, pi), roll and pitch within +-tilt for every other pose, a zero wrench for
// every other pose and otherwise a random one of up to 0.15 f_max (N) and 0.03 f_max (N m).
void random_case(const char *name, const Robot &robot, int n, double tilt, uint64_t seed)
{
    CaseStats cs;
    PoseEvaluator cf(robot, Method::cf), icf(robot, Method::icf), dyk(robot, Method::dykstra),
        ex(robot, Method::exact);
    ExactOptions no_forces;
    no_forces.forces = false;
    PoseEvaluator exnf(robot, Method::exact, DykstraOptions{}, no_forces);
    Pose pose(robot);
    const int m = int(robot.cables.size());
    Eigen::VectorXd lo(m), hi(m);
    for (int i = 0; i < m; i++) {
        lo[i] = robot.cables[i].f_min;
        hi[i] = robot.cables[i].f_max;
    }
    const double fmax = hi.maxCoeff();
    Lp lp(m);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const Eigen::Vector3d bmin = robot.frame.min + Eigen::Vector3d::Constant(0.1);
    const Eigen::Vector3d bmax = robot.frame.max - Eigen::Vector3d::Constant(0.1);
    long printed = 0;
    for (int k = 0; k < n; k++) {
        Eigen::Vector3d r;
        for (int a = 0; a < 3; a++) {
            r[a] = bmin[a] + (bmax[a] - bmin[a]) * u01(rng);
        }
        Orientation o;
        o.yaw = -M_PI + 2 * M_PI * u01(rng);
        if (k % 2 == 1) {
            o.roll = tilt * (2 * u01(rng) - 1);
            o.pitch = tilt * (2 * u01(rng) - 1);
        }
        const Eigen::Matrix3d R = o.R();
        Wrench w = Wrench::Zero();
        if ((k / 2) % 2 == 1) {
            for (int a = 0; a < 3; a++) {
                w[a] = 0.15 * fmax * (2 * u01(rng) - 1);
            }
            for (int a = 3; a < 6; a++) {
                w[a] = 0.03 * fmax * (2 * u01(rng) - 1);
            }
        }
        if (!pose.at(r, R)) {
            continue; // a zero-length cable: not a useful sample
        }
        cs.poses++;

        const PoseResult rcf = timed(cs.t_cf, [&] { return cf.evaluate(r, R, w); });
        const PoseResult ricf = timed(cs.t_icf, [&] { return icf.evaluate(r, R, w); });
        const PoseResult rdyk = timed(cs.t_dyk, [&] { return dyk.evaluate(r, R, w); });
        const long hp_before = ex.exact_hyperplane();
        const auto t0 = Clock::now();
        const PoseResult rex = ex.evaluate(r, R, w);
        const double dt = seconds_since(t0);
        cs.t_exact.seconds += dt;
        cs.t_exact.calls++;
        if (ex.exact_hyperplane() != hp_before) {
            cs.t_exact_hp.seconds += dt;
            cs.t_exact_hp.calls++;
        }
        const auto t1 = Clock::now();
        const PoseResult rnf = exnf.evaluate(r, R, w);
        if (!ricf.feasible) {
            cs.t_exact_nf.seconds += seconds_since(t1);
            cs.t_exact_nf.calls++;
        }
        CHECK(rnf.feasible == rex.feasible && (!rnf.has_margin || rnf.margin == rex.margin));
        const double margin = timed(cs.t_margin, [&] { return ex.capacity_margin(r, R, w); });
        double t = 0;
        const Eigen::MatrixXd AT = pose.AT();
        const bool lp_ok = timed(cs.t_lp, [&] { return lp.solve(AT, lo, hi, w, t); });
        if (!lp_ok) {
            cs.lp_fail++;
            continue;
        }
        const bool lp_feasible = t >= -kLpTol;
        cs.lp_feasible += lp_feasible;
        cs.cf += rcf.feasible;
        cs.icf += ricf.feasible;
        cs.dyk += rdyk.feasible;
        cs.exact += rex.feasible;
        cs.dyk_nonconv += !rdyk.converged;
        (rdyk.feasible ? cs.dyk_iter_feasible : cs.dyk_iter_infeasible) += rdyk.iterations;
        if (rdyk.converged) {
            cs.dyk_max_iter = std::max<long>(cs.dyk_max_iter, rdyk.iterations);
        }
        if (rex.feasible && !rdyk.feasible) {
            cs.dyk_miss++;
            cs.dyk_miss_margin = std::max(cs.dyk_miss_margin, margin);
        }
        if (rex.has_margin && !ricf.feasible) {
            cs.hyperplane++;
            cs.exact_no_forces += rex.feasible && rex.forces.size() == 0;
        }

        // subsets (exact's ICF shortcut makes ICF within exact by construction; the margin
        // checks the hyperplane test independently)
        CHECK_MSG(!rcf.feasible || ricf.feasible, std::string(name) + ": CF feasible, ICF not");
        CHECK_MSG(!ricf.feasible || rex.feasible, std::string(name) + ": ICF feasible, exact not");
        CHECK_MSG(!ricf.feasible || margin > -kBorder,
                  std::string(name) + ": ICF feasible, margin " + std::to_string(margin));
        CHECK_MSG(!rdyk.feasible || rex.feasible || margin > -1e-6,
                  std::string(name) + ": Dykstra feasible, exact not");
        for (const PoseResult *pr : {&rcf, &ricf, &rdyk, &rex}) {
            if (pr->feasible && pr->forces.size() > 0) {
                CHECK_MSG(pose.verifies(pr->forces, w),
                          std::string(name) + ": forces do not verify");
            }
            if (!pr->feasible) {
                CHECK(pr->forces.size() == 0);
            }
        }
        CHECK(!rex.has_margin || rex.feasible == (rex.margin >= 0.0));

        if (std::fabs(margin) < kBorder) {
            cs.border++;
            continue;
        }
        const bool agree_m = (margin > 0) == lp_feasible;
        const bool agree_e = rex.feasible == lp_feasible;
        cs.agree_margin += agree_m;
        cs.agree_exact += agree_e;
        if (!agree_m || !agree_e) {
            cs.disagree++;
            if (printed++ < 10) {
                std::fprintf(stderr,
                             "%s: disagreement at r = (%.17g, %.17g, %.17g) rpy = (%.17g, %.17g, "
                             "%.17g): margin %.3g, exact %d, LP t* %.3g\n",
                             name, r[0], r[1], r[2], o.roll, o.pitch, o.yaw, margin, rex.feasible,
                             t);
            }
        }
    }
    CHECK_MSG(cs.disagree == 0, std::string(name) + ": exact and LP disagree");
    CHECK_MSG(cs.lp_fail == 0, std::string(name) + ": GLPK failed");
    CHECK(cs.dyk_nonconv == dyk.dykstra_nonconverged());
    std::printf("%s: %ld poses; LP feasible %ld; border (|margin| < 1e-7) %ld; margin agrees "
                "with LP %ld, exact agrees %ld, disagree %ld, LP failures %ld\n",
                name, cs.poses, cs.lp_feasible, cs.border, cs.agree_margin, cs.agree_exact,
                cs.disagree, cs.lp_fail);
    std::printf("%s: feasible cf %ld, icf %ld, dykstra %ld, exact %ld; dykstra misses %ld "
                "exact-feasible poses, non-converged %ld; exact by facets %ld (feasible without "
                "forces %ld)\n",
                name, cs.cf, cs.icf, cs.dyk, cs.exact, cs.dyk_miss, cs.dyk_nonconv, cs.hyperplane,
                cs.exact_no_forces);
    std::printf("%s: dykstra iterations: mean %.0f when feasible, %.0f when infeasible, largest "
                "converged %ld; largest margin of a miss %.3g\n",
                name, double(cs.dyk_iter_feasible) / double(std::max(1L, cs.dyk)),
                double(cs.dyk_iter_infeasible) / double(std::max(1L, cs.poses - cs.dyk)),
                cs.dyk_max_iter, cs.dyk_miss_margin);
    std::printf("%s: us per evaluation: cf %.2f, icf %.2f, dykstra %.1f, exact %.2f (when ICF "
                "fails %.1f, %.1f without the force search), capacity_margin %.1f, GLPK LP %.1f\n",
                name, cs.t_cf.us(), cs.t_icf.us(), cs.t_dyk.us(), cs.t_exact.us(),
                cs.t_exact_hp.us(), cs.t_exact_nf.us(), cs.t_margin.us(), cs.t_lp.us());
}

Robot z12(double fmax)
{
    ZParams p;
    p.f_min = 1.0;
    p.f_max = fmax;
    return make_z12(p);
}

Eigen::Matrix3d yaw(double phi)
{
    Orientation o;
    o.yaw = phi;
    return o.R();
}

// Fast facet enumeration equals the brute-force one.
void brute_force_case()
{
    const Robot robots[] = {z12(10), z12(100), make_cube8(1, 10)};
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst = 0;
    int n = 0;
    for (const Robot &robot : robots) {
        PoseEvaluator ev(robot, Method::exact);
        Pose pose(robot);
        const int m = int(robot.cables.size());
        Eigen::VectorXd lo(m), hi(m);
        for (int i = 0; i < m; i++) {
            lo[i] = robot.cables[i].f_min;
            hi[i] = robot.cables[i].f_max;
        }
        for (int k = 0; k < 60; k++) {
            const Eigen::Vector3d r(1.5 * u(rng), 1.5 * u(rng), 1.5 + 1.2 * u(rng));
            Orientation o;
            o.yaw = M_PI * u(rng);
            o.roll = 0.2 * u(rng);
            const Eigen::Matrix3d R = o.R();
            Wrench w = Wrench::Zero();
            if (k % 2) {
                w << u(rng), u(rng), u(rng), 0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng);
            }
            if (!pose.at(r, R)) {
                continue;
            }
            const double fast = ev.capacity_margin(r, R, w);
            const double ref = brute_margin(pose.AT(), lo, hi, w);
            const double err = std::fabs(fast - ref) / (1.0 + std::fabs(ref));
            worst = std::max(worst, err);
            CHECK_MSG(err < 1e-9, "fast margin " + std::to_string(fast) + " vs brute force " +
                                      std::to_string(ref));
            n++;
        }
    }
    std::printf("brute-force facet enumeration: %d poses, worst relative margin difference %.2g\n",
                n, worst);
}

// A box of wrenches (+-0.5 N on fx, fy) that is infeasible although its centre is feasible:
// the first random pose of Z12 where that happens.
void wrench_box_case()
{
    const Robot robot = z12(10);
    PoseEvaluator ex(robot, Method::exact), icf(robot, Method::icf), dyk(robot, Method::dykstra);
    Pose pose(robot);
    Lp lp(12);
    Eigen::VectorXd lo = Eigen::VectorXd::Constant(12, 1.0),
                    hi = Eigen::VectorXd::Constant(12, 10.0);
    WrenchSet box;
    box.lo << -0.5, -0.5, 0, 0, 0, 0;
    box.hi << 0.5, 0.5, 0, 0, 0, 0;
    CHECK(box.vertices().size() == 4);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    bool found = false;
    for (int k = 0; k < 100000 && !found; k++) {
        const Eigen::Vector3d r(1.9 * u(rng), 1.9 * u(rng), 1.5 + 1.4 * u(rng));
        const Eigen::Matrix3d R = yaw(M_PI * u(rng));
        const PoseResult centre = ex.evaluate(r, R, WrenchSet::single(Wrench::Zero()));
        if (!centre.feasible) {
            continue;
        }
        const PoseResult rb = ex.evaluate(r, R, box);
        if (rb.feasible) {
            continue;
        }
        found = true;
        std::printf("wrench box: centre feasible, box +-0.5 N infeasible at r = (%.3f, %.3f, %.3f) "
                    "(random pose %d), margin of the failing vertex %.3g\n",
                    r[0], r[1], r[2], k, rb.margin);
        CHECK(rb.has_margin && rb.margin < 0);
        CHECK(!icf.evaluate(r, R, box).feasible);
        CHECK(!dyk.evaluate(r, R, box).feasible);
        pose.at(r, R);
        double t;
        CHECK(lp.solve(pose.AT(), lo, hi, Wrench::Zero(), t) && t >= 0);
        int lp_infeasible = 0;
        for (const Wrench &w : box.vertices()) {
            CHECK(lp.solve(pose.AT(), lo, hi, w, t));
            lp_infeasible += t < 0;
        }
        CHECK(lp_infeasible >= 1);
    }
    CHECK_MSG(found, "no pose with a feasible centre and an infeasible wrench box");
    // a box around a deep interior pose is feasible, margin the smallest over the vertices
    const Eigen::Vector3d r0(0, 0, 1.5);
    const Eigen::Matrix3d R = yaw(0.3);
    PoseEvaluator exm(robot, Method::exact, DykstraOptions{}, ExactOptions{true});
    const PoseResult rb = exm.evaluate(r0, R, box);
    CHECK(rb.feasible && rb.has_margin && rb.margin > 0);
    double mn = 1e300;
    for (const Wrench &w : box.vertices()) {
        mn = std::min(mn, exm.capacity_margin(r0, R, w));
    }
    CHECK(std::fabs(mn - rb.margin) < 1e-12);
}

// ICF's rank-5 poses of Z12 (clamps cables 1-4, the only ones with a moment about z;
// tests/common/test_forces.c) and a robot without cables 1-4 (rank 5 everywhere).
void rank_case()
{
    const struct {
        double fmax, x, y, z, yaw;
    } cases[] = {
        {100.0, 0.51055916216965036, 0.80980339063425877, 0.24131672067273396, 0.24483686777572711},
        {10.0, 0.66286409777668354, 0.18808399677764953, 0.50565494684369272, -2.8847954032897816},
        {100.0, 1.1832774337236205, -0.44487026941939489, 0.27207365376427073, -1.6516100110559886},
    };
    for (const auto &c : cases) {
        const Robot robot = z12(c.fmax);
        Pose pose(robot);
        const Eigen::Vector3d r(c.x, c.y, c.z);
        const Eigen::Matrix3d R = yaw(c.yaw);
        CHECK(pose.at(r, R));
        double f[ENDLESS_MAX_CABLES];
        endless_fd_info_f64_t info;
        CHECK(endless_fd_icf_f64(&pose.model, &pose.data, nullptr, nullptr, f, &info) ==
              ENDLESS_E_INFEASIBLE);
        CHECK(info.reason == ENDLESS_FD_RANK);
        PoseEvaluator ex(robot, Method::exact), dyk(robot, Method::dykstra);
        const PoseResult re = ex.evaluate(r, R, Wrench::Zero());
        Lp lp(12);
        double t;
        CHECK(lp.solve(pose.AT(), Eigen::VectorXd::Constant(12, 1.0),
                       Eigen::VectorXd::Constant(12, c.fmax), Wrench::Zero(), t));
        CHECK(re.has_margin);
        CHECK(re.feasible == (t >= 0));
        if (re.forces.size()) {
            CHECK(pose.verifies(re.forces, Wrench::Zero()));
        }
        const PoseResult rd = dyk.evaluate(r, R, Wrench::Zero());
        CHECK(!rd.feasible || re.feasible);
        std::printf("ICF rank-5 pose (f_max %g): exact %s, margin %.3g, LP t* %.3g, dykstra %s "
                    "(%d iterations)\n",
                    c.fmax, re.feasible ? "feasible" : "infeasible", re.margin, t,
                    rd.feasible ? "feasible" : "infeasible", rd.iterations);
    }

    // Z12 without cables 1-4: no cable has a moment about z, rank(A^T) = 5 at every pose
    Robot r8 = z12(10);
    r8.cables.erase(r8.cables.begin(), r8.cables.begin() + 4);
    PoseEvaluator ex(r8, Method::exact), dyk(r8, Method::dykstra), icf(r8, Method::icf);
    const Eigen::Vector3d r(0.1, -0.2, 1.2);
    const PoseResult re = ex.evaluate(r, yaw(0.2), Wrench::Zero());
    CHECK(!re.feasible && re.has_margin && re.forces.size() == 0);
    CHECK(std::fabs(re.margin) < 1e-9); // w = 0 lies in the range of A^T: distance 0
    CHECK(!dyk.evaluate(r, yaw(0.2), Wrench::Zero()).feasible);
    CHECK(!icf.evaluate(r, yaw(0.2), Wrench::Zero()).feasible);
    Wrench mz = Wrench::Zero();
    mz[5] = 0.25;
    const double mg = ex.capacity_margin(r, yaw(0.2), mz);
    CHECK(std::fabs(mg + 0.25) < 1e-9); // minus the distance to the range: the z moment
    std::printf("rank-5 robot (Z12 without cables 1-4): exact infeasible, margin %.3g for w = 0, "
                "%.3g for m_z = 0.25 N m\n",
                re.margin, mg);
}

// Hand cases: the paper's Fig. 3 (every yaw at (0, 0, 1.5) feasible with f in [1, 10]); a
// wrench far beyond what the cables can pull: the LP is infeasible by a clear margin and so
// is the facet test; the support inequality holds in random directions for an inside point.
void hand_cases()
{
    const Robot robot = z12(10);
    PoseEvaluator ex(robot, Method::exact, DykstraOptions{}, ExactOptions{true});
    PoseEvaluator dyk(robot, Method::dykstra);
    Pose pose(robot);
    Lp lp(12);
    const Eigen::VectorXd lo = Eigen::VectorXd::Constant(12, 1.0),
                          hi = Eigen::VectorXd::Constant(12, 10.0);
    const Eigen::Vector3d c(0, 0, 1.5);
    int ok = 0, dyk_ok = 0;
    for (int k = 0; k < 36; k++) {
        const Eigen::Matrix3d R = yaw(-M_PI + 2 * M_PI * k / 36);
        const PoseResult re = ex.evaluate(c, R, Wrench::Zero());
        ok += re.feasible && re.has_margin && re.margin > 0 && re.forces.size() == 12;
        dyk_ok += dyk.evaluate(c, R, Wrench::Zero()).feasible;
    }
    CHECK(ok == 36);
    CHECK(dyk_ok == 36);

    // 12 cables of at most 10 N cannot balance 1000 N along z: the force along z that the
    // cables can make is at most sum f_max |u_z| <= 120 N
    Wrench big = Wrench::Zero();
    big[2] = 1000.0;
    const Eigen::Matrix3d R = yaw(0.0);
    pose.at(c, R);
    double t;
    CHECK(lp.solve(pose.AT(), lo, hi, big, t) && t < -1.0);
    const PoseResult rb = ex.evaluate(c, R, big);
    CHECK(!rb.feasible && rb.has_margin && rb.margin < -1.0);
    std::printf("hand case: 1000 N along z at (0, 0, 1.5): margin %.4g, LP t* %.4g\n", rb.margin,
                t);

    // inside point: for every unit direction d, h_Z(d) - d^T(-w) >= margin
    Wrench w;
    w << 0.5, -0.3, 0.8, 0.05, -0.02, 0.01;
    const double mg = ex.capacity_margin(c, R, w);
    CHECK(mg > 0);
    const Eigen::MatrixXd AT = pose.AT();
    const Eigen::VectorXd mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> nd;
    double tightest = 1e300;
    for (int k = 0; k < 20000; k++) {
        Eigen::Matrix<double, 6, 1> d;
        for (int a = 0; a < 6; a++) {
            d[a] = nd(rng);
        }
        d.normalize();
        const double h = d.dot(AT * mid) + (AT.transpose() * d).cwiseAbs().dot(half);
        tightest = std::min(tightest, h - d.dot(-w));
    }
    CHECK(tightest >= mg - 1e-12);
    // and the point pushed by 1.01 x margin along ... every direction stays LP-feasible
    // within the margin: a ball of radius 0.99 margin around -w is inside
    int inside = 0;
    for (int k = 0; k < 200; k++) {
        Wrench d;
        for (int a = 0; a < 6; a++) {
            d[a] = nd(rng);
        }
        d.normalize();
        CHECK(lp.solve(AT, lo, hi, w + 0.99 * mg * d, t));
        inside += t >= 0;
    }
    CHECK(inside == 200);
    std::printf("hand case: margin %.4g, tightest support gap over 20000 directions %.4g\n", mg,
                tightest);
}

void options_case()
{
    const Robot robot = z12(10);
    DykstraOptions bad;
    bad.tolerance = 0;
    CHECK_THROWS(InputError, PoseEvaluator(robot, Method::dykstra, bad), "tolerance");
    bad = DykstraOptions{};
    bad.max_iterations = 0;
    CHECK_THROWS(InputError, PoseEvaluator(robot, Method::dykstra, bad), "iteration");
    ExactOptions eo;
    eo.force_iterations = 0;
    CHECK_THROWS(InputError, PoseEvaluator(robot, Method::exact, DykstraOptions{}, eo),
                 "iteration");
    // a cap of 1 iteration cannot converge away from the centre: reported and counted
    DykstraOptions one;
    one.max_iterations = 1;
    PoseEvaluator dyk(robot, Method::dykstra, one);
    const PoseResult r = dyk.evaluate(Eigen::Vector3d(1.2, 0.9, 2.1), yaw(0.7), Wrench::Zero());
    CHECK(!r.feasible && !r.converged && r.iterations == 1);
    CHECK(dyk.dykstra_nonconverged() == 1);
    // non-finite wrench: infeasible, NaN margin
    PoseEvaluator ex(robot, Method::exact);
    Wrench nanw = Wrench::Zero();
    nanw[0] = std::nan("");
    CHECK(!ex.evaluate(Eigen::Vector3d(0, 0, 1.5), yaw(0), nanw).feasible);
    CHECK(std::isnan(ex.capacity_margin(Eigen::Vector3d(0, 0, 1.5), yaw(0), nanw)));
    CHECK(std::fabs(capacity_margin(robot, Eigen::Vector3d(0, 0, 1.5), yaw(0), Wrench::Zero()) -
                    ex.capacity_margin(Eigen::Vector3d(0, 0, 1.5), yaw(0), Wrench::Zero())) == 0);
}

// The plain-loop Dykstra (the formulation before the fixed-size kernels, feasibility.cpp): the
// same projections, tests and summation order, written out independently on the core's A^T.
struct RefDykstra {
    bool feasible = false, converged = false;
    int iterations = 0;
    Eigen::VectorXd forces;
};

RefDykstra reference_dykstra(const Pose &p, const Robot &robot, const Wrench &w, int cap)
{
    const int m = p.model.m;
    const Eigen::MatrixXd AT = p.AT();
    RefDykstra out;
    Eigen::Matrix<double, 6, 6> gram;
    for (int a = 0; a < 6; a++) {
        for (int b = a; b < 6; b++) {
            double sum = 0.0;
            for (int i = 0; i < m; i++) {
                sum += AT(a, i) * AT(b, i);
            }
            gram(a, b) = gram(b, a) = sum;
        }
    }
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(gram);
    Eigen::MatrixXd xt(6, m); // (A^T A)^-1 A^T, column by column like factor()
    for (int i = 0; i < m; i++) {
        Eigen::Matrix<double, 6, 1> col = AT.col(i);
        llt.solveInPlace(col);
        xt.col(i) = col;
    }
    std::vector<double> lo(m), hi(m), mid(m), half(m), x(m), q(m, 0.0), d(m);
    for (int i = 0; i < m; i++) {
        lo[i] = robot.cables[i].f_min;
        hi[i] = robot.cables[i].f_max;
        mid[i] = 0.5 * (lo[i] + hi[i]);
        half[i] = 0.5 * (hi[i] - lo[i]);
        x[i] = mid[i];
    }
    double change = 1e300;
    for (int it = 0;; it++) {
        double r[6], resid = 0.0;
        for (int a = 0; a < 6; a++) {
            double sum = w[a];
            for (int i = 0; i < m; i++) {
                sum += AT(a, i) * x[i];
            }
            r[a] = sum;
            resid = std::max(resid, std::fabs(sum));
        }
        if ((change < 1e-6 && resid <= 1e-6) || resid == 0.0) {
            out.converged = true;
            out.forces = Eigen::Map<const Eigen::VectorXd>(x.data(), m);
            out.feasible = p.verifies(out.forces, w);
            return out;
        }
        if (it == cap) {
            return out;
        }
        out.iterations = it + 1;
        for (int i = 0; i < m; i++) {
            d[i] = xt(0, i) * r[0];
        }
        for (int a = 1; a < 6; a++) {
            for (int i = 0; i < m; i++) {
                d[i] += xt(a, i) * r[a];
            }
        }
        if ((it & 7) == 7) {
            double off = 0.0, off_abs = 0.0, support = 0.0;
            for (int i = 0; i < m; i++) {
                off += d[i] * (mid[i] - x[i] + d[i]);
                off_abs += std::fabs(d[i]) * (std::fabs(mid[i] - x[i]) + std::fabs(d[i]));
                support += std::fabs(d[i]) * half[i];
            }
            if (std::fabs(off) - support > 1e-9 * (support + off_abs)) {
                out.converged = true;
                return out;
            }
        }
        change = 0.0;
        for (int i = 0; i < m; i++) {
            const double z = x[i] - d[i] + q[i];
            const double xn = std::min(std::max(z, lo[i]), hi[i]);
            q[i] = z - xn;
            change = std::max(change, std::fabs(xn - x[i]));
            x[i] = xn;
        }
    }
}

// The kernels, AVX (8 and 12 cables, on processors with AVX), portable fixed-size (8 and 12)
// and general (here 9 and 10 cables), give bit-identical iterates to the plain loops: the same
// verdict, iteration count and forces on random poses, feasible, infeasible and capped ones (so the
// speed-up changes no result).
void kernel_case()
{
    Robot z10 = z12(10);
    z10.cables.erase(z10.cables.begin() + 10, z10.cables.end());
    const struct {
        const char *name;
        Robot robot;
    } robots[] = {{"z12 [1,10]", z12(10)},
                  {"z12 [1,100]", z12(100)},
                  {"cube8 [1,10]", make_cube8(1, 10)},
                  {"z9", make_z9({})},
                  {"z12 without cables 11-12", z10}};
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(-1, 1);
    for (const auto &c : robots) {
        const int cap = 2000;
        DykstraOptions opt;
        opt.max_iterations = cap;
        PoseEvaluator dyk(c.robot, Method::dykstra, opt);
        Pose p(c.robot);
        int counts[3] = {0, 0, 0}; // feasible, proved infeasible, capped
        for (int k = 0; k < 400; k++) {
            const Eigen::Vector3d r(1.6 * u(rng), 1.6 * u(rng), 1.5 + 1.2 * u(rng));
            const Eigen::Matrix3d R = yaw(M_PI * u(rng));
            Wrench w = Wrench::Zero();
            if (k % 2) {
                w[2] = -5.0 * (1 + u(rng));
            }
            if (!p.at(r, R)) {
                continue;
            }
            const PoseResult got = dyk.evaluate(r, R, w);
            if (Eigen::FullPivLU<Eigen::MatrixXd>(p.AT()).rank() < 6) {
                continue; // the library's rank test decides these, not the iteration
            }
            const RefDykstra ref = reference_dykstra(p, c.robot, w, cap);
            CHECK_MSG(got.feasible == ref.feasible && got.converged == ref.converged &&
                          got.iterations == ref.iterations,
                      std::string(c.name) + ": kernel and plain loops differ at pose " +
                          std::to_string(k));
            if (got.feasible && ref.feasible) {
                CHECK_MSG(got.forces == ref.forces, std::string(c.name) +
                                                        ": forces not bit-identical at pose " +
                                                        std::to_string(k));
            }
            counts[ref.feasible ? 0 : ref.converged ? 1 : 2]++;
        }
        std::printf("kernel %s: %d feasible, %d proved infeasible, %d capped, all identical\n",
                    c.name, counts[0], counts[1], counts[2]);
        CHECK(counts[0] > 0 && counts[1] > 0);
    }
}

// Time per call, best of 5 rounds over the same poses (robust against a loaded machine):
// 300 random Z12 poses (f in [1, 100], w = 0) on which ICF fails.
void timing_case()
{
    const Robot robot = z12(100);
    PoseEvaluator icf(robot, Method::icf), dyk(robot, Method::dykstra), ex(robot, Method::exact);
    ExactOptions no_forces;
    no_forces.forces = false;
    PoseEvaluator exnf(robot, Method::exact, DykstraOptions{}, no_forces);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<std::pair<Eigen::Vector3d, Eigen::Matrix3d>> poses;
    while (poses.size() < 300) {
        const Eigen::Vector3d r(1.9 * u(rng), 1.9 * u(rng), 1.5 + 1.4 * u(rng));
        const Eigen::Matrix3d R = yaw(M_PI * u(rng));
        if (!icf.evaluate(r, R, Wrench::Zero()).feasible) {
            poses.emplace_back(r, R);
        }
    }
    auto best =
        [&](const std::function<void(const Eigen::Vector3d &, const Eigen::Matrix3d &)> &f) {
            double b = 1e300;
            for (int round = 0; round < 5; round++) {
                const auto t0 = Clock::now();
                for (const auto &p : poses) {
                    f(p.first, p.second);
                }
                b = std::min(b, seconds_since(t0));
            }
            return 1e6 * b / double(poses.size());
        };
    volatile double sink = 0;
    const double t_icf =
        best([&](auto &r, auto &R) { sink = sink + icf.evaluate(r, R, Wrench::Zero()).feasible; });
    const double t_margin =
        best([&](auto &r, auto &R) { sink = sink + ex.capacity_margin(r, R, Wrench::Zero()); });
    const double t_exnf =
        best([&](auto &r, auto &R) { sink = sink + exnf.evaluate(r, R, Wrench::Zero()).margin; });
    const double t_ex =
        best([&](auto &r, auto &R) { sink = sink + ex.evaluate(r, R, Wrench::Zero()).margin; });
    const double t_dyk = best(
        [&](auto &r, auto &R) { sink = sink + dyk.evaluate(r, R, Wrench::Zero()).iterations; });
    std::printf(
        "timing, Z12 f in [1,100], 300 poses where ICF fails, best of 5 rounds, us per call: "
        "icf %.2f, capacity_margin %.1f, exact %.1f (%.1f without the force search), "
        "dykstra %.1f\n",
        t_icf, t_margin, t_ex, t_exnf, t_dyk);
    CHECK(t_margin > 0);
}

// Random poses against GLPK: nearest feasible exactly when the LP is (|t*| >= 1e-6 N), every
// force vector verifies; on every 16th feasible pose Dykstra run to a tight tolerance (1e-10 N
// iterate change, 10^6 iterations) gives the same forces within 1e-6 N. Prints the counts, the
// Newton steps and the time per evaluation of nearest and of GLPK.
// The exact projection from Dykstra's forces fd, by code that shares nothing with nearest's:
// Dykstra's active set (cables within 1e-6 N of a bound) held at the bounds, the free cables'
// equality-constrained projection solved with Eigen (f_F = f_m,F - A_F lam, (A_F^T A_F) lam =
// A_F^T f_m,F + A_C^T f_C + w). Kept only when the KKT conditions of the full problem hold
// (free forces within their bounds, f_m - A lam beyond the bound of every held cable, 1e-9 N):
// then it is the projection itself. false otherwise (Dykstra's active set not yet settled).
bool kkt_polish(const Eigen::MatrixXd &AT, const Eigen::VectorXd &lo, const Eigen::VectorXd &hi,
                const Wrench &w, const Eigen::VectorXd &fd, Eigen::VectorXd &out)
{
    const int m = int(fd.size());
    const Eigen::VectorXd fm = 0.5 * (lo + hi);
    Eigen::VectorXd f = fd;
    Eigen::Matrix<double, 6, 6> G = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs = w;
    for (int i = 0; i < m; i++) {
        const bool at_lo = fd[i] <= lo[i] + 1e-6, at_hi = fd[i] >= hi[i] - 1e-6;
        if (at_lo || at_hi) {
            f[i] = at_lo ? lo[i] : hi[i];
            rhs += AT.col(i) * f[i];
        } else {
            G += AT.col(i) * AT.col(i).transpose();
            rhs += AT.col(i) * fm[i];
        }
    }
    const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(G);
    if (lu.rank() < 6) {
        return false;
    }
    const Eigen::Matrix<double, 6, 1> lam = lu.solve(rhs);
    for (int i = 0; i < m; i++) {
        const double z = fm[i] - AT.col(i).dot(lam);
        const bool held = f[i] == lo[i] || f[i] == hi[i];
        if (!held) {
            if (z < lo[i] - 1e-9 || z > hi[i] + 1e-9) {
                return false;
            }
            f[i] = z;
        } else if ((f[i] == lo[i] && z > lo[i] + 1e-9) || (f[i] == hi[i] && z < hi[i] - 1e-9)) {
            return false;
        }
    }
    if ((AT * f + w).cwiseAbs().maxCoeff() > 1e-9) {
        return false;
    }
    out = f;
    return true;
}

struct NearestCase {
    const char *name;
    Robot robot;
    int n;
    double tilt;    // roll and pitch within +-tilt on every pose [rad]
    double mass_kg; // gravity on a centre of mass 5 cm below the platform origin (0: none)
    uint64_t seed;
};

void nearest_lp_case(NearestCase c)
{
    // ENDLESS_NEAREST_POSES=N scales every case to N poses (docs/feasibility.md: 100000)
    if (const char *e = std::getenv("ENDLESS_NEAREST_POSES")) {
        c.n = std::max(1, std::atoi(e));
    }
    const Robot &robot = c.robot;
    PoseEvaluator near(robot, Method::nearest);
    DykstraOptions tight;
    tight.tolerance = 1e-10;
    tight.max_iterations = 1000000;
    PoseEvaluator dyk(robot, Method::dykstra, tight);
    Pose pose(robot);
    const int m = int(robot.cables.size());
    Eigen::VectorXd lo(m), hi(m);
    for (int i = 0; i < m; i++) {
        lo[i] = robot.cables[i].f_min;
        hi[i] = robot.cables[i].f_max;
    }
    const double fmax = hi.maxCoeff();
    Lp lp(m);
    std::mt19937_64 rng(c.seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const Eigen::Vector3d bmin = robot.frame.min + Eigen::Vector3d::Constant(0.1);
    const Eigen::Vector3d bmax = robot.frame.max - Eigen::Vector3d::Constant(0.1);
    long poses = 0, lp_feasible = 0, border = 0, disagree = 0, unresolved = 0, lp_fail = 0;
    long cap_feasible = 0; // LP-feasible poses where nearest stopped at the iteration cap
    long steps = 0, feasible = 0, dyk_compared = 0, dyk_capped = 0, polished = 0;
    int max_steps = 0;
    double worst_dyk = 0.0, worst_polish = 0.0;
    Timer t_near, t_lp;
    for (int k = 0; k < c.n; k++) {
        Eigen::Vector3d r;
        for (int a = 0; a < 3; a++) {
            r[a] = bmin[a] + (bmax[a] - bmin[a]) * u01(rng);
        }
        Orientation o;
        o.yaw = -M_PI + 2 * M_PI * u01(rng);
        o.roll = c.tilt * (2 * u01(rng) - 1);
        o.pitch = c.tilt * (2 * u01(rng) - 1);
        const Eigen::Matrix3d R = o.R();
        Wrench w = Wrench::Zero();
        if (c.mass_kg > 0) {
            const Eigen::Vector3d g(0, 0, -9.81 * c.mass_kg);
            w.head<3>() = g;
            w.tail<3>() = (R * Eigen::Vector3d(0, 0, -0.05)).cross(g);
        }
        if (k % 2 == 1) {
            for (int a = 0; a < 3; a++) {
                w[a] += 0.1 * fmax * (2 * u01(rng) - 1);
            }
            for (int a = 3; a < 6; a++) {
                w[a] += 0.02 * fmax * (2 * u01(rng) - 1);
            }
        }
        if (!pose.at(r, R)) {
            continue;
        }
        poses++;
        const PoseResult rn = timed(t_near, [&] { return near.evaluate(r, R, w); });
        double t = 0;
        const Eigen::MatrixXd AT = pose.AT();
        const bool lp_ok = timed(t_lp, [&] { return lp.solve(AT, lo, hi, w, t); });
        if (!lp_ok) {
            lp_fail++;
            continue;
        }
        if (rn.feasible) {
            feasible++;
            steps += rn.iterations;
            max_steps = std::max(max_steps, rn.iterations);
            CHECK_MSG(pose.verifies(rn.forces, w),
                      std::string(c.name) + ": nearest forces do not verify");
        } else {
            CHECK(rn.forces.size() == 0);
        }
        unresolved += !rn.converged;
        const bool lp_feasible_k = t >= -kLpTol;
        lp_feasible += lp_feasible_k;
        if (std::fabs(t) < 1e-6) {
            border++;
            continue;
        }
        if (rn.feasible != lp_feasible_k) {
            disagree++;
            cap_feasible += !rn.converged;
            if (disagree <= 10) {
                std::fprintf(stderr,
                             "%s: nearest %s, LP t* %.3g at r = (%.17g, %.17g, %.17g) rpy = "
                             "(%.17g, %.17g, %.17g), w = (%g, %g, %g, %g, %g, %g), %d steps\n",
                             c.name, rn.feasible ? "feasible" : "infeasible", t, r[0], r[1], r[2],
                             o.roll, o.pitch, o.yaw, w[0], w[1], w[2], w[3], w[4], w[5],
                             rn.iterations);
            }
        }
        if (rn.feasible && feasible % 16 == 0) {
            const PoseResult rd = dyk.evaluate(r, R, w);
            if (rd.feasible) {
                dyk_compared++;
                const double d = (rd.forces - rn.forces).cwiseAbs().maxCoeff();
                worst_dyk = std::max(worst_dyk, d);
                CHECK_MSG(d <= 1e-5, std::string(c.name) + ": nearest and Dykstra differ by " +
                                         std::to_string(d) + " N");
                Eigen::VectorXd fp;
                if (kkt_polish(AT, lo, hi, w, rd.forces, fp)) {
                    polished++;
                    const double dp = (fp - rn.forces).cwiseAbs().maxCoeff();
                    worst_polish = std::max(worst_polish, dp);
                    CHECK_MSG(dp <= 1e-6, std::string(c.name) +
                                              ": nearest and the polished "
                                              "Dykstra projection differ by " +
                                              std::to_string(dp) + " N");
                }
            } else {
                dyk_capped++;
            }
        }
    }
    std::printf("%s: %ld poses, LP feasible %ld, border (|t*| < 1e-6 N) %ld; nearest feasible "
                "%ld, disagreements with the LP %ld (%ld of them at the iteration cap), at the "
                "iteration cap %ld, LP failures %ld; "
                "Newton steps mean %.2f, largest %d; Dykstra (1e-10) compared on %ld poses, "
                "largest difference %.2g N (%ld not converged); its KKT polish on %ld of them, "
                "largest difference %.2g N; us per evaluation: nearest %.2f, GLPK %.1f\n",
                c.name, poses, lp_feasible, border, feasible, disagree, cap_feasible, unresolved,
                lp_fail, double(steps) / double(std::max(1L, feasible)), max_steps, dyk_compared,
                worst_dyk, dyk_capped, polished, worst_polish, t_near.us(), t_lp.us());
    // a verdict (forces, or a separating direction) that contradicts the LP is a defect; the
    // iteration cap on a feasible pose is the known limitation (docs/feasibility.md), counted
    CHECK_MSG(disagree == cap_feasible, std::string(c.name) + ": nearest and LP disagree");
    CHECK_MSG(cap_feasible * 2000 <= poses,
              std::string(c.name) + ": too many feasible poses at the cap");
    CHECK_MSG(lp_fail == 0, std::string(c.name) + ": GLPK failed");
    CHECK(unresolved == near.nearest_unresolved());
    CHECK(max_steps <= int(ENDLESS_FD_NEAREST_MAX_ITER));
    CHECK(dyk_compared > 0);
    CHECK(polished * 2 >= dyk_compared); // most active sets are settled at 1e-10
}

// The 0.2 m / 24-yaw grid of docs/reproduction.md: nearest keeps exactly the exact method's
// cells (1044 at f_max 10 N, 3244 at 100 N) where ICF loses some.
void nearest_grid_case()
{
    for (double fmax : {10.0, 100.0}) {
        const Robot robot = z12(fmax);
        GridSpec gs;
        gs.cell = 0.2;
        long cells[3] = {0, 0, 0};
        std::vector<unsigned char> grids[3];
        const Method ms[3] = {Method::exact, Method::nearest, Method::icf};
        double secs[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++) {
            WorkspaceSpec s;
            s.method = ms[k];
            s.orientations = OrientationSet::parse("yaw:24");
            s.wrenches = WrenchSet::single(Wrench::Zero());
            const WorkspaceResult r = grid_workspace(robot, s, gs);
            cells[k] = r.feasible_points;
            grids[k] = r.grid;
            secs[k] = r.seconds;
        }
        long differ = 0;
        for (size_t i = 0; i < grids[0].size(); i++) {
            differ += grids[0][i] != grids[1][i];
        }
        std::printf("grid 0.2 m, yaw:24, Z12 f in [1, %g]: exact %ld cells (%.2f s), nearest %ld "
                    "(%.2f s), icf %ld (%.2f s); nearest and exact differ on %ld cells\n",
                    fmax, cells[0], secs[0], cells[1], secs[1], cells[2], secs[2], differ);
        CHECK(differ == 0);
        CHECK(cells[1] >= cells[2]);
        // ICF's losses are not its rank threshold: the core's ICF over the same cells with
        // rank_tol 1e-9 (default), 1e-12, 1e-15 and 0, and why it fails where nearest holds
        Pose pose(robot);
        const double tols[4] = {1e-9, 1e-12, 1e-15, 0.0};
        for (double tol : tols) {
            endless_fd_opts_f64_t o;
            endless_fd_opts_default_f64(&o);
            o.rank_tol = tol;
            long icf_cells = 0, why[8] = {0, 0, 0, 0, 0, 0, 0, 0};
            const Box &b = robot.frame;
            const Eigen::Vector3i n = ((b.max - b.min) / 0.2 + Eigen::Vector3d::Constant(1e-9))
                                          .array()
                                          .floor()
                                          .cast<int>();
            size_t idx = 0;
            for (int iz = 0; iz < n.z(); iz++) {
                for (int iy = 0; iy < n.y(); iy++) {
                    for (int ix = 0; ix < n.x(); ix++, idx++) {
                        const Eigen::Vector3d r =
                            b.min + 0.2 * Eigen::Vector3d(ix + 0.5, iy + 0.5, iz + 0.5);
                        bool ok = true;
                        int reason = 0;
                        for (int k = 0; k < 24 && ok; k++) {
                            if (!pose.at(r, yaw(-M_PI + 2 * M_PI * k / 24.0))) {
                                ok = false;
                                break;
                            }
                            double f[ENDLESS_MAX_CABLES];
                            endless_fd_info_f64_t info;
                            if (endless_fd_icf_f64(&pose.model, &pose.data, nullptr, &o, f,
                                                   &info) != ENDLESS_OK) {
                                ok = false;
                                reason = info.reason;
                            }
                        }
                        icf_cells += ok;
                        if (!ok && idx < grids[1].size() && grids[1][idx]) {
                            why[reason]++;
                        }
                    }
                }
            }
            std::printf("  core ICF, rank_tol %g: %ld cells; of nearest's cells it loses, first "
                        "failure rank %ld, too few cables %ld, residual %ld\n",
                        tol, icf_cells, why[ENDLESS_FD_RANK], why[ENDLESS_FD_TOO_FEW],
                        why[ENDLESS_FD_RESIDUAL]);
            CHECK(icf_cells < cells[1]);
        }
    }
}

// Continuity along a turn: the nearest forces are the projection of f_m onto a convex set
// that moves with the pose, so between neighbouring angles a force can only change by as
// much as the set moves. Bound derived from the step: the structure matrix changes by
// |dA| <= |d/dyaw A| dyaw, and a projection moves by at most |dA^T f| / sigma_min(A_F)
// (the equilibrium error the move of the set introduces, undone through the free cables);
// asserted with a factor 2 for the second-order terms: |df|_inf <= 2 |dA^T f|_2 /
// sigma_min(A_F^T). Also the 10 mN at r = (1.0, -0.6, 1.8) around yaw 120.35 deg,
// where ICF jumps 2.7 N, and 1000 random positions.
void nearest_continuity_case()
{
    const Robot robot = z12(10);
    Pose pose(robot);
    PoseEvaluator near(robot, Method::nearest);
    const double step = 0.01 * M_PI / 180.0;
    auto turn = [&](const Eigen::Vector3d &r, double yaw0, int n, double &worst,
                    double &worst_ratio, int &pairs) {
        Eigen::VectorXd prev;
        Eigen::MatrixXd prevAT;
        for (int k = 0; k < n; k++) {
            const Eigen::Matrix3d R = yaw(yaw0 + k * step);
            if (!pose.at(r, R)) {
                return;
            }
            const PoseResult res = near.evaluate(r, R, Wrench::Zero());
            if (!res.feasible) {
                prev.resize(0);
                continue;
            }
            const Eigen::MatrixXd AT = pose.AT();
            if (prev.size() > 0) {
                const double df = (res.forces - prev).cwiseAbs().maxCoeff();
                // free cables of the new solution: strictly inside their bounds
                std::vector<int> fr;
                for (int i = 0; i < res.forces.size(); i++) {
                    if (res.forces[i] > robot.cables[i].f_min + 1e-9 &&
                        res.forces[i] < robot.cables[i].f_max - 1e-9) {
                        fr.push_back(i);
                    }
                }
                double bound = 1e300;
                if (fr.size() >= 6) {
                    Eigen::MatrixXd AF(6, fr.size());
                    for (size_t j = 0; j < fr.size(); j++) {
                        AF.col(j) = AT.col(fr[j]);
                    }
                    const double smin =
                        Eigen::JacobiSVD<Eigen::MatrixXd>(AF).singularValues().minCoeff();
                    const double move = ((AT - prevAT) * prev).norm();
                    bound = 2.0 * move / smin + 1e-9;
                }
                worst = std::max(worst, df);
                if (bound < 1e300) {
                    worst_ratio = std::max(worst_ratio, df / bound);
                }
                CHECK_MSG(df <= bound, "force change " + std::to_string(df) +
                                           " N above the bound " + std::to_string(bound) + " N");
                pairs++;
            }
            prev = res.forces;
            prevAT = AT;
        }
    };
    double worst = 0, ratio = 0;
    int pairs = 0;
    turn(Eigen::Vector3d(1.0, -0.6, 1.8), 120.0 * M_PI / 180.0, 101, worst, ratio, pairs);
    std::printf("continuity at (1.0, -0.6, 1.8), yaw 120.00-121.00 deg at 0.01 deg: largest "
                "force change %.3g N (%d pairs), largest change / bound %.3f\n",
                worst, pairs, ratio);
    CHECK(worst <= 0.01);
    CHECK(pairs == 100);
    std::mt19937_64 rng(29);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst_r = 0, ratio_r = 0;
    int pairs_r = 0;
    for (int p = 0; p < 1000; p++) {
        const Eigen::Vector3d r(1.6 * u(rng), 1.6 * u(rng), 1.5 + 1.2 * u(rng));
        turn(r, M_PI * u(rng), 11, worst_r, ratio_r, pairs_r);
    }
    std::printf("continuity at 1000 random positions, 10 steps of 0.01 deg each: %d feasible "
                "pairs, largest force change %.3g N, largest change / bound %.3f\n",
                pairs_r, worst_r, ratio_r);
    CHECK(pairs_r > 3000);
}

// Support function of the available wrench set in direction c at the pose of `p`.
double support(const Eigen::MatrixXd &AT, const Eigen::VectorXd &lo, const Eigen::VectorXd &hi,
               const Eigen::Matrix<double, 6, 1> &c)
{
    const Eigen::VectorXd s = AT.transpose() * c;
    double h = 0.0;
    for (int i = 0; i < int(s.size()); i++) {
        h += std::max(s[i] * lo[i], s[i] * hi[i]);
    }
    return h;
}

// shift_bound against the support function (random unit directions and the cable columns) and
// the capacity margin, at random poses of random regions; and against finite differences of the
// margin for steps of 1e-4 m / 1e-4 rad.
void certify_bound_case()
{
    long pairs = 0, dirs = 0, violations = 0, fd = 0, fd_violations = 0, taylor_wins = 0;
    double worst_ratio = 0.0, worst_fd_ratio = 0.0, worst_lip = 0.0, worst_tay = 0.0;
    long force_checks = 0, force_violations = 0;
    double worst_force = 0.0, worst_force_fd = 0.0, balance = 0.0;
    for (int rb = 0; rb < 2; rb++) {
        const Robot robot = rb == 0 ? z12(10) : make_cube8(1, 100);
        const int m = int(robot.cables.size());
        Eigen::VectorXd lo(m), hi(m);
        for (int i = 0; i < m; i++) {
            lo[i] = robot.cables[i].f_min;
            hi[i] = robot.cables[i].f_max;
        }
        Pose p0(robot), p1(robot);
        PoseEvaluator ev(robot, Method::exact);
        std::mt19937_64 rng(71 + rb);
        std::uniform_real_distribution<double> u01(0.0, 1.0), sym(-1.0, 1.0);
        std::normal_distribution<double> gauss(0.0, 1.0);
        const Eigen::Vector3d bmin = robot.frame.min + Eigen::Vector3d::Constant(0.3);
        const Eigen::Vector3d bmax = robot.frame.max - Eigen::Vector3d::Constant(0.3);
        for (int n = 0; n < 3000; n++) {
            Eigen::Vector3d r0;
            for (int a = 0; a < 3; a++) {
                r0[a] = bmin[a] + (bmax[a] - bmin[a]) * u01(rng);
            }
            const double roll = 0.2 * sym(rng), pitch = 0.2 * sym(rng), yaw0 = 3.14159 * sym(rng);
            const Eigen::Vector3d half(0.1 * u01(rng), 0.1 * u01(rng), 0.1 * u01(rng));
            const double dyaw = (n % 4 == 0) ? 3.14159 : 0.3 * u01(rng);
            const double H = shift_bound(robot, r0, roll, pitch, yaw0, half, dyaw);
            if (!std::isfinite(H)) {
                continue;
            }
            // each bound alone must hold; H is the smaller
            const ShiftBounds sb = shift_bounds(robot, r0, roll, pitch, yaw0, half, dyaw);
            CHECK(H == sb.best());
            taylor_wins += sb.taylor < sb.lipschitz ? 1 : 0;
            const Eigen::Vector3d r1 =
                r0 + Eigen::Vector3d(half.x() * sym(rng), half.y() * sym(rng), half.z() * sym(rng));
            const double yaw1 = yaw0 + dyaw * sym(rng);
            const Eigen::Matrix3d R0 = Orientation{roll, pitch, yaw0}.R();
            const Eigen::Matrix3d R1 = Orientation{roll, pitch, yaw1}.R();
            if (!p0.at(r0, R0) || !p1.at(r1, R1)) {
                continue;
            }
            pairs++;
            const Eigen::MatrixXd A0 = p0.AT(), A1 = p1.AT();
            for (int k = 0; k < 20 + m; k++) {
                Eigen::Matrix<double, 6, 1> c;
                if (k < 20) {
                    for (int a = 0; a < 6; a++) {
                        c[a] = gauss(rng);
                    }
                } else { // orthogonal to a column: a facet-like direction
                    for (int a = 0; a < 6; a++) {
                        c[a] = gauss(rng);
                    }
                    const Eigen::VectorXd col = A0.col(k - 20);
                    c -= col * (col.dot(c) / col.squaredNorm());
                }
                c.normalize();
                const double d = std::fabs(support(A1, lo, hi, c) - support(A0, lo, hi, c));
                dirs++;
                worst_ratio = std::max(worst_ratio, d / H);
                worst_lip = std::max(worst_lip, d / sb.lipschitz);
                worst_tay = std::max(worst_tay, d / sb.taylor);
                violations += d > H ? 1 : 0;
                violations += d > sb.lipschitz || d > sb.taylor ? 1 : 0;
            }
            // the force certificate (Lemma 4): the corrected forces at p1 balance the wrench and
            // stay within their bounds; once for the region, once for a step of 1e-4 around p0
            for (int pass = 0; pass < 2; pass++) {
                const double sc = pass == 0 ? 1.0 : 1e-4 / std::max(half.maxCoeff(), dyaw);
                const Eigen::Vector3d rq = r0 + sc * (r1 - r0);
                const double yq = yaw0 + sc * (yaw1 - yaw0);
                const Wrench w = Wrench::Constant(0.3 * sym(rng));
                const ForceCertificate fc =
                    force_certificate(robot, r0, roll, pitch, yaw0, sc * half, sc * dyaw, w);
                if (!fc.ok || !p1.at(rq, Orientation{roll, pitch, yq}.R())) {
                    continue;
                }
                const Eigen::MatrixXd M = p1.AT();
                const Eigen::Matrix<double, 6, 6> MP = M * fc.P0;
                const Eigen::VectorXd f = fc.f0 - fc.P0 * MP.lu().solve(M * fc.f0 + w);
                force_checks++;
                balance = std::max(balance, (M * f + w).norm());
                for (int i = 0; i < m; i++) {
                    const double df = std::fabs(f[i] - fc.f0[i]);
                    force_violations += df > fc.bound[i] ? 1 : 0;
                    if (fc.bound[i] > 1e-300) {
                        double &worst = pass == 0 ? worst_force : worst_force_fd;
                        worst = std::max(worst, df / fc.bound[i]);
                    }
                }
            }
            // the margins of both poses (feasible or not) differ by at most H when both >= 0
            const double m0 = ev.capacity_margin(r0, R0, Wrench::Zero());
            const double m1 = ev.capacity_margin(r1, R1, Wrench::Zero());
            if (m0 >= 0 && m1 >= 0) {
                violations += std::fabs(m1 - m0) > H * (1 + 1e-12) + 1e-12 ? 1 : 0;
            }
            // finite differences: a step of 1e-4 along one coordinate
            const int axis = n % 4;
            const double h = 1e-4;
            Eigen::Vector3d rs = r0, hv = Eigen::Vector3d::Zero();
            double ys = yaw0, dy = 0.0;
            if (axis < 3) {
                rs[axis] += h;
                hv[axis] = h;
            } else {
                ys += h;
                dy = h;
            }
            const double ms =
                ev.capacity_margin(rs, Orientation{roll, pitch, ys}.R(), Wrench::Zero());
            const double Hs = shift_bound(robot, r0, roll, pitch, yaw0, hv, dy);
            if (m0 >= 0 && ms >= 0 && std::isfinite(Hs)) {
                fd++;
                const double slope = std::fabs(ms - m0);
                worst_fd_ratio = std::max(worst_fd_ratio, slope / Hs);
                fd_violations += slope > Hs * (1 + 1e-9) + 1e-12 ? 1 : 0;
            }
        }
    }
    std::printf("certify bound: %ld region pairs, %ld directions, %ld violations, largest "
                "|dh| / H %.3f (Lipschitz %.3f, Taylor %.3f; Taylor smaller in %ld pairs); "
                "finite differences %ld, %ld violations, largest |dm| / H %.3f\n",
                pairs, dirs, violations, worst_ratio, worst_lip, worst_tay, taylor_wins, fd,
                fd_violations, worst_fd_ratio);
    std::printf("certify force bound: %ld corrected force vectors, %ld cable forces beyond their "
                "bound, largest |df| / bound %.3f on regions, %.3f on 1e-4 steps, largest "
                "balance residual %.2g\n",
                force_checks, force_violations, worst_force, worst_force_fd, balance);
    CHECK_MSG(force_checks > 2000, "enough force certificates: " + std::to_string(force_checks));
    CHECK_MSG(force_violations == 0,
              std::to_string(force_violations) + " corrected forces exceed their bound");
    CHECK_MSG(balance < 1e-9, "the corrected forces balance the wrench");
    CHECK_MSG(pairs > 4000, "enough region pairs: " + std::to_string(pairs));
    CHECK_MSG(fd > 1000, "enough finite differences: " + std::to_string(fd));
    CHECK_MSG(violations == 0, std::to_string(violations) + " support / margin changes exceed H");
    CHECK_MSG(fd_violations == 0, std::to_string(fd_violations) + " finite differences exceed H");
}

// Certified cells against the LP: random poses (position in the cell, yaw anywhere on the full
// turn) of certified-inside cells must be LP-feasible; random poses of the witness regions of
// certified-outside cells must be LP-infeasible. The cells: a row along x and a column along z
// through the Z12 workspace (f in [1, 10] N, w = 0, 5 cm), crossing its border.
void certify_soundness_case()
{
    long n_in = 100000, n_out = 100000;
    if (const char *e = std::getenv("ENDLESS_CERTIFY_POSES")) {
        n_in = n_out = std::max(1L, std::atol(e));
    }
    const Robot robot = z12(10);
    const int m = int(robot.cables.size());
    Eigen::VectorXd lo(m), hi(m);
    for (int i = 0; i < m; i++) {
        lo[i] = robot.cables[i].f_min;
        hi[i] = robot.cables[i].f_max;
    }
    struct Cell {
        Eigen::Vector3d center, half;
        double yaw, dyaw;
    };
    std::vector<Cell> inside, witnesses;
    long undecided = 0, evaluations = 0;
    const Box boxes[2] = {{Eigen::Vector3d(0.0, 0.0, 1.45), Eigen::Vector3d(2.0, 0.05, 1.5)},
                          {Eigen::Vector3d(0.3, 0.3, 0.3), Eigen::Vector3d(0.35, 0.35, 3.0)}};
    long point_witnesses = 0;
    for (const Box &b : boxes) {
        CertifySpec cs;
        cs.cell = 0.05;
        cs.box = b;
        cs.yaw = YawSet::from(OrientationSet::parse("yaw:360"));
        cs.max_evaluations = 20000;
        cs.threads = 2;
        const CertifiedMap map = certify_workspace(robot, cs);
        evaluations += map.evaluations;
        undecided += map.undecided;
        for (size_t c = 0; c < map.state.size(); c++) {
            if (map.state[c] == cert_inside) {
                const long i = long(c) % map.dims.x(), j = long(c) / map.dims.x() % map.dims.y(),
                           k = long(c) / map.dims.x() / map.dims.y();
                inside.push_back({b.min + 0.05 * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5),
                                  Eigen::Vector3d::Constant(0.025), 0.0, 3.14159265358979});
            }
        }
        for (const CertWitness &w : map.witnesses) {
            witnesses.push_back({w.center, w.half, w.yaw, w.dyaw});
            point_witnesses += (w.half.isZero() && w.dyaw == 0.0) ? 1 : 0;
        }
    }
    std::printf("certify soundness: %zu inside, %zu outside (%ld point witnesses), %ld undecided "
                "cells, %ld margins\n",
                inside.size(), witnesses.size(), point_witnesses, undecided, evaluations);
    CHECK_MSG(inside.size() >= 5,
              "certified-inside cells to sample: " + std::to_string(inside.size()));
    CHECK_MSG(witnesses.size() >= 5,
              "certified-outside cells to sample: " + std::to_string(witnesses.size()));
    if (inside.empty() || witnesses.empty()) {
        return;
    }
    Pose pose(robot);
    Lp lp(m);
    std::mt19937_64 rng(97);
    std::uniform_real_distribution<double> sym(-1.0, 1.0);
    long bad_in = 0, bad_out = 0, lp_fail = 0;
    double min_t_in = 1e300, max_t_out = -1e300;
    for (int pass = 0; pass < 2; pass++) {
        const std::vector<Cell> &cells = pass == 0 ? inside : witnesses;
        std::uniform_int_distribution<size_t> pick(0, cells.size() - 1);
        const long n = pass == 0 ? n_in : n_out;
        for (long s = 0; s < n; s++) {
            const Cell &c = cells[pick(rng)];
            const Eigen::Vector3d r =
                c.center + Eigen::Vector3d(c.half.x() * sym(rng), c.half.y() * sym(rng),
                                           c.half.z() * sym(rng));
            const double yaw = c.yaw + c.dyaw * sym(rng);
            double t = 0.0;
            if (!pose.at(r, Orientation{0, 0, yaw}.R()) ||
                !lp.solve(pose.AT(), lo, hi, Wrench::Zero(), t)) {
                lp_fail++;
                continue;
            }
            if (pass == 0) {
                min_t_in = std::min(min_t_in, t);
                bad_in += t < -kLpTol ? 1 : 0;
            } else {
                max_t_out = std::max(max_t_out, t);
                bad_out += t > kLpTol ? 1 : 0;
            }
        }
    }
    std::printf("certify soundness: %ld poses in inside cells (smallest LP t* %.4g N), %ld in "
                "witness regions (largest t* %.4g N): %ld + %ld contradictions, %ld LP failures\n",
                n_in, min_t_in, n_out, max_t_out, bad_in, bad_out, lp_fail);
    CHECK_MSG(bad_in == 0,
              std::to_string(bad_in) + " LP-infeasible poses in certified-inside cells");
    CHECK_MSG(bad_out == 0, std::to_string(bad_out) + " LP-feasible poses in witness regions");
    CHECK_MSG(lp_fail == 0, std::to_string(lp_fail) + " LP failures");
}

} // namespace

int main(int argc, char **argv)
{
    using endless::test::run;
    if (!endless::test::select_cases(argc, argv)) {
        return 2;
    }
    const auto t0 = Clock::now();
    run("random_z12_10", [] { random_case("z12 f in [1,10]", z12(10), 5000, 0.2, 1); });
    run("random_z12_100", [] { random_case("z12 f in [1,100]", z12(100), 5000, 0.2, 2); });
    run("random_cube8_10",
        [] { random_case("cube8 f in [1,10]", make_cube8(1, 10), 3000, 0.3, 3); });
    run("random_cube8_100",
        [] { random_case("cube8 f in [1,100]", make_cube8(1, 100), 2000, 0.3, 4); });
    run("brute_force", brute_force_case);
    run("wrench_box", wrench_box_case);
    run("rank", rank_case);
    run("hand", hand_cases);
    run("options", options_case);
    run("kernel", kernel_case); // AVX where the processor has it
    run("kernel_portable", [] {
        setenv("ENDLESS_DYKSTRA_KERNEL", "portable", 1); // read by the PoseEvaluator constructor
        kernel_case();
        unsetenv("ENDLESS_DYKSTRA_KERNEL");
    });
    run("timing", timing_case);
    run("nearest_z12", [] {
        nearest_lp_case({"nearest z12 f in [1,10]", z12(10), 10000, 0.2, 0.0, 41});
        nearest_lp_case({"nearest z12 f in [1,100]", z12(100), 10000, 0.2, 0.0, 42});
    });
    run("nearest_cube8", [] {
        nearest_lp_case({"nearest cube8 f in [1,10]", make_cube8(1, 10), 10000, 0.3, 0.0, 43});
        nearest_lp_case({"nearest cube8 f in [1,100]", make_cube8(1, 100), 10000, 0.3, 0.0, 44});
    });
    run("nearest_tilted8", [] {
        nearest_lp_case(
            {"nearest cube8 tilted, 3 kg, f in [1,100]", make_cube8(1, 100), 20000, 0.5, 3.0, 45});
    });
    run("nearest_grid", nearest_grid_case);
    run("nearest_continuity", nearest_continuity_case);
    run("certify_bound", certify_bound_case);
    run("certify_soundness", certify_soundness_case);
    std::printf("total %.1f s\n", seconds_since(t0));
    return endless::test::finish();
}
