/* Rotations and the 6x6 Cholesky solve (one source for every number format). */
#include <stddef.h>

#include "endless/linalg.h"

#include "sc.h"

static endless_status_t flags_status(sc_flags_t fl)
{
    return (fl != 0u) ? ENDLESS_E_OVERFLOW : ENDLESS_OK;
}

endless_status_t ENDLESS_N(rot_from_rpy)(sc_t roll, sc_t pitch, sc_t yaw, sc_t R[9])
{
    if (R == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!sc_isfinite(roll) || !sc_isfinite(pitch) || !sc_isfinite(yaw)) {
        return ENDLESS_E_NONFINITE;
    }
    sc_flags_t fl = 0;
    sc_t sr, cr, sp, cp, sy, cy;
    sc_sincos(roll, &sr, &cr);
    sc_sincos(pitch, &sp, &cp);
    sc_sincos(yaw, &sy, &cy);
    sc_t spsr = sc_mul(&fl, sp, sr);
    sc_t spcr = sc_mul(&fl, sp, cr);
    R[0] = sc_mul(&fl, cy, cp);
    R[1] = sc_sub(&fl, sc_mul(&fl, cy, spsr), sc_mul(&fl, sy, cr));
    R[2] = sc_add(&fl, sc_mul(&fl, cy, spcr), sc_mul(&fl, sy, sr));
    R[3] = sc_mul(&fl, sy, cp);
    R[4] = sc_add(&fl, sc_mul(&fl, sy, spsr), sc_mul(&fl, cy, cr));
    R[5] = sc_sub(&fl, sc_mul(&fl, sy, spcr), sc_mul(&fl, cy, sr));
    R[6] = sc_neg(sp);
    R[7] = sc_mul(&fl, cp, sr);
    R[8] = sc_mul(&fl, cp, cr);
    return flags_status(fl);
}

