/* Closed-form, improved closed-form and nearest force distribution, and verification
 * (one source for every number format). */
#include <stddef.h>

#include "endless/forces.h"

#include "sc.h"

void ENDLESS_N(fd_opts_default)(ENDLESS_T(fd_opts) * opts)
{
    if (opts == NULL) {
        return;
    }
#if defined(ENDLESS_FMT_F64)
    opts->residual_rel = 1e-10;
    opts->rank_tol = 1e-9;
#elif defined(ENDLESS_FMT_F32)
    opts->residual_rel = 2e-5f;
    opts->rank_tol = 1e-5f;
#else
    opts->residual_rel = SC_ONE >> 10;
    opts->rank_tol = SC_ONE >> 15;
#endif
    opts->max_iter = (uint8_t)ENDLESS_FD_NEAREST_DEFAULT_ITER;
}

static void info_reset(ENDLESS_T(fd_info) * info)
{
    info->reason = ENDLESS_FD_OK;
    info->solves = 0;
    info->clamped = 0;
    info->clamped_mask = 0;
    info->worst_cable = -1;
    info->residual = SC_ZERO;
    info->pivot_ratio = SC_ZERO;
    info->iterations = 0;
    info->row_shift = 0;
}

/* max_k |(A^T f + w)_k| in the accumulator (N or N m) */
static acc_t residual_acc(sc_flags_t *fl, const ENDLESS_T(data) * d, const sc_t *w, const sc_t *f)
{
    acc_t worst = acc_zero();
    for (int k = 0; k < 6; k++) {
        acc_t s = (w != NULL) ? acc_of(w[k]) : acc_zero();
        for (uint8_t i = 0; i < d->m; i++) {
            s = acc_mac(fl, s, d->at[k][i], f[i]);
        }
        s = acc_abs(s);
        if (!(s <= worst)) { /* also catches NaN */
            worst = s;
        }
    }
    return worst;
}

/* Common entry checks; scales the wrench. Returns ENDLESS_OK or the error. */
static endless_status_t prepare(const ENDLESS_T(model) * model, ENDLESS_T(data) * d, const sc_t *w,
                                const sc_t *f, sc_t ws[6])
{
    if (model == NULL || d == NULL || f == NULL) {
        return ENDLESS_E_ARG;
    }
    if (d->ik_valid == 0u || d->m != model->m) {
        return ENDLESS_E_ARG;
    }
    sc_flags_t fl = 0;
    const int neg_s = -(int)d->f_shift;
    for (int k = 0; k < 6; k++) {
        sc_t wk = (w != NULL) ? w[k] : SC_ZERO;
        if (!sc_isfinite(wk)) {
            return ENDLESS_E_NONFINITE;
        }
        ws[k] = sc_ldexp(&fl, wk, neg_s);
    }
    return (fl != 0u) ? ENDLESS_E_OVERFLOW : ENDLESS_OK;
}

/* A^T A over all cables (lower triangle and its mirror); ICF removes cables by downdates */
static void gram_build(sc_flags_t *fl, ENDLESS_T(data) * d)
{
    for (int r = 0; r < 6; r++) {
        for (int c = 0; c <= r; c++) {
            /* two partial sums: independent chains the compiler can pair in SIMD lanes */
            acc_t s0 = acc_zero();
            acc_t s1 = acc_zero();
            uint8_t i = 0;
            for (; (uint8_t)(i + 1u) < d->m; i = (uint8_t)(i + 2u)) {
                s0 = acc_mac(fl, s0, d->at[r][i], d->at[c][i]);
                s1 = acc_mac(fl, s1, d->at[r][i + 1u], d->at[c][i + 1u]);
            }
            if (i < d->m) {
                s0 = acc_mac(fl, s0, d->at[r][i], d->at[c][i]);
            }
            const acc_t s = acc_add(fl, s0, s1);
            d->gram[6 * r + c] = s;
            d->gram[6 * c + r] = s;
        }
    }
}

/* remove cable j from A^T A (exact in q16, whose accumulator sums are exact) */
static void gram_downdate(sc_flags_t *fl, ENDLESS_T(data) * d, uint8_t j)
{
    for (int r = 0; r < 6; r++) {
        for (int c = 0; c <= r; c++) {
            acc_t s = acc_mac(fl, d->gram[6 * r + c], sc_neg(d->at[r][j]), d->at[c][j]);
            d->gram[6 * r + c] = s;
            d->gram[6 * c + r] = s;
        }
    }
}

/* v = w_s + A^T f_m over all cables (accumulator, scaled): the right-hand side of the
 * first solve. ICF updates it as cables are clamped (vacc_clamp). */
static void vacc_init(sc_flags_t *fl, const ENDLESS_T(data) * d, const sc_t ws[6], acc_t v[6])
{
    for (int k = 0; k < 6; k++) {
        acc_t s = acc_of(ws[k]);
        for (uint8_t i = 0; i < d->m; i++) {
            s = acc_mac(fl, s, d->at[k][i], d->fm_s[i]);
        }
        v[k] = s;
    }
}

/* cable j leaves the free set at force `bound`: its term moves from A_F^T f_m to the wrench */
static void vacc_clamp(sc_flags_t *fl, const ENDLESS_T(data) * d, uint8_t j, sc_t bound, acc_t v[6])
{
    for (int k = 0; k < 6; k++) {
        v[k] = acc_mac(fl, acc_mac(fl, v[k], d->at[k][j], bound), sc_neg(d->at[k][j]), d->fm_s[j]);
    }
}

/* One closed-form solve over the free cables: fs_i = fm_i - A_i (A_F^T A_F)^-1 v, where
 * v = w_s + (clamped forces) + A_F^T f_m is kept by the caller in the accumulator. */
