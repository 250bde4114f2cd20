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
    d->configured = 0;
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
        if (endless_fw_winch_set_profile(&d->winch, &img->drive[i]) != ENDLESS_OK) {
            return refuse_init(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_HOME, i,
                               img->drive[i].home_cnt, 0);
        }
        d->bus = w->bus;
        d->node = w->node;
        d->fd = img->buses[w->bus].fd ? 1u : 0u;
        d->cia = ENDLESS_CIA402_UNKNOWN;
    }
    ds->master_node = fw->params.master_node != 0u ? fw->params.master_node : 127u;
    for (uint8_t i = 0; i < fw->m; i++) {
        if (ds->drive[i].node == ds->master_node || ds->master_node > 127u) {
            const endless_status_t st = refuse_init(
                why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_MASTER_NODE, -1, ds->master_node, 127);
            if (why != NULL) {
                why->aux[0] = ds->drive[i].bus;
            }
            return st;
        }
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

uint32_t endless_fw_data_bitrate(const endless_image_bus_t *bus, uint32_t fd_data_bps)
{
    if (bus == NULL || !bus->fd) {
        return bus != NULL ? bus->bitrate : 0u;
    }
    if (bus->fd_data_bitrate != 0u) {
        return bus->fd_data_bitrate;
    }
    return fd_data_bps != 0u ? fd_data_bps : bus->bitrate;
}

/* bit-rate switch on the FD frames of a bus that has a data bit rate above the nominal one */
static uint8_t bus_brs(const endless_fw_t *fw, uint8_t b)
{
    const endless_image_bus_t *bus = &fw->img->buses[b];
    return bus->fd && endless_fw_data_bitrate(bus, fw->params.fd_data_bitrate) > bus->bitrate
               ? ENDLESS_CAN_FLAG_BRS
               : 0u;
}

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
        /* the drives' heartbeats and the master's own (one per bus) */
        const double hb_bits = (d + 1.0) * (double)endless_canopen_frame_bits(1) * hb_per_s;
        double load = 0.0;
        if (bus->fd) {
            const uint32_t dbps = endless_fw_data_bitrate(bus, fd_data_bps);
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

/* ---- start-up: the probe before any reset (INIT) ------------------------------------------- */

static void send_sdo(endless_fw_t *fw, endless_fw_output_t *out, const endless_fw_drive_t *d,
                     const endless_sdo_t *s)
{
    endless_can_frame_t f;
    if (endless_canopen_encode_sdo(d->node, 1, s, &f) == ENDLESS_OK) {
        fw_tx(fw, out, d->bus, &f);
    }
}

/* CiA 301: a client that gives up a transfer tells the server (abort 0x05040000) */
static void send_sdo_timeout_abort(endless_fw_t *fw, endless_fw_output_t *out,
                                   const endless_fw_drive_t *d, uint16_t index, uint8_t sub)
{
    endless_sdo_t a;
    memset(&a, 0, sizeof a);
    a.cmd = ENDLESS_SDO_ABORT;
    a.index = index;
    a.subindex = sub;
    a.value = ENDLESS_CANOPEN_SDO_ABORT_TIMEOUT;
    send_sdo(fw, out, d, &a);
}

static void send_nmt(endless_fw_t *fw, endless_fw_output_t *out, const endless_fw_drive_t *d,
                     uint8_t cmd)
{
    endless_can_frame_t f;
    if (endless_canopen_encode_nmt(cmd, d->node, &f) == ENDLESS_OK) {
        fw_tx(fw, out, d->bus, &f);
    }
}

static void ask_statusword(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_drive_t *d)
{
    endless_sdo_t s;
    memset(&s, 0, sizeof s);
    s.cmd = ENDLESS_SDO_UPLOAD_REQ;
    s.index = ENDLESS_CANOPEN_OD_STATUSWORD;
    send_sdo(fw, out, d, &s);
    d->probe_sent_us = fw->now_us;
}

/* a drive whose power stage is on: resetting its communication could trigger its
 * communication-loss reaction with a load on the cable */
static int cia_powered(endless_cia402_state_t s)
{
    return s == ENDLESS_CIA402_SWITCHED_ON || s == ENDLESS_CIA402_OPERATION_ENABLED ||
           s == ENDLESS_CIA402_QUICK_STOP_ACTIVE || s == ENDLESS_CIA402_FAULT_REACTION_ACTIVE;
}

static void probed(endless_fw_t *fw, endless_fw_output_t *out, int i, uint8_t detail)
{
    endless_fw_drive_t *d = &fw->drives.drive[i];
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_DRIVE_PROBED, &fw->drives, i);
    v.detail = detail;
    v.value = (double)d->statusword;
    v.arg = (int16_t)d->cia;
    fw_push_event(fw, out, &v);
    if (detail == ENDLESS_FW_DETAIL_PROBE_KEPT) {
        /* out of operational (no reset: the drive keeps its state and holds its target) */
        d->kept_enabled = 1;
        send_nmt(fw, out, d, ENDLESS_CANOPEN_NMT_PREOP);
        d->probe = ENDLESS_FW_PROBE_DONE;
    } else {
        d->kept_enabled = 0;
        send_nmt(fw, out, d, ENDLESS_CANOPEN_NMT_RESET_COMM);
        d->probe = ENDLESS_FW_PROBE_BOOT;
    }
}

static void probe_answer(endless_fw_t *fw, endless_fw_output_t *out, int i, const endless_sdo_t *s)
{
    endless_fw_drive_t *d = &fw->drives.drive[i];
    if ((d->probe != ENDLESS_FW_PROBE_WAIT && d->probe != ENDLESS_FW_PROBE_WAIT2) ||
        s->index != ENDLESS_CANOPEN_OD_STATUSWORD || s->subindex != 0u) {
        return;
    }
    if (s->cmd == ENDLESS_SDO_UPLOAD_RSP) {
        d->statusword = (uint16_t)s->value;
        d->cia = endless_cia402_decode_statusword(d->statusword);
        d->cia_since_us = fw->now_us;
        probed(fw, out, i, cia_powered(d->cia) ? ENDLESS_FW_DETAIL_PROBE_KEPT : 0u);
    } else if (s->cmd == ENDLESS_SDO_ABORT) {
        probed(fw, out, i, 0u); /* no statusword: not a drive to keep (0x1000 decides later) */
    }
}

int fw_drives_probe(endless_fw_t *fw, endless_fw_output_t *out)
{
    const uint64_t tmo = (uint64_t)fw->params.sdo_timeout_ms * 1000u;
    uint8_t all = 1;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &fw->drives.drive[i];
        switch (d->probe) {
        case ENDLESS_FW_PROBE_ASK:
            ask_statusword(fw, out, d);
            d->probe = ENDLESS_FW_PROBE_WAIT;
            break;
        case ENDLESS_FW_PROBE_WAIT:
            if (fw->now_us - d->probe_sent_us > tmo) {
                /* a stopped node answers no SDO: to pre-operational (no reset), ask again */
                send_sdo_timeout_abort(fw, out, d, ENDLESS_CANOPEN_OD_STATUSWORD, 0);
                send_nmt(fw, out, d, ENDLESS_CANOPEN_NMT_PREOP);
                ask_statusword(fw, out, d);
                d->probe = ENDLESS_FW_PROBE_WAIT2;
            }
            break;
        case ENDLESS_FW_PROBE_WAIT2:
            if (fw->now_us - d->probe_sent_us > tmo) {
                send_sdo_timeout_abort(fw, out, d, ENDLESS_CANOPEN_OD_STATUSWORD, 0);
                probed(fw, out, i, ENDLESS_FW_DETAIL_PROBE_SILENT);
            }
            break;
        default: break;
        }
        if (d->probe != ENDLESS_FW_PROBE_DONE) {
            all = 0;
        }
    }
    return all;
}

