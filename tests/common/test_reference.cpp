// Independent Eigen double reference for the f64 core: inverse kinematics and structure
// matrix, closed-form (CF) and improved closed-form (ICF) force distribution, and an
// equilibrium check of every distribution the core accepts, on random poses of Z12 (the
// paper's robot) and cube8, with f_max 10 and 100 N and with and without an applied wrench.
//
// Nothing here reuses the core's arithmetic: the rotation comes from Eigen::AngleAxis, the
// structure matrix is rebuilt from the model's anchors, CF uses a complete orthogonal
// decomposition and ICF an SVD least-squares solve (the core uses a Cholesky factor of
// A^T A), and the rank test is on singular values (the core tests Cholesky pivots).
//
// Where two cables' violations tie, or a force or a rank or residual test sits on its
// threshold, rounding alone may send the two implementations different ways. The reference
// then follows both branches; a core result that matches only a branch taken at such a
// near-tie is a "near-tie disagreement", counted and allowed up to 0.5 % of the poses. Any
// other difference is a failure.
//
// Usage: test_reference [poses_per_robot [seed]]   (defaults 1250 and 1: about 6 s in a Debug
// build, where Eigen's SVD is slow, 0.2 s in Release; more poses or other seeds for a search)
// Prints one line per failure (the first kMaxPrinted in full), a summary per robot and
// "N passed, M failed"; the exit status is non-zero when a check failed.

#include <Eigen/Dense>

#include <algorithm>
#include <bitset>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "endless/forces.h"
#include "endless/kinematics.h"
#include "endless/linalg.h"
#include "endless/model.h"
#include "robots.h"

namespace
{

constexpr double kPi = 3.14159265358979323846;

// Tolerances. Forces are in newtons, residuals in N or N m; "* 2^s" is the core's force scale
// (data.f_shift, 2^s >= max f_max), so that thresholds grow with the forces they judge.
constexpr double kIkTol = 1e-12;      // lengths [m], unit vectors, A^T entries, R
constexpr double kCfForceTol = 1e-8;  // CF forces, core vs reference [N], plus below
constexpr double kIcfForceTol = 1e-7; // ICF forces on poses both accept [N], plus below
// The core solves the normal equations (A^T A) y = v, whose forward error grows with the
// square of kappa = sigma_max / sigma_min of the (reduced) A^T (about n eps kappa^2 for a
// Cholesky solve, n = 6); the reference's SVD error only with kappa. Both force tolerances
// are widened by kCondCoef * 2^s * eps * kappa^2. On 4 x 200000 poses the difference
// reached 0.65 of 2^s eps kappa^2 (cube8 near yaw = +-pi/2, kappa ~ 1e4); for kappa < 1e3
// the term is below 3e-7 N.
constexpr double kEps = 2.220446049250313e-16;
constexpr double kCondCoef = 10.0;
constexpr double kRankRatio = 1e-9;      // sigma_min / sigma_max below this: rank < 6
constexpr double kResidualRel = 1e-9;    // reference ICF rejects |A^T f + w| > this * 2^s
constexpr double kVerifyResidual = 1e-9; // independent check of accepted results [N, N m]
constexpr double kTieRel = 1e-9;         // violations closer than this * 2^s are a tie
// Borderline zones, where the core's tests and the reference's may differ without a bug.
// Rank: the core rejects when a Cholesky pivot of A^T A is <= 1e-9 * max_i (A^T A)_ii. The
// smallest pivot is >= lambda_min and max_i G_ii <= lambda_max, so a core rejection implies
// (sigma_min / sigma_max)^2 <= 1e-9, i.e. a singular value ratio <= 3.2e-5: between the
// reference's 1e-9 and 4e-5 the core may reject where the reference goes on; below 1e-9 both
// must reject. Residual: the core accepts up to 1e-10 * 2^s, the reference up to 1e-9 * 2^s.
constexpr double kRankGrayHi = 4e-5;
constexpr double kCoreResidualRel = 1e-10;
constexpr double kResidualGrayLo = 0.5 * kCoreResidualRel; // * 2^s
constexpr double kResidualGrayHi = 2.0 * kResidualRel;     // * 2^s
constexpr double kMaxDisagreeShare = 0.005;
constexpr int kMaxPrinted = 50;
constexpr std::size_t kMaxOutcomes = 64; // branches the reference ICF may follow per pose

// fixed capacities: no heap in the hot loop, and far less overhead in a Debug build
constexpr int kMaxM = ENDLESS_MAX_CABLES;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, kMaxM>;
using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxM>;
using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxM, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// ---------------------------------------------------------------------------------------
// check counting

struct Counter {
    long passed = 0;
    long failed = 0;

