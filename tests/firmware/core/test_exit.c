/* The last frames before the port exits without another step (issue 16, finding 13: a step
 * error or a clock failure exited without any stop frame): endless_fw_final_stop. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fwharness.h"

static void test_final_stop_while_running(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 20000));
    for (int k = 0; k < 200; k++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_RUNNING);
    int32_t last[ENDLESS_MAX_CABLES];
    for (uint8_t i = 0; i < h->fw.m; i++) {
        last[i] = h->fw.drives.drive[i].target_pos_cnt;
    }
    const endless_fw_state_t before = h->fw.sup.state;
    const uint64_t cycle = h->fw.cycle;

    assert_int_equal(endless_fw_final_stop(&h->fw, &h->out), ENDLESS_OK);
    /* one RPDO per drive: quick stop, the last target, no feed-forward; then SYNC per bus */
    assert_int_equal(h->out.n_tx, h->fw.m + h->img.n_buses);
    assert_int_equal(h->out.n_events, 0);
    int rpdos = 0, syncs[8] = {0};
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        const endless_can_frame_t *f = &h->out.tx[k].frame;
        endless_canopen_rpdo1_t v;
        uint8_t node = 0;
        if (endless_canopen_decode_rpdo1(f, &node, &v) == ENDLESS_OK) {
            const int i = endless_fw_drives_find(&h->fw.drives, h->out.tx[k].bus, node);
            assert_true(i >= 0);
            assert_int_equal(v.controlword, ENDLESS_CIA402_CW_QUICK_STOP);
            assert_int_equal(v.target_pos_cnt, last[i]);
            assert_int_equal(v.torque_offset_permille, 0);
            assert_int_equal(syncs[h->out.tx[k].bus], 0); /* RPDOs before their bus's SYNC */
            rpdos++;
        } else {
            assert_int_equal(f->id, 0x080);
            syncs[h->out.tx[k].bus]++;
        }
    }
    assert_int_equal(rpdos, h->fw.m);
    for (uint8_t b = 0; b < h->img.n_buses; b++) {
        assert_int_equal(syncs[b], 1);
    }
    /* no state changes: the port exits after it */
    assert_int_equal(h->fw.sup.state, before);
    assert_int_equal(h->fw.cycle, cycle);
    assert_int_equal(endless_fw_final_stop(NULL, &h->out), ENDLESS_E_ARG);
    assert_int_equal(endless_fw_final_stop(&h->fw, NULL), ENDLESS_E_ARG);
    free(h);
}

/* before any drive reported or was commanded there is nothing to stop: no frame at all */
static void test_final_stop_before_start(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    assert_int_equal(endless_fw_final_stop(&h->fw, &h->out), ENDLESS_OK);
    assert_int_equal(h->out.n_tx, 0);
    free(h);
}

/* the default end of a fault (QUIT in FAULT: hold, brake, switch off) reaches STOPPED while
 * the fault persists: a drive's lost heartbeat used to take SHUTDOWN back to FAULT every
 * cycle, so the run never ended (endless-fw-framelog heartbeat never finished) */
static void test_fault_end_with_lost_drive(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    assert_true(fwh_ready(h));
    h->drive[5].silent = 1;
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_FAULT, 500));
    assert_true(fwh_wait_event(h, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT, 500) >= 0);
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    int s = 0;
    for (; s < 3000 && !h->out.done; s++) {
        fwh_step(h, 0);
        assert_true(h->fw.sup.state != ENDLESS_FW_STATE_FAULT);
    }
    assert_true(h->out.done);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_STOPPED);
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_final_stop_while_running),
        cmocka_unit_test(test_final_stop_before_start),
        cmocka_unit_test(test_fault_end_with_lost_drive),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
