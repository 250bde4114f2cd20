/* The drives part: the CiA 402 master of every drive (drives.h). */
#include "endless/fw/drives.h"

#include <math.h>
#include <string.h>

#include "fw_internal.h"

/* ---- pure helpers ------------------------------------------------------------------------ */

int endless_fw_drives_find(const endless_fw_drives_t *d, uint8_t bus, uint8_t node)
{
    for (uint8_t i = 0; i < d->m; i++) {
        if (d->drive[i].bus == bus && d->drive[i].node == node) {
            return i;
        }
    }
    return -1;
}

uint16_t endless_fw_drives_enable_cw(const endless_fw_drive_t *d, uint64_t now_us)
{
    switch (d->cia) {
    case ENDLESS_CIA402_FAULT:
        /* a rising edge of bit 7; re-armed with 0x0000 when the drive stays in FAULT */
        if (d->cw == ENDLESS_CIA402_CW_FAULT_RESET && now_us - d->cw_since_us > 50000u) {
            return ENDLESS_CIA402_CW_DISABLE_VOLTAGE;
        }
        if (d->cw != ENDLESS_CIA402_CW_FAULT_RESET && (d->cw & 0x80u) == 0u) {
            return ENDLESS_CIA402_CW_FAULT_RESET;
        }
        return d->cw;
    case ENDLESS_CIA402_FAULT_REACTION_ACTIVE: return ENDLESS_CIA402_CW_DISABLE_VOLTAGE;
    /* back to OPERATION ENABLED directly (CiA 402 transition 16): the power stage stays on and
     * holds the winch, never a power-off without the brake (issue 16 finding 3) */
    case ENDLESS_CIA402_QUICK_STOP_ACTIVE: return ENDLESS_CIA402_CW_ENABLE_OPERATION;
    case ENDLESS_CIA402_READY_TO_SWITCH_ON: return ENDLESS_CIA402_CW_SWITCH_ON;
    case ENDLESS_CIA402_SWITCHED_ON:
    case ENDLESS_CIA402_OPERATION_ENABLED: return ENDLESS_CIA402_CW_ENABLE_OPERATION;
    case ENDLESS_CIA402_SWITCH_ON_DISABLED:
    case ENDLESS_CIA402_NOT_READY:
    case ENDLESS_CIA402_UNKNOWN: break;
    }
    return ENDLESS_CIA402_CW_SHUTDOWN;
}

void endless_fw_drives_lengths(const endless_fw_drives_t *d, double len_m[])
{
    for (uint8_t i = 0; i < d->m; i++) {
        (void)endless_fw_winch_length(&d->drive[i].winch, d->drive[i].actual_pos_cnt, &len_m[i]);
    }
}

int endless_fw_drives_all_tpdo(const endless_fw_drives_t *d)
{
    for (uint8_t i = 0; i < d->m; i++) {
        if (!d->drive[i].tpdo_seen) {
            return 0;
        }
    }
    return 1;
}

void endless_fw_drives_hold_actual(const endless_fw_drives_t *d, uint8_t i, uint16_t cw,
                                   endless_fw_rpdo_plan_t *r)
{
    const endless_fw_drive_t *dr = &d->drive[i];
    r->send = dr->tpdo_seen;
    r->cw = cw;
    (void)endless_fw_winch_length(&dr->winch, dr->actual_pos_cnt, &r->length_m);
    r->force_n = 0.0;
}

void endless_fw_drives_forget_config(endless_fw_drive_t *d)
{
    d->operational = 0;
    d->sdo_step = 0;
    d->sdo_pending = 0;
    d->sdo_tries = 0;
    d->hb_monitored = 0; /* re-armed by its 0x1017 write */
}

/* ---- init -------------------------------------------------------------------------------- */

static endless_status_t refuse_init(endless_fw_event_t *why, endless_status_t st, uint8_t detail,
                                    int cable, double value, double limit)
{
    if (why != NULL) {
        memset(why, 0, sizeof *why);
        why->code = ENDLESS_FW_EV_INIT_REFUSED;
        why->severity = ENDLESS_FW_SEV_FAULT;
        why->detail = detail;
        why->cable = (int16_t)cable;
        why->bus = -1;
        why->node = -1;
        why->value = value;
        why->limit = limit;
    }
    return st;
}