static endless_status_t solve_free(sc_flags_t *fl, ENDLESS_T(data) * d, const acc_t vacc[6],
                                   uint32_t clamped, sc_t rank_tol)
{
    sc_t v[6];
    for (int k = 0; k < 6; k++) {
        v[k] = acc_get(fl, vacc[k]);
    }
    endless_status_t st = ENDLESS_N(chol6_factor)(6, d->gram, rank_tol, &d->chol);
    if (st != ENDLESS_OK) {
        return st;
    }
    sc_t y[6];
    st = ENDLESS_N(chol6_solve)(&d->chol, v, y);
    if (st != ENDLESS_OK) {
        return st;
    }
    for (uint8_t i = 0; i < d->m; i++) {
        if ((clamped & (1u << i)) == 0u) {
            acc_t s = acc_of(d->fm_s[i]);
            for (int k = 0; k < 6; k++) {
                s = acc_mac(fl, s, sc_neg(d->at[k][i]), y[k]);
            }
            d->fs[i] = acc_get(fl, s);
        }
    }
    return ENDLESS_OK;
}

/* worst bound violation among the free cables (scaled); -1 if none */
static int worst_violator(const ENDLESS_T(data) * d, uint32_t clamped, sc_t *excess_out)
{
    int worst = -1;
    sc_t excess = SC_ZERO;
    for (uint8_t i = 0; i < d->m; i++) {
        if ((clamped & (1u << i)) != 0u) {
            continue;
        }
        sc_flags_t ignored = 0; /* a saturated excess is still the largest */
        sc_t e = SC_ZERO;
        if (d->fs[i] < d->lo_s[i]) {
            e = sc_sub(&ignored, d->lo_s[i], d->fs[i]);
        } else if (d->fs[i] > d->hi_s[i]) {
            e = sc_sub(&ignored, d->fs[i], d->hi_s[i]);
        }
        if (e > excess) {
            excess = e;
            worst = (int)i;
        }
    }
    *excess_out = excess;
    return worst;
}

/* forces in newtons from the scaled iterate; clamped cables get their exact model bound */
static void write_forces(sc_flags_t *fl, const ENDLESS_T(model) * model, const ENDLESS_T(data) * d,
                         uint32_t clamped, uint32_t at_max, sc_t f[])
{
    for (uint8_t i = 0; i < d->m; i++) {
        if ((clamped & (1u << i)) != 0u) {
            f[i] = ((at_max & (1u << i)) != 0u) ? model->f_max[i] : model->f_min[i];
        } else {
            f[i] = sc_ldexp(fl, d->fs[i], (int)d->f_shift);
        }
    }
}

/* shared tail: verify the residual of f, fill info, map to a status */
static endless_status_t finish(sc_flags_t *fl, const ENDLESS_T(data) * d, const sc_t *w,
                               const sc_t f[], const ENDLESS_T(fd_opts) * o,
                               ENDLESS_T(fd_info) * info)
{
    sc_flags_t report_fl = 0;
    acc_t res = residual_acc(fl, d, w, f);
    info->residual = acc_get(&report_fl, res);
    if (*fl != 0u) {
        info->reason = ENDLESS_FD_NUMERIC;
        return ENDLESS_E_OVERFLOW;
    }
    for (uint8_t i = 0; i < d->m; i++) {
        if (!sc_isfinite(f[i])) {
            info->reason = ENDLESS_FD_NUMERIC;
            return ENDLESS_E_NONFINITE;
        }
    }
    acc_t tol = acc_of(sc_ldexp(&report_fl, o->residual_rel, (int)d->f_shift));
    if (!(res <= tol)) {
        info->reason = ENDLESS_FD_RESIDUAL;
        return ENDLESS_E_INFEASIBLE;
    }
    info->reason = ENDLESS_FD_OK;
    return ENDLESS_OK;
}

/* Entry of every distribution: defaults for NULL opts / info, info reset, prepare() */
static endless_status_t begin_call(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                   const sc_t *w, const sc_t *f, const ENDLESS_T(fd_opts) * *opts,
                                   ENDLESS_T(fd_opts) * def, ENDLESS_T(fd_info) * *info,
                                   ENDLESS_T(fd_info) * local_info, sc_t ws[6])
{
    if (*info == NULL) {
        *info = local_info;
    }
    if (*opts == NULL) {
        ENDLESS_N(fd_opts_default)(def);
        *opts = def;
    }
    info_reset(*info);
    const endless_status_t st = prepare(model, data, w, f, ws);
    if (st != ENDLESS_OK) {
        (*info)->reason = ENDLESS_FD_NUMERIC;
    }
    return st;
}

static uint32_t mask_all(uint8_t m)
{
    return (m >= 32u) ? 0xFFFFFFFFu : ((1u << m) - 1u);
}

/* A^T A over the cables outside `clamped` (ICF's matrix after those downdates): their
 * columns gathered first, then summed as gram_build does */
static void gram_build_free(sc_flags_t *fl, ENDLESS_T(data) * d, uint32_t clamped)
{
    sc_t a[6][ENDLESS_MAX_CABLES];
    uint8_t n = 0;
    for (uint8_t i = 0; i < d->m; i++) {
        if ((clamped & (1u << i)) == 0u) {
            for (int k = 0; k < 6; k++) {
                a[k][n] = d->at[k][i];
            }
            n++;
        }
    }
    for (int r = 0; r < 6; r++) {
        for (int c = 0; c <= r; c++) {
            acc_t s0 = acc_zero();
            acc_t s1 = acc_zero();
            uint8_t i = 0;
            for (; (uint8_t)(i + 1u) < n; i = (uint8_t)(i + 2u)) {
                s0 = acc_mac(fl, s0, a[r][i], a[c][i]);
                s1 = acc_mac(fl, s1, a[r][i + 1u], a[c][i + 1u]);
            }
            if (i < n) {
                s0 = acc_mac(fl, s0, a[r][i], a[c][i]);
            }
            const acc_t s = acc_add(fl, s0, s1);
            d->gram[6 * r + c] = s;
            d->gram[6 * c + r] = s;
        }
    }
}

/* CF (icf = 0) and ICF (icf = 1): the same solve; ICF clamps and solves again where CF stops.
 * ICF starts with the cables of clamp0 held at their bounds (upper for at_max0), 0 for none. */