/* ---- start-up configuration (PREOP) ------------------------------------------------------- */

/* what the answer of a start-up transfer is checked against */
enum {
    CHECK_NONE = 0,   /* a download: confirmed */
    CHECK_DEVICE = 1, /* upload: low word = 402 */
    CHECK_ID = 2,     /* upload: = expect when the profile compares it, else recorded */
    CHECK_MODES = 3,  /* upload: bits of mask set */
    CHECK_EQUAL = 4   /* upload: = expect (a read-back) */
};

typedef struct {
    endless_sdo_t req;
    uint8_t check;
    uint8_t compare; /* CHECK_ID: the profile compares this field */
    uint32_t expect;
} startup_step_t;

static void step_down(startup_step_t *t, uint16_t index, uint8_t sub, uint8_t size, uint32_t v)
{
    memset(t, 0, sizeof *t);
    t->req.cmd = ENDLESS_SDO_DOWNLOAD_REQ;
    t->req.index = index;
    t->req.subindex = sub;
    t->req.size = size;
    t->req.value = size == 4u ? v : (v & ((1u << (8u * size)) - 1u));
}

static void step_up(startup_step_t *t, uint16_t index, uint8_t sub, uint8_t check, uint32_t expect)
{
    memset(t, 0, sizeof *t);
    t->req.cmd = ENDLESS_SDO_UPLOAD_REQ;
    t->req.index = index;
    t->req.subindex = sub;
    t->check = check;
    t->expect = expect;
}

