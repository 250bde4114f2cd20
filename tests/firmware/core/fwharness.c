/* clock_gettime for the step time of the benchmark */
#define _POSIX_C_SOURCE 200809L
#include "fwharness.h"

#include <math.h>
#include <string.h>
#include <time.h>

#include "robots.h"

const double fwh_centre[6] = {0.0, 0.0, 1.2, 0.0, 0.0, 0.0};

static const endless_image_t *g_last_img;

void (*fwh_image_edit)(endless_image_t *img);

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
    if (fwh_image_edit != NULL) {
        fwh_image_edit(img);
    }
}

void fwh_map_set(fwh_t *h, const double p[3], int value)
{
    const endless_image_map_t *m = &h->img.workspace;
    uint32_t idx[3];
    for (int a = 0; a < 3; a++) {
        idx[a] = (uint32_t)floor((p[a] - m->origin_m[a]) / m->cell_m + 0.5);
    }
    const uint32_t b = idx[0] + FWH_MAP_N * (idx[1] + FWH_MAP_N * idx[2]);
    if (value) {
        h->ws_bits[b / 8] = (uint8_t)(h->ws_bits[b / 8] | (1u << (b % 8)));
    } else {
        h->ws_bits[b / 8] = (uint8_t)(h->ws_bits[b / 8] & ~(1u << (b % 8)));
    }
}

/* the drive's frames become the next step's input */
static void drive_out(fwh_t *h, const fwh_drive_t *d, const endless_can_frame_t *buf, uint32_t n)
{
    if (h->bus_down[d->bus]) {
        return; /* bus-off: nothing reaches the master */
    }
    for (uint32_t k = 0; k < n && h->n_rx < FWH_MAX_RX; k++) {
        h->rx[h->n_rx].bus = d->bus;
        h->rx[h->n_rx].frame = buf[k];
        h->n_rx++;
    }
}

/* the cable's load on the motor: load_n, or the force the firmware distributed this cycle;
 * without one (a master that restarted, nothing distributed yet) the cable keeps its last
 * tension: the platform still hangs in it */
static void set_load(const fwh_t *h, fwh_drive_t *d)
{
    const int i = (int)(d - h->drive);
    if (!d->load_given && !h->fw.motion.force_valid) {
        return;
    }
    const double f = d->load_given ? d->load_n : h->fw.motion.force[i];
    d->drv.load_permille = f * h->fw.drives.drive[i].winch.permille_per_n;
}

/* the tests' writes (hooks, a forced state) into the drive */
static void mirror_in(const fwh_t *h, fwh_drive_t *d)
{
    set_load(h, d);
    d->drv.fault.silent = d->silent;
    d->drv.fault.frozen = d->frozen;
    d->drv.fault.late_tpdo_us = d->late_tpdo_us;
    d->drv.fault.heartbeat_stop = d->hb_stop;
    d->drv.fault.ignore_sdo = d->ignore_sdo;
    d->drv.fault.no_enable = d->no_enable;
    d->drv.fault.abort_index = (uint16_t)d->abort_index;
    d->drv.fault.abort_code = ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
    d->drv.cia = d->cia;
}

/* the drive's state for the tests to read */
static void mirror_out(fwh_drive_t *d)
{
    const endless_drive_t *v = &d->drv;
    d->nmt = v->nmt;
    d->cia = v->cia;
    if (v->cw != d->cw) {
        d->prev_cw = d->cw;
        d->cw = v->cw;
    }
    d->target_cnt = v->target_cnt;
    d->pos_cnt = endless_drive_position_cnt(v);
    d->torque_permille = endless_drive_torque_permille(v);
    d->hb_ms = v->heartbeat_ms;
    d->mode = v->mode;
    d->interp_v = v->interp_period;
    d->interp_e = v->interp_exp;
    d->hb_next_us = v->next_heartbeat_us;
    d->sdo_writes = (int)v->stats.sdo_writes;
    d->rpdos = (int)v->stats.rpdos;
}

