/* fk.h: forward kinematics converges on Z12 poses, warm-started and from the frame centre. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>

#include <cmocka.h>

#include "endless/fw/fk.h"
#include "robots.h"

#define PI 3.14159265358979323846

static void lengths_at(const endless_model_f64_t *m, endless_data_f64_t *d, const double p[6],
                       double len[])
{
    endless_pose_f64_t pose;
    endless_test_pose_f64(p[0], p[1], p[2], p[3], p[4], p[5], &pose);
    assert_int_equal(endless_ik_f64(m, &pose, d), ENDLESS_OK);
    for (int i = 0; i < m->m; i++) {
        len[i] = d->length[i];
    }
}

static double pos_err(const double a[6], const double b[6])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* a trajectory of a full yaw turn plus a drift: each estimate warm-starts the next, as in the loop
 */
static void test_warm_start_along_turn(void **state)
{
    (void)state;
    endless_model_f64_t m;
    endless_test_z12_paper(&m, 100.0);
    endless_data_f64_t d;
    assert_int_equal(endless_data_init_f64(&m, &d, NULL), ENDLESS_OK);
    double est[6] = {0.0, 0.0, 1.2, 0.0, 0.0, 0.0};
    int max_iter = 0;
    for (int k = 0; k <= 720; k++) {
        const double s = (double)k / 720.0;
        const double truth[6] = {0.2 * sin(2 * PI * s),  0.1 * s,   1.2 + 0.1 * s,
                                 0.02 * sin(4 * PI * s), -0.02 * s, 2.0 * PI * 1.5 * s};
        double len[ENDLESS_MAX_CABLES];
        lengths_at(&m, &d, truth, len);
        endless_fw_fk_info_t info;
        assert_int_equal(endless_fw_fk(&m, &d, len, est, NULL, &info), ENDLESS_OK);
        assert_true(info.residual_m <= 1e-7);
        assert_true(pos_err(est, truth) < 1e-6);
        /* yaw unwrapped: the estimate follows 1.5 turns without jumping by 2 pi */
        assert_true(fabs(est[5] - truth[5]) < 1e-6);
        assert_true(fabs(est[3] - truth[3]) < 1e-6 && fabs(est[4] - truth[4]) < 1e-6);
        if (info.iterations > max_iter) {
            max_iter = info.iterations;
        }
    }
    /* warm-started steps of 0.75 deg need only a few iterations */
    assert_true(max_iter <= 4);
}

static void test_cold_start(void **state)
{
    (void)state;
    endless_model_f64_t m;
    endless_test_z12_paper(&m, 100.0);
    endless_data_f64_t d;
    endless_data_init_f64(&m, &d, NULL);
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 42);
    endless_fw_fk_opts_t o;
    endless_fw_fk_opts_default(&o);
    o.max_iter = 100;
    for (int k = 0; k < 50; k++) {
        const double truth[6] = {
            endless_test_rng_uniform(&rng, -0.5, 0.5), endless_test_rng_uniform(&rng, -0.5, 0.5),
            endless_test_rng_uniform(&rng, 0.8, 1.6),  endless_test_rng_uniform(&rng, -0.1, 0.1),
            endless_test_rng_uniform(&rng, -0.1, 0.1), endless_test_rng_uniform(&rng, -1.0, 1.0)};
        double len[ENDLESS_MAX_CABLES];
        lengths_at(&m, &d, truth, len);
        double est[6] = {0.0, 0.0, 1.2, 0.0, 0.0, 0.0};
        endless_fw_fk_info_t info;
        assert_int_equal(endless_fw_fk(&m, &d, len, est, &o, &info), ENDLESS_OK);
        assert_true(pos_err(est, truth) < 1e-6);
        assert_true(fabs(est[5] - truth[5]) < 1e-6);
    }
}

static void test_refusals(void **state)
{
    (void)state;
    endless_model_f64_t m;
    endless_test_z12_paper(&m, 100.0);
    endless_data_f64_t d;
    endless_data_init_f64(&m, &d, NULL);
    double len[ENDLESS_MAX_CABLES];
    const double p[6] = {0, 0, 1.2, 0, 0, 0};
    lengths_at(&m, &d, p, len);
    double est[6] = {0, 0, 1.0, 0, 0, 0};
    len[3] = NAN;
    assert_int_equal(endless_fw_fk(&m, &d, len, est, NULL, NULL), ENDLESS_E_NONFINITE);
    assert_true(est[2] == 1.0); /* untouched */
    lengths_at(&m, &d, p, len);
    /* inconsistent lengths: no pose has them, the best iterate is returned with its residual */
    len[0] += 0.3;
    endless_fw_fk_info_t info;
    assert_int_equal(endless_fw_fk(&m, &d, len, est, NULL, &info), ENDLESS_E_TIMEOUT);
    assert_true(info.residual_m > 1e-3);
    assert_true(isfinite(est[0]) && isfinite(est[5]));
    endless_fw_fk_opts_t o;
    endless_fw_fk_opts_default(&o);
    o.max_iter = 0;
    assert_int_equal(endless_fw_fk(&m, &d, len, est, &o, NULL), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_warm_start_along_turn),
        cmocka_unit_test(test_cold_start),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
