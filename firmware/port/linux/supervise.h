/* What endless-fw commands the control step and when it stops: the supervisor of the loop.
 * Pure (no clock, no I/O): the loop passes the elapsed time, the signals that arrived and each
 * step's output; tests feed it synthetic outputs.
 *
 * Rules:
 *   - START once on entering READY: after the first enable and after every fault reset (the
 *     step never moves by itself; START resumes a trajectory a fault interrupted);
 *   - FAULT_RESET only for a SIGUSR1 that arrives while the step is in FAULT (one arriving in
 *     another state is dropped, never kept for a later fault);
 *   - QUIT (controlled stop: slow down, shut the drives down, NMT pre-operational) when
 *     SIGINT/SIGTERM arrived, the run lasted --duration, the trajectory is done, the START
 *     pre-check refused the trajectory, or a fault occurred (unless hold_on_fault: then stay
 *     in FAULT until a fault reset (SIGUSR1) or a signal);
 *   - the loop ends when the step reports done (STOPPED), or when STOPPED did not come within
 *     stop_limit_s of the QUIT (exit 4, "stop timeout").
 * Exit codes: 0 completed or stopped on request, 3 trajectory refused, 4 fault or stop
 * timeout (a fault followed by a successful fault reset counts as recovered). */
#ifndef ENDLESS_PORT_SUPERVISE_H
#define ENDLESS_PORT_SUPERVISE_H

#include <stdint.h>

#include "endless/fw/step.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_SUP_EXIT_DONE 0
#define ENDLESS_SUP_EXIT_REFUSED 3
#define ENDLESS_SUP_EXIT_FAULT 4

typedef struct {
    /* configuration */
    int hold_on_fault;
    double duration_s;            /* 0: no limit */
    double stop_limit_s;          /* QUIT -> STOPPED must take at most this */
    const char *const *bus_names; /* the image's bus names for event texts (may be NULL) */
    uint8_t n_buses;
    /* state */
    int quit_sent;
    int start_pending;
    int fault_seen;
    uint32_t next_cmd; /* decided from a step's events, sent with the next step */
    int64_t quit_at_ns;
    endless_fw_state_t last_state;
    int exit_code;
    char reason[128];
} endless_port_sup_t;

/* Start state: INIT, exit 0, reason "completed". */
void endless_port_sup_init(endless_port_sup_t *s, int hold_on_fault, double duration_s,
                           double stop_limit_s);

/* Commands for the next step. elapsed_ns: time since the loop started; signal: SIGINT or
 * SIGTERM number if one arrived (0 otherwise); *fault_reset: 1 when SIGUSR1 asked for a fault
 * reset: always consumed (set to 0), sent only in FAULT (a request outside FAULT is dropped,
 * never kept for a later fault). Returns ENDLESS_FW_CMD_* bits. */
uint32_t endless_port_sup_commands(endless_port_sup_t *s, int64_t elapsed_ns, int signal,
                                   int *fault_reset);

/* After a step: look at its events and state. Returns 1 when the loop must end now (out->done,
 * or the stop timeout: exit code 4), 0 to go on. */
int endless_port_sup_after(endless_port_sup_t *s, const endless_fw_output_t *out,
                           int64_t elapsed_ns);

/* The port's own end of a run (calibration written, or refused): QUIT with this reason and
 * exit code (ENDLESS_SUP_EXIT_*) unless a quit is already under way. */
void endless_port_sup_quit(endless_port_sup_t *s, int64_t elapsed_ns, const char *reason,
                           int exit_code);

/* The loop's next deadline after a cycle whose work ended at end_ns (CLOCK_MONOTONIC):
 * deadline + period, or, when the work overran it, the first deadline after end_ns. Every
 * period skipped counts one overrun into *overruns (a stall of 800 ms at 500 Hz is 400
 * overruns, which the step's overrun monitor faults on; one per late wake-up hid it).
 * Returns the new deadline. Pure. */
int64_t endless_port_next_deadline(int64_t deadline_ns, int64_t end_ns, int64_t period_ns,
                                   uint64_t *overruns);

#ifdef __cplusplus
}
#endif

#endif