void fw_drives_stop_objects(const endless_fw_t *fw, uint8_t i, endless_fw_stop_objects_t *o)
{
    /* the one place of the drives' own stop: the quick-stop ramp on every drive, at the
     * winch's acceleration limit; option 6 holds the platform (power on) once stopped */
    const endless_fw_drive_t *d = &fw->drives.drive[i];
    o->quick_stop_option = 6;
    o->abort_connection = 3; /* heartbeat of the master lost: quick stop */
    const double a = fw->img->winch[i].max_accel_mps2 * d->winch.counts_per_m;
    o->quick_stop_decel_cnt_s2 = a >= 4294967295.0 ? 4294967295u : (uint32_t)lround(a);
}

/* the software position limits (0x607D) from the range of cable lengths in the frame box,
 * in the counts of winch w */
static void position_limits_of(const endless_fw_t *fw, uint8_t i, const endless_fw_winch_t *w,
                               int32_t lim[2])
{
    const endless_image_t *img = fw->img;
    double d2 = 0.0;
    for (int k = 0; k < 3; k++) {
        const double a = img->model.base[i][k];
        const double c = a < img->frame_min_m[k]   ? img->frame_min_m[k]
                         : a > img->frame_max_m[k] ? img->frame_max_m[k]
                                                   : a;
        d2 += (a - c) * (a - c);
    }
    const double lo = fmax(0.0, sqrt(d2) - fw->motion.b_norm_m[i]);
    int32_t a = 0, b = 0;
    (void)endless_fw_winch_counts(w, lo, &a);
    (void)endless_fw_winch_counts(w, w->max_length_m, &b);
    lim[0] = a < b ? a : b;
    lim[1] = a < b ? b : a;
}

static void position_limits(const endless_fw_t *fw, uint8_t i, int32_t lim[2])
{
    position_limits_of(fw, i, &fw->drives.drive[i].winch, lim);
}

static uint8_t drive_steps(const endless_fw_t *fw, uint8_t i)
{
    return (uint8_t)(ENDLESS_FW_SDO_STEPS + fw->img->drive[i].n_sdo);
}

