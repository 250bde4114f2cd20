/* The portable control step (step.h): configuration, one cycle, telemetry. The work of a
 * cycle is in the four parts: drives.c, motion.c, monitors.c, supervisor.c. */
#include "endless/fw/step.h"

#include <math.h>
#include <string.h>

#include "fw_internal.h"

void endless_fw_params_default(endless_fw_params_t *p)
{
    if (p == NULL) {
        return;
    }
    memset(p, 0, sizeof *p);
    p->rate_hz = 0.0;
    p->fd_data_bitrate = 0;
    p->heartbeat_producer_ms = 0;
    p->boot_timeout_ms = 5000;
    p->sdo_timeout_ms = 100;
    p->enable_timeout_ms = 1000;
    p->approach_speed_mps = 0.05;
    p->approach_rate_rad_s = 0.2;
    p->stop_time_s = 0.5;
    p->error_frames_max = 10;
    p->error_window_ms = 1000;
    p->overruns_max = 5;
    p->overrun_window_cycles = 0;
    p->check_samples_per_cycle = 25;
    p->max_plan_s = 3600.0;
    p->tracking_delay_cycles = 2;
    p->tpdo_max_age_cycles = 10;
    endless_fw_fk_opts_default(&p->fk);
}

/* ---- init -------------------------------------------------------------------------------- */

static endless_status_t refuse(endless_fw_event_t *why, endless_status_t st, uint8_t detail,
                               double value)
{
    if (why != NULL) {
        endless_fw_verdict(why, ENDLESS_FW_EV_INIT_REFUSED, NULL, -1);
        why->detail = detail;
        why->value = value;
    }
    return st;
}

/* interpolation period (0x60C2): period_us = v * 10^(e + 6), v in 1..255, e in -6..-3,
 * the largest exponent that represents it exactly */
static int interp_period(uint32_t period_us, uint8_t *v, int8_t *e)
{
    uint32_t scale = 1000; /* 10^(e + 6) for e = -3 */
    for (int ex = -3; ex >= -6; ex--) {
        if (period_us % scale == 0u && period_us / scale >= 1u && period_us / scale <= 255u) {
            *v = (uint8_t)(period_us / scale);
            *e = (int8_t)ex;
            return 1;
        }
        scale /= 10u;
    }
    return 0;
}

static int params_ok(const endless_fw_params_t *p)
{
    return isfinite(p->rate_hz) && p->rate_hz >= 0.0 && p->max_plan_s > 0.0 &&
           p->max_plan_s <= 1e6 && p->tpdo_max_age_cycles >= 1u && p->approach_speed_mps > 0.0 &&
           p->approach_rate_rad_s > 0.0 && p->stop_time_s > 0.0 && isfinite(p->stop_time_s) &&
           p->check_samples_per_cycle != 0u && p->sdo_timeout_ms != 0u &&
           p->enable_timeout_ms != 0u && p->boot_timeout_ms != 0u && p->overruns_max != 0u &&
           p->overruns_max <= ENDLESS_FW_OVERRUN_RING && p->error_window_ms != 0u &&
           p->fk.max_iter != 0u && p->fk.max_iter <= 100u &&
           p->tracking_delay_cycles <= ENDLESS_FW_TRACK_DELAY_MAX;
}

