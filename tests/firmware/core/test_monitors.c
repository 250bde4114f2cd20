/* The monitors (monitors.h): pure verdicts from facts, no state change outside their own
 * windows. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "endless/fw/monitors.h"

static endless_fw_drives_t drives(void)
{
    endless_fw_drives_t d;
    memset(&d, 0, sizeof d);
    d.m = 3;
    for (uint8_t i = 0; i < 3; i++) {
        d.drive[i].bus = 1;
        d.drive[i].node = (uint8_t)(i + 5);
        d.drive[i].cia = ENDLESS_CIA402_OPERATION_ENABLED;
    }
    return d;
}

static void test_error_frames(void **state)
{
    (void)state;
    endless_fw_monitors_t m;
    memset(&m, 0, sizeof m);
    endless_fw_event_t v;
    /* bus-off: at once */
    assert_int_equal(endless_fw_mon_error_frame(&m, 2, ENDLESS_CAN_ERR_BUSOFF, 0, 10, 1000, &v), 1);
    assert_int_equal(v.code, ENDLESS_FW_EV_BUS_OFF);
    assert_int_equal(v.bus, 2);
    /* a storm: more than 3 within 1000 ms */
    for (int k = 0; k < 3; k++) {
        assert_int_equal(endless_fw_mon_error_frame(&m, 0, ENDLESS_CAN_ERR_PROT,
                                                    100000u * (uint64_t)k, 3, 1000, &v),
                         0);
    }
    assert_int_equal(endless_fw_mon_error_frame(&m, 0, ENDLESS_CAN_ERR_PROT, 400000u, 3, 1000, &v),
                     1);
    assert_int_equal(v.code, ENDLESS_FW_EV_ERROR_FRAMES);
    assert_true(v.value == 4.0 && v.limit == 3.0 && v.aux[0] == 1000.0);
    /* spread out: the window starts again */
    memset(&m, 0, sizeof m);
    for (int k = 0; k < 20; k++) {
        assert_int_equal(endless_fw_mon_error_frame(&m, 0, ENDLESS_CAN_ERR_PROT,
                                                    600000u * (uint64_t)k, 3, 1000, &v),
                         0);
    }
    /* other buses do not count, a bus out of range is ignored */
    assert_int_equal(endless_fw_mon_error_frame(&m, ENDLESS_IMAGE_MAX_BUSES, ENDLESS_CAN_ERR_BUSOFF,
                                                0, 3, 1000, &v),
                     0);
}

static void test_emcy(void **state)
{
    (void)state;
    const endless_fw_drives_t d = drives();
    endless_fw_event_t v;
    assert_int_equal(endless_fw_mon_emcy(&d, 1, 0x0000, 0, &v), 0);
    assert_int_equal(v.code, ENDLESS_FW_EV_EMCY_CLEARED);
    assert_int_equal(endless_fw_mon_emcy(&d, 1, 0x2310, 0x03, &v), 1);
    assert_int_equal(v.code, ENDLESS_FW_EV_EMCY);
    assert_int_equal(v.cable, 1);
    assert_int_equal(v.bus, 1);
    assert_int_equal(v.node, 6);
    assert_true(v.value == (double)0x2310 && v.limit == 3.0);
    assert_int_equal(v.severity, ENDLESS_FW_SEV_FAULT);
}

static void test_heartbeats(void **state)
{
    (void)state;
    endless_fw_drives_t d = drives();
    endless_fw_event_t v;
    d.drive[2].hb_last_us = 1000;
    /* not armed: never a verdict */
    assert_int_equal(endless_fw_mon_heartbeats(&d, 10000000u, 100.0, &v), 0);
    d.drive[2].hb_monitored = 1;
    assert_int_equal(endless_fw_mon_heartbeats(&d, 101000u, 100.0, &v), 0);
    assert_int_equal(endless_fw_mon_heartbeats(&d, 101001u, 100.0, &v), 1);
    assert_int_equal(v.code, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT);
    assert_int_equal(v.cable, 2);
    assert_true(v.value > 100.0 && v.value < 100.01 && v.limit == 100.0);
}

static void test_overruns(void **state)
{
    (void)state;
    endless_fw_monitors_t m;
    memset(&m, 0, sizeof m);
    endless_fw_event_t v;
    /* the first call only records the count */
    assert_int_equal(endless_fw_mon_overruns(&m, 1, 7, 5, 500, &v), 0);
    /* one new overrun every 200 cycles: never 5 within 500 */
    uint64_t n = 7;
    for (int64_t c = 200; c < 5000; c += 200) {
        assert_int_equal(endless_fw_mon_overruns(&m, c, ++n, 5, 500, &v), 0);
    }
    /* then 5 in 5 cycles */
    int got = 0;
    for (int64_t c = 5001; c < 5006 && !got; c++) {
        got = endless_fw_mon_overruns(&m, c, ++n, 5, 500, &v);
    }
    assert_int_equal(got, 1);
    assert_int_equal(v.code, ENDLESS_FW_EV_OVERRUNS);
    assert_true(v.value == 5.0 && v.aux[1] == 500.0);
    assert_true(m.overruns == n);
    endless_fw_mon_reset(&m);
    assert_int_equal(m.overrun_count, 0);
}

static void test_drives_enabled(void **state)
{
    (void)state;
    endless_fw_drives_t d = drives();
    endless_fw_event_t v;
    assert_int_equal(endless_fw_mon_drives_enabled(&d, &v), 0);
    d.drive[1].cia = ENDLESS_CIA402_QUICK_STOP_ACTIVE;
    assert_int_equal(endless_fw_mon_drives_enabled(&d, &v), 1);
    assert_int_equal(v.code, ENDLESS_FW_EV_DRIVE_STATE);
    assert_int_equal(v.arg, ENDLESS_CIA402_QUICK_STOP_ACTIVE);
    d.drive[0].cia = ENDLESS_CIA402_FAULT;
    d.drive[0].statusword = 0x0008;
    assert_int_equal(endless_fw_mon_drives_enabled(&d, &v), 1);
    assert_int_equal(v.code, ENDLESS_FW_EV_DRIVE_FAULT);
    assert_int_equal(v.cable, 0);
    assert_true(v.value == 8.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_error_frames),   cmocka_unit_test(test_emcy),
        cmocka_unit_test(test_heartbeats),     cmocka_unit_test(test_overruns),
        cmocka_unit_test(test_drives_enabled),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