    // Counts one check; on failure prints the message (printf format) prefixed with `where`.
    bool expect(bool ok, const std::string &where, const char *fmt, ...)
        __attribute__((format(printf, 4, 5)))
    {
        if (ok) {
            passed++;
            return true;
        }
        failed++;
        if (failed <= kMaxPrinted) {
            std::fprintf(stdout, "FAIL %s: ", where.c_str());
            va_list ap;
            va_start(ap, fmt);
            std::vfprintf(stdout, fmt, ap);
            va_end(ap);
            std::fputc('\n', stdout);
        } else if (failed == kMaxPrinted + 1) {
            std::fprintf(stdout, "FAIL ... further failures are counted but not printed\n");
        }
        return false;
    }
};

// ---------------------------------------------------------------------------------------
// the reference

struct Robot {
    std::string name;
    endless_model_f64_t model;
    Mat3X base;     // a_i, world frame
    Mat3X platform; // b_i, platform frame
    VecX f_min;
    VecX f_max;
    int m = 0;
};

Robot make_robot(const std::string &name, const endless_model_f64_t &model)
{
    Robot r;
    r.name = name;
    r.model = model;
    r.m = model.m;
    r.base.resize(3, r.m);
    r.platform.resize(3, r.m);
    r.f_min.resize(r.m);
    r.f_max.resize(r.m);
    for (int i = 0; i < r.m; i++) {
        for (int k = 0; k < 3; k++) {
            r.base(k, i) = model.base[i][k];
            r.platform(k, i) = model.platform[i][k];
        }
        r.f_min(i) = model.f_min[i];
        r.f_max(i) = model.f_max[i];
    }
    return r;
}

Eigen::Matrix3d ref_rotation(double roll, double pitch, double yaw)
{
    return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

struct RefIk {
    VecX length;
    Mat3X u;
    Mat6X at; // A^T, 6 x m
};

RefIk ref_ik(const Robot &rb, const Eigen::Vector3d &r, const Eigen::Matrix3d &R)
{
    RefIk ik;
    ik.length.resize(rb.m);
    ik.u.resize(3, rb.m);
    ik.at.resize(6, rb.m);
    for (int i = 0; i < rb.m; i++) {
        const Eigen::Vector3d Rb = R * rb.platform.col(i);
        const Eigen::Vector3d l = rb.base.col(i) - r - Rb;
        ik.length(i) = l.norm();
        ik.u.col(i) = l / ik.length(i);
        ik.at.col(i).head<3>() = ik.u.col(i);
        ik.at.col(i).tail<3>() = Rb.cross(Eigen::Vector3d(ik.u.col(i)));
    }
    return ik;
}

double residual_inf(const Mat6X &at, const VecX &f, const Vec6 &w)
{
    return (at * f + w).cwiseAbs().maxCoeff();
}

// Signed distance of f_i outside [f_min_i, f_max_i]: positive outside, negative inside.
double excess(const Robot &rb, const VecX &f, int i)
{
    return std::max(rb.f_min(i) - f(i), f(i) - rb.f_max(i));
}

// force tolerance for a solve whose singular value ratio is `ratio`
double force_tol(double base, double scale, double ratio)
{
    return base + kCondCoef * scale * kEps / (ratio * ratio);
}

struct RefCf {
    double sigma_ratio = 0.0;
    bool rank_ok = false;
    VecX f;
    double max_excess = 0.0; // largest excess over all cables (<= 0: all in bounds)
    int worst = -1;          // first cable with the largest positive excess
    double residual = 0.0;
    bool feasible = false;
};

// f = f_m - (A^T)^+ (w + A^T f_m); the minimum-norm solve of the complete orthogonal
// decomposition applies the pseudo-inverse without forming A^T A. sigma_ratio is
// sigma_min / sigma_max of A^T (the reference ICF's first SVD, computed once per pose).
RefCf ref_cf(const Robot &rb, const Mat6X &at, const Vec6 &w, double scale, double sigma_ratio)
{
    RefCf cf;
    cf.sigma_ratio = sigma_ratio;
    cf.rank_ok = cf.sigma_ratio >= kRankRatio;
    const VecX fm = 0.5 * (rb.f_min + rb.f_max);
    Eigen::CompleteOrthogonalDecomposition<Mat6X> cod(at);
    const Vec6 rhs = w + at * fm;
    cf.f = fm - cod.solve(rhs);
    cf.max_excess = -1e300;
    double best_pos = 0.0;
    for (int i = 0; i < rb.m; i++) {
        const double e = excess(rb, cf.f, i);
        cf.max_excess = std::max(cf.max_excess, e);
        if (e > best_pos) {
            best_pos = e;
            cf.worst = i;
        }
    }
    cf.residual = residual_inf(at, cf.f, w);
    cf.feasible = cf.rank_ok && cf.worst < 0 && cf.residual <= kResidualRel * scale;
    return cf;
}

// Which near-tie a reference ICF branch took (bit set; 0 = the strict reading throughout).
enum : unsigned {
    kWhyTie = 1u,      // a different worst violator among violations within kTieRel * 2^s
    kWhyBound = 2u,    // a force within kTieRel * 2^s of its bound, read the other way
    kWhyRank = 4u,     // a singular value ratio between the two rank thresholds
    kWhyResidual = 8u, // a residual between the two residual thresholds
};

struct IcfOutcome {
    bool ok = false;
    endless_fd_reason_t reason = ENDLESS_FD_OK;
    uint32_t mask = 0; // clamped cables
    int solves = 0;
    VecX f; // meaningful when ok
    double residual = 0.0;
    double ratio = 0.0; // sigma_min / sigma_max of the last solve
    unsigned why = 0;
    std::string note; // the near-ties this branch took, in words
};

struct IcfRun {
    std::vector<IcfOutcome> outcomes; // outcomes[0] is the strict (primary) reading
    double first_ratio = 0.0;         // sigma_min / sigma_max of the full A^T
    double min_ratio_solved = 1e300;  // over the primary path's solves that passed rank
    double max_ratio_rejected = 0.0;  // primary path's rank rejection, if any
    bool truncated = false;
};

// The ICF of forces.h: solve over the free cables with f_F = f_mF - (A_F^T)^+ (w' + A_F^T
// f_mF), w' = w + A_C^T f_C; clamp the worst violator (largest distance outside its bounds,
// first cable on an exact tie) to its bound; repeat. Reject when fewer than 6 cables would
// remain free, when rank(A_F^T) < 6 by singular values, or when the result's residual
// exceeds kResidualRel * 2^s. Every near-tie also spawns the branch the core may have taken.
IcfRun ref_icf(const Robot &rb, const Mat6X &at, const Vec6 &w, double scale)
{
    struct State {
        uint32_t clamped;
        uint32_t at_max;
        int solves;
        unsigned why;
        std::string note;
    };
    IcfRun run;
    const double tie = kTieRel * scale;
    const VecX fm = 0.5 * (rb.f_min + rb.f_max);
    std::vector<State> stack{{0u, 0u, 0, 0u, std::string()}};
    auto noted = [](const std::string &note, const char *fmt, double a, double b) {
        char buf[160];
        std::snprintf(buf, sizeof buf, fmt, a, b);
        return note.empty() ? std::string(buf) : note + "; " + buf;
    };
    auto emit = [&run](IcfOutcome o) {
        if (run.outcomes.size() < kMaxOutcomes) {
            run.outcomes.push_back(std::move(o));
        } else {
            run.truncated = true;
        }
    };
    while (!stack.empty()) {
        const State st = std::move(stack.back());
        stack.pop_back();
        std::vector<int> free_idx;
        VecX f(rb.m);
        for (int i = 0; i < rb.m; i++) {
            const uint32_t bit = 1u << i;
            if ((st.clamped & bit) != 0u) {
                f(i) = ((st.at_max & bit) != 0u) ? rb.f_max(i) : rb.f_min(i);
            } else {
                free_idx.push_back(i);
            }
        }
        const int nf = static_cast<int>(free_idx.size());
        Mat6X af(6, nf);
        VecX fmf(nf);
        for (int j = 0; j < nf; j++) {
            af.col(j) = at.col(free_idx[j]);
            fmf(j) = fm(free_idx[j]);
        }
        Vec6 wr = w;
        for (int i = 0; i < rb.m; i++) {
            if ((st.clamped & (1u << i)) != 0u) {
                wr += at.col(i) * f(i);
            }
        }
        const int solves = st.solves + 1;
        Eigen::JacobiSVD<Mat6X> svd(af, Eigen::ComputeThinU | Eigen::ComputeThinV);
        const VecX &s = svd.singularValues();
        const double ratio = (s(0) > 0.0) ? s(5) / s(0) : 0.0;
        if (st.clamped == 0u) {
            run.first_ratio = ratio;
        }
        auto reject_rank = [&](unsigned why, const std::string &note) {
            IcfOutcome o;
            o.reason = ENDLESS_FD_RANK;
            o.mask = st.clamped;
            o.solves = solves;
            o.why = why;
            o.note = note;
            emit(o);
        };
        if (ratio < kRankRatio) {
            reject_rank(st.why, st.note);
            if (st.why == 0u) {
                run.max_ratio_rejected = std::max(run.max_ratio_rejected, ratio);
            }
            continue;
        }
        if (ratio < kRankGrayHi) {
            reject_rank(st.why | kWhyRank,
                        noted(st.note, "sigma ratio %.2g at solve %.0f", ratio, solves));
        }
        if (st.why == 0u) {
            run.min_ratio_solved = std::min(run.min_ratio_solved, ratio);
        }
        const Vec6 rhs = wr + af * fmf;
        const VecX y = svd.matrixU().transpose() * rhs;
        const VecX ff = fmf - svd.matrixV() * (y.array() / s.array()).matrix();
        for (int j = 0; j < nf; j++) {
            f(free_idx[j]) = ff(j);
        }
        // worst violator as the core defines it, and the candidates of a near-tie
        double dmax = -1e300;
        int jmax = -1;
        double best_pos = 0.0;
        for (int i : free_idx) {
            const double e = excess(rb, f, i);
            dmax = std::max(dmax, e);
            if (e > best_pos) {
                best_pos = e;
                jmax = i;
            }
        }
        auto clamp = [&](int i, unsigned why, const std::string &note) {
            const uint32_t bit = 1u << i;
            State next{st.clamped | bit, st.at_max, solves, why, note};
            if (f(i) > rb.f_max(i) || (f(i) >= rb.f_min(i) && f(i) > fm(i))) {
                next.at_max |= bit;
            }
            if (rb.m - static_cast<int>(std::bitset<32>(next.clamped).count()) < ENDLESS_DOF) {
                IcfOutcome o;
                o.reason = ENDLESS_FD_TOO_FEW;
                o.mask = next.clamped;
                o.solves = solves;
                o.why = why;
                o.note = note;
                emit(o);
            } else {
                stack.push_back(std::move(next));
            }
        };
        auto accept = [&](unsigned why, const std::string &note) {
            IcfOutcome o;
            o.f = f;
            o.residual = residual_inf(at, f, w);
            o.mask = st.clamped;
            o.solves = solves;
            o.why = why;
            o.note = note;
            o.ratio = ratio;
            const bool res_ok = o.residual <= kResidualRel * scale;
            const bool res_gray =
                o.residual >= kResidualGrayLo * scale && o.residual <= kResidualGrayHi * scale;
            o.ok = res_ok;
            o.reason = res_ok ? ENDLESS_FD_OK : ENDLESS_FD_RESIDUAL;
            if (res_gray) {
                IcfOutcome alt = o;
                alt.ok = !res_ok;
                alt.reason = alt.ok ? ENDLESS_FD_OK : ENDLESS_FD_RESIDUAL;
                alt.why |= kWhyResidual;
                alt.note = noted(alt.note, "residual %.3g (2^s = %g)", o.residual, scale);
                emit(o);
                emit(alt);
            } else {
                emit(o);
            }
        };
        // Alternatives are pushed first so that the strict reading is explored first (LIFO)
        // and, with no near-tie anywhere, is outcomes[0].
        const unsigned alt_why = st.why | ((dmax > tie) ? kWhyTie : kWhyBound);
        if (jmax >= 0 && dmax <= tie) {
            accept(alt_why, noted(st.note, "largest violation %.3g N (cable %.0f) read as none",
                                  dmax, jmax + 1));
        }
        for (int i : free_idx) {
            const double e = excess(rb, f, i);
            if (i != jmax && e >= dmax - tie && e >= -tie) {
                clamp(i, alt_why,
                      noted(st.note, "cable %.0f clamped at a near-tie (%.3g N from the worst)",
                            i + 1, dmax - e));
            }
        }
        if (jmax < 0) {
            accept(st.why, st.note);
        } else {
            clamp(jmax, st.why, st.note);
        }
    }
    // the strict path's outcome first
    std::stable_partition(run.outcomes.begin(), run.outcomes.end(),
                          [](const IcfOutcome &o) { return o.why == 0u; });
    return run;
}

// ---------------------------------------------------------------------------------------
// the comparison

struct Stats {
    long poses = 0;
    long with_wrench = 0;
    long with_tilt = 0;
    long cf_core = 0, cf_ref = 0;
    long icf_core = 0, icf_ref = 0, icf_only = 0;
    long icf_both = 0; // poses whose ICF forces were compared
    long rej_too_few = 0, rej_rank = 0, rej_residual = 0;
    long dis_cf = 0; // CF decision or worst cable on a borderline force
    long dis_tie = 0, dis_bound = 0, dis_rank = 0, dis_residual = 0;
    double worst_ik = 0.0, worst_cf_df = 0.0, worst_icf_df = 0.0, worst_residual = 0.0;
    double worst_cf_use = 0.0, worst_icf_use = 0.0; // largest difference / its tolerance
    long rank_off_ok = 0, rank_off_rejected = 0;    // ICF with rank_tol 0: accepted, by residual
    double worst_rank_off_residual = 0.0;
    double min_ratio_solved = 1e300, max_ratio_rejected = 0.0;
    long disagreements() const { return dis_cf + dis_tie + dis_bound + dis_rank + dis_residual; }
};

double max_abs_diff(const VecX &a, const double *b, int n)
{
    double d = 0.0;
    for (int i = 0; i < n; i++) {
        d = std::max(d, std::fabs(a(i) - b[i]));
    }
    return d;
}

std::string mask_str(uint32_t mask, int m)
{
    std::string s;
    for (int i = 0; i < m; i++) {
        if ((mask & (1u << i)) != 0u) {
            if (!s.empty()) {
                s += ',';
            }
            s += std::to_string(i + 1);
        }
    }
    return s.empty() ? "-" : s;
}

std::string outcome_str(const IcfOutcome &o, int m)
{
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s (%s), clamped {%s}, %d solves",
                  o.ok ? "feasible" : "infeasible", endless_fd_reason_str(o.reason),
                  mask_str(o.mask, m).c_str(), o.solves);
    return buf;
}

// Same decision as the core: feasibility, clamped set and solves, and the reason of a
// rejection. Forces are compared separately, against the outcome that matched.
bool same_decision(const IcfOutcome &o, endless_status_t st, const endless_fd_info_f64_t &info)
{
    const bool core_ok = st == ENDLESS_OK;
    return o.ok == core_ok && o.mask == info.clamped_mask && o.solves == info.solves &&
           (core_ok || o.reason == info.reason);
}

// The independent check: every force within its bounds exactly, and |A^T f + w|_inf <=
// limit (kVerifyResidual unless said otherwise) with the reference's own structure matrix.
// Returns "" when f passes, else what is wrong; *res_out gets the residual.
std::string eigen_check(const Robot &rb, const Mat6X &at, const Vec6 &w, const double *f,
                        double *res_out, double limit = kVerifyResidual)
{
    VecX fv(rb.m);
    for (int i = 0; i < rb.m; i++) {
        fv(i) = f[i];
    }
    const double res = residual_inf(at, fv, w);
    *res_out = res;
    char buf[160];
    for (int i = 0; i < rb.m; i++) {
        if (!(f[i] >= rb.f_min(i) && f[i] <= rb.f_max(i))) {
            std::snprintf(buf, sizeof buf, "f_%d = %.17g N outside [%g, %g] N", i + 1, f[i],
                          rb.f_min(i), rb.f_max(i));
            return buf;
        }
    }
    if (!(res <= limit)) {
        std::snprintf(buf, sizeof buf, "Eigen residual |A^T f + w|_inf = %.3g (limit %.3g)", res,
                      limit);
        return buf;
    }
    return "";
}

// Checks a distribution the core accepted with eigen_check, and what the core reports about
// it: its residual, its verify, and a pivot ratio >= (sigma_min / sigma_max)^2 of the last
// solve (the inequality the rank zone of kRankGrayHi rests on).
void verify_accepted(Counter &c, Stats &s, const std::string &where, const char *method,
                     const Robot &rb, const Mat6X &at, const Vec6 &w, const double *f,
                     const endless_fd_info_f64_t &info, double sigma_ratio, double scale,
                     const endless_data_f64_t &data)
{
    double res = 0.0;
    const std::string bad = eigen_check(rb, at, w, f, &res);
    s.worst_residual = std::max(s.worst_residual, res);
    c.expect(bad.empty(), where, "%s accepted a distribution that fails the Eigen check: %s",
             method, bad.c_str());
    c.expect(std::fabs(info.residual - res) <= 1e-12 * scale, where,
             "%s reports residual %.3g, Eigen finds %.3g", method, info.residual, res);
    const double sq = sigma_ratio * sigma_ratio;
    c.expect(info.pivot_ratio >= sq * (1.0 - 1e-6) - 1e-13, where,
             "%s pivot ratio %.3g is below (sigma_min / sigma_max)^2 = %.3g", method,
             info.pivot_ratio, sq);
    endless_fd_check_f64_t chk{};
    const endless_status_t vst =
        endless_fd_verify_f64(&rb.model, &data, w.data(), f, kVerifyResidual, &chk);
    c.expect(vst == ENDLESS_OK, where,
             "%s result fails endless_fd_verify_f64: %d (%s), residual %.3g", method, vst,
             endless_status_str(vst), chk.residual);
}

struct PoseSample {
    double x, y, z, roll, pitch, yaw;
    Vec6 w;
};

std::string pose_str(const std::string &robot, long k, const PoseSample &p)
{
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "%s pose %ld (x %.17g, y %.17g, z %.17g, roll %.17g, pitch %.17g, yaw %.17g, "
                  "w [%.17g %.17g %.17g %.17g %.17g %.17g])",
                  robot.c_str(), k, p.x, p.y, p.z, p.roll, p.pitch, p.yaw, p.w(0), p.w(1), p.w(2),
                  p.w(3), p.w(4), p.w(5));
    return buf;
}

