/* The motion part, plans and the pre-check (motion.h): a plan from the measured pose to the
 * trajectory, its limits that no sample can show, and its samples checked against the maps,
 * the orientation set, IK, the winch range, cable speed and acceleration and the forces. */
#include <math.h>
#include <string.h>

#include "endless/fw/motion.h"
#include "fw_internal.h"

/* samples between two progress calls of the start-up check (a few ms of work) */
#define CHECK_PROGRESS_CHUNK 4096u

/* ---- plans ------------------------------------------------------------------------------- */

double endless_fw_plan_traj_time(const endless_fw_plan_t *plan, double t_s)
{
    double u = t_s - (plan->has_approach ? plan->approach.duration_s : 0.0);
    if (u < 0.0) {
        u = 0.0;
    }
    if (plan->ramp_s > 0.0) {
        u = (u < plan->ramp_s) ? u * u / (2.0 * plan->ramp_s) : u - plan->ramp_s / 2.0;
    }
    return plan->t_resume_s + u;
}

endless_status_t endless_fw_plan_sample(const endless_fw_plan_t *plan,
                                        const endless_fw_traj_t *traj, double t_s, double pose[6],
                                        double *t_traj_s)
{
    if (plan->has_approach && t_s < plan->approach.duration_s) {
        *t_traj_s = plan->t_resume_s;
        return endless_fw_approach_sample(&plan->approach, t_s, pose);
    }
    *t_traj_s = endless_fw_plan_traj_time(plan, t_s);
    return endless_fw_traj_sample(traj, *t_traj_s, pose);
}

static endless_status_t plan_make(endless_fw_t *fw, const endless_fw_traj_t *traj,
                                  const double from[6], double t_resume, endless_fw_plan_t *plan,
                                  double *distance)
{
    memset(plan, 0, sizeof *plan);
    plan->t_resume_s = t_resume;
    plan->ramp_s = (t_resume > 0.0) ? fw->params.stop_time_s : 0.0;
    double first[6];
    endless_status_t st = endless_fw_traj_sample(traj, t_resume, first);
    if (st != ENDLESS_OK) {
        return st;
    }
    *distance = 0.0;
    if (from != NULL) {
        *distance = fw_pose_distance(fw, from, first);
        if (!isfinite(*distance)) {
            return ENDLESS_E_NONFINITE;
        }
        /* farther than the tracking tolerance (or than a quarter of the slowest cable's
         * travel in one cycle, so that starting needs no jump a cable could not make) */
        double vmin = fw->motion.max_speed_mps[0];
        for (uint8_t i = 1; i < fw->m; i++) {
            vmin = fmin(vmin, fw->motion.max_speed_mps[i]);
        }
        if (*distance > fw->img->control.tracking_tolerance_m ||
            *distance > 0.25 * vmin * fw->dt_s) {
            plan->has_approach = 1;
            /* a cable moves at most `distance`; the quintic's peak acceleration is
             * 10 / sqrt(3) distance / T^2, kept below the slowest winch's limit (10 % margin) */
            double amin = fw->img->winch[0].max_accel_mps2;
            for (uint8_t i = 1; i < fw->m; i++) {
                amin = fmin(amin, fw->img->winch[i].max_accel_mps2);
            }
            const double t_acc = 1.1 * sqrt(5.7735026918962576 * *distance / amin);
            st = endless_fw_approach_make(from, first, fw->params.approach_speed_mps,
                                          fw->params.approach_rate_rad_s,
                                          fmax(t_acc, 2.0 * fw->dt_s), &plan->approach);
            if (st != ENDLESS_OK) {
                return st;
            }
        }
    }
    /* plan time u after the approach that reaches the trajectory's end: the inverse of
     * plan_traj_time's ramp */
    const double rest = fmax(traj->duration_s - t_resume, 0.0);
    const double T = plan->ramp_s;
    const double u = (T <= 0.0) ? rest : (rest >= T / 2.0 ? rest + T / 2.0 : sqrt(2.0 * T * rest));
    plan->duration_s = (plan->has_approach ? plan->approach.duration_s : 0.0) + u;
    return ENDLESS_OK;
}

/* ---- the pre-check ----------------------------------------------------------------------- */

static void check_begin(endless_fw_t *fw)
{
    memset(&fw->motion.check, 0, sizeof fw->motion.check);
    /* plan_limits bounded the duration: duration / dt < 4e9, the count fits a uint32_t */
    fw->motion.check.n = (uint32_t)ceil(fw->motion.plan.duration_s / fw->dt_s - 1e-9) + 1u;
}

