/* The CiA 301/402 start-up of drives.c: the probe before any reset (a restart after a crash
 * leaves enabled drives enabled), identity and mapping checks, SDO aborts and timeouts, the
 * master's heartbeat and the drives' reaction to its loss. The drives are the reference
 * drive of the protocol library (fwharness.c). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fwharness.h"

static fwh_t *h_new(void)
{
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    return h;
}

/* frames of this step sent to node (on its bus) with NMT command cmd, or broadcast */
static int nmt_frames(const fwh_t *h, uint8_t cmd)
{
    int n = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        const endless_can_frame_t *f = &h->out.tx[k].frame;
        if (f->id == 0 && f->len == 2 && f->data[0] == cmd) {
            n++;
        }
    }
    return n;
}

/* Finding 12 of issue 16: a restart while the drives are enabled (the previous run crashed)
 * reads each drive's state first and resets nothing: every drive stays enabled all along,
 * and the new run takes them over without moving them. */
static void test_restart_after_crash(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_ready(h));
    int32_t pos[ENDLESS_MAX_CABLES];
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
        pos[i] = h->drive[i].pos_cnt;
    }
    fwh_drives_idle(h, 20000); /* the crash: 20 ms without a master, below its 100 ms */
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    int resets = 0, steps = 0;
    while (h->fw.sup.state != ENDLESS_FW_STATE_READY && steps < 2000) {
        fwh_step(h, 0);
        steps++;
        resets += nmt_frames(h, ENDLESS_CANOPEN_NMT_RESET_COMM) +
                  nmt_frames(h, ENDLESS_CANOPEN_NMT_RESET);
        for (int i = 0; i < 12; i++) {
            assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
        }
        assert_true(h->fw.sup.state != ENDLESS_FW_STATE_FAULT);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(resets, 0);
    for (int i = 0; i < 12; i++) {
        assert_true(abs(h->drive[i].pos_cnt - pos[i]) <= 1);
        assert_int_equal(h->drive[i].drv.stats.target_jumps, 0);
        assert_int_equal(h->fw.drives.drive[i].kept_enabled, 1);
    }
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* a drive that is not powered is reset (its communication only), one node at a time */
static void test_probe_resets_only_disabled(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_ready(h));
    fwh_reboot(h, 3); /* drive 4 power-cycled: switch on disabled; the others enabled */
    fwh_drives_idle(h, 1000);
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    int reset_nodes = 0;
    for (int s = 0; s < 3; s++) {
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            const endless_can_frame_t *f = &h->out.tx[k].frame;
            if (f->id == 0 && f->data[0] == ENDLESS_CANOPEN_NMT_RESET_COMM) {
                assert_int_equal(h->out.tx[k].bus, h->drive[3].bus);
                assert_int_equal(f->data[1], h->drive[3].node);
                reset_nodes++;
            }
        }
    }
    assert_int_equal(reset_nodes, 1);
    assert_true(fwh_ready(h));
    assert_int_equal(h->fw.drives.drive[3].kept_enabled, 0);
    assert_int_equal(h->fw.drives.drive[4].kept_enabled, 1);
    free(h);
}