endless_status_t fw_drives_init(endless_fw_t *fw, endless_fw_event_t *why)
{
    const endless_image_t *img = fw->img;
    endless_fw_drives_t *ds = &fw->drives;
    ds->m = fw->m;
    if (img->n_buses == 0u || img->n_buses > ENDLESS_IMAGE_MAX_BUSES) {
        return refuse_init(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_BUS_COUNT, -1, img->n_buses,
                           ENDLESS_IMAGE_MAX_BUSES);
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_image_winch_t *w = &img->winch[i];
        endless_fw_drive_t *d = &ds->drive[i];
        if (w->bus >= img->n_buses || w->node < 1u || w->node > 127u) {
            endless_status_t st =
                refuse_init(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_NODE, i, w->node, 127);
            if (why != NULL) {
                why->aux[0] = w->bus;
            }
            return st;
        }
        for (uint8_t j = 0; j < i; j++) {
            if (img->winch[j].bus == w->bus && img->winch[j].node == w->node) {
                endless_status_t st =
                    refuse_init(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_SHARED, i, w->node, 0);
                if (why != NULL) {
                    why->aux[0] = (double)(j + 1);
                    why->aux[1] = w->bus;
                }
                return st;
            }
        }
        const double bn = fw->motion.b_norm_m[i]; /* fw_motion_init ran first */
        double lmax = 0.0;
        for (int c = 0; c < 8; c++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++) {
                const double corner = ((c >> k) & 1) ? img->frame_max_m[k] : img->frame_min_m[k];
                const double dd = img->model.base[i][k] - corner;
                s += dd * dd;
            }
            lmax = fmax(lmax, sqrt(s));
        }
        endless_status_t st = endless_fw_winch_init(w, lmax + bn, img->model.f_max[i], &d->winch);
        if (st != ENDLESS_OK) {
            return refuse_init(why, st, ENDLESS_FW_DETAIL_INIT_WINCH, i, 0, 0);
        }
        if (!(w->max_speed_mps > 0.0) || !(w->max_accel_mps2 > 0.0)) {
            return refuse_init(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_WINCH_LIMITS, i, 0, 0);
        }
        d->bus = w->bus;
        d->node = w->node;
        d->fd = img->buses[w->bus].fd ? 1u : 0u;
        d->cia = ENDLESS_CIA402_UNKNOWN;
    }
    const double rate = 1e6 / (double)fw->period_us;
    endless_fw_bus_budget_t bb;
    const endless_status_t st = endless_fw_bus_budget(img, rate, fw->params.heartbeat_producer_ms,
                                                      fw->params.fd_data_bitrate, &bb);
    if (st == ENDLESS_E_BUS) {
        const endless_status_t r = refuse_init(why, st, ENDLESS_FW_DETAIL_INIT_BUS_LOAD, -1,
                                               bb.load[bb.worst_bus], bb.limit);
        if (why != NULL) {
            why->bus = bb.worst_bus;
            why->aux[0] = bb.load[bb.worst_bus] * 100.0;
            why->aux[1] = bb.limit * 100.0;
        }
        return r;
    }
    if (st != ENDLESS_OK) {
        return refuse_init(why, st, ENDLESS_FW_DETAIL_INIT_BUS_PARAMS, -1, 0, 0);
    }
    return ENDLESS_OK;
}

/* ---- bus budget -------------------------------------------------------------------------- */

endless_status_t endless_fw_bus_budget(const endless_image_t *img, double rate_hz,
                                       uint16_t hb_producer_ms, uint32_t fd_data_bps,
                                       endless_fw_bus_budget_t *out)
{
    if (img == NULL || out == NULL || !isfinite(rate_hz) || rate_hz <= 0.0 ||
        hb_producer_ms == 0u || img->n_buses == 0u || img->n_buses > ENDLESS_IMAGE_MAX_BUSES) {
        return ENDLESS_E_ARG;
    }
    memset(out, 0, sizeof *out);
    out->n_buses = img->n_buses;
    out->limit = img->control.bus_load_limit;
    for (uint8_t i = 0; i < img->model.m; i++) {
        if (img->winch[i].bus < img->n_buses) {
            out->drives[img->winch[i].bus]++;
        }
    }
    const double hb_per_s = 1000.0 / (double)hb_producer_ms;
    endless_status_t result = ENDLESS_OK;
    double worst = -1.0;
    for (uint8_t b = 0; b < img->n_buses; b++) {
        const endless_image_bus_t *bus = &img->buses[b];
        if (bus->bitrate == 0u) {
            return ENDLESS_E_ARG;
        }
        const double d = (double)out->drives[b];
        const double hb_bits = d * (double)endless_canopen_frame_bits(1) * hb_per_s;
        double load = 0.0;
        if (bus->fd) {
            const uint32_t dbps = fd_data_bps ? fd_data_bps : bus->bitrate;
            const double ns = 2.0 * d * (double)endless_canopen_fd_frame_ns(8, bus->bitrate, dbps) +
                              (double)endless_canopen_fd_frame_ns(0, bus->bitrate, dbps);
            load = ns * 1e-9 * rate_hz + hb_bits / (double)bus->bitrate;
        } else {
            const double bits = 2.0 * d * (double)endless_canopen_frame_bits(8) +
                                (double)endless_canopen_frame_bits(0);
            load = (bits * rate_hz + hb_bits) / (double)bus->bitrate;
        }
        out->load[b] = load;
        out->bits_per_s[b] = load * (double)bus->bitrate;
        if (load > worst) {
            worst = load;
            out->worst_bus = (int8_t)b;
        }
        if (load > img->control.bus_load_limit) {
            result = ENDLESS_E_BUS;
        }
    }
    return result;
}

