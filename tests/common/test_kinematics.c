/* Inverse kinematics and structure matrix against hand-computed values, in the format
 * named by ENDLESS_FMT_*. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "tfmt.h"

#define PI 3.14159265358979323846

static void assert_near(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol)) {
        fail_msg("%s [%s]: got %.9g, want %.9g (tol %.3g)", what, FMT_NAME, got, want, tol);
    }
}

static tmodel_t model;
static tdata_t data;

static int setup(void **state)
{
    (void)state;
    endless_model_f64_t md;
    endless_test_z12_paper(&md, 10.0);
    tmodel_from(&md, &model);
    return F(data_init)(&model, &data, NULL) == ENDLESS_OK ? 0 : -1;
}

/* expected column i of A^T for l = a - r - Rb, worked out by hand in the comments */
static void check_cable(int i, const double l[3], const double rb[3])
{
    double len = sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    double u[3] = {l[0] / len, l[1] / len, l[2] / len};
    double mom[3] = {rb[1] * u[2] - rb[2] * u[1], rb[2] * u[0] - rb[0] * u[2],
                     rb[0] * u[1] - rb[1] * u[0]};
    char what[48];
    snprintf(what, sizeof what, "length %d", i);
    assert_near(to_d(data.length[i]), len, 2 * TOL_LEN * len, what);
    for (int k = 0; k < 3; k++) {
        snprintf(what, sizeof what, "u[%d][%d]", i, k);
        assert_near(to_d(data.at[k][i]), u[k], 2 * TOL_UNIT, what);
        snprintf(what, sizeof what, "moment[%d][%d]", i, k);
        assert_near(to_d(data.at[3 + k][i]), mom[k], 2 * TOL_UNIT, what);
        snprintf(what, sizeof what, "rb[%d][%d]", i, k);
        assert_near(to_d(data.rb[i][k]), rb[k], 2 * TOL_UNIT, what);
    }
}

static void test_ik_identity(void **state)
{
    (void)state;
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    assert_int_equal(data.ik_valid, 1);
    /* cable 1: a = (-2, 2, 3), b = (0.3, 0, 0.5): l = (-2.3, 2, 1), |l| = sqrt(10.29) */
    assert_near(to_d(data.length[0]), 3.2078029864690883, 2e-4, "length 1 by hand");
    /* moment of cable 1: b x u = (0 - 0.5 * 2, 0.5 * -2.3 - 0.3 * 1, 0.3 * 2) / |l| */
    assert_near(to_d(data.at[5][0]), 0.6 / 3.2078029864690883, 1e-4, "Mz of cable 1 by hand");
    const double l1[3] = {-2.3, 2, 1}, rb1[3] = {0.3, 0, 0.5};
    check_cable(0, l1, rb1);
    /* cable 6: a = (2, 2, 2), b = (0, 0, 0.3): l = (2, 2, 0.2) */
    const double l6[3] = {2, 2, 0.2}, rb6[3] = {0, 0, 0.3};
    check_cable(5, l6, rb6);
    /* cable 11: a = (2, -2, 0), b = 0: l = (2, -2, -1.5), |l| = sqrt(10.25), no moment */
    const double l11[3] = {2, -2, -1.5}, rb11[3] = {0, 0, 0};
    check_cable(10, l11, rb11);
    assert_near(to_d(data.length[10]), 3.2015621187164243, 2e-4, "length 11 by hand");
}

static void test_ik_rotated(void **state)
{
    (void)state;
    tpose_t p;
    /* yaw 90 deg at (0.5, -0.25, 1): R b1 = (0, 0.3, 0.5) */
    tpose_make(0.5, -0.25, 1.0, 0, 0, PI / 2, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    const double l1[3] = {-2 - 0.5 - 0, 2 + 0.25 - 0.3, 3 - 1 - 0.5}, rb1[3] = {0, 0.3, 0.5};
    check_cable(0, l1, rb1);
    const double l3[3] = {2 - 0.5, -2 + 0.25 - 0.3, 3 - 1 - 0.5};
    check_cable(2, l3, rb1);
    /* roll 90 deg: R b6 = R (0, 0, 0.3) = (0, -0.3, 0) */
    tpose_make(0, 0, 1.5, PI / 2, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    const double l6[3] = {2, 2 + 0.3, 2 - 1.5}, rb6[3] = {0, -0.3, 0};
    check_cable(5, l6, rb6);
}

static void test_ik_zero_length(void **state)
{
    (void)state;
    tpose_t p;
    /* platform origin on base anchor 9 (-2, 2, 0): cable 9 (b = 0) has zero length */
    tpose_make(-2, 2, 0, 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_E_SINGULAR);
    assert_int_equal(data.ik_valid, 0);
    /* and the force distribution refuses to run on it */
    tsc_t f[ENDLESS_MAX_CABLES];
    assert_int_equal(F(fd_icf)(&model, &data, NULL, NULL, f, NULL), ENDLESS_E_ARG);
}

static void test_ik_bad_input(void **state)
{
    (void)state;
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    assert_int_equal(F(ik)(NULL, &p, &data), ENDLESS_E_ARG);
    assert_int_equal(F(ik)(&model, NULL, &data), ENDLESS_E_ARG);
    assert_int_equal(F(ik)(&model, &p, NULL), ENDLESS_E_ARG);
    tdata_t other;
    other.m = 8; /* data prepared for another model */
    assert_int_equal(F(ik)(&model, &p, &other), ENDLESS_E_ARG);
#if !defined(ENDLESS_FMT_Q16)
    p.r[1] = (tsc_t)NAN;
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_E_NONFINITE);
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    p.R[4] = (tsc_t)INFINITY;
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_E_NONFINITE);
#endif
}

#if defined(ENDLESS_FMT_Q16)
static void test_ik_q16_overflow(void **state)
{
    (void)state;
    /* a position far outside the frame: |l|^2 fits Q32.32, but l itself saturates */
    tpose_t p;
    tpose_make(0, 0, 0, 0, 0, 0, &p);
    p.r[0] = ENDLESS_Q16_MIN;
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_E_OVERFLOW);
    assert_int_equal(data.ik_valid, 0);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ik_identity),
        cmocka_unit_test(test_ik_rotated),
        cmocka_unit_test(test_ik_zero_length),
        cmocka_unit_test(test_ik_bad_input),
#if defined(ENDLESS_FMT_Q16)
        cmocka_unit_test(test_ik_q16_overflow),
#endif
    };
    return cmocka_run_group_tests_name("kinematics_" FMT_NAME, tests, setup, NULL);
}