/* the k-th start-up transfer of drive i (docs/can-protocol.md "Start-up sequence") */
static void startup_step(const endless_fw_t *fw, uint8_t i, uint8_t k, startup_step_t *t)
{
    const endless_fw_drive_t *d = &fw->drives.drive[i];
    const endless_image_drive_t *p = &fw->img->drive[i];
    static const uint32_t rmap[ENDLESS_CANOPEN_PDO1_ENTRIES] = {
        ENDLESS_CANOPEN_RPDO1_MAP_0, ENDLESS_CANOPEN_RPDO1_MAP_1, ENDLESS_CANOPEN_RPDO1_MAP_2};
    static const uint32_t tmap[ENDLESS_CANOPEN_PDO1_ENTRIES] = {
        ENDLESS_CANOPEN_TPDO1_MAP_0, ENDLESS_CANOPEN_TPDO1_MAP_1, ENDLESS_CANOPEN_TPDO1_MAP_2};
    if (k == 0u) {
        step_up(t, 0x1000u, 0, CHECK_DEVICE, ENDLESS_CANOPEN_DEVICE_PROFILE_402);
        return;
    }
    if (k <= 4u) {
        static const uint32_t bit[4] = {ENDLESS_IMAGE_ID_VENDOR, ENDLESS_IMAGE_ID_PRODUCT,
                                        ENDLESS_IMAGE_ID_REVISION, ENDLESS_IMAGE_ID_SERIAL};
        const uint32_t want[4] = {p->vendor_id, p->product_code, p->revision, p->serial};
        step_up(t, ENDLESS_CANOPEN_OD_IDENTITY, k, CHECK_ID, want[k - 1u]);
        t->compare = (p->id_check & bit[k - 1u]) != 0u ? 1u : 0u;
        return;
    }
    if (k == 5u) {
        step_up(t, ENDLESS_CANOPEN_OD_SUPPORTED_MODES, 0, CHECK_MODES,
                ENDLESS_CANOPEN_MODES_CSP_BIT);
        return;
    }
    if (k < 30u) {
        /* 6..17 RPDO1, 18..29 TPDO1: disable, count 0, entries, count, type, enable; then
         * the mapping read back */
        const int tx = k >= 18u;
        const uint8_t j = (uint8_t)(k - (tx ? 18u : 6u));
        const uint16_t map = tx ? ENDLESS_CANOPEN_OD_TPDO1_MAP : ENDLESS_CANOPEN_OD_RPDO1_MAP;
        const uint32_t *e = tx ? tmap : rmap;
        const uint8_t type = tx ? p->tpdo_type : p->rpdo_type;
        const uint8_t n = (uint8_t)ENDLESS_CANOPEN_PDO1_ENTRIES;
        if (j < ENDLESS_CANOPEN_PDO1_CONFIG_STEPS) {
            memset(t, 0, sizeof *t);
            (void)endless_canopen_pdo1_config(d->node, tx, type, j, &t->req);
            return;
        }
        switch (j) {
        case 8: step_up(t, map, 0, CHECK_EQUAL, n); return;
        default: step_up(t, map, (uint8_t)(j - 8u), CHECK_EQUAL, e[j - 9u]); return;
        }
    }
    endless_fw_stop_objects_t so;
    fw_drives_stop_objects(fw, i, &so);
    int32_t lim[2];
    switch (k) {
    case 30: step_down(t, ENDLESS_CANOPEN_OD_CYCLE_PERIOD, 0, 4, fw->period_us); return;
    case 31: {
        const double hb = fw->img->control.heartbeat_timeout_ms;
        const uint32_t ms = hb >= 65535.0 ? 65535u : (uint32_t)ceil(hb);
        step_down(t, ENDLESS_CANOPEN_OD_CONSUMER_HEARTBEAT, 1, 4,
                  ((uint32_t)fw->drives.master_node << 16) | ms);
        return;
    }
    case 32:
        step_down(t, ENDLESS_CANOPEN_OD_ABORT_CONNECTION, 0, 2,
                  (uint16_t)(int16_t)so.abort_connection);
        return;
    case 33:
        step_down(t, ENDLESS_CANOPEN_OD_QUICK_STOP_OPTION, 0, 2,
                  (uint16_t)(int16_t)so.quick_stop_option);
        return;
    case 34:
        step_down(t, ENDLESS_CANOPEN_OD_QUICK_STOP_DECEL, 0, 4, so.quick_stop_decel_cnt_s2);
        return;
    case 35: {
        /* the torque that holds f_max: the drive's own force limit, independent of ours */
        const double pm = ceil(fw->img->model.f_max[i] * d->winch.permille_per_n);
        step_down(t, ENDLESS_CANOPEN_OD_MAX_TORQUE, 0, 2,
                  pm >= 65535.0 ? 65535u : (uint32_t)(pm < 1.0 ? 1.0 : pm));
        return;
    }
    case 36:
    case 37:
        position_limits(fw, i, lim);
        step_down(t, ENDLESS_CANOPEN_OD_SW_POSITION_LIMIT, (uint8_t)(k - 35u), 4,
                  (uint32_t)lim[k - 36u]);
        return;
    case 38:
        step_down(t, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, ENDLESS_CANOPEN_MODE_CSP);
        return;
    case 39:
        step_down(t, ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER, 0, 2, fw->params.heartbeat_producer_ms);
        return;
    case 40:
        step_down(t, ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 1, 1, fw->drives.interp_value);
        return;
    case 41:
        step_down(t, ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 2, 1,
                  (uint8_t)(fw->drives.interp_exp + 256));
        return;
    default: {
        const endless_image_sdo_t *x = &p->sdo[k - ENDLESS_FW_SDO_STEPS];
        step_down(t, x->index, x->subindex, x->size, x->value);
        return;
    }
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
    v->aux[1] = want->cmd == ENDLESS_SDO_UPLOAD_REQ ? 1.0 : 0.0;
}

/* the mismatch fault of an upload; 0 when the value is what the step expects */
static int mismatch(endless_fw_t *fw, endless_fw_output_t *out, int i, const startup_step_t *t,
                    uint32_t found)
{
    uint8_t detail = 0;
    double expect = (double)t->expect;
    switch (t->check) {
    case CHECK_DEVICE:
        if ((found & 0xFFFFu) != t->expect) {
            detail = ENDLESS_FW_DETAIL_MISMATCH_DEVICE_TYPE;
        }
        break;
    case CHECK_ID:
        fw->drives.drive[i].identity[t->req.subindex - 1u] = found;
        if (t->compare && found != t->expect) {
            detail = ENDLESS_FW_DETAIL_MISMATCH_IDENTITY;
        }
        break;
    case CHECK_MODES:
        if ((found & t->expect) != t->expect) {
            detail = ENDLESS_FW_DETAIL_MISMATCH_MODES;
        }
        break;
    case CHECK_EQUAL:
        if (found != t->expect) {
            detail = ENDLESS_FW_DETAIL_MISMATCH_READBACK;
        }
        break;
    default: break;
    }
    if (detail == 0u) {
        return 0;
    }
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_DRIVE_MISMATCH, &fw->drives, i);
    v.detail = detail;
    v.value = (double)found;
    v.limit = expect;
    v.aux[0] = (double)t->req.index;
    v.aux[1] = (double)t->req.subindex;
    fw_fault(fw, out, &v);
    return 1;
}

