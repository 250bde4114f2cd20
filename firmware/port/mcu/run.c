/* The emulated board run of the control step (run.h). */
#include "run.h"

#include <string.h>

#include "endless/fw/step.h"
#include "endless/fw/traj.h"
#include "endless/fw/winch.h"
#include "endless/image.h"
#include "endless/kinematics.h"
#include "loopback.h"

static endless_image_t g_img;
static endless_fw_t g_fw;
static endless_fw_output_t g_out;
static endless_fw_frame_t g_tx[ENDLESS_IMAGE_MAX_BUSES + ENDLESS_FW_MAX_TX]; /* top, then step */
static endless_mcu_loopback_t g_lb;
/* the loop-back's answers to one step: m TPDOs, heartbeats and SDO answers, far below the
 * step's ENDLESS_FW_MAX_RX (more would be counted in the D line's dropped) */
#define ENDLESS_MCU_RX_CAP 64u
static endless_fw_frame_t g_rx[ENDLESS_MCU_RX_CAP];
static endless_data_f64_t g_data;
static char g_line[ENDLESS_MCU_LINE_LEN];

/* " " and the 16 hex digits of the bits of v at line[*pos] (bounded by the buffer) */
/* The report lines are made by hand, not with snprintf: newlib-nano's printf family links its
 * heap (malloc), which the board image must not have (docs/mcu.md). */
static void put_str(size_t *pos, const char *t)
{
    while (*t != '\0' && *pos + 1 < sizeof g_line) {
        g_line[(*pos)++] = *t++;
    }
    g_line[*pos] = '\0';
}

static void put_int(size_t *pos, long v)
{
    char tmp[24];
    size_t n = 0;
    unsigned long u = v < 0 ? 0UL - (unsigned long)v : (unsigned long)v;
    do {
        tmp[n++] = (char)('0' + (int)(u % 10UL));
        u /= 10UL;
    } while (u != 0UL && n < sizeof tmp);
    if (*pos + 1 < sizeof g_line) {
        g_line[(*pos)++] = ' ';
    }
    if (v < 0 && *pos + 1 < sizeof g_line) {
        g_line[(*pos)++] = '-';
    }
    while (n > 0 && *pos + 1 < sizeof g_line) {
        g_line[(*pos)++] = tmp[--n];
    }
    g_line[*pos] = '\0';
}

/* "X" then the numbers, each after a space */
static size_t line_start(const char *tag)
{
    size_t pos = 0;
    g_line[0] = '\0';
    put_str(&pos, tag);
    return pos;
}

static void put_hex(size_t *pos, double v)
{
    static const char k_digits[] = "0123456789abcdef";
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    if (*pos + 18 >= sizeof g_line) {
        return;
    }
    g_line[(*pos)++] = ' ';
    for (int s = 60; s >= 0; s -= 4) {
        g_line[(*pos)++] = k_digits[(bits >> s) & 0xFu];
    }
    g_line[*pos] = '\0';
}

static void emit_events(endless_mcu_emit_fn emit, void *ctx, const endless_fw_output_t *out)
{
    for (uint32_t i = 0; i < out->n_events; ++i) {
        const endless_fw_event_t *ev = &out->events[i];
        /* numbers only: the host side (endless-mcu-ref) has the text table */
        size_t pos = line_start("E");
        put_int(&pos, (long)ev->cycle);
        put_int(&pos, ev->code);
        put_int(&pos, ev->severity);
        put_int(&pos, ev->cable);
        put_int(&pos, ev->detail);
        put_int(&pos, ev->arg);
        put_hex(&pos, ev->value);
        put_hex(&pos, ev->limit);
        emit(ctx, g_line);
    }
}

