/* clock_gettime for the step time of the benchmark */
#define _POSIX_C_SOURCE 200809L
#include "fwharness.h"

#include <math.h>
#include <string.h>
#include <time.h>

#include "robots.h"

const double fwh_centre[6] = {0.0, 0.0, 1.2, 0.0, 0.0, 0.0};

static const endless_image_t *g_last_img;

const char *fwh_text(const endless_fw_event_t *e)
{
    static char buf[4][ENDLESS_FW_TEXT_LEN * 2];
    static unsigned k;
    char *b = buf[k++ % 4u];
    const char *names[ENDLESS_IMAGE_MAX_BUSES] = {0};
    uint8_t n = 0;
    if (g_last_img != NULL) {
        n = g_last_img->n_buses;
        for (uint8_t i = 0; i < n && i < ENDLESS_IMAGE_MAX_BUSES; i++) {
            names[i] = g_last_img->buses[i].name;
        }
    }
    (void)endless_fw_event_text(e, names, n, b, sizeof buf[0]);
    return b;
}

void fwh_image(fwh_t *h)
{
    g_last_img = &h->img;
    endless_image_t *img = &h->img;
    memset(img, 0, sizeof *img);
    img->version = ENDLESS_IMAGE_VERSION;
    strcpy(img->robot_name, "z12-test");
    endless_test_z12_paper(&img->model, 100.0);
    for (int i = 0; i < 12; i++) {
        endless_image_winch_t *w = &img->winch[i];
        w->bus = (uint8_t)(i / 4);
        w->node = (uint8_t)(10 + i % 4);
        w->drum_radius_m = 0.05;
        w->gear_ratio = 10.0;
        w->encoder_counts_per_rev = 4096;
        w->rated_torque_nm = 0.5;
        w->max_speed_mps = 1.0;
        w->max_accel_mps2 = 5.0;
    }
    img->n_buses = 3;
    for (int b = 0; b < 3; b++) {
        img->buses[b].name[0] = 'c';
        img->buses[b].name[1] = 'a';
        img->buses[b].name[2] = 'n';
        img->buses[b].name[3] = (char)('0' + b);
        img->buses[b].bitrate = 1000000;
        img->buses[b].fd = 0;
    }
    img->control.rate_hz = 500.0;
    img->control.max_cable_speed_mps = 0.5;
    img->control.tracking_tolerance_m = 0.01;
    img->control.heartbeat_timeout_ms = 100.0;
    img->control.bus_load_limit = 0.7;
    img->platform_mass_kg = 0.0;
    for (int k = 0; k < 3; k++) {
        img->frame_min_m[k] = k == 2 ? 0.0 : -2.0;
        img->frame_max_m[k] = k == 2 ? 3.0 : 2.0;
    }
    img->cable_diameter_m = 0.002;
    img->orientation.min_rad[2] = -3.14159265358979323846;
    img->orientation.max_rad[2] = 3.14159265358979323846;
    img->orientation.n[0] = 1;
    img->orientation.n[1] = 1;
    img->orientation.n[2] = 36;
    img->orientation.full_turn[2] = 1;
    memset(h->ws_bits, 0xFF, sizeof h->ws_bits);
    memset(h->if_bits, 0xFF, sizeof h->if_bits);
    endless_image_map_t *maps[2] = {&img->workspace, &img->interference};
    for (int k = 0; k < 2; k++) {
        maps[k]->origin_m[0] = -1.0;
        maps[k]->origin_m[1] = -1.0;
        maps[k]->origin_m[2] = 0.4;
        maps[k]->cell_m = 0.05;
        maps[k]->nx = maps[k]->ny = maps[k]->nz = FWH_MAP_N;
    }
    img->workspace.bits = h->ws_bits;
    img->interference.bits = h->if_bits;
}