int fwh_init(fwh_t *h)
{
    memset(h, 0, sizeof *h);
    fwh_image(h);
    endless_fw_params_default(&h->params);
    /* the tests count cycles for 100 pre-check samples per cycle (the default is 25, for the
     * real loop's budget; the harness's step has no period to keep) */
    h->params.check_samples_per_cycle = 100;
    const endless_status_t st = endless_fw_init(&h->fw, &h->img, &h->params, NULL);
    /* drives: already powered, in pre-operational, at the lengths of the centre pose */
    endless_data_f64_t data;
    endless_data_init_f64(&h->img.model, &data, NULL);
    endless_pose_f64_t pose;
    endless_test_pose_f64(fwh_centre[0], fwh_centre[1], fwh_centre[2], 0, 0, 0, &pose);
    endless_ik_f64(&h->img.model, &pose, &data);
    h->now_us = 1000000;
    for (int i = 0; i < h->img.model.m; i++) {
        fwh_drive_t *d = &h->drive[i];
        d->bus = h->img.winch[i].bus;
        d->node = h->img.winch[i].node;
        endless_drive_config_t c;
        endless_drive_config_default(&c, d->node);
        c.counts_per_m = 4096.0 * 10.0 / (2.0 * 3.14159265358979323846 * 0.05);
        c.lag_s = FWH_LAG_S;
        c.max_speed_mps = h->img.winch[i].max_speed_mps;
        c.max_accel_mps2 = h->img.winch[i].max_accel_mps2;
        c.quick_stop_option = 6; /* quick stop active until disable voltage */
        c.heartbeat_ms = 0;      /* no heartbeat until the master configures one */
        c.rated_torque_mnm = 500;
        c.torque_permille_per_m = FWH_STIFFNESS;
        endless_drive_init(&d->drv, &c, (double)lround(data.length[i] * c.counts_per_m));
        endless_can_frame_t boot[1];
        endless_drive_tx_t tx = {boot, 1, 0};
        endless_drive_poll(&d->drv, h->now_us, &tx); /* its boot-up went by before the test */
        mirror_out(d);
    }
    return (int)st;
}

int fwh_restart(fwh_t *h)
{
    memset(&h->out, 0, sizeof h->out);
    h->n_inject = 0;
    return (int)endless_fw_init(&h->fw, &h->img, &h->params, NULL);
}

void fwh_drives_idle(fwh_t *h, uint64_t us)
{
    const uint64_t end = h->now_us + us;
    while (h->now_us < end) {
        h->now_us += 1000u;
        for (int i = 0; i < h->img.model.m; i++) {
            fwh_drive_t *d = &h->drive[i];
            mirror_in(h, d);
            endless_can_frame_t buf[4];
            endless_drive_tx_t tx = {buf, 4, 0};
            endless_drive_poll(&d->drv, h->now_us, &tx);
            mirror_out(d);
        }
    }
    h->n_rx = 0; /* nobody listened */
}

void fwh_ideal(fwh_t *h)
{
    for (int i = 0; i < h->img.model.m; i++) {
        h->drive[i].drv.cfg.lag_s = 0.0;
    }
}

static fwh_drive_t *find(fwh_t *h, uint8_t bus, uint8_t node)
{
    for (int i = 0; i < h->img.model.m; i++) {
        if (h->drive[i].bus == bus && h->drive[i].node == node) {
            return &h->drive[i];
        }
    }
    return NULL;
}

void fwh_reboot(fwh_t *h, int i)
{
    fwh_drive_t *d = &h->drive[i];
    mirror_in(h, d);
    endless_can_frame_t buf[4];
    endless_drive_tx_t tx = {buf, 4, 0};
    endless_drive_reset(&d->drv, h->now_us, &tx);
    drive_out(h, d, buf, tx.n);
    mirror_out(d);
}