static endless_status_t distribute(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                   const sc_t w[6], const ENDLESS_T(fd_opts) * opts, sc_t f[],
                                   ENDLESS_T(fd_info) * info, int icf, uint32_t clamp0,
                                   uint32_t at_max0)
{
    ENDLESS_T(fd_info) local_info;
    ENDLESS_T(fd_opts) def;
    sc_t ws[6];
    endless_status_t st = begin_call(model, data, w, f, &opts, &def, &info, &local_info, ws);
    if (st != ENDLESS_OK) {
        return st;
    }
    sc_flags_t fl = 0;
    acc_t v[6];
    vacc_init(&fl, data, ws, v);
    uint32_t clamped = 0;
    uint32_t at_max = 0;
    const uint8_t m = data->m;
    clamp0 &= mask_all(m);
    if (clamp0 == 0u) {
        gram_build(&fl, data);
    } else {
        for (uint8_t j = 0; j < m; j++) {
            const uint32_t bit = 1u << j;
            if ((clamp0 & bit) != 0u) {
                const sc_t bound = ((at_max0 & bit) != 0u) ? data->hi_s[j] : data->lo_s[j];
                at_max |= at_max0 & bit;
                data->fs[j] = bound;
                info->clamped++;
                vacc_clamp(&fl, data, j, bound, v);
            }
        }
        clamped = clamp0;
        info->clamped_mask = clamped;
        gram_build_free(&fl, data, clamped);
        if ((int)m - (int)info->clamped < ENDLESS_DOF) {
            write_forces(&fl, model, data, clamped, at_max, f);
            info->reason = ENDLESS_FD_TOO_FEW;
            return ENDLESS_E_INFEASIBLE;
        }
    }
    /* at most m - 5 solves: each failed solve clamps one cable, and 6 must stay free */
    for (uint8_t iter = 0; iter <= (uint8_t)(m - ENDLESS_DOF); iter++) {
        st = solve_free(&fl, data, v, clamped, opts->rank_tol);
        info->solves = (uint8_t)(iter + 1u);
        info->pivot_ratio = data->chol.pivot_ratio;
        if (st == ENDLESS_E_SINGULAR) {
            info->reason = ENDLESS_FD_RANK;
            if (!icf) {
                return st; /* CF: A^T A itself is singular */
            }
            write_forces(&fl, model, data, clamped, at_max, f);
            return ENDLESS_E_INFEASIBLE;
        }
        if (st != ENDLESS_OK || fl != 0u) {
            info->reason = ENDLESS_FD_NUMERIC;
            return (st != ENDLESS_OK) ? st : ENDLESS_E_OVERFLOW;
        }
        sc_t excess;
        int j = worst_violator(data, clamped, &excess);
        if (j < 0) {
            write_forces(&fl, model, data, clamped, at_max, f);
            return finish(&fl, data, w, f, opts, info);
        }
        info->worst_cable = (int16_t)j;
        if (!icf) {
            /* CF: report the unconstrained solution and its (equilibrium) residual */
            sc_flags_t report_fl = 0;
            write_forces(&report_fl, model, data, 0u, 0u, f);
            info->residual = acc_get(&report_fl, residual_acc(&report_fl, data, w, f));
            info->reason = ENDLESS_FD_BOUNDS;
            return ENDLESS_E_INFEASIBLE;
        }
        /* clamp the worst violator, move its force into the wrench, drop it */
        const uint32_t bit = 1u << (uint32_t)j;
        sc_t bound;
        if (data->fs[j] > data->hi_s[j]) {
            at_max |= bit;
            bound = data->hi_s[j];
        } else {
            bound = data->lo_s[j];
        }
        data->fs[j] = bound;
        clamped |= bit;
        info->clamped++;
        info->clamped_mask = clamped;
        vacc_clamp(&fl, data, (uint8_t)j, bound, v);
        gram_downdate(&fl, data, (uint8_t)j);
        if ((int)m - (int)info->clamped < ENDLESS_DOF) {
            break;
        }
    }
    write_forces(&fl, model, data, clamped, at_max, f);
    info->reason = ENDLESS_FD_TOO_FEW;
    return ENDLESS_E_INFEASIBLE;
}

endless_status_t ENDLESS_N(fd_cf)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                  const sc_t w[6], const ENDLESS_T(fd_opts) * opts, sc_t f[],
                                  ENDLESS_T(fd_info) * info)
{
    return distribute(model, data, w, opts, f, info, 0, 0u, 0u);
}

endless_status_t ENDLESS_N(fd_icf)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                   const sc_t w[6], const ENDLESS_T(fd_opts) * opts, sc_t f[],
                                   ENDLESS_T(fd_info) * info)
{
    return distribute(model, data, w, opts, f, info, 1, 0u, 0u);
}

endless_status_t ENDLESS_N(fd_icf_warm)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                        const sc_t w[6], const ENDLESS_T(fd_opts) * opts,
                                        uint32_t clamped, uint32_t at_max, sc_t f[],
                                        ENDLESS_T(fd_info) * info)
{
    return distribute(model, data, w, opts, f, info, 1, clamped, at_max);
}

endless_status_t ENDLESS_N(fd_verify)(const ENDLESS_T(model) * model, const ENDLESS_T(data) * data,
                                      const sc_t w[6], const sc_t f[], sc_t tol_residual,
                                      ENDLESS_T(fd_check) * check)
{
    if (model == NULL || data == NULL || f == NULL || data->ik_valid == 0u || data->m != model->m) {
        return ENDLESS_E_ARG;
    }
    for (uint8_t i = 0; i < model->m; i++) {
        if (!sc_isfinite(f[i])) {
            return ENDLESS_E_NONFINITE;
        }
    }
    if (w != NULL) {
        for (int k = 0; k < 6; k++) {
            if (!sc_isfinite(w[k])) {
                return ENDLESS_E_NONFINITE;
            }
        }
    }
    if (!sc_isfinite(tol_residual) || tol_residual < SC_ZERO) {
        return ENDLESS_E_ARG;
    }
    sc_flags_t fl = 0;
    sc_t worst_excess = SC_ZERO;
    int worst = -1;
    for (uint8_t i = 0; i < model->m; i++) {
        sc_t e = SC_ZERO;
        if (f[i] < model->f_min[i]) {
            e = sc_sub(&fl, model->f_min[i], f[i]);
        } else if (f[i] > model->f_max[i]) {
            e = sc_sub(&fl, f[i], model->f_max[i]);
        }
        if (e > worst_excess) {
            worst_excess = e;
            worst = (int)i;
        }
    }
    sc_flags_t acc_fl = 0;
    acc_t res = residual_acc(&acc_fl, data, w, f);
    if (check != NULL) {
        check->residual = acc_get(&fl, res);
        check->worst_excess = worst_excess;
        check->worst_cable = (int16_t)worst;
    }
    /* an accumulator overflow means a residual beyond any tolerance */
    if (worst >= 0 || acc_fl != 0u || !(res <= acc_of(tol_residual))) {
        return ENDLESS_E_INFEASIBLE;
    }
    return ENDLESS_OK;
}