static void sdo_answer(endless_fw_t *fw, endless_fw_output_t *out, int i, const endless_sdo_t *s)
{
    endless_fw_drive_t *d = &fw->drives.drive[i];
    if (d->probe != ENDLESS_FW_PROBE_DONE) {
        probe_answer(fw, out, i, s);
        return;
    }
    if (!d->sdo_pending || d->sdo_step >= drive_steps(fw, (uint8_t)i)) {
        return;
    }
    startup_step_t t;
    startup_step(fw, (uint8_t)i, d->sdo_step, &t);
    if (s->index != t.req.index || s->subindex != t.req.subindex) {
        return;
    }
    if (s->cmd == ENDLESS_SDO_ABORT) {
        d->sdo_pending = 0;
        endless_fw_event_t v;
        sdo_verdict(fw, i, &t.req, 0, (double)s->value, &v);
        fw_fault(fw, out, &v);
        return;
    }
    const int upload = t.req.cmd == ENDLESS_SDO_UPLOAD_REQ;
    if (s->cmd != (upload ? ENDLESS_SDO_UPLOAD_RSP : ENDLESS_SDO_DOWNLOAD_RSP)) {
        return;
    }
    d->sdo_pending = 0;
    d->sdo_tries = 0;
    if (upload && mismatch(fw, out, i, &t, s->value)) {
        return;
    }
    if (t.req.index == ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER) {
        d->hb_monitored = 1;
        d->hb_last_us = fw->now_us;
    }
    d->sdo_step++;
    if (d->sdo_step == drive_steps(fw, (uint8_t)i)) {
        d->configured = 1;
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
        if (!d->configured) {
            all_configured = 0;
            startup_step_t t;
            startup_step(fw, i, d->sdo_step, &t);
            const uint64_t tmo = (uint64_t)fw->params.sdo_timeout_ms * 1000u;
            if (d->sdo_pending && fw->now_us - d->sdo_sent_us > tmo) {
                send_sdo_timeout_abort(fw, out, d, t.req.index, t.req.subindex);
                if (d->sdo_tries >= 2u) {
                    endless_fw_event_t v;
                    sdo_verdict(fw, i, &t.req, ENDLESS_FW_DETAIL_SDO_TIMEOUT, 0.0, &v);
                    fw_fault(fw, out, &v);
                    return 0;
                }
                d->sdo_pending = 0;
            }
            if (!d->sdo_pending) {
                send_sdo(fw, out, d, &t.req);
                d->sdo_pending = 1;
                d->sdo_sent_us = fw->now_us;
                d->sdo_tries++;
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
                send_nmt(fw, out, d, ENDLESS_CANOPEN_NMT_START);
                d->operational = 1;
            }
        }
    }
    return (all_configured && all_operational) ? 1 : 0;
}