/* one frame from the firmware on a bus, seen by every drive there */
static void deliver(fwh_t *h, const endless_fw_frame_t *ff)
{
    if (h->bus_down[ff->bus]) {
        return; /* bus-off: the frame never reaches the drives */
    }
    for (int i = 0; i < h->img.model.m; i++) {
        fwh_drive_t *d = &h->drive[i];
        if (d->bus != ff->bus) {
            continue;
        }
        endless_can_frame_t buf[4];
        endless_drive_tx_t tx = {buf, 4, 0};
        endless_drive_poll(&d->drv, h->now_us, &tx);
        endless_drive_receive(&d->drv, &ff->frame, h->now_us, &tx);
        drive_out(h, d, buf, tx.n);
    }
}

static void check_frames(fwh_t *h)
{
    int32_t targets[ENDLESS_MAX_CABLES] = {0};
    int n_targets = 0;
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        const endless_can_frame_t *f = &h->out.tx[k].frame;
        endless_canopen_kind_t kind;
        uint8_t node = 0;
        endless_canopen_classify(f, &kind, &node);
        if (kind != ENDLESS_CANOPEN_KIND_RPDO1) {
            continue;
        }
        endless_canopen_rpdo1_t v;
        uint8_t n = 0;
        if (endless_canopen_decode_rpdo1(f, &n, &v) != ENDLESS_OK) {
            h->bad_frames++;
            continue;
        }
        const fwh_drive_t *d = find(h, h->out.tx[k].bus, n);
        int idx = (int)(d - h->drive);
        /* the target as a cable length through the drive's home count and polarity */
        const endless_fw_winch_t *w = &h->fw.drives.drive[idx].winch;
        const int64_t c = w->pos_sign * ((int64_t)v.target_pos_cnt - (int64_t)w->home_cnt);
        if (c < 0 || c > w->max_cnt || v.torque_offset_permille > 1000 ||
            v.torque_offset_permille < -1000) {
            h->bad_frames++;
        }
        v.controlword = (uint16_t)(v.controlword & ~ENDLESS_CIA402_CW_BRAKE); /* brake bit aside */
        const int coordinated = h->fw.sup.state == ENDLESS_FW_STATE_FAULT &&
                                h->fw.sup.reaction == ENDLESS_FW_REACTION_COORDINATED;
        if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT && !coordinated &&
            v.controlword != ENDLESS_CIA402_CW_QUICK_STOP) {
            h->bad_frames++;
        }
        if (coordinated && v.controlword != ENDLESS_CIA402_CW_ENABLE_OPERATION) {
            h->bad_frames++;
        }
        /* a fault reaction holds the last target: no jump */
        if (h->fw.sup.state == ENDLESS_FW_STATE_FAULT && !coordinated &&
            v.torque_offset_permille != 0) {
            h->bad_frames++;
        }
        targets[idx] = v.target_pos_cnt;
        n_targets++;
    }
    if (h->fw.sup.state != ENDLESS_FW_STATE_FAULT ||
        h->fw.sup.reaction != ENDLESS_FW_REACTION_COORDINATED) {
        h->last_target_valid = n_targets == h->img.model.m;
        if (h->last_target_valid) {
            for (int i = 0; i < h->img.model.m; i++) {
                const double sp = (double)(targets[i] - h->last_target[i]);
                h->last_speed[i] = sp;
                h->last_target[i] = targets[i];
            }
        }
        return;
    }
    /* a coordinated stop: every target is the IK of the stop's one pose */
    h->stop_cycles++;
    endless_data_f64_t data;
    endless_data_init_f64(&h->img.model, &data, NULL);
    endless_pose_f64_t pose;
    const double *p = h->fw.motion.stop.pose;
    endless_test_pose_f64(p[0], p[1], p[2], p[3], p[4], p[5], &pose);
    endless_ik_f64(&h->img.model, &pose, &data);
    const double dt = (double)h->fw.period_us * 1e-6;
    for (int i = 0; i < h->img.model.m; i++) {
        const double cpm = h->fw.drives.drive[i].winch.counts_per_m;
        /* an elastic cable (section 11) is commanded its unstretched length */
        const double ea = h->img.ea_n[i];
        const double l0 =
            ea > 0.0 ? data.length[i] / (1.0 + h->fw.motion.force[i] / ea) : data.length[i];
        const double err = fabs((double)targets[i] / cpm - l0);
        if (err > h->stop_ik_err_max_m) {
            h->stop_ik_err_max_m = err;
        }
        if (h->last_target_valid) {
            const double step = (double)(targets[i] - h->last_target[i]);
            const double vmax = h->fw.motion.max_speed_mps[i] * cpm * dt + 1.0;
            const double amax = h->img.winch[i].max_accel_mps2 * cpm * dt * dt + 2.0;
            if (fabs(step) > vmax || fabs(step - h->last_speed[i]) > amax) {
                h->stop_limit_bad++;
            }
            h->last_speed[i] = step;
        }
        h->last_target[i] = targets[i];
    }
    h->last_target_valid = 1;
}

