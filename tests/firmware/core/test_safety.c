/* The safety monitors of the step: each one triggers its reaction (quick stop to every drive
 * in the same step, an event naming the cause, state FAULT) and, for the 50 steps after the
 * fault, no frame carries a non-finite or out-of-limit value (fwharness checks every RPDO of
 * every step: target in [0, max counts], torque in [-1000, 1000], quick stop and zero
 * feed-forward in FAULT). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fwharness.h"
#include "robots.h"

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

static endless_fw_traj_t g_traj;
static endless_fw_waypoint_t g_wp[4];

static fwh_t *running(void)
{
    fwh_t *h = ready();
    const char csv[] = "0,0,0,1.2,0,0,0\n10,0.3,0,1.2,0,0,0.5\n";
    assert_int_equal(endless_fw_traj_parse_csv(csv, strlen(csv), g_wp, 4, &g_traj, NULL),
                     ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &g_traj), ENDLESS_OK);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    for (int s = 0; s < 500; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_RUNNING);
    return h;
}

/* the step's output after the cause: the fault event, FAULT, and the reaction's RPDOs to all n
 * drives: quick stop, or enable operation for a coordinated stop (docs/safety.md) */
static const endless_fw_event_t *expect_fault_n(fwh_t *h, int code, int max_steps,
                                                int n_quick_stops)
{
    int e = fwh_event(h, code);
    for (int s = 0; s < max_steps && e < 0; s++) {
        if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT) {
            for (uint32_t k = 0; k < h->out.n_events; k++) {
                print_error("unexpected event %d: %s\n", h->out.events[k].code,
                            fwh_text(&h->out.events[k]));
            }
            fail_msg("FAULT before event %d", code);
        }
        fwh_step(h, 0);
        e = fwh_event(h, code);
    }
    if (e < 0) {
        fail_msg("no event %d (state %d)", code, h->fw.sup.state);
    }
    const endless_fw_event_t *ev = &h->out.events[e];
    assert_int_equal(ev->severity, ENDLESS_FW_SEV_FAULT);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    assert_int_equal(h->out.telemetry.state, ENDLESS_FW_STATE_FAULT);
    assert_true(strlen(fwh_text(ev)) > 10);
    if (h->fw.sup.reaction == ENDLESS_FW_REACTION_COORDINATED) {
        assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_ENABLE_OPERATION), n_quick_stops);
        assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_QUICK_STOP), 0);
    } else {
        assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_QUICK_STOP), n_quick_stops);
        assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_ENABLE_OPERATION), 0);
    }
    return ev;
}

static const endless_fw_event_t *expect_fault(fwh_t *h, int code, int max_steps)
{
    return expect_fault_n(h, code, max_steps, 12);
}

/* FAULT stays; a coordinated stop (issue 16 finding 1) keeps every cycle's targets within
 * 0.1 mm of the IK of its one pose and its steps within the winches' speed and acceleration
 * limits, then stands still with the drives enabled */
static void after_fault(fwh_t *h)
{
    int32_t held[ENDLESS_MAX_CABLES] = {0};
    for (int s = 0; s < 300; s++) {
        fwh_step(h, 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
        if (s == 290) {
            for (int i = 0; i < 12; i++) {
                held[i] = h->drive[i].target_cnt;
            }
        }
    }
    assert_int_equal(h->bad_frames, 0);
    if (h->fw.sup.reaction == ENDLESS_FW_REACTION_COORDINATED) {
        assert_true(h->stop_cycles >= 300);
        assert_true(h->stop_ik_err_max_m < 1e-4);
        assert_int_equal(h->stop_limit_bad, 0);
        for (int i = 0; i < 12; i++) {
            assert_int_equal(h->drive[i].target_cnt, held[i]);
            assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
        }
    }
    free(h);
}

/* which fault gets which reaction (docs/safety.md): the reaction of the fault in h */
static void expect_reaction(const fwh_t *h, endless_fw_reaction_t want)
{
    assert_int_equal(h->fw.sup.reaction, want);
}

static void test_forces_infeasible(void **state)
{
    (void)state;
    fwh_t *h = ready();
    h->fw.motion.wrench[2] = -1e5; /* a load no distribution in [1, 100] N holds (the step's copy of
                                      the image's wrench) */
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_FORCES_INFEASIBLE, 2);
    assert_non_null(strstr(fwh_text(ev), "no force distribution"));
    h->fw.motion.wrench[2] = 0.0;
    after_fault(h);
}

