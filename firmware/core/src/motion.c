/* The motion part: plans, the pre-check, IK -> forces -> lengths, FK tracking (motion.h). */
#include "endless/fw/motion.h"

#include <math.h>
#include <string.h>

#include "fw_internal.h"

#define ENDLESS_FW_FK_FIRST_ITER 100u /* the first FK after enable starts from far away */

/* ---- helpers ----------------------------------------------------------------------------- */

static int finite6(const double p[6])
{
    for (int i = 0; i < 6; i++) {
        if (!isfinite(p[i])) {
            return 0;
        }
    }
    return 1;
}

/* angle of R_a^T R_b [rad] */
static double rot_angle(const double Ra[9], const double Rb[9])
{
    double tr = 0.0;
    for (int i = 0; i < 3; i++) {
        for (int k = 0; k < 3; k++) {
            tr += Ra[3 * k + i] * Rb[3 * k + i];
        }
    }
    double c = (tr - 1.0) / 2.0;
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    return acos(c);
}

/* |p_a - p_b| + b_max * angle(R_a^T R_b) */
static double pose_distance(const endless_fw_t *fw, const double a[6], const double b[6])
{
    double Ra[9];
    double Rb[9];
    if (endless_rot_from_rpy_f64(a[3], a[4], a[5], Ra) != ENDLESS_OK ||
        endless_rot_from_rpy_f64(b[3], b[4], b[5], Rb) != ENDLESS_OK) {
        return INFINITY;
    }
    const double dx = a[0] - b[0];
    const double dy = a[1] - b[1];
    const double dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz) + fw->motion.b_max_m * rot_angle(Ra, Rb);
}

/* roll/pitch inside the set's range, yaw inside it or the set is a full turn; axis = the first
 * axis outside (0 roll, 1 pitch, 2 yaw) */
static int orientation_ok(const endless_image_t *img, const double pose[6], int *axis)
{
    const endless_image_orientation_t *o = &img->orientation;
    for (int a = 0; a < 3; a++) {
        if (o->full_turn[a]) {
            continue;
        }
        const double v = pose[3 + a];
        const double lo = o->min_rad[a];
        const double hi = (o->n[a] <= 1u) ? o->min_rad[a] : o->max_rad[a];
        if (!(v >= lo - 1e-9 && v <= hi + 1e-9)) {
            *axis = a;
            return 0;
        }
    }
    return 1;
}

/* the nearest pose whose roll/pitch/yaw lie in the set: the measured pose (FK) is off the set
 * by its estimation error, while a commanded pose must be in it */
static void clamp_orientation(const endless_image_t *img, double pose[6])
{
    const endless_image_orientation_t *o = &img->orientation;
    for (int a = 0; a < 3; a++) {
        if (o->full_turn[a]) {
            continue;
        }
        const double lo = o->min_rad[a];
        const double hi = (o->n[a] <= 1u) ? o->min_rad[a] : o->max_rad[a];
        if (pose[3 + a] < lo) {
            pose[3 + a] = lo;
        }
        if (pose[3 + a] > hi) {
            pose[3 + a] = hi;
        }
    }
}

/* IK at a pose given as x, y, z, roll, pitch, yaw, in the step's format */
static endless_status_t ik6(const endless_fw_t *fw, endless_fw_data_t *data, const double p[6])
{
    endless_fw_pose_t pose;
    pose.r[0] = (endless_fw_real_t)p[0];
    pose.r[1] = (endless_fw_real_t)p[1];
    pose.r[2] = (endless_fw_real_t)p[2];
#if defined(ENDLESS_FW_F32)
    /* an unwrapped yaw of many turns loses its fraction as a float: reduce it first */
    const double yaw = p[5] - 6.283185307179586 * round(p[5] / 6.283185307179586);
#else
    const double yaw = p[5];
#endif
    endless_status_t st = endless_fw_r_rot_from_rpy(
        (endless_fw_real_t)p[3], (endless_fw_real_t)p[4], (endless_fw_real_t)yaw, pose.R);
    if (st != ENDLESS_OK) {
        return st;
    }
    return endless_fw_r_ik(&fw->motion.model, &pose, data);
}

static void fault_nonfinite(endless_fw_t *fw, endless_fw_output_t *out, uint8_t detail, int cable)
{
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_NONFINITE, &fw->drives, cable);
    v.detail = detail;
    fw_fault(fw, out, &v);
}