void compare_ik(Counter &c, Stats &s, const std::string &where, const Robot &rb, const RefIk &ik,
                const Eigen::Matrix3d &R, const endless_pose_f64_t &pose,
                const endless_data_f64_t &data)
{
    double d_r = 0.0, d_len = 0.0, d_u = 0.0, d_at = 0.0;
    for (int k = 0; k < 9; k++) {
        d_r = std::max(d_r, std::fabs(R(k / 3, k % 3) - pose.R[k]));
    }
    for (int i = 0; i < rb.m; i++) {
        d_len = std::max(d_len, std::fabs(ik.length(i) - data.length[i]));
        for (int k = 0; k < 3; k++) {
            d_u = std::max(d_u, std::fabs(ik.u(k, i) - data.u[i][k]));
        }
        for (int k = 0; k < 6; k++) {
            d_at = std::max(d_at, std::fabs(ik.at(k, i) - data.at[k][i]));
        }
    }
    const double worst = std::max({d_r, d_len, d_u, d_at});
    s.worst_ik = std::max(s.worst_ik, worst);
    c.expect(worst <= kIkTol, where,
             "IK differs from Eigen: |dR| %.3g, |d length| %.3g m, |d u| %.3g, |d A^T| %.3g "
             "(limit %.0e)",
             d_r, d_len, d_u, d_at, kIkTol);
}

