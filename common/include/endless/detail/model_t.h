/* Template of endless/model.h (see detail/tmpl.h). */

typedef struct {
    uint8_t m;                                 /* cables */
    ENDLESS_S base[ENDLESS_MAX_CABLES][3];     /* a_i, world frame [m] */
    ENDLESS_S platform[ENDLESS_MAX_CABLES][3]; /* b_i, platform frame [m] */
    ENDLESS_S f_min[ENDLESS_MAX_CABLES];       /* [N], >= 0 */
    ENDLESS_S f_max[ENDLESS_MAX_CABLES];       /* [N], >= f_min */
    /* Optional swivelling pulley per cable (docs/cable-model.md); all zero: none, and the
     * cable is the straight segment a_i - (r + R b_i) as in the paper. */
    uint8_t pulley[ENDLESS_MAX_CABLES];            /* 1: cable i leaves over a pulley */
    ENDLESS_S pulley_axis[ENDLESS_MAX_CABLES][3];  /* swivel axis, world, unit, from a_i
                                                    * towards the winch */
    ENDLESS_S pulley_radius_m[ENDLESS_MAX_CABLES]; /* [m], in [1e-3, 1] with a pulley */
} ENDLESS_T(model);

/* Validate a model: m in [ENDLESS_MIN_CABLES, ENDLESS_MAX_CABLES]; every coordinate finite
 * with |x| <= ENDLESS_MODEL_MAX_COORD_M; 0 <= f_min <= f_max <= ENDLESS_MODEL_MAX_FORCE_N,
 * f_max > 0, f_max - f_min >= 1e-3 N (q16: also >= 2^(s-14) N with 2^s >= max f_max, so that
 * the scaled bounds stay ordered: 2 N at f_max > 16384 N); no two cables with both anchors
 * coincident; pulley[i] 0 or 1, and with a pulley an axis of norm 1 within 1e-3 and a radius
 * in [1e-3, 1] m (ENDLESS_MODEL_FIELD_PULLEY). fault (may be NULL) names the first failure. Returns
 * ENDLESS_OK, ENDLESS_E_ARG (NULL model, or m out of range), ENDLESS_E_NONFINITE, ENDLESS_E_RANGE,
 * ENDLESS_E_SINGULAR (duplicate cable). Start-up or host; O(m^2). */
endless_status_t ENDLESS_N(model_validate)(const ENDLESS_T(model) * model,
                                           endless_model_fault_t *fault);
