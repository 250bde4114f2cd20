/* The motion part (motion.h): per cycle IK -> forces -> lengths and FK tracking; its plans and
 * the pre-check are in plan.c. */
#include "endless/fw/motion.h"

#include <math.h>
#include <string.h>

#include "fw_internal.h"

#define ENDLESS_FW_FK_FIRST_ITER 100u /* the first FK after enable starts from far away */

/* ---- helpers ----------------------------------------------------------------------------- */

int fw_finite6(const double p[6])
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
double fw_pose_distance(const endless_fw_t *fw, const double a[6], const double b[6])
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
int fw_orientation_ok(const endless_image_t *img, const double pose[6], int *axis)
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
void fw_clamp_orientation(const endless_image_t *img, double pose[6])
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
endless_status_t fw_ik6(const endless_fw_t *fw, endless_fw_data_t *data, const double p[6])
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

double fw_unstretched(const endless_fw_t *fw, uint8_t i, double l, double f)
{
    const double ea = fw->img->ea_n[i];
    return ea > 0.0 ? l / (1.0 + f / ea) : l;
}

double fw_stretched(const endless_fw_t *fw, uint8_t i, double l0, double f)
{
    const double ea = fw->img->ea_n[i];
    return ea > 0.0 ? l0 * (1.0 + f / ea) : l0;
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
        mo->b_norm_m[i] = bn;
        if (bn > mo->b_max_m) {
            mo->b_max_m = bn;
        }
    }
    mo->elastic = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        mo->elastic = (uint8_t)(mo->elastic | (fw->img->ea_n[i] > 0.0 ? 1u : 0u));
        mo->stretch_force[i] = fw->img->model.f_min[i];
    }
    mo->time_scale = 1.0;
    return ENDLESS_OK;
}

/* ---- per-cycle control ------------------------------------------------------------------- */

/* The planned forces at pose p (chk_data, chk_warm) into f; 0 when there is no distribution. */
static int planned_forces(endless_fw_t *fw, const double p[6], double f[])
{
    endless_fw_motion_t *mo = &fw->motion;
    if (fw_ik6(fw, &mo->chk_data, p) != ENDLESS_OK) {
        return 0;
    }
    endless_fw_real_t fr[ENDLESS_MAX_CABLES];
    endless_fw_fd_info_t info;
    memset(&info, 0, sizeof info);
    if (endless_fw_r_fd_nearest(&mo->model, &mo->chk_data, mo->wrench, &mo->fd_opts, &mo->chk_warm,
                                fr, &info) != ENDLESS_OK) {
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        if (!isfinite(fr[i])) {
            return 0;
        }
        f[i] = (double)fr[i];
    }
    return 1;
}

/* FK of the measured lengths: the commanded lengths are the unstretched ones, so each is
 * stretched by the force it was commanded for before the geometric FK */
static endless_status_t fk_measured(endless_fw_t *fw, double pose[6], const endless_fw_fk_opts_t *o,
                                    endless_fw_fk_info_t *info)
{
    endless_fw_motion_t *mo = &fw->motion;
    double len[ENDLESS_MAX_CABLES];
    endless_fw_drives_lengths(&fw->drives, len);
    for (uint8_t i = 0; i < fw->m; i++) {
        len[i] = fw_stretched(fw, i, len[i], mo->stretch_force[i]);
    }
    return endless_fw_fk(&mo->model, &mo->fk_data, len, pose, o, info);
}