void compare_cf(Counter &c, Stats &s, const std::string &where, const Robot &rb, const Mat6X &at,
                const Vec6 &w, const RefCf &cf, double scale, endless_data_f64_t &data)
{
    double f[ENDLESS_MAX_CABLES];
    endless_fd_info_f64_t info;
    const endless_status_t st = endless_fd_cf_f64(&rb.model, &data, w.data(), nullptr, f, &info);
    const bool core_ok = st == ENDLESS_OK;
    const bool bounds_reject = st == ENDLESS_E_INFEASIBLE && info.reason == ENDLESS_FD_BOUNDS;
    s.cf_core += core_ok;
    s.cf_ref += cf.feasible;
    const bool rank_reject = st == ENDLESS_E_SINGULAR && info.reason == ENDLESS_FD_RANK;
    const bool residual_reject = st == ENDLESS_E_INFEASIBLE && info.reason == ENDLESS_FD_RESIDUAL;
    if (!c.expect(core_ok || bounds_reject || rank_reject || residual_reject, where,
                  "CF returned %d (%s, reason %s); the reference has sigma ratio %.3g, "
                  "max excess %.3g N",
                  st, endless_status_str(st), endless_fd_reason_str(info.reason), cf.sigma_ratio,
                  cf.max_excess)) {
        return;
    }
    if (rank_reject || residual_reject) {
        const bool agree = rank_reject ? !cf.rank_ok : (cf.rank_ok && cf.worst < 0 && !cf.feasible);
        const bool border =
            rank_reject ? cf.sigma_ratio < kRankGrayHi : cf.residual >= kResidualGrayLo * scale;
        if (!agree && border) {
            s.dis_cf++;
            std::printf("NOTE %s: near-tie disagreement, explained: CF core %s, reference %s "
                        "with sigma ratio %.3g, residual %.3g\n",
                        where.c_str(), endless_fd_reason_str(info.reason),
                        cf.feasible ? "feasible" : "infeasible", cf.sigma_ratio, cf.residual);
        } else {
            c.expect(agree, where,
                     "CF rejected (%s), the reference does not: sigma ratio %.3g, max excess "
                     "%.3g N, residual %.3g",
                     endless_fd_reason_str(info.reason), cf.sigma_ratio, cf.max_excess,
                     cf.residual);
        }
        return;
    }
    if (!c.expect(cf.rank_ok, where,
                  "CF solved (%s) where the reference finds rank < 6 (sigma ratio %.3g)",
                  endless_status_str(st), cf.sigma_ratio)) {
        return;
    }
    const double df = max_abs_diff(cf.f, f, rb.m);
    const double tol = force_tol(kCfForceTol, scale, cf.sigma_ratio);
    s.worst_cf_df = std::max(s.worst_cf_df, df);
    s.worst_cf_use = std::max(s.worst_cf_use, df / tol);
    c.expect(df <= tol, where,
             "CF forces differ from the reference by %.3g N (limit %.3g N at sigma ratio %.3g)", df,
             tol, cf.sigma_ratio);
    const bool borderline = std::fabs(cf.max_excess) <= kTieRel * scale;
    const bool same_decision = core_ok == cf.feasible;
    if (!same_decision && borderline) {
        s.dis_cf++;
        std::printf("NOTE %s: near-tie disagreement, explained: CF core %s, reference %s with "
                    "largest excess %.3g N\n",
                    where.c_str(), core_ok ? "feasible" : "infeasible",
                    cf.feasible ? "feasible" : "infeasible", cf.max_excess);
    } else {
        c.expect(same_decision, where,
                 "CF decision differs: core %s, reference %s (largest excess %.3g N%s%s)",
                 core_ok ? "feasible" : "infeasible", cf.feasible ? "feasible" : "infeasible",
                 cf.max_excess, cf.worst >= 0 ? ", cable " : "",
                 cf.worst >= 0 ? std::to_string(cf.worst + 1).c_str() : "");
    }
    if (bounds_reject && cf.worst >= 0) {
        const bool tie =
            std::fabs(excess(rb, cf.f, info.worst_cable) - cf.max_excess) <= kTieRel * scale;
        if (info.worst_cable != cf.worst && tie) {
            s.dis_cf++;
            std::printf("NOTE %s: near-tie disagreement, explained: CF worst cable core %d, "
                        "reference %d, excesses within %.0e N\n",
                        where.c_str(), info.worst_cable + 1, cf.worst + 1, kTieRel * scale);
        } else {
            c.expect(info.worst_cable == cf.worst, where, "CF worst cable: core %d, reference %d",
                     info.worst_cable + 1, cf.worst + 1);
        }
    }
    if (core_ok) {
        verify_accepted(c, s, where, "CF", rb, at, w, f, info, cf.sigma_ratio, scale, data);
    }
}

