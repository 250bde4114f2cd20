/* The supervisor of endless-fw's loop (firmware/port/linux/supervise.h) on synthetic step
 * outputs: START on entering READY, QUIT on the trajectory's end, a signal, --duration, a
 * refusal or a fault (or FAULT held until a fault reset with --hold-on-fault), the stop
 * timeout, and the exit codes and reasons. */
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "supervise.h"

#define MS 1000000LL

static endless_fw_output_t out;

static void step_out(endless_fw_state_t state)
{
    memset(&out, 0, sizeof out);
    out.telemetry.state = (int8_t)state;
    out.done = state == ENDLESS_FW_STATE_STOPPED;
}

static void add_event(int code, int severity, const char *text)
{
    (void)text; /* what the event is about; its text comes from the table (endless_fw_event_text) */
    endless_fw_event_t *e = &out.events[out.n_events++];
    memset(e, 0, sizeof *e);
    e->code = (int16_t)code;
    e->severity = (int8_t)severity;
    e->cable = 2;
    e->bus = 1;
    e->node = 3;
    if (code == ENDLESS_FW_EV_HEARTBEAT_TIMEOUT) {
        e->value = 120.0;
    } else if (code == ENDLESS_FW_EV_TRAJ_REFUSED) {
        e->detail = ENDLESS_FW_DETAIL_REFUSED_SPEED;
        e->aux[0] = 12;
        e->value = 0.024;
        e->aux[1] = 0.6;
        e->limit = 0.5;
    }
}

/* INIT -> READY -> RUNNING; returns the commands seen on the way */
static uint32_t bring_up(endless_port_sup_t *s, int64_t *t)
{
    uint32_t seen = 0;
    int fr = 0;
    const endless_fw_state_t path[] = {ENDLESS_FW_STATE_INIT,     ENDLESS_FW_STATE_PREOP,
                                       ENDLESS_FW_STATE_ENABLING, ENDLESS_FW_STATE_READY,
                                       ENDLESS_FW_STATE_READY,    ENDLESS_FW_STATE_RUNNING};
    for (size_t i = 0; i < sizeof path / sizeof path[0]; ++i) {
        seen |= endless_port_sup_commands(s, *t, 0, &fr);
        step_out(path[i]);
        assert_int_equal(endless_port_sup_after(s, &out, *t), 0);
        *t += 10 * MS;
    }
    return seen;
}

static void test_nominal(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 0, 0.0, 5.5);
    int64_t t = 0;
    int fr = 0;
    /* START exactly once, in the cycle after READY appeared */
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0);
    step_out(ENDLESS_FW_STATE_READY);
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_START);
    step_out(ENDLESS_FW_STATE_READY); /* the pre-check runs */
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0);
    step_out(ENDLESS_FW_STATE_RUNNING);
    endless_port_sup_after(&s, &out, t);
    /* the end of the trajectory: QUIT with the next step; the READY that follows gets no START */
    step_out(ENDLESS_FW_STATE_READY);
    add_event(ENDLESS_FW_EV_TRAJ_DONE, ENDLESS_FW_SEV_INFO, "trajectory done");
    assert_int_equal(endless_port_sup_after(&s, &out, t), 0);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_QUIT);
    step_out(ENDLESS_FW_STATE_STOPPING);
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0); /* no second QUIT, no START */
    step_out(ENDLESS_FW_STATE_STOPPED);
    assert_int_equal(endless_port_sup_after(&s, &out, t), 1);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_DONE);
    assert_string_equal(s.reason, "completed");
}

static void test_signal_and_duration(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 0, 0.0, 5.5);
    int64_t t = 0;
    int fr = 0;
    assert_true(bring_up(&s, &t) & ENDLESS_FW_CMD_START);
    /* SIGTERM: QUIT in the same cycle */
    assert_int_equal(endless_port_sup_commands(&s, t, SIGTERM, &fr), ENDLESS_FW_CMD_QUIT);
    assert_string_equal(s.reason, "signal SIGTERM");
    assert_int_equal(endless_port_sup_commands(&s, t, SIGTERM, &fr), 0); /* once */
    step_out(ENDLESS_FW_STATE_STOPPED);
    assert_int_equal(endless_port_sup_after(&s, &out, t), 1);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_DONE);

    endless_port_sup_init(&s, 0, 2.0, 5.5);
    t = 0;
    bring_up(&s, &t);
    assert_int_equal(endless_port_sup_commands(&s, 1999 * MS, 0, &fr), 0);
    assert_int_equal(endless_port_sup_commands(&s, 2000 * MS, 0, &fr), ENDLESS_FW_CMD_QUIT);
    assert_string_equal(s.reason, "duration");
    /* a signal arriving during a signal-less quit does not send QUIT twice */
    assert_int_equal(endless_port_sup_commands(&s, 2010 * MS, SIGINT, &fr), 0);
    assert_string_equal(s.reason, "duration");
}