static void test_nonfinite(void **state)
{
    (void)state;
    fwh_t *h = running();
    g_wp[1].pose[0] = NAN; /* the trajectory storage goes bad under the loop */
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_NONFINITE, 2);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    assert_int_equal(ev->state, ENDLESS_FW_STATE_FAULT);
    after_fault(h);
}

static void test_outside_maps(void **state)
{
    (void)state;
    fwh_t *h = ready();
    const double p[3] = {0.0, 0.0, 1.2};
    fwh_map_set(h, p, 0);
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_OUTSIDE_MAPS, 2);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_true(ev->value == (double)ENDLESS_IMAGE_POS_NOT_WORKSPACE);
    assert_non_null(strstr(fwh_text(ev), "outside the workspace map"));
    after_fault(h);
}

/* an image with a certified map (section 10): a cell the workspace map has but the certified
 * map lacks is refused like one outside the workspace map */
static void test_outside_certified(void **state)
{
    (void)state;
    fwh_t *h = ready();
    static uint8_t cert[sizeof h->ws_bits];
    memcpy(cert, h->ws_bits, sizeof cert);
    const double p[3] = {0.0, 0.0, 1.2};
    const endless_image_map_t *m = &h->img.workspace;
    uint32_t idx[3];
    for (int a = 0; a < 3; a++) {
        idx[a] = (uint32_t)floor((p[a] - m->origin_m[a]) / m->cell_m + 0.5);
    }
    const uint32_t b = idx[0] + FWH_MAP_N * (idx[1] + FWH_MAP_N * idx[2]);
    cert[b / 8] = (uint8_t)(cert[b / 8] & ~(1u << (b % 8)));
    h->img.certified = h->img.workspace;
    h->img.certified.bits = cert;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_OUTSIDE_MAPS, 2);
    assert_true(ev->value == (double)ENDLESS_IMAGE_POS_NOT_CERTIFIED);
    assert_non_null(strstr(fwh_text(ev), "outside the certified map"));
    h->img.certified.bits = NULL;
    after_fault(h);
}

static void test_cable_speed(void **state)
{
    (void)state;
    fwh_t *h = running();
    h->fw.motion.max_speed_mps[6] = 1e-4;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_CABLE_SPEED, 2);
    assert_int_equal(ev->cable, 6);
    assert_int_equal(ev->bus, 1);
    assert_int_equal(ev->node, 12);
    assert_true(ev->value > ev->limit && ev->limit == 1e-4);
    after_fault(h);
}

static void test_tracking(void **state)
{
    (void)state;
    fwh_t *h = running();
    h->drive[2].frozen = 1; /* the winch stops following */
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_TRACKING, 5000);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_true(ev->value > 0.01 && ev->limit == 0.01);
    after_fault(h);
}

static void test_drive_fault(void **state)
{
    (void)state;
    fwh_t *h = running();
    h->drive[9].cia = ENDLESS_CIA402_FAULT_REACTION_ACTIVE;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_DRIVE_FAULT, 3);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    assert_int_equal(ev->cable, 9);
    /* the event carries the statusword the drive reported: fault reaction active while its
     * winch decelerates, FAULT once it stands still */
    const endless_cia402_state_t s = endless_cia402_decode_statusword((uint16_t)ev->value);
    assert_true(s == ENDLESS_CIA402_FAULT || s == ENDLESS_CIA402_FAULT_REACTION_ACTIVE);
    after_fault(h);
}

static void test_drive_left_enabled(void **state)
{
    (void)state;
    fwh_t *h = ready();
    h->drive[1].cia = ENDLESS_CIA402_SWITCH_ON_DISABLED;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_DRIVE_STATE, 3);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    assert_int_equal(ev->cable, 1);
    after_fault(h);
}

