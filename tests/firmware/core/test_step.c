/* step.h: start-up (NMT, SDO), the CiA 402 enable sequence, trajectories with the pre-check
 * and the approach, stop and quit, fault reset and resume, the bus budget. The drives are
 * simulated (fwharness.c); every output frame of every step is checked for range. */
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
#include "robots.h"

#define PI 3.14159265358979323846

static fwh_t *h_new(void)
{
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    return h;
}

static void test_bus_budget(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    fwh_image(h);
    endless_fw_bus_budget_t b;
    /* 4 drives per bus at 500 Hz: (4 * 2 * 135 + 55) * 500 + (4 + 1) * 65 * 20 (heartbeats of
     * the drives and the master, 50 ms) */
    assert_int_equal(endless_fw_bus_budget(&h->img, 500.0, 50, 0, &b), ENDLESS_OK);
    assert_int_equal(b.n_buses, 3);
    for (int k = 0; k < 3; k++) {
        assert_int_equal(b.drives[k], 4);
        assert_true(fabs(b.bits_per_s[k] - (1135.0 * 500.0 + 5.0 * 65.0 * 20.0)) < 1e-6);
    }
    /* twelve drives on one bus at 1 kHz: 330 %, refused */
    for (int i = 0; i < 12; i++) {
        h->img.winch[i].bus = 0;
    }
    for (int i = 0; i < 12; i++) {
        h->img.winch[i].node = (uint8_t)(1 + i);
    }
    assert_int_equal(endless_fw_bus_budget(&h->img, 1000.0, 50, 0, &b), ENDLESS_E_BUS);
    assert_int_equal(b.worst_bus, 0);
    assert_true(fabs(b.load[0] - (3295.0 * 1000.0 + 13.0 * 65.0 * 20.0) / 1e6) < 1e-9);
    endless_fw_event_t why;
    /* refusals of init, each with its reason */
    h->img.control.rate_hz = 300.0; /* 3333 us: not v * 10^e s with v in 1..255 */
    assert_int_equal(endless_fw_init(&h->fw, &h->img, NULL, &why), ENDLESS_E_RANGE);
    assert_non_null(strstr(fwh_text(&why), "0x60C2"));
    h->img.control.rate_hz = 500.0;
    h->img.interference.bits = NULL;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, NULL, &why), ENDLESS_E_ARG);
    assert_non_null(strstr(fwh_text(&why), "map"));
    h->img.interference.bits = h->if_bits;
    h->img.winch[3].node = h->img.winch[2].node;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, NULL, &why), ENDLESS_E_RANGE);
    assert_non_null(strstr(fwh_text(&why), "share node"));
    h->img.winch[3].node = 4;
    h->img.control.rate_hz = 1000.0;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, NULL, &why), ENDLESS_E_BUS);
    assert_non_null(strstr(fwh_text(&why), "bus 0 (can0)"));
    /* CAN FD at 5 Mbit/s data phase carries it */
    h->img.buses[0].fd = 1;
    assert_int_equal(endless_fw_bus_budget(&h->img, 1000.0, 50, 5000000, &b), ENDLESS_E_BUS);
    assert_true(b.load[0] > 1.0); /* arbitration at 1 Mbit/s still dominates: 12 * 2 * 56.6 us */
    assert_int_equal(endless_fw_bus_budget(&h->img, 250.0, 50, 5000000, &b), ENDLESS_OK);
    /* (24 * 56.6 us + 40.6 us) * 250 + 13 * 65 * 20 bit/s of heartbeats (docs/can-protocol.md) */
    assert_true(fabs(b.load[0] - ((24.0 * 56600e-9 + 40600e-9) * 250.0 + 16900.0 / 1e6)) < 1e-12);
    free(h);
}

/* Issue 16 finding 11: SYNC at the top of the cycle, one-cycle pipeline. Every cycle of a
 * turn: SYNC is the first frame on every bus, taken (endless_fw_sync) before the step gets
 * the cycle's input, and never among the step's frames; the drives (ideal: at each SYNC the
 * position is the target) stand at SYNC k + 1 at the targets of step k's RPDOs, one period
 * after they were computed. The old cycle sent SYNC behind the step's RPDOs, after the
 * computation, and the drives stood at the targets of the same step. */
static void test_sync_top_of_cycle(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    fwh_ideal(h);
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    int32_t sent[12];
    int have = 0, moved = 0;
    for (int s = 0; s < 1000; s++) {
        fwh_step(h, 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_RUNNING);
        assert_int_equal(h->n_sync, 3);
        int first[3] = {-1, -1, -1};
        for (uint32_t k = 0; k < h->n_frames; k++) {
            const uint8_t b = h->frames[k].bus;
            if (first[b] < 0) {
                first[b] = (int)h->frames[k].frame.id;
            }
            if (k >= h->n_sync) {
                assert_int_not_equal(h->frames[k].frame.id, 0x080); /* none after the top */
            }
        }
        assert_true(first[0] == 0x080 && first[1] == 0x080 && first[2] == 0x080);
        int32_t now_sent[12];
        int n = 0;
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            endless_canopen_rpdo1_t v;
            uint8_t node = 0;
            if (endless_canopen_decode_rpdo1(&h->out.tx[k].frame, &node, &v) == ENDLESS_OK) {
                const int i = endless_fw_drives_find(&h->fw.drives, h->out.tx[k].bus, node);
                assert_true(i >= 0);
                now_sent[i] = v.target_pos_cnt;
                n++;
            }
        }
        assert_int_equal(n, 12);
        for (int i = 0; have && i < 12; i++) {
            /* at this cycle's SYNC the drive took the last step's target, not this step's */
            assert_int_equal(h->drive[i].pos_cnt, sent[i]);
            moved += now_sent[i] != sent[i];
        }
        memcpy(sent, now_sent, sizeof sent);
        have = 1;
    }
    assert_true(moved > 1000); /* the turn moves the targets: the test can tell the cycles apart */
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