/* the fault named with bus, node, object, expected and found */
static const endless_fw_event_t *fault_event(fwh_t *h, int code, int max_steps)
{
    const int e = fwh_wait_event(h, code, max_steps);
    assert_true(e >= 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    return &h->out.events[e];
}

static void test_identity_refused(void **state)
{
    (void)state;
    /* without an expected identity, another drive is only reported */
    fwh_t *h = h_new();
    h->drive[5].drv.fault.wrong_identity = 1;
    assert_true(fwh_ready(h));
    assert_int_equal(h->fw.drives.drive[5].identity[3],
                     ENDLESS_DRIVE_SERIAL_BASE + 0x100u + h->drive[5].node);
    free(h);
    /* with one, the swapped drive is refused before anything is configured */
    h = calloc(1, sizeof *h);
    assert_non_null(h);
    fwh_image(h);
    for (int i = 0; i < 12; i++) {
        h->img.drive[i].id_check =
            ENDLESS_IMAGE_ID_VENDOR | ENDLESS_IMAGE_ID_PRODUCT | ENDLESS_IMAGE_ID_SERIAL;
        h->img.drive[i].vendor_id = ENDLESS_DRIVE_VENDOR_ID;
        h->img.drive[i].product_code = ENDLESS_DRIVE_PRODUCT_CODE;
        h->img.drive[i].serial = ENDLESS_DRIVE_SERIAL_BASE + h->img.winch[i].node;
    }
    const endless_image_t img = h->img;
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    h->img = img;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    assert_true(fwh_ready(h)); /* the right drives pass */
    free(h);
    h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    h->img = img;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    h->drive[5].drv.fault.wrong_identity = 1;
    const endless_fw_event_t *e = fault_event(h, ENDLESS_FW_EV_DRIVE_MISMATCH, 400);
    assert_int_equal(e->detail, ENDLESS_FW_DETAIL_MISMATCH_IDENTITY);
    assert_int_equal(e->cable, 5);
    assert_int_equal(e->bus, h->drive[5].bus);
    assert_int_equal(e->node, h->drive[5].node);
    assert_true(e->aux[0] == 0x1018 && e->aux[1] == 2); /* the product code first */
    assert_true(e->limit == ENDLESS_DRIVE_PRODUCT_CODE &&
                e->value == ENDLESS_DRIVE_PRODUCT_CODE + 1);
    assert_non_null(strstr(fwh_text(e), "is another drive"));
    assert_int_equal(h->drive[5].drv.od.rpdo.n, 1); /* nothing configured: factory mapping */
    assert_int_equal(h->drive[5].nmt, ENDLESS_CANOPEN_HB_PREOP);
    free(h);
}

static void test_mapping_readback_refused(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    h->drive[7].drv.fault.bad_readback = 1;
    const endless_fw_event_t *e = fault_event(h, ENDLESS_FW_EV_DRIVE_MISMATCH, 400);
    assert_int_equal(e->detail, ENDLESS_FW_DETAIL_MISMATCH_READBACK);
    assert_int_equal(e->cable, 7);
    assert_true(e->aux[0] == 0x1600 && e->aux[1] == 1);
    assert_true(e->limit == 0x60400010u && e->value == 0x60400110u);
    assert_int_equal(h->drive[7].nmt, ENDLESS_CANOPEN_HB_PREOP); /* never started */
    free(h);
}

static void test_sdo_abort_and_timeout(void **state)
{
    (void)state;
    /* an abort names the object and the drive's code */
    fwh_t *h = h_new();
    h->drive[2].abort_index = 0x1A00;
    const endless_fw_event_t *e = fault_event(h, ENDLESS_FW_EV_SDO, 400);
    assert_int_equal(e->detail, 0);
    assert_int_equal(e->cable, 2);
    assert_true(e->limit == 0x1A00 && e->value == ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE);
    free(h);
    /* a timeout: abort 0x05040000 to the drive before the retry, then the fault */
    h = h_new();
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_PREOP, 50));
    h->drive[9].ignore_sdo = 1;
    int aborts_before_retry = 0, requests = 0, fault = 0;
    for (int s = 0; s < 400 && !fault; s++) {
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            const endless_can_frame_t *f = &h->out.tx[k].frame;
            if (h->out.tx[k].bus != h->drive[9].bus || f->id != 0x600u + h->drive[9].node) {
                continue;
            }
            if (f->data[0] == 0x80) {
                const uint32_t code = (uint32_t)f->data[4] | ((uint32_t)f->data[5] << 8) |
                                      ((uint32_t)f->data[6] << 16) | ((uint32_t)f->data[7] << 24);
                assert_int_equal(code, ENDLESS_CANOPEN_SDO_ABORT_TIMEOUT);
                aborts_before_retry++;
            } else {
                requests++;
                assert_int_equal(aborts_before_retry, requests - 1);
            }
        }
        fault = h->fw.sup.state == ENDLESS_FW_STATE_FAULT;
    }
    assert_true(fault);
    assert_int_equal(requests, 2);
    assert_int_equal(aborts_before_retry, 2);
    const int ev = fwh_event(h, ENDLESS_FW_EV_SDO);
    assert_true(ev >= 0);
    assert_int_equal(h->out.events[ev].detail, ENDLESS_FW_DETAIL_SDO_TIMEOUT);
    free(h);
}