void compare_icf(Counter &c, Stats &s, const std::string &where, const Robot &rb, const Mat6X &at,
                 const Vec6 &w, const IcfRun &run, double scale, endless_data_f64_t &data,
                 bool cf_core_ok)
{
    double f[ENDLESS_MAX_CABLES];
    endless_fd_info_f64_t info;
    const endless_status_t st = endless_fd_icf_f64(&rb.model, &data, w.data(), nullptr, f, &info);
    const bool core_ok = st == ENDLESS_OK;
    if (!c.expect(core_ok || st == ENDLESS_E_INFEASIBLE, where, "ICF returned %d (%s, reason %s)",
                  st, endless_status_str(st), endless_fd_reason_str(info.reason))) {
        return;
    }
    if (!c.expect(!run.truncated && !run.outcomes.empty() && run.outcomes.front().why == 0u, where,
                  "reference ICF followed more than %zu near-tie branches", kMaxOutcomes)) {
        return;
    }
    const IcfOutcome &ref = run.outcomes.front();
    s.icf_core += core_ok;
    s.icf_ref += ref.ok;
    s.icf_only += core_ok && !cf_core_ok;
    if (ref.reason == ENDLESS_FD_TOO_FEW) {
        s.rej_too_few++;
    } else if (ref.reason == ENDLESS_FD_RANK) {
        s.rej_rank++;
    } else if (ref.reason == ENDLESS_FD_RESIDUAL) {
        s.rej_residual++;
    }
    s.min_ratio_solved = std::min(s.min_ratio_solved, run.min_ratio_solved);
    s.max_ratio_rejected = std::max(s.max_ratio_rejected, run.max_ratio_rejected);

    char core_desc[160];
    std::snprintf(core_desc, sizeof core_desc, "core %s (%s), clamped {%s}, %d solves",
                  core_ok ? "feasible" : "infeasible", endless_fd_reason_str(info.reason),
                  mask_str(info.clamped_mask, rb.m).c_str(), info.solves);
    const IcfOutcome *match = same_decision(ref, st, info) ? &ref : nullptr;
    for (std::size_t k = 1; match == nullptr && k < run.outcomes.size(); k++) {
        if (same_decision(run.outcomes[k], st, info)) {
            match = &run.outcomes[k];
        }
    }
    if (!c.expect(match != nullptr, where, "ICF differs: %s; reference %s%s", core_desc,
                  outcome_str(ref, rb.m).c_str(),
                  run.outcomes.size() > 1 ? " (and no near-tie branch matches)" : "")) {
        return;
    }
    if (match->why != 0u) {
        std::printf("NOTE %s: near-tie disagreement, explained: %s; reference %s; matches the "
                    "branch where %s (core pivot ratio %.2g)\n",
                    where.c_str(), core_desc, outcome_str(ref, rb.m).c_str(), match->note.c_str(),
                    info.pivot_ratio);
        const unsigned why = match->why;
        s.dis_tie += (why & kWhyTie) != 0u;
        s.dis_bound += (why & (kWhyTie | kWhyBound)) == kWhyBound;
        s.dis_rank += (why & (kWhyTie | kWhyBound | kWhyRank)) == kWhyRank;
        s.dis_residual += why == kWhyResidual;
    }
    if (core_ok) {
        s.icf_both++;
        const double df = max_abs_diff(match->f, f, rb.m);
        const double tol = force_tol(kIcfForceTol, scale, match->ratio);
        s.worst_icf_df = std::max(s.worst_icf_df, df);
        s.worst_icf_use = std::max(s.worst_icf_use, df / tol);
        c.expect(df <= tol, where,
                 "ICF forces differ from the reference by %.3g N (limit %.3g N at sigma ratio "
                 "%.3g); %s",
                 df, tol, match->ratio, core_desc);
        verify_accepted(c, s, where, "ICF", rb, at, w, f, info, match->ratio, scale, data);
        if (cf_core_ok) {
            c.expect(info.solves == 1 && info.clamped_mask == 0u, where,
                     "CF accepted but ICF did not stop after its first solve: %s", core_desc);
        }
    } else {
        c.expect(!cf_core_ok, where, "CF accepted the pose but ICF rejected it: %s", core_desc);
    }
}

