/* winch.h: the counts and torque convention and the RPDO gate. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>

#include <cmocka.h>

#include "endless/fw/winch.h"

static endless_image_winch_t winch(void)
{
    endless_image_winch_t w;
    memset(&w, 0, sizeof w);
    w.bus = 0;
    w.node = 1;
    w.drum_radius_m = 0.05;
    w.gear_ratio = 10.0;
    w.encoder_counts_per_rev = 4096;
    w.rated_torque_nm = 0.5;
    w.max_speed_mps = 1.0;
    w.max_accel_mps2 = 5.0;
    return w;
}

static void test_convention(void **state)
{
    (void)state;
    const endless_image_winch_t w = winch();
    endless_fw_winch_t c;
    assert_int_equal(endless_fw_winch_init(&w, 10.0, 100.0, &c), ENDLESS_OK);
    /* counts_per_m = 4096 * 10 / (2 pi 0.05) = 130379.7... */
    assert_true(fabs(c.counts_per_m - 40960.0 / (0.1 * 3.14159265358979323846)) < 1e-6);
    int32_t cnt = 0;
    assert_int_equal(endless_fw_winch_counts(&c, 1.0, &cnt), ENDLESS_OK);
    assert_int_equal(cnt, 130380);
    assert_int_equal(endless_fw_winch_counts(&c, 2.5, &cnt), ENDLESS_OK);
    assert_int_equal(cnt, 325949); /* round(325949.25) */
    double l = 0.0;
    assert_int_equal(endless_fw_winch_length(&c, 130380, &l), ENDLESS_OK);
    assert_true(fabs(l - 1.0) < 1.0 / c.counts_per_m);
    /* torque: -f * r / gear / rated * 1000 = -10 per mille per N (CiA 402: positive counts are
     * a longer cable, the holding torque of a pulling cable reels in) */
    int16_t p = 0;
    uint8_t sat = 9;
    assert_int_equal(endless_fw_winch_torque(&c, 12.34, &p, &sat), ENDLESS_OK);
    assert_int_equal(p, -123);
    assert_int_equal(sat, 0);
    assert_int_equal(endless_fw_winch_torque(&c, 150.0, &p, &sat), ENDLESS_OK);
    assert_int_equal(p, -1000);
    assert_int_equal(sat, 1);
    assert_int_equal(endless_fw_winch_torque(&c, -150.0, &p, &sat), ENDLESS_OK);
    assert_int_equal(p, 1000);
    assert_int_equal(sat, 1);
    p = 7;
    assert_int_equal(endless_fw_winch_torque(&c, NAN, &p, &sat), ENDLESS_E_NONFINITE);
    assert_int_equal(p, 7);
}

static void test_init_refusals(void **state)
{
    (void)state;
    endless_image_winch_t w = winch();
    endless_fw_winch_t c;
    w.drum_radius_m = 0.0;
    assert_int_equal(endless_fw_winch_init(&w, 10.0, 100.0, &c), ENDLESS_E_RANGE);
    w = winch();
    w.gear_ratio = NAN;
    assert_int_equal(endless_fw_winch_init(&w, 10.0, 100.0, &c), ENDLESS_E_NONFINITE);
    w = winch();
    w.encoder_counts_per_rev = 0;
    assert_int_equal(endless_fw_winch_init(&w, 10.0, 100.0, &c), ENDLESS_E_RANGE);
    w = winch();
    /* 1e5 m of cable does not fit int32 counts */
    assert_int_equal(endless_fw_winch_init(&w, 1e5, 100.0, &c), ENDLESS_E_RANGE);
    assert_int_equal(endless_fw_winch_init(NULL, 1.0, 1.0, &c), ENDLESS_E_ARG);
}