int fw_motion_estimate(endless_fw_t *fw, endless_fw_output_t *out, uint8_t max_iter, int strict)
{
    endless_fw_motion_t *mo = &fw->motion;
    double pose[6];
    memcpy(pose, mo->pose_est, sizeof pose);
    endless_fw_fk_opts_t o = fw->params.fk;
    o.max_iter = max_iter;
    endless_fw_fk_info_t info = {0, 0.0};
    const endless_status_t st = fk_measured(fw, pose, &o, &info);
    const double tol = fw->img->control.tracking_tolerance_m;
    const int usable = (st == ENDLESS_OK || st == ENDLESS_E_TIMEOUT) && fw_finite6(pose) &&
                       isfinite(info.residual_m);
    if (usable && (!strict || st == ENDLESS_OK || info.residual_m <= 0.1 * tol)) {
        memcpy(mo->pose_est, pose, sizeof pose);
        mo->est_valid = 1;
        mo->fk_residual_m = (st == ENDLESS_OK) ? 0.0 : info.residual_m;
        return 1;
    }
    if (st == ENDLESS_E_NONFINITE || (usable == 0 && !fw_finite6(pose))) {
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
    fw_clamp_orientation(fw->img, mo->pose_hold);
    /* the first command is the measured pose; the speed check compares it with the actual
     * lengths (issue 16 finding 4: a tilted platform used to get the clamped pose at once) */
    memcpy(mo->pose_cmd, mo->pose_est, sizeof mo->pose_cmd);
    endless_fw_drives_lengths(&fw->drives, mo->len_prev);
    mo->len_prev_valid = 1;
    mo->settling = 0;
    /* elastic cables: the hold pose's lengths at its planned forces, reached from the
     * measured ones with the stretch force blended in by the settling */
    double fh[ENDLESS_MAX_CABLES];
    const double *fl = mo->stretch_force;
    if (mo->elastic && planned_forces(fw, mo->pose_hold, fh)) {
        fl = fh;
    }
    memcpy(mo->stretch_from, mo->stretch_force, sizeof mo->stretch_from);
    mo->settle_w = 1.0;
    if (fw_ik6(fw, &mo->chk_data, mo->pose_hold) == ENDLESS_OK) {
        double far = 0.0;
        for (uint8_t i = 0; i < fw->m; i++) {
            const double lh = fw_unstretched(fw, i, (double)mo->chk_data.length[i], fl[i]);
            const double dl = fabs(lh - mo->len_prev[i]);
            double t = dl / (0.5 * mo->max_speed_mps[i]);
            if (mo->elastic) {
                /* the pretension's change is centimetres (100 N over 3 m of a 20 kN cable):
                 * the smoothstep's peak acceleration 6 dl / T^2 also within half the winch's */
                const double ta = sqrt(6.0 * dl / (0.5 * fw->img->winch[i].max_accel_mps2)) / 1.5;
                t = ta > t ? ta : t;
            }
            far = t > far ? t : far;
        }
        if (!(far > fw->dt_s)) {
            /* within one cycle at half the speed limit: the hold pose at once */
            memcpy(mo->pose_cmd, mo->pose_hold, sizeof mo->pose_cmd);
        } else if (isfinite(far)) {
            /* smoothstep: its peak speed is 1.5 x the mean */
            mo->settling = 1;
            mo->settle_w = 0.0;
            memcpy(mo->settle_from, mo->pose_est, sizeof mo->settle_from);
            mo->settle_t_s = 0.0;
            mo->settle_T_s = 1.5 * far;
        }
    }
    mo->pose_sent_n = 0;
    mo->stop.n_sent = 0;
    mo->time_scale = 1.0;
    return 1;
}

void fw_motion_hold_pose(endless_fw_t *fw)
{
    endless_fw_motion_t *mo = &fw->motion;
    if (!mo->settling) {
        memcpy(mo->pose_cmd, mo->pose_hold, sizeof mo->pose_cmd);
        return;
    }
    mo->settle_t_s += fw->dt_s;
    double u = mo->settle_t_s / mo->settle_T_s;
    if (u >= 1.0) {
        u = 1.0;
        mo->settling = 0;
    }
    const double w = u * u * (3.0 - 2.0 * u);
    mo->settle_w = w;
    for (int k = 0; k < 6; k++) {
        mo->pose_cmd[k] = mo->settle_from[k] + w * (mo->pose_hold[k] - mo->settle_from[k]);
    }
}

/* the checks of the commanded pose before IK; 0 on fault */
static int check_command(endless_fw_t *fw, endless_fw_output_t *out, const double p[6])
{
    if (!fw_finite6(p)) {
        fault_nonfinite(fw, out, ENDLESS_FW_DETAIL_NF_POSE, -1);
        return 0;
    }
    int axis = 0;
    /* settling: the platform is where it was measured, on its way into the set */
    if (!fw->motion.settling && !fw_orientation_ok(fw->img, p, &axis)) {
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
    mo->tracking_error_m = fw_pose_distance(fw, ref_pose, mo->pose_est) + mo->fk_residual_m;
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

static void verdict_nonfinite(const endless_fw_t *fw, endless_fw_event_t *v, uint8_t detail,
                              int cable)
{
    endless_fw_verdict(v, ENDLESS_FW_EV_NONFINITE, &fw->drives, cable);
    v->detail = detail;
}

/* The force distribution of mo->data (the IK of pose p) into f; 0 with the verdict in why. */
static int solve_forces(endless_fw_t *fw, const double p[6], double f[], endless_fw_event_t *why)
{
    endless_fw_motion_t *mo = &fw->motion;
    endless_fw_real_t fr[ENDLESS_MAX_CABLES];
    endless_fw_fd_info_t info;
    memset(&info, 0, sizeof info);
    const endless_status_t st = endless_fw_r_fd_nearest(&mo->model, &mo->data, mo->wrench,
                                                        &mo->fd_opts, &mo->fd_warm, fr, &info);
    mo->fd_iterations = info.iterations;
    if (st != ENDLESS_OK) {
        if (st == ENDLESS_E_NONFINITE) {
            verdict_nonfinite(fw, why, ENDLESS_FW_DETAIL_NF_FORCES, -1);
        } else {
            endless_fw_verdict(why, ENDLESS_FW_EV_FORCES_INFEASIBLE, &fw->drives, info.worst_cable);
            why->value = (double)info.reason;
            why->aux[0] = p[0];
            why->aux[1] = p[1];
            why->aux[2] = p[2];
        }
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        if (!isfinite(fr[i])) {
            verdict_nonfinite(fw, why, ENDLESS_FW_DETAIL_NF_FORCE, i);
            return 0;
        }
        f[i] = (double)fr[i];
    }
    return 1;
}

/* IK at pose p into mo->data, its lengths into len_cmd / speed_cmd (the speed against
 * len_prev; with an EA the unstretched lengths for the planned forces), the force
 * distribution into force; 0 with the verdict in why. The one path of
 * every commanded pose: the plan's, the hold's and the coordinated stop's. */
static int lengths_forces(endless_fw_t *fw, const double p[6], endless_fw_event_t *why)
{
    endless_fw_motion_t *mo = &fw->motion;
    endless_status_t st = fw_ik6(fw, &mo->data, p);
    if (st != ENDLESS_OK) {
        if (st == ENDLESS_E_NONFINITE) {
            verdict_nonfinite(fw, why, ENDLESS_FW_DETAIL_NF_IK, -1);
        } else {
            endless_fw_verdict(why, ENDLESS_FW_EV_IK, &fw->drives, -1);
            why->arg = (int16_t)st;
        }
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        if (!isfinite((double)mo->data.length[i])) {
            verdict_nonfinite(fw, why, ENDLESS_FW_DETAIL_NF_LENGTH, i);
            return 0;
        }
    }
    /* rigid cables: the speeds are checked before the forces are solved; elastic ones need
     * the forces first (the commanded length is the unstretched one) */
    double f[ENDLESS_MAX_CABLES];
    if (mo->elastic && !solve_forces(fw, p, f, why)) {
        return 0;
    }
    double fs[ENDLESS_MAX_CABLES];
    for (uint8_t i = 0; i < fw->m; i++) {
        const double lg = (double)mo->data.length[i];
        fs[i] = f[i];
        if (mo->elastic && mo->settling) {
            fs[i] = mo->stretch_from[i] + mo->settle_w * (f[i] - mo->stretch_from[i]);
        }
        const double l = mo->elastic ? fw_unstretched(fw, i, lg, fs[i]) : lg;
        const double v = mo->len_prev_valid ? (l - mo->len_prev[i]) / fw->dt_s : 0.0;
        if (fabs(v) > mo->max_speed_mps[i] * (1.0 + 1e-9)) {
            endless_fw_verdict(why, ENDLESS_FW_EV_CABLE_SPEED, &fw->drives, i);
            why->value = fabs(v);
            why->limit = mo->max_speed_mps[i];
            return 0;
        }
        mo->len_cmd[i] = l;
        mo->speed_cmd[i] = v;
    }
    if (!mo->elastic && !solve_forces(fw, p, f, why)) {
        return 0;
    }
    memcpy(mo->force, f, sizeof(double) * fw->m);
    mo->force_valid = 1;
    if (mo->elastic) {
        memcpy(mo->stretch_force, fs, sizeof(double) * fw->m);
    }
    memcpy(mo->len_prev, mo->len_cmd, sizeof mo->len_prev);
    mo->len_prev_valid = 1;
    return 1;
}

int fw_motion_control(endless_fw_t *fw, endless_fw_output_t *out)
{
    const double *p = fw->motion.pose_cmd;
    if (!check_command(fw, out, p)) {
        return 0;
    }
    endless_fw_event_t v;
    if (!lengths_forces(fw, p, &v)) {
        fw_fault(fw, out, &v);
        return 0;
    }
    return track(fw, out);
}

/* ---- the coordinated stop ---------------------------------------------------------------- */

void fw_motion_sent(endless_fw_t *fw)
{
    endless_fw_stop_t *st = &fw->motion.stop;
    memcpy(st->pose_prev, st->pose_last, sizeof st->pose_prev);
    memcpy(st->pose_last, fw->motion.pose_cmd, sizeof st->pose_last);
    if (st->n_sent < 2u) {
        st->n_sent++;
    }
}

int fw_motion_stop_begin(endless_fw_t *fw)
{
    endless_fw_motion_t *mo = &fw->motion;
    endless_fw_stop_t *st = &mo->stop;
    if (st->n_sent == 0u || !mo->force_valid) {
        return 0;
    }
    memcpy(st->pose, st->pose_last, sizeof st->pose);
    for (int k = 0; k < 6; k++) {
        st->vel[k] = st->n_sent >= 2u ? (st->pose_last[k] - st->pose_prev[k]) / fw->dt_s : 0.0;
    }
    /* the cable speeds of the last cycle, each brought to zero at half its winch's
     * acceleration limit (the other half for the path's curvature) */
    double len_last[ENDLESS_MAX_CABLES];
    double len_prev[ENDLESS_MAX_CABLES];
    st->duration_s = fw->dt_s;
    mo->len_prev_valid = 0;
    if (st->n_sent >= 2u && fw_ik6(fw, &mo->chk_data, st->pose_last) == ENDLESS_OK) {
        for (uint8_t i = 0; i < fw->m; i++) {
            len_last[i] = (double)mo->chk_data.length[i];
        }
        if (fw_ik6(fw, &mo->chk_data, st->pose_prev) == ENDLESS_OK) {
            for (uint8_t i = 0; i < fw->m; i++) {
                len_prev[i] = (double)mo->chk_data.length[i];
                const double v = fabs(len_last[i] - len_prev[i]) / fw->dt_s;
                /* the speed check starts from what was sent: the last command's own length */
                mo->len_prev[i] = fw_unstretched(fw, i, len_last[i], mo->stretch_force[i]);
                const double a = 0.5 * fw->img->winch[i].max_accel_mps2;
                if (isfinite(v) && a > 0.0 && v / a > st->duration_s) {
                    st->duration_s = v / a;
                }
            }
            mo->len_prev_valid = 1;
        }
    }
    st->t_s = 0.0;
    return 1;
}

int fw_motion_stop_cycle(endless_fw_t *fw, endless_fw_event_t *why)
{
    endless_fw_motion_t *mo = &fw->motion;
    endless_fw_stop_t *st = &mo->stop;
    /* the speed ramps down linearly: the step of this cycle is the mean speed over it */
    const double t0 = st->t_s;
    const double t1 = t0 + fw->dt_s;
    const double T = st->duration_s;
    const double a0 = t0 < T ? t0 - 0.5 * t0 * t0 / T : 0.5 * T;
    const double a1 = t1 < T ? t1 - 0.5 * t1 * t1 / T : 0.5 * T;
    for (int k = 0; k < 6; k++) {
        st->pose[k] += st->vel[k] * (a1 - a0);
    }
    st->t_s = t1;
    memcpy(mo->pose_cmd, st->pose, sizeof mo->pose_cmd);
    if (!fw_finite6(st->pose)) {
        endless_fw_verdict(why, ENDLESS_FW_EV_NONFINITE, &fw->drives, -1);
        why->detail = ENDLESS_FW_DETAIL_NF_POSE;
        return 0;
    }
    return lengths_forces(fw, st->pose, why);
}