static void test_startup_sequence(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_INIT);
    fwh_step(h, 0);
    /* nothing is reset before each drive's state is known: the master's heartbeat on every
     * bus, then the statusword of every drive by SDO (upload 0x6041) */
    assert_int_equal(h->out.n_tx, 3 + 12);
    for (uint32_t k = 0; k < 3; k++) {
        assert_int_equal(h->out.tx[k].frame.id, 0x77F);
        assert_int_equal(h->out.tx[k].frame.len, 1);
        assert_int_equal(h->out.tx[k].frame.data[0], ENDLESS_CANOPEN_HB_PREOP);
    }
    for (uint32_t k = 3; k < 15; k++) {
        const uint8_t want[8] = {0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0};
        assert_int_equal(h->out.tx[k].frame.id & 0x780u, 0x600u);
        assert_memory_equal(h->out.tx[k].frame.data, want, 8);
    }
    fwh_step(h, 0); /* switch on disabled: reset communication of that node only */
    int resets = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        const endless_can_frame_t *f = &h->out.tx[k].frame;
        if (f->id == 0) {
            assert_int_equal(f->data[0], 0x82);
            assert_true(f->data[1] != 0); /* one node, never all */
            resets++;
        }
    }
    assert_int_equal(resets, 12);
    assert_int_equal(fwh_event(h, ENDLESS_FW_EV_DRIVE_PROBED) >= 0, 1);
    fwh_step(h, 0); /* boot-ups arrive: PREOP, first transfer to every drive: 0x1000 */
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_PREOP);
    assert_true(fwh_event(h, ENDLESS_FW_EV_DRIVE_SEEN) >= 0);
    int sdo = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        if ((h->out.tx[k].frame.id & 0x780u) == 0x600u) {
            sdo++;
            const uint8_t want[8] = {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0};
            assert_memory_equal(h->out.tx[k].frame.data, want, 8);
        }
    }
    assert_int_equal(sdo, 12);
    assert_true(fwh_ready(h));
    for (int i = 0; i < 12; i++) {
        /* the objects of docs/can-protocol.md "Start-up sequence", as the drive holds them */
        const endless_drive_od_t *o = &h->drive[i].drv.od;
        const uint8_t node = h->drive[i].node;
        assert_int_equal(o->rpdo.cob_id, 0x200u + node);
        assert_int_equal(o->rpdo.type, 1);
        assert_int_equal(o->rpdo.n, 3);
        assert_int_equal(o->rpdo.map[0], 0x60400010u);
        assert_int_equal(o->rpdo.map[1], 0x607A0020u);
        assert_int_equal(o->rpdo.map[2], 0x60B20010u);
        assert_int_equal(o->tpdo.cob_id, 0x180u + node);
        assert_int_equal(o->tpdo.type, 1);
        assert_int_equal(o->tpdo.n, 3);
        assert_int_equal(o->tpdo.map[0], 0x60410010u);
        assert_int_equal(o->tpdo.map[1], 0x60640020u);
        assert_int_equal(o->tpdo.map[2], 0x60770010u);
        assert_int_equal(o->cycle_period_us, 2000u);
        assert_int_equal(o->consumer_hb, (127u << 16) | 100u); /* master 127, timeout 100 ms */
        assert_int_equal(o->abort_connection, 3);
        assert_int_equal(h->drive[i].drv.cfg.quick_stop_option, 6);
        /* 5 m/s^2 x 130 380 counts/m; f_max 100 N x 0.05 m / 10 / 0.5 N m x 1000 = 1000 per mille
         */
        assert_int_equal(o->quick_stop_decel, 651899u);
        assert_int_equal(o->max_torque_permille, 1000u);
        assert_true(o->sw_limit_cnt[0] >= 0 && o->sw_limit_cnt[0] < o->sw_limit_cnt[1]);
        assert_true(o->sw_limit_cnt[0] <= h->drive[i].pos_cnt &&
                    h->drive[i].pos_cnt <= o->sw_limit_cnt[1]);
    }
    assert_true(fwh_ready(h));
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].mode, 8);
        assert_int_equal(h->drive[i].hb_ms, 50);   /* heartbeat_timeout_ms 100 / 2 */
        assert_int_equal(h->drive[i].interp_v, 2); /* 2 ms = 2 * 10^-3 s */
        assert_int_equal(h->drive[i].interp_e, -3);
        assert_int_equal(h->drive[i].sdo_writes, FWH_STARTUP_WRITES);
        assert_int_equal(h->drive[i].nmt, ENDLESS_CANOPEN_HB_OPERATIONAL);
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    /* holding: SYNC on every bus at the top of the cycle (the top, endless_fw_sync), then the
     * step's RPDOs (enable operation), which the next cycle's SYNC applies */
    fwh_step(h, 0);
    assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_ENABLE_OPERATION), 12);
    int sync_seen[3] = {0, 0, 0};
    for (uint32_t k = 0; k < h->n_frames; k++) {
        const uint8_t b = h->frames[k].bus;
        if (h->frames[k].frame.id == 0x080) {
            assert_true(k < h->n_sync); /* never among the step's frames */
            sync_seen[b]++;
        } else {
            assert_int_equal(sync_seen[b], 1);
        }
    }
    assert_true(sync_seen[0] == 1 && sync_seen[1] == 1 && sync_seen[2] == 1);
    /* the hold pose is the pose of the measured lengths */
    const endless_fw_telemetry_t *t = &h->out.telemetry;
    assert_true(fabs(t->position_est_m[2] - 1.2) < 1e-5 && fabs(t->position_est_m[0]) < 1e-5);
    assert_true(t->tracking_error_m < 1e-4);
    assert_int_equal(t->n_cables, 12);
    assert_int_equal(t->state, ENDLESS_FW_STATE_READY);
    assert_true(t->force_n[0] >= 1.0f && t->force_n[0] <= 100.0f);
    assert_int_equal(t->statusword[0] & 0x6F, 0x27);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* the controlwords one drive receives on the way to operation enabled */
static void test_enable_sequence(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    uint16_t seen[8];
    int n = 0;
    uint16_t last = 0xFFFF;
    for (int s = 0; s < 500 && h->fw.sup.state != ENDLESS_FW_STATE_READY; s++) {
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            endless_canopen_rpdo1_t v;
            uint8_t node = 0;
            if (h->out.tx[k].bus == 0 &&
                endless_canopen_decode_rpdo1(&h->out.tx[k].frame, &node, &v) == ENDLESS_OK &&
                node == 10 && v.controlword != last && n < 8) {
                seen[n++] = v.controlword;
                last = v.controlword;
                /* the target during enabling is the drive's own position: no jump */
                assert_int_equal(v.target_pos_cnt, h->drive[0].pos_cnt);
                assert_int_equal(v.torque_offset_permille, 0);
            }
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(n, 3);
    assert_int_equal(seen[0], ENDLESS_CIA402_CW_SHUTDOWN);
    assert_int_equal(seen[1], ENDLESS_CIA402_CW_SWITCH_ON);
    assert_int_equal(seen[2], ENDLESS_CIA402_CW_ENABLE_OPERATION);
    free(h);
}

/* a drive that starts in FAULT gets a fault reset (rising edge of bit 7), then the sequence;
 * one in QUICK STOP ACTIVE goes back to OPERATION ENABLED directly (transition 16: its power
 * stage never switches off, issue 16 finding 3; it used to get disable voltage first) */
static void test_enable_from_fault_and_quick_stop(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    h->drive[0].cia = ENDLESS_CIA402_FAULT;
    h->drive[1].cia = ENDLESS_CIA402_QUICK_STOP_ACTIVE;
    uint16_t seen0[8], seen1[8];
    int n0 = 0, n1 = 0;
    for (int s = 0; s < 500 && h->fw.sup.state != ENDLESS_FW_STATE_READY; s++) {
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            endless_canopen_rpdo1_t v;
            uint8_t node = 0;
            if (h->out.tx[k].bus != 0 ||
                endless_canopen_decode_rpdo1(&h->out.tx[k].frame, &node, &v) != ENDLESS_OK) {
                continue;
            }
            if (node == 10 && (n0 == 0 || seen0[n0 - 1] != v.controlword) && n0 < 8) {
                seen0[n0++] = v.controlword;
            }
            if (node == 11 && (n1 == 0 || seen1[n1 - 1] != v.controlword) && n1 < 8) {
                seen1[n1++] = v.controlword;
            }
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(n0, 4);
    assert_int_equal(seen0[0], ENDLESS_CIA402_CW_FAULT_RESET);
    assert_int_equal(seen0[1], ENDLESS_CIA402_CW_SHUTDOWN);
    assert_int_equal(seen0[3], ENDLESS_CIA402_CW_ENABLE_OPERATION);
    assert_int_equal(n1, 1);
    assert_int_equal(seen1[0], ENDLESS_CIA402_CW_ENABLE_OPERATION);
    free(h);
}

/* a drive that never enables: enable timeout fault naming it */
static void test_enable_timeout(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    h->drive[5].no_enable = 1;
    const int e = fwh_wait_event(h, ENDLESS_FW_EV_ENABLE_TIMEOUT, 2000);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].cable, 5);
    assert_int_equal(h->out.events[e].node, h->img.winch[5].node);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    free(h);
}