static void test_fault_stops(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 0, 0.0, 5.5);
    int64_t t = 0;
    int fr = 1; /* a fault reset asked for before any fault is dropped (issue 16, finding 5) */
    bring_up(&s, &t);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0);
    assert_int_equal(fr, 0);
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_HEARTBEAT_TIMEOUT, ENDLESS_FW_SEV_FAULT,
              "heartbeat of node 3 on bus 1 lost");
    add_event(ENDLESS_FW_EV_STATE, ENDLESS_FW_SEV_INFO, "RUNNING -> FAULT");
    assert_int_equal(endless_port_sup_after(&s, &out, t), 0);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_FAULT);
    assert_string_equal(s.reason, "fault: cable 3: no heartbeat from node 3 for 120.0 ms");
    /* QUIT next; no fault reset without --hold-on-fault */
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_QUIT);
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_EMCY, ENDLESS_FW_SEV_FAULT, "a second fault");
    endless_port_sup_after(&s, &out, t);
    assert_string_equal(
        s.reason,
        "fault: cable 3: no heartbeat from node 3 for 120.0 ms"); /* the first cause stays */
    step_out(ENDLESS_FW_STATE_STOPPED);
    assert_int_equal(endless_port_sup_after(&s, &out, t), 1);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_FAULT);
}

static void test_hold_on_fault_and_resume(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 1, 0.0, 5.5);
    int64_t t = 0;
    int fr = 0;
    bring_up(&s, &t);
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_TRACKING, ENDLESS_FW_SEV_FAULT, "tracking error 0.02 m");
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_FAULT);
    /* held: no QUIT, however long */
    for (int i = 0; i < 100; ++i) {
        assert_int_equal(endless_port_sup_commands(&s, t + i * 1000 * MS, 0, &fr), 0);
        step_out(ENDLESS_FW_STATE_FAULT);
        assert_int_equal(endless_port_sup_after(&s, &out, t + i * 1000 * MS), 0);
    }
    /* SIGUSR1: one FAULT_RESET, the request consumed */
    fr = 1;
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_FAULT_RESET);
    assert_int_equal(fr, 0);
    step_out(ENDLESS_FW_STATE_ENABLING);
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_DONE); /* recovered */
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0);
    step_out(ENDLESS_FW_STATE_READY);
    endless_port_sup_after(&s, &out, t);
    /* the fault came while RUNNING: START resumes it (the step never moves by itself) */
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_START);
    step_out(ENDLESS_FW_STATE_RUNNING);
    endless_port_sup_after(&s, &out, t);
    /* interrupted again while RUNNING, then a second fault while re-enabling: one START
     * once READY comes */
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_EMCY, ENDLESS_FW_SEV_FAULT, "EMCY 0x5530 from node 4");
    endless_port_sup_after(&s, &out, t);
    fr = 1;
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_FAULT_RESET);
    step_out(ENDLESS_FW_STATE_ENABLING);
    endless_port_sup_after(&s, &out, t);
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_ENABLE_TIMEOUT, ENDLESS_FW_SEV_FAULT, "node 4 did not enable");
    endless_port_sup_after(&s, &out, t);
    fr = 1;
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_FAULT_RESET);
    step_out(ENDLESS_FW_STATE_ENABLING);
    endless_port_sup_after(&s, &out, t);
    step_out(ENDLESS_FW_STATE_READY);
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_START);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_DONE);
    /* a signal in a held FAULT quits with the fault's exit code */
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_EMCY, ENDLESS_FW_SEV_FAULT, "EMCY 0x2310 from node 2");
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(endless_port_sup_commands(&s, t, SIGINT, &fr), ENDLESS_FW_CMD_QUIT);
    step_out(ENDLESS_FW_STATE_STOPPED);
    assert_int_equal(endless_port_sup_after(&s, &out, t), 1);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_FAULT);
    assert_string_equal(s.reason, "signal SIGINT");
}

/* Issue 16, finding 5: a SIGUSR1 sent at any time stayed latched and reset a later fault by
 * itself (SIGUSR1 during RUNNING, fault at cycle 900, FAULT_RESET at cycle 901). Now a request
 * outside FAULT is dropped: the later fault stays until a new SIGUSR1. */