/* ---- init -------------------------------------------------------------------------------- */

endless_status_t fw_motion_init(endless_fw_t *fw, endless_fw_event_t *why)
{
    endless_fw_motion_t *mo = &fw->motion;
    endless_fw_r_model_from_f64(&fw->img->model, &mo->model);
    for (int k = 0; k < 6; k++) {
        mo->wrench[k] = (endless_fw_real_t)fw->img->wrench[k];
    }
    endless_model_fault_t mf;
    endless_status_t st = endless_fw_r_data_init(&mo->model, &mo->data, &mf);
    if (st == ENDLESS_OK) {
        st = endless_fw_r_data_init(&mo->model, &mo->fk_data, &mf);
    }
    if (st == ENDLESS_OK) {
        st = endless_fw_r_data_init(&mo->model, &mo->chk_data, &mf);
    }
    if (st != ENDLESS_OK) {
        if (why != NULL) {
            memset(why, 0, sizeof *why);
            why->code = ENDLESS_FW_EV_INIT_REFUSED;
            why->severity = ENDLESS_FW_SEV_FAULT;
            why->detail = ENDLESS_FW_DETAIL_INIT_MODEL;
            why->cable = (int16_t)mf.cable;
            why->bus = -1;
            why->node = -1;
            why->arg = (int16_t)mf.field;
        }
        return st;
    }
    endless_fw_r_fd_opts_default(&mo->fd_opts);
    endless_fw_r_fd_warm_reset(&mo->fd_warm);
    endless_fw_r_fd_warm_reset(&mo->chk_warm);
    fw->m = mo->model.m;
    for (uint8_t i = 0; i < fw->m; i++) {
        double bn = 0.0;
        for (int k = 0; k < 3; k++) {
            bn += fw->img->model.platform[i][k] * fw->img->model.platform[i][k];
        }
        bn = sqrt(bn);
        if (bn > mo->b_max_m) {
            mo->b_max_m = bn;
        }
    }
    mo->time_scale = 1.0;
    return ENDLESS_OK;
}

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
        *distance = pose_distance(fw, from, first);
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
    /* plan_limits bounded the duration: the count fits (max_plan_s <= 1e6 s, dt >= 10 us) */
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
    if (!(plan->duration_s <= fw->params.max_plan_s)) {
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
        double b = 0.0;
        for (int k = 0; k < 3; k++) {
            b += fw->img->model.platform[i][k] * fw->img->model.platform[i][k];
        }
        const double bound = lin + ang * sqrt(b);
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

/* one sample's checks after the maps: orientation, IK, winch range, speed, acceleration,
 * forces; 0 when refused */
static int check_sample(endless_fw_t *fw, uint32_t idx, double t, const double pose[6],
                        endless_fw_event_t *bad)
{
    endless_fw_check_t *c = &fw->motion.check;
    int axis = 0;
    if (!orientation_ok(fw->img, pose, &axis)) {
        refuse(fw, bad, idx, t, -1, ENDLESS_FW_DETAIL_REFUSED_ORIENTATION, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)axis;
            bad->aux[1] = pose[3 + axis];
        }
        return 0;
    }
    endless_status_t st = ik6(fw, &fw->motion.chk_data, pose);
    if (st != ENDLESS_OK) {
        refuse(fw, bad, idx, t, -1, ENDLESS_FW_DETAIL_REFUSED_IK, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)st;
        }
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const double l = (double)fw->motion.chk_data.length[i];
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
    endless_fw_real_t f[ENDLESS_MAX_CABLES];
    endless_fw_fd_info_t info;
    st = endless_fw_r_fd_nearest(&fw->motion.model, &fw->motion.chk_data, fw->motion.wrench,
                                 &fw->motion.fd_opts, &fw->motion.chk_warm, f, &info);
    if (st != ENDLESS_OK) {
        refuse(fw, bad, idx, t, -1, ENDLESS_FW_DETAIL_REFUSED_FORCES, 0.0);
        if (bad != NULL) {
            bad->arg = (int16_t)info.reason;
        }
        return 0;
    }
    return 1;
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
            if (st != ENDLESS_OK || !finite6(poses[k])) {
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
        r = fw_motion_check_run(fw, 0xFFFFFFFFu, bad);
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
    clamp_orientation(fw->img, from);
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

/* ---- per-cycle control ------------------------------------------------------------------- */

int fw_motion_estimate(endless_fw_t *fw, endless_fw_output_t *out, uint8_t max_iter, int strict)
{
    endless_fw_motion_t *mo = &fw->motion;
    double len[ENDLESS_MAX_CABLES];
    endless_fw_drives_lengths(&fw->drives, len);
    double pose[6];
    memcpy(pose, mo->pose_est, sizeof pose);
    endless_fw_fk_opts_t o = fw->params.fk;
    o.max_iter = max_iter;
    endless_fw_fk_info_t info = {0, 0.0};
    const endless_status_t st = endless_fw_fk(&mo->model, &mo->fk_data, len, pose, &o, &info);
    const double tol = fw->img->control.tracking_tolerance_m;
    const int usable =
        (st == ENDLESS_OK || st == ENDLESS_E_TIMEOUT) && finite6(pose) && isfinite(info.residual_m);
    if (usable && (!strict || st == ENDLESS_OK || info.residual_m <= 0.1 * tol)) {
        memcpy(mo->pose_est, pose, sizeof pose);
        mo->est_valid = 1;
        mo->fk_residual_m = (st == ENDLESS_OK) ? 0.0 : info.residual_m;
        return 1;
    }
    if (st == ENDLESS_E_NONFINITE || (usable == 0 && !finite6(pose))) {
        fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_FK, -1);
    } else {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_FK, &fw->drives, -1);
        v.arg = (int16_t)st;
        v.value = info.residual_m;
        v.limit = 0.1 * tol;
        fw_fault(fw, out, &v);
    }
    return 0;
}

