/* Template of endless/linalg.h (see detail/tmpl.h). */

/* R from roll, pitch, yaw [rad]. Returns ENDLESS_E_ARG (R NULL), ENDLESS_E_NONFINITE;
 * R untouched on error. Any context. */
endless_status_t ENDLESS_N(rot_from_rpy)(ENDLESS_S roll, ENDLESS_S pitch, ENDLESS_S yaw,
                                         ENDLESS_S R[9]);

/* Roll, pitch, yaw [rad] of a rotation, pitch in [-pi/2, pi/2], roll and yaw in [-pi, pi].
 * At the gimbal lock (|pitch| = pi/2) roll is set to 0. Returns ENDLESS_E_ARG,
 * ENDLESS_E_NONFINITE; outputs untouched on error. Any context. */
endless_status_t ENDLESS_N(rot_to_rpy)(const ENDLESS_S R[9], ENDLESS_S *roll, ENDLESS_S *pitch,
                                       ENDLESS_S *yaw);

/* R from a unit quaternion q = (w, x, y, z). |q| must be 1 within 1e-3 (a larger deviation
 * is bad input: ENDLESS_E_RANGE); q is normalised before use. Returns ENDLESS_E_ARG,
 * ENDLESS_E_NONFINITE, ENDLESS_E_RANGE, ENDLESS_E_OVERFLOW (q16); R untouched on error. */
endless_status_t ENDLESS_N(rot_from_quat)(const ENDLESS_S q[4], ENDLESS_S R[9]);

/* Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method). Returns ENDLESS_E_ARG,
 * ENDLESS_E_NONFINITE, ENDLESS_E_OVERFLOW (q16); q untouched on error. */
endless_status_t ENDLESS_N(rot_to_quat)(const ENDLESS_S R[9], ENDLESS_S q[4]);

/* Cholesky factor G = L L^T of a symmetric n x n matrix, n <= 6. */
/* The factor is of G / 2^e, with the even exponent e chosen so that the largest diagonal
 * entry of G / 2^e lies in (1/4, 1]: every |L_ij| <= 1 then, which the q16 build stores in
 * Q1.30. The solve undoes the scaling. */
typedef struct {
    uint8_t n;
    int8_t e;              /* scaling exponent (even) */
    ENDLESS_L l[6][6];     /* lower triangle of L; q16: Q1.30 */
    ENDLESS_L l_rcp[6];    /* 1 / L_kk (q16: L_kk itself, the q16 build divides exactly) */
    ENDLESS_S pivot_ratio; /* smallest pivot / largest diagonal entry of G */
} ENDLESS_T(chol6);

/* Factor the symmetric matrix G (row-major n x n in an array of 36 with stride 6; only the
 * lower triangle is read; accumulator format). rank_tol is the rank and conditioning check:
 * a pivot d_k <= rank_tol * max_i G_ii (or any non-positive pivot) is rank loss.
 * Returns ENDLESS_E_ARG (NULL, n = 0 or n > 6, rank_tol < 0), ENDLESS_E_NONFINITE,
 * ENDLESS_E_SINGULAR (rank loss: c->pivot_ratio then holds the ratio found and l is
 * incomplete), ENDLESS_E_OVERFLOW (q16). Bounded: n^3/6 multiply-adds. Any context. */
endless_status_t ENDLESS_N(chol6_factor)(uint8_t n, const ENDLESS_A G[36], ENDLESS_S rank_tol,
                                         ENDLESS_T(chol6) * c);

/* Solve L L^T x = b with a factor from chol6_factor; x may alias b. Returns ENDLESS_E_ARG,
 * ENDLESS_E_OVERFLOW (q16: the solution saturated). x untouched on ENDLESS_E_ARG. */
endless_status_t ENDLESS_N(chol6_solve)(const ENDLESS_T(chol6) * c, const ENDLESS_S b[6],
                                        ENDLESS_S x[6]);
