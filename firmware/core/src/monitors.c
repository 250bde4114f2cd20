/* The monitors: pure verdicts (monitors.h). */
#include "endless/fw/monitors.h"

#include <math.h>
#include <string.h>

void endless_fw_verdict(endless_fw_event_t *v, int code, const endless_fw_drives_t *d, int cable)
{
    memset(v, 0, sizeof *v);
    v->code = (int16_t)code;
    v->severity = (int8_t)endless_fw_event_severity((endless_fw_event_code_t)code);
    v->cable = (int16_t)cable;
    v->bus = -1;
    v->node = -1;
    if (d != NULL && cable >= 0 && cable < (int)d->m) {
        v->bus = (int8_t)d->drive[cable].bus;
        v->node = (int8_t)d->drive[cable].node;
    }
}

int endless_fw_mon_error_frame(endless_fw_monitors_t *m, uint8_t bus, uint32_t err_class,
                               uint64_t now_us, uint32_t max, uint32_t window_ms,
                               endless_fw_event_t *v)
{
    if (bus >= ENDLESS_IMAGE_MAX_BUSES) {
        return 0;
    }
    if ((err_class & ENDLESS_CAN_ERR_BUSOFF) != 0u) {
        endless_fw_verdict(v, ENDLESS_FW_EV_BUS_OFF, NULL, -1);
        v->bus = (int8_t)bus;
        v->value = (double)err_class;
        return 1;
    }
    if ((err_class & ~(uint32_t)(ENDLESS_CAN_ERR_LOSTARB | ENDLESS_CAN_ERR_RESTARTED)) == 0u) {
        return 0;
    }
    const uint64_t win = (uint64_t)window_ms * 1000u;
    if (m->err_window_count[bus] == 0u || now_us - m->err_window_start_us[bus] > win) {
        m->err_window_start_us[bus] = now_us;
        m->err_window_count[bus] = 0;
    }
    m->err_window_count[bus]++;
    if (m->err_window_count[bus] > max) {
        endless_fw_verdict(v, ENDLESS_FW_EV_ERROR_FRAMES, NULL, -1);
        v->bus = (int8_t)bus;
        v->value = (double)m->err_window_count[bus];
        v->limit = (double)max;
        v->aux[0] = (double)window_ms;
        return 1;
    }
    return 0;
}

int endless_fw_mon_emcy(const endless_fw_drives_t *d, int i, uint16_t code, uint8_t reg,
                        endless_fw_event_t *v)
{
    if (code == 0u) {
        endless_fw_verdict(v, ENDLESS_FW_EV_EMCY_CLEARED, d, i);
        return 0;
    }
    const int warning = (reg == 0u) || (code == 0x8140u);
    endless_fw_verdict(v, warning ? ENDLESS_FW_EV_EMCY_WARNING : ENDLESS_FW_EV_EMCY, d, i);
    v->value = (double)code;
    v->limit = (double)reg;
    return warning ? 0 : 1;
}

int endless_fw_mon_feedback(const endless_fw_drives_t *d, int64_t cycle, uint32_t max_age,
                            endless_fw_event_t *v)
{
    for (uint8_t i = 0; i < d->m; i++) {
        const endless_fw_drive_t *dr = &d->drive[i];
        if (dr->tpdo_seen && cycle - dr->tpdo_cycle > (int64_t)max_age) {
            endless_fw_verdict(v, ENDLESS_FW_EV_FEEDBACK_STALE, d, i);
            v->value = (double)(cycle - dr->tpdo_cycle);
            v->limit = (double)max_age;
            return 1;
        }
    }
    return 0;
}

int endless_fw_mon_heartbeats(const endless_fw_drives_t *d, uint64_t now_us, double timeout_ms,
                              endless_fw_event_t *v)
{
    const uint64_t tmo = (uint64_t)llround(timeout_ms * 1000.0);
    for (uint8_t i = 0; i < d->m; i++) {
        const endless_fw_drive_t *dr = &d->drive[i];
        if (dr->hb_monitored && now_us - dr->hb_last_us > tmo) {
            endless_fw_verdict(v, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT, d, i);
            v->value = (double)(now_us - dr->hb_last_us) / 1000.0;
            v->limit = timeout_ms;
            return 1;
        }
    }
    return 0;
}

