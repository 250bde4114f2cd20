// Feasibility of a pose with each method: cf, icf and nearest through the C core, dykstra and exact
// (hyperplane shifting) here. Algorithms and tolerances: docs/feasibility.md.
#include "endless/host/feasibility.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__GNUC__) && defined(__x86_64__)
#include <cstdlib>
#include <immintrin.h>
#define ENDLESS_DYKSTRA_AVX 1
#endif

#include "endless/forces.h"
#include "endless/host/error.hpp"

namespace endless
{

Method parse_method(const std::string &name)
{
    if (name == "cf") {
        return Method::cf;
    }
    if (name == "icf") {
        return Method::icf;
    }
    if (name == "dykstra") {
        return Method::dykstra;
    }
    if (name == "exact") {
        return Method::exact;
    }
    if (name == "nearest") {
        return Method::nearest;
    }
    throw InputError("unknown method '" + name + "' (expected cf, icf, dykstra, exact or nearest)");
}

const char *method_name(Method m)
{
    switch (m) {
    case Method::cf: return "cf";
    case Method::icf: return "icf";
    case Method::dykstra: return "dykstra";
    case Method::exact: return "exact";
    case Method::nearest: return "nearest";
    }
    return "?";
}

WrenchSet WrenchSet::single(const Wrench &w)
{
    WrenchSet s;
    s.lo = w;
    s.hi = w;
    return s;
}

std::vector<Wrench> WrenchSet::vertices() const
{
    std::vector<int> free_axes;
    for (int k = 0; k < 6; k++) {
        if (lo[k] < hi[k]) {
            free_axes.push_back(k);
        }
    }
    std::vector<Wrench> out;
    const size_t n = size_t(1) << free_axes.size();
    out.reserve(n);
    for (size_t v = 0; v < n; v++) {
        Wrench w = lo;
        for (size_t b = 0; b < free_axes.size(); b++) {
            if ((v >> b) & 1u) {
                w[free_axes[b]] = hi[free_axes[b]];
            }
        }
        out.push_back(w);
    }
    return out;
}

namespace
{

constexpr int kMax = ENDLESS_MAX_CABLES;
// Equilibrium tolerance of every accepted force vector [N or N m] (feasibility.hpp).
constexpr double kResidualTol = 1e-6;
// A^T A is taken as singular (rank(A^T) < 6) below this Cholesky pivot ratio
// (pivot / largest diagonal). The smallest ratio over 20000 random poses (tilt +-0.3 rad)
// was 4e-3 for Z12 and 2e-7 for the 8-cable robot; an exactly rank-deficient structure
// matrix gives ~1e-17.
constexpr double kRankTol = 1e-12;
// Hyperplane shifting: a column whose part orthogonal to the columns already chosen is below
// this fraction of its length adds no dimension, and the subsets containing that prefix span
// less than 5 dimensions. Any unit normal gives a valid (necessary) inequality, so the only
// effect of this threshold is to skip nearly degenerate facets.
constexpr double kSpanTol = 1e-10;

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

} // namespace

struct PoseEvaluator::Impl {
    Method method;
    DykstraOptions dykstra;
    ExactOptions exact;
    endless_model_f64_t model;
    endless_data_f64_t data;
    long evaluations = 0;
    long nonconverged = 0;
    long hyperplane = 0;
    long without_forces = 0;
    long unresolved = 0;
    int m = 0;
    // feasible_warm: the clamp set of the last distribution it found (ICF's greedy one)
    uint32_t warm_clamped = 0, warm_at_max = 0;
    bool warm_valid = false;

    // per-evaluator scratch, fixed size (no allocation per evaluation)
    double lo[kMax], hi[kMax], mid[kMax], half[kMax];
    double colnorm[kMax];
    Mat6 gram;
    Eigen::LLT<Mat6> llt;
    bool full_rank = false;
    double xt[6][kMax]; // (A^T A)^-1 A^T: projection onto {A^T f = -w} is f - xt^T r
    // hyperplane shifting: coordinates of the columns and of the centre offset in the
    // orthogonal complement of the first L chosen columns (6 - L rows), L = 0..3
    double P0[6][kMax], P1[5][kMax], P2[4][kMax], P3[3][kMax];
    double g0[6], g1[5], g2[4], g3[3];