// ICF with its rank test switched off (rank_tol 0): at Z12's rank-5 clamp sets the Cholesky
// then runs on rounding noise, and only the residual test stands between a least-squares
// answer and an accepted distribution. Whatever it accepts must pass the Eigen check with
// the core's own documented tolerance, 1e-10 * 2^s.
void check_rank_off(Counter &c, Stats &s, const std::string &where, const Robot &rb,
                    const Mat6X &at, const Vec6 &w, double scale, endless_data_f64_t &data)
{
    endless_fd_opts_f64_t opts;
    endless_fd_opts_default_f64(&opts);
    opts.rank_tol = 0.0;
    double f[ENDLESS_MAX_CABLES];
    endless_fd_info_f64_t info;
    const endless_status_t st = endless_fd_icf_f64(&rb.model, &data, w.data(), &opts, f, &info);
    if (!c.expect(st == ENDLESS_OK || st == ENDLESS_E_INFEASIBLE, where,
                  "ICF with rank_tol 0 returned %d (%s, reason %s)", st, endless_status_str(st),
                  endless_fd_reason_str(info.reason))) {
        return;
    }
    if (st != ENDLESS_OK) {
        s.rank_off_rejected += info.reason == ENDLESS_FD_RESIDUAL;
        return;
    }
    s.rank_off_ok++;
    double res = 0.0;
    const std::string bad = eigen_check(rb, at, w, f, &res, kCoreResidualRel * scale);
    s.worst_rank_off_residual = std::max(s.worst_rank_off_residual, res);
    c.expect(bad.empty(), where,
             "ICF with rank_tol 0 accepted a distribution that fails the Eigen check: %s",
             bad.c_str());
}

