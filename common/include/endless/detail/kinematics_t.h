/* Template of endless/kinematics.h (see detail/tmpl.h). */

/* Platform pose: position of the platform origin [m] and rotation (platform to world). */
typedef struct {
    ENDLESS_S r[3];
    ENDLESS_S R[9]; /* row-major, from rot_from_rpy / rot_from_quat */
} ENDLESS_T(pose);

/* Per-pose results and scratch. Fields are valid after the call that documents them. */
typedef struct {
    uint8_t m;       /* cables (copied from the model by data_init) */
    uint8_t f_shift; /* force scale 2^f_shift >= max f_max (forces are solved as f / 2^s) */
    uint8_t ik_valid;
    /* after ik: */
    ENDLESS_S length[ENDLESS_MAX_CABLES]; /* |l_i| [m] */
    ENDLESS_S u[ENDLESS_MAX_CABLES][3];   /* unit vectors, world frame */
    ENDLESS_S rb[ENDLESS_MAX_CABLES][3];  /* R b_i, world frame [m] */
    ENDLESS_S at[6][ENDLESS_MAX_CABLES];  /* structure matrix A^T, row-major 6 x m */
    /* after ik, the pulley model (docs/cable-model.md); without a pulley free_length = length,
     * wrap = swivel = 0 and leave = a_i: */
    ENDLESS_S free_length[ENDLESS_MAX_CABLES]; /* straight part, leave point to R b_i + r [m] */
    ENDLESS_S wrap[ENDLESS_MAX_CABLES];        /* wrap angle on the pulley [rad], [0, 2 pi) */
    ENDLESS_S swivel[ENDLESS_MAX_CABLES];      /* swivel angle about the axis [rad], (-pi, pi] */
    ENDLESS_S leave[ENDLESS_MAX_CABLES][3];    /* leave point, world [m] */
    /* scratch of the force distribution (forces.h): */
    ENDLESS_A gram[36]; /* A_F^T A_F over the free cables */
    ENDLESS_T(chol6) chol;
    ENDLESS_S fs[ENDLESS_MAX_CABLES];    /* scaled forces f / 2^s */
    ENDLESS_S as[6][ENDLESS_MAX_CABLES]; /* nearest: A^T with power-of-two row scaling */
    ENDLESS_S zs[ENDLESS_MAX_CABLES];    /* nearest: f_m - A lambda (scaled) */
    ENDLESS_S ps[ENDLESS_MAX_CABLES];    /* nearest: A dlambda, the line search direction */
    /* set by data_init: */
    ENDLESS_S lo_s[ENDLESS_MAX_CABLES]; /* scaled bounds f / 2^s, rounded inwards */
    ENDLESS_S hi_s[ENDLESS_MAX_CABLES];
    ENDLESS_S fm_s[ENDLESS_MAX_CABLES]; /* scaled mid-range force */
    /* swivel angle 0 direction and its normal: unit, orthogonal to the pulley axis, world */
    ENDLESS_S pulley_x[ENDLESS_MAX_CABLES][3];
    ENDLESS_S pulley_y[ENDLESS_MAX_CABLES][3];
} ENDLESS_T(data);

/* Prepare data for a model: validates the model (see model_validate, fault may be NULL)
 * and computes the force scale and the scaled force bounds. Returns the statuses of model_validate
 * and ENDLESS_E_ARG (data NULL); data is zeroed except m and f_shift on success, untouched on
 * error. Start-up or host. */
endless_status_t ENDLESS_N(data_init)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                      endless_model_fault_t *fault);

/* Inverse kinematics and structure matrix at a pose: fills length, u, rb, at, free_length,
 * wrap, swivel, leave. A cable with a pulley (model->pulley[i]) wraps from a_i around the
 * pulley, turned about its axis into the plane of the platform anchor, and leaves at the
 * tangent point: length = radius * wrap + free_length, u points from the platform anchor to
 * the leave point, and the column of A^T is the gradient of the length (docs/cable-model.md).
 * Cables without a pulley are computed exactly as before pulleys existed.
 * The model must have been passed to data_init with this data.
 * Returns ENDLESS_E_ARG (NULL, data not initialised for this model's m),
 * ENDLESS_E_NONFINITE (pose), ENDLESS_E_SINGULAR (a cable of zero length: platform anchor
 * on its base anchor; |l| below 1e-6 m, 2^-15 m in q16; with a pulley, a platform anchor
 * within 1e-6 m of the pulley's circle or inside it), ENDLESS_E_OVERFLOW (q16).
 * On error data->ik_valid is 0 and the per-pose fields are unspecified.
 * Control loop: O(m), no branches on data beyond the checks. */
endless_status_t ENDLESS_N(ik)(const ENDLESS_T(model) * model, const ENDLESS_T(pose) * pose,
                               ENDLESS_T(data) * data);