    bool ik(const Eigen::Vector3d &r, const Eigen::Matrix3d &R);
    void nearest(const Wrench &w, PoseResult &res);
    bool verdict(PoseEvaluator &ev, const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                 const Wrench &w, bool warm);
    void factor();
    bool run_dykstra(const Wrench &w, int max_iterations, PoseResult &res);
    template <int M> bool dykstra_kernel(const Wrench &w, int max_iterations, PoseResult &res);
    template <int M> bool run_avx(const Wrench &w, int max_iterations, PoseResult &res);
    bool use_avx = false;
    double hyperplane_margin(const Wrench &w);
};

namespace
{

// Householder reflection that maps column idx of `in` (k rows) onto the first axis; the
// other k - 1 rows of the reflected columns (and of g) are the coordinates in the orthogonal
// complement of that column, within the current subspace. Returns false when the column has
// no component there (it adds no dimension).
template <int K>
bool reflect(const double (&in)[K][kMax], const double (&gin)[K], int m, int idx, double scale,
             double (&out)[K - 1][kMax], double (&gout)[K - 1])
{
    double v[K];
    double nn = 0.0;
    for (int r = 0; r < K; r++) {
        v[r] = in[r][idx];
        nn += v[r] * v[r];
    }
    const double n = std::sqrt(nn);
    if (!(n > kSpanTol * scale)) {
        return false;
    }
    v[0] += v[0] >= 0.0 ? n : -n;
    double vv = 0.0;
    for (int r = 0; r < K; r++) {
        vv += v[r] * v[r];
    }
    const double beta = 2.0 / vv;
    for (int j = 0; j < m; j++) {
        double d = 0.0;
        for (int r = 0; r < K; r++) {
            d += v[r] * in[r][j];
        }
        d *= beta;
        for (int r = 1; r < K; r++) {
            out[r - 1][j] = in[r][j] - d * v[r];
        }
    }
    double d = 0.0;
    for (int r = 0; r < K; r++) {
        d += v[r] * gin[r];
    }
    d *= beta;
    for (int r = 1; r < K; r++) {
        gout[r - 1] = gin[r] - d * v[r];
    }
    return true;
}

} // namespace

#ifdef ENDLESS_DYKSTRA_AVX
// Outcome of dykstra_avx.
enum class AvxEnd { converged, separated, cap };

// The Dykstra iteration of run_dykstra for M = 8 or 12 cables with 256-bit AVX vectors (no
// FMA: every product is rounded before its sum, as in the portable kernel), for x86-64
// processors that have AVX (chosen at run time). The same operations in the same order as
// dykstra_kernel, so the iterates are bit-identical. A: column i = A^T(:, i) in rows 0..5,
// rows 6 and 7 zero; X: the rows of (A^T A)^-1 A^T; w8: w, then two zeros. On return x
// holds the last box iterate and *iterations the iterations done.
template <int M>
__attribute__((target("avx"))) AvxEnd
dykstra_avx(const double (&A)[M][8], const double (&X)[6][kMax], const double *lo, const double *hi,
            const double *mid, const double *half, const double (&w8)[8], double tolerance,
            int max_iterations, double (&x)[kMax], int *iterations)
{
    constexpr int B = M / 4;
    static_assert(M % 4 == 0, "blocks of four cables");
    const __m256d sign = _mm256_set1_pd(-0.0);
    __m256d xv[B], qv[B], lov[B], hiv[B];
    for (int b = 0; b < B; b++) {
        xv[b] = _mm256_loadu_pd(mid + 4 * b);
        qv[b] = _mm256_setzero_pd();
        lov[b] = _mm256_loadu_pd(lo + 4 * b);
        hiv[b] = _mm256_loadu_pd(hi + 4 * b);
    }
    const __m256d w0 = _mm256_loadu_pd(w8), w1 = _mm256_loadu_pd(w8 + 4);
    double change = std::numeric_limits<double>::infinity();
    *iterations = 0;
    for (int it = 0;; it++) {
        alignas(32) double xs[M];
        for (int b = 0; b < B; b++) {
            _mm256_store_pd(xs + 4 * b, xv[b]);
        }
        // r = A^T x + w, each component summed in the order i = 0..M-1
        __m256d r0 = w0, r1 = w1;
        for (int i = 0; i < M; i++) {
            const __m256d xi = _mm256_set1_pd(xs[i]);
            r0 = _mm256_add_pd(r0, _mm256_mul_pd(_mm256_loadu_pd(A[i]), xi));
            r1 = _mm256_add_pd(r1, _mm256_mul_pd(_mm256_loadu_pd(A[i] + 4), xi));
        }
        alignas(32) double r[8];
        _mm256_store_pd(r, r0);
        _mm256_store_pd(r + 4, r1);
        double resid = 0.0;
        for (int a = 0; a < 6; a++) {
            resid = std::max(resid, std::fabs(r[a]));
        }
        if ((change < tolerance && resid <= kResidualTol) || resid == 0.0) {
            std::copy(xs, xs + M, x);
            return AvxEnd::converged;
        }
        if (it == max_iterations) {
            std::copy(xs, xs + M, x);
            return AvxEnd::cap;
        }
        *iterations = it + 1;
        // d = A (A^T A)^-1 r
        __m256d dv[B];
        {
            const __m256d ra = _mm256_set1_pd(r[0]);
            for (int b = 0; b < B; b++) {
                dv[b] = _mm256_mul_pd(_mm256_loadu_pd(X[0] + 4 * b), ra);
            }
        }
        for (int a = 1; a < 6; a++) {
            const __m256d ra = _mm256_set1_pd(r[a]);
            for (int b = 0; b < B; b++) {
                dv[b] = _mm256_add_pd(dv[b], _mm256_mul_pd(_mm256_loadu_pd(X[a] + 4 * b), ra));
            }
        }
        if ((it & 7) == 7) { // the separation test of dykstra_kernel, term by term
            alignas(32) double d[M];
            for (int b = 0; b < B; b++) {
                _mm256_store_pd(d + 4 * b, dv[b]);
            }
            double off = 0.0, off_abs = 0.0, support = 0.0;
            for (int i = 0; i < M; i++) {
                off += d[i] * (mid[i] - xs[i] + d[i]);
                off_abs += std::fabs(d[i]) * (std::fabs(mid[i] - xs[i]) + std::fabs(d[i]));
                support += std::fabs(d[i]) * half[i];
            }
            if (std::fabs(off) - support > 1e-9 * (support + off_abs)) {
                std::copy(xs, xs + M, x);
                return AvxEnd::separated;
            }
        }
        // z = x - d + q; x' = min(max(z, lo), hi) with std::max / std::min's operand order
        __m256d cv = _mm256_setzero_pd();
        for (int b = 0; b < B; b++) {
            const __m256d z = _mm256_add_pd(_mm256_sub_pd(xv[b], dv[b]), qv[b]);
            const __m256d xn = _mm256_min_pd(hiv[b], _mm256_max_pd(lov[b], z));
            qv[b] = _mm256_sub_pd(z, xn);
            cv = _mm256_max_pd(cv, _mm256_andnot_pd(sign, _mm256_sub_pd(xn, xv[b])));
            xv[b] = xn;
        }
        alignas(32) double c4[4];
        _mm256_store_pd(c4, cv);
        change = std::max(std::max(c4[0], c4[1]), std::max(c4[2], c4[3]));
    }
}

// AVX kernels are used when the processor has AVX, unless ENDLESS_DYKSTRA_KERNEL=portable
// (the tests compare both with the plain loops).
bool avx_wanted()
{
    const char *k = std::getenv("ENDLESS_DYKSTRA_KERNEL");
    if (k != nullptr && std::string(k) == "portable") {
        return false;
    }
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx");
}
#endif

bool PoseEvaluator::Impl::ik(const Eigen::Vector3d &r, const Eigen::Matrix3d &R)
{
    endless_pose_f64_t pose;
    for (int k = 0; k < 3; k++) {
        pose.r[k] = r[k];
        for (int j = 0; j < 3; j++) {
            pose.R[3 * k + j] = R(k, j);
        }
    }
    return endless_ik_f64(&model, &pose, &data) == ENDLESS_OK;
}

// A^T A of the pose of the last ik, its Cholesky factor with the rank check, and
// (A^T A)^-1 A^T for the affine projection.
void PoseEvaluator::Impl::factor()
{
    for (int a = 0; a < 6; a++) {
        for (int b = a; b < 6; b++) {
            double sum = 0.0;
            for (int i = 0; i < m; i++) {
                sum += data.at[a][i] * data.at[b][i];
            }
            gram(a, b) = sum;
            gram(b, a) = sum;
        }
    }
    llt.compute(gram);
    full_rank = false;
    if (llt.info() != Eigen::Success) {
        return;
    }
    const double dmax = gram.diagonal().maxCoeff();
    const auto L = llt.matrixLLT();
    for (int k = 0; k < 6; k++) {
        if (!(L(k, k) * L(k, k) > kRankTol * dmax)) {
            return;
        }
    }
    full_rank = true;
    for (int i = 0; i < m; i++) {
        Vec6 col;
        for (int a = 0; a < 6; a++) {
            col[a] = data.at[a][i];
        }
        llt.solveInPlace(col);
        for (int a = 0; a < 6; a++) {
            xt[a][i] = col[a];
        }
    }
}

// Dykstra from f_m: y = P_affine(x), x' = P_box(y + q), q' = y + q - x'. The affine set
// needs no correction term (its projection is affine, the correction would stay in the range
// of A and cancel). Needs factor().
// Feasible: the box iterate moved less than the tolerance and its residual is within
// kResidualTol (then it is verified by the core). Infeasible with converged = true: a
// separating hyperplane was found. The projection step d = x - y = A (A^T A)^-1 r (r = A^T x
// + w) equals A c for the wrench direction c = (A^T A)^-1 r, and any c with
//   |c^T (A^T f_m + w)| > sum_i |c^T a_i| half_i,  c^T (A^T f_m + w) = d^T (f_m - x) + d^T d
// proves that -w is outside the available wrench set (the support-function test of the exact
// method). When the sets do not meet, d converges to the gap vector, whose c separates, so
// the test eventually fires. Infeasible with converged = false: the iteration cap.
bool PoseEvaluator::Impl::run_dykstra(const Wrench &w, int max_iterations, PoseResult &res)
{
    res.iterations = 0;
    res.converged = false;
    if (!full_rank) {
        res.converged = true;
        return false;
    }
    // the cable counts of the shipped robots get a kernel whose loops have a compile-time
    // length (fully unrolled and vectorised); any other m takes the general one
#ifdef ENDLESS_DYKSTRA_AVX
    if (use_avx && (m == 8 || m == 12)) {
        return m == 8 ? run_avx<8>(w, max_iterations, res) : run_avx<12>(w, max_iterations, res);
    }
#endif
    switch (m) {
    case 8: return dykstra_kernel<8>(w, max_iterations, res);
    case 12: return dykstra_kernel<12>(w, max_iterations, res);
    default: return dykstra_kernel<0>(w, max_iterations, res);
    }
}

#ifdef ENDLESS_DYKSTRA_AVX
template <int M>
bool PoseEvaluator::Impl::run_avx(const Wrench &w, int max_iterations, PoseResult &res)
{
    alignas(32) double A[M][8];
    for (int i = 0; i < M; i++) {
        for (int a = 0; a < 6; a++) {
            A[i][a] = data.at[a][i];
        }
        A[i][6] = A[i][7] = 0.0;
    }
    alignas(32) double w8[8] = {w[0], w[1], w[2], w[3], w[4], w[5], 0.0, 0.0};
    double fs[kMax];
    const AvxEnd end = dykstra_avx<M>(A, xt, lo, hi, mid, half, w8, dykstra.tolerance,
                                      max_iterations, fs, &res.iterations);
    if (end == AvxEnd::cap) {
        return false;
    }
    res.converged = true;
    if (end == AvxEnd::separated ||
        endless_fd_verify_f64(&model, &data, w.data(), fs, kResidualTol, nullptr) != ENDLESS_OK) {
        return false;
    }
    res.forces = Eigen::Map<const Eigen::VectorXd>(fs, M);
    return true;
}
#endif

// The iteration of run_dykstra for M cables (M = 0: m from the model). Every sum is formed
// in the same order whatever M, so all kernels give bit-identical iterates. r = A^T x + w is
// accumulated column by column from the copy A of A^T (six independent sums, one per
// wrench component, each in the order i = 0..m-1), which vectorises over the components
// instead of being six serial reductions.
template <int M>
bool PoseEvaluator::Impl::dykstra_kernel(const Wrench &w, int max_iterations, PoseResult &res)
{
    // fixed-size Eigen types for M > 0, bounded (no heap) dynamic ones for M = 0
    constexpr int N = M > 0 ? M : Eigen::Dynamic;
    constexpr int NMax = M > 0 ? M : kMax;
    using VecM = Eigen::Matrix<double, N, 1, Eigen::ColMajor, NMax, 1>;
    using MatA = Eigen::Matrix<double, 6, N, Eigen::ColMajor, 6, NMax>;
    using MatX = Eigen::Matrix<double, N, 6, Eigen::ColMajor, NMax, 6>;
    const int n = M > 0 ? M : m;
    MatA A(6, n); // A^T
    MatX X(n, 6); // ((A^T A)^-1 A^T)^T
    VecM lo_v(n), hi_v(n), mid_v(n), half_v(n), x(n), q(n), d(n);
    for (int i = 0; i < n; i++) {
        for (int a = 0; a < 6; a++) {
            A(a, i) = data.at[a][i];
            X(i, a) = xt[a][i];
        }
        lo_v[i] = lo[i];
        hi_v[i] = hi[i];
        mid_v[i] = mid[i];
        half_v[i] = half[i];
    }
    x = mid_v;
    q.setZero();
    double change = std::numeric_limits<double>::infinity();
    for (int it = 0;; it++) { // ends at it == max_iterations at the latest
        Vec6 r = w;
        for (int i = 0; i < n; i++) {
            r += A.col(i) * x[i];
        }
        const double resid = r.cwiseAbs().maxCoeff();
        if ((change < dykstra.tolerance && resid <= kResidualTol) || resid == 0.0) {
            res.converged = true;
            double fs[kMax];
            for (int i = 0; i < n; i++) {
                fs[i] = x[i];
            }
            if (endless_fd_verify_f64(&model, &data, w.data(), fs, kResidualTol, nullptr) !=
                ENDLESS_OK) {
                return false;
            }
            res.forces = Eigen::Map<const Eigen::VectorXd>(fs, n);
            return true;
        }
        if (it == max_iterations) {
            break;
        }
        res.iterations = it + 1;
        // d = A (A^T A)^-1 r, the affine projection step: this is where Dykstra spends its
        // time
        d = X.col(0) * r[0];
        for (int a = 1; a < 6; a++) {
            d += X.col(a) * r[a];
        }
        // the separation test costs as much as the step: every 8th iteration is enough to
        // stop early on infeasible poses
        if ((it & 7) == 7) {
            double off = 0.0, off_abs = 0.0, support = 0.0;
            for (int i = 0; i < n; i++) {
                off += d[i] * (mid_v[i] - x[i] + d[i]);
                off_abs += std::fabs(d[i]) * (std::fabs(mid_v[i] - x[i]) + std::fabs(d[i]));
                support += std::fabs(d[i]) * half_v[i];
            }
            if (std::fabs(off) - support > 1e-9 * (support + off_abs)) {
                res.converged = true;
                return false;
            }
        }
        const VecM z = x - d + q;
        const VecM xn = z.cwiseMax(lo_v).cwiseMin(hi_v);
        q = z - xn;
        change = (xn - x).cwiseAbs().maxCoeff();
        x = xn;
    }
    return false;
}

// Capacity margin of -w in Z = {A^T f : lo <= f <= hi} (needs factor()). Z = A^T f_m +
// sum_i [-half_i, half_i] a_i, so for a unit normal c its support is c^T A^T f_m +
// sum_i |c^T a_i| half_i and both facets of c give the margin
//   sum_i |c^T a_i| half_i - |c^T g|,  g = A^T f_m + w.
// The facet normals are the normals of every 5-column subset spanning 5 dimensions. They are
// enumerated depth first: after each chosen column a Householder reflection drops one
// dimension, so after three columns every quantity lives in a 3-D complement, where the
// normal of the remaining pair (j, l) is the cross product of their coordinates.
double PoseEvaluator::Impl::hyperplane_margin(const Wrench &w)
{
    if (!full_rank) {
        // Z is flat: no interior, so infeasible; margin = -(distance of -w to range(A^T)).
        Eigen::SelfAdjointEigenSolver<Mat6> es(gram);
        const double lmax = es.eigenvalues().maxCoeff();
        double d2 = 0.0;
        for (int k = 0; k < 6; k++) {
            if (es.eigenvalues()[k] <= std::sqrt(kRankTol) * lmax) {
                const double p = es.eigenvectors().col(k).dot(w);
                d2 += p * p;
            }
        }
        return d2 > 0.0 ? -std::sqrt(d2) : 0.0;
    }
    for (int i = 0; i < m; i++) {
        colnorm[i] = 0.0;
    }
    for (int a = 0; a < 6; a++) {
        double sum = w[a];
        for (int i = 0; i < m; i++) {
            P0[a][i] = data.at[a][i];
            sum += data.at[a][i] * mid[i];
            colnorm[i] += data.at[a][i] * data.at[a][i];
        }
        g0[a] = sum;
    }
    for (int i = 0; i < m; i++) {
        colnorm[i] = std::sqrt(colnorm[i]);
    }
    double best = std::numeric_limits<double>::infinity();
    for (int i1 = 0; i1 + 5 <= m; i1++) {
        if (!reflect<6>(P0, g0, m, i1, colnorm[i1], P1, g1)) {
            continue;
        }
        for (int i2 = i1 + 1; i2 + 4 <= m; i2++) {
            if (!reflect<5>(P1, g1, m, i2, colnorm[i2], P2, g2)) {
                continue;
            }
            for (int i3 = i2 + 1; i3 + 3 <= m; i3++) {
                if (!reflect<4>(P2, g2, m, i3, colnorm[i3], P3, g3)) {
                    continue;
                }
                for (int j = i3 + 1; j + 2 <= m; j++) {
                    const double pj0 = P3[0][j], pj1 = P3[1][j], pj2 = P3[2][j];
                    for (int l = j + 1; l < m; l++) {
                        const double c0 = pj1 * P3[2][l] - pj2 * P3[1][l];
                        const double c1 = pj2 * P3[0][l] - pj0 * P3[2][l];
                        const double c2 = pj0 * P3[1][l] - pj1 * P3[0][l];
                        const double nc = std::sqrt(c0 * c0 + c1 * c1 + c2 * c2);
                        if (!(nc > kSpanTol * colnorm[j] * colnorm[l])) {
                            continue;
                        }
                        double support = 0.0;
                        for (int i = 0; i < m; i++) {
                            support +=
                                std::fabs(c0 * P3[0][i] + c1 * P3[1][i] + c2 * P3[2][i]) * half[i];
                        }
                        const double off = std::fabs(c0 * g3[0] + c1 * g3[1] + c2 * g3[2]);
                        best = std::min(best, (support - off) / nc);
                    }
                }
            }
        }
    }
    // full rank guarantees a spanning subset, hence at least one facet
    return best;
}

PoseEvaluator::PoseEvaluator(const Robot &robot, Method method, const DykstraOptions &dykstra)
    : PoseEvaluator(robot, method, dykstra, ExactOptions{})
{
}

PoseEvaluator::PoseEvaluator(const Robot &robot, Method method, const DykstraOptions &dykstra,
                             const ExactOptions &exact)
    : impl_(std::make_unique<Impl>())
{
    if (!(dykstra.tolerance > 0.0) || !std::isfinite(dykstra.tolerance)) {
        throw InputError("Dykstra tolerance: expected a finite number > 0, found " +
                         std::to_string(dykstra.tolerance));
    }
    if (dykstra.max_iterations < 1) {
        throw InputError("Dykstra iteration cap: expected an integer >= 1, found " +
                         std::to_string(dykstra.max_iterations));
    }
    if (exact.force_iterations < 1) {
        throw InputError("exact force search iteration cap: expected an integer >= 1, found " +
                         std::to_string(exact.force_iterations));
    }
    Impl &s = *impl_;
    s.method = method;
    s.dykstra = dykstra;
    s.exact = exact;
    s.model = robot.model();
    if (endless_data_init_f64(&s.model, &s.data, nullptr) != ENDLESS_OK) {
        throw InputError("robot model rejected by the core");
    }
    s.m = s.model.m;
#ifdef ENDLESS_DYKSTRA_AVX
    s.use_avx = avx_wanted();
#endif
    for (int i = 0; i < s.m; i++) {
        s.lo[i] = s.model.f_min[i];
        s.hi[i] = s.model.f_max[i];
        s.mid[i] = 0.5 * (s.lo[i] + s.hi[i]);
        s.half[i] = 0.5 * (s.hi[i] - s.lo[i]);
    }
}

// nearest at the pose of the last ik
void PoseEvaluator::Impl::nearest(const Wrench &w, PoseResult &res)
{
    // the host affords the largest cap: only degenerate poses need more than 30 steps
    endless_fd_opts_f64_t opts;
    endless_fd_opts_default_f64(&opts);
    opts.max_iter = ENDLESS_FD_NEAREST_MAX_ITER;
    endless_fd_info_f64_t info;
    double f[ENDLESS_MAX_CABLES];
    const endless_status_t st =
        endless_fd_nearest_f64(&model, &data, w.data(), &opts, nullptr, f, &info);
    res.iterations = info.iterations;
    if (st == ENDLESS_OK) {
        res.feasible = true;
        res.forces = Eigen::Map<Eigen::VectorXd>(f, m);
    } else if (info.reason == ENDLESS_FD_MAXITER) {
        res.converged = false;
        unresolved++;
    }
}

PoseEvaluator::~PoseEvaluator() = default;
PoseEvaluator::PoseEvaluator(PoseEvaluator &&) noexcept = default;

PoseResult PoseEvaluator::evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                                   const Wrench &w)
{
    Impl &s = *impl_;
    s.evaluations++;
    PoseResult res;
    if (!w.allFinite() || !s.ik(r, R)) {
        return res; // a zero-length cable, a non-finite pose or wrench: not feasible
    }
    double f[ENDLESS_MAX_CABLES];
    switch (s.method) {
    case Method::cf:
    case Method::icf: {
        const endless_status_t st =
            s.method == Method::cf
                ? endless_fd_cf_f64(&s.model, &s.data, w.data(), nullptr, f, nullptr)
                : endless_fd_icf_f64(&s.model, &s.data, w.data(), nullptr, f, nullptr);
        if (st == ENDLESS_OK) {
            res.feasible = true;
            res.forces = Eigen::Map<Eigen::VectorXd>(f, s.m);
        }
        return res;
    }
    case Method::nearest: s.nearest(w, res); return res;
    case Method::dykstra:
        s.factor();
        res.feasible = s.run_dykstra(w, s.dykstra.max_iterations, res);
        if (!res.converged) {
            s.nonconverged++;
        }
        return res;
    case Method::exact: {
        const bool icf_ok =
            endless_fd_icf_f64(&s.model, &s.data, w.data(), nullptr, f, nullptr) == ENDLESS_OK;
        if (icf_ok) {
            res.feasible = true;
            res.forces = Eigen::Map<Eigen::VectorXd>(f, s.m);
            if (!s.exact.margin_always) {
                return res;
            }
        }
        s.factor();
        res.margin = s.hyperplane_margin(w);
        res.has_margin = true;
        if (icf_ok) {
            return res;
        }
        s.hyperplane++;
        res.feasible = s.full_rank && res.margin >= 0.0;
        if (res.feasible && s.exact.forces) {
            // feasibility is settled, only a force vector is wanted: a longer run is worth it
            PoseResult d;
            if (s.run_dykstra(w, s.exact.force_iterations, d)) {
                res.forces = std::move(d.forces);
            } else {
                s.without_forces++;
            }
            res.iterations = d.iterations;
        }
        return res;
    }
    }
    return res;
}