void fwh_map_set(fwh_t *h, const double p[3], int value)
{
    const endless_image_map_t *m = &h->img.workspace;
    uint32_t idx[3];
    for (int a = 0; a < 3; a++)
        idx[a] = (uint32_t)floor((p[a] - m->origin_m[a]) / m->cell_m + 0.5);
    const uint32_t b = idx[0] + FWH_MAP_N * (idx[1] + FWH_MAP_N * idx[2]);
    if (value)
        h->ws_bits[b / 8] = (uint8_t)(h->ws_bits[b / 8] | (1u << (b % 8)));
    else
        h->ws_bits[b / 8] = (uint8_t)(h->ws_bits[b / 8] & ~(1u << (b % 8)));
}

static void drive_tx(fwh_t *h, const fwh_drive_t *d, const endless_can_frame_t *f)
{
    if (d->silent || h->n_rx >= FWH_MAX_RX)
        return;
    h->rx[h->n_rx].bus = d->bus;
    h->rx[h->n_rx].frame = *f;
    h->n_rx++;
}

int fwh_init(fwh_t *h)
{
    memset(h, 0, sizeof *h);
    fwh_image(h);
    endless_fw_params_default(&h->params);
    const endless_status_t st = endless_fw_init(&h->fw, &h->img, &h->params, NULL);
    /* drives: already powered, in pre-operational, at the lengths of the centre pose */
    endless_data_f64_t data;
    endless_data_init_f64(&h->img.model, &data, NULL);
    endless_pose_f64_t pose;
    endless_test_pose_f64(fwh_centre[0], fwh_centre[1], fwh_centre[2], 0, 0, 0, &pose);
    endless_ik_f64(&h->img.model, &pose, &data);
    for (int i = 0; i < h->img.model.m; i++) {
        fwh_drive_t *d = &h->drive[i];
        d->bus = h->img.winch[i].bus;
        d->node = h->img.winch[i].node;
        d->nmt = ENDLESS_CANOPEN_HB_PREOP;
        d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED;
        const double cpm = 4096.0 * 10.0 / (2.0 * 3.14159265358979323846 * 0.05);
        d->pos_cnt = (int32_t)lround(data.length[i] * cpm);
        d->target_cnt = d->pos_cnt;
    }
    h->now_us = 1000000;
    return (int)st;
}

static fwh_drive_t *find(fwh_t *h, uint8_t bus, uint8_t node)
{
    for (int i = 0; i < h->img.model.m; i++)
        if (h->drive[i].bus == bus && h->drive[i].node == node)
            return &h->drive[i];
    return NULL;
}

static void bootup(fwh_t *h, fwh_drive_t *d)
{
    endless_can_frame_t f;
    d->nmt = ENDLESS_CANOPEN_HB_PREOP;
    d->hb_ms = 0;
    endless_canopen_encode_heartbeat(d->node, ENDLESS_CANOPEN_HB_BOOTUP, &f);
    drive_tx(h, d, &f);
}

void fwh_reboot(fwh_t *h, int i)
{
    fwh_drive_t *d = &h->drive[i];
    d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED;
    d->cw = d->prev_cw = 0;
    d->mode = 0;
    bootup(h, d);
}

static void drive_sdo(fwh_t *h, fwh_drive_t *d, const endless_sdo_t *s)
{
    if (d->ignore_sdo || s->cmd != ENDLESS_SDO_DOWNLOAD_REQ)
        return;
    d->sdo_writes++;
    endless_sdo_t r = *s;
    endless_can_frame_t f;
    if (s->index == d->abort_index && d->abort_index != 0u) {
        r.cmd = ENDLESS_SDO_ABORT;
        r.value = ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
    } else {
        r.cmd = ENDLESS_SDO_DOWNLOAD_RSP;
        r.value = 0;
        if (s->index == ENDLESS_CANOPEN_OD_MODE_OF_OPERATION)
            d->mode = (int8_t)s->value;
        else if (s->index == ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER)
            d->hb_ms = (uint16_t)s->value;
        else if (s->index == ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD && s->subindex == 1)
            d->interp_v = (uint8_t)s->value;
        else if (s->index == ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD && s->subindex == 2)
            d->interp_e = (int8_t)(s->value > 127 ? (int)s->value - 256 : (int)s->value);
    }
    endless_canopen_encode_sdo(d->node, 0, &r, &f);
    drive_tx(h, d, &f);
}