void fw_drives_master_heartbeat(endless_fw_t *fw, endless_fw_output_t *out)
{
    endless_fw_drives_t *ds = &fw->drives;
    if (fw->now_us < ds->master_hb_next_us && ds->master_hb_next_us != 0u) {
        return;
    }
    const uint64_t period = (uint64_t)fw->params.heartbeat_producer_ms * 1000u;
    ds->master_hb_next_us =
        (ds->master_hb_next_us == 0u ? fw->now_us : ds->master_hb_next_us) + period;
    if (ds->master_hb_next_us <= fw->now_us) {
        ds->master_hb_next_us = fw->now_us + period; /* after a stall: one, not a burst */
    }
    const endless_fw_state_t s = fw->sup.state;
    const uint8_t state =
        (s == ENDLESS_FW_STATE_INIT || s == ENDLESS_FW_STATE_PREOP || s == ENDLESS_FW_STATE_STOPPED)
            ? ENDLESS_CANOPEN_HB_PREOP
            : ENDLESS_CANOPEN_HB_OPERATIONAL;
    for (uint8_t b = 0; b < fw->img->n_buses; b++) {
        endless_can_frame_t f;
        if (endless_canopen_encode_heartbeat(ds->master_node, state, &f) == ENDLESS_OK) {
            fw_tx(fw, out, b, &f);
        }
    }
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

/* when a frame arrived: the port's receive stamp, or now when it has none or one from the
 * future */
static uint64_t rx_time(const endless_fw_t *fw, uint64_t rx_us)
{
    return (rx_us != 0u && rx_us <= fw->now_us) ? rx_us : fw->now_us;
}

static void receive_heartbeat(endless_fw_t *fw, endless_fw_output_t *out, int i,
                              const endless_can_frame_t *f, uint64_t rx_us)
{
    endless_fw_drive_t *d = &fw->drives.drive[i];
    uint8_t n = 0;
    uint8_t s = 0;
    if (endless_canopen_decode_heartbeat(f, &n, &s) != ENDLESS_OK) {
        return;
    }
    /* when it arrived (the port's receive stamp), so that a heartbeat that waited in the
     * socket through a stall of the loop does not count as fresh; never later than now and
     * never earlier than the last one */
    const uint64_t at = rx_time(fw, rx_us);
    if (!d->hb_seen || at > d->hb_last_us) {
        d->hb_last_us = at;
    }
    if (!d->hb_seen) {
        d->hb_seen = 1;
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_DRIVE_SEEN, &fw->drives, i);
        v.value = (double)s;
        fw_push_event(fw, out, &v);
    }
    d->hb_state = s;
    if (d->probe == ENDLESS_FW_PROBE_BOOT && s == ENDLESS_CANOPEN_HB_BOOTUP) {
        d->probe = ENDLESS_FW_PROBE_DONE; /* its reset communication is through */
    }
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

/* bus-off recovery (docs/safety.md): the first bus-off frame of a bus asks the port for a
 * controller restart (out->bus_restart; the fault itself is the monitor's); its restart frame
 * brings the bus back: its drives lost their communication and may have reacted by
 * themselves (0x6007), so their state is read again by the crash-safe probe and they are
 * configured again, at the operator's fault reset, never by themselves */
static void bus_off_or_restart(endless_fw_t *fw, uint8_t b, uint32_t err_class,
                               endless_fw_output_t *out)
{
    endless_fw_drives_t *ds = &fw->drives;
    if ((err_class & ENDLESS_CAN_ERR_BUSOFF) != 0u) {
        if (!ds->bus_off[b]) {
            ds->bus_off[b] = 1;
            out->bus_restart |= 1u << b;
        }
        return;
    }
    if ((err_class & ENDLESS_CAN_ERR_RESTARTED) == 0u || !ds->bus_off[b]) {
        return;
    }
    ds->bus_off[b] = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &ds->drive[i];
        if (d->bus == b) {
            endless_fw_drives_forget_config(d);
            d->probe = ENDLESS_FW_PROBE_ASK;
        }
    }
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_BUS_RESTARTED, NULL, -1);
    v.bus = (int8_t)b;
    fw_push_event(fw, out, &v);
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
        bus_off_or_restart(fw, rx->bus, f->id, out);
        endless_fw_event_t v;
        if (endless_fw_mon_error_frame(&fw->mon, rx->bus, f->id, rx_time(fw, rx->rx_us),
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
    case ENDLESS_CANOPEN_KIND_HEARTBEAT: receive_heartbeat(fw, out, i, f, rx->rx_us); break;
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
        f[i].flags = (uint8_t)(f[i].flags | bus_brs(fw, d->bus));
        fw_tx(fw, out, d->bus, &f[i]);
    }
    /* one-cycle pipeline (docs/can-protocol.md): these RPDOs are on the bus well before the
     * SYNC of the next cycle's top, at which the synchronous drives apply them */
    fw->drives.sync_due = (any_op || fw->sup.state == ENDLESS_FW_STATE_ENABLING) ? 1u : 0u;
}