static void test_sdo_abort_and_silence(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    h->drive[2].abort_index = 0x60C2;
    int e = fwh_wait_event(h, ENDLESS_FW_EV_SDO, 200);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].cable, 2);
    assert_true(h->out.events[e].value == (double)ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE);
    assert_true(h->out.events[e].limit == (double)0x60C2);
    assert_non_null(strstr(fwh_text(&h->out.events[e]), "0x60C2"));
    free(h);

    h = h_new();
    h->drive[7].ignore_sdo = 1;
    e = fwh_wait_event(h, ENDLESS_FW_EV_SDO, 500);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].cable, 7);
    assert_true(h->out.events[e].value == 0.0); /* no answer */
    /* one retry: two requests in all */
    free(h);

    h = h_new();
    h->drive[4].silent = 1;
    e = fwh_wait_event(h, ENDLESS_FW_EV_BOOT_TIMEOUT, 5000);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].cable, 4);
    free(h);
}

static int run_to_done(fwh_t *h, int max_steps)
{
    for (int s = 0; s < max_steps; s++) {
        fwh_step(h, 0);
        if (fwh_event(h, ENDLESS_FW_EV_TRAJ_DONE) >= 0) {
            return 1;
        }
        if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT) {
            return 0;
        }
    }
    return 0;
}

static void test_yaw_turn(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_int_equal(fwh_event(h, ENDLESS_FW_EV_APPROACH), -1); /* at the first sample already */
    const int e = fwh_wait_event(h, ENDLESS_FW_EV_TRAJ_ACCEPTED, 100);
    assert_true(e >= 0);
    assert_true(h->out.events[e].value == 5001.0); /* 10 s at 2 ms, both ends */
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_RUNNING);
    /* the telemetry's Newton steps are those of the warm-started call: every RUNNING cycle
     * took 1 .. max_iter of them, and in total no more than cold calls on the same poses (at
     * this centre every CF is feasible: one step each) */
    long warm_steps = 0;
    long cold_steps = 0;
    int done = 0;
    for (int s = 0; s < 6000 && !done; s++) {
        fwh_step(h, 0);
        assert_true(h->fw.sup.state != ENDLESS_FW_STATE_FAULT);
        done = fwh_event(h, ENDLESS_FW_EV_TRAJ_DONE) >= 0;
        if (h->fw.sup.state != ENDLESS_FW_STATE_RUNNING || !h->fw.motion.force_valid) {
            continue;
        }
        const int it = h->out.telemetry.fd_iterations;
        assert_true(it >= 1 && it <= (int)h->fw.motion.fd_opts.max_iter);
        endless_fw_fd_warm_t cold;
        endless_fw_r_fd_warm_reset(&cold);
        endless_fw_real_t f[ENDLESS_MAX_CABLES];
        endless_fw_fd_info_t info;
        assert_int_equal(endless_fw_r_fd_nearest(&h->fw.motion.model, &h->fw.motion.data,
                                                 h->fw.motion.wrench, &h->fw.motion.fd_opts, &cold,
                                                 f, &info),
                         ENDLESS_OK);
        warm_steps += it;
        cold_steps += (long)info.iterations;
    }
    assert_true(done);
    printf("yaw turn: %ld Newton steps warm, %ld cold\n", warm_steps, cold_steps);
    assert_true(warm_steps > 0 && warm_steps <= cold_steps);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    const endless_fw_telemetry_t *tl = &h->out.telemetry;
    assert_true(fabs(tl->rpy_cmd_rad[2] - 2.0 * PI) < 1e-9);
    /* the estimate followed the turn (unwrapped) within one cycle of lag */
    assert_true(fabs(tl->rpy_est_rad[2] - 2.0 * PI) < 1e-3);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* One-cycle pipeline: the RPDO of step k is applied at SYNC k + 1 (the top of cycle k + 1) and
 * the harness's ideal drives report that target at that SYNC, read at step k + 2: compared
 * with the command sent two cycles earlier (the default), the tracking error is the FK error
 * only; compared with the command of one cycle earlier it is one cycle of motion. Largest
 * error over a 10 s turn for a delay of `delay` cycles. */
static double turn_tracking_max(uint32_t delay)
{
    fwh_t *h = h_new();
    h->params.tracking_delay_cycles = delay;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_OK);
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    double worst = 0.0;
    int done = 0;
    for (int s = 0; s < 6000 && !done; s++) {
        fwh_step(h, 0);
        assert_true(h->fw.sup.state != ENDLESS_FW_STATE_FAULT);
        if (h->fw.sup.state == ENDLESS_FW_STATE_RUNNING &&
            h->out.telemetry.tracking_error_m > worst) {
            worst = h->out.telemetry.tracking_error_m;
        }
        done = fwh_event(h, ENDLESS_FW_EV_TRAJ_DONE) >= 0;
    }
    assert_true(done);
    assert_int_equal(h->bad_frames, 0);
    free(h);
    return worst;
}

static void test_tracking_delay(void **state)
{
    (void)state;
    const double aligned = turn_tracking_max(2);
    const double current = turn_tracking_max(1);
    print_message("tracking error over the turn: delay 2: %g m, delay 1: %g m\n", aligned, current);
    /* aligned: the FK error and the counts' quantisation (1 count = 7.7 um here); current: one
     * cycle of platform motion, b_max * 2 pi / 10 s * 2 ms plus the cables' share */
    assert_true(aligned < 5e-5);
    assert_true(current > 20.0 * aligned && current < 5e-3);
    fwh_t *h = h_new();
    h->params.tracking_delay_cycles = ENDLESS_FW_TRACK_DELAY_MAX + 1u;
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_E_ARG);
    free(h);
}