static int all_finite(const sc_t *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (!sc_isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

endless_status_t ENDLESS_N(rot_to_rpy)(const sc_t R[9], sc_t *roll, sc_t *pitch, sc_t *yaw)
{
    if (R == NULL || roll == NULL || pitch == NULL || yaw == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!all_finite(R, 9)) {
        return ENDLESS_E_NONFINITE;
    }
    sc_flags_t fl = 0;
    sc_t c = acc_sqrt(&fl, acc_mac(&fl, acc_mac(&fl, acc_zero(), R[0], R[0]), R[3], R[3]));
    *pitch = sc_atan2(sc_neg(R[6]), c);
    if (c > SC_C(1e-6)) {
        *yaw = sc_atan2(R[3], R[0]);
        *roll = sc_atan2(R[7], R[8]);
    } else {
        /* gimbal lock: only yaw - roll (or yaw + roll) is defined; report roll = 0 */
        *roll = SC_ZERO;
        *yaw = sc_atan2(sc_neg(R[1]), R[4]);
    }
    return flags_status(fl);
}

/* 2 (a b + c d), the sum exact in the accumulator */
static inline sc_t pair2(sc_flags_t *fl, sc_t a, sc_t b, sc_t c, sc_t d)
{
    sc_t s = acc_get(fl, acc_mac(fl, acc_mac(fl, acc_zero(), a, b), c, d));
    return sc_add(fl, s, s);
}

endless_status_t ENDLESS_N(rot_from_quat)(const sc_t q[4], sc_t R[9])
{
    if (q == NULL || R == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!all_finite(q, 4)) {
        return ENDLESS_E_NONFINITE;
    }
    sc_flags_t fl = 0;
    acc_t n2 = acc_zero();
    for (int i = 0; i < 4; i++) {
        n2 = acc_mac(&fl, n2, q[i], q[i]);
    }
    acc_t dev = acc_sub(&fl, n2, acc_of(SC_ONE));
    if (acc_abs(dev) > acc_of(SC_C(2e-3))) {
        return ENDLESS_E_RANGE;
    }
    sc_t n = acc_sqrt(&fl, n2);
    sc_t w = sc_div(&fl, q[0], n);
    sc_t x = sc_div(&fl, q[1], n);
    sc_t y = sc_div(&fl, q[2], n);
    sc_t z = sc_div(&fl, q[3], n);
    sc_t out[9];
    out[0] = sc_sub(&fl, SC_ONE, pair2(&fl, y, y, z, z));
    out[1] = pair2(&fl, x, y, sc_neg(w), z);
    out[2] = pair2(&fl, x, z, w, y);
    out[3] = pair2(&fl, x, y, w, z);
    out[4] = sc_sub(&fl, SC_ONE, pair2(&fl, x, x, z, z));
    out[5] = pair2(&fl, y, z, sc_neg(w), x);
    out[6] = pair2(&fl, x, z, sc_neg(w), y);
    out[7] = pair2(&fl, y, z, w, x);
    out[8] = sc_sub(&fl, SC_ONE, pair2(&fl, x, x, y, y));
    if (fl != 0u) {
        return ENDLESS_E_OVERFLOW;
    }
    for (int i = 0; i < 9; i++) {
        R[i] = out[i];
    }
    return ENDLESS_OK;
}

endless_status_t ENDLESS_N(rot_to_quat)(const sc_t R[9], sc_t q[4])
{
    if (R == NULL || q == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!all_finite(R, 9)) {
        return ENDLESS_E_NONFINITE;
    }
    sc_flags_t fl = 0;
    sc_t tr = sc_add(&fl, sc_add(&fl, R[0], R[4]), R[8]);
    sc_t out[4];
    /* Shepperd: take the square root of the largest of 1+tr, 1+R00-R11-R22, ... */
    int k = 0;
    sc_t best = tr;
    for (int i = 0; i < 3; i++) {
        if (R[4 * i] > best) {
            best = R[4 * i];
            k = i + 1;
        }
    }
    sc_t s;
    sc_t big;
    if (k == 0) {
        big = sc_half(sc_sqrt(&fl, sc_add(&fl, SC_ONE, tr)));
        s = sc_add(&fl, sc_add(&fl, big, big), sc_add(&fl, big, big));
        out[0] = big;
        out[1] = sc_div(&fl, sc_sub(&fl, R[7], R[5]), s);
        out[2] = sc_div(&fl, sc_sub(&fl, R[2], R[6]), s);
        out[3] = sc_div(&fl, sc_sub(&fl, R[3], R[1]), s);
    } else if (k == 1) {
        big =
            sc_half(sc_sqrt(&fl, sc_sub(&fl, sc_sub(&fl, sc_add(&fl, SC_ONE, R[0]), R[4]), R[8])));
        s = sc_add(&fl, sc_add(&fl, big, big), sc_add(&fl, big, big));
        out[0] = sc_div(&fl, sc_sub(&fl, R[7], R[5]), s);
        out[1] = big;
        out[2] = sc_div(&fl, sc_add(&fl, R[1], R[3]), s);
        out[3] = sc_div(&fl, sc_add(&fl, R[2], R[6]), s);
    } else if (k == 2) {
        big =
            sc_half(sc_sqrt(&fl, sc_sub(&fl, sc_sub(&fl, sc_add(&fl, SC_ONE, R[4]), R[0]), R[8])));
        s = sc_add(&fl, sc_add(&fl, big, big), sc_add(&fl, big, big));
        out[0] = sc_div(&fl, sc_sub(&fl, R[2], R[6]), s);
        out[1] = sc_div(&fl, sc_add(&fl, R[1], R[3]), s);
        out[2] = big;
        out[3] = sc_div(&fl, sc_add(&fl, R[5], R[7]), s);
    } else {
        big =
            sc_half(sc_sqrt(&fl, sc_sub(&fl, sc_sub(&fl, sc_add(&fl, SC_ONE, R[8]), R[0]), R[4])));
        s = sc_add(&fl, sc_add(&fl, big, big), sc_add(&fl, big, big));
        out[0] = sc_div(&fl, sc_sub(&fl, R[3], R[1]), s);
        out[1] = sc_div(&fl, sc_add(&fl, R[2], R[6]), s);
        out[2] = sc_div(&fl, sc_add(&fl, R[5], R[7]), s);
        out[3] = big;
    }
    if (fl != 0u) {
        return ENDLESS_E_OVERFLOW;
    }
    int neg = out[0] < SC_ZERO;
    for (int i = 0; i < 4; i++) {
        q[i] = neg ? sc_neg(out[i]) : out[i];
    }
    return ENDLESS_OK;
}

endless_status_t ENDLESS_N(chol6_factor)(uint8_t n_in, const acc_t G[36], sc_t rank_tol,
                                         ENDLESS_T(chol6) * c)
{
    if (G == NULL || c == NULL || n_in == 0u || n_in > 6u || !(rank_tol >= SC_ZERO)) {
        return ENDLESS_E_ARG;
    }
    sc_flags_t fl = 0;
    acc_t maxdiag = acc_zero();
    for (int i = 0; i < (int)n_in; i++) {
        if (!sc_isfinite(acc_get(&fl, G[6 * i + i]))) {
            return ENDLESS_E_NONFINITE;
        }
        if (G[6 * i + i] > maxdiag) {
            maxdiag = G[6 * i + i];
        }
    }
    fl = 0; /* the narrowing above only tested finiteness */
    c->n = n_in;
    c->e = 0;
    const int n = n_in;
    if (!(maxdiag > acc_zero())) {
        c->pivot_ratio = SC_ZERO;
        return ENDLESS_E_SINGULAR;
    }
    const int e = acc_exp2_even(maxdiag);
    c->e = (int8_t)e;
    const facc_t maxdiag_s = facc_from_acc(&fl, maxdiag, e);
    const facc_t threshold = acc_scale(&fl, maxdiag_s, rank_tol);
    facc_t min_pivot = maxdiag_s;
    for (int k = 0; k < n; k++) {
        facc_t d = facc_from_acc(&fl, G[6 * k + k], e);
        for (int j = 0; j < k; j++) {
            d = facc_msub(&fl, d, c->l[k][j], c->l[k][j]);
        }
        if (!(d > threshold) || !(d > 0)) {
            c->pivot_ratio = (d > 0) ? acc_ratio(d, maxdiag_s) : SC_ZERO;
            return ENDLESS_E_SINGULAR;
        }
        if (d < min_pivot) {
            min_pivot = d;
        }
        const fac_t lkk = facc_sqrt(&fl, d);
        c->l[k][k] = lkk;
        const fac_t rk = facc_rcp(&fl, lkk);
        c->l_rcp[k] = rk;
        for (int i = k + 1; i < n; i++) {
            facc_t s = facc_from_acc(&fl, G[6 * i + k], e);
            for (int j = 0; j < k; j++) {
                s = facc_msub(&fl, s, c->l[i][j], c->l[k][j]);
            }
            c->l[i][k] = facc_mul_rcp(&fl, s, rk);
        }
    }
    c->pivot_ratio = acc_ratio(min_pivot, maxdiag_s);
    return flags_status(fl);
}

endless_status_t ENDLESS_N(chol6_solve)(const ENDLESS_T(chol6) * c, const sc_t b[6], sc_t x[6])
{
    if (c == NULL || b == NULL || x == NULL || c->n == 0u || c->n > 6u) {
        return ENDLESS_E_ARG;
    }
    sc_flags_t fl = 0;
    const int n = c->n;
    /* G = 2^e L L^T: y = 2^(-e/2) L^-T (2^(-e/2) L^-1 b) */
    const int half_e = -(int)c->e / 2;
    sc_t z[6];
    for (int i = 0; i < n; i++) {
        sacc_t s = sacc_of(b[i]);
        for (int j = 0; j < i; j++) {
            s = sacc_msub(&fl, s, c->l[i][j], z[j]);
        }
        z[i] = sacc_mul_rcp(&fl, s, c->l_rcp[i]);
    }
    if (SC_CHOL_SCALED) {
        for (int i = 0; i < n; i++) {
            z[i] = sc_ldexp(&fl, z[i], half_e);
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        sacc_t s = sacc_of(z[i]);
        for (int j = i + 1; j < n; j++) {
            s = sacc_msub(&fl, s, c->l[j][i], z[j]);
        }
        z[i] = sacc_mul_rcp(&fl, s, c->l_rcp[i]);
    }
    for (int i = 0; i < n; i++) {
        x[i] = SC_CHOL_SCALED ? sc_ldexp(&fl, z[i], half_e) : z[i];
    }
    return flags_status(fl);
}