/* the master's heartbeat keeps the drives enabled; when the master dies, every drive's
 * consumer (0x1016) notices and quick-stops (0x6007 = 3), then holds (0x605A = 6) */
static void test_master_heartbeat(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_ready(h));
    int hb = 0;
    for (int s = 0; s < 250; s++) { /* 0.5 s: heartbeats every 50 ms on each of 3 buses */
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            if (h->out.tx[k].frame.id == 0x77F) {
                assert_int_equal(h->out.tx[k].frame.data[0], ENDLESS_CANOPEN_HB_OPERATIONAL);
                hb++;
            }
        }
    }
    assert_true(hb >= 27 && hb <= 33);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    int sent = 0; /* the master dies just after a heartbeat */
    for (int s = 0; s < 50 && !sent; s++) {
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            sent |= h->out.tx[k].frame.id == 0x77F;
        }
    }
    assert_true(sent);
    fwh_step(h, 0);            /* the drives hear it */
    fwh_drives_idle(h, 90000); /* within the consumer time: still enabled */
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    fwh_drives_idle(h, 30000);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_QUICK_STOP_ACTIVE);
        assert_true((h->drive[i].drv.error_register & 0x10u) != 0u);
    }
    free(h);
}

static void test_master_node_refused(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    h->params.master_node = h->img.winch[0].node;
    endless_fw_event_t why;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, &why), ENDLESS_E_RANGE);
    assert_int_equal(why.detail, ENDLESS_FW_DETAIL_INIT_MASTER_NODE);
    assert_non_null(strstr(fwh_text(&why), "is also a drive's node"));
    free(h);
}

/* a heartbeat producer that cannot keep the consumer's timeout on whole cycles is refused:
 * 40 ms at a 2 ms cycle is a gap of up to 42 ms, against a 40 ms timeout */
static void test_heartbeat_timing_refused(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    h->img.control.heartbeat_timeout_ms = 40.0;
    h->params.heartbeat_producer_ms = 40;
    endless_fw_event_t why;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, &why), ENDLESS_E_RANGE);
    assert_int_equal(why.detail, ENDLESS_FW_DETAIL_INIT_HEARTBEAT);
    assert_non_null(strstr(fwh_text(&why), "heartbeat producer 40 ms, sent on 2000 us cycles, "
                                           "does not fit the consumer timeout 40 ms"));
    /* 37 ms: up to 38 + 2 = 40 ms, still not below; 36 ms fits (38 ms) */
    h->params.heartbeat_producer_ms = 37;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, &why), ENDLESS_E_RANGE);
    h->params.heartbeat_producer_ms = 36;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, &why), ENDLESS_OK);
    /* the default, half the timeout (20 ms, a gap of up to 22 ms), fits */
    h->params.heartbeat_producer_ms = 0;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, &why), ENDLESS_OK);
    free(h);
}