static void test_gate(void **state)
{
    (void)state;
    const endless_image_winch_t w = winch();
    endless_fw_winch_t c;
    assert_int_equal(endless_fw_winch_init(&w, 5.0, 100.0, &c), ENDLESS_OK);
    endless_can_frame_t f;
    uint8_t sat = 0;
    assert_int_equal(
        endless_fw_winch_rpdo(&c, 3, 0, ENDLESS_CIA402_CW_ENABLE_OPERATION, 1.0, 12.34, &f, &sat),
        ENDLESS_OK);
    /* 130380 = 0x0001FD4C, -123 = 0xFF85 */
    const uint8_t want[8] = {0x0F, 0x00, 0x4C, 0xFD, 0x01, 0x00, 0x85, 0xFF};
    assert_int_equal(f.id, 0x203);
    assert_int_equal(f.len, 8);
    assert_memory_equal(f.data, want, 8);
    /* refusals leave the frame untouched */
    const double bad_len[] = {NAN, INFINITY, -INFINITY, -0.001, 5.001};
    for (size_t k = 0; k < sizeof bad_len / sizeof bad_len[0]; k++) {
        memset(&f, 0x5A, sizeof f);
        const endless_status_t st = endless_fw_winch_rpdo(
            &c, 3, 0, ENDLESS_CIA402_CW_ENABLE_OPERATION, bad_len[k], 10.0, &f, &sat);
        assert_true(st == ENDLESS_E_NONFINITE || st == ENDLESS_E_RANGE);
        assert_int_equal(f.id, 0x5A5A5A5Au);
    }
    const double bad_f[] = {NAN, INFINITY, -1.0, 100.5};
    for (size_t k = 0; k < sizeof bad_f / sizeof bad_f[0]; k++) {
        memset(&f, 0x5A, sizeof f);
        const endless_status_t st = endless_fw_winch_rpdo(
            &c, 3, 0, ENDLESS_CIA402_CW_ENABLE_OPERATION, 1.0, bad_f[k], &f, &sat);
        assert_true(st == ENDLESS_E_NONFINITE || st == ENDLESS_E_RANGE);
        assert_int_equal(f.id, 0x5A5A5A5Au);
    }
    assert_int_equal(endless_fw_winch_rpdo(&c, 3, 0, 0x001F, 1.0, 1.0, &f, &sat), ENDLESS_E_ARG);
    assert_int_equal(
        endless_fw_winch_rpdo(&c, 0, 0, ENDLESS_CIA402_CW_QUICK_STOP, 1.0, 1.0, &f, &sat),
        ENDLESS_E_ARG);
    /* the largest force the gate lets through saturates at -1000 per mille */
    assert_int_equal(
        endless_fw_winch_rpdo(&c, 3, 1, ENDLESS_CIA402_CW_QUICK_STOP, 0.0, 100.0, &f, &sat),
        ENDLESS_OK);
    assert_int_equal(f.flags, ENDLESS_CAN_FLAG_FD);
    assert_int_equal((int16_t)(uint16_t)(f.data[6] | (f.data[7] << 8)), -1000);
}

/* 0x605A and 0x6085 for the start-up: option 6, the winch's acceleration in counts/s^2 */
static void test_quick_stop_objects(void **state)
{
    (void)state;
    endless_image_winch_t w;
    memset(&w, 0, sizeof w);
    w.drum_radius_m = 0.05;
    w.gear_ratio = 10.0;
    w.encoder_counts_per_rev = 4096;
    w.rated_torque_nm = 0.5;
    endless_fw_winch_t c;
    assert_int_equal(endless_fw_winch_init(&w, 5.0, 100.0, &c), ENDLESS_OK);
    uint16_t opt = 0;
    uint32_t dec = 0;
    assert_int_equal(endless_fw_winch_quick_stop(&c, 5.0, &opt, &dec), ENDLESS_OK);
    assert_int_equal(opt, 6);
    assert_int_equal(dec, (uint32_t)round(5.0 * c.counts_per_m));
    assert_int_equal(endless_fw_winch_quick_stop(&c, 0.0, &opt, &dec), ENDLESS_E_RANGE);
    assert_int_equal(endless_fw_winch_quick_stop(&c, NAN, &opt, &dec), ENDLESS_E_NONFINITE);
    assert_int_equal(endless_fw_winch_quick_stop(&c, 5.0, NULL, &dec), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_quick_stop_objects),
        cmocka_unit_test(test_convention),
        cmocka_unit_test(test_init_refusals),
        cmocka_unit_test(test_gate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