/* one frame from the firmware on a bus */
static void deliver(fwh_t *h, const endless_fw_frame_t *ff)
{
    endless_canopen_kind_t kind;
    uint8_t node = 0;
    endless_canopen_classify(&ff->frame, &kind, &node);
    if (kind == ENDLESS_CANOPEN_KIND_NMT) {
        uint8_t cmd = 0, target = 0;
        if (endless_canopen_decode_nmt(&ff->frame, &cmd, &target) != ENDLESS_OK)
            return;
        for (int i = 0; i < h->img.model.m; i++) {
            fwh_drive_t *d = &h->drive[i];
            if (d->bus != ff->bus || (target != 0 && target != d->node))
                continue;
            if (cmd == ENDLESS_CANOPEN_NMT_RESET_COMM || cmd == ENDLESS_CANOPEN_NMT_RESET)
                bootup(h, d);
            else if (cmd == ENDLESS_CANOPEN_NMT_START)
                d->nmt = ENDLESS_CANOPEN_HB_OPERATIONAL;
            else if (cmd == ENDLESS_CANOPEN_NMT_PREOP)
                d->nmt = ENDLESS_CANOPEN_HB_PREOP;
            else if (cmd == ENDLESS_CANOPEN_NMT_STOP)
                d->nmt = ENDLESS_CANOPEN_HB_STOPPED;
        }
        return;
    }
    if (kind == ENDLESS_CANOPEN_KIND_SDO_RX) {
        fwh_drive_t *d = find(h, ff->bus, node);
        endless_sdo_t s;
        uint8_t n = 0, dir = 0;
        if (d != NULL && endless_canopen_decode_sdo(&ff->frame, &n, &dir, &s) == ENDLESS_OK)
            drive_sdo(h, d, &s);
        return;
    }
    if (kind == ENDLESS_CANOPEN_KIND_RPDO1) {
        fwh_drive_t *d = find(h, ff->bus, node);
        endless_canopen_rpdo1_t v;
        uint8_t n = 0;
        if (d == NULL || endless_canopen_decode_rpdo1(&ff->frame, &n, &v) != ENDLESS_OK)
            return;
        if (d->nmt != ENDLESS_CANOPEN_HB_OPERATIONAL)
            return;
        d->rpdos++;
        if (!d->no_enable) {
            d->prev_cw = d->cw;
            d->cw = v.controlword;
            d->cia = endless_cia402_next(d->cia, d->prev_cw, d->cw);
            if (d->cia == ENDLESS_CIA402_QUICK_STOP_ACTIVE)
                d->cia = ENDLESS_CIA402_QUICK_STOP_ACTIVE; /* stays until disable voltage */
        }
        d->target_cnt = v.target_pos_cnt;
        d->torque_permille = v.torque_offset_permille;
        return;
    }
    if (kind == ENDLESS_CANOPEN_KIND_SYNC) {
        for (int i = 0; i < h->img.model.m; i++) {
            fwh_drive_t *d = &h->drive[i];
            if (d->bus != ff->bus || d->nmt != ENDLESS_CANOPEN_HB_OPERATIONAL)
                continue;
            if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED && !d->frozen)
                d->pos_cnt = d->target_cnt;
            endless_canopen_tpdo1_t t = {endless_cia402_statusword_of(d->cia), d->pos_cnt, d->torque_permille};
            endless_can_frame_t f;
            endless_canopen_encode_tpdo1(d->node, &t, 0, &f);
            drive_tx(h, d, &f);
        }
    }
}