static void test_reset_not_latched(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 1, 0.0, 5.5);
    int64_t t = 0;
    int fr = 0;
    bring_up(&s, &t);
    fr = 1; /* SIGUSR1 while RUNNING */
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr) & ENDLESS_FW_CMD_FAULT_RESET, 0u);
    assert_int_equal(fr, 0); /* dropped, not kept */
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_TRACKING, ENDLESS_FW_SEV_FAULT, "tracking error 0.02 m");
    endless_port_sup_after(&s, &out, t);
    for (int i = 0; i < 10; ++i) {
        assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), 0);
        step_out(ENDLESS_FW_STATE_FAULT);
        endless_port_sup_after(&s, &out, t);
    }
    fr = 1; /* a new SIGUSR1, in FAULT: now the reset */
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_FAULT_RESET);
}

/* A fault before the trajectory ever ran (boot or enable): after the fault reset, READY gets
 * the START the first READY would have had. */
static void test_fault_before_running(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 1, 0.0, 5.5);
    int64_t t = 0;
    int fr = 0;
    endless_port_sup_commands(&s, t, 0, &fr);
    step_out(ENDLESS_FW_STATE_ENABLING);
    endless_port_sup_after(&s, &out, t);
    step_out(ENDLESS_FW_STATE_FAULT);
    add_event(ENDLESS_FW_EV_ENABLE_TIMEOUT, ENDLESS_FW_SEV_FAULT, "node 4 did not enable");
    endless_port_sup_after(&s, &out, t);
    fr = 1;
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_FAULT_RESET);
    step_out(ENDLESS_FW_STATE_ENABLING);
    endless_port_sup_after(&s, &out, t);
    step_out(ENDLESS_FW_STATE_READY);
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_START);
}

static void test_refused_and_stop_timeout(void **state)
{
    (void)state;
    endless_port_sup_t s;
    endless_port_sup_init(&s, 0, 0.0, 5.5);
    int64_t t = 0;
    int fr = 0;
    bring_up(&s, &t);
    step_out(ENDLESS_FW_STATE_READY);
    add_event(ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_SEV_WARNING,
              "sample 12 at t=0.024 s: cable 3 speed");
    endless_port_sup_after(&s, &out, t);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_REFUSED);
    assert_string_equal(
        s.reason,
        "trajectory refused: sample 12 at t=0.024 s: cable 3 speed 0.6000 m/s above 0.5000 m/s");
    assert_int_equal(endless_port_sup_commands(&s, t, 0, &fr), ENDLESS_FW_CMD_QUIT);
    /* STOPPED never comes: the loop ends 5.5 s after the QUIT with exit 4 */
    step_out(ENDLESS_FW_STATE_STOPPING);
    assert_int_equal(endless_port_sup_after(&s, &out, t + 5500 * MS), 0);
    assert_int_equal(endless_port_sup_after(&s, &out, t + 5501 * MS), 1);
    assert_int_equal(s.exit_code, ENDLESS_SUP_EXIT_FAULT);
    assert_non_null(strstr(s.reason, "stop timeout"));
}

/* Issue 16, finding 9: an 800 ms stall while RUNNING stayed RUNNING, since one overrun was
 * counted per late wake-up however many periods passed. Now each missed period counts: 400
 * at 500 Hz, and the step's overrun monitor (5 within a second) faults on them. */
static void test_missed_periods(void **state)
{
    (void)state;
    const int64_t p = 2 * MS;
    uint64_t n = 0;
    /* on time: the next period, nothing counted */
    assert_true(endless_port_next_deadline(10 * p, 10 * p + p / 2, p, &n) == 11 * p);
    assert_true(endless_port_next_deadline(10 * p, 11 * p, p, &n) == 11 * p);
    assert_int_equal(n, 0);
    /* one period overrun by a little: one */
    assert_true(endless_port_next_deadline(10 * p, 11 * p + 1, p, &n) == 12 * p);
    assert_int_equal(n, 1);
    /* a stall of 800 ms: 400 periods */
    n = 0;
    const int64_t d = endless_port_next_deadline(10 * p, 10 * p + 800 * MS, p, &n);
    assert_int_equal(n, 400);
    assert_true(d == 10 * p + 800 * MS + p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nominal),
        cmocka_unit_test(test_signal_and_duration),
        cmocka_unit_test(test_fault_stops),
        cmocka_unit_test(test_hold_on_fault_and_resume),
        cmocka_unit_test(test_reset_not_latched),
        cmocka_unit_test(test_missed_periods),
        cmocka_unit_test(test_fault_before_running),
        cmocka_unit_test(test_refused_and_stop_timeout),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
