/* The loop's supervisor (supervise.h). */
#include "supervise.h"

#include <signal.h>
#include <stdio.h>
#include <string.h>

void endless_port_sup_init(endless_port_sup_t *s, int hold_on_fault, double duration_s,
                           double stop_limit_s)
{
    memset(s, 0, sizeof *s);
    s->hold_on_fault = hold_on_fault;
    s->duration_s = duration_s;
    s->stop_limit_s = stop_limit_s;
    s->last_state = ENDLESS_FW_STATE_INIT;
    s->exit_code = ENDLESS_SUP_EXIT_DONE;
    snprintf(s->reason, sizeof s->reason, "completed");
}

static void quit(endless_port_sup_t *s, int64_t now_ns)
{
    s->next_cmd |= ENDLESS_FW_CMD_QUIT;
    s->quit_sent = 1;
    s->quit_at_ns = now_ns;
}

uint32_t endless_port_sup_commands(endless_port_sup_t *s, int64_t elapsed_ns, int signal,
                                   int *fault_reset)
{
    if (!s->quit_sent) {
        if (signal != 0) {
            snprintf(s->reason, sizeof s->reason, "signal %s",
                     signal == SIGINT ? "SIGINT" : (signal == SIGTERM ? "SIGTERM" : "other"));
            quit(s, elapsed_ns);
        } else if (s->duration_s > 0.0 && (double)elapsed_ns * 1e-9 >= s->duration_s) {
            snprintf(s->reason, sizeof s->reason, "duration");
            quit(s, elapsed_ns);
        }
    }
    uint32_t cmd = s->next_cmd;
    s->next_cmd = 0;
    if (!s->quit_sent && s->last_state == ENDLESS_FW_STATE_READY && s->start_pending) {
        cmd |= ENDLESS_FW_CMD_START;
        s->start_pending = 0;
    }
    if (fault_reset != NULL && *fault_reset) {
        /* an operator's request acts on the state it arrives in only: in FAULT a fault reset,
         * elsewhere nothing (it is not kept for a later fault) */
        if (!s->quit_sent && s->last_state == ENDLESS_FW_STATE_FAULT) {
            cmd |= ENDLESS_FW_CMD_FAULT_RESET;
        }
        *fault_reset = 0;
    }
    return cmd;
}

int endless_port_sup_after(endless_port_sup_t *s, const endless_fw_output_t *out,
                           int64_t elapsed_ns)
{
    const endless_fw_state_t state = (endless_fw_state_t)out->telemetry.state;
    for (uint32_t i = 0; i < out->n_events && !s->quit_sent; ++i) {
        const endless_fw_event_t *ev = &out->events[i];
        if (ev->code == ENDLESS_FW_EV_TRAJ_DONE) {
            snprintf(s->reason, sizeof s->reason, "completed");
            quit(s, elapsed_ns);
        } else if (ev->code == ENDLESS_FW_EV_TRAJ_REFUSED) {
            char text[ENDLESS_FW_TEXT_LEN];
            (void)endless_fw_event_text(ev, s->bus_names, s->n_buses, text, sizeof text);
            snprintf(s->reason, sizeof s->reason, "trajectory refused: %.100s", text);
            s->exit_code = ENDLESS_SUP_EXIT_REFUSED;
            quit(s, elapsed_ns);
        } else if (ev->severity == ENDLESS_FW_SEV_FAULT && !s->fault_seen) {
            s->fault_seen = 1;
            char text[ENDLESS_FW_TEXT_LEN];
            (void)endless_fw_event_text(ev, s->bus_names, s->n_buses, text, sizeof text);
            snprintf(s->reason, sizeof s->reason, "fault: %.100s", text);
            s->exit_code = ENDLESS_SUP_EXIT_FAULT;
            if (!s->hold_on_fault) {
                quit(s, elapsed_ns);
            }
        }
    }
    if (!s->quit_sent && state == ENDLESS_FW_STATE_READY &&
        s->last_state != ENDLESS_FW_STATE_READY) {
        s->start_pending = 1; /* START: the trajectory, or the rest of one a fault interrupted */
    }
    if (!s->quit_sent && s->fault_seen && state != ENDLESS_FW_STATE_FAULT &&
        state != ENDLESS_FW_STATE_INIT) {
        s->fault_seen = 0; /* recovered by a fault reset (hold_on_fault) */
        s->exit_code = ENDLESS_SUP_EXIT_DONE;
        snprintf(s->reason, sizeof s->reason, "completed");
    }
    s->last_state = state;
    if (out->done) {
        return 1;
    }
    if (s->quit_sent && (double)(elapsed_ns - s->quit_at_ns) * 1e-9 > s->stop_limit_s) {
        snprintf(s->reason, sizeof s->reason, "stop timeout (state %s)",
                 endless_fw_state_str(state));
        s->exit_code = ENDLESS_SUP_EXIT_FAULT;
        return 1;
    }
    return 0;
}

void endless_port_sup_quit(endless_port_sup_t *s, int64_t elapsed_ns, const char *reason,
                           int exit_code)
{
    if (s->quit_sent) {
        return;
    }
    snprintf(s->reason, sizeof s->reason, "%s", reason);
    s->exit_code = exit_code;
    quit(s, elapsed_ns);
}

int64_t endless_port_next_deadline(int64_t deadline_ns, int64_t end_ns, int64_t period_ns,
                                   uint64_t *overruns)
{
    int64_t next = deadline_ns + period_ns;
    if (period_ns <= 0 || end_ns <= next) {
        return next;
    }
    /* the periods that began before end_ns were missed */
    const int64_t missed = (end_ns - next) / period_ns + 1;
    *overruns += (uint64_t)missed;
    return next + missed * period_ns;
}
