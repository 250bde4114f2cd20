/* Core snapshot -> LCM messages (telemetry.h). */
#define _POSIX_C_SOURCE 200809L
#include "telemetry.h"

#include <string.h>

#define LCM_CABLES 16 /* the fixed array size of endless_telemetry_t.lcm */

_Static_assert(sizeof(((endless_telemetry_t *)0)->force_n) / sizeof(float) == LCM_CABLES,
               "endless_telemetry_t.lcm arrays hold 16 cables");

endless_status_t endless_port_telemetry_copy(const endless_fw_telemetry_t *in,
                                             const endless_port_timing_t *t,
                                             endless_telemetry_t *out)
{
    if (in == NULL || t == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(out, 0, sizeof *out);
    if (in->n_cables < 0 || in->n_cables > LCM_CABLES || in->n_cables > ENDLESS_MAX_CABLES) {
        return ENDLESS_E_RANGE;
    }
    const int m = in->n_cables;
    out->utime = t->utime_us;
    out->cycle = in->cycle;
    out->decimation = t->decimation;
    out->state = in->state;
    out->n_cables = in->n_cables;
    out->n_buses = in->n_buses;
    out->t_traj_s = in->t_traj_s;
    for (int k = 0; k < 3; ++k) {
        out->position_cmd_m[k] = in->position_cmd_m[k];
        out->rpy_cmd_rad[k] = in->rpy_cmd_rad[k];
        out->position_est_m[k] = in->position_est_m[k];
        out->rpy_est_rad[k] = in->rpy_est_rad[k];
    }
    out->tracking_error_m = in->tracking_error_m;
    for (int i = 0; i < m; ++i) {
        out->length_cmd_m[i] = in->length_cmd_m[i];
        out->length_meas_m[i] = in->length_meas_m[i];
        out->cable_speed_mps[i] = in->cable_speed_mps[i];
        out->force_n[i] = in->force_n[i];
        out->target_pos_cnt[i] = in->target_pos_cnt[i];
        out->actual_pos_cnt[i] = in->actual_pos_cnt[i];
        out->torque_offset_permille[i] = in->torque_offset_permille[i];
        out->torque_actual_permille[i] = in->torque_actual_permille[i];
        out->statusword[i] = (int16_t)in->statusword[i]; /* bit pattern; read back as uint16 */
        out->drive_state[i] = in->drive_state[i];
    }
    out->f_min_n = in->f_min_n;
    out->f_max_n = in->f_max_n;
    out->fd_iterations = in->fd_iterations;
    out->period_us = in->period_us;
    out->wake_latency_us = t->wake_latency_us;
    out->wake_latency_max_us = t->wake_latency_max_us;
    out->compute_us = t->compute_us;
    out->compute_max_us = t->compute_max_us;
    out->overruns = t->overruns;
    out->can_tx_frames = t->can_tx_frames;
    out->can_rx_frames = t->can_rx_frames;
    out->can_error_frames = t->can_error_frames;
    out->can_tx_enobufs = t->can_tx_enobufs;
    return ENDLESS_OK;
}

endless_status_t endless_port_event_copy(const endless_fw_event_t *in, const char *const *bus_names,
                                         uint8_t n_buses, int64_t utime_us,
                                         endless_pub_event_t *out)
{
    if (in == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(out, 0, sizeof *out);
    out->utime = utime_us;
    out->cycle = in->cycle;
    out->code = in->code;
    out->severity = in->severity;
    out->state = in->state;
    out->cable = in->cable;
    out->bus = in->bus;
    out->node = in->node;
    out->value = in->value;
    out->limit = in->limit;
    (void)endless_fw_event_text(in, bus_names, n_buses, out->text, sizeof out->text);
    return ENDLESS_OK;
}