static void test_approach_prepended(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    const double p[6] = {0.1, 0.0, 1.2, 0.0, 0.0, 0.0};
    endless_fw_traj_t t;
    endless_fw_traj_hold(p, 0.5, &t);
    endless_fw_set_trajectory(&h->fw, &t);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    const int e = fwh_event(h, ENDLESS_FW_EV_APPROACH);
    assert_true(e >= 0);
    assert_true(fabs(h->out.events[e].value - 0.1) < 1e-4);
    assert_true(run_to_done(h, 5000));
    assert_true(fabs(h->out.telemetry.position_cmd_m[0] - 0.1) < 1e-12);
    assert_true(fabs(h->out.telemetry.position_est_m[0] - 0.1) < 1e-4);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

static const char leaving[] = "t,x,y,z,roll,pitch,yaw\n"
                              "0, 0, 0, 1.2, 0, 0, 0\n"
                              "10, 1.5, 0, 1.2, 0, 0, 0\n";

static void test_precheck_refuses(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    endless_fw_waypoint_t wp[4];
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_parse_csv(leaving, strlen(leaving), wp, 4, &t, NULL),
                     ENDLESS_OK);
    /* the first sample whose position leaves the map grid (x > 0.95 m) */
    uint32_t first = 0;
    for (uint32_t k = 0;; k++) {
        double q[6];
        endless_fw_traj_sample(&t, (double)k * 0.002, q);
        if (q[0] > 0.95) {
            first = k;
            break;
        }
    }
    endless_fw_event_t bad;
    uint32_t n = 0;
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    if (n != first) {
        print_error("refused: %s\n", fwh_text(&bad));
    }
    assert_int_equal(n, first);
    char want[32];
    snprintf(want, sizeof want, "sample %u at", (unsigned)first);
    assert_non_null(strstr(fwh_text(&bad), want));
    assert_non_null(strstr(fwh_text(&bad), "outside the map grid"));
    assert_true(fabs(bad.value - first * 0.002) < 1e-9);

    /* the same through START: refused before motion, still READY, nothing moved */
    endless_fw_set_trajectory(&h->fw, &t);
    assert_true(fwh_ready(h));
    fwh_step(h, 0); /* the hold RPDO of the step that entered READY is applied at this SYNC */
    const int32_t before = h->drive[0].pos_cnt;
    fwh_step(h, ENDLESS_FW_CMD_START);
    const int e = fwh_wait_event(h, ENDLESS_FW_EV_TRAJ_REFUSED, 100);
    assert_true(e >= 0);
    assert_non_null(strstr(fwh_text(&h->out.events[e]), want));
    assert_int_equal(h->out.events[e].severity, ENDLESS_FW_SEV_WARNING);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    for (int s = 0; s < 10; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->drive[0].pos_cnt, before);

    /* a hole in the workspace map on the way */
    const double hole[3] = {0.5, 0.0, 1.2};
    fwh_map_set(h, hole, 0);
    const char inside[] = "0,0,0,1.2,0,0,0\n10,0.8,0,1.2,0,0,0\n";
    assert_int_equal(endless_fw_traj_parse_csv(inside, strlen(inside), wp, 4, &t, NULL),
                     ENDLESS_OK);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_non_null(strstr(fwh_text(&bad), "outside the workspace map"));
    fwh_map_set(h, hole, 1);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_OK);
    assert_int_equal(n, 5001);

    /* roll outside the orientation set (roll is fixed at 0 in the maps) */
    const char rolled[] = "0,0,0,1.2,0,0,0\n10,0,0,1.2,0.1,0,0\n";
    endless_fw_traj_parse_csv(rolled, strlen(rolled), wp, 4, &t, NULL);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_non_null(strstr(fwh_text(&bad), "roll"));
    assert_int_equal(n, 1); /* sample 0 has roll 0; sample 1 already leaves the set */

    /* too fast for the cable speed limit (0.5 m/s): 1 m in 1 s */
    const char fast[] = "0,0,0,1.2,0,0,0\n1,0,0,2.2,0,0,0\n";
    endless_fw_traj_parse_csv(fast, strlen(fast), wp, 4, &t, NULL);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_non_null(strstr(fwh_text(&bad), "speed"));
    assert_true(bad.cable >= 0);
    assert_true(bad.limit == 0.5);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

static void test_stop_and_quit(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    endless_fw_traj_t t;
    endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t);
    endless_fw_set_trajectory(&h->fw, &t);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    for (int s = 0; s < 1000; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(endless_fw_set_trajectory(&h->fw, NULL), ENDLESS_E_STATE);
    fwh_step(h, ENDLESS_FW_CMD_STOP);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_STOPPING);
    const double yaw_at_stop = h->out.telemetry.rpy_cmd_rad[2];
    /* slows down within stop_time_s (0.5 s = 250 cycles), then holds in READY */
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_READY, 300));
    const double yaw_held = h->out.telemetry.rpy_cmd_rad[2];
    assert_true(yaw_held > yaw_at_stop && yaw_held - yaw_at_stop < 0.5);
    for (int s = 0; s < 10; s++) {
        fwh_step(h, 0);
    }
    assert_true(h->out.telemetry.rpy_cmd_rad[2] == yaw_held);
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    /* held still: QUITTING has nothing to slow down and hands over to SHUTDOWN at once */
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_SHUTDOWN);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_STOPPED, 50));
    /* the drives were shut down and put into pre-operational */
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_READY_TO_SWITCH_ON);
        assert_int_equal(h->drive[i].nmt, ENDLESS_CANOPEN_HB_PREOP);
    }
    assert_int_equal(h->out.done, 1);
    fwh_step(h, 0);
    assert_int_equal(h->out.n_tx, 0);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* QUIT while enabling and while in FAULT: STOPPED without a fault on the way */
static void test_quit_early(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_ENABLING, 200));
    fwh_step(h, 0);
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    assert_true(h->fw.sup.state == ENDLESS_FW_STATE_SHUTDOWN ||
                h->fw.sup.state == ENDLESS_FW_STATE_STOPPED);
    for (int s = 0; s < 50 && h->fw.sup.state != ENDLESS_FW_STATE_STOPPED; s++) {
        fwh_step(h, 0);
        assert_int_not_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_STOPPED);
    assert_int_equal(h->out.done, 1);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].nmt, ENDLESS_CANOPEN_HB_PREOP);
    }
    free(h);

    h = h_new();
    assert_true(fwh_ready(h));
    h->drive[0].cia = ENDLESS_CIA402_FAULT;
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_FAULT, 5));
    /* the default end of a fault (issue 16 finding 2): the quick stop goes on until every winch
     * stands still, then the drives are switched off (disable voltage from QUICK STOP
     * ACTIVE), and only then STOPPED with NMT pre-operational */
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_SHUTDOWN);
    int steps = 0;
    while (h->fw.sup.state != ENDLESS_FW_STATE_STOPPED && steps < 200) {
        assert_int_equal(h->out.done, 0);
        fwh_step(h, 0);
        steps++;
    }
    assert_true(steps >= (int)ENDLESS_FW_STANDSTILL_CYCLES);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_STOPPED);
    assert_int_equal(h->out.done, 1);
    for (int i = 1; i < 12; i++) {
        assert_int_equal(h->drive[i].cw, ENDLESS_CIA402_CW_DISABLE_VOLTAGE);
        assert_int_equal(h->drive[i].drv.vel_cnt_s, 0.0);
    }
    int preop = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        if (h->out.tx[k].frame.id == 0 && h->out.tx[k].frame.data[0] == ENDLESS_CANOPEN_NMT_PREOP) {
            preop++;
        }
    }
    assert_int_equal(preop, 3);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* a fault mid-trajectory, fault reset, re-enable, READY without motion (issue 16, finding 5:
 * the reset used to resume the trajectory by itself); START resumes it where it stopped after
 * a checked approach, to its end */