int fw_motion_hold_measured(endless_fw_t *fw, endless_fw_output_t *out)
{
    endless_fw_motion_t *mo = &fw->motion;
    if (!mo->est_valid) {
        /* first estimate: start from the centre of the frame box, or the trajectory start */
        double seed[6] = {0};
        for (int k = 0; k < 3; k++) {
            seed[k] = 0.5 * (fw->img->frame_min_m[k] + fw->img->frame_max_m[k]);
        }
        if (mo->traj != NULL) {
            (void)endless_fw_traj_sample(mo->traj, 0.0, seed);
        }
        memcpy(mo->pose_est, seed, sizeof seed);
    }
    if (!fw_motion_estimate(fw, out, ENDLESS_FW_FK_FIRST_ITER, 1)) {
        return 0;
    }
    memcpy(mo->pose_hold, mo->pose_est, sizeof mo->pose_hold);
    clamp_orientation(fw->img, mo->pose_hold);
    memcpy(mo->pose_cmd, mo->pose_hold, sizeof mo->pose_cmd);
    mo->len_prev_valid = 0;
    mo->pose_sent_n = 0;
    mo->time_scale = 1.0;
    return 1;
}

/* the checks of the commanded pose before IK; 0 on fault */
static int check_command(endless_fw_t *fw, endless_fw_output_t *out, const double p[6])
{
    if (!finite6(p)) {
        fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_POSE, -1);
        return 0;
    }
    int axis = 0;
    if (!orientation_ok(fw->img, p, &axis)) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_OUTSIDE_MAPS, &fw->drives, -1);
        v.detail = ENDLESS_FW_DETAIL_MAPS_ORIENTATION;
        v.arg = (int16_t)axis;
        v.value = p[3 + axis];
        v.limit = fw->img->orientation.max_rad[axis];
        fw_fault(fw, out, &v);
        return 0;
    }
    endless_image_pos_t verdict = ENDLESS_IMAGE_POS_OK;
    const endless_status_t st = endless_image_check_position(fw->img, p, &verdict);
    if (st != ENDLESS_OK || verdict != ENDLESS_IMAGE_POS_OK) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_OUTSIDE_MAPS, &fw->drives, -1);
        v.value = (double)verdict;
        v.aux[0] = p[0];
        v.aux[1] = p[1];
        v.aux[2] = p[2];
        fw_fault(fw, out, &v);
        return 0;
    }
    return 1;
}

