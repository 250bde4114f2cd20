/* Model validation (one source for every number format). */
#include <stddef.h>

#include "endless/model.h"

#include "sc.h"

static endless_status_t fail(endless_model_fault_t *fault, endless_model_field_t field, int cable,
                             int other, endless_status_t st)
{
    if (fault != NULL) {
        fault->field = field;
        fault->cable = (int16_t)cable;
        fault->other = (int16_t)other;
    }
    return st;
}

static endless_status_t check_point(const sc_t p[3])
{
    for (int k = 0; k < 3; k++) {
        if (!sc_isfinite(p[k])) {
            return ENDLESS_E_NONFINITE;
        }
        if (sc_abs(p[k]) > sc_from_int(ENDLESS_MODEL_MAX_COORD_M)) {
            return ENDLESS_E_RANGE;
        }
    }
    return ENDLESS_OK;
}

static int same_point(const sc_t a[3], const sc_t b[3])
{
    /* coincident within 1e-9 m (exactly equal in q16, whose resolution is coarser) */
    sc_t tol = SC_C(1e-9);
    return sc_abs(a[0] - b[0]) <= tol && sc_abs(a[1] - b[1]) <= tol && sc_abs(a[2] - b[2]) <= tol;
}

static endless_status_t check_pulley(const ENDLESS_T(model) * model, int i)
{
    if (model->pulley[i] == 0u) {
        return ENDLESS_OK;
    }
    if (model->pulley[i] != 1u) {
        return ENDLESS_E_RANGE;
    }
    const sc_t *w = model->pulley_axis[i];
    const sc_t rp = model->pulley_radius_m[i];
    if (!sc_isfinite(w[0]) || !sc_isfinite(w[1]) || !sc_isfinite(w[2]) || !sc_isfinite(rp)) {
        return ENDLESS_E_NONFINITE;
    }
    for (int k = 0; k < 3; k++) {
        if (sc_abs(w[k]) > SC_C(1.01)) {
            return ENDLESS_E_RANGE;
        }
    }
    sc_flags_t fl = 0;
    /* |w|^2 in [1 - 2e-3, 1 + 2e-3]: |w| = 1 within 1e-3 */
    const sc_t n2 = sc_dot3(&fl, w, w);
    if (fl != 0u || n2 < SC_C(0.998) || n2 > SC_C(1.002)) {
        return ENDLESS_E_RANGE;
    }
    if (rp < SC_C(1e-3) || rp > SC_ONE) {
        return ENDLESS_E_RANGE;
    }
    return ENDLESS_OK;
}

endless_status_t ENDLESS_N(model_validate)(const ENDLESS_T(model) * model,
                                           endless_model_fault_t *fault)
{
    if (model == NULL) {
        return fail(fault, ENDLESS_MODEL_FIELD_NONE, -1, -1, ENDLESS_E_ARG);
    }
    const int m = model->m;
    if (m < ENDLESS_MIN_CABLES || m > ENDLESS_MAX_CABLES) {
        return fail(fault, ENDLESS_MODEL_FIELD_COUNT, -1, -1, ENDLESS_E_ARG);
    }
    const sc_t fmax_limit = sc_from_int(ENDLESS_MODEL_MAX_FORCE_N);
    const sc_t min_band = SC_C(1e-3);
    for (int i = 0; i < m; i++) {
        endless_status_t st = check_point(model->base[i]);
        if (st != ENDLESS_OK) {
            return fail(fault, ENDLESS_MODEL_FIELD_BASE, i, -1, st);
        }
        st = check_point(model->platform[i]);
        if (st != ENDLESS_OK) {
            return fail(fault, ENDLESS_MODEL_FIELD_PLATFORM, i, -1, st);
        }
        const sc_t lo = model->f_min[i];
        const sc_t hi = model->f_max[i];
        if (!sc_isfinite(lo)) {
            return fail(fault, ENDLESS_MODEL_FIELD_F_MIN, i, -1, ENDLESS_E_NONFINITE);
        }
        if (!sc_isfinite(hi)) {
            return fail(fault, ENDLESS_MODEL_FIELD_F_MAX, i, -1, ENDLESS_E_NONFINITE);
        }
        if (lo < SC_ZERO) {
            return fail(fault, ENDLESS_MODEL_FIELD_F_MIN, i, -1, ENDLESS_E_RANGE);
        }
        /* f_max - f_min >= 1e-3 N keeps the inward-rounded scaled bounds of q16 ordered */
        if (hi > fmax_limit || hi - lo < min_band) {
            return fail(fault, ENDLESS_MODEL_FIELD_F_MAX, i, -1, ENDLESS_E_RANGE);
        }
    }
    for (int i = 0; i < m; i++) {
        endless_status_t st = check_pulley(model, i);
        if (st != ENDLESS_OK) {
            return fail(fault, ENDLESS_MODEL_FIELD_PULLEY, i, -1, st);
        }
    }
#if defined(ENDLESS_FMT_Q16)
    /* Q16.16 solves forces scaled by 2^-s (2^s >= max f_max, kinematics.c) and rounds the
     * scaled bounds inwards by up to one LSB of 2^(s-16) N each: a band below 4 such LSB
     * (2^(s-14) N, 2 N at s = 15) could come out empty or too narrow to solve in. */
    {
        sc_t fmax = SC_ZERO;
        for (int i = 0; i < m; i++) {
            fmax = sc_max(fmax, model->f_max[i]);
        }
        int s = 0;
        while (s < 15 && sc_from_int((int32_t)1 << s) < fmax) {
            s++;
        }
        for (int i = 0; i < m; i++) {
            if ((int64_t)model->f_max[i] - model->f_min[i] < ((int64_t)1 << (s + 2))) {
                return fail(fault, ENDLESS_MODEL_FIELD_F_MAX, i, -1, ENDLESS_E_RANGE);
            }
        }
    }
#endif
    for (int i = 0; i < m; i++) {
        for (int j = i + 1; j < m; j++) {
            if (same_point(model->base[i], model->base[j]) &&
                same_point(model->platform[i], model->platform[j])) {
                return fail(fault, ENDLESS_MODEL_FIELD_DUPLICATE, i, j, ENDLESS_E_SINGULAR);
            }
        }
    }
    if (fault != NULL) {
        fault->field = ENDLESS_MODEL_FIELD_NONE;
        fault->cable = -1;
        fault->other = -1;
    }
    return ENDLESS_OK;
}
