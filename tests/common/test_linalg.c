/* Rotations and the 6x6 Cholesky solve, in the format named by ENDLESS_FMT_*. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "tfmt.h"

#define PI 3.14159265358979323846

static void assert_near(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol)) {
        fail_msg("%s [%s]: got %.9g, want %.9g (tol %.3g)", what, FMT_NAME, got, want, tol);
    }
}

static void assert_mat_near(const tsc_t R[9], const double W[9], double tol)
{
    for (int i = 0; i < 9; i++) {
        char what[32];
        snprintf(what, sizeof what, "R[%d]", i);
        assert_near(to_d(R[i]), W[i], tol, what);
    }
}

static void test_rpy_hand_values(void **state)
{
    (void)state;
    tsc_t R[9];
    const double yaw90[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
    assert_int_equal(F(rot_from_rpy)(from_d(0), from_d(0), from_d(PI / 2), R), ENDLESS_OK);
    assert_mat_near(R, yaw90, TOL_UNIT);
    const double roll90[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
    assert_int_equal(F(rot_from_rpy)(from_d(PI / 2), from_d(0), from_d(0), R), ENDLESS_OK);
    assert_mat_near(R, roll90, TOL_UNIT);
    const double pitch90[9] = {0, 0, 1, 0, 1, 0, -1, 0, 0};
    assert_int_equal(F(rot_from_rpy)(from_d(0), from_d(PI / 2), from_d(0), R), ENDLESS_OK);
    assert_mat_near(R, pitch90, TOL_UNIT);
    /* composition order: yaw 90 after roll 90 maps y to z and z to -x */
    const double rz_rx[9] = {0, 0, 1, 1, 0, 0, 0, 1, 0};
    assert_int_equal(F(rot_from_rpy)(from_d(PI / 2), from_d(0), from_d(PI / 2), R), ENDLESS_OK);
    assert_mat_near(R, rz_rx, TOL_UNIT);
    /* angles outside [-pi, pi] are reduced */
    const double yawm90[9] = {0, 1, 0, -1, 0, 0, 0, 0, 1};
    assert_int_equal(F(rot_from_rpy)(from_d(0), from_d(0), from_d(3 * PI / 2), R), ENDLESS_OK);
    assert_mat_near(R, yawm90, 3 * TOL_UNIT);
}

static void test_rpy_round_trip(void **state)
{
    (void)state;
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 42);
    for (int n = 0; n < 2000; n++) {
        double a[3] = {endless_test_rng_uniform(&rng, -3.1, 3.1),
                       endless_test_rng_uniform(&rng, -1.4, 1.4),
                       endless_test_rng_uniform(&rng, -3.1, 3.1)};
        tsc_t R[9];
        assert_int_equal(F(rot_from_rpy)(from_d(a[0]), from_d(a[1]), from_d(a[2]), R), ENDLESS_OK);
        /* orthonormal */
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                double s = 0;
                for (int k = 0; k < 3; k++) {
                    s += to_d(R[3 * i + k]) * to_d(R[3 * j + k]);
                }
                assert_near(s, i == j ? 1.0 : 0.0, 4 * TOL_UNIT, "R R^T");
            }
        }
        tsc_t r, p, y;
        assert_int_equal(F(rot_to_rpy)(R, &r, &p, &y), ENDLESS_OK);
        assert_near(to_d(r), a[0], 20 * TOL_ANGLE, "roll");
        assert_near(to_d(p), a[1], 20 * TOL_ANGLE, "pitch");
        assert_near(to_d(y), a[2], 20 * TOL_ANGLE, "yaw");
        /* R -> quaternion -> R */
        tsc_t q[4], R2[9];
        assert_int_equal(F(rot_to_quat)(R, q), ENDLESS_OK);
        assert_true(to_d(q[0]) >= 0.0);
        assert_int_equal(F(rot_from_quat)(q, R2), ENDLESS_OK);
        double W[9];
        for (int i = 0; i < 9; i++) {
            W[i] = to_d(R[i]);
        }
        assert_mat_near(R2, W, 8 * TOL_UNIT);
    }
}

static void test_gimbal_lock(void **state)
{
    (void)state;
    tsc_t R[9], r, p, y;
    assert_int_equal(F(rot_from_rpy)(from_d(0.0), from_d(PI / 2), from_d(0.7), R), ENDLESS_OK);
    assert_int_equal(F(rot_to_rpy)(R, &r, &p, &y), ENDLESS_OK);
    assert_near(to_d(p), PI / 2, 2e-3, "pitch at lock");
    /* roll is reported 0: the same rotation must come back */
    tsc_t R2[9];
    assert_int_equal(F(rot_from_rpy)(r, p, y, R2), ENDLESS_OK);
    double W[9];
    for (int i = 0; i < 9; i++) {
        W[i] = to_d(R[i]);
    }
    assert_mat_near(R2, W, 2e-3);
}