endless_status_t endless_fw_init(endless_fw_t *fw, const endless_image_t *img,
                                 const endless_fw_params_t *params, endless_fw_event_t *why)
{
    if (fw == NULL || img == NULL) {
        return refuse(why, ENDLESS_E_ARG, ENDLESS_FW_DETAIL_INIT_ARGS, 0);
    }
    memset(fw, 0, sizeof *fw);
    if (params != NULL) {
        fw->params = *params;
    } else {
        endless_fw_params_default(&fw->params);
    }
    endless_fw_params_t *p = &fw->params;
    if (!params_ok(p)) {
        return refuse(why, ENDLESS_E_ARG, ENDLESS_FW_DETAIL_INIT_PARAMS, 0);
    }
    if (img->workspace.bits == NULL || img->interference.bits == NULL) {
        return refuse(why, ENDLESS_E_ARG, ENDLESS_FW_DETAIL_INIT_NO_MAPS, 0);
    }
    fw->img = img;
    const double rate = (p->rate_hz > 0.0) ? p->rate_hz : img->control.rate_hz;
    if (!isfinite(rate) || rate <= 0.0 || rate > 100000.0) {
        return refuse(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_RATE, rate);
    }
    fw->period_us = (uint32_t)lround(1e6 / rate);
    fw->dt_s = (double)fw->period_us * 1e-6;
    if (!interp_period(fw->period_us, &fw->drives.interp_value, &fw->drives.interp_exp)) {
        return refuse(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_PERIOD, (double)fw->period_us);
    }
    if (p->overrun_window_cycles == 0u) {
        p->overrun_window_cycles = (uint32_t)ceil(rate);
    }
    const endless_image_control_t *ctl = &img->control;
    if (!(ctl->heartbeat_timeout_ms >= 1.0) || !isfinite(ctl->heartbeat_timeout_ms) ||
        !(ctl->tracking_tolerance_m > 0.0) || !(ctl->max_cable_speed_mps > 0.0) ||
        !isfinite(ctl->tracking_tolerance_m) || !isfinite(ctl->max_cable_speed_mps)) {
        return refuse(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_CONTROL, 0);
    }
    if (p->heartbeat_producer_ms == 0u) {
        const double h = floor(ctl->heartbeat_timeout_ms / 2.0);
        p->heartbeat_producer_ms = (uint16_t)(h < 1.0 ? 1.0 : (h > 65535.0 ? 65535.0 : h));
    }
    /* Both heartbeats (the drives' to us, ours to their 0x1016 with the same timeout) are sent
     * and seen on cycle boundaries: a gap of up to the producer time rounded up to whole
     * cycles, plus one cycle of wake-up jitter, must stay below the consumer's timeout. */
    const uint64_t producer_us = (uint64_t)p->heartbeat_producer_ms * 1000u;
    const uint64_t gap_us =
        ((producer_us + fw->period_us - 1u) / fw->period_us + 1u) * (uint64_t)fw->period_us;
    if ((double)gap_us >= ctl->heartbeat_timeout_ms * 1000.0) {
        const endless_status_t st = refuse(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_HEARTBEAT,
                                           (double)p->heartbeat_producer_ms);
        if (why != NULL) {
            why->aux[0] = ctl->heartbeat_timeout_ms;
            why->aux[1] = (double)fw->period_us;
        }
        return st;
    }
    endless_status_t st = fw_motion_init(fw, why);
    if (st == ENDLESS_OK) {
        st = fw_drives_init(fw, why);
    }
    if (st != ENDLESS_OK) {
        return st;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        fw->motion.max_speed_mps[i] = fmin(ctl->max_cable_speed_mps, img->winch[i].max_speed_mps);
    }
    fw->sup.state = ENDLESS_FW_STATE_INIT;
    fw->sup.brake_applied = 1u; /* the brakes hold until every drive is enabled */
    return ENDLESS_OK;
}

endless_status_t endless_fw_set_trajectory(endless_fw_t *fw, const endless_fw_traj_t *traj)
{
    if (fw == NULL) {
        return ENDLESS_E_ARG;
    }
    const endless_fw_state_t s = fw->sup.state;
    if (s == ENDLESS_FW_STATE_RUNNING || s == ENDLESS_FW_STATE_STOPPING ||
        s == ENDLESS_FW_STATE_QUITTING || s == ENDLESS_FW_STATE_CHECKING) {
        return ENDLESS_E_STATE;
    }
    if (traj != NULL && (traj->kind == ENDLESS_FW_TRAJ_NONE || !isfinite(traj->duration_s) ||
                         traj->duration_s <= 0.0)) {
        return ENDLESS_E_ARG;
    }
    fw->motion.traj = traj;
    fw->motion.resume_valid = 0;
    return ENDLESS_OK;
}

/* ---- one cycle --------------------------------------------------------------------------- */

static void telemetry(const endless_fw_t *fw, endless_fw_telemetry_t *t)
{
    const endless_fw_motion_t *mo = &fw->motion;
    memset(t, 0, sizeof *t);
    t->cycle = fw->cycle;
    t->state = (int8_t)fw->sup.state;
    t->n_cables = (int8_t)fw->m;
    t->n_buses = (int8_t)fw->img->n_buses;
    t->t_traj_s = mo->t_traj_s;
    for (int k = 0; k < 3; k++) {
        t->position_cmd_m[k] = mo->pose_cmd[k];
        t->rpy_cmd_rad[k] = mo->pose_cmd[3 + k];
        t->position_est_m[k] = mo->pose_est[k];
        t->rpy_est_rad[k] = mo->pose_est[3 + k];
    }
    t->tracking_error_m = mo->tracking_error_m;
    t->fd_iterations = (int8_t)mo->fd_iterations;
    double fmin = INFINITY;
    double fmax = 0.0;
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drives.drive[i];
        double lm = 0.0;
        (void)endless_fw_winch_length(&d->winch, d->actual_pos_cnt, &lm);
        t->length_cmd_m[i] = (float)mo->len_cmd[i];
        t->length_meas_m[i] = (float)lm;
        t->cable_speed_mps[i] = (float)mo->speed_cmd[i];
        t->force_n[i] = (float)mo->force[i];
        t->target_pos_cnt[i] = d->target_pos_cnt;
        t->actual_pos_cnt[i] = d->actual_pos_cnt;
        t->torque_offset_permille[i] = d->torque_offset_permille;
        t->torque_actual_permille[i] = d->torque_actual_permille;
        t->statusword[i] = d->statusword;
        t->drive_state[i] = (int8_t)d->cia;
        const double lo = fw->img->model.f_min[i];
        const double hi = fw->img->model.f_max[i];
        fmin = fmin < lo ? fmin : lo;
        fmax = fmax > hi ? fmax : hi;
    }
    t->f_min_n = (float)(fw->m ? fmin : 0.0);
    t->f_max_n = (float)fmax;
    t->period_us = (int32_t)fw->period_us;
    t->overruns = (int64_t)fw->mon.overruns;
    t->can_tx_frames = fw->drives.tx_frames;
    t->can_rx_frames = fw->drives.rx_frames;
    t->can_error_frames = fw->drives.error_frames;
}