/* ---- start-up configuration ------------------------------------------------------------- */

static void sdo_request(const endless_fw_t *fw, uint8_t step, endless_sdo_t *s)
{
    memset(s, 0, sizeof *s);
    s->cmd = ENDLESS_SDO_DOWNLOAD_REQ;
    switch (step) {
    case 0:
        s->index = ENDLESS_CANOPEN_OD_MODE_OF_OPERATION;
        s->size = 1;
        s->value = ENDLESS_CANOPEN_MODE_CSP;
        break;
    case 1:
        s->index = ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER;
        s->size = 2;
        s->value = fw->params.heartbeat_producer_ms;
        break;
    case 2:
        s->index = ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD;
        s->subindex = 1;
        s->size = 1;
        s->value = fw->drives.interp_value;
        break;
    default:
        s->index = ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD;
        s->subindex = 2;
        s->size = 1;
        s->value = (uint8_t)(fw->drives.interp_exp + 256);
        break;
    }
}

static void sdo_verdict(const endless_fw_t *fw, int i, const endless_sdo_t *want, uint8_t detail,
                        double abort_code, endless_fw_event_t *v)
{
    endless_fw_verdict(v, ENDLESS_FW_EV_SDO, &fw->drives, i);
    v->detail = detail;
    v->value = abort_code;
    v->limit = (double)want->index;
    v->aux[0] = (double)want->subindex;
}

static void sdo_answer(endless_fw_t *fw, endless_fw_output_t *out, int i, const endless_sdo_t *s)
{
    endless_fw_drive_t *d = &fw->drives.drive[i];
    if (!d->sdo_pending || d->sdo_step >= ENDLESS_FW_SDO_STEPS) {
        return;
    }
    endless_sdo_t want;
    sdo_request(fw, d->sdo_step, &want);
    if (s->index != want.index || s->subindex != want.subindex) {
        return;
    }
    if (s->cmd == ENDLESS_SDO_ABORT) {
        d->sdo_pending = 0;
        endless_fw_event_t v;
        sdo_verdict(fw, i, &want, 0, (double)s->value, &v);
        fw_fault(fw, out, &v);
        return;
    }
    if (s->cmd != ENDLESS_SDO_DOWNLOAD_RSP) {
        return;
    }
    d->sdo_pending = 0;
    d->sdo_tries = 0;
    if (want.index == ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER) {
        d->hb_monitored = 1;
        d->hb_last_us = fw->now_us;
    }
    d->sdo_step++;
    if (d->sdo_step == ENDLESS_FW_SDO_STEPS) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_DRIVE_CONFIGURED, &fw->drives, i);
        v.aux[0] = (double)fw->params.heartbeat_producer_ms;
        v.aux[1] = (double)fw->period_us;
        fw_push_event(fw, out, &v);
    }
}

int fw_drives_preop(endless_fw_t *fw, endless_fw_output_t *out)
{
    uint8_t all_configured = 1;
    uint8_t all_operational = 1;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &fw->drives.drive[i];
        if (d->sdo_step < ENDLESS_FW_SDO_STEPS) {
            all_configured = 0;
            const uint64_t tmo = (uint64_t)fw->params.sdo_timeout_ms * 1000u;
            if (d->sdo_pending && fw->now_us - d->sdo_sent_us > tmo) {
                if (d->sdo_tries >= 2u) {
                    endless_sdo_t want;
                    sdo_request(fw, d->sdo_step, &want);
                    endless_fw_event_t v;
                    sdo_verdict(fw, i, &want, ENDLESS_FW_DETAIL_SDO_TIMEOUT, 0.0, &v);
                    fw_fault(fw, out, &v);
                    return 0;
                }
                d->sdo_pending = 0;
            }
            if (!d->sdo_pending) {
                endless_sdo_t s;
                endless_can_frame_t f;
                sdo_request(fw, d->sdo_step, &s);
                if (endless_canopen_encode_sdo(d->node, 1, &s, &f) == ENDLESS_OK) {
                    fw_tx(fw, out, d->bus, &f);
                    d->sdo_pending = 1;
                    d->sdo_sent_us = fw->now_us;
                    d->sdo_tries++;
                }
            }
        }
        if (d->operational != 2u) {
            all_operational = 0;
        }
    }
    if (all_configured) {
        for (uint8_t i = 0; i < fw->m; i++) {
            endless_fw_drive_t *d = &fw->drives.drive[i];
            if (d->operational == 0u) {
                endless_can_frame_t f;
                if (endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_START, d->node, &f) ==
                    ENDLESS_OK) {
                    fw_tx(fw, out, d->bus, &f);
                }
                d->operational = 1;
            }
        }
    }
    return (all_configured && all_operational) ? 1 : 0;
}

