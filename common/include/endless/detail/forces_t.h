/* Template of endless/forces.h (see detail/tmpl.h). */

typedef struct {
    /* equilibrium tolerance, relative to the force scale 2^s: accept when
     * max_k |(A^T f + w)_k| <= residual_rel * 2^s  [N or N m] */
    ENDLESS_S residual_rel;
    /* rank check of the Cholesky factor (chol6_factor's rank_tol) */
    ENDLESS_S rank_tol;
} ENDLESS_T(fd_opts);

/* Defaults: residual_rel 1e-10 (f64), 2e-5 (f32), 2^-10 (q16); rank_tol 1e-9 (f64),
 * 1e-5 (f32), 2^-15 (q16). See docs/numerics.md for how they were chosen. */
void ENDLESS_N(fd_opts_default)(ENDLESS_T(fd_opts) *opts);

/* What a distribution did. */
typedef struct {
    endless_fd_reason_t reason;
    uint8_t solves;         /* Cholesky solves made, <= m - 5 */
    uint8_t clamped;        /* cables clamped to a bound (ICF) */
    uint32_t clamped_mask;  /* bit i: cable i clamped */
    int16_t worst_cable;    /* CF/ICF failure on bounds: the worst violator; else -1 */
    ENDLESS_S residual;     /* max_k |(A^T f + w)_k| of the result [N or N m] */
    ENDLESS_S pivot_ratio;  /* of the last factorisation */
} ENDLESS_T(fd_info);

/* Closed-form distribution at the pose of the last ik. w: applied wrench (6, world frame,
 * may be NULL for zero), opts NULL for defaults, info may be NULL.
 * Returns ENDLESS_OK (f within bounds, equilibrium verified), ENDLESS_E_INFEASIBLE (f holds
 * the unconstrained solution, outside the bounds, or info->reason says why), ENDLESS_E_ARG
 * (NULL, ik not done), ENDLESS_E_NONFINITE (w), ENDLESS_E_SINGULAR (A^T A rank loss),
 * ENDLESS_E_OVERFLOW (q16). f untouched on errors other than ENDLESS_E_INFEASIBLE.
 * Control loop: one 6x6 factorisation, O(36 m). */
endless_status_t ENDLESS_N(fd_cf)(const ENDLESS_T(model) *model, ENDLESS_T(data) *data,
                                  const ENDLESS_S w[6], const ENDLESS_T(fd_opts) *opts,
                                  ENDLESS_S f[], ENDLESS_T(fd_info) *info);

/* Improved closed-form distribution; arguments as fd_cf. Returns ENDLESS_OK (every f_i in
 * [f_min_i, f_max_i], residual within tolerance), ENDLESS_E_INFEASIBLE (info->reason: too
 * few cables, rank loss, residual; f holds the last iterate, which is not a valid
 * distribution), ENDLESS_E_ARG, ENDLESS_E_NONFINITE, ENDLESS_E_OVERFLOW (q16).
 * f untouched on errors other than ENDLESS_E_INFEASIBLE.
 * Control loop: at most m - 5 factorisations (rank-1 downdates of A^T A in between). */
endless_status_t ENDLESS_N(fd_icf)(const ENDLESS_T(model) *model, ENDLESS_T(data) *data,
                                   const ENDLESS_S w[6], const ENDLESS_T(fd_opts) *opts,
                                   ENDLESS_S f[], ENDLESS_T(fd_info) *info);

/* Result of verify. */
typedef struct {
    ENDLESS_S residual;     /* max_k |(A^T f + w)_k| [N or N m] (saturated in q16) */
    ENDLESS_S worst_excess; /* largest distance of a force outside its bounds [N], 0 if none */
    int16_t worst_cable;    /* cable of worst_excess, -1 if none */
} ENDLESS_T(fd_check);

/* Check any force vector at the pose of the last ik: every f_i in [f_min_i, f_max_i]
 * (exactly) and max |A^T f + w| <= tol_residual [N or N m]. w may be NULL (zero).
 * Returns ENDLESS_OK, ENDLESS_E_INFEASIBLE (bounds or residual), ENDLESS_E_ARG,
 * ENDLESS_E_NONFINITE (f or w); check (may be NULL) is filled on OK and INFEASIBLE.
 * Any context: O(6 m). */
endless_status_t ENDLESS_N(fd_verify)(const ENDLESS_T(model) *model,
                                      const ENDLESS_T(data) *data, const ENDLESS_S w[6],
                                      const ENDLESS_S f[], ENDLESS_S tol_residual,
                                      ENDLESS_T(fd_check) *check);