/* the tracking error against the command the drives report on; 0 on fault */
static int track(endless_fw_t *fw, endless_fw_output_t *out)
{
    endless_fw_motion_t *mo = &fw->motion;
    const uint32_t ring = ENDLESS_FW_TRACK_DELAY_MAX + 1u;
    const double *ref = mo->pose_cmd;
    const uint32_t delay = fw->params.tracking_delay_cycles;
    if (delay > 0u && mo->pose_sent_n > 0u) {
        /* the command of `delay` cycles ago, or the oldest kept right after a (re)start */
        const uint32_t back = (delay <= mo->pose_sent_n) ? delay : mo->pose_sent_n;
        ref = mo->pose_sent[(mo->pose_sent_head + ring - back) % ring];
    }
    double ref_pose[6];
    memcpy(ref_pose, ref, sizeof ref_pose);
    memcpy(mo->pose_sent[mo->pose_sent_head], mo->pose_cmd, sizeof mo->pose_sent[0]);
    mo->pose_sent_head = (mo->pose_sent_head + 1u) % ring;
    if (mo->pose_sent_n < ring) {
        mo->pose_sent_n++;
    }
    /* forward kinematics of what the drives report, against the command they were
     * reporting on (params.tracking_delay_cycles) */
    if (!endless_fw_drives_all_tpdo(&fw->drives)) {
        return 1;
    }
    if (!fw_motion_estimate(fw, out, fw->params.fk.max_iter, 0)) {
        return 0;
    }
    mo->tracking_error_m = pose_distance(fw, ref_pose, mo->pose_est) + mo->fk_residual_m;
    const double tol = fw->img->control.tracking_tolerance_m;
    if (!isfinite(mo->tracking_error_m)) {
        fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_TRACKING, -1);
        return 0;
    }
    if (mo->tracking_error_m > tol) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_TRACKING, &fw->drives, -1);
        v.value = mo->tracking_error_m;
        v.limit = tol;
        fw_fault(fw, out, &v);
        return 0;
    }
    return 1;
}

int fw_motion_control(endless_fw_t *fw, endless_fw_output_t *out)
{
    endless_fw_motion_t *mo = &fw->motion;
    const double *p = mo->pose_cmd;
    if (!check_command(fw, out, p)) {
        return 0;
    }
    endless_status_t st = ik6(fw, &mo->data, p);
    if (st != ENDLESS_OK) {
        if (st == ENDLESS_E_NONFINITE) {
            fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_IK, -1);
        } else {
            endless_fw_event_t v;
            endless_fw_verdict(&v, ENDLESS_FW_EV_IK, &fw->drives, -1);
            v.arg = (int16_t)st;
            fw_fault(fw, out, &v);
        }
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const double l = (double)mo->data.length[i];
        if (!isfinite(l)) {
            fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_LENGTH, i);
            return 0;
        }
        const double v = mo->len_prev_valid ? (l - mo->len_prev[i]) / fw->dt_s : 0.0;
        if (fabs(v) > mo->max_speed_mps[i] * (1.0 + 1e-9)) {
            endless_fw_event_t e;
            endless_fw_verdict(&e, ENDLESS_FW_EV_CABLE_SPEED, &fw->drives, i);
            e.value = fabs(v);
            e.limit = mo->max_speed_mps[i];
            fw_fault(fw, out, &e);
            return 0;
        }
        mo->len_cmd[i] = l;
        mo->speed_cmd[i] = v;
    }
    endless_fw_real_t f[ENDLESS_MAX_CABLES];
    endless_fw_fd_info_t info;
    memset(&info, 0, sizeof info);
    st = endless_fw_r_fd_nearest(&mo->model, &mo->data, mo->wrench, &mo->fd_opts, &mo->fd_warm, f,
                                 &info);
    mo->fd_iterations = info.iterations;
    if (st != ENDLESS_OK) {
        if (st == ENDLESS_E_NONFINITE) {
            fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_FORCES, -1);
        } else {
            endless_fw_event_t v;
            endless_fw_verdict(&v, ENDLESS_FW_EV_FORCES_INFEASIBLE, &fw->drives, info.worst_cable);
            v.value = (double)info.reason;
            v.aux[0] = p[0];
            v.aux[1] = p[1];
            v.aux[2] = p[2];
            fw_fault(fw, out, &v);
        }
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        if (!isfinite(f[i])) {
            fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_FORCE, i);
            return 0;
        }
        mo->force[i] = (double)f[i];
    }
    mo->force_valid = 1;
    memcpy(mo->len_prev, mo->len_cmd, sizeof mo->len_prev);
    mo->len_prev_valid = 1;
    return track(fw, out);
}
