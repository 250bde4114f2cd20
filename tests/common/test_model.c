/* Model validation, in the format named by ENDLESS_FMT_*. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "tfmt.h"

static tmodel_t z12(void)
{
    endless_model_f64_t md;
    endless_test_z12_paper(&md, 10.0);
    tmodel_t m;
    tmodel_from(&md, &m);
    return m;
}

static void expect_fault(const tmodel_t *m, endless_status_t st, endless_model_field_t field,
                         int cable, int other)
{
    endless_model_fault_t fault;
    assert_int_equal(F(model_validate)(m, &fault), st);
    assert_int_equal(fault.field, field);
    assert_int_equal(fault.cable, cable);
    assert_int_equal(fault.other, other);
    /* data_init reports the same and leaves data alone */
    tdata_t d;
    d.m = 99;
    assert_int_equal(F(data_init)(m, &d, NULL), st);
    assert_int_equal(d.m, 99);
}

static void test_valid_models(void **state)
{
    (void)state;
    tmodel_t m = z12();
    endless_model_fault_t fault;
    assert_int_equal(F(model_validate)(&m, &fault), ENDLESS_OK);
    assert_int_equal(fault.field, ENDLESS_MODEL_FIELD_NONE);
    assert_int_equal(F(model_validate)(&m, NULL), ENDLESS_OK);
    tdata_t d;
    assert_int_equal(F(data_init)(&m, &d, NULL), ENDLESS_OK);
    assert_int_equal(d.m, 12);
    assert_int_equal(d.f_shift, 4); /* 2^4 = 16 >= 10 N */
    endless_model_f64_t c8;
    endless_test_cube8(&c8, 100.0);
    tmodel_from(&c8, &m);
    assert_int_equal(F(data_init)(&m, &d, NULL), ENDLESS_OK);
    assert_int_equal(d.f_shift, 7); /* 128 >= 100 N */
    /* sharing one anchor is normal (Z12 shares platform anchors) */
    assert_string_equal(endless_model_field_str(ENDLESS_MODEL_FIELD_F_MIN), "f_min");
}

static void test_cable_count(void **state)
{
    (void)state;
    tmodel_t m = z12();
    m.m = 6;
    expect_fault(&m, ENDLESS_E_ARG, ENDLESS_MODEL_FIELD_COUNT, -1, -1);
    m.m = ENDLESS_MAX_CABLES + 1;
    expect_fault(&m, ENDLESS_E_ARG, ENDLESS_MODEL_FIELD_COUNT, -1, -1);
    m.m = 0;
    expect_fault(&m, ENDLESS_E_ARG, ENDLESS_MODEL_FIELD_COUNT, -1, -1);
    assert_int_equal(F(model_validate)(NULL, NULL), ENDLESS_E_ARG);
    m = z12();
    assert_int_equal(F(data_init)(&m, NULL, NULL), ENDLESS_E_ARG);
}

static void test_force_limits(void **state)
{
    (void)state;
    tmodel_t m = z12();
    m.f_min[3] = from_d(11.0); /* f_min > f_max */
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_F_MAX, 3, -1);
    m = z12();
    m.f_min[5] = from_d(-1.0);
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_F_MIN, 5, -1);
    m = z12();
    m.f_max[7] = from_d(40000.0); /* above ENDLESS_MODEL_MAX_FORCE_N (saturates in q16) */
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_F_MAX, 7, -1);
    m = z12();
    m.f_max[0] = m.f_min[0]; /* an empty band */
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_F_MAX, 0, -1);
    /* a 1.2 mN band on a robot whose largest f_max needs s = 15: empty after q16's inward
     * rounding of the scaled bounds (1 LSB = 0.5 N there), refused by q16 only */
    m = z12();
    m.f_max[1] = from_d(20000.0);
    m.f_min[4] = from_d(5.0);
    m.f_max[4] = from_d(5.0012);
#if defined(ENDLESS_FMT_Q16)
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_F_MAX, 4, -1);
    m.f_max[4] = from_d(7.0); /* 4 LSB of 2^-1 N: the smallest band q16 accepts at s = 15 */
    assert_int_equal(F(model_validate)(&m, NULL), ENDLESS_OK);
    tdata_t d;
    assert_int_equal(F(data_init)(&m, &d, NULL), ENDLESS_OK);
    assert_true(d.lo_s[4] < d.hi_s[4]);
#else
    assert_int_equal(F(model_validate)(&m, NULL), ENDLESS_OK);
#endif
}

static void test_anchors(void **state)
{
    (void)state;
    tmodel_t m = z12();
    m.base[2][1] = from_d(2000.0);
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_BASE, 2, -1);
    m = z12();
    m.platform[11][2] = from_d(-1500.0);
    expect_fault(&m, ENDLESS_E_RANGE, ENDLESS_MODEL_FIELD_PLATFORM, 11, -1);
    /* coincident anchors: cable 9 becomes a copy of cable 4 */
    m = z12();
    for (int k = 0; k < 3; k++) {
        m.base[8][k] = m.base[3][k];
        m.platform[8][k] = m.platform[3][k];
    }
    expect_fault(&m, ENDLESS_E_SINGULAR, ENDLESS_MODEL_FIELD_DUPLICATE, 3, 8);
#if !defined(ENDLESS_FMT_Q16)
    m = z12();
    m.base[4][0] = (tsc_t)NAN;
    expect_fault(&m, ENDLESS_E_NONFINITE, ENDLESS_MODEL_FIELD_BASE, 4, -1);
    m = z12();
    m.platform[1][1] = (tsc_t)INFINITY;
    expect_fault(&m, ENDLESS_E_NONFINITE, ENDLESS_MODEL_FIELD_PLATFORM, 1, -1);
    m = z12();
    m.f_min[9] = (tsc_t)NAN;
    expect_fault(&m, ENDLESS_E_NONFINITE, ENDLESS_MODEL_FIELD_F_MIN, 9, -1);
    m = z12();
    m.f_max[10] = (tsc_t)-INFINITY;
    expect_fault(&m, ENDLESS_E_NONFINITE, ENDLESS_MODEL_FIELD_F_MAX, 10, -1);
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_models),
        cmocka_unit_test(test_cable_count),
        cmocka_unit_test(test_force_limits),
        cmocka_unit_test(test_anchors),
    };
    return cmocka_run_group_tests_name("model_" FMT_NAME, tests, NULL, NULL);
}
