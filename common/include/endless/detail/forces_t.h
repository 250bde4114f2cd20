/* Template of endless/forces.h (see detail/tmpl.h). */

typedef struct {
    /* equilibrium tolerance, relative to the force scale 2^s: accept when
     * max_k |(A^T f + w)_k| <= residual_rel * 2^s  [N or N m] */
    ENDLESS_S residual_rel;
    /* rank check of the Cholesky factor (chol6_factor's rank_tol) */
    ENDLESS_S rank_tol;
    /* nearest: cap on Newton steps, 1..ENDLESS_FD_NEAREST_MAX_ITER */
    uint8_t max_iter;
} ENDLESS_T(fd_opts);

/* Defaults: residual_rel 1e-10 (f64), 2e-5 (f32), 2^-10 (q16); rank_tol 1e-9 (f64),
 * 1e-5 (f32), 2^-15 (q16); max_iter ENDLESS_FD_NEAREST_DEFAULT_ITER. See docs/numerics.md
 * for how they were chosen. */
void ENDLESS_N(fd_opts_default)(ENDLESS_T(fd_opts) * opts);

/* What a distribution did. */
typedef struct {
    endless_fd_reason_t reason;
    uint8_t solves;        /* Cholesky factorisations: CF/ICF <= m - 5; nearest: one per step,
                            * more when cables are added (saturates at 255) */
    uint8_t iterations;    /* nearest: Newton steps taken (0 when the warm start already
                            * solves the pose, 1 when CF is feasible cold); CF/ICF: 0 */
    uint8_t clamped;       /* cables clamped to a bound (ICF) */
    uint32_t clamped_mask; /* bit i: cable i clamped */
    int16_t worst_cable;   /* CF/ICF failure on bounds: the worst violator; else -1 */
    int8_t row_shift;      /* nearest: moment rows scaled by 2^row_shift (< 0: force rows
                            * by 2^-row_shift) for the solve and the residual test */
    ENDLESS_S residual;    /* max_k |(A^T f + w)_k| of the result [N or N m] */
    ENDLESS_S pivot_ratio; /* of the last factorisation */
} ENDLESS_T(fd_info);

/* Closed-form distribution at the pose of the last ik. w: applied wrench (6, world frame,
 * may be NULL for zero), opts NULL for defaults, info may be NULL.
 * Returns ENDLESS_OK (f within bounds, equilibrium verified), ENDLESS_E_INFEASIBLE (f holds
 * the unconstrained solution, outside the bounds, or info->reason says why), ENDLESS_E_ARG
 * (NULL, ik not done), ENDLESS_E_NONFINITE (w), ENDLESS_E_SINGULAR (A^T A rank loss),
 * ENDLESS_E_OVERFLOW (q16). f untouched on errors other than ENDLESS_E_INFEASIBLE.
 * Control loop: one 6x6 factorisation, O(36 m). */
endless_status_t ENDLESS_N(fd_cf)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                  const ENDLESS_S w[6], const ENDLESS_T(fd_opts) * opts,
                                  ENDLESS_S f[], ENDLESS_T(fd_info) * info);

/* Improved closed-form distribution; arguments as fd_cf. Returns ENDLESS_OK (every f_i in
 * [f_min_i, f_max_i], residual within tolerance), ENDLESS_E_INFEASIBLE (info->reason: too
 * few cables, rank loss, residual; f holds the last iterate, which is not a valid
 * distribution), ENDLESS_E_ARG, ENDLESS_E_NONFINITE, ENDLESS_E_OVERFLOW (q16).
 * f untouched on errors other than ENDLESS_E_INFEASIBLE.
 * Control loop: at most m - 5 factorisations (rank-1 downdates of A^T A in between). */
endless_status_t ENDLESS_N(fd_icf)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                   const ENDLESS_S w[6], const ENDLESS_T(fd_opts) * opts,
                                   ENDLESS_S f[], ENDLESS_T(fd_info) * info);

/* ICF warm-started by a clamp set: the cables of `clamped` (bit i: cable i) are held at their
 * bounds from the start (the upper bound where `at_max` has bit i, else the lower), then ICF
 * goes on as fd_icf, clamping the worst violator of the rest until none is left. Along a
 * sequence of neighbouring poses the previous pose's set (info->clamped_mask, and which of
 * those forces are at f_max) usually is the final one, so one solve suffices. Returns as
 * fd_icf; ENDLESS_OK is a verified distribution as there, but a rejection only means that this
 * start failed (a cable held wrongly is never released): call fd_icf or fd_nearest then.
 * clamped = 0 is fd_icf. Bits of cables >= m are ignored. */
endless_status_t ENDLESS_N(fd_icf_warm)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                        const ENDLESS_S w[6], const ENDLESS_T(fd_opts) * opts,
                                        uint32_t clamped, uint32_t at_max, ENDLESS_S f[],
                                        ENDLESS_T(fd_info) * info);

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
endless_status_t ENDLESS_N(fd_verify)(const ENDLESS_T(model) * model, const ENDLESS_T(data) * data,
                                      const ENDLESS_S w[6], const ENDLESS_S f[],
                                      ENDLESS_S tol_residual, ENDLESS_T(fd_check) * check);