#define ENDLESS_FW_MAX_TURN_PER_PERIOD_RAD 0.1 /* more cannot be sampled at the loop rate */
#define ENDLESS_FW_MAX_SPEED_BOUND_RATIO 4.0   /* rate bound over the cable's speed limit */

/* the refusal of sample idx at plan time t as an event into bad (may be NULL) */
static void refuse(endless_fw_t *fw, endless_fw_event_t *bad, uint32_t idx, double t, int cable,
                   uint8_t detail, double limit)
{
    fw->motion.check.index = idx;
    if (bad == NULL) {
        return;
    }
    endless_fw_verdict(bad, ENDLESS_FW_EV_TRAJ_REFUSED, &fw->drives, cable);
    bad->cycle = fw->cycle;
    bad->state = (int8_t)fw->sup.state;
    bad->detail = detail;
    bad->value = t;
    bad->limit = limit;
    bad->aux[0] = (double)idx;
}

/* What the samples cannot show: a plan longer than the pre-check may cover (its sample count
 * would overflow or take too long), and motion between two samples faster than the loop can
 * represent, from the rates of the trajectory's and the approach's own definitions: a cable
 * i moves at most lin + ang |b_i| (m/s). Above the cable's limit but within 4 times it, the
 * sampled speed check decides (docs/safety: the bound is crude for rotations). 0 when refused
 * (bad filled). */
static int plan_limits(endless_fw_t *fw, const endless_fw_traj_t *traj, endless_fw_event_t *bad)
{
    const endless_fw_plan_t *plan = &fw->motion.plan;
    /* the sample count is a uint32_t: 1e6 s (the largest max_plan_s) at a 100 kHz loop would
     * not fit, so the period bounds it too */
    if (!(plan->duration_s <= fw->params.max_plan_s) || !(plan->duration_s / fw->dt_s < 4.0e9)) {
        refuse(fw, bad, 0, 0.0, -1, ENDLESS_FW_DETAIL_REFUSED_DURATION, fw->params.max_plan_s);
        if (bad != NULL) {
            bad->value = plan->duration_s;
        }
        return 0;
    }
    double lin = 0.0;
    double ang = 0.0;
    if (endless_fw_traj_rate_bound(traj, &lin, &ang) != ENDLESS_OK) {
        refuse(fw, bad, 0, 0.0, -1, ENDLESS_FW_DETAIL_REFUSED_NONFINITE, 0.0);
        return 0;
    }
    if (plan->has_approach) {
        const endless_fw_approach_t *a = &plan->approach;
        double dp = 0.0;
        double dr = 0.0;
        for (int k = 0; k < 3; k++) {
            dp += (a->to[k] - a->from[k]) * (a->to[k] - a->from[k]);
            dr += fabs(a->to[3 + k] - a->from[3 + k]);
        }
        /* the quintic's peak rate is 15/8 of the mean */
        lin = fmax(lin, 15.0 / 8.0 * sqrt(dp) / a->duration_s);
        ang = fmax(ang, 15.0 / 8.0 * dr / a->duration_s);
    }
    if (ang * fw->dt_s > ENDLESS_FW_MAX_TURN_PER_PERIOD_RAD) {
        refuse(fw, bad, 0, 0.0, -1, ENDLESS_FW_DETAIL_REFUSED_TURN_RATE,
               ENDLESS_FW_MAX_TURN_PER_PERIOD_RAD);
        if (bad != NULL) {
            bad->aux[1] = ang * fw->dt_s;
        }
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const double bound = lin + ang * fw->motion.b_norm_m[i];
        if (bound > ENDLESS_FW_MAX_SPEED_BOUND_RATIO * fw->motion.max_speed_mps[i]) {
            refuse(fw, bad, 0, 0.0, i, ENDLESS_FW_DETAIL_REFUSED_TOO_FAST,
                   fw->motion.max_speed_mps[i]);
            if (bad != NULL) {
                bad->aux[1] = bound;
            }
            return 0;
        }
    }
    return 1;
}

/* the force distribution of the sample in chk_data into f; 0 when refused */
static int check_forces(endless_fw_t *fw, uint32_t idx, double t, endless_fw_real_t f[],
                        endless_fw_fd_info_t *info, endless_fw_event_t *bad)
{
    const endless_status_t st =
        endless_fw_r_fd_nearest(&fw->motion.model, &fw->motion.chk_data, fw->motion.wrench,
                                &fw->motion.fd_opts, &fw->motion.chk_warm, f, info);
    if (st != ENDLESS_OK) {
        refuse(fw, bad, idx, t, -1, ENDLESS_FW_DETAIL_REFUSED_FORCES, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)info->reason;
        }
        return 0;
    }
    return 1;
}

