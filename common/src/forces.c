/* Closed-form and improved closed-form force distribution, and verification
 * (one source for every number format). */
#include <stddef.h>

#include "endless/forces.h"

#include "sc.h"


void ENDLESS_N(fd_opts_default)(ENDLESS_T(fd_opts) *opts)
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
}

static void info_reset(ENDLESS_T(fd_info) *info)
{
    info->reason = ENDLESS_FD_OK;
    info->solves = 0;
    info->clamped = 0;
    info->clamped_mask = 0;
    info->worst_cable = -1;
    info->residual = SC_ZERO;
    info->pivot_ratio = SC_ZERO;
}

/* max_k |(A^T f + w)_k| in the accumulator (N or N m) */
static acc_t residual_acc(sc_flags_t *fl, const ENDLESS_T(data) *d, const sc_t *w, const sc_t *f)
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
static endless_status_t prepare(const ENDLESS_T(model) *model, ENDLESS_T(data) *d,
                                const sc_t *w, const sc_t *f, sc_t ws[6])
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
static void gram_build(sc_flags_t *fl, ENDLESS_T(data) *d)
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
static void gram_downdate(sc_flags_t *fl, ENDLESS_T(data) *d, uint8_t j)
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
static void vacc_init(sc_flags_t *fl, const ENDLESS_T(data) *d, const sc_t ws[6], acc_t v[6])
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
static void vacc_clamp(sc_flags_t *fl, const ENDLESS_T(data) *d, uint8_t j, sc_t bound, acc_t v[6])
{
    for (int k = 0; k < 6; k++) {
        v[k] = acc_mac(fl, acc_mac(fl, v[k], d->at[k][j], bound), sc_neg(d->at[k][j]), d->fm_s[j]);
    }
}

/* One closed-form solve over the free cables: fs_i = fm_i - A_i (A_F^T A_F)^-1 v, where
 * v = w_s + (clamped forces) + A_F^T f_m is kept by the caller in the accumulator. */
static endless_status_t solve_free(sc_flags_t *fl, ENDLESS_T(data) *d, const acc_t vacc[6],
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
static int worst_violator(const ENDLESS_T(data) *d, uint32_t clamped, sc_t *excess_out)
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
static void write_forces(sc_flags_t *fl, const ENDLESS_T(model) *model, const ENDLESS_T(data) *d,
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
static endless_status_t finish(sc_flags_t *fl, const ENDLESS_T(data) *d, const sc_t *w,
                               const sc_t f[], const ENDLESS_T(fd_opts) *o,
                               ENDLESS_T(fd_info) *info)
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

/* CF (icf = 0) and ICF (icf = 1): the same solve; ICF clamps and solves again where CF stops */
static endless_status_t distribute(const ENDLESS_T(model) *model, ENDLESS_T(data) *data,
                                   const sc_t w[6], const ENDLESS_T(fd_opts) *opts, sc_t f[],
                                   ENDLESS_T(fd_info) *info, int icf)
{
    ENDLESS_T(fd_info) local_info;
    ENDLESS_T(fd_opts) def;
    if (info == NULL) {
        info = &local_info;
    }
    if (opts == NULL) {
        ENDLESS_N(fd_opts_default)(&def);
        opts = &def;
    }
    info_reset(info);
    sc_t ws[6];
    endless_status_t st = prepare(model, data, w, f, ws);
    if (st != ENDLESS_OK) {
        info->reason = ENDLESS_FD_NUMERIC;
        return st;
    }
    sc_flags_t fl = 0;
    acc_t v[6];
    vacc_init(&fl, data, ws, v);
    gram_build(&fl, data);
    uint32_t clamped = 0;
    uint32_t at_max = 0;
    const uint8_t m = data->m;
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

endless_status_t ENDLESS_N(fd_cf)(const ENDLESS_T(model) *model, ENDLESS_T(data) *data,
                                  const sc_t w[6], const ENDLESS_T(fd_opts) *opts, sc_t f[],
                                  ENDLESS_T(fd_info) *info)
{
    return distribute(model, data, w, opts, f, info, 0);
}

endless_status_t ENDLESS_N(fd_icf)(const ENDLESS_T(model) *model, ENDLESS_T(data) *data,
                                   const sc_t w[6], const ENDLESS_T(fd_opts) *opts, sc_t f[],
                                   ENDLESS_T(fd_info) *info)
{
    return distribute(model, data, w, opts, f, info, 1);
}

endless_status_t ENDLESS_N(fd_verify)(const ENDLESS_T(model) *model,
                                      const ENDLESS_T(data) *data, const sc_t w[6],
                                      const sc_t f[], sc_t tol_residual,
                                      ENDLESS_T(fd_check) *check)
{
    if (model == NULL || data == NULL || f == NULL || data->ik_valid == 0u ||
        data->m != model->m) {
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
