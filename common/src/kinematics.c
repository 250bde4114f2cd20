/* Inverse kinematics and structure matrix (one source for every number format). */
#include <stddef.h>
#include <string.h>

#include "endless/kinematics.h"

#include "sc.h"

#define PULLEY_TWO_PI 6.28318530717958647692
#define PULLEY_HALF_PI 1.57079632679489661923

/* x = unit vector orthogonal to the axis w (from the world axis least aligned with w),
 * y = w x x: the swivel angle's 0 and pi/2 directions */
static void pulley_frame(sc_flags_t *fl, const sc_t w[3], sc_t x[3], sc_t y[3])
{
    int k = 0;
    for (int j = 1; j < 3; j++) {
        if (sc_abs(w[j]) < sc_abs(w[k])) {
            k = j;
        }
    }
    sc_t e[3] = {SC_ZERO, SC_ZERO, SC_ZERO};
    e[k] = SC_ONE;
    sc_t c[3];
    sc_cross3(fl, w, e, c); /* |c| >= sqrt(2/3) since |w_k| <= 1/sqrt(3) */
    const sc_t n = acc_sqrt(
        fl, acc_mac(fl, acc_mac(fl, acc_mac(fl, acc_zero(), c[0], c[0]), c[1], c[1]), c[2], c[2]));
    const rcp_t inv = sc_recip(fl, n);
    for (int j = 0; j < 3; j++) {
        x[j] = sc_mul_rcp(fl, c[j], inv);
    }
    sc_cross3(fl, w, x, y);
}

endless_status_t ENDLESS_N(data_init)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                      endless_model_fault_t *fault)
{
    endless_status_t st = ENDLESS_N(model_validate)(model, fault);
    if (st != ENDLESS_OK) {
        return st;
    }
    if (data == NULL) {
        return ENDLESS_E_ARG;
    }
    sc_t fmax = SC_ZERO;
    for (uint8_t i = 0; i < model->m; i++) {
        fmax = sc_max(fmax, model->f_max[i]);
    }
    /* smallest s with 2^s >= max f_max; f_max <= ENDLESS_MODEL_MAX_FORCE_N < 2^15 */
    uint8_t s = 0;
    while (s < 15u && sc_from_int((int32_t)1 << s) < fmax) {
        s++;
    }
    memset(data, 0, sizeof *data);
    data->m = model->m;
    data->f_shift = s;
    /* scaled bounds, rounded inwards so that q16 results never leave [f_min, f_max]
     * (they stay ordered: q16 validation keeps every band >= 4 LSB of 2^(s-16) N) */
    sc_flags_t fl = 0;
    for (uint8_t i = 0; i < model->m; i++) {
        data->lo_s[i] = sc_ldexp_ceil(model->f_min[i], -(int)s);
        data->hi_s[i] = sc_ldexp_floor(model->f_max[i], -(int)s);
        data->fm_s[i] = sc_half(sc_add(&fl, data->lo_s[i], data->hi_s[i]));
        if (model->pulley[i] != 0u) {
            pulley_frame(&fl, model->pulley_axis[i], data->pulley_x[i], data->pulley_y[i]);
        }
    }
    return ENDLESS_OK;
}

/* Cable i over its pulley at platform anchor p = r + R b_i (world). In the pulley's plane,
 * with the centre C = a + rp e (e: unit towards p, orthogonal to the axis w) and
 * coordinates (along e, along w) from C, the platform anchor is (px, py) = (h - rp, d.w),
 * rho = |(px, py)|, and the free part has length s = sqrt(rho^2 - rp^2). The leave point
 * is rp (cos b, sin b) with cos b = (px rp + py s) / rho^2, sin b = (py rp - px s) / rho^2
 * (the tangent from p on the side the cable arrives from, -w at a), and the wrap angle is
 * the angle from a (at angle pi) to it, atan2(-sin b, -cos b) taken in [0, 2 pi). Returns 0,
 * or nonzero when p is on or inside the pulley's circle (no tangent). */