static void test_emcy(void **state)
{
    (void)state;
    fwh_t *h = running();
    endless_canopen_emcy_t e = {0x2310, 0x03, {0, 0, 0, 0, 0}}; /* over-current */
    h->inject[0].bus = 2;
    endless_canopen_encode_emcy(h->img.winch[8].node, &e, &h->inject[0].frame);
    h->n_inject = 1;
    fwh_step(h, 0);
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_EMCY, 0);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    assert_int_equal(ev->cable, 8);
    assert_true(ev->value == (double)0x2310);
    assert_non_null(strstr(fwh_text(ev), "0x2310"));
    after_fault(h);
}

static void test_emcy_cleared_is_not_a_fault(void **state)
{
    (void)state;
    fwh_t *h = ready();
    endless_canopen_emcy_t e = {0x0000, 0x00, {0, 0, 0, 0, 0}};
    h->inject[0].bus = 0;
    endless_canopen_encode_emcy(h->img.winch[0].node, &e, &h->inject[0].frame);
    h->n_inject = 1;
    fwh_step(h, 0);
    assert_true(fwh_event(h, ENDLESS_FW_EV_EMCY_CLEARED) >= 0);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    free(h);
}

static void test_heartbeat_timeout(void **state)
{
    (void)state;
    fwh_t *h = ready();
    /* the drive's heartbeat producer stops (its TPDOs go on, so this is the heartbeat
     * monitor's alone); its last heartbeat went out at hb_next - 50 ms */
    h->drive[11].hb_stop = 1;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT, 200);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    assert_int_equal(ev->cable, 11);
    assert_true(ev->limit == 100.0);
    /* detected within its configured time: in the first step more than the timeout after the
     * step that received the last heartbeat */
    const uint64_t last_hb = h->fw.drives.drive[11].hb_last_us;
    const uint64_t detected = h->now_us - h->fw.period_us;
    assert_true(detected - last_hb > 100000u);
    assert_true(detected - last_hb <= 100000u + h->fw.period_us);
    after_fault(h);
}

static void error_frame(fwh_t *h, uint8_t bus, uint32_t cls);

/* Issue 16, finding 6: a drive's stale feedback was not detected. Cable 4's TPDO stopped
 * (its heartbeats kept arriving) and the firmware stayed READY for 10 s, holding the pose
 * from a length it no longer measured. Now: a fault within params.tpdo_max_age_cycles (10)
 * cycles after the last TPDO, naming the drive; and a drive that goes silent altogether is
 * caught the same way, long before its heartbeat times out. */
static void test_stale_feedback(void **state)
{
    (void)state;
    fwh_t *h = ready();
    h->drive[3].late_tpdo_us = 20000000u; /* TPDOs held back for 20 s: none arrives */
    const int64_t c0 = h->fw.cycle;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_FEEDBACK_STALE, 20);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_int_equal(ev->cable, 3);
    assert_true(ev->value == 11.0 && ev->limit == 10.0);
    assert_true(h->fw.cycle - c0 <= 12);
    assert_non_null(strstr(fwh_text(ev), "cable 4: no TPDO from node"));
    after_fault(h);

    h = ready();
    h->drive[7].silent = 1;
    ev = expect_fault(h, ENDLESS_FW_EV_FEEDBACK_STALE, 20);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_int_equal(ev->cable, 7);
    after_fault(h);
}

/* Issue 16, finding 10: every error-frame class counted toward the storm (11 arbitration-lost
 * frames in 220 ms gave fault 109) and every non-zero EMCY was a fault, warnings included.
 * Now lost arbitration does not count and an EMCY with an empty error register is a warning
 * event; a real error still faults. */