static void check_frames(fwh_t *h)
{
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        const endless_can_frame_t *f = &h->out.tx[k].frame;
        endless_canopen_kind_t kind;
        uint8_t node = 0;
        endless_canopen_classify(f, &kind, &node);
        if (kind != ENDLESS_CANOPEN_KIND_RPDO1)
            continue;
        endless_canopen_rpdo1_t v;
        uint8_t n = 0;
        if (endless_canopen_decode_rpdo1(f, &n, &v) != ENDLESS_OK) {
            h->bad_frames++;
            continue;
        }
        const fwh_drive_t *d = find(h, h->out.tx[k].bus, n);
        int idx = (int)(d - h->drive);
        const int32_t max_cnt = h->fw.drives.drive[idx].winch.max_cnt;
        if (v.target_pos_cnt < 0 || v.target_pos_cnt > max_cnt || v.torque_offset_permille > 1000 ||
            v.torque_offset_permille < -1000)
            h->bad_frames++;
        if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT && v.controlword != ENDLESS_CIA402_CW_QUICK_STOP)
            h->bad_frames++;
        /* a fault reaction holds the last target: no jump */
        if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT && v.torque_offset_permille != 0)
            h->bad_frames++;
    }
}

void fwh_step(fwh_t *h, uint32_t commands)
{
    endless_fw_frame_t rx[FWH_MAX_RX + 16];
    uint32_t n = 0;
    for (uint32_t k = 0; k < h->n_rx; k++)
        rx[n++] = h->rx[k];
    for (uint32_t k = 0; k < h->n_inject; k++)
        rx[n++] = h->inject[k];
    h->n_rx = 0;
    h->n_inject = 0;
    endless_fw_input_t in = {h->now_us, rx, n, commands, h->overruns};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    endless_fw_step(&h->fw, &in, &h->out);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    h->step_ns = (uint64_t)((t1.tv_sec - t0.tv_sec) * 1000000000LL + (t1.tv_nsec - t0.tv_nsec));
    h->steps++;
    check_frames(h);
    for (uint32_t k = 0; k < h->out.n_tx; k++)
        deliver(h, &h->out.tx[k]);
    /* heartbeats due before the next step */
    const uint64_t next = h->now_us + h->fw.period_us;
    for (int i = 0; i < h->img.model.m; i++) {
        fwh_drive_t *d = &h->drive[i];
        if (d->hb_ms == 0u)
            continue;
        if (d->hb_next_us == 0u || d->hb_next_us < h->now_us)
            d->hb_next_us = h->now_us;
        if (d->hb_next_us < next) {
            endless_can_frame_t f;
            endless_canopen_encode_heartbeat(d->node, d->nmt, &f);
            drive_tx(h, d, &f);
            d->hb_next_us += (uint64_t)d->hb_ms * 1000u;
        }
    }
    h->now_us = next;
}

int fwh_event(const fwh_t *h, int code)
{
    for (uint32_t k = 0; k < h->out.n_events; k++)
        if (h->out.events[k].code == code)
            return (int)k;
    return -1;
}

int fwh_run_until(fwh_t *h, endless_fw_state_t state, int max_steps)
{
    for (int s = 0; s < max_steps; s++) {
        if (h->fw.sup.state == state)
            return 1;
        fwh_step(h, 0);
    }
    return h->fw.sup.state == state;
}

int fwh_wait_event(fwh_t *h, int code, int max_steps)
{
    for (int s = 0; s < max_steps; s++) {
        fwh_step(h, 0);
        const int e = fwh_event(h, code);
        if (e >= 0)
            return e;
    }
    return -1;
}

int fwh_ready(fwh_t *h)
{
    return fwh_run_until(h, ENDLESS_FW_STATE_READY, 500);
}

int fwh_count_rpdo(const fwh_t *h, uint16_t cw)
{
    int c = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        endless_canopen_rpdo1_t v;
        uint8_t n = 0;
        if (endless_canopen_decode_rpdo1(&h->out.tx[k].frame, &n, &v) == ENDLESS_OK && v.controlword == cw)
            c++;
    }
    return c;
}
