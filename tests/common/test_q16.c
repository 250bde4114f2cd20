/* Q16.16 primitives (square roots, CORDIC sin/cos/atan2, conversions) against libm. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>

#include <cmocka.h>

#include "endless/scalar.h"
#include "robots.h"

static double q(endless_q16_t v)
{
    return endless_q16_to_f64(v);
}

static void test_conversions(void **state)
{
    (void)state;
    endless_q16_t v;
    assert_int_equal(endless_q16_from_f64(1.5, &v), 0);
    assert_int_equal(v, 98304);
    assert_int_equal(endless_q16_from_f64(-1.5, &v), 0);
    assert_int_equal(v, -98304);
    assert_int_equal(endless_q16_from_f64(NAN, &v), -1);
    assert_int_equal(v, 0);
    assert_int_equal(endless_q16_from_f64(40000.0, &v), -1);
    assert_int_equal(v, ENDLESS_Q16_MAX);
    assert_int_equal(endless_q16_from_f64(-40000.0, &v), -1);
    assert_int_equal(v, ENDLESS_Q16_MIN);
    assert_int_equal(endless_q16_from_int(3), 3 * 65536);
    assert_int_equal(endless_q16_from_int(40000), ENDLESS_Q16_MAX);
    assert_int_equal(endless_q16_from_int(-40000), ENDLESS_Q16_MIN);
}

static void test_sqrt(void **state)
{
    (void)state;
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 3);
    for (int n = 0; n < 200000; n++) {
        /* log-uniform over the whole positive range */
        endless_q16_t x = (endless_q16_t)exp(endless_test_rng_uniform(&rng, 0.0, 21.48));
        uint8_t dom = 0;
        endless_q16_t r = endless_q16_sqrt(x, &dom);
        double want = sqrt(q(x)) * 65536.0;
        assert_int_equal(dom, 0);
        assert_true(fabs((double)r - want) <= 0.5 + 1e-9);
    }
    uint8_t dom = 0;
    assert_int_equal(endless_q16_sqrt(-1, &dom), 0);
    assert_int_equal(dom, 1);
    assert_int_equal(endless_q16_sqrt(0, NULL), 0);
    assert_int_equal(endless_q16_sqrt(ENDLESS_Q16_ONE, NULL), ENDLESS_Q16_ONE);
    /* accumulator: sqrt of a Q32.32 value, with overflow reported */
    uint8_t ovf = 0;
    dom = 0;
    assert_int_equal(endless_q16_sqrt_acc((int64_t)9 << 32, &dom, &ovf), 3 * 65536);
    assert_int_equal(endless_q16_sqrt_acc(INT64_MAX, &dom, &ovf), ENDLESS_Q16_MAX);
    assert_int_equal(ovf, 1);
    assert_int_equal(endless_q16_sqrt_acc(-5, &dom, NULL), 0);
    assert_int_equal(dom, 1);
}

static void test_sincos(void **state)
{
    (void)state;
    double worst = 0.0;
    for (int32_t raw = -200 * 65536; raw <= 200 * 65536; raw += 977) {
        endless_q16_t s, c;
        endless_q16_sincos(raw, &s, &c);
        double a = q(raw);
        double es = fabs(q(s) - sin(a)) * 65536.0;
        double ec = fabs(q(c) - cos(a)) * 65536.0;
        worst = fmax(worst, fmax(es, ec));
    }
    print_message("sincos: worst error %.3f LSB over [-200, 200] rad\n", worst);
    assert_true(worst <= 1.0);
    endless_q16_t s, c;
    endless_q16_sincos(0, &s, &c);
    assert_int_equal(s, 0);
    assert_int_equal(c, ENDLESS_Q16_ONE);
    endless_q16_sincos(ENDLESS_Q16_MAX, NULL, NULL); /* NULL outputs allowed */
    endless_q16_sincos(ENDLESS_Q16_MIN, &s, &c);
    assert_true(fabs(q(s) - sin(q(ENDLESS_Q16_MIN))) < 2e-5);
}

static void test_atan2(void **state)
{
    (void)state;
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 5);
    double worst = 0.0;
    for (int n = 0; n < 200000; n++) {
        double mag = exp(endless_test_rng_uniform(&rng, -9.0, 10.0));
        double ang = endless_test_rng_uniform(&rng, -3.14159, 3.14159);
        endless_q16_t y, x;
        (void)endless_q16_from_f64(mag * sin(ang), &y);
        (void)endless_q16_from_f64(mag * cos(ang), &x);
        if (x == 0 && y == 0) {
            continue;
        }
        double want = atan2(q(y), q(x));
        double e = fabs(q(endless_q16_atan2(y, x)) - want) * 65536.0;
        worst = fmax(worst, e);
    }
    print_message("atan2: worst error %.3f LSB\n", worst);
    assert_true(worst <= 2.0);
    assert_int_equal(endless_q16_atan2(0, 0), 0);
    assert_true(fabs(q(endless_q16_atan2(0, -ENDLESS_Q16_ONE)) - 3.14159265) < 2e-5);
    assert_true(fabs(q(endless_q16_atan2(-ENDLESS_Q16_ONE, 0)) + 1.57079633) < 2e-5);
    assert_true(fabs(q(endless_q16_atan2(ENDLESS_Q16_MAX, ENDLESS_Q16_MIN)) - 2.35619449) < 2e-5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_conversions),
        cmocka_unit_test(test_sqrt),
        cmocka_unit_test(test_sincos),
        cmocka_unit_test(test_atan2),
    };
    return cmocka_run_group_tests_name("q16", tests, NULL, NULL);
}