/* ---- nearest: semi-smooth Newton on the dual of the projection (forces_t.h) ---- */

/* Rounding margin of the separation test. Floating point: relative to the sums of absolute
 * terms (f64: 1e-12, about 5000 ulp of the sums of at most 6 m + 6 products; f32: 1e-5,
 * about 80 ulp). q16: every product is exact in the accumulator; each narrowed s_i and g_k
 * is off by at most 1/2 LSB, and the scaled box is the model's rounded inwards by at most one
 * LSB and its centre by 1/2 LSB more, so (m + 6) LSB plus 2 LSB per |s_i| bound the error. */
#if defined(ENDLESS_FMT_F64)
#define SEP_REL 1e-12
#elif defined(ENDLESS_FMT_F32)
#define SEP_REL 1e-5f
#endif

void ENDLESS_N(fd_warm_reset)(ENDLESS_T(fd_warm) * warm)
{
    if (warm == NULL) {
        return;
    }
    for (int k = 0; k < 6; k++) {
        warm->lambda[k] = SC_ZERO;
    }
    warm->row_shift = 0;
    warm->valid = 0;
}

static int popcount32(uint32_t v)
{
    int n = 0;
    for (; v != 0u; v &= v - 1u) {
        n++;
    }
    return n;
}

/* Power-of-two row scaling of the pose: e > 0 scales the moment rows by 2^e, e < 0 the force
 * rows by 2^-e, so that the largest entries of the two row groups are within a factor 2
 * (|e| <= 15). Only exact scalings: q16 shifts left, never right. */
/* the cable outside mask nearest to its bound (by |z_i - bound|); mask != all */
static int nearest_clamped(const ENDLESS_T(data) * d, uint32_t mask, uint32_t at_max)
{
    int best = -1;
    sc_t best_dist = SC_ZERO;
    for (uint8_t i = 0; i < d->m; i++) {
        if ((mask & (1u << i)) != 0u) {
            continue;
        }
        sc_flags_t ignored = 0;
        const sc_t dist = ((at_max & (1u << i)) != 0u) ? sc_sub(&ignored, d->zs[i], d->hi_s[i])
                                                       : sc_sub(&ignored, d->lo_s[i], d->zs[i]);
        if (best < 0 || dist < best_dist) {
            best = (int)i;
            best_dist = dist;
        }
    }
    return best;
}

/* with the factor in d->chol: max_k |F_k| after the full step lambda + G^-1 F (data untouched);
 * 0 when the step cannot be formed */
static int trial_residual(const ENDLESS_T(data) * d, const sc_t ws[6], const sc_t lam[6],
                          const acc_t F[6], acc_t *res)
{
    sc_flags_t fl = 0;
    sc_t rhs[6];
    sc_t l1[6];
    for (int k = 0; k < 6; k++) {
        rhs[k] = acc_get(&fl, F[k]);
    }
    if (ENDLESS_N(chol6_solve)(&d->chol, rhs, l1) != ENDLESS_OK) {
        return 0;
    }
    for (int k = 0; k < 6; k++) {
        l1[k] = sc_add(&fl, lam[k], l1[k]);
    }
    acc_t r[6];
    for (int k = 0; k < 6; k++) {
        r[k] = acc_of(ws[k]);
    }
    for (uint8_t i = 0; i < d->m; i++) {
        acc_t s = acc_of(d->fm_s[i]);
        for (int k = 0; k < 6; k++) {
            s = acc_mac(&fl, s, sc_neg(d->as[k][i]), l1[k]);
        }
        sc_t z = acc_get(&fl, s);
        z = (z < d->lo_s[i]) ? d->lo_s[i] : ((z > d->hi_s[i]) ? d->hi_s[i] : z);
        for (int k = 0; k < 6; k++) {
            r[k] = acc_mac(&fl, r[k], d->as[k][i], z);
        }
    }
    acc_t worst = acc_zero();
    for (int k = 0; k < 6; k++) {
        const acc_t a = acc_abs(r[k]);
        worst = (a > worst) ? a : worst;
    }
    *res = worst;
    return fl == 0u;
}

/* counters of info saturate */
static uint8_t sat_inc(uint8_t n)
{
    return (n < 255u) ? (uint8_t)(n + 1u) : n;
}

static int8_t row_shift_of(const ENDLESS_T(data) * d)
{
    sc_t nf = SC_ZERO;
    sc_t nm = SC_ZERO;
    for (int k = 0; k < 3; k++) {
        for (uint8_t i = 0; i < d->m; i++) {
            nf = sc_max(nf, sc_abs(d->at[k][i]));
            nm = sc_max(nm, sc_abs(d->at[3 + k][i]));
        }
    }
    if (nm <= SC_ZERO || nf <= SC_ZERO) {
        return 0;
    }
    sc_flags_t ignored = 0;
    int e = 0;
    while (e < 15 && sc_ldexp(&ignored, nm, e + 1) <= nf) {
        e++;
    }
    while (e > -15 && sc_ldexp(&ignored, nf, -e + 1) <= nm) {
        e--;
    }
    return (int8_t)e;
}

/* G = sum over the cables of mask of a_i a_i^T (row-scaled A^T): one outer product per cable
 * of the mask into the lower triangle (every entry sums its cables in increasing order) */