static void test_fault_reset_resume(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    /* ideal drives: the quick stop of a drive fault leaves realistic drives' lengths up to 3 mm
     * apart from any pose, more than the first estimate after the reset accepts */
    fwh_ideal(h);
    endless_fw_traj_t t;
    endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t);
    endless_fw_set_trajectory(&h->fw, &t);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    for (int s = 0; s < 2000; s++) {
        fwh_step(h, 0);
    }
    /* the drive of cable 3 reports a fault */
    h->drive[3].cia = ENDLESS_CIA402_FAULT;
    fwh_step(h, 0);
    fwh_step(h, 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    const double t_fault = h->fw.motion.resume_t_s;
    assert_true(t_fault > 3.0 && t_fault < 5.0);
    for (int s = 0; s < 20; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_QUICK_STOP), 12);
    fwh_step(h, ENDLESS_FW_CMD_FAULT_RESET);
    assert_true(fwh_event(h, ENDLESS_FW_EV_FAULT_RESET) >= 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_ENABLING);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_READY, 500));
    const double yaw_held = h->out.telemetry.rpy_cmd_rad[2];
    for (int s = 0; s < 500; s++) { /* 1 s: held, no motion without START */
        fwh_step(h, 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    }
    assert_true(h->out.telemetry.rpy_cmd_rad[2] == yaw_held);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 500));
    assert_true(h->fw.motion.plan.t_resume_s == t_fault);
    assert_true(run_to_done(h, 8000));
    assert_true(fabs(h->out.telemetry.rpy_cmd_rad[2] - 2.0 * PI) < 1e-9);
    assert_int_equal(h->bad_frames, 0);
    free(h);

    /* a fault closer to the end than half the resume ramp still ends exactly at the end */
    h = h_new();
    endless_fw_set_trajectory(&h->fw, &t);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    while (h->fw.motion.t_traj_s < 9.9) {
        fwh_step(h, 0);
    }
    h->drive[0].cia = ENDLESS_CIA402_FAULT;
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_FAULT, 5));
    fwh_step(h, ENDLESS_FW_CMD_FAULT_RESET);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_READY, 500));
    /* the faulted drive stopped at the target of one cycle earlier than the others (one-cycle
     * pipeline): READY settles into the hold pose for a few cycles, and START waits for that */
    for (int s = 0; s < 10 && h->fw.motion.settling; s++) {
        fwh_step(h, 0);
    }
    assert_false(h->fw.motion.settling);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 500));
    assert_true(run_to_done(h, 2000));
    assert_true(fabs(h->out.telemetry.rpy_cmd_rad[2] - 2.0 * PI) < 1e-9);
    assert_true(h->fw.motion.t_traj_s == 10.0 || fabs(h->fw.motion.t_traj_s - 10.0) < 1e-9);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* a drive reboots while READY: fault (drive state lost), and the fault reset configures it
 * again (PREOP) before enabling */
static void test_drive_reboot(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_ready(h));
    fwh_reboot(h, 6);
    fwh_step(h, 0);
    const int e = fwh_event(h, ENDLESS_FW_EV_DRIVE_STATE);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].cable, 6);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    for (int s = 0; s < 100; s++) { /* no heartbeats from it now: no second fault, no crash */
        fwh_step(h, 0);
    }
    fwh_step(h, ENDLESS_FW_CMD_FAULT_RESET);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_PREOP);
    assert_true(fwh_ready(h));
    assert_int_equal(h->drive[6].mode, 8);
    assert_int_equal(h->drive[6].sdo_writes, 2 * FWH_STARTUP_WRITES);
    assert_int_equal(h->drive[5].sdo_writes, FWH_STARTUP_WRITES);
    for (int s = 0; s < 300; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* a bus with CAN FD: its RPDOs and SYNC carry the FD flag; a torque offset that saturates is a
 * warning (once), never a value beyond 1000 per mille */
static void test_fd_and_saturation(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    h->img.buses[1].fd = 1;
    for (int i = 0; i < 12; i++) {
        h->img.winch[i].rated_torque_nm = 0.05; /* 100 per mille per N: saturates above 10 N */
        h->drive[i].load_given = 1; /* a load the motor can hold (a saturated feed-forward */
        h->drive[i].load_n = 9.0;   /* against more would let the cable pay out) */
    }
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_OK);
    int saturated = 0;
    int after_ready = 0;
    for (int s = 0; s < 600 && after_ready < 20; s++) {
        fwh_step(h, 0);
        if (h->fw.sup.state == ENDLESS_FW_STATE_READY) {
            after_ready++;
        }
        for (uint32_t k = 0; k < h->out.n_events; k++) {
            if (h->out.events[k].code == ENDLESS_FW_EV_TORQUE_SATURATED) {
                saturated++;
                assert_int_equal(h->out.events[k].severity, ENDLESS_FW_SEV_WARNING);
                assert_true(h->out.events[k].value > 10.0 &&
                            fabs(h->out.events[k].limit - 10.0) < 1e-9);
            }
        }
    }
    assert_true(saturated >= 1 && saturated <= 12); /* once per cable, not every cycle */
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    int fd = 0, classic = 0;
    for (uint32_t k = 0; k < h->n_frames; k++) {
        const endless_fw_frame_t *f = &h->frames[k];
        if (f->bus == 1) {
            fd += (f->frame.flags & ENDLESS_CAN_FLAG_FD) ? 1 : 0;
        } else {
            classic += (f->frame.flags & ENDLESS_CAN_FLAG_FD) ? 0 : 1;
        }
    }
    assert_int_equal(fd, 5); /* 4 RPDOs + SYNC */
    assert_int_equal(classic, 10);
    for (int i = 0; i < 12; i++) {
        assert_true(h->out.telemetry.torque_offset_permille[i] <= 1000);
    }
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

static void test_commands_ignored(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_event(h, ENDLESS_FW_EV_COMMAND_IGNORED) >= 0);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START); /* no trajectory */
    const int e = fwh_event(h, ENDLESS_FW_EV_COMMAND_IGNORED);
    assert_true(e >= 0);
    assert_non_null(strstr(fwh_text(&h->out.events[e]), "no trajectory"));
    fwh_step(h, ENDLESS_FW_CMD_FAULT_RESET);
    assert_true(fwh_event(h, ENDLESS_FW_EV_COMMAND_IGNORED) >= 0);
    /* time going backwards is refused, nothing sent */
    endless_fw_input_t in = {h->now_us - 5000, NULL, 0, 0, 0};
    assert_int_equal(endless_fw_step(&h->fw, &in, &h->out), ENDLESS_E_ARG);
    free(h);
}

/* Issue 16, finding 14: the pre-check could be bypassed. A CSV whose last time is 1e19 s
 * overflowed the sample count (about one sample was checked); a full turn in 1 ms and a CSV
 * yawing 2 pi in 2 ms were accepted (the samples at 500 Hz do not see the motion between
 * them). Now each is refused with its value, before any sample; a real turn still passes. */