uint32_t fw_drives_sync_frames(const endless_fw_t *fw, endless_fw_frame_t tx[])
{
    uint32_t n = 0;
    for (uint8_t b = 0; b < fw->img->n_buses; b++) {
        endless_can_frame_t sync;
        if (endless_canopen_encode_sync(fw->img->buses[b].fd ? 1u : 0u, &sync) == ENDLESS_OK) {
            sync.flags = (uint8_t)(sync.flags | bus_brs(fw, b));
            tx[n].bus = b;
            tx[n].rx_us = 0;
            tx[n].frame = sync;
            n++;
        }
    }
    return n;
}

/* ---- calibration ------------------------------------------------------------------------- */

int endless_fw_calibration_ready(const endless_fw_t *fw)
{
    if (fw == NULL || !fw->params.calibrating || fw->sup.state != ENDLESS_FW_STATE_PREOP) {
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drives.drive[i];
        if (!d->configured || d->operational != 2u || !d->tpdo_seen) {
            return 0;
        }
    }
    return 1;
}

endless_status_t endless_fw_calibrate(endless_fw_t *fw, const double pose[6], int32_t home_cnt[],
                                      endless_fw_event_t *why)
{
    if (fw == NULL || pose == NULL || home_cnt == NULL) {
        return ENDLESS_E_ARG;
    }
    for (int k = 0; k < 6; k++) {
        if (!isfinite(pose[k])) {
            return ENDLESS_E_ARG;
        }
    }
    if (!endless_fw_calibration_ready(fw)) {
        return ENDLESS_E_STATE;
    }
    endless_fw_data_t *data = &fw->motion.chk_data;
    const endless_status_t st = fw_ik6(fw, data, pose);
    if (st != ENDLESS_OK) {
        if (why != NULL) {
            endless_fw_verdict(
                why, st == ENDLESS_E_NONFINITE ? ENDLESS_FW_EV_NONFINITE : ENDLESS_FW_EV_IK,
                &fw->drives, -1);
            why->arg = (int16_t)st;
        }
        return ENDLESS_E_RANGE;
    }
    int32_t h[ENDLESS_MAX_CABLES];
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drives.drive[i];
        endless_fw_winch_t w = d->winch;
        w.home_cnt = 0;
        int32_t c = 0;
        /* the length the drive's counts measure: the pulley-aware IK (the model carries the
         * pulleys), unstretched at the tension the firmware assumes before its first command
         * (f_min, as motion.c does) */
        const double l = fw_unstretched(fw, i, (double)data->length[i], fw->img->model.f_min[i]);
        endless_status_t cs = endless_fw_winch_counts(&w, l, &c);
        const int64_t home = (int64_t)d->actual_pos_cnt - (int64_t)c;
        const int64_t far = home + (int64_t)w.pos_sign * (int64_t)w.max_cnt;
        int ok = cs == ENDLESS_OK && home <= (1 << 30) && home >= -(1 << 30) && far <= INT32_MAX &&
                 far >= INT32_MIN;
        if (ok) {
            int32_t lim[2];
            w.home_cnt = (int32_t)home;
            position_limits_of(fw, i, &w, lim);
            ok = d->actual_pos_cnt >= lim[0] && d->actual_pos_cnt <= lim[1];
        }
        if (!ok) {
            if (why != NULL) {
                (void)refuse_init(why, ENDLESS_E_RANGE, ENDLESS_FW_DETAIL_INIT_CALIBRATION, i,
                                  (double)home, (double)(1 << 30));
                why->aux[0] = l;
                why->aux[1] = (double)d->actual_pos_cnt;
            }
            return ENDLESS_E_RANGE;
        }
        h[i] = (int32_t)home;
    }
    memcpy(home_cnt, h, sizeof h[0] * fw->m);
    return ENDLESS_OK;
}