static void test_error_classes(void **state)
{
    (void)state;
    fwh_t *h = ready();
    for (int k = 0; k < 11; k++) {
        error_frame(h, 1, ENDLESS_CAN_ERR_LOSTARB);
        for (int s = 0; s < 10; s++) { /* 20 ms apart: 11 within 220 ms */
            fwh_step(h, 0);
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(h->out.telemetry.can_error_frames, 11);

    /* an over-temperature warning with an empty error register: an event, still READY */
    endless_canopen_emcy_t e;
    memset(&e, 0, sizeof e);
    e.error_code = 0x4210;
    e.error_register = 0x00;
    h->inject[0].bus = h->drive[5].bus;
    endless_canopen_encode_emcy(h->drive[5].node, &e, &h->inject[0].frame);
    h->n_inject = 1;
    fwh_step(h, 0);
    const int k = fwh_event(h, ENDLESS_FW_EV_EMCY_WARNING);
    assert_true(k >= 0);
    assert_int_equal(h->out.events[k].severity, ENDLESS_FW_SEV_WARNING);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    /* the same code with the error register's generic bit: a fault */
    e.error_register = 0x09;
    h->inject[0].bus = h->drive[5].bus;
    endless_canopen_encode_emcy(h->drive[5].node, &e, &h->inject[0].frame);
    h->n_inject = 1;
    fwh_step(h, 0);
    expect_fault(h, ENDLESS_FW_EV_EMCY, 0);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    after_fault(h);
}

static void test_heartbeat_in_time_is_fine(void **state)
{
    (void)state;
    fwh_t *h = ready();
    for (int s = 0; s < 1000; s++) { /* 2 s of 50 ms heartbeats */
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    free(h);
}

static void error_frame(fwh_t *h, uint8_t bus, uint32_t cls)
{
    h->inject[h->n_inject].bus = bus;
    memset(&h->inject[h->n_inject].frame, 0, sizeof h->inject[0].frame);
    h->inject[h->n_inject].frame.id = cls;
    h->inject[h->n_inject].frame.flags = ENDLESS_CAN_FLAG_ERR;
    h->inject[h->n_inject].frame.len = 8;
    h->n_inject++;
}

static void test_bus_off(void **state)
{
    (void)state;
    fwh_t *h = running();
    error_frame(h, 1, ENDLESS_CAN_ERR_BUSOFF);
    fwh_step(h, 0);
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_BUS_OFF, 0);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_int_equal(ev->bus, 1);
    assert_non_null(strstr(fwh_text(ev), "can1"));
    after_fault(h);
}

/* bus-off recovery with restart (docs/safety.md): bus 1 goes bus-off while running (the
 * harness passes no frame on it either way) -> fault 108 and one restart request to the port;
 * cut off, its drives react by themselves (their heartbeat consumer, 0x6007), and the master
 * sees their heartbeats stop. The restart frame brings the bus back: event 9; nothing moves
 * by itself; the fault reset probes bus 1's drives again (statusword read before anything is
 * reset), configures and enables them, READY holds, and only START moves the platform. */
static void test_bus_off_recovery(void **state)
{
    (void)state;
    fwh_t *h = running();
    h->bus_down[1] = 1;
    error_frame(h, 1, ENDLESS_CAN_ERR_BUSOFF | ENDLESS_CAN_ERR_CRTL);
    fwh_step(h, 0);
    assert_true(fwh_event(h, ENDLESS_FW_EV_BUS_OFF) >= 0);
    assert_int_equal(h->out.bus_restart, 1u << 1);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    error_frame(h, 1, ENDLESS_CAN_ERR_BUSOFF); /* the controller repeats it: asked once */
    fwh_step(h, 0);
    assert_int_equal(h->out.bus_restart, 0u);
    int hb_lost = 0;
    for (int s = 0; s < 150; s++) { /* 300 ms until the controller's restart */
        fwh_step(h, 0);
        assert_int_equal(h->out.bus_restart, 0u);
        hb_lost += fwh_event(h, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT) >= 0;
    }
    assert_true(hb_lost >= 1);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP); /* communication lost: no choice left */
    for (int i = 4; i < 8; i++) { /* bus 1: stopped by their own communication-loss reaction */
        assert_int_not_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    h->bus_down[1] = 0;
    error_frame(h, 1, ENDLESS_CAN_ERR_RESTARTED);
    fwh_step(h, 0);
    const int e = fwh_event(h, ENDLESS_FW_EV_BUS_RESTARTED);
    assert_true(e >= 0);
    assert_int_equal(h->out.events[e].bus, 1);
    assert_int_equal(h->out.events[e].severity, ENDLESS_FW_SEV_INFO);
    assert_non_null(strstr(fwh_text(&h->out.events[e]), "can1"));
    for (int s = 0; s < 200; s++) { /* the bus is back: still FAULT, no motion by itself */
        fwh_step(h, 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
    }
    const double t_stop = h->fw.motion.t_traj_s;
    fwh_step(h, ENDLESS_FW_CMD_FAULT_RESET);
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_INIT);
    int probes[12] = {0};
    for (int s = 0; s < 2000 && h->fw.sup.state != ENDLESS_FW_STATE_READY; s++) {
        if (s > 0) {
            fwh_step(h, 0);
        }
        assert_int_not_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
        for (uint32_t k = 0; k < h->out.n_tx; k++) {
            const endless_can_frame_t *f = &h->out.tx[k].frame;
            if ((f->id & 0x780u) == 0x600u && f->data[0] == 0x40u && f->data[1] == 0x41u &&
                f->data[2] == 0x60u) {
                const int i = endless_fw_drives_find(&h->fw.drives, h->out.tx[k].bus,
                                                     (uint8_t)(f->id & 0x7Fu));
                assert_true(i >= 0);
                probes[i]++;
            }
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(probes[i] > 0, h->drive[i].bus == 1); /* only bus 1's drives */
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    for (int k = 0; k < 200; k++) { /* held: READY, the trajectory where it stopped */
        fwh_step(h, 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    }
    assert_true(h->fw.motion.t_traj_s == t_stop);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 2000));
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

static void test_error_storm(void **state)
{
    (void)state;
    fwh_t *h = ready();
    /* 10 error frames within the 1 s window are tolerated ... */
    for (int k = 0; k < 10; k++) {
        error_frame(h, 2, ENDLESS_CAN_ERR_PROT);
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(h->out.telemetry.can_error_frames, 10);
    /* ... the 11th is a storm */
    error_frame(h, 2, ENDLESS_CAN_ERR_PROT);
    fwh_step(h, 0);
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_ERROR_FRAMES, 0);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_int_equal(ev->bus, 2);
    assert_true(ev->value == 11.0 && ev->limit == 10.0);
    after_fault(h);

    /* spread over more than the window: no storm */
    h = ready();
    for (int k = 0; k < 30; k++) {
        error_frame(h, 0, ENDLESS_CAN_ERR_PROT);
        for (int s = 0; s < 60; s++) { /* 120 ms apart: at most 9 per second */
            fwh_step(h, 0);
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    free(h);
}

static void test_overruns(void **state)
{
    (void)state;
    fwh_t *h = ready();
    /* an overrun now and then (one per 300 cycles) is tolerated */
    for (int k = 0; k < 10; k++) {
        h->overruns++;
        for (int s = 0; s < 300; s++) {
            fwh_step(h, 0);
        }
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    assert_int_equal(h->out.telemetry.overruns, 10);
    /* five within a second (500 cycles) are not: one more than a second after the last ... */
    for (int s = 0; s < 600; s++) {
        fwh_step(h, 0);
    }
    for (int k = 0; k < 4; k++) {
        h->overruns++;
        fwh_step(h, 0);
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    h->overruns++;
    fwh_step(h, 0);
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_OVERRUNS, 0);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_true(ev->limit == 5.0);
    after_fault(h);
}

static void test_rpdo_gate(void **state)
{
    (void)state;
    fwh_t *h = running();
    /* a length the gate must refuse (the winch range shrinks under the running loop) */
    h->fw.drives.drive[4].winch.max_length_m = 0.5;
    const endless_fw_event_t *ev = expect_fault_n(h, ENDLESS_FW_EV_RPDO_REFUSED, 2, 11);
    expect_reaction(h, ENDLESS_FW_REACTION_QUICK_STOP);
    assert_int_equal(ev->cable, 4);
    /* the other drives got their quick stop in the same step; drive 4's last target is now out
     * of its range too, so it gets nothing rather than a refused value */
    after_fault(h);
}

/* garbage on the bus (random ids, lengths, flags and bytes, among them EMCY, heartbeats, SDO
 * answers and TPDOs of our nodes with random contents) while running: whatever state it
 * leads to, no frame the step sends is out of range, and too many frames are counted */
static void test_garbage_frames(void **state)
{
    (void)state;
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 7);
    for (int round = 0; round < 20; round++) {
        fwh_t *h = running();
        for (int s = 0; s < 200; s++) {
            const int n = (int)endless_test_rng_uniform(&rng, 0.0, 16.0);
            for (int k = 0; k < n && h->n_inject < 16; k++) {
                endless_fw_frame_t *f = &h->inject[h->n_inject++];
                memset(f, 0, sizeof *f);
                f->bus =
                    (uint8_t)endless_test_rng_uniform(&rng, 0.0, 4.0); /* bus 3 does not exist */
                const double pick = endless_test_rng_uniform(&rng, 0.0, 1.0);
                if (pick < 0.5) { /* an id of one of our nodes */
                    f->frame.id = 0x080u +
                                  0x080u * (uint32_t)endless_test_rng_uniform(&rng, 0.0, 14.0) +
                                  (uint32_t)endless_test_rng_uniform(&rng, 9.0, 15.0);
                } else {
                    f->frame.id = (uint32_t)endless_test_rng_uniform(&rng, 0.0, 4096.0);
                }
                f->frame.len = (uint8_t)endless_test_rng_uniform(&rng, 0.0, 65.0);
                const double fl = endless_test_rng_uniform(&rng, 0.0, 1.0);
                f->frame.flags = fl < 0.7 ? 0u : (uint8_t)endless_test_rng_uniform(&rng, 0.0, 16.0);
                for (int b = 0; b < ENDLESS_CAN_MAX_DLEN; b++) {
                    f->frame.data[b] = (uint8_t)endless_test_rng_uniform(&rng, 0.0, 256.0);
                }
            }
            fwh_step(h, 0);
            assert_true(h->out.n_tx <= ENDLESS_FW_MAX_TX);
            if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT &&
                h->fw.sup.reaction == ENDLESS_FW_REACTION_QUICK_STOP) {
                assert_int_equal(fwh_count_rpdo(h, ENDLESS_CIA402_CW_ENABLE_OPERATION), 0);
            }
        }
        assert_int_equal(h->bad_frames, 0);
        free(h);
    }
    /* more frames than a step takes */
    fwh_t *h = ready();
    endless_fw_frame_t *many = calloc(ENDLESS_FW_MAX_RX + 10, sizeof *many);
    assert_non_null(many);
    for (int k = 0; k < ENDLESS_FW_MAX_RX + 10; k++) {
        many[k].frame.id = 0x7FF;
    }
    endless_fw_input_t in = {h->now_us, many, ENDLESS_FW_MAX_RX + 10, 0, 0};
    assert_int_equal(endless_fw_step(&h->fw, &in, &h->out), ENDLESS_OK);
    const int e = fwh_event(h, ENDLESS_FW_EV_RX_DROPPED);
    assert_true(e >= 0);
    assert_true(h->out.events[e].value == 10.0);
    free(many);
    free(h);
}

/* issue 16 finding 7: the measured-force monitor. Torque actual (0x6077) was reported only;
 * a slack or overloaded cable went unnoticed while the commanded forces were fine. Now: the
 * cable's force from its torque actual, filtered; below f_min - slack margin or above
 * f_max + overload margin is fault 120, and a coordinated stop. */
static void test_force_monitor(void **state)
{
    (void)state;
    /* slack: cable 5 carries nothing (its drive reports no torque) */
    fwh_t *h = running();
    h->drive[5].load_given = 1;
    h->drive[5].load_n = 0.0;
    const endless_fw_event_t *ev = expect_fault(h, ENDLESS_FW_EV_FORCE_MEASURED, 200);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_int_equal(ev->cable, 5);
    assert_int_equal(ev->detail, 0);
    assert_true(ev->value < ev->limit && fabs(ev->limit - 0.5) < 1e-9); /* f_min / 2 */
    assert_non_null(strstr(fwh_text(ev), "slack"));
    after_fault(h);

    /* overload, with the margins of the robot file: 150 N on cable 2 (f_max 100 N, margin 10
     * N); a rated torque of 1 N m measures up to 200 N */
    h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    for (int i = 0; i < 12; i++) {
        h->img.winch[i].rated_torque_nm = 1.0;
        h->img.force_monitor[i].given = 1;
        h->img.force_monitor[i].slack_margin_n = 0.5;
        h->img.force_monitor[i].overload_margin_n = 10.0;
        h->img.force_monitor[i].filter_ms = 10.0;
    }
    assert_int_equal(endless_fw_init(&h->fw, &h->img, &h->params, NULL), ENDLESS_OK);
    assert_true(fwh_ready(h));
    for (int s = 0; s < 100; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
    h->drive[2].load_given = 1;
    h->drive[2].load_n = 150.0;
    ev = expect_fault(h, ENDLESS_FW_EV_FORCE_MEASURED, 200);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    assert_int_equal(ev->cable, 2);
    assert_int_equal(ev->detail, ENDLESS_FW_DETAIL_FORCE_OVERLOAD);
    assert_true(ev->value > 110.0 && fabs(ev->limit - 110.0) < 1e-9);
    assert_non_null(strstr(fwh_text(ev), "overload"));
    after_fault(h);
}

/* issue 16 finding 1 at speed: a stall (fault 110) mid-way through a fast yaw turn (a full
 * turn in 7 s). Before, every drive got a quick stop on its own ramp; now the platform
 * decelerates along its path within the winches' limits, every cycle the IK of one pose,
 * and holds with the drives enabled (after_fault's frame checks) */
static void test_coordinated_stop_at_speed(void **state)
{
    (void)state;
    fwh_t *h = ready();
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 7.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 100));
    for (int s = 0; s < 1000; s++) {
        fwh_step(h, 0);
    }
    assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_RUNNING);
    double vmax = 0.0;
    for (int i = 0; i < 12; i++) {
        vmax = fmax(vmax, fabs(h->fw.motion.speed_cmd[i]));
    }
    h->overruns += 1000;
    expect_fault(h, ENDLESS_FW_EV_OVERRUNS, 2);
    expect_reaction(h, ENDLESS_FW_REACTION_COORDINATED);
    print_message("stop from %.3f m/s cable speed in %.3f s\n", vmax, h->fw.motion.stop.duration_s);
    assert_true(vmax > 0.05);
    assert_true(h->fw.motion.stop.duration_s > 0.01);
    for (int s = 0; s < 200; s++) {
        fwh_step(h, 0);
    }
    /* a fault reset from the held stop: the drives never left OPERATION ENABLED, READY at the
     * measured pose without a jump (no fault), then START resumes */
    fwh_step(h, ENDLESS_FW_CMD_FAULT_RESET);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_READY, 100));
    for (int i = 0; i < 12; i++) {
        assert_int_equal(h->drive[i].cia, ENDLESS_CIA402_OPERATION_ENABLED);
    }
    fwh_step(h, ENDLESS_FW_CMD_START);
    assert_true(fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, 200));
    assert_int_equal(h->bad_frames, 0);
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_forces_infeasible),
        cmocka_unit_test(test_nonfinite),
        cmocka_unit_test(test_outside_maps),
        cmocka_unit_test(test_outside_certified),
        cmocka_unit_test(test_cable_speed),
        cmocka_unit_test(test_tracking),
        cmocka_unit_test(test_drive_fault),
        cmocka_unit_test(test_drive_left_enabled),
        cmocka_unit_test(test_emcy),
        cmocka_unit_test(test_emcy_cleared_is_not_a_fault),
        cmocka_unit_test(test_heartbeat_timeout),
        cmocka_unit_test(test_heartbeat_in_time_is_fine),
        cmocka_unit_test(test_bus_off),
        cmocka_unit_test(test_bus_off_recovery),
        cmocka_unit_test(test_error_storm),
        cmocka_unit_test(test_stale_feedback),
        cmocka_unit_test(test_force_monitor),
        cmocka_unit_test(test_coordinated_stop_at_speed),
        cmocka_unit_test(test_error_classes),
        cmocka_unit_test(test_overruns),
        cmocka_unit_test(test_rpdo_gate),
        cmocka_unit_test(test_garbage_frames),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