/* one sample's checks after the maps: orientation, IK, winch range, speed, acceleration,
 * forces (with an EA: the forces before the winch range); 0 when refused */
static int check_sample(endless_fw_t *fw, uint32_t idx, double t, const double pose[6],
                        endless_fw_event_t *bad)
{
    endless_fw_check_t *c = &fw->motion.check;
    int axis = 0;
    if (!fw_orientation_ok(fw->img, pose, &axis)) {
        refuse(fw, bad, idx, t, -1, ENDLESS_FW_DETAIL_REFUSED_ORIENTATION, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)axis;
            bad->aux[1] = pose[3 + axis];
        }
        return 0;
    }
    endless_status_t st = fw_ik6(fw, &fw->motion.chk_data, pose);
    if (st != ENDLESS_OK) {
        refuse(fw, bad, idx, t, -1, ENDLESS_FW_DETAIL_REFUSED_IK, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)st;
        }
        return 0;
    }
    /* with an EA the lengths checked are the commanded, unstretched ones: the forces first */
    endless_fw_real_t f[ENDLESS_MAX_CABLES];
    endless_fw_fd_info_t info;
    if (fw->motion.elastic && !check_forces(fw, idx, t, f, &info, bad)) {
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const double lg = (double)fw->motion.chk_data.length[i];
        const double l = fw->motion.elastic ? fw_unstretched(fw, i, lg, (double)f[i]) : lg;
        int32_t cnt = 0;
        if (endless_fw_winch_counts(&fw->drives.drive[i].winch, l, &cnt) != ENDLESS_OK) {
            refuse(fw, bad, idx, t, i, ENDLESS_FW_DETAIL_REFUSED_WINCH_RANGE,
                   fw->drives.drive[i].winch.max_length_m);
            if (bad != NULL) {
                bad->aux[1] = l;
            }
            return 0;
        }
        const double v = (idx == 0) ? 0.0 : (l - c->len_prev[i]) / fw->dt_s;
        if (fabs(v) > fw->motion.max_speed_mps[i] * (1.0 + 1e-9)) {
            refuse(fw, bad, idx, t, i, ENDLESS_FW_DETAIL_REFUSED_SPEED,
                   fw->motion.max_speed_mps[i]);
            if (bad != NULL) {
                bad->aux[1] = fabs(v);
            }
            return 0;
        }
        const double a = (idx <= 1) ? 0.0 : (v - c->speed_prev[i]) / fw->dt_s;
        const double amax = fw->img->winch[i].max_accel_mps2;
        if (fabs(a) > amax * (1.0 + 1e-9)) {
            refuse(fw, bad, idx, t, i, ENDLESS_FW_DETAIL_REFUSED_ACCEL, amax);
            if (bad != NULL) {
                bad->aux[1] = fabs(a);
            }
            return 0;
        }
        c->len_prev[i] = l;
        c->speed_prev[i] = v;
    }
    return fw->motion.elastic || check_forces(fw, idx, t, f, &info, bad);
}

int fw_motion_check_run(endless_fw_t *fw, uint32_t max, endless_fw_event_t *bad)
{
    endless_fw_check_t *c = &fw->motion.check;
    const endless_fw_traj_t *traj = fw->motion.traj;
    uint32_t done = 0;
    while (done < max && c->index < c->n) {
        uint32_t chunk = c->n - c->index;
        if (chunk > ENDLESS_FW_CHECK_CHUNK) {
            chunk = ENDLESS_FW_CHECK_CHUNK;
        }
        if (chunk > max - done) {
            chunk = max - done;
        }
        double poses[ENDLESS_FW_CHECK_CHUNK][6];
        double pos[ENDLESS_FW_CHECK_CHUNK][3];
        double times[ENDLESS_FW_CHECK_CHUNK];
        for (uint32_t k = 0; k < chunk; k++) {
            double t = (double)(c->index + k) * fw->dt_s;
            if (t > fw->motion.plan.duration_s) {
                t = fw->motion.plan.duration_s;
            }
            times[k] = t;
            double tt = 0.0;
            const endless_status_t st =
                endless_fw_plan_sample(&fw->motion.plan, traj, t, poses[k], &tt);
            if (st != ENDLESS_OK || !fw_finite6(poses[k])) {
                refuse(fw, bad, c->index + k, t, -1, ENDLESS_FW_DETAIL_REFUSED_NONFINITE, 0.0);
                return -1;
            }
            pos[k][0] = poses[k][0];
            pos[k][1] = poses[k][1];
            pos[k][2] = poses[k][2];
        }
        size_t first_bad = chunk;
        endless_image_pos_t verdict = ENDLESS_IMAGE_POS_OK;
        const endless_status_t st =
            endless_image_check_path(fw->img, (const double(*)[3])pos, chunk, &first_bad, &verdict);
        if (st != ENDLESS_OK) {
            refuse(fw, bad, c->index, times[0], -1, ENDLESS_FW_DETAIL_REFUSED_MAP_CHECK, 0.0);
            if (bad != NULL) {
                bad->arg = (int16_t)st;
            }
            return -1;
        }
        for (uint32_t k = 0; k < chunk; k++) {
            const uint32_t idx = c->index + k;
            if ((size_t)k == first_bad) {
                refuse(fw, bad, idx, times[k], -1, ENDLESS_FW_DETAIL_REFUSED_POSITION, 0.0);
                if (bad != NULL) {
                    bad->arg = (int16_t)verdict;
                    bad->aux[1] = poses[k][0];
                    bad->aux[2] = poses[k][1];
                    bad->aux[3] = poses[k][2];
                }
                return -1;
            }
            if (!check_sample(fw, idx, times[k], poses[k], bad)) {
                return -1;
            }
        }
        c->index += chunk;
        done += chunk;
    }
    return (c->index >= c->n) ? 1 : 0;
}

