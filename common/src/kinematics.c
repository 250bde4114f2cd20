/* Inverse kinematics and structure matrix (one source for every number format). */
#include <stddef.h>
#include <string.h>

#include "endless/kinematics.h"

#include "sc.h"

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
    }
    return ENDLESS_OK;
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
        sc_t *u = data->u[i];
        for (int k = 0; k < 3; k++) {
            u[k] = sc_mul_rcp(&fl, l[k], inv_len);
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