// The checks must be able to refuse: a distribution in equilibrium, nudged by 1e-6 N on one
// cable, or pushed 1e-9 N past a bound, fails both eigen_check and the core's verify.
void self_test(Counter &c, const std::string &where, const Robot &rb, const Mat6X &at,
               const Vec6 &w, const double *f, const endless_data_f64_t &data)
{
    double res = 0.0;
    c.expect(eigen_check(rb, at, w, f, &res).empty(), where,
             "self-test: the CF result itself fails the Eigen check (residual %.3g)", res);
    for (int variant = 0; variant < 2; variant++) {
        double g[ENDLESS_MAX_CABLES];
        std::copy(f, f + rb.m, g);
        if (variant == 0) {
            g[0] += 1e-6;
        } else {
            g[1] = rb.f_max(1) + 1e-9;
        }
        const char *what = variant == 0 ? "a 1e-6 N change of f_1" : "f_2 1e-9 N above f_max";
        c.expect(!eigen_check(rb, at, w, g, &res).empty(), where,
                 "self-test: the Eigen check does not see %s", what);
        const endless_status_t vst =
            endless_fd_verify_f64(&rb.model, &data, w.data(), g, kVerifyResidual, nullptr);
        c.expect(vst == ENDLESS_E_INFEASIBLE, where,
                 "self-test: endless_fd_verify_f64 returns %d (%s) for %s", vst,
                 endless_status_str(vst), what);
    }
}

PoseSample sample_pose(endless_test_rng_t *rng, Stats &s)
{
    PoseSample p{};
    p.x = endless_test_rng_uniform(rng, -1.6, 1.6);
    p.y = endless_test_rng_uniform(rng, -1.6, 1.6);
    p.z = endless_test_rng_uniform(rng, 0.2, 2.8);
    p.yaw = endless_test_rng_uniform(rng, -kPi, kPi);
    if (endless_test_rng_uniform(rng, 0.0, 1.0) < 0.3) {
        p.roll = endless_test_rng_uniform(rng, -0.2, 0.2);
        p.pitch = endless_test_rng_uniform(rng, -0.2, 0.2);
        s.with_tilt++;
    }
    p.w.setZero();
    const double kind = endless_test_rng_uniform(rng, 0.0, 1.0);
    if (kind >= 0.5) {
        p.w(2) = -9.81; // a 1 kg platform
        if (kind >= 0.75) {
            for (int k = 3; k < 6; k++) {
                p.w(k) = endless_test_rng_uniform(rng, -0.2, 0.2);
            }
        }
        s.with_wrench++;
    }
    return p;
}