static void test_quat_bad_input(void **state)
{
    (void)state;
    tsc_t R[9];
    const tsc_t not_unit[4] = {from_d(1.1), from_d(0), from_d(0), from_d(0)};
    assert_int_equal(F(rot_from_quat)(not_unit, R), ENDLESS_E_RANGE);
    const tsc_t zero[4] = {0, 0, 0, 0};
    assert_int_equal(F(rot_from_quat)(zero, R), ENDLESS_E_RANGE);
    assert_int_equal(F(rot_from_quat)(NULL, R), ENDLESS_E_ARG);
    assert_int_equal(F(rot_from_quat)(zero, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(rot_from_rpy)(from_d(0), from_d(0), from_d(0), NULL), ENDLESS_E_ARG);
    assert_int_equal(F(rot_to_rpy)(R, NULL, NULL, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(rot_to_quat)(NULL, NULL), ENDLESS_E_ARG);
    /* a slightly non-unit quaternion is normalised */
    const tsc_t near_unit[4] = {from_d(0.7075), from_d(0.7075), from_d(0), from_d(0)};
    assert_int_equal(F(rot_from_quat)(near_unit, R), ENDLESS_OK);
    const double roll90[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
    assert_mat_near(R, roll90, 4 * TOL_UNIT);
#if !defined(ENDLESS_FMT_Q16)
    const tsc_t nan_q[4] = {(tsc_t)NAN, 0, 0, 0};
    assert_int_equal(F(rot_from_quat)(nan_q, R), ENDLESS_E_NONFINITE);
    assert_int_equal(F(rot_from_rpy)((tsc_t)INFINITY, 0, 0, R), ENDLESS_E_NONFINITE);
    tsc_t Rn[9] = {0};
    Rn[4] = (tsc_t)NAN;
    tsc_t r, p, y, q[4];
    assert_int_equal(F(rot_to_rpy)(Rn, &r, &p, &y), ENDLESS_E_NONFINITE);
    assert_int_equal(F(rot_to_quat)(Rn, q), ENDLESS_E_NONFINITE);
#endif
}

/* G = M M^T + I for a fixed M: symmetric positive definite with known solution */
static void make_spd(tacc_t G[36], double Gd[36])
{
    const double M[6][6] = {{2, 0.5, 0, 0.1, 0, 0.3},   {0, 1.5, 0.2, 0, 0.4, 0},
                            {0.3, 0, 1.2, 0, 0, 0.2},   {0, 0.2, 0, 1.1, 0.1, 0},
                            {0.1, 0, 0.3, 0, 0.9, 0.1}, {0, 0.1, 0, 0.2, 0, 0.8}};
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j < 6; j++) {
            double s = (i == j) ? 1.0 : 0.0;
            for (int k = 0; k < 6; k++) {
                s += M[i][k] * M[j][k];
            }
            Gd[6 * i + j] = s;
            G[6 * i + j] = acc_from_d(s);
        }
    }
}

static void test_chol_solve(void **state)
{
    (void)state;
    tacc_t G[36];
    double Gd[36];
    make_spd(G, Gd);
    const double x_want[6] = {1, -2, 0.5, 3, -1, 0.25};
    double b[6];
    tsc_t bs[6];
    for (int i = 0; i < 6; i++) {
        b[i] = 0;
        for (int j = 0; j < 6; j++) {
            b[i] += Gd[6 * i + j] * x_want[j];
        }
        bs[i] = from_d(b[i]);
    }
    tchol_t c;
    assert_int_equal(F(chol6_factor)(6, G, from_d(1e-9), &c), ENDLESS_OK);
    assert_true(to_d(c.pivot_ratio) > 0.05);
    tsc_t x[6];
    assert_int_equal(F(chol6_solve)(&c, bs, x), ENDLESS_OK);
    for (int i = 0; i < 6; i++) {
        assert_near(to_d(x[i]), x_want[i], 50 * TOL_UNIT, "x");
    }
    /* smaller systems use the leading block */
    assert_int_equal(F(chol6_factor)(3, G, from_d(1e-9), &c), ENDLESS_OK);
    assert_int_equal(c.n, 3);
}

static void test_chol_rank_loss(void **state)
{
    (void)state;
    /* rank 5: the last row and column are a copy of the first */
    tacc_t G[36];
    double Gd[36];
    make_spd(G, Gd);
    for (int j = 0; j < 6; j++) {
        G[6 * 5 + j] = G[6 * 0 + j];
        G[6 * j + 5] = G[6 * j + 0];
    }
    G[35] = G[0];
    tchol_t c;
    assert_int_equal(F(chol6_factor)(6, G, from_d(1e-3), &c), ENDLESS_E_SINGULAR);
    assert_true(to_d(c.pivot_ratio) < 1e-3);
    /* a zero matrix and a negative diagonal are rank loss, not a crash */
    tacc_t Z[36];
    memset(Z, 0, sizeof Z);
    assert_int_equal(F(chol6_factor)(6, Z, from_d(1e-9), &c), ENDLESS_E_SINGULAR);
    make_spd(G, Gd);
    G[14] = acc_from_d(-1.0);
    assert_int_equal(F(chol6_factor)(6, G, from_d(1e-9), &c), ENDLESS_E_SINGULAR);
    /* arguments */
    assert_int_equal(F(chol6_factor)(7, G, from_d(1e-9), &c), ENDLESS_E_ARG);
    assert_int_equal(F(chol6_factor)(0, G, from_d(1e-9), &c), ENDLESS_E_ARG);
    assert_int_equal(F(chol6_factor)(6, NULL, from_d(1e-9), &c), ENDLESS_E_ARG);
    assert_int_equal(F(chol6_factor)(6, G, from_d(-1.0), &c), ENDLESS_E_ARG);
    assert_int_equal(F(chol6_solve)(NULL, NULL, NULL), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rpy_hand_values), cmocka_unit_test(test_rpy_round_trip),
        cmocka_unit_test(test_gimbal_lock),     cmocka_unit_test(test_quat_bad_input),
        cmocka_unit_test(test_chol_solve),      cmocka_unit_test(test_chol_rank_loss),
    };
    return cmocka_run_group_tests_name("linalg_" FMT_NAME, tests, NULL, NULL);
}