static void gram_mask(sc_flags_t *fl, ENDLESS_T(data) * d, uint32_t mask)
{
    acc_t g[21];
    for (int n = 0; n < 21; n++) {
        g[n] = acc_zero();
    }
    for (uint8_t i = 0; i < d->m; i++) {
        if ((mask & (1u << i)) == 0u) {
            continue;
        }
        sc_t a[6];
        for (int k = 0; k < 6; k++) {
            a[k] = d->as[k][i];
        }
        int n = 0;
        for (int r = 0; r < 6; r++) {
            for (int c = 0; c <= r; c++) {
                g[n] = acc_mac(fl, g[n], a[r], a[c]);
                n++;
            }
        }
    }
    int n = 0;
    for (int r = 0; r < 6; r++) {
        for (int c = 0; c <= r; c++) {
            d->gram[6 * r + c] = g[n];
            d->gram[6 * c + r] = g[n];
            n++;
        }
    }
}

/* G +- a_j a_j^T (exact in q16) */
static void gram_toggle(sc_flags_t *fl, ENDLESS_T(data) * d, uint8_t j, int add)
{
    for (int r = 0; r < 6; r++) {
        const sc_t a = add ? d->as[r][j] : sc_neg(d->as[r][j]);
        for (int c = 0; c <= r; c++) {
            acc_t s = acc_mac(fl, d->gram[6 * r + c], a, d->as[c][j]);
            d->gram[6 * r + c] = s;
            d->gram[6 * c + r] = s;
        }
    }
}

/* bring d->gram from the cables of *gmask to those of mask: rank-1 updates when few differ */
static void gram_to(sc_flags_t *fl, ENDLESS_T(data) * d, uint32_t *gmask, int *gvalid,
                    uint32_t mask)
{
    const uint32_t diff = *gmask ^ mask;
    if (!*gvalid || popcount32(diff) > 4) {
        gram_mask(fl, d, mask);
    } else {
        for (uint8_t j = 0; j < d->m; j++) {
            if ((diff & (1u << j)) != 0u) {
                gram_toggle(fl, d, j, (mask & (1u << j)) != 0u);
            }
        }
    }
    *gmask = mask;
    *gvalid = 1;
}

/* f(lambda) = clip(f_m - A lambda) into d->fs, f_m - A lambda into d->zs; the cables strictly
 * inside their bounds are free, the others at_max (upper bound) or at the lower bound */
static void primal(sc_flags_t *fl, ENDLESS_T(data) * d, const sc_t lam[6], uint32_t *free_mask,
                   uint32_t *at_max)
{
    uint32_t fr = 0;
    uint32_t mx = 0;
    for (uint8_t i = 0; i < d->m; i++) {
        acc_t s = acc_of(d->fm_s[i]);
        for (int k = 0; k < 6; k++) {
            s = acc_mac(fl, s, sc_neg(d->as[k][i]), lam[k]);
        }
        const sc_t z = acc_get(fl, s);
        d->zs[i] = z;
        if (z <= d->lo_s[i]) {
            d->fs[i] = d->lo_s[i];
        } else if (z >= d->hi_s[i]) {
            d->fs[i] = d->hi_s[i];
            mx |= 1u << i;
        } else {
            d->fs[i] = z;
            fr |= 1u << i;
        }
    }
    *free_mask = fr;
    *at_max = mx;
}

/* F = A_s^T fs + w_s (scaled rows) and max_k |F_k| */
static acc_t dual_residual(sc_flags_t *fl, const ENDLESS_T(data) * d, const sc_t ws[6], acc_t F[6])
{
    acc_t worst = acc_zero();
    for (int k = 0; k < 6; k++) {
        acc_t s = acc_of(ws[k]);
        for (uint8_t i = 0; i < d->m; i++) {
            s = acc_mac(fl, s, d->as[k][i], d->fs[i]);
        }
        F[k] = s;
        const acc_t a = acc_abs(s);
        if (!(a <= worst)) {
            worst = a;
        }
    }
    return worst;
}

#if defined(ENDLESS_FMT_Q16)
/* q16: 1 when direction c proves -w_s outside {A_s^T f : f in the scaled box}:
 * |c^T g| - sum_i |c^T a_i| h_i > margin, g = A_s^T f_m + w_s, h_i the half band. */
static int separates(const ENDLESS_T(data) * d, const sc_t c_in[6], const acc_t g[6])
{
    sc_flags_t fl = 0; /* a saturation only weakens the test; it is repeated later */
    sc_t cmax = SC_ZERO;
    for (int k = 0; k < 6; k++) {
        cmax = sc_max(cmax, sc_abs(c_in[k]));
    }
    if (!(cmax > SC_ZERO)) {
        return 0;
    }
    /* normalise: the test is scale-free, and q16 keeps its bits */
    int e = 0;
    while (e > -30 && sc_ldexp(&fl, cmax, e) > SC_ONE) {
        e--;
    }
    while (e < 30 && sc_ldexp(&fl, cmax, e + 1) <= SC_ONE) {
        e++;
    }
    sc_t c[6];
    for (int k = 0; k < 6; k++) {
        c[k] = sc_ldexp(&fl, c_in[k], e);
    }
    acc_t off = acc_zero();
    for (int k = 0; k < 6; k++) {
        off = acc_mac(&fl, off, c[k], acc_get(&fl, g[k]));
    }
    acc_t support = acc_zero();
    acc_t margin = acc_of((sc_t)(d->m + 6u));
    for (uint8_t i = 0; i < d->m; i++) {
        acc_t s = acc_zero();
        for (int k = 0; k < 6; k++) {
            s = acc_mac(&fl, s, c[k], d->as[k][i]);
        }
        const sc_t si = sc_abs(acc_get(&fl, s));
        const sc_t h = sc_half(sc_sub(&fl, d->hi_s[i], d->lo_s[i]));
        support = acc_mac(&fl, support, si, h);
        margin = acc_mac(&fl, margin, si, (sc_t)2);
    }
    if (fl != 0u) {
        return 0;
    }
    return acc_sub(&fl, acc_sub(&fl, acc_abs(off), support), margin) > acc_zero() && fl == 0u;
}
#else
/* Floating point: the same test in O(m), with s_i = c^T a_i already formed by the caller
 * (s = NULL: c is lambda and s_i = f_m,i - z_i from primal(); else A dl from direction()).
 * The margin is SEP_REL times a bound of the sums of absolute terms: sum_k |c_k| gabs_k for
 * c^T g, and for the s_i (sums of at most 7 terms) sum_i h_i (|f_m,i| + max_k |c_k| sum_k
 * |a_ki|) = fh + cmax ah, both sums formed once per call. */
