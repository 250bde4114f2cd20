/* The cable model in the firmware (image section 11, docs/cable-model.md): Z12 of the harness
 * with a pulley on every cable (robots/z12-cable.json's axes and radius) and EA = 200 kN. Every
 * target count sent during a yaw turn is checked against an independent computation in the
 * test: the pulley length of tests/support/pulley_ref.h (scan and bisection, no formula of the
 * core's) at the commanded pose, stretched back by the commanded force, l0 = l / (1 + f / EA).
 * FK inverts the same model: on ideal drives holding a pose, the estimate is the pose. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>

#include <cmocka.h>

#include "endless/fw/drives.h"
#include "endless/fw/fk.h"
#include "fwharness.h"
#include "pulley_ref.h"
#include "robots.h"

/* the harness's Z12 pulls up to 100 N (robots/z12-cable.json: 10 N at 20 kN): 200 kN keeps
 * the stretch near robots/z12-cable.json's millimetre */
#define EA_N 200000.0

/* robots/z12-cable.json: 25 mm pulleys; the two upper layers' winches below (w = -z), the
 * bottom layer's beside the column (w outwards, horizontal) */
static void cable_image(endless_image_t *img)
{
    for (int i = 0; i < img->model.m; i++) {
        double w[3] = {0.0, 0.0, -1.0};
        if (i >= 8) {
            w[0] = img->model.base[i][0];
            w[1] = img->model.base[i][1];
            w[2] = 0.0;
            ref_unit3(w);
        }
        img->model.pulley[i] = 1;
        memcpy(img->model.pulley_axis[i], w, sizeof w);
        img->model.pulley_radius_m[i] = 0.025;
        img->ea_n[i] = EA_N;
    }
}

static fwh_t *h_new(void)
{
    fwh_image_edit = cable_image;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    fwh_image_edit = NULL;
    return h;
}

typedef struct {
    int checked;          /* targets compared */
    double err_max_cnt;   /* |target - reference| */
    double pulley_max_m;  /* |pulley length - straight length| */
    double stretch_max_m; /* l - l0 */
} cmp_t;

/* the targets of the last step's RPDOs against the reference at the commanded pose */
static void compare_targets(const fwh_t *h, cmp_t *c)
{
    const endless_fw_motion_t *mo = &h->fw.motion;
    endless_pose_f64_t pose;
    const double *q = mo->pose_cmd;
    endless_test_pose_f64(q[0], q[1], q[2], q[3], q[4], q[5], &pose);
    for (uint32_t k = 0; k < h->out.n_tx; k++) {
        const endless_can_frame_t *f = &h->out.tx[k].frame;
        endless_canopen_kind_t kind;
        uint8_t node = 0;
        endless_canopen_classify(f, &kind, &node);
        if (kind != ENDLESS_CANOPEN_KIND_RPDO1) {
            continue;
        }
        endless_canopen_rpdo1_t v;
        assert_int_equal(endless_canopen_decode_rpdo1(f, &node, &v), ENDLESS_OK);
        int i = -1;
        for (int j = 0; j < h->img.model.m; j++) {
            if (h->img.winch[j].bus == h->out.tx[k].bus && h->img.winch[j].node == node) {
                i = j;
            }
        }
        assert_true(i >= 0);
        const endless_model_f64_t *m = &h->img.model;
        double p[3];
        for (int a = 0; a < 3; a++) {
            p[a] = pose.r[a];
            for (int b = 0; b < 3; b++) {
                p[a] += pose.R[3 * a + b] * m->platform[i][b];
            }
        }
        double wrap = 0.0;
        const double l = ref_length(m->base[i], m->pulley_axis[i], m->pulley_radius_m[i], p, &wrap);
        const double fi = mo->force[i];
        assert_true(fi >= m->f_min[i] - 1e-9 && fi <= m->f_max[i] + 1e-9);
        const double l0 = l / (1.0 + fi / EA_N);
        const double cpm = h->fw.drives.drive[i].winch.counts_per_m;
        const double err = fabs((double)v.target_pos_cnt - l0 * cpm);
        const double d[3] = {m->base[i][0] - p[0], m->base[i][1] - p[1], m->base[i][2] - p[2]};
        const double straight = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        c->err_max_cnt = fmax(c->err_max_cnt, err);
        c->pulley_max_m = fmax(c->pulley_max_m, fabs(l - straight));
        c->stretch_max_m = fmax(c->stretch_max_m, l - l0);
        c->checked++;
    }
}

/* READY, and the settling from the measured pose and the assumed power-up tension (f_min) to
 * the hold pose's planned forces done (START is taken only then) */