/* Warm start of fd_nearest: the caller's, one per trajectory (or per thread on the host).
 * Holds the dual variables of the last accepted pose; fd_nearest reads it when valid != 0 and
 * rewrites it on ENDLESS_OK only (a rejected pose leaves the previous one). Zero it (or call
 * fd_warm_reset) to start cold. The content is only a starting point: any value, even one
 * from another pose or robot of the same force scale, gives a correct result, only the
 * iteration count changes. */
typedef struct {
    ENDLESS_S lambda[6]; /* dual variables, scaled rows and forces (internal units) */
    int8_t row_shift;    /* the row scaling lambda belongs to */
    uint8_t valid;
} ENDLESS_T(fd_warm);

/* Start the next fd_nearest cold (lambda = 0: its first step is then exactly CF).
 * NULL is ignored. Any context. */
void ENDLESS_N(fd_warm_reset)(ENDLESS_T(fd_warm) * warm);

/* Nearest feasible force distribution at the pose of the last ik:
 *   f = argmin ||f - f_m||  subject to  A^T f + w = 0,  f_min <= f <= f_max  [N],
 * f_m = (f_min + f_max) / 2, w the applied wrench (6, world frame, N and N m, NULL for zero).
 * The result is unique and continuous in the pose and w wherever the pose is feasible (it is
 * the projection of f_m onto a convex set), unlike ICF's.
 *
 * Method: semi-smooth Newton on the dual of the projection. For dual variables lambda (6),
 * f(lambda) = clip(f_m - A lambda); the residual F = A^T f(lambda) + w is the gradient of a
 * convex, piecewise quadratic dual function psi. A step solves (A_F^T A_F) d = F with the
 * free cables F (those strictly inside their bounds at lambda): one 6x6 Cholesky, the kernel
 * of ICF, but a cable leaves the clamped set again as soon as f_m - A lambda is back inside
 * its bounds. From lambda = 0 the first step is exactly CF. Globalisation: lambda += t d with
 * the exact minimiser t of psi along d on (0, 1] (t = 1 whenever psi still decreases at 1),
 * which decreases psi at least as much as an Armijo search. When A_F^T A_F fails the rank
 * check the clamped cables nearest to their bounds join the step's matrix one by one until it
 * passes (at a degenerate solution those are the cables exactly at a bound); any positive
 * definite matrix gives a descent direction. The moment rows of A^T (and of w) are scaled per pose
 * by a power of two (exact in every format; info->row_shift) so that the rank and residual tests
 * mix N and N m no more.
 *
 * Accepts when max_k |F_k| <= residual_rel 2^s on the force rows and
 * residual_rel 2^s 2^-row_shift on the moment rows (a tolerance that scales with the moment
 * arm) and then checks f with fd_verify (tolerance residual_rel 2^s max(1, 2^-row_shift)):
 * every accepted vector passes it. Rejects, with a proof, when a direction c (the current
 * lambda or the Newton step) separates: |c^T (A^T f_m + w)| > sum_i |c^T a_i| (f_max_i -
 * f_min_i) / 2 beyond a rounding margin, i.e. -w is outside {A^T f : f in the box} (the
 * support-function test of the host's Dykstra).
 *
 * model, data: as fd_icf (ik done). w may be NULL. opts NULL for defaults. warm may be NULL
 * (cold start). f: m forces [N]. info may be NULL; info->iterations counts Newton steps.
 * Returns:
 *   ENDLESS_OK            f within [f_min, f_max] exactly (cables at a bound hold it
 *                         exactly), equilibrium within the tolerance above; warm updated.
 *   ENDLESS_E_INFEASIBLE  info->reason: SEPARATED (certified: no distribution exists),
 *                         RANK (A^T A of all cables fails the rank check: rank(A^T) < 6),
 *                         MAXITER (no verdict within opts->max_iter steps: a pose on the
 *                         border of the workspace; treat as infeasible), RESIDUAL (the
 *                         final fd_verify refused); f holds clip(f_m - A lambda) of the last
 *                         iterate (within bounds, not in equilibrium); warm untouched.
 *   ENDLESS_E_ARG         NULL model, data or f; ik not done; opts->max_iter out of range.
 *   ENDLESS_E_NONFINITE   w not finite.
 *   ENDLESS_E_OVERFLOW    q16: an intermediate saturated (f untouched).
 * f untouched on errors other than ENDLESS_E_INFEASIBLE.
 * Control loop: at most opts->max_iter steps, each O(21 m) for the Gram matrix (rank-1
 * updates when few cables change), one 6x6 factorisation (up to 2 m when the free cables do
 * not span: every clamped cable is tried once, then added one by one) and O(m) per line
 * search trial (at most ENDLESS_FD_NEAREST_LS_STEPS + ENDLESS_FD_NEAREST_EXPAND + 2); no heap,
 * no recursion. Measured steps and times: docs/feasibility.md, docs/benchmarks.md. */
endless_status_t ENDLESS_N(fd_nearest)(const ENDLESS_T(model) * model, ENDLESS_T(data) * data,
                                       const ENDLESS_S w[6], const ENDLESS_T(fd_opts) * opts,
                                       ENDLESS_T(fd_warm) * warm, ENDLESS_S f[],
                                       ENDLESS_T(fd_info) * info);