void fw_drives_nmt_all(endless_fw_t *fw, endless_fw_output_t *out, uint8_t cmd)
{
    for (uint8_t b = 0; b < fw->img->n_buses; b++) {
        endless_can_frame_t f;
        if (endless_canopen_encode_nmt(cmd, 0, &f) == ENDLESS_OK) {
            fw_tx(fw, out, b, &f);
        }
    }
}

/* ---- received frames --------------------------------------------------------------------- */

static void receive_heartbeat(endless_fw_t *fw, endless_fw_output_t *out, int i,
                              const endless_can_frame_t *f)
{
    endless_fw_drive_t *d = &fw->drives.drive[i];
    uint8_t n = 0;
    uint8_t s = 0;
    if (endless_canopen_decode_heartbeat(f, &n, &s) != ENDLESS_OK) {
        return;
    }
    d->hb_last_us = fw->now_us;
    if (!d->hb_seen) {
        d->hb_seen = 1;
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_DRIVE_SEEN, &fw->drives, i);
        v.value = (double)s;
        fw_push_event(fw, out, &v);
    }
    d->hb_state = s;
    if (d->operational == 1u && s == ENDLESS_CANOPEN_HB_OPERATIONAL) {
        d->operational = 2;
    }
    if (d->operational == 2u && s != ENDLESS_CANOPEN_HB_OPERATIONAL) {
        /* rebooted (boot-up: its configuration is gone) or put out of operational: the
         * fault reset goes through PREOP for it */
        endless_fw_drives_forget_config(d);
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_DRIVE_STATE, &fw->drives, i);
        v.detail = ENDLESS_FW_DETAIL_DRIVE_NMT;
        v.value = (double)s;
        fw_fault(fw, out, &v);
    }
}

void fw_drives_receive(endless_fw_t *fw, const endless_fw_frame_t *rx, endless_fw_output_t *out)
{
    const endless_can_frame_t *f = &rx->frame;
    endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
    uint8_t node = 0;
    fw->drives.rx_frames++;
    if (endless_canopen_classify(f, &kind, &node) != ENDLESS_OK) {
        return;
    }
    if (kind == ENDLESS_CANOPEN_KIND_ERROR) {
        fw->drives.error_frames++;
        if (rx->bus >= ENDLESS_IMAGE_MAX_BUSES) {
            return;
        }
        endless_fw_event_t v;
        if (endless_fw_mon_error_frame(&fw->mon, rx->bus, f->id, fw->now_us,
                                       fw->params.error_frames_max, fw->params.error_window_ms,
                                       &v)) {
            fw_fault(fw, out, &v);
        }
        return;
    }
    const int i = endless_fw_drives_find(&fw->drives, rx->bus, node);
    if (i < 0) {
        return;
    }
    endless_fw_drive_t *d = &fw->drives.drive[i];
    switch (kind) {
    case ENDLESS_CANOPEN_KIND_HEARTBEAT: receive_heartbeat(fw, out, i, f); break;
    case ENDLESS_CANOPEN_KIND_TPDO1: {
        endless_canopen_tpdo1_t v;
        uint8_t n = 0;
        if (endless_canopen_decode_tpdo1(f, &n, &v) != ENDLESS_OK) {
            return;
        }
        d->tpdo_seen = 1;
        d->tpdo_cycle = fw->cycle;
        d->statusword = v.statusword;
        const endless_cia402_state_t cs = endless_cia402_decode_statusword(v.statusword);
        if (cs != d->cia) {
            d->cia_since_us = fw->now_us;
        }
        d->cia = cs;
        d->actual_pos_cnt = v.actual_pos_cnt;
        d->torque_actual_permille = v.torque_actual_permille;
        break;
    }
    case ENDLESS_CANOPEN_KIND_EMCY: {
        endless_canopen_emcy_t e;
        uint8_t n = 0;
        if (endless_canopen_decode_emcy(f, &n, &e) != ENDLESS_OK) {
            return;
        }
        endless_fw_event_t v;
        if (endless_fw_mon_emcy(&fw->drives, i, e.error_code, e.error_register, &v)) {
            fw_fault(fw, out, &v);
        } else {
            fw_push_event(fw, out, &v);
        }
        break;
    }
    case ENDLESS_CANOPEN_KIND_SDO_TX: {
        endless_sdo_t s;
        uint8_t n = 0;
        uint8_t dir = 0;
        if (endless_canopen_decode_sdo(f, &n, &dir, &s) != ENDLESS_OK) {
            return;
        }
        sdo_answer(fw, out, i, &s);
        break;
    }
    default: break;
    }
}

