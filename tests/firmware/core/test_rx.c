/* Received frames carry the port's receive time (issue 16, finding 9b: heartbeats were
 * time-stamped when the step ran, not when they arrived, so a heartbeat that waited in the
 * socket through a stall of the loop counted as fresh). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fwharness.h"

static fwh_t *ready(void)
{
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    assert_true(fwh_ready(h));
    for (int s = 0; s < 5; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    return h;
}

/* a heartbeat of drive i for the next step, received at rx_us (0: not stamped) */
static void inject_heartbeat(fwh_t *h, int i, uint64_t rx_us)
{
    endless_fw_frame_t *f = &h->inject[h->n_inject++];
    memset(f, 0, sizeof *f);
    f->bus = h->drive[i].bus;
    assert_int_equal(endless_canopen_encode_heartbeat(h->drive[i].node,
                                                      ENDLESS_CANOPEN_HB_OPERATIONAL, &f->frame),
                     ENDLESS_OK);
    f->rx_us = rx_us;
}

/* the heartbeats that every other drive sent during the stall, the last 20 ms before its end */
static void others_alive(fwh_t *h, int dead)
{
    for (int i = 0; i < h->img.model.m; i++) {
        if (i != dead) {
            inject_heartbeat(h, i, h->now_us - 20000u);
        }
    }
}

/* the loop stalls 300 ms; the only heartbeat of drive 11 in that time arrived at its start
 * (the drive died right after) and waited in the socket: the first step after the stall
 * sees it 300 ms old and faults, instead of taking it as fresh and waiting another 100 ms */
static void test_stale_heartbeat_after_stall(void **state)
{
    (void)state;
    fwh_t *h = ready();
    h->drive[11].silent = 1; /* dead from the start of the stall */
    const uint64_t stall_start = h->now_us;
    h->now_us += 300000u;
    others_alive(h, 11);
    inject_heartbeat(h, 11, stall_start + 1000u);
    fwh_step(h, 0);
    const int e = fwh_event(h, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].cable, 11);
    assert_true(h->out.events[e].value >= 299.0); /* ms since it arrived */
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    free(h);
}

/* the same frame without a stamp (0) is taken as received now: no fault in that step */
static void test_unstamped_is_now(void **state)
{
    (void)state;
    fwh_t *h = ready();
    h->drive[11].silent = 1;
    h->now_us += 300000u;
    others_alive(h, 11);
    inject_heartbeat(h, 11, 0);
    fwh_step(h, 0);
    assert_int_equal(fwh_event(h, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT), -1);
    /* a stamp from the future is not believed either: taken as now */
    assert_int_equal(h->fw.drives.drive[11].hb_last_us, h->now_us - h->fw.period_us);
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stale_heartbeat_after_stall),
        cmocka_unit_test(test_unstamped_is_now),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