endless_status_t endless_fw_check_trajectory(endless_fw_t *fw, const endless_fw_traj_t *traj,
                                             const double from[6], endless_fw_event_t *bad,
                                             uint32_t *n_samples)
{
    return endless_fw_check_trajectory_progress(fw, traj, from, bad, n_samples, NULL, NULL);
}

endless_status_t endless_fw_check_trajectory_progress(
    endless_fw_t *fw, const endless_fw_traj_t *traj, const double from[6], endless_fw_event_t *bad,
    uint32_t *n_samples, endless_fw_check_progress_fn progress, void *ctx)
{
    if (fw == NULL || traj == NULL || fw->img == NULL || traj->kind == ENDLESS_FW_TRAJ_NONE ||
        fw->sup.state == ENDLESS_FW_STATE_CHECKING) {
        return ENDLESS_E_ARG;
    }
    const endless_fw_plan_t saved = fw->motion.plan;
    const endless_fw_traj_t *saved_traj = fw->motion.traj;
    double dist = 0.0;
    endless_status_t st = plan_make(fw, traj, from, 0.0, &fw->motion.plan, &dist);
    if (st != ENDLESS_OK) {
        fw->motion.plan = saved;
        refuse(fw, bad, 0, 0.0, -1, ENDLESS_FW_DETAIL_REFUSED_PLAN, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)st;
        }
        return ENDLESS_E_RANGE;
    }
    fw->motion.traj = traj;
    if (!plan_limits(fw, traj, bad)) {
        fw->motion.plan = saved;
        fw->motion.traj = saved_traj;
        return ENDLESS_E_RANGE;
    }
    check_begin(fw);
    int r = 0;
    while (r == 0) {
        r = fw_motion_check_run(fw, (progress != NULL) ? CHECK_PROGRESS_CHUNK : 0xFFFFFFFFu, bad);
        if (r == 0 && progress != NULL) {
            progress(ctx, fw->motion.check.index, fw->motion.check.n);
        }
    }
    if (n_samples != NULL) {
        *n_samples = (r > 0) ? fw->motion.check.n : fw->motion.check.index;
    }
    fw->motion.plan = saved;
    fw->motion.traj = saved_traj;
    return (r > 0) ? ENDLESS_OK : ENDLESS_E_RANGE;
}

int fw_motion_start_plan(endless_fw_t *fw, endless_fw_output_t *out, double t_resume_s)
{
    double dist = 0.0;
    double from[6];
    memcpy(from, fw->motion.pose_est, sizeof from);
    fw_clamp_orientation(fw->img, from);
    const endless_status_t st =
        plan_make(fw, fw->motion.traj, from, t_resume_s, &fw->motion.plan, &dist);
    if (st != ENDLESS_OK) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_TRAJ_REFUSED, &fw->drives, -1);
        v.detail = ENDLESS_FW_DETAIL_REFUSED_PLAN;
        v.arg = (int16_t)st;
        fw_push_event(fw, out, &v);
        return 0;
    }
    endless_fw_event_t bad;
    if (!plan_limits(fw, fw->motion.traj, &bad)) {
        fw_push_event(fw, out, &bad);
        return 0;
    }
    if (fw->motion.plan.has_approach) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_APPROACH, &fw->drives, -1);
        v.value = dist;
        v.limit = fw->img->control.tracking_tolerance_m;
        v.aux[0] = fw->motion.plan.approach.duration_s;
        fw_push_event(fw, out, &v);
    }
    check_begin(fw);
    return 1;
}