static void test_precheck_limits(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    endless_fw_event_t bad;
    uint32_t n = 99;
    endless_fw_waypoint_t wp[4];
    endless_fw_traj_t t;

    const char *forever = "0,0,0,1.2,0,0,0\n1e19,0,0,1.2,0,0,0\n";
    assert_int_equal(endless_fw_traj_parse_csv(forever, strlen(forever), wp, 4, &t, NULL),
                     ENDLESS_OK);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_int_equal(bad.detail, ENDLESS_FW_DETAIL_REFUSED_DURATION);
    assert_true(bad.value == 1e19 && bad.limit == 3600.0);
    assert_non_null(strstr(fwh_text(&bad), "1e+19 s is longer than the 3600 s"));

    endless_fw_traj_t fast;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 0.001, 1.0, &fast), ENDLESS_OK);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &fast, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_int_equal(bad.detail, ENDLESS_FW_DETAIL_REFUSED_TURN_RATE);
    /* 15/8 * 2 pi / 1 ms * 2 ms */
    assert_true(fabs(bad.aux[1] - 15.0 / 8.0 * 2.0 * 3.14159265358979323846 * 2.0) < 1e-9);
    assert_non_null(strstr(fwh_text(&bad), "faster than the loop can represent"));

    const char *spin = "0,0,0,1.2,0,0,0\n0.002,0,0,1.2,0,0,6.283185307\n";
    assert_int_equal(endless_fw_traj_parse_csv(spin, strlen(spin), wp, 4, &t, NULL), ENDLESS_OK);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_int_equal(bad.detail, ENDLESS_FW_DETAIL_REFUSED_TURN_RATE);

    /* a cable faster than 4 times its limit between samples: 1.2 m in 0.2 s along x (the
     * Hermite segment's peak is 1.5 times the mean, 9 m/s against 0.5 m/s) */
    const char *dash = "0,0,0,1.2,0,0,0\n0.2,1.2,0,1.2,0,0,0\n";
    assert_int_equal(endless_fw_traj_parse_csv(dash, strlen(dash), wp, 4, &t, NULL), ENDLESS_OK);
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n), ENDLESS_E_RANGE);
    assert_int_equal(bad.detail, ENDLESS_FW_DETAIL_REFUSED_TOO_FAST);
    assert_true(fabs(bad.aux[1] - 9.0) < 1e-9);

    /* the same limits through START: refused in READY, nothing moved */
    endless_fw_set_trajectory(&h->fw, &fast);
    assert_true(fwh_ready(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_event(h, ENDLESS_FW_EV_TRAJ_REFUSED) >= 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);

    /* the rate bounds themselves, from the definitions */
    double lin = -1.0, ang = -1.0;
    endless_fw_traj_t turn;
    endless_fw_traj_yaw_turn(fwh_centre, 40.0, 1.0, &turn);
    assert_int_equal(endless_fw_traj_rate_bound(&turn, &lin, &ang), ENDLESS_OK);
    assert_true(lin == 0.0 && fabs(ang - 15.0 / 8.0 * 2.0 * 3.14159265358979323846 / 40.0) < 1e-12);
    /* the Hermite bound is not below any sampled speed */
    const char *wave =
        "0,0,0,1.2,0,0,0\n1,0.3,0.1,1.3,0,0,0.5\n2,0,0.2,1.2,0,0,1.0\n3,0.1,0,1.1,0,0,0.2\n";
    assert_int_equal(endless_fw_traj_parse_csv(wave, strlen(wave), wp, 4, &t, NULL), ENDLESS_OK);
    assert_int_equal(endless_fw_traj_rate_bound(&t, &lin, &ang), ENDLESS_OK);
    double vmax = 0.0, wmax = 0.0;
    for (int k = 0; k < 3000; k++) {
        double a[6], b[6];
        endless_fw_traj_sample(&t, k * 1e-3, a);
        endless_fw_traj_sample(&t, k * 1e-3 + 1e-6, b);
        const double v = sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                              (b[2] - a[2]) * (b[2] - a[2])) /
                         1e-6;
        vmax = fmax(vmax, v);
        wmax = fmax(wmax, fabs(b[5] - a[5]) / 1e-6);
    }
    assert_true(vmax <= lin * (1.0 + 1e-4));
    assert_true(wmax <= ang * (1.0 + 1e-4));
    assert_true(vmax > 0.8 * lin); /* and not far above them */
    free(h);
}

/* issue 15 item 3: the feed-forward has the CiA 402 sign (positive counts = longer cable, the
 * holding torque of a cable pulling with f is -f r / g). The harness's drives have a position
 * loop of finite stiffness and carry the distributed forces as their cable load: with the
 * right sign each settles on its target and reports a torque actual of the offset's sign;
 * the old +f r / g paid every cable out by 2 f r / (g stiffness) (about 240 counts here) and
 * the torque actual had the sign opposite to the offset. */
static void test_feedforward_sign_at_drive(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(fwh_ready(h));
    for (int s = 0; s < 100; s++) {
        fwh_step(h, 0);
    }
    const endless_fw_telemetry_t *t = &h->out.telemetry;
    for (int i = 0; i < 12; i++) {
        const fwh_drive_t *d = &h->drive[i];
        assert_true(h->fw.motion.force[i] > 1.0);
        assert_true(t->torque_offset_permille[i] < 0);
        assert_true(d->torque_permille < 0);
        assert_true(abs(d->torque_permille - t->torque_offset_permille[i]) <= 2);
        assert_true(abs(d->pos_cnt - d->target_cnt) <= 2); /* no following error */
    }
    free(h);
}

/* brakes commanded by controlword bit 14 (engage 40 ms, release 20 ms) on every cable, the
 * same brakes in the harness's drives */
static fwh_t *h_braked(void)
{
    fwh_t *h = h_new();
    for (int i = 0; i < 12; i++) {
        h->img.brake[i].mode = ENDLESS_IMAGE_BRAKE_CONTROLWORD;
        h->img.brake[i].engage_ms = 40;
        h->img.brake[i].release_ms = 20;
        h->drive[i].drv.cfg.brake_mode = ENDLESS_DRIVE_BRAKE_CONTROLWORD;
        h->drive[i].drv.cfg.brake_engage_ms = 40;
        h->drive[i].drv.cfg.brake_release_ms = 20;
    }
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_OK);
    return h;
}

static int all_enabled(const fwh_t *h)
{
    for (int i = 0; i < 12; i++) {
        if (h->drive[i].cia != ENDLESS_CIA402_OPERATION_ENABLED) {
            return 0;
        }
    }
    return 1;
}

static int brake_bits(const fwh_t *h)
{
    int n = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        endless_canopen_rpdo1_t v;
        uint8_t node = 0;
        if (endless_canopen_decode_rpdo1(&h->out.tx[k].frame, &node, &v) == ENDLESS_OK &&
            (v.controlword & ENDLESS_CIA402_CW_BRAKE) != 0u) {
            n++;
        }
    }
    return n;
}

/* the end of a run (QUIT) and the default end of a fault hold the platform, apply the brakes,
 * wait their engage time, and only then switch off; STOPPED only then (issue 16 findings 2,
 * 3). Before, QUIT sent shutdown at once: with these drives every winch ran out with its
 * brake still open (stats.unbraked_off) */
static void end_with_brakes(fwh_t *h)
{
    int first_brake = -1, first_off = -1;
    for (int s = 0; s < 1000 && h->fw.sup.state != ENDLESS_FW_STATE_STOPPED; s++) {
        fwh_step(h, 0);
        const int b = brake_bits(h);
        if (first_brake < 0 && b > 0) {
            assert_int_equal(b, 12);
            first_brake = s;
        }
        if (first_off < 0 &&
            (fwh_count_rpdo(h, ENDLESS_CIA402_CW_SHUTDOWN | ENDLESS_CIA402_CW_BRAKE) > 0 ||
             fwh_count_rpdo(h, ENDLESS_CIA402_CW_SHUTDOWN) > 0 ||
             fwh_count_rpdo(h, ENDLESS_CIA402_CW_DISABLE_VOLTAGE) > 0)) {
            first_off = s;
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_STOPPED);
    assert_true(first_brake >= 0 && first_off > first_brake);
    assert_true((first_off - first_brake) * 2 >= 40); /* the engage time, 2 ms cycles */
    assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_SHUTDOWN), 0); /* never unbraked */
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].drv.stats.unbraked_off, 0);
        assert_true(endless_drive_brake_closed(&h->drive[i].drv));
        assert_int_equal(h->drive[i].drv.vel_cnt_s, 0.0);
    }
    assert_int_equal(h->bad_frames, 0);
}