endless_status_t endless_mcu_run(const uint8_t *image, size_t len, endless_mcu_emit_fn emit,
                                 void *ctx, uint32_t *force_lines)
{
    if (image == NULL || emit == NULL) {
        return ENDLESS_E_ARG;
    }
    endless_image_fault_t err;
    endless_status_t st = endless_image_parse(image, len, &g_img, &err);
    if (st != ENDLESS_OK) {
        size_t pos = line_start("E 0 0 2 -1 image refused: ");
        put_str(&pos, endless_image_error_str(err.reason));
        put_str(&pos, " (");
        put_str(&pos, err.field);
        put_str(&pos, ")");
        emit(ctx, g_line);
        return st;
    }
    endless_fw_params_t params;
    endless_fw_params_default(&params);
    endless_fw_event_t why;
    st = endless_fw_init(&g_fw, &g_img, &params, &why);
    if (st != ENDLESS_OK) {
        size_t pos = line_start("E 0");
        put_int(&pos, why.code);
        put_str(&pos, " 2 -1");
        put_int(&pos, why.detail);
        put_int(&pos, why.arg);
        put_str(&pos, " init refused");
        emit(ctx, g_line);
        return st;
    }
    const double pose0[6] = ENDLESS_MCU_POSE;
    endless_fw_traj_t traj;
    st = endless_fw_traj_yaw_turn(pose0, ENDLESS_MCU_DURATION_S, ENDLESS_MCU_TURNS, &traj);
    if (st == ENDLESS_OK) {
        st = endless_fw_set_trajectory(&g_fw, &traj);
    }
    if (st != ENDLESS_OK) {
        return st;
    }

    /* the drives stand at the cable lengths of the start pose */
    endless_pose_f64_t pose;
    pose.r[0] = pose0[0];
    pose.r[1] = pose0[1];
    pose.r[2] = pose0[2];
    st = endless_rot_from_rpy_f64(pose0[3], pose0[4], pose0[5], pose.R);
    if (st == ENDLESS_OK) {
        st = endless_data_init_f64(&g_img.model, &g_data, NULL);
    }
    if (st == ENDLESS_OK) {
        st = endless_ik_f64(&g_img.model, &pose, &g_data);
    }
    int32_t cnt[ENDLESS_MAX_CABLES] = {0};
    for (uint8_t i = 0; st == ENDLESS_OK && i < g_fw.m; ++i) {
        st = endless_fw_winch_counts(&g_fw.drives.drive[i].winch, g_data.length[i], &cnt[i]);
    }
    if (st == ENDLESS_OK) {
        st = endless_mcu_loopback_init(&g_lb, &g_fw, cnt);
    }
    if (st != ENDLESS_OK) {
        return st;
    }

    uint32_t n_rx = 0, lines = 0, cmd = 0;
    uint8_t quit_sent = 0, failed = 0;
    endless_fw_state_t last = ENDLESS_FW_STATE_INIT;
    uint32_t cycle = 0;
    uint32_t n_run = 0, max_ticks = 0;
    uint64_t sum_ticks = 0;
    for (; cycle < ENDLESS_MCU_MAX_CYCLES; ++cycle) {
        const uint64_t now_us = (uint64_t)cycle * g_fw.period_us;
        /* the top of the cycle: SYNC first (the drives apply the last step's RPDOs), then the
         * step; a board with CAN sends g_tx[0..n_sync) here, the loop-back takes them below,
         * ahead of the step's frames */
        uint32_t n_sync = 0;
        st = endless_fw_sync(&g_fw, g_tx, &n_sync);
        if (st != ENDLESS_OK) {
            return st;
        }
        endless_fw_input_t in = {now_us, g_rx, n_rx, cmd, 0};
        cmd = 0;
        const uint32_t t0 = endless_mcu_ticks();
        st = endless_fw_step(&g_fw, &in, &g_out);
        const uint32_t ticks = endless_mcu_ticks() - t0;
        if (st != ENDLESS_OK) {
            return st;
        }
        if (g_out.telemetry.state == ENDLESS_FW_STATE_RUNNING && last == ENDLESS_FW_STATE_RUNNING) {
            /* a RUNNING step that began in RUNNING: sample, IK, forces, FK, RPDOs */
            n_run++;
            sum_ticks += ticks;
            max_ticks = ticks > max_ticks ? ticks : max_ticks;
        }
        emit_events(emit, ctx, &g_out);
        for (uint32_t i = 0; i < g_out.n_events && !quit_sent; ++i) {
            const endless_fw_event_t *ev = &g_out.events[i];
            if (ev->code == ENDLESS_FW_EV_TRAJ_DONE) {
                cmd = ENDLESS_FW_CMD_QUIT;
                quit_sent = 1;
            } else if (ev->code == ENDLESS_FW_EV_TRAJ_REFUSED ||
                       ev->severity == ENDLESS_FW_SEV_FAULT) {
                cmd = ENDLESS_FW_CMD_QUIT;
                quit_sent = 1;
                failed = 1;
            }
        }
        const endless_fw_state_t state = (endless_fw_state_t)g_out.telemetry.state;
        if (!quit_sent && state == ENDLESS_FW_STATE_READY && last != ENDLESS_FW_STATE_READY) {
            cmd = ENDLESS_FW_CMD_START;
        }
        const endless_fw_telemetry_t *tm = &g_out.telemetry;
        if (state == ENDLESS_FW_STATE_RUNNING && (uint64_t)tm->cycle % ENDLESS_MCU_EVERY == 0) {
            size_t pos = line_start("T");
            put_int(&pos, (long)tm->cycle);
            put_int(&pos, (long)state);
            put_hex(&pos, tm->t_traj_s);
            for (int k = 0; k < 3; ++k) {
                put_hex(&pos, tm->position_cmd_m[k]);
            }
            put_hex(&pos, tm->rpy_cmd_rad[2]);
            for (int8_t i = 0; i < tm->n_cables; ++i) {
                put_hex(&pos, (double)tm->force_n[i]);
            }
            emit(ctx, g_line);
            ++lines;
        }
        last = state;
        if (g_out.done) {
            break;
        }
        for (uint32_t k = 0; k < g_out.n_tx; ++k) {
            g_tx[n_sync + k] = g_out.tx[k];
        }
        st = endless_mcu_loopback_step(&g_lb, now_us + g_fw.period_us, g_tx, n_sync + g_out.n_tx,
                                       g_rx, ENDLESS_MCU_RX_CAP, &n_rx);
        if (st != ENDLESS_OK) {
            return st;
        }
    }
    if (sum_ticks > 0u) {
        size_t p = line_start("S running steps");
        put_int(&p, (long)n_run);
        put_str(&p, " ticks total");
        put_int(&p, (long)sum_ticks);
        put_str(&p, " max");
        put_int(&p, (long)max_ticks);
        emit(ctx, g_line);
    }
    size_t pos = line_start("D");
    put_int(&pos, (long)cycle);
    put_str(&pos, " ");
    put_str(&pos, endless_fw_state_str(last));
    put_int(&pos, (long)lines);
    put_int(&pos, (long)g_lb.dropped);
    emit(ctx, g_line);
    if (force_lines != NULL) {
        *force_lines = lines;
    }
    return (failed || !g_out.done || g_lb.dropped > 0) ? ENDLESS_E_STATE : ENDLESS_OK;
}