static int separates_fp(const ENDLESS_T(data) * d, const sc_t c[6], const sc_t *s, const acc_t g[6],
                        const acc_t gabs[6], sc_t ah, sc_t fh)
{
    acc_t off = acc_zero();
    acc_t margin_sum = fh;
    sc_t cmax = SC_ZERO;
    for (int k = 0; k < 6; k++) {
        off += c[k] * g[k];
        margin_sum += sc_abs(c[k]) * gabs[k];
        cmax = sc_max(cmax, sc_abs(c[k]));
    }
    margin_sum += cmax * ah;
    acc_t support = acc_zero();
    for (uint8_t i = 0; i < d->m; i++) {
        const sc_t si = (s != NULL) ? s[i] : d->fm_s[i] - d->zs[i];
        support += sc_abs(si) * sc_half(d->hi_s[i] - d->lo_s[i]);
    }
    const acc_t excess = sc_abs(off) - support - SEP_REL * margin_sum;
    return sc_isfinite(excess) && excess > acc_zero();
}
#endif

/* p = A_s dl into d->ps: the line search's direction per cable */
static void direction(sc_flags_t *fl, ENDLESS_T(data) * d, const sc_t dl[6])
{
    for (uint8_t i = 0; i < d->m; i++) {
        acc_t s = acc_zero();
        for (int k = 0; k < 6; k++) {
            s = acc_mac(fl, s, d->as[k][i], dl[k]);
        }
        d->ps[i] = acc_get(fl, s);
    }
}

/* D(t) = F(lambda + t d)^T d = sum_i clip(z_i - t p_i) p_i + w_s^T d: minus the derivative of
 * the dual function along d, nonincreasing in t (the dual is convex) */
static acc_t slope_at(sc_flags_t *fl, const ENDLESS_T(data) * d, acc_t c0, sc_t t)
{
    acc_t s = c0;
    for (uint8_t i = 0; i < d->m; i++) {
        sc_t z = sc_sub(fl, d->zs[i], sc_mul(fl, t, d->ps[i]));
        if (z < d->lo_s[i]) {
            z = d->lo_s[i];
        } else if (z > d->hi_s[i]) {
            z = d->hi_s[i];
        }
        s = acc_mac(fl, s, z, d->ps[i]);
    }
    return s;
}

/* Step length along the Newton direction dl (d->ps = A_s dl from direction()): the minimiser of the
 * dual along dl, that is the root of the nonincreasing D: 1 when D(1) ~ 0 or D(1) > 0 after a
 * near-Newton step; else the root in a bracket (0, 1) or (2^(k-1), 2^k) by bisection, then linear
 * interpolation in the last bracket (exact when it lies on one piece of the piecewise linear D). */
static sc_t step_length(sc_flags_t *fl, ENDLESS_T(data) * d, const sc_t ws[6], const sc_t dl[6])
{
    acc_t c0 = acc_zero();
    for (int k = 0; k < 6; k++) {
        c0 = acc_mac(fl, c0, ws[k], dl[k]);
    }
    sc_t hi = SC_ONE;
    acc_t dhi = slope_at(fl, d, c0, hi);
    sc_t lo = SC_ZERO;
    acc_t dlo = slope_at(fl, d, c0, lo);
    if (!(dlo > acc_zero())) {
        return SC_ONE; /* not a descent direction in this precision: F is at rounding level */
    }
    if (dhi >= acc_zero()) {
        /* the dual still decreases at t = 1. A Newton step whose active set is right ends
         * near the minimum (D(1) ~ 0): take it. When D(1) is still above D(0) / 2 the step
         * is far too short (a regularised step along directions the free cables do not
         * span): double t while D stays positive, up to 2^ENDLESS_FD_NEAREST_EXPAND. */
        if (dhi < acc_scale(fl, dlo, SC_C(0.5))) {
            return SC_ONE;
        }
        unsigned k = 0;
        for (; k < ENDLESS_FD_NEAREST_EXPAND; k++) {
            sc_flags_t ef = 0;
            const sc_t t2 = sc_add(&ef, hi, hi);
            const acc_t d2 = slope_at(&ef, d, c0, t2);
            if (ef != 0u) {
                break; /* q16: the longer step leaves the format */
            }
            lo = hi;
            dlo = dhi;
            hi = t2;
            dhi = d2;
            if (d2 < acc_zero()) {
                break;
            }
        }
        if (dhi >= acc_zero()) {
            return hi;
        }
    }
    for (unsigned s = 0; s < ENDLESS_FD_NEAREST_LS_STEPS; s++) {
        const sc_t mid = sc_half(sc_add(fl, lo, hi));
        if (mid <= lo || mid >= hi) {
            break; /* q16: the bracket is one LSB wide */
        }
        const acc_t dm = slope_at(fl, d, c0, mid);
        if (dm >= acc_zero()) {
            lo = mid;
            dlo = dm;
        } else {
            hi = mid;
            dhi = dm;
        }
    }
    const sc_t r = acc_ratio(dlo, acc_sub(fl, dlo, dhi));
    const sc_t t = sc_add(fl, lo, sc_mul(fl, sc_sub(fl, hi, lo), r));
    return (t > SC_ZERO) ? t : hi;
}

/* max over force rows (k < 3) and moment rows of |A^T f + w| in newtons (unscaled) */
static void residual_split(sc_flags_t *fl, const ENDLESS_T(data) * d, const sc_t *w, const sc_t f[],
                           acc_t *rf, acc_t *rm)
{
    *rf = acc_zero();
    *rm = acc_zero();
    for (int k = 0; k < 6; k++) {
        acc_t s = (w != NULL) ? acc_of(w[k]) : acc_zero();
        for (uint8_t i = 0; i < d->m; i++) {
            s = acc_mac(fl, s, d->at[k][i], f[i]);
        }
        s = acc_abs(s);
        acc_t *dst = (k < 3) ? rf : rm;
        if (!(s <= *dst)) {
            *dst = s;
        }
    }
}