static void test_brakes_end_of_run(void **state)
{
    (void)state;
    fwh_t *h = h_braked();
    /* enable with the brakes applied, release only once every drive is enabled, READY after
     * the release time; nothing moved against a closed brake */
    int released_at = -1, enabled_at = -1;
    for (int s = 0; s < 500 && h->fw.sup.state != ENDLESS_FW_STATE_READY; s++) {
        fwh_step(h, 0);
        if (enabled_at < 0 && all_enabled(h)) {
            enabled_at = s;
        }
        if (released_at < 0 && fwh_count_rpdo(h, ENDLESS_CIA402_CW_ENABLE_OPERATION) == 12 &&
            brake_bits(h) == 0) {
            released_at = s;
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_true(enabled_at >= 0 && released_at > enabled_at);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].drv.stats.moved_braked, 0);
        assert_false(endless_drive_brake_closed(&h->drive[i].drv));
    }
    /* QUIT mid-turn */
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    for (int s = 0; s < 500; s++) {
        fwh_step(h, 0);
    }
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    end_with_brakes(h);
    free(h);

    /* the default end of a fault: the coordinated stop holds, then the same sequence */
    h = h_braked();
    assert_true(fwh_ready(h));
    endless_fw_set_trajectory(&h->fw, &t);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    for (int s = 0; s < 500; s++) {
        fwh_step(h, 0);
    }
    h->overruns += 1000; /* a stall: fault 110, coordinated stop */
    fwh_step(h, 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    assert_int_equal(h->fw.sup.reaction, ENDLESS_FW_REACTION_COORDINATED);
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_SHUTDOWN);
    end_with_brakes(h);
    free(h);
}

/* issue 16 finding 4 (the probe): the platform tilted by 0.86 deg about x at the centre; the
 * orientation set has no roll, so the hold pose is the measured one without its tilt. The
 * first command used to be the IK of that hold pose: a 5.15 mm target step in one 2 ms
 * cycle. Now the first command is the measured pose, every step (also the first, against the
 * actual position) stays within the speed limit, and the platform settles into the set. */
static void test_start_from_measured_pose(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    const double roll = 0.86 * 3.14159265358979323846 / 180.0;
    endless_data_f64_t data;
    endless_data_init_f64(&h->img.model, &data, NULL);
    endless_pose_f64_t pose;
    endless_test_pose_f64(fwh_centre[0], fwh_centre[1], fwh_centre[2], roll, 0, 0, &pose);
    endless_ik_f64(&h->img.model, &pose, &data);
    for (int i = 0; i < 12; i++) {
        const double cnt = (double)lround(data.length[i] * h->drive[i].drv.cfg.counts_per_m);
        h->drive[i].drv.pos_cnt = cnt;
        h->drive[i].drv.target_cnt = (int32_t)cnt;
        h->drive[i].drv.prev_target = (int32_t)cnt;
    }
    int32_t last[12] = {0};
    int have_last = 0;
    double worst_step_m = 0.0;
    int settled = 0;
    for (int s = 0; s < 1500 && !settled; s++) {
        fwh_step(h, 0);
        assert_int_not_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
        if (h->fw.sup.state != ENDLESS_FW_STATE_READY) {
            continue;
        }
        for (int i = 0; i < 12; i++) {
            const double cpm = h->drive[i].drv.cfg.counts_per_m;
            /* the first step against the actual position, then against the last target */
            const int32_t from = have_last ? last[i] : h->fw.drives.drive[i].actual_pos_cnt;
            const double step = fabs((double)(h->drive[i].target_cnt - from)) / cpm;
            worst_step_m = step > worst_step_m ? step : worst_step_m;
            last[i] = h->drive[i].target_cnt;
        }
        have_last = 1;
        settled = !h->fw.motion.settling && fabs(h->out.telemetry.rpy_cmd_rad[0]) < 1e-12;
    }
    print_message("tilted start: largest target step %.3f mm per cycle\n", worst_step_m * 1e3);
    assert_true(settled);
    assert_true(worst_step_m <= 0.5 * 0.002 + 2e-5); /* 0.5 m/s x 2 ms, plus a count */
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* issue 16 finding 8: while enabling, the target is latched once per drive; an enabled winch
 * under load holds it while a slower drive finishes (it used to be the actual position every
 * cycle: the winch paid out under its load as through a damper) */
static void test_enable_latch(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    h->drive[0].load_given = 1;
    h->drive[0].load_n = 10.0; /* no feed-forward while enabling: the loop stiffness holds */
    h->drive[7].no_enable = 1; /* a slow drive */
    int32_t first = -1;
    int changed = 0;
    for (int s = 0; s < 600; s++) {
        fwh_step(h, 0);
        if (s == 400) {
            h->drive[7].no_enable = 0;
        }
        if (h->fw.sup.state == ENDLESS_FW_STATE_ENABLING &&
            h->drive[0].cia == ENDLESS_CIA402_OPERATION_ENABLED) {
            if (first < 0) {
                first = h->drive[0].target_cnt;
            } else if (h->drive[0].target_cnt != first) {
                changed++;
            }
        }
    }
    assert_true(first >= 0);
    assert_int_equal(changed, 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* the same with brakes on a digital output (0x60FE:1 bit 0, written by SDO): released only
 * after enable, applied before the switch-off at QUIT, no winch ran out */
static void test_brakes_digital_output(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    for (int i = 0; i < 12; i++) {
        h->img.brake[i].mode = ENDLESS_IMAGE_BRAKE_OUTPUT;
        h->img.brake[i].engage_ms = 40;
        h->img.brake[i].release_ms = 20;
        h->drive[i].drv.cfg.brake_mode = ENDLESS_DRIVE_BRAKE_OUTPUT;
        h->drive[i].drv.cfg.brake_engage_ms = 40;
        h->drive[i].drv.cfg.brake_release_ms = 20;
        h->drive[i].drv.digital_out = ENDLESS_DRIVE_DO_BRAKE; /* applied at power-up */
    }
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_OK);
    assert_true(fwh_ready(h));
    /* the drive model takes the brake command at SYNC: the first SYNC after the release's wait
     * is the top of the next cycle, the one that applies READY's first RPDOs */
    fwh_step(h, 0);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].drv.digital_out, 0u);
        assert_false(endless_drive_brake_closed(&h->drive[i].drv));
        assert_int_equal(h->drive[i].drv.stats.moved_braked, 0);
    }
    for (int s = 0; s < 50; s++) {
        fwh_step(h, 0);
    }
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_STOPPED, 500));
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].drv.digital_out, ENDLESS_DRIVE_DO_BRAKE);
        assert_true(endless_drive_brake_closed(&h->drive[i].drv));
        assert_int_equal(h->drive[i].drv.stats.unbraked_off, 0);
        assert_int_not_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* the brakes and force monitors of image section 9, through the image writer and parser
 * (what `endless pack` writes and endless-fw reads): h's image with `set` applied is written,
 * parsed back into h->img and the firmware initialised from that */
static uint8_t g_img_buf[1u << 20];

static void h_from_written_image(fwh_t *h)
{
    size_t len = 0;
    endless_image_fault_t f;
    /* the harness's maps cover less than its frame box: the frame box of the maps' grid, as
     * `endless pack` writes it */
    for (int a = 0; a < 3; a++) {
        const endless_image_map_t *m = &h->img.workspace;
        h->img.frame_min_m[a] = m->origin_m[a] - 0.5 * m->cell_m;
        h->img.frame_max_m[a] = h->img.frame_min_m[a] + FWH_MAP_N * m->cell_m;
    }
    const endless_status_t st = endless_image_write(&h->img, g_img_buf, sizeof g_img_buf, &len, &f);
    if (st != ENDLESS_OK) {
        fail_msg("the harness's image is refused: %s (%s)", f.field,
                 endless_image_error_str(f.reason));
    }
    static endless_image_t parsed;
    assert_int_equal(endless_image_parse(g_img_buf, len, &parsed, &f), ENDLESS_OK);
    h->img = parsed;
    for (int i = 0; i < 12; i++) {
        /* the harness's drives have the brakes the image says */
        h->drive[i].drv.cfg.brake_mode = h->img.brake[i].mode;
        h->drive[i].drv.cfg.brake_engage_ms = h->img.brake[i].engage_ms;
        h->drive[i].drv.cfg.brake_release_ms = h->img.brake[i].release_ms;
        if (h->img.brake[i].mode == ENDLESS_IMAGE_BRAKE_OUTPUT) {
            h->drive[i].drv.digital_out = ENDLESS_DRIVE_DO_BRAKE; /* applied at power-up */
        }
    }
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_OK);
}