/* ---- output ------------------------------------------------------------------------------ */

/* quick stop on every drive; the target stays what was last sent (or the actual position when
 * nothing was sent yet), the feed-forward is zero */
void fw_drives_fault_reaction(const endless_fw_t *fw, endless_fw_rpdo_plan_t r[])
{
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drives.drive[i];
        r[i].send = (d->sent || d->tpdo_seen) ? 1u : 0u;
        r[i].cw = ENDLESS_CIA402_CW_QUICK_STOP;
        (void)endless_fw_winch_length(&d->winch, d->sent ? d->target_pos_cnt : d->actual_pos_cnt,
                                      &r[i].length_m);
        r[i].force_n = 0.0;
    }
}

void fw_drives_emit(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[])
{
    /* every RPDO through the gate; one refusal turns the whole cycle into the fault reaction */
    endless_can_frame_t f[ENDLESS_MAX_CABLES];
    uint8_t ok[ENDLESS_MAX_CABLES];
    uint8_t sat[ENDLESS_MAX_CABLES];
    for (int pass = 0; pass < 2; pass++) {
        int refused = -1;
        endless_status_t refused_st = ENDLESS_OK;
        for (uint8_t i = 0; i < fw->m; i++) {
            const endless_fw_drive_t *d = &fw->drives.drive[i];
            ok[i] = 0;
            sat[i] = 0;
            if (!r[i].send) {
                continue;
            }
            const endless_status_t st = endless_fw_winch_rpdo(
                &d->winch, d->node, d->fd, r[i].cw, r[i].length_m, r[i].force_n, &f[i], &sat[i]);
            if (st == ENDLESS_OK) {
                ok[i] = 1;
            } else if (refused < 0) {
                refused = i;
                refused_st = st;
            }
        }
        if (refused < 0 || fw->sup.state == ENDLESS_FW_STATE_FAULT) {
            break; /* in FAULT a drive whose last target cannot be re-sent gets nothing */
        }
        const int i = refused;
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_RPDO_REFUSED, &fw->drives, i);
        v.arg = (int16_t)refused_st;
        v.value = r[i].length_m;
        v.limit = fw->drives.drive[i].winch.max_length_m;
        v.aux[0] = r[i].force_n;
        fw_fault(fw, out, &v);
        fw_drives_fault_reaction(fw, r);
    }
    uint8_t any_op = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &fw->drives.drive[i];
        if (d->operational) {
            any_op = 1;
        }
        if (!ok[i]) {
            continue;
        }
        if (sat[i] && !d->saturated) {
            endless_fw_event_t v;
            endless_fw_verdict(&v, ENDLESS_FW_EV_TORQUE_SATURATED, &fw->drives, i);
            v.value = r[i].force_n;
            v.limit = 1000.0 / d->winch.permille_per_n;
            fw_push_event(fw, out, &v);
        }
        d->saturated = sat[i];
        endless_canopen_rpdo1_t v;
        uint8_t n = 0;
        (void)endless_canopen_decode_rpdo1(&f[i], &n, &v);
        d->cw = v.controlword;
        d->target_pos_cnt = v.target_pos_cnt;
        d->torque_offset_permille = v.torque_offset_permille;
        d->sent = 1;
        fw_tx(fw, out, d->bus, &f[i]);
    }
    if (!any_op && fw->sup.state != ENDLESS_FW_STATE_ENABLING) {
        return;
    }
    for (uint8_t b = 0; b < fw->img->n_buses; b++) {
        endless_can_frame_t sync;
        if (endless_canopen_encode_sync(fw->img->buses[b].fd ? 1u : 0u, &sync) == ENDLESS_OK) {
            fw_tx(fw, out, b, &sync);
        }
    }
}