static int pulley_ik(sc_flags_t *fl, const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                     uint8_t i, const sc_t p[3])
{
    const sc_t *a = model->base[i];
    const sc_t *w = model->pulley_axis[i];
    const sc_t rp = model->pulley_radius_m[i];
    sc_t d[3];
    for (int k = 0; k < 3; k++) {
        d[k] = sc_sub(fl, p[k], a[k]);
    }
    const sc_t dx = sc_dot3(fl, d, data->pulley_x[i]);
    const sc_t dy = sc_dot3(fl, d, data->pulley_y[i]);
    const sc_t dz = sc_dot3(fl, d, w);
    const acc_t h2 = acc_mac(fl, acc_mac(fl, acc_zero(), dx, dx), dy, dy);
    sc_t e[3];
    sc_t h = SC_ZERO;
    if (h2 > SC_LEN_MIN_SQ) {
        h = acc_sqrt(fl, h2);
        const rcp_t inv_h = sc_recip(fl, h);
        const sc_t cg = sc_mul_rcp(fl, dx, inv_h);
        const sc_t sg = sc_mul_rcp(fl, dy, inv_h);
        for (int k = 0; k < 3; k++) {
            e[k] = acc_get(fl, acc_mac(fl, acc_mac(fl, acc_zero(), cg, data->pulley_x[i][k]), sg,
                                       data->pulley_y[i][k]));
        }
        data->swivel[i] = sc_atan2(dy, dx);
    } else {
        /* p on the axis: every swivel angle gives the same path; take 0 */
        for (int k = 0; k < 3; k++) {
            e[k] = data->pulley_x[i][k];
        }
        data->swivel[i] = SC_ZERO;
    }
    const sc_t px = sc_sub(fl, h, rp);
    const sc_t py = dz;
    const acc_t rho2 = acc_mac(fl, acc_mac(fl, acc_zero(), px, px), py, py);
    const acc_t s2 = acc_sub(fl, rho2, acc_mac(fl, acc_zero(), rp, rp));
    if (!(s2 > SC_LEN_MIN_SQ)) {
        return 1;
    }
    const sc_t rho = acc_sqrt(fl, rho2);
    const sc_t s = acc_sqrt(fl, s2);
    /* divided by rho twice: rho^2 would not fit Q16.16 at the model's largest coordinates */
    const sc_t cb =
        sc_div(fl, acc_div(fl, acc_mac(fl, acc_mac(fl, acc_zero(), px, rp), py, s), rho), rho);
    const sc_t sb = sc_div(
        fl, acc_div(fl, acc_mac(fl, acc_mac(fl, acc_zero(), py, rp), sc_neg(px), s), rho), rho);
    sc_t phi = sc_atan2(sc_neg(sb), sc_neg(cb));
    if (phi < sc_neg(SC_C(PULLEY_HALF_PI))) {
        phi = sc_add(fl, phi, SC_C(PULLEY_TWO_PI));
    } else if (phi < SC_ZERO) {
        /* rounding just below 0: p on the axis's line beyond a (e is the side the wrap
         * starts on, so a true wrap in (3 pi / 2, 2 pi) would need h < 0) */
        phi = SC_ZERO;
    }
    /* leave point: C + rp cos b e + rp sin b w, C = a + rp e */
    const sc_t ce = sc_add(fl, rp, sc_mul(fl, rp, cb));
    const sc_t cw = sc_mul(fl, rp, sb);
    sc_t l[3];
    acc_t len2 = acc_zero();
    for (int k = 0; k < 3; k++) {
        const sc_t q =
            sc_add(fl, a[k], acc_get(fl, acc_mac(fl, acc_mac(fl, acc_zero(), ce, e[k]), cw, w[k])));
        data->leave[i][k] = q;
        l[k] = sc_sub(fl, q, p[k]);
        len2 = acc_mac(fl, len2, l[k], l[k]);
    }
    if (!(len2 > SC_LEN_MIN_SQ)) {
        return 1;
    }
    const sc_t free_len = acc_sqrt(fl, len2);
    const rcp_t inv_len = sc_recip(fl, free_len);
    for (int k = 0; k < 3; k++) {
        data->u[i][k] = sc_mul_rcp(fl, l[k], inv_len);
    }
    data->free_length[i] = free_len;
    data->wrap[i] = phi;
    data->length[i] = sc_add(fl, sc_mul(fl, rp, phi), free_len);
    return 0;
}

endless_status_t ENDLESS_N(ik)(const ENDLESS_T(model) * model, const ENDLESS_T(pose) * pose,
                               ENDLESS_T(data) * data)
{
    if (model == NULL || pose == NULL || data == NULL) {
        return ENDLESS_E_ARG;
    }
    data->ik_valid = 0;
    if (data->m != model->m || model->m < ENDLESS_MIN_CABLES || model->m > ENDLESS_MAX_CABLES) {
        return ENDLESS_E_ARG;
    }
    for (int k = 0; k < 3; k++) {
        if (!sc_isfinite(pose->r[k])) {
            return ENDLESS_E_NONFINITE;
        }
    }
    for (int k = 0; k < 9; k++) {
        if (!sc_isfinite(pose->R[k])) {
            return ENDLESS_E_NONFINITE;
        }
    }
    sc_flags_t fl = 0;
    const sc_t *R = pose->R;
    for (uint8_t i = 0; i < model->m; i++) {
        const sc_t *b = model->platform[i];
        sc_t *rb = data->rb[i];
        sc_t *u = data->u[i];
        if (model->pulley[i] != 0u) {
            sc_t p[3];
            for (int k = 0; k < 3; k++) {
                rb[k] = sc_dot3(&fl, &R[3 * k], b);
                p[k] = sc_add(&fl, pose->r[k], rb[k]);
            }
            if (pulley_ik(&fl, model, data, i, p) != 0) {
                return ENDLESS_E_SINGULAR;
            }
        } else {
            sc_t l[3];
            acc_t len2 = acc_zero();
            for (int k = 0; k < 3; k++) {
                rb[k] = sc_dot3(&fl, &R[3 * k], b);
                l[k] = sc_sub(&fl, sc_sub(&fl, model->base[i][k], pose->r[k]), rb[k]);
                len2 = acc_mac(&fl, len2, l[k], l[k]);
            }
            if (!(len2 > SC_LEN_MIN_SQ)) {
                return ENDLESS_E_SINGULAR;
            }
            sc_t len = acc_sqrt(&fl, len2);
            data->length[i] = len;
            const rcp_t inv_len = sc_recip(&fl, len);
            for (int k = 0; k < 3; k++) {
                u[k] = sc_mul_rcp(&fl, l[k], inv_len);
                data->leave[i][k] = model->base[i][k];
            }
            data->free_length[i] = len;
            data->wrap[i] = SC_ZERO;
            data->swivel[i] = SC_ZERO;
        }
        for (int k = 0; k < 3; k++) {
            data->at[k][i] = u[k];
        }
        sc_t mom[3];
        sc_cross3(&fl, rb, u, mom);
        for (int k = 0; k < 3; k++) {
            data->at[3 + k][i] = mom[k];
        }
    }
    if (fl != 0u) {
        return ENDLESS_E_OVERFLOW;
    }
    data->ik_valid = 1;
    return ENDLESS_OK;
}
