/* endless-fw-framelog: every frame the control step emits in a few deterministic scenarios on
 * the harness's simulated drives, one line per frame ("F cycle bus id len data"), and every
 * event as numbers on stderr ("E cycle code cable value limit").
 *
 * It uses only what the harness offered before the firmware core was split into its four
 * parts (fwh_init, fwh_step, h->out, h->drive[] injections, telemetry state numbers), so the
 * same source builds against the old and the new core: the frame logs of the two must be
 * identical byte for byte (docs/architecture.md, "How the split was checked").
 *
 *   endless-fw-framelog [--telemetry] SCENARIO    nominal | stop | emcy-reset | heartbeat |
 * quit-enabling
 *
 * --telemetry prints instead one line per cycle: "T cycle state target counts... forces..."
 * (the f32 build of the core is compared with the f64 build this way: fw.f32-vs-f64). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fwharness.h"

enum { ST_ENABLING = 2, ST_READY = 3, ST_RUNNING = 4, ST_FAULT = 7 };

static int g_telemetry;

static void dump(const fwh_t *h)
{
    if (g_telemetry) {
        const endless_fw_telemetry_t *t = &h->out.telemetry;
        printf("T %lld %d", (long long)t->cycle, (int)t->state);
        for (int i = 0; i < t->n_cables; i++) {
            printf(" %ld", (long)t->target_pos_cnt[i]);
        }
        for (int i = 0; i < t->n_cables; i++) {
            printf(" %.9g", (double)t->force_n[i]);
        }
        printf("\n");
        return;
    }
    for (uint32_t k = 0; k < h->n_frames; k++) {
        const endless_fw_frame_t *f = &h->frames[k];
        printf("F %lld %u %03X %u", (long long)h->out.telemetry.cycle, (unsigned)f->bus,
               (unsigned)f->frame.id, (unsigned)f->frame.len);
        for (uint8_t b = 0; b < f->frame.len; b++) {
            printf(" %02X", (unsigned)f->frame.data[b]);
        }
        printf("\n");
    }
    for (uint32_t k = 0; k < h->out.n_events; k++) {
        const endless_fw_event_t *e = &h->out.events[k];
        fprintf(stderr, "E %lld %d %d %.9g %.9g\n", (long long)e->cycle, (int)e->code,
                (int)e->cable, e->value, e->limit);
    }
}

static void step(fwh_t *h, uint32_t cmd)
{
    fwh_step(h, cmd);
    dump(h);
}

static int until_state(fwh_t *h, int state, int max)
{
    for (int s = 0; s < max; s++) {
        if (h->out.telemetry.state == state) {
            return 1;
        }
        step(h, 0);
    }
    return h->out.telemetry.state == state;
}

static int until_event(fwh_t *h, int code, int max)
{
    for (int s = 0; s < max; s++) {
        step(h, 0);
        for (uint32_t k = 0; k < h->out.n_events; k++) {
            if (h->out.events[k].code == code) {
                return 1;
            }
        }
    }
    return 0;
}

static int quit(fwh_t *h)
{
    step(h, ENDLESS_FW_CMD_QUIT);
    for (int s = 0; s < 2000 && !h->out.done; s++) {
        step(h, 0);
    }
    step(h, 0); /* nothing more after STOPPED */
    return h->out.done ? 0 : 1;
}

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--telemetry") == 0) {
        g_telemetry = 1;
        argv++;
        argc--;
    }
    if (argc != 2) {
        fprintf(stderr, "usage: endless-fw-framelog [--telemetry] "
                        "nominal|stop|emcy-reset|heartbeat|quit-enabling\n");
        return 2;
    }
    const char *sc = argv[1];
    static fwh_t h;
    if (fwh_init(&h) != 0) {
        fprintf(stderr, "endless-fw-framelog: harness init failed\n");
        return 1;
    }
    endless_fw_traj_t t;
    endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t);
    endless_fw_set_trajectory(&h.fw, &t);
    if (strcmp(sc, "quit-enabling") == 0) {
        if (!until_state(&h, ST_ENABLING, 500)) {
            return 1;
        }
        step(&h, 0);
        return quit(&h);
    }
    if (!until_state(&h, ST_READY, 2000)) {
        fprintf(stderr, "endless-fw-framelog: not READY\n");
        return 1;
    }
    for (int s = 0; s < 20; s++) {
        step(&h, 0);
    }
    step(&h, ENDLESS_FW_CMD_START);
    if (!until_state(&h, ST_RUNNING, 500)) {
        fprintf(stderr, "endless-fw-framelog: not RUNNING\n");
        return 1;
    }
    if (strcmp(sc, "nominal") == 0) {
        if (!until_event(&h, 5 /* trajectory done */, 8000)) {
            return 1;
        }
        for (int s = 0; s < 50; s++) {
            step(&h, 0);
        }
    } else if (strcmp(sc, "stop") == 0) {
        for (int s = 0; s < 600; s++) {
            step(&h, 0);
        }
        step(&h, ENDLESS_FW_CMD_STOP);
        if (!until_state(&h, ST_READY, 1000)) {
            return 1;
        }
        for (int s = 0; s < 20; s++) {
            step(&h, 0);
        }
    } else if (strcmp(sc, "emcy-reset") == 0) {
        for (int s = 0; s < 500; s++) {
            step(&h, 0);
        }
        endless_canopen_emcy_t e;
        memset(&e, 0, sizeof e);
        e.error_code = 0x2310;
        e.error_register = 0x01;
        h.inject[0].bus = h.drive[3].bus;
        endless_canopen_encode_emcy(h.drive[3].node, &e, &h.inject[0].frame);
        h.n_inject = 1;
        if (!until_state(&h, ST_FAULT, 10)) {
            return 1;
        }
        for (int s = 0; s < 20; s++) {
            step(&h, 0);
        }
        step(&h, ENDLESS_FW_CMD_FAULT_RESET);
        /* START resumes once READY (since issue 16 finding 5 the reset alone does not) */
        if (!until_state(&h, ST_READY, 2000)) {
            return 1;
        }
        step(&h, ENDLESS_FW_CMD_START);
        if (!until_event(&h, 5 /* trajectory done */, 10000)) {
            return 1;
        }
    } else if (strcmp(sc, "heartbeat") == 0) {
        for (int s = 0; s < 300; s++) {
            step(&h, 0);
        }
        h.drive[5].silent = 1;
        if (!until_state(&h, ST_FAULT, 500)) {
            return 1;
        }
        for (int s = 0; s < 20; s++) {
            step(&h, 0);
        }
    } else {
        fprintf(stderr, "endless-fw-framelog: unknown scenario '%s'\n", sc);
        return 2;
    }
    return quit(&h);
}