PoseResult PoseEvaluator::evaluate(const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                                   const WrenchSet &ws)
{
    PoseResult last;
    double margin = std::numeric_limits<double>::infinity();
    bool all_margins = true;
    for (const Wrench &w : ws.vertices()) {
        last = evaluate(r, R, w);
        if (!last.feasible) {
            return last; // exact: the failing vertex's margin (< 0)
        }
        all_margins = all_margins && last.has_margin;
        margin = std::min(margin, last.margin);
    }
    last.has_margin = all_margins;
    if (all_margins) {
        last.margin = margin;
    }
    return last;
}

// feasible() and feasible_warm(): nearest's verdict, ICF first (from the last clamp set when
// warm: the clamp set found is the next pose's start); a verified distribution proves the pose
// feasible, else nearest decides
bool PoseEvaluator::Impl::verdict(PoseEvaluator &ev, const Eigen::Vector3d &r,
                                  const Eigen::Matrix3d &R, const Wrench &w, bool warm)
{
    if (method != Method::nearest) {
        return ev.evaluate(r, R, w).feasible;
    }
    evaluations++;
    if (!w.allFinite() || !ik(r, R)) {
        return false;
    }
    double f[ENDLESS_MAX_CABLES];
    endless_fd_info_f64_t info;
    if ((warm && warm_valid &&
         endless_fd_icf_warm_f64(&model, &data, w.data(), nullptr, warm_clamped, warm_at_max, f,
                                 &info) == ENDLESS_OK) ||
        endless_fd_icf_f64(&model, &data, w.data(), nullptr, f, &info) == ENDLESS_OK) {
        if (warm) {
            warm_clamped = info.clamped_mask;
            warm_at_max = 0;
            for (int i = 0; i < m; i++) {
                if ((info.clamped_mask >> i & 1u) != 0u && f[i] == model.f_max[i]) {
                    warm_at_max |= 1u << i;
                }
            }
            warm_valid = true;
        }
        return true;
    }
    PoseResult res;
    nearest(w, res);
    return res.feasible;
}