/* the drive profile's polarity and home count: the same lengths, other counts on the wire */
static void test_polarity_and_home(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_ready(h));
    const int32_t plain = h->drive[0].pos_cnt;
    free(h);
    h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    h->img.drive[0].polarity = ENDLESS_IMAGE_REVERSE_POSITION;
    h->img.drive[0].home_cnt = 500000;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    /* the drive was homed the other way round */
    h->drive[0].drv.pos_cnt = 500000.0 - (double)plain;
    h->drive[0].drv.target_cnt = 500000 - plain;
    assert_true(fwh_ready(h));
    assert_true(abs(h->drive[0].pos_cnt - (500000 - plain)) <= 1);
    assert_true(fabs(h->out.telemetry.position_est_m[2] - 1.2) < 1e-5);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* Calibration (issue 15 item 4): drives whose counts are offset by arbitrary amounts; the
 * calibrating start-up configures them and enables nothing; the home counts at the known pose
 * are the offsets; a run with them measures the true pose; a drive swapped after the
 * calibration is refused by its serial before anything is enabled. */
static void test_calibration(void **state)
{
    (void)state;
    static const int32_t off[12] = {123457,  -987653, 42,     -5,      2000001, -300000,
                                    7777777, -1,      654321, -424242, 99,      -31415926};
    fwh_t *h = h_new();
    for (int i = 0; i < 12; i++) {
        h->drive[i].drv.pos_cnt += (double)off[i];
        h->drive[i].drv.target_cnt += off[i];
    }
    h->params.calibrating = 1;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    int32_t home[12];
    assert_int_equal(endless_fw_calibrate(&h->fw, fwh_centre, home, NULL), ENDLESS_E_STATE);
    int steps = 0;
    while (!endless_fw_calibration_ready(&h->fw) && steps < 2000) {
        fwh_step(h, 0);
        steps++;
        assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_ENABLE_OPERATION), 0);
    }
    assert_true(endless_fw_calibration_ready(&h->fw));
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_PREOP);
    for (int k = 0; k < 100; k++) { /* it stays there: nothing is enabled */
        fwh_step(h, 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_PREOP);
        for (int i = 0; i < 12; i++) {
            assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
        }
    }
    const double nan_pose[6] = {0, 0, NAN, 0, 0, 0};
    assert_int_equal(endless_fw_calibrate(&h->fw, nan_pose, home, NULL), ENDLESS_E_ARG);
    const double far_pose[6] = {0, 0, 40.0, 0, 0, 0};
    endless_fw_event_t why;
    memset(&why, 0, sizeof why);
    assert_int_equal(endless_fw_calibrate(&h->fw, far_pose, home, &why), ENDLESS_E_RANGE);
    assert_int_equal(why.code, ENDLESS_FW_EV_INIT_REFUSED);
    assert_int_equal(why.detail, ENDLESS_FW_DETAIL_INIT_CALIBRATION);
    assert_non_null(strstr(fwh_text(&why), "calibration refused"));
    assert_int_equal(endless_fw_calibrate(&h->fw, fwh_centre, home, &why), ENDLESS_OK);
    uint32_t serial[12];
    for (int i = 0; i < 12; i++) {
        assert_true(abs(home[i] - off[i]) <= 1);
        serial[i] = h->fw.drives.drive[i].identity[3];
    }
    /* the calibrated run (what the port's endless_calib_apply puts into the profiles) */
    endless_image_t cal = h->img;
    for (int i = 0; i < 12; i++) {
        cal.drive[i].home_cnt = home[i];
        cal.drive[i].id_check = ENDLESS_IMAGE_ID_VENDOR | ENDLESS_IMAGE_ID_PRODUCT |
                                ENDLESS_IMAGE_ID_REVISION | ENDLESS_IMAGE_ID_SERIAL;
        cal.drive[i].vendor_id = h->fw.drives.drive[i].identity[0];
        cal.drive[i].product_code = h->fw.drives.drive[i].identity[1];
        cal.drive[i].revision = h->fw.drives.drive[i].identity[2];
        cal.drive[i].serial = serial[i];
    }
    h->params.calibrating = 0;
    h->img = cal;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    assert_true(fwh_ready(h));
    for (int k = 0; k < 3; k++) {
        assert_true(fabs(h->out.telemetry.position_est_m[k] - fwh_centre[k]) < 1e-5);
    }
    assert_int_equal(h->bad_frames, 0);
    free(h);
    const endless_fw_event_t *e = NULL;
    /* a drive that sends no TPDO1: the calibration does not wait for ever */
    h = h_new();
    h->params.calibrating = 1;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    h->drive[7].late_tpdo_us = 60000000u;
    e = fault_event(h, ENDLESS_FW_EV_ENABLE_TIMEOUT, 4000);
    assert_int_equal(e->detail, ENDLESS_FW_DETAIL_ENABLE_NO_TPDO);
    assert_int_equal(e->cable, 7);
    assert_true(e->limit == h->params.boot_timeout_ms);
    assert_false(endless_fw_calibration_ready(&h->fw));
    free(h);
    /* the same drives with cables 1 and 2 swapped (each other's serial): refused */
    h = h_new();
    for (int i = 0; i < 12; i++) {
        h->drive[i].drv.pos_cnt += (double)off[i];
        h->drive[i].drv.target_cnt += off[i];
    }
    cal.drive[0].serial = serial[1];
    cal.drive[1].serial = serial[0];
    h->img = cal;
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    e = fault_event(h, ENDLESS_FW_EV_DRIVE_MISMATCH, 400);
    assert_int_equal(e->detail, ENDLESS_FW_DETAIL_MISMATCH_IDENTITY);
    assert_int_equal(e->cable, 0);
    assert_true(e->aux[0] == 0x1018 && e->aux[1] == 4);
    assert_true(e->value == serial[0] && e->limit == serial[1]);
    for (int i = 0; i < 12; i++) {
        assert_true(h->drive[i].cia != ENDLESS_CIA402_OPERATION_ENABLED);
    }
    free(h);
}