int endless_fw_mon_overruns(endless_fw_monitors_t *m, int64_t cycle, uint64_t overruns,
                            uint32_t max, uint32_t window_cycles, endless_fw_event_t *v)
{
    int verdict = 0;
    if (m->overruns_seen && overruns > m->overruns_last) {
        uint64_t fresh = overruns - m->overruns_last;
        if (fresh > ENDLESS_FW_OVERRUN_RING) {
            fresh = ENDLESS_FW_OVERRUN_RING;
        }
        for (uint64_t k = 0; k < fresh; k++) {
            m->overrun_cycle[m->overrun_head] = cycle;
            m->overrun_head = (m->overrun_head + 1u) % ENDLESS_FW_OVERRUN_RING;
            if (m->overrun_count < ENDLESS_FW_OVERRUN_RING) {
                m->overrun_count++;
            }
        }
        if (max >= 1u && max <= ENDLESS_FW_OVERRUN_RING && m->overrun_count >= max) {
            /* the max-th most recent overrun */
            const uint32_t idx =
                (m->overrun_head + ENDLESS_FW_OVERRUN_RING - max) % ENDLESS_FW_OVERRUN_RING;
            const int64_t span = cycle - m->overrun_cycle[idx];
            if (span < (int64_t)window_cycles) {
                endless_fw_verdict(v, ENDLESS_FW_EV_OVERRUNS, NULL, -1);
                v->value = (double)max;
                v->limit = (double)max;
                v->aux[0] = (double)(span + 1);
                v->aux[1] = (double)window_cycles;
                verdict = 1;
            }
        }
    }
    m->overruns_last = overruns;
    m->overruns_seen = 1;
    m->overruns = overruns;
    return verdict;
}

int endless_fw_mon_drives_enabled(const endless_fw_drives_t *d, endless_fw_event_t *v)
{
    for (uint8_t i = 0; i < d->m; i++) {
        const endless_fw_drive_t *dr = &d->drive[i];
        if (dr->cia == ENDLESS_CIA402_FAULT || dr->cia == ENDLESS_CIA402_FAULT_REACTION_ACTIVE) {
            endless_fw_verdict(v, ENDLESS_FW_EV_DRIVE_FAULT, d, i);
            v->value = (double)dr->statusword;
            v->arg = (int16_t)dr->cia;
            return 1;
        }
        if (dr->cia != ENDLESS_CIA402_OPERATION_ENABLED) {
            endless_fw_verdict(v, ENDLESS_FW_EV_DRIVE_STATE, d, i);
            v->value = (double)dr->cia;
            v->arg = (int16_t)dr->cia;
            return 1;
        }
    }
    return 0;
}

/* the monitor's limits of cable i: [lo, hi] and the filter time */
static void force_limits(const endless_image_t *img, int i, double *lo, double *hi, double *tau_s)
{
    const endless_image_force_monitor_t *fm = &img->force_monitor[i];
    const double fmin = img->model.f_min[i];
    const double fmax = img->model.f_max[i];
    if (fm->given) {
        *lo = fmin - fm->slack_margin_n;
        *hi = fmax + fm->overload_margin_n;
        *tau_s = fm->filter_ms * 1e-3;
    } else {
        *lo = fmin - ENDLESS_IMAGE_FM_DEFAULT_SLACK_FRACTION * fmin;
        *hi = fmax + ENDLESS_IMAGE_FM_DEFAULT_OVERLOAD_FRACTION * fmax;
        *tau_s = ENDLESS_IMAGE_FM_DEFAULT_FILTER_MS * 1e-3;
    }
}

int endless_fw_mon_forces(endless_fw_monitors_t *m, const endless_fw_drives_t *d,
                          const endless_image_t *img, double dt_s, uint32_t delay,
                          endless_fw_event_t *v)
{
    double tau_max = 0.0;
    for (uint8_t i = 0; i < d->m; i++) {
        double lo = 0.0, hi = 0.0, tau = 0.0;
        force_limits(img, i, &lo, &hi, &tau);
        tau_max = tau > tau_max ? tau : tau_max;
        const double ppn = d->drive[i].winch.permille_per_n;
        const double f = -(double)d->drive[i].torque_actual_permille / ppn;
        if (m->force_samples == 0u) {
            m->force_filt_n[i] = f;
        } else {
            m->force_filt_n[i] += (f - m->force_filt_n[i]) * (1.0 - exp(-dt_s / tau));
        }
    }
    if (m->force_samples < UINT32_MAX) {
        m->force_samples++;
    }
    const double settle = 5.0 * tau_max / dt_s + (double)delay;
    if ((double)m->force_samples <= settle) {
        return 0;
    }
    for (uint8_t i = 0; i < d->m; i++) {
        double lo = 0.0, hi = 0.0, tau = 0.0;
        force_limits(img, i, &lo, &hi, &tau);
        const double f = m->force_filt_n[i];
        if (f < lo || f > hi) {
            endless_fw_verdict(v, ENDLESS_FW_EV_FORCE_MEASURED, d, i);
            v->detail = f > hi ? (uint8_t)ENDLESS_FW_DETAIL_FORCE_OVERLOAD : 0u;
            v->value = f;
            v->limit = f > hi ? hi : lo;
            return 1;
        }
    }
    return 0;
}

void endless_fw_mon_forces_restart(endless_fw_monitors_t *m)
{
    m->force_samples = 0;
}

void endless_fw_mon_reset(endless_fw_monitors_t *m)
{
    memset(m->err_window_count, 0, sizeof m->err_window_count);
    m->overrun_count = 0;
}