bool PoseEvaluator::feasible(const Eigen::Vector3d &r, const Eigen::Matrix3d &R, const Wrench &w)
{
    return impl_->verdict(*this, r, R, w, false);
}

bool PoseEvaluator::feasible_warm(const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                                  const Wrench &w)
{
    return impl_->verdict(*this, r, R, w, true);
}

void PoseEvaluator::reset_warm()
{
    impl_->warm_valid = false;
}

double PoseEvaluator::capacity_margin(const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                                      const Wrench &w)
{
    Impl &s = *impl_;
    if (!w.allFinite() || !s.ik(r, R)) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    s.factor();
    return s.hyperplane_margin(w);
}

long PoseEvaluator::evaluations() const
{
    return impl_->evaluations;
}
long PoseEvaluator::dykstra_nonconverged() const
{
    return impl_->nonconverged;
}
long PoseEvaluator::exact_hyperplane() const
{
    return impl_->hyperplane;
}
long PoseEvaluator::exact_without_forces() const
{
    return impl_->without_forces;
}
long PoseEvaluator::nearest_unresolved() const
{
    return impl_->unresolved;
}

double capacity_margin(const Robot &robot, const Eigen::Vector3d &r, const Eigen::Matrix3d &R,
                       const Wrench &w)
{
    PoseEvaluator ev(robot, Method::exact);
    return ev.capacity_margin(r, R, w);
}

} // namespace endless
