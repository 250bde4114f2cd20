/* Core snapshot + port figures -> LCM messages (firmware/port/linux/telemetry.h): every field
 * of endless_telemetry_t and endless_event_t, each from a distinct value. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "telemetry.h"

static void fill_core(endless_fw_telemetry_t *c, int m)
{
    memset(c, 0, sizeof *c);
    c->cycle = 123456789012LL;
    c->state = ENDLESS_FW_STATE_RUNNING;
    c->n_cables = (int8_t)m;
    c->n_buses = 3;
    c->t_traj_s = 4.25;
    for (int k = 0; k < 3; ++k) {
        c->position_cmd_m[k] = 0.1 * (k + 1);
        c->rpy_cmd_rad[k] = 0.01 * (k + 1);
        c->position_est_m[k] = 0.2 * (k + 1);
        c->rpy_est_rad[k] = 0.02 * (k + 1);
    }
    c->tracking_error_m = 0.00125;
    for (int i = 0; i < ENDLESS_MAX_CABLES; ++i) {
        /* beyond n_cables the core leaves zeros; put garbage there to see it is not copied */
        const int live = i < m;
        c->length_cmd_m[i] = live ? 1.0f + (float)i : 99.0f;
        c->length_meas_m[i] = live ? 1.5f + (float)i : 99.0f;
        c->cable_speed_mps[i] = live ? 0.01f * (float)(i + 1) : 99.0f;
        c->force_n[i] = live ? 10.0f + (float)i : 99.0f;
        c->target_pos_cnt[i] = live ? 100000 + i : 99;
        c->actual_pos_cnt[i] = live ? -200000 - i : 99;
        c->torque_offset_permille[i] = (int16_t)(live ? 300 + i : 99);
        c->torque_actual_permille[i] = (int16_t)(live ? -400 - i : 99);
        c->statusword[i] =
            (uint16_t)(live ? 0x8627u + (unsigned)i : 99u); /* bit 15 set: sign in int16 */
        c->drive_state[i] = (int8_t)(live ? ENDLESS_CIA402_OPERATION_ENABLED : 99);
    }
    c->f_min_n = 1.0f;
    c->f_max_n = 100.0f;
    c->fd_iterations = 3;
    c->period_us = 1000;
    c->overruns = 777; /* the port's figures replace these */
    c->can_tx_frames = 888;
    c->can_rx_frames = 999;
    c->can_error_frames = 111;
}

static endless_port_timing_t timing(void)
{
    endless_port_timing_t t = {
        .utime_us = 1765000000123456LL,
        .decimation = 10,
        .wake_latency_us = 42,
        .wake_latency_max_us = 420,
        .compute_us = 17,
        .compute_max_us = 170,
        .overruns = 3,
        .can_tx_frames = 5000000001LL,
        .can_rx_frames = 4000000002LL,
        .can_error_frames = 12,
        .can_tx_enobufs = 7,
    };
    return t;
}

static void test_every_telemetry_field(void **state)
{
    (void)state;
    const int m = 12;
    endless_fw_telemetry_t c;
    fill_core(&c, m);
    const endless_port_timing_t t = timing();
    endless_telemetry_t o;
    memset(&o, 0x5A, sizeof o);
    assert_int_equal(endless_port_telemetry_copy(&c, &t, &o), ENDLESS_OK);

    assert_true(o.utime == t.utime_us);
    assert_true(o.cycle == c.cycle);
    assert_int_equal(o.decimation, 10);
    assert_int_equal(o.state, ENDLESS_FW_STATE_RUNNING);
    assert_int_equal(o.n_cables, m);
    assert_int_equal(o.n_buses, 3);
    assert_true(o.t_traj_s == 4.25);
    for (int k = 0; k < 3; ++k) {
        assert_true(o.position_cmd_m[k] == c.position_cmd_m[k]);
        assert_true(o.rpy_cmd_rad[k] == c.rpy_cmd_rad[k]);
        assert_true(o.position_est_m[k] == c.position_est_m[k]);
        assert_true(o.rpy_est_rad[k] == c.rpy_est_rad[k]);
    }
    assert_true(o.tracking_error_m == 0.00125);
    for (int i = 0; i < 16; ++i) {
        const int live = i < m;
        assert_true(o.length_cmd_m[i] == (live ? c.length_cmd_m[i] : 0.0f));
        assert_true(o.length_meas_m[i] == (live ? c.length_meas_m[i] : 0.0f));
        assert_true(o.cable_speed_mps[i] == (live ? c.cable_speed_mps[i] : 0.0f));
        assert_true(o.force_n[i] == (live ? c.force_n[i] : 0.0f));
        assert_int_equal(o.target_pos_cnt[i], live ? c.target_pos_cnt[i] : 0);
        assert_int_equal(o.actual_pos_cnt[i], live ? c.actual_pos_cnt[i] : 0);
        assert_int_equal(o.torque_offset_permille[i], live ? c.torque_offset_permille[i] : 0);
        assert_int_equal(o.torque_actual_permille[i], live ? c.torque_actual_permille[i] : 0);
        assert_int_equal((uint16_t)o.statusword[i],
                         live ? c.statusword[i] : 0); /* the bit pattern survives */
        assert_int_equal(o.drive_state[i], live ? c.drive_state[i] : 0);
    }
    assert_true(o.f_min_n == 1.0f);
    assert_true(o.f_max_n == 100.0f);
    assert_int_equal(o.fd_iterations, 3);
    assert_int_equal(o.period_us, 1000);
    assert_int_equal(o.wake_latency_us, 42);
    assert_int_equal(o.wake_latency_max_us, 420);
    assert_int_equal(o.compute_us, 17);
    assert_int_equal(o.compute_max_us, 170);
    assert_true(o.overruns == 3);
    assert_true(o.can_tx_frames == 5000000001LL);
    assert_true(o.can_rx_frames == 4000000002LL);
    assert_true(o.can_error_frames == 12);
    assert_true(o.can_tx_enobufs == 7);

    /* the message encodes (no field left with garbage that LCM would refuse) and decodes back */
    uint8_t buf[4096];
    int n = endless_telemetry_t_encode(buf, 0, (int)sizeof buf, &o);
    assert_true(n > 0);
    /* the copy zeroes its output, padding included; decode writes fields only, so d starts
     * zeroed too and the whole-struct comparison sees no stack garbage in the padding */
    endless_telemetry_t d;
    memset(&d, 0, sizeof d);
    assert_int_equal(endless_telemetry_t_decode(buf, 0, n, &d), n);
    assert_memory_equal(&d, &o, sizeof d);
    endless_telemetry_t_decode_cleanup(&d);
}