void fwh_step(fwh_t *h, uint32_t commands)
{
    endless_fw_frame_t rx[FWH_MAX_RX + 16];
    uint32_t n = 0;
    for (uint32_t k = 0; k < h->n_rx; k++) {
        rx[n++] = h->rx[k];
    }
    for (uint32_t k = 0; k < h->n_inject; k++) {
        rx[n++] = h->inject[k];
    }
    h->n_rx = 0;
    h->n_inject = 0;
    for (int i = 0; i < h->img.model.m; i++) {
        mirror_in(h, &h->drive[i]);
    }
    /* the top of the cycle, as the ports do it: after the receive, SYNC before the step (the
     * drives' answers to it are the next step's input) */
    h->n_sync = 0;
    if (endless_fw_sync(&h->fw, h->sync, &h->n_sync) != ENDLESS_OK) {
        h->n_sync = 0;
    }
    for (uint32_t k = 0; k < h->n_sync; k++) {
        deliver(h, &h->sync[k]);
    }
    endless_fw_input_t in = {h->now_us, rx, n, commands, h->overruns};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    endless_fw_step(&h->fw, &in, &h->out);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    h->step_ns = (uint64_t)((t1.tv_sec - t0.tv_sec) * 1000000000LL + (t1.tv_nsec - t0.tv_nsec));
    h->steps++;
    h->n_frames = 0;
    for (uint32_t k = 0; k < h->n_sync; k++) {
        h->frames[h->n_frames++] = h->sync[k];
    }
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        h->frames[h->n_frames++] = h->out.tx[k];
    }
    check_frames(h);
    for (int i = 0; i < h->img.model.m; i++) {
        set_load(h, &h->drive[i]); /* the platform at this cycle's forces */
    }
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        deliver(h, &h->out.tx[k]);
    }
    /* heartbeats due before the next step */
    const uint64_t next = h->now_us + h->fw.period_us;
    for (int i = 0; i < h->img.model.m; i++) {
        fwh_drive_t *d = &h->drive[i];
        endless_can_frame_t buf[4];
        endless_drive_tx_t tx = {buf, 4, 0};
        endless_drive_poll(&d->drv, next - 1u, &tx);
        drive_out(h, d, buf, tx.n);
        mirror_out(d);
    }
    h->now_us = next;
}

int fwh_event(const fwh_t *h, int code)
{
    for (uint32_t k = 0; k < h->out.n_events; k++) {
        if (h->out.events[k].code == code) {
            return (int)k;
        }
    }
    return -1;
}

int fwh_run_until(fwh_t *h, endless_fw_state_t state, int max_steps)
{
    for (int s = 0; s < max_steps; s++) {
        if (h->fw.sup.state == state) {
            return 1;
        }
        fwh_step(h, 0);
    }
    return h->fw.sup.state == state;
}

int fwh_wait_event(fwh_t *h, int code, int max_steps)
{
    for (int s = 0; s < max_steps; s++) {
        fwh_step(h, 0);
        const int e = fwh_event(h, code);
        if (e >= 0) {
            return e;
        }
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
        if (endless_canopen_decode_rpdo1(&h->out.tx[k].frame, &n, &v) == ENDLESS_OK &&
            v.controlword == cw) {
            c++;
        }
    }
    return c;
}