Stats run_robot(Counter &c, const Robot &rb, long poses, uint64_t seed)
{
    Stats s;
    endless_data_f64_t data;
    endless_model_fault_t fault{};
    if (!c.expect(endless_data_init_f64(&rb.model, &data, &fault) == ENDLESS_OK, rb.name,
                  "data_init failed (%s, cable %d)", endless_model_field_str(fault.field),
                  fault.cable)) {
        return s;
    }
    const double scale = std::ldexp(1.0, data.f_shift);
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, seed);
    bool self_tested = false;
    for (long k = 0; k < poses; k++) {
        const PoseSample p = sample_pose(&rng, s);
        const std::string where = pose_str(rb.name, k, p);
        endless_pose_f64_t pose;
        endless_test_pose_f64(p.x, p.y, p.z, p.roll, p.pitch, p.yaw, &pose);
        const endless_status_t st = endless_ik_f64(&rb.model, &pose, &data);
        if (!c.expect(st == ENDLESS_OK, where, "ik returned %d (%s)", st, endless_status_str(st))) {
            continue;
        }
        s.poses++;
        const Eigen::Matrix3d R = ref_rotation(p.roll, p.pitch, p.yaw);
        const RefIk ik = ref_ik(rb, Eigen::Vector3d(p.x, p.y, p.z), R);
        compare_ik(c, s, where, rb, ik, R, pose, data);

        const IcfRun icf = ref_icf(rb, ik.at, p.w, scale);
        const RefCf cf = ref_cf(rb, ik.at, p.w, scale, icf.first_ratio);
        const long cf_before = s.cf_core;
        compare_cf(c, s, where, rb, ik.at, p.w, cf, scale, data);
        const bool cf_core_ok = s.cf_core != cf_before;
        compare_icf(c, s, where, rb, ik.at, p.w, icf, scale, data, cf_core_ok);
        check_rank_off(c, s, where, rb, ik.at, p.w, scale, data);

        if (!self_tested && cf_core_ok) {
            double f[ENDLESS_MAX_CABLES];
            if (endless_fd_cf_f64(&rb.model, &data, p.w.data(), nullptr, f, nullptr) ==
                ENDLESS_OK) {
                self_test(c, where, rb, ik.at, p.w, f, data);
                self_tested = true;
            }
        }
    }
    // the comparison must not be vacuous: each robot has poses in every class
    c.expect(s.poses == poses, rb.name, "only %ld of %ld poses had a valid ik", s.poses, poses);
    c.expect(self_tested, rb.name, "no CF-feasible pose: the self-test did not run");
    c.expect(s.cf_ref > 0 && s.icf_ref > s.cf_ref && s.icf_ref < s.poses, rb.name,
             "degenerate sample: CF %ld, ICF %ld feasible of %ld poses", s.cf_ref, s.icf_ref,
             s.poses);
    c.expect(s.icf_both > 0, rb.name, "no ICF forces were compared");
    const double share = s.poses > 0 ? static_cast<double>(s.disagreements()) / s.poses : 0.0;
    c.expect(share <= kMaxDisagreeShare, rb.name,
             "%ld near-tie disagreements in %ld poses (%.2f %%, limit %.1f %%)", s.disagreements(),
             s.poses, 100.0 * share, 100.0 * kMaxDisagreeShare);
    return s;
}

void print_summary(const Robot &rb, const Stats &s)
{
    std::printf("%-12s %ld poses (%ld tilted, %ld with wrench): CF feasible %ld (ref %ld), "
                "ICF feasible %ld (ref %ld, %ld by ICF only)\n",
                rb.name.c_str(), s.poses, s.with_tilt, s.with_wrench, s.cf_core, s.cf_ref,
                s.icf_core, s.icf_ref, s.icf_only);
    std::printf("%-12s ref ICF rejects: too few %ld, rank %ld, residual %ld; sigma ratio: "
                "smallest solved %.2g, largest rejected %.2g\n",
                "", s.rej_too_few, s.rej_rank, s.rej_residual, s.min_ratio_solved,
                s.max_ratio_rejected);
    std::printf("%-12s near-tie disagreements %ld (%.2f %%: CF %ld, tie %ld, bound %ld, rank %ld, "
                "residual %ld)\n",
                "", s.disagreements(),
                s.poses > 0 ? 100.0 * static_cast<double>(s.disagreements()) / s.poses : 0.0,
                s.dis_cf, s.dis_tie, s.dis_bound, s.dis_rank, s.dis_residual);
    std::printf("%-12s worst |diff|: IK %.2g, CF %.2g N (%.0f %% of its tolerance), ICF %.2g N "
                "(%.0f %%, %ld poses); worst Eigen residual of accepted %.2g\n",
                "", s.worst_ik, s.worst_cf_df, 100.0 * s.worst_cf_use, s.worst_icf_df,
                100.0 * s.worst_icf_use, s.icf_both, s.worst_residual);
    std::printf("%-12s ICF with rank_tol 0: %ld accepted (worst Eigen residual %.2g), %ld "
                "refused by its residual test\n",
                "", s.rank_off_ok, s.worst_rank_off_residual, s.rank_off_rejected);
}

bool parse_count(const char *text, unsigned long long min, unsigned long long *out)
{
    char *end = nullptr;
    const unsigned long long v = std::strtoull(text, &end, 10);
    if (end == text || *end != '\0' || v < min || text[0] == '-') {
        return false;
    }
    *out = v;
    return true;
}

} // namespace

int main(int argc, char **argv)
{
    unsigned long long poses = 1250;
    unsigned long long seed = 1;
    if (argc > 3 || (argc > 1 && !parse_count(argv[1], 1, &poses)) ||
        (argc > 2 && !parse_count(argv[2], 0, &seed))) {
        std::fprintf(stderr, "usage: %s [poses_per_robot >= 1 [seed]]\n", argv[0]);
        return 2;
    }
    std::vector<Robot> robots;
    endless_model_f64_t m;
    endless_test_z12_paper(&m, 10.0);
    robots.push_back(make_robot("z12/f10", m));
    endless_test_z12_paper(&m, 100.0);
    robots.push_back(make_robot("z12/f100", m));
    endless_test_cube8(&m, 10.0);
    robots.push_back(make_robot("cube8/f10", m));
    endless_test_cube8(&m, 100.0);
    robots.push_back(make_robot("cube8/f100", m));

    Counter c;
    std::vector<Stats> stats;
    for (std::size_t r = 0; r < robots.size(); r++) {
        stats.push_back(run_robot(c, robots[r], static_cast<long>(poses), seed * 1000u + r + 1u));
    }
    for (std::size_t r = 0; r < robots.size(); r++) {
        print_summary(robots[r], stats[r]);
    }
    std::printf("%ld passed, %ld failed\n", c.passed, c.failed);
    return c.failed == 0 ? 0 : 1;
}