/* 0x60FE:1 writes of this step: per node+bus (index cable), the value + 1 (0: none) */
static void output_writes(const fwh_t *h, int value_plus1[12])
{
    for (int i = 0; i < 12; i++) {
        value_plus1[i] = 0;
    }
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        endless_sdo_t v;
        uint8_t node = 0, to_drive = 0;
        if (endless_canopen_decode_sdo(&h->out.tx[k].frame, &node, &to_drive, &v) != ENDLESS_OK ||
            !to_drive || v.index != ENDLESS_CANOPEN_OD_DIGITAL_OUTPUTS || v.subindex != 1u) {
            continue;
        }
        for (int i = 0; i < 12; i++) {
            if (h->img.winch[i].node == node && h->img.winch[i].bus == h->out.tx[k].bus) {
                value_plus1[i] = (int)v.value + 1;
            }
        }
    }
}

/* cables 0-5 braked by the controlword, 6-11 by 0x60FE:1, engage 60 ms and release 30 ms,
 * from the image: at start the output brakes are released (one 0x60FE:1 = 0 each) only after
 * every drive is enabled, READY the release time later; at QUIT, after standstill, the
 * controlword brakes get bit 14 and the output brakes 0x60FE:1 = 1 in the same cycle, and
 * the switch-off comes 60 ms (30 cycles) later. Without section 9 (the test before) none of
 * this happens: no 0x60FE write, no bit 14 */
static void test_safety_from_image(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    for (int i = 0; i < 12; i++) {
        h->img.brake[i].mode = i < 6 ? ENDLESS_IMAGE_BRAKE_CONTROLWORD : ENDLESS_IMAGE_BRAKE_OUTPUT;
        h->img.brake[i].engage_ms = 60;
        h->img.brake[i].release_ms = 30;
    }
    h_from_written_image(h);
    assert_int_equal(h->img.brake[7].mode, ENDLESS_IMAGE_BRAKE_OUTPUT);
    int released_at = -1, enabled_at = -1, ready_at = -1;
    int w[12];
    for (int s = 0; s < 600 && ready_at < 0; s++) {
        fwh_step(h, 0);
        if (enabled_at < 0 && all_enabled(h)) {
            enabled_at = s;
        }
        output_writes(h, w);
        for (int i = 0; i < 12; i++) {
            if (w[i] != 0) {
                assert_true(i >= 6);
                assert_int_equal(w[i], 1); /* released */
                assert_true(released_at < 0 || released_at == s);
                released_at = s;
            }
        }
        if (h->fw.sup.state == ENDLESS_FW_STATE_READY) {
            ready_at = s;
        }
    }
    assert_true(enabled_at >= 0 && released_at >= enabled_at && ready_at > released_at);
    assert_true((ready_at - released_at) * 2 >= 30);
    for (int i = 0; i < 12; i++) {
        assert_false(endless_drive_brake_closed(&h->drive[i].drv));
        assert_int_equal(h->drive[i].drv.stats.moved_braked, 0);
    }
    fwh_step(h, ENDLESS_FW_CMD_QUIT);
    int applied_at = -1, off_at = -1;
    for (int s = 0; s < 1000 && h->fw.sup.state != ENDLESS_FW_STATE_STOPPED; s++) {
        fwh_step(h, 0);
        output_writes(h, w);
        int outputs = 0;
        for (int i = 6; i < 12; i++) {
            outputs += w[i] == 2;
        }
        if (applied_at < 0 && (outputs > 0 || brake_bits(h) > 0)) {
            applied_at = s;
            assert_int_equal(outputs, 6);
            assert_int_equal(brake_bits(h), 6); /* cables 0-5 only */
        }
        if (off_at < 0 && (fwh_count_rpdo(h, ENDLESS_CIA402_CW_SHUTDOWN | ENDLESS_CIA402_CW_BRAKE) +
                               fwh_count_rpdo(h, ENDLESS_CIA402_CW_SHUTDOWN) >
                           0)) {
            off_at = s;
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_STOPPED);
    assert_true(applied_at >= 0 && off_at > applied_at);
    assert_true((off_at - applied_at) * 2 >= 60); /* engage_ms from the image */
    for (int i = 0; i < 12; i++) {
        assert_true(endless_drive_brake_closed(&h->drive[i].drv));
        assert_int_equal(h->drive[i].drv.stats.unbraked_off, 0);
    }
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

/* the force monitor's margins from the image: 115 N measured on cable 2 (f_max 100 N) is
 * within the default overload limit (1.2 f_max = 120 N) but over a 10 N margin: fault 120
 * only with the image's margin */
static int overload_faults(double margin_n)
{
    fwh_t *h = h_new();
    for (int i = 0; i < 12; i++) {
        h->img.winch[i].rated_torque_nm = 1.0; /* measures up to 200 N */
        if (margin_n >= 0.0) {
            h->img.force_monitor[i].given = 1;
            h->img.force_monitor[i].slack_margin_n = 0.5;
            h->img.force_monitor[i].overload_margin_n = margin_n;
            h->img.force_monitor[i].filter_ms = 10.0;
        }
    }
    h_from_written_image(h);
    assert_true(fwh_ready(h));
    for (int s = 0; s < 100; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    h->drive[2].load_given = 1;
    h->drive[2].load_n = 115.0;
    const int faulted = fwh_wait_event(h, ENDLESS_FW_EV_FORCE_MEASURED, 300) >= 0;
    free(h);
    return faulted;
}

static void test_force_margins_from_image(void **state)
{
    (void)state;
    assert_false(overload_faults(-1.0)); /* no section 9: the defaults */
    assert_true(overload_faults(10.0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_safety_from_image),
        cmocka_unit_test(test_force_margins_from_image),
        cmocka_unit_test(test_bus_budget),
        cmocka_unit_test(test_feedforward_sign_at_drive),
        cmocka_unit_test(test_brakes_end_of_run),
        cmocka_unit_test(test_brakes_digital_output),
        cmocka_unit_test(test_start_from_measured_pose),
        cmocka_unit_test(test_enable_latch),
        cmocka_unit_test(test_sync_top_of_cycle),
        cmocka_unit_test(test_startup_sequence),
        cmocka_unit_test(test_enable_sequence),
        cmocka_unit_test(test_enable_from_fault_and_quick_stop),
        cmocka_unit_test(test_enable_timeout),
        cmocka_unit_test(test_sdo_abort_and_silence),
        cmocka_unit_test(test_yaw_turn),
        cmocka_unit_test(test_tracking_delay),
        cmocka_unit_test(test_approach_prepended),
        cmocka_unit_test(test_precheck_refuses),
        cmocka_unit_test(test_stop_and_quit),
        cmocka_unit_test(test_quit_early),
        cmocka_unit_test(test_fault_reset_resume),
        cmocka_unit_test(test_drive_reboot),
        cmocka_unit_test(test_fd_and_saturation),
        cmocka_unit_test(test_commands_ignored),
        cmocka_unit_test(test_precheck_limits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