/* CAN FD: the bit-rate switch on the FD frames of a bus with a data bit rate (image section 8) */
static void test_fd_brs(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    h->img.buses[0].fd = 1;
    h->img.buses[0].fd_data_bitrate = 5000000;
    h->img.buses[1].fd = 1; /* FD without a data rate: no switch */
    assert_int_equal(fwh_restart(h), ENDLESS_OK);
    assert_int_equal(endless_fw_data_bitrate(&h->img.buses[0], 2000000), 5000000u);
    assert_int_equal(endless_fw_data_bitrate(&h->img.buses[1], 2000000), 2000000u);
    assert_int_equal(endless_fw_data_bitrate(&h->img.buses[1], 0), 1000000u);
    assert_int_equal(endless_fw_data_bitrate(&h->img.buses[2], 2000000), 1000000u);
    assert_true(fwh_ready(h));
    fwh_step(h, 0);
    int seen[3] = {0, 0, 0};
    for (uint32_t k = 0; k < h->n_frames; k++) {
        const endless_can_frame_t *f = &h->frames[k].frame;
        const uint8_t b = h->frames[k].bus;
        if ((f->id & 0x780u) != 0x200u && f->id != 0x080u) {
            continue;
        }
        seen[b]++;
        const uint8_t want = b == 0   ? (ENDLESS_CAN_FLAG_FD | ENDLESS_CAN_FLAG_BRS)
                             : b == 1 ? ENDLESS_CAN_FLAG_FD
                                      : 0u;
        assert_int_equal(f->flags, want);
    }
    assert_true(seen[0] == 5 && seen[1] == 5 && seen[2] == 5);
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_restart_after_crash),
        cmocka_unit_test(test_probe_resets_only_disabled),
        cmocka_unit_test(test_identity_refused),
        cmocka_unit_test(test_mapping_readback_refused),
        cmocka_unit_test(test_sdo_abort_and_timeout),
        cmocka_unit_test(test_master_heartbeat),
        cmocka_unit_test(test_master_node_refused),
        cmocka_unit_test(test_heartbeat_timing_refused),
        cmocka_unit_test(test_polarity_and_home),
        cmocka_unit_test(test_fd_brs),
        cmocka_unit_test(test_calibration),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