static void test_telemetry_refusals(void **state)
{
    (void)state;
    endless_fw_telemetry_t c;
    fill_core(&c, 4);
    const endless_port_timing_t t = timing();
    endless_telemetry_t o;
    assert_int_equal(endless_port_telemetry_copy(NULL, &t, &o), ENDLESS_E_ARG);
    assert_int_equal(endless_port_telemetry_copy(&c, NULL, &o), ENDLESS_E_ARG);
    assert_int_equal(endless_port_telemetry_copy(&c, &t, NULL), ENDLESS_E_ARG);
    c.n_cables = 17;
    memset(&o, 0x5A, sizeof o);
    assert_int_equal(endless_port_telemetry_copy(&c, &t, &o), ENDLESS_E_RANGE);
    assert_int_equal(o.n_cables, 0); /* zeroed */
    assert_true(o.force_n[0] == 0.0f);
    c.n_cables = -1;
    assert_int_equal(endless_port_telemetry_copy(&c, &t, &o), ENDLESS_E_RANGE);
}

static void test_every_event_field(void **state)
{
    (void)state;
    endless_fw_event_t e;
    memset(&e, 0, sizeof e);
    e.cycle = 98765;
    e.code = ENDLESS_FW_EV_HEARTBEAT_TIMEOUT;
    e.severity = ENDLESS_FW_SEV_FAULT;
    e.state = ENDLESS_FW_STATE_FAULT;
    e.cable = 7;
    e.bus = 2;
    e.node = 4;
    e.value = 151.5;
    e.limit = 100.0;
    const char *names[3] = {"can0", "can1", "can2"};
    endless_pub_event_t p;
    memset(&p, 0x5A, sizeof p);
    assert_int_equal(endless_port_event_copy(&e, names, 3, 1765000000999999LL, &p), ENDLESS_OK);
    assert_true(p.utime == 1765000000999999LL);
    assert_true(p.cycle == 98765);
    assert_int_equal(p.code, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT);
    assert_int_equal(p.severity, ENDLESS_FW_SEV_FAULT);
    assert_int_equal(p.state, ENDLESS_FW_STATE_FAULT);
    assert_int_equal(p.cable, 7);
    assert_int_equal(p.bus, 2);
    assert_int_equal(p.node, 4);
    assert_true(p.value == 151.5);
    assert_true(p.limit == 100.0);
    assert_string_equal(p.text, "cable 8: no heartbeat from node 4 for 151.5 ms");

    /* the bus name of a bus event; a bus outside the names is "?" */
    e.code = ENDLESS_FW_EV_BUS_OFF;
    assert_int_equal(endless_port_event_copy(&e, names, 3, 0, &p), ENDLESS_OK);
    assert_string_equal(p.text, "bus 2 (can2) is bus-off");
    assert_int_equal(endless_port_event_copy(&e, NULL, 0, 0, &p), ENDLESS_OK);
    assert_string_equal(p.text, "bus 2 (?) is bus-off");
    assert_int_equal(endless_port_event_copy(NULL, names, 3, 0, &p), ENDLESS_E_ARG);
    assert_int_equal(endless_port_event_copy(&e, names, 3, 0, NULL), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_telemetry_field),
        cmocka_unit_test(test_telemetry_refusals),
        cmocka_unit_test(test_every_event_field),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