static int ready_settled(fwh_t *h)
{
    if (!fwh_ready(h)) {
        return 0;
    }
    for (int s = 0; s < 1000 && h->fw.motion.settling; s++) {
        fwh_step(h, 0);
    }
    return h->fw.sup.state == ENDLESS_FW_STATE_READY && !h->fw.motion.settling;
}

static void test_turn_counts_from_the_cable_model(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    assert_true(h->fw.motion.elastic);
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    assert_true(ready_settled(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    cmp_t c = {0, 0.0, 0.0, 0.0};
    double track_max = 0.0;
    int done = 0;
    for (int s = 0; s < 8000 && !done; s++) {
        fwh_step(h, 0);
        for (uint32_t k = 0; k < h->out.n_events && h->fw.sup.state != ENDLESS_FW_STATE_RUNNING;
             k++) {
            printf("%s\n", fwh_text(&h->out.events[k]));
        }
        assert_int_not_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
        if (h->fw.sup.state == ENDLESS_FW_STATE_RUNNING) {
            compare_targets(h, &c);
            track_max = fmax(track_max, h->fw.motion.tracking_error_m);
        }
        done = fwh_event(h, ENDLESS_FW_EV_TRAJ_DONE) >= 0;
    }
    assert_true(done);
    assert_int_equal(h->bad_frames, 0);
    /* 5000 cycles x 12 drives, each target within its rounding (half a count) of the
     * reference (plus 1e-7 m for the reference's own precision) */
    assert_true(c.checked >= 4990 * 12);
    const double cpm = h->fw.drives.drive[0].winch.counts_per_m;
    if (!(c.err_max_cnt <= 0.5 + 1e-7 * cpm)) {
        fail_msg("a target %.3f counts from the reference", c.err_max_cnt);
    }
    /* the model matters: the pulley moves the length by centimetres, the stretch by about a
     * millimetre, against a count of 7.7 um */
    assert_true(c.pulley_max_m > 0.01);
    assert_true(c.stretch_max_m > 1e-4 && c.stretch_max_m < 0.01);
    /* FK of the measured lengths inverts the same model: no false tracking fault */
    assert_true(track_max < 0.5 * h->img.control.tracking_tolerance_m);
    printf("cable model: %d targets, max |target - reference| %.3f counts; pulley up to %.1f mm, "
           "stretch up to %.2f mm; tracking error up to %.2f mm\n",
           c.checked, c.err_max_cnt, 1e3 * c.pulley_max_m, 1e3 * c.stretch_max_m, 1e3 * track_max);
    free(h);
}

static void test_fk_inverts_the_model(void **state)
{
    (void)state;
    fwh_t *h = h_new();
    const double p[6] = {0.3, -0.2, 1.4, 0.0, 0.0, 0.8};
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_hold(p, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
    fwh_ideal(h);
    assert_true(ready_settled(h));
    fwh_step(h, ENDLESS_FW_CMD_START);
    int running = 0;
    double err = 1.0, ref[3] = {0.0, 0.0, 0.0};
    /* the estimate is of the lengths the drives report, which are the command of
     * tracking_delay_cycles ago (the one-cycle pipeline): compare with that one */
    const uint32_t delay = h->fw.params.tracking_delay_cycles;
    double sent[8][3];
    assert_true(delay < 8u);
    for (int s = 0; s < 2000 && fwh_event(h, ENDLESS_FW_EV_TRAJ_DONE) < 0; s++) {
        fwh_step(h, 0);
        assert_int_not_equal(h->fw.sup.state, ENDLESS_FW_STATE_FAULT);
        memcpy(sent[s % 8], h->fw.motion.pose_cmd, sizeof sent[0]);
        if (h->fw.sup.state == ENDLESS_FW_STATE_RUNNING && s >= (int)delay) {
            const double *e = h->fw.motion.pose_est;
            const double *q = sent[(s - (int)delay) % 8];
            memcpy(ref, q, sizeof ref);
            err = sqrt((e[0] - q[0]) * (e[0] - q[0]) + (e[1] - q[1]) * (e[1] - q[1]) +
                       (e[2] - q[2]) * (e[2] - q[2]));
            running++;
        }
    }
    assert_true(running > 100);
    /* the same FK on the measured lengths as they are (rigid) */
    endless_fw_data_t d;
    assert_int_equal(endless_fw_r_data_init(&h->fw.motion.model, &d, NULL), ENDLESS_OK);
    double len[ENDLESS_MAX_CABLES], rigid[6];
    endless_fw_drives_lengths(&h->fw.drives, len);
    memcpy(rigid, h->fw.motion.pose_est, sizeof rigid);
    endless_fw_fk_info_t info;
    const endless_status_t st = endless_fw_fk(&h->fw.motion.model, &d, len, rigid, NULL, &info);
    assert_true(st == ENDLESS_OK || st == ENDLESS_E_TIMEOUT);
    const double *q = ref;
    const double rigid_err =
        sqrt((rigid[0] - q[0]) * (rigid[0] - q[0]) + (rigid[1] - q[1]) * (rigid[1] - q[1]) +
             (rigid[2] - q[2]) * (rigid[2] - q[2]));
    printf("FK: %.1f um from the held pose, %.1f um without the stretch (residual %.1f um)\n",
           1e6 * err, 1e6 * rigid_err, 1e6 * info.residual_m);
    /* its residual: no pose fits the unstretched lengths (the firmware's strict limit for
     * the first estimate is a tenth of the tracking tolerance) */
    assert_true(info.residual_m > 0.1 * h->img.control.tracking_tolerance_m);
    /* the counts round the length to 7.7 um and FK stops at its tolerance: the estimate is
     * the commanded pose within 10 um (1.8 um measured); without the stretch it is 44 um off
     * and leaves a residual of a millimetre */
    if (!(err < 1e-5 && rigid_err > 2e-5)) {
        fail_msg("FK estimate %.3g m from the commanded pose, %.3g m without the stretch", err,
                 rigid_err);
    }
    free(h);
}

/* START during the settling after enable (READY, the stretch still ramping in) waits for the
 * settling and then starts, without an "ignored" event; STOP withdraws it, and so does
 * leaving READY. The port sends START once, as soon as it sees READY (hil.cable-model). */
static void test_start_waits_for_settling(void **state)
{
    (void)state;
    for (int withdraw = 0; withdraw < 2; withdraw++) {
        fwh_t *h = h_new();
        endless_fw_traj_t t;
        assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 10.0, 1.0, &t), ENDLESS_OK);
        assert_int_equal(endless_fw_set_trajectory(&h->fw, &t), ENDLESS_OK);
        assert_true(fwh_ready(h));
        assert_true(h->fw.motion.settling);
        fwh_step(h, ENDLESS_FW_CMD_START);
        assert_true(fwh_event(h, ENDLESS_FW_EV_COMMAND_IGNORED) < 0);
        assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
        if (withdraw) {
            fwh_step(h, ENDLESS_FW_CMD_STOP);
        }
        int settled_at = -1, started_at = -1;
        for (int s = 0; s < 2000 && started_at < 0; s++) {
            fwh_step(h, 0);
            assert_true(fwh_event(h, ENDLESS_FW_EV_COMMAND_IGNORED) < 0);
            if (settled_at < 0 && !h->fw.motion.settling) {
                settled_at = s;
            }
            if (h->fw.sup.state != ENDLESS_FW_STATE_READY) {
                started_at = s;
            }
        }
        assert_true(settled_at > 0);
        if (withdraw) {
            assert_int_equal(started_at, -1); /* withdrawn: READY holds */
            assert_int_equal(h->fw.sup.state, ENDLESS_FW_STATE_READY);
        } else {
            /* the cycle after the one that ended the settling */
            assert_int_equal(started_at, settled_at + 1);
            assert_true(h->fw.sup.state == ENDLESS_FW_STATE_CHECKING ||
                        h->fw.sup.state == ENDLESS_FW_STATE_RUNNING);
        }
        free(h);
    }
}

/* A robot without section 11 is rigid and straight: the commanded lengths are the core's
 * straight IK exactly (as before the section existed) */
static void test_without_section_rigid(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    assert_false(h->fw.motion.elastic);
    assert_true(fwh_ready(h));
    endless_data_f64_t data;
    endless_data_init_f64(&h->img.model, &data, NULL);
    endless_pose_f64_t pose;
    const double *q = h->fw.motion.pose_cmd;
    endless_test_pose_f64(q[0], q[1], q[2], q[3], q[4], q[5], &pose);
    assert_int_equal(endless_ik_f64(&h->img.model, &pose, &data), ENDLESS_OK);
    for (int i = 0; i < h->img.model.m; i++) {
        assert_true(h->fw.motion.len_cmd[i] == data.length[i]);
    }
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_turn_counts_from_the_cable_model),
        cmocka_unit_test(test_fk_inverts_the_model),
        cmocka_unit_test(test_start_waits_for_settling),
        cmocka_unit_test(test_without_section_rigid),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