endless_status_t ENDLESS_N(fd_nearest)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                       const sc_t w[6], const ENDLESS_T(fd_opts) * opts,
                                       ENDLESS_T(fd_warm) * warm, sc_t f[],
                                       ENDLESS_T(fd_info) * info)
{
    ENDLESS_T(fd_info) local_info;
    ENDLESS_T(fd_opts) def;
    sc_t ws[6];
    endless_status_t st = begin_call(model, data, w, f, &opts, &def, &info, &local_info, ws);
    if (st != ENDLESS_OK) {
        return st;
    }
    if (opts->max_iter < 1u || opts->max_iter > ENDLESS_FD_NEAREST_MAX_ITER) {
        return ENDLESS_E_ARG;
    }
    ENDLESS_T(data) *d = data;
    const uint8_t m = d->m;
    sc_flags_t fl = 0;

    /* row scaling of the pose: sh[k] is the exponent of row k */
    const int8_t e = row_shift_of(d);
    int sh[6];
    for (int k = 0; k < 6; k++) {
        sh[k] = (k < 3) ? ((e < 0) ? -e : 0) : ((e > 0) ? e : 0);
        for (uint8_t i = 0; i < m; i++) {
            d->as[k][i] = sc_ldexp(&fl, d->at[k][i], sh[k]);
        }
        ws[k] = sc_ldexp(&fl, ws[k], sh[k]);
    }
    info->row_shift = e;
    /* g = A_s^T f_m + w_s (= F at lambda = 0) and, floating point, its absolute sums for the
     * rounding margin of the separation test */
    acc_t g[6];
#if !defined(ENDLESS_FMT_Q16)
    acc_t gabs[6];
#endif
    for (int k = 0; k < 6; k++) {
        acc_t s = acc_of(ws[k]);
        for (uint8_t i = 0; i < m; i++) {
            s = acc_mac(&fl, s, d->as[k][i], d->fm_s[i]);
        }
        g[k] = s;
#if !defined(ENDLESS_FMT_Q16)
        acc_t sa = sc_abs(ws[k]);
        for (uint8_t i = 0; i < m; i++) {
            sa += sc_abs(d->as[k][i]) * d->fm_s[i];
        }
        gabs[k] = sa;
#endif
    }
#if !defined(ENDLESS_FMT_Q16)
    /* the rounding bounds of separates_fp: sum_i h_i |f_m,i| and sum_i h_i sum_k |a_ki| */
    sc_t fh = SC_ZERO;
    sc_t ah = SC_ZERO;
    for (uint8_t i = 0; i < m; i++) {
        const sc_t h = sc_half(d->hi_s[i] - d->lo_s[i]);
        sc_t a1 = SC_ZERO;
        for (int k = 0; k < 6; k++) {
            a1 += sc_abs(d->as[k][i]);
        }
        fh += h * sc_abs(d->fm_s[i]);
        ah += h * a1;
    }
#endif
    if (fl != 0u) {
        info->reason = ENDLESS_FD_NUMERIC;
        return ENDLESS_E_OVERFLOW;
    }
    sc_t lam[6] = {SC_ZERO, SC_ZERO, SC_ZERO, SC_ZERO, SC_ZERO, SC_ZERO};
    if (warm != NULL && warm->valid != 0u) {
        /* the multipliers of rows scaled by 2^sh_old, for rows scaled by 2^sh */
        sc_flags_t wf = 0;
        sc_t lw[6];
        for (int k = 0; k < 6; k++) {
            const int old = (k < 3) ? ((warm->row_shift < 0) ? -warm->row_shift : 0)
                                    : ((warm->row_shift > 0) ? warm->row_shift : 0);
            lw[k] = sc_isfinite(warm->lambda[k]) ? sc_ldexp(&wf, warm->lambda[k], old - sh[k])
                                                 : SC_ZERO;
        }
        if (wf == 0u) {
            for (int k = 0; k < 6; k++) {
                lam[k] = lw[k];
            }
        }
    }
    const sc_t tol_s = sc_ldexp(&fl, opts->residual_rel, (e < 0) ? -e : 0);
    const uint32_t all = mask_all(m);
    uint32_t free_mask = 0;
    uint32_t at_max = 0;
    uint32_t gmask = 0;
    int gvalid = 0;
    int rank_known = 0;
    uint8_t it = 0;
    uint8_t solves = 0;
    for (;;) {
        primal(&fl, d, lam, &free_mask, &at_max);
        acc_t F[6];
        const acc_t fmax = dual_residual(&fl, d, ws, F);
        if (fl != 0u) {
            info->reason = ENDLESS_FD_NUMERIC;
            info->iterations = it;
            info->solves = solves;
            return ENDLESS_E_OVERFLOW;
        }
        info->iterations = it;
        info->solves = solves;
        info->clamped_mask = all & ~free_mask;
        info->clamped = (uint8_t)popcount32(all & ~free_mask);
        if (fmax <= acc_of(tol_s)) {
            break;
        }
        if (it >= opts->max_iter) {
            write_forces(&fl, model, d, all & ~free_mask, at_max, f);
            info->reason = ENDLESS_FD_MAXITER;
            return ENDLESS_E_INFEASIBLE;
        }
#if defined(ENDLESS_FMT_Q16)
        const int sep_lam = it > 0u && separates(d, lam, g);
#else
        const int sep_lam = it > 0u && separates_fp(d, lam, NULL, g, gabs, ah, fh);
#endif
        if (sep_lam) {
            write_forces(&fl, model, d, all & ~free_mask, at_max, f);
            info->reason = ENDLESS_FD_SEPARATED;
            return ENDLESS_E_INFEASIBLE;
        }
        gram_to(&fl, d, &gmask, &gvalid, free_mask);
        st = ENDLESS_N(chol6_factor)(6, d->gram, opts->rank_tol, &d->chol);
        solves = sat_inc(solves);
        info->pivot_ratio = d->chol.pivot_ratio;
        if (st == ENDLESS_E_SINGULAR) {
            if (free_mask == all) {
                /* A^T A of every cable: rank(A^T) < 6 */
                write_forces(&fl, model, d, all & ~free_mask, at_max, f);
                info->reason = ENDLESS_FD_RANK;
                info->solves = solves;
                return ENDLESS_E_INFEASIBLE;
            }
            /* the free cables do not span: add the clamped cables nearest to their bound
             * (a step on the neighbouring piece of the dual, where they are free; at a
             * degenerate solution these are the cables exactly at their bound) until the
             * matrix passes the rank check. With every cable it passes unless rank(A^T) < 6. */
            uint32_t newton = free_mask;
            /* first the one cable whose step (on the piece where it is free) leaves the
             * smallest residual: at a degenerate solution, the cable just inside its bound */
            int consistent = 0;
            int best = -1;
            acc_t best_res = acc_zero();
            for (uint8_t j1 = 0; j1 < m; j1++) {
                if ((free_mask & (1u << j1)) != 0u) {
                    continue;
                }
                gram_to(&fl, d, &gmask, &gvalid, free_mask | (1u << j1));
                st = ENDLESS_N(chol6_factor)(6, d->gram, opts->rank_tol, &d->chol);
                solves = sat_inc(solves);
                acc_t r1;
                if (st == ENDLESS_OK && trial_residual(d, ws, lam, F, &r1) &&
                    (best < 0 || r1 < best_res)) {
                    best = (int)j1;
                    best_res = r1;
                }
            }
            if (best >= 0 && best_res < fmax) {
                consistent = 1;
                newton = free_mask | (1u << (uint32_t)best);
                gram_to(&fl, d, &gmask, &gvalid, newton);
                st = ENDLESS_N(chol6_factor)(6, d->gram, opts->rank_tol, &d->chol);
                solves = sat_inc(solves);
                consistent = (st == ENDLESS_OK);
            }
            if (!consistent) {
                st = ENDLESS_E_SINGULAR;
            }
            while (st == ENDLESS_E_SINGULAR && newton != all) {
                newton |= 1u << (uint32_t)nearest_clamped(d, newton, at_max);
                gram_to(&fl, d, &gmask, &gvalid, newton);
                st = ENDLESS_N(chol6_factor)(6, d->gram, opts->rank_tol, &d->chol);
                solves = sat_inc(solves);
            }
            if (st == ENDLESS_E_SINGULAR) {
                write_forces(&fl, model, d, all & ~free_mask, at_max, f);
                info->reason = ENDLESS_FD_RANK;
                info->solves = solves;
                return ENDLESS_E_INFEASIBLE;
            }
            rank_known = (st == ENDLESS_OK);
        } else if (st == ENDLESS_OK) {
            rank_known = 1; /* a subset of the cables spans: so do all */
        }
        if (st != ENDLESS_OK || fl != 0u) {
            write_forces(&fl, model, d, all & ~free_mask, at_max, f);
            info->reason = ENDLESS_FD_NUMERIC;
            info->solves = solves;
            return (st == ENDLESS_E_OVERFLOW || fl != 0u) ? ENDLESS_E_OVERFLOW
                                                          : ENDLESS_E_INFEASIBLE;
        }
        sc_t rhs[6];
        sc_t dl[6];
        for (int k = 0; k < 6; k++) {
            rhs[k] = acc_get(&fl, F[k]);
        }
        st = ENDLESS_N(chol6_solve)(&d->chol, rhs, dl);
        if (st != ENDLESS_OK || fl != 0u) {
            info->reason = ENDLESS_FD_NUMERIC;
            info->solves = solves;
            return ENDLESS_E_OVERFLOW;
        }
        direction(&fl, d, dl);
#if defined(ENDLESS_FMT_Q16)
        const int sep_dl = it > 0u && separates(d, dl, g);
#else
        const int sep_dl = it > 0u && separates_fp(d, dl, d->ps, g, gabs, ah, fh);
#endif
        if (sep_dl) {
            write_forces(&fl, model, d, all & ~free_mask, at_max, f);
            info->reason = ENDLESS_FD_SEPARATED;
            info->solves = solves;
            return ENDLESS_E_INFEASIBLE;
        }
        const sc_t t = step_length(&fl, d, ws, dl);
        for (int k = 0; k < 6; k++) {
            lam[k] = sc_add(&fl, lam[k], (t == SC_ONE) ? dl[k] : sc_mul(&fl, t, dl[k]));
        }
        it++;
    }
    /* converged: rank(A^T) = 6 must be known (a regularised or warm path may not have shown it) */
    if (!rank_known) {
        gram_to(&fl, d, &gmask, &gvalid, all);
        st = ENDLESS_N(chol6_factor)(6, d->gram, opts->rank_tol, &d->chol);
        solves = sat_inc(solves);
        info->solves = solves;
        if (st == ENDLESS_E_SINGULAR) {
            write_forces(&fl, model, d, all & ~free_mask, at_max, f);
            info->reason = ENDLESS_FD_RANK;
            return ENDLESS_E_INFEASIBLE;
        }
        if (st != ENDLESS_OK) {
            info->reason = ENDLESS_FD_NUMERIC;
            return ENDLESS_E_OVERFLOW;
        }
    }
    sc_t fo[ENDLESS_MAX_CABLES];
    write_forces(&fl, model, d, all & ~free_mask, at_max, fo);
    acc_t rf;
    acc_t rm;
    residual_split(&fl, d, w, fo, &rf, &rm);
    sc_flags_t report_fl = 0;
    const sc_t tol_f = sc_ldexp(&report_fl, opts->residual_rel, (int)d->f_shift);
    const sc_t tol_m = sc_ldexp(&report_fl, tol_f, -(int)e);
    info->residual = acc_get(&report_fl, (rf > rm) ? rf : rm);
    if (fl != 0u) {
        info->reason = ENDLESS_FD_NUMERIC;
        return ENDLESS_E_OVERFLOW;
    }
    for (uint8_t i = 0; i < m; i++) {
        f[i] = fo[i];
    }
    if (!(rf <= acc_of(tol_f)) || !(rm <= acc_of(tol_m)) ||
        ENDLESS_N(fd_verify)(model, d, w, fo, sc_max(tol_f, tol_m), NULL) != ENDLESS_OK) {
        info->reason = ENDLESS_FD_RESIDUAL;
        return ENDLESS_E_INFEASIBLE;
    }
    if (warm != NULL) {
        for (int k = 0; k < 6; k++) {
            warm->lambda[k] = lam[k];
        }
        warm->row_shift = e;
        warm->valid = 1;
    }
    info->reason = ENDLESS_FD_OK;
    return ENDLESS_OK;
}