endless_status_t endless_fw_step(endless_fw_t *fw, const endless_fw_input_t *in,
                                 endless_fw_output_t *out)
{
    if (fw == NULL || in == NULL || out == NULL || fw->img == NULL ||
        (in->rx == NULL && in->n_rx > 0u)) {
        return ENDLESS_E_ARG;
    }
    if (fw->cycle > 0 && in->now_us < fw->now_us) {
        return ENDLESS_E_ARG;
    }
    out->n_tx = 0;
    out->n_events = 0;
    out->events_dropped = 0;
    out->done = 0;
    out->bus_restart = 0;
    fw->now_us = in->now_us;
    fw->drives.sync_due = 0; /* taken at this cycle's top (endless_fw_sync), or skipped */
    if (fw->cycle == 0) {
        fw->sup.state_since_us = in->now_us;
    }
    fw->cycle++;

    const uint32_t n_rx = in->n_rx > ENDLESS_FW_MAX_RX ? ENDLESS_FW_MAX_RX : in->n_rx;
    for (uint32_t k = 0; k < n_rx; k++) {
        fw_drives_receive(fw, &in->rx[k], out);
    }
    if (in->n_rx > n_rx) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_RX_DROPPED, NULL, -1);
        v.value = (double)(in->n_rx - n_rx);
        v.limit = ENDLESS_FW_MAX_RX;
        fw_push_event(fw, out, &v);
    }
    endless_fw_event_t v;
    if (endless_fw_mon_heartbeats(&fw->drives, fw->now_us, fw->img->control.heartbeat_timeout_ms,
                                  &v)) {
        fw_fault(fw, out, &v);
    }
    if (endless_fw_mon_overruns(&fw->mon, fw->cycle, in->overruns, fw->params.overruns_max,
                                fw->params.overrun_window_cycles, &v)) {
        fw_fault(fw, out, &v);
    }

    endless_fw_rpdo_plan_t r[ENDLESS_MAX_CABLES];
    memset(r, 0, sizeof r);
    fw_supervise(fw, out, in->commands, r);
    telemetry(fw, &out->telemetry);
    out->done = (fw->sup.state == ENDLESS_FW_STATE_STOPPED) ? 1u : 0u;
    return ENDLESS_OK;
}

endless_status_t endless_fw_sync(endless_fw_t *fw, endless_fw_frame_t tx[], uint32_t *n_tx)
{
    if (fw == NULL || tx == NULL || n_tx == NULL || fw->img == NULL) {
        return ENDLESS_E_ARG;
    }
    *n_tx = 0;
    if (!fw->drives.sync_due) {
        return ENDLESS_OK;
    }
    fw->drives.sync_due = 0;
    *n_tx = fw_drives_sync_frames(fw, tx);
    fw->drives.tx_frames += (int64_t)*n_tx;
    return ENDLESS_OK;
}

endless_status_t endless_fw_final_stop(endless_fw_t *fw, endless_fw_output_t *out)
{
    if (fw == NULL || out == NULL || fw->img == NULL) {
        return ENDLESS_E_ARG;
    }
    out->n_tx = 0;
    out->n_events = 0;
    out->events_dropped = 0;
    out->done = 0;
    endless_fw_rpdo_plan_t r[ENDLESS_MAX_CABLES];
    memset(r, 0, sizeof r);
    fw_drives_fault_reaction(fw, r);
    uint8_t any = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drives.drive[i];
        endless_can_frame_t f;
        uint8_t sat = 0;
        if (r[i].send && endless_fw_winch_rpdo(&d->winch, d->node, d->fd, r[i].cw, r[i].length_m,
                                               0.0, &f, &sat) == ENDLESS_OK) {
            fw_tx(fw, out, d->bus, &f);
            any = 1;
        }
    }
    if (any) {
        /* the last frames: their SYNC goes right behind them (no next top) */
        endless_fw_frame_t sync[ENDLESS_IMAGE_MAX_BUSES];
        const uint32_t n = fw_drives_sync_frames(fw, sync);
        for (uint32_t k = 0; k < n; k++) {
            fw_tx(fw, out, sync[k].bus, &sync[k].frame);
        }
    }
    fw->drives.sync_due = 0;
    return ENDLESS_OK;
}
