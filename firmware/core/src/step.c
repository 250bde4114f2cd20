/* The portable control step (step.h). */
#include "endless/fw/step.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "endless/linalg.h"

#define ENDLESS_PI 3.14159265358979323846
#define ENDLESS_FW_SDO_STEPS 4u
#define ENDLESS_FW_FK_FIRST_ITER 100u /* the first FK after enable starts from far away */

/* ---- names ------------------------------------------------------------------------------- */

const char *endless_fw_state_str(endless_fw_state_t state)
{
    switch (state) {
    case ENDLESS_FW_STATE_INIT: return "INIT";
    case ENDLESS_FW_STATE_PREOP: return "PREOP";
    case ENDLESS_FW_STATE_ENABLING: return "ENABLING";
    case ENDLESS_FW_STATE_READY: return "READY";
    case ENDLESS_FW_STATE_RUNNING: return "RUNNING";
    case ENDLESS_FW_STATE_STOPPING: return "STOPPING";
    case ENDLESS_FW_STATE_STOPPED: return "STOPPED";
    case ENDLESS_FW_STATE_FAULT: return "FAULT";
    }
    return "unknown";
}

const char *endless_fw_event_str(endless_fw_event_code_t code)
{
    switch (code) {
    case ENDLESS_FW_EV_STATE: return "state change";
    case ENDLESS_FW_EV_DRIVE_SEEN: return "drive seen";
    case ENDLESS_FW_EV_DRIVE_CONFIGURED: return "drive configured";
    case ENDLESS_FW_EV_TRAJ_ACCEPTED: return "trajectory accepted";
    case ENDLESS_FW_EV_TRAJ_DONE: return "trajectory done";
    case ENDLESS_FW_EV_APPROACH: return "approach";
    case ENDLESS_FW_EV_FAULT_RESET: return "fault reset";
    case ENDLESS_FW_EV_TRAJ_REFUSED: return "trajectory refused";
    case ENDLESS_FW_EV_COMMAND_IGNORED: return "command ignored";
    case ENDLESS_FW_EV_TORQUE_SATURATED: return "torque offset saturated";
    case ENDLESS_FW_EV_RX_DROPPED: return "received frames dropped";
    case ENDLESS_FW_EV_EMCY_CLEARED: return "emergency cleared";
    case ENDLESS_FW_EV_FORCES_INFEASIBLE: return "force distribution infeasible";
    case ENDLESS_FW_EV_NONFINITE: return "non-finite value";
    case ENDLESS_FW_EV_OUTSIDE_MAPS: return "pose outside the maps";
    case ENDLESS_FW_EV_CABLE_SPEED: return "cable speed limit";
    case ENDLESS_FW_EV_TRACKING: return "tracking error";
    case ENDLESS_FW_EV_DRIVE_FAULT: return "drive fault";
    case ENDLESS_FW_EV_EMCY: return "emergency message";
    case ENDLESS_FW_EV_HEARTBEAT_TIMEOUT: return "heartbeat timeout";
    case ENDLESS_FW_EV_BUS_OFF: return "bus off";
    case ENDLESS_FW_EV_ERROR_FRAMES: return "error-frame storm";
    case ENDLESS_FW_EV_OVERRUNS: return "repeated loop overruns";
    case ENDLESS_FW_EV_SDO: return "SDO configuration failed";
    case ENDLESS_FW_EV_DRIVE_STATE: return "drive state lost";
    case ENDLESS_FW_EV_ENABLE_TIMEOUT: return "enable timeout";
    case ENDLESS_FW_EV_BOOT_TIMEOUT: return "boot timeout";
    case ENDLESS_FW_EV_RPDO_REFUSED: return "RPDO value refused";
    case ENDLESS_FW_EV_FK: return "forward kinematics failed";
    case ENDLESS_FW_EV_IK: return "inverse kinematics failed";
    }
    return "unknown";
}

void endless_fw_params_default(endless_fw_params_t *p)
{
    if (p == NULL)
        return;
    memset(p, 0, sizeof *p);
    p->rate_hz = 0.0;
    p->fd_data_bitrate = 0;
    p->heartbeat_producer_ms = 0;
    p->boot_timeout_ms = 5000;
    p->sdo_timeout_ms = 100;
    p->enable_timeout_ms = 1000;
    p->approach_speed_mps = 0.05;
    p->approach_rate_rad_s = 0.2;
    p->stop_time_s = 0.5;
    p->error_frames_max = 10;
    p->error_window_ms = 1000;
    p->overruns_max = 5;
    p->overrun_window_cycles = 0;
    p->check_samples_per_cycle = 100;
    p->tracking_delay_cycles = 1;
    endless_fw_fk_opts_default(&p->fk);
}

/* ---- events ------------------------------------------------------------------------------ */

static void event_fill(endless_fw_event_t *e, const endless_fw_t *fw, endless_fw_event_code_t code,
                       int cable, double value, double limit, const char *fmt, va_list ap)
{
    memset(e, 0, sizeof *e);
    e->cycle = fw->cycle;
    e->code = (int16_t)code;
    e->severity = (int8_t)(code >= 100 ? ENDLESS_FW_SEV_FAULT
                                       : (code >= 20 ? ENDLESS_FW_SEV_WARNING : ENDLESS_FW_SEV_INFO));
    e->state = (int8_t)fw->state;
    e->cable = (int16_t)cable;
    e->bus = -1;
    e->node = -1;
    if (cable >= 0 && cable < (int)fw->m) {
        e->bus = (int8_t)fw->drive[cable].bus;
        e->node = (int8_t)fw->drive[cable].node;
    }
    e->value = value;
    e->limit = limit;
    vsnprintf(e->text, sizeof e->text, fmt, ap);
}

static void emit(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_event_code_t code, int cable,
                 double value, double limit, const char *fmt, ...)
{
    if (out->n_events >= ENDLESS_FW_MAX_EVENTS) {
        out->events_dropped++;
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    event_fill(&out->events[out->n_events], fw, code, cable, value, limit, fmt, ap);
    va_end(ap);
    out->n_events++;
}

static void set_state(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_state_t s)
{
    if (fw->state == s)
        return;
    const endless_fw_state_t prev = fw->state;
    fw->state = s;
    fw->state_since_us = fw->now_us;
    emit(fw, out, ENDLESS_FW_EV_STATE, -1, (double)prev, 0.0, "%s -> %s", endless_fw_state_str(prev),
         endless_fw_state_str(s));
}

/* Every fault goes through here: the event names the cause, the state becomes FAULT (whose
 * output is quick stop on every drive). Only the first fault of a run counts until reset. */
static void fault(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_event_code_t code, int cable,
                  double value, double limit, const char *fmt, ...)
{
    if (fw->state == ENDLESS_FW_STATE_FAULT || fw->state == ENDLESS_FW_STATE_STOPPED)
        return;
    if (fw->state == ENDLESS_FW_STATE_RUNNING ||
        (fw->state == ENDLESS_FW_STATE_STOPPING && !fw->quitting && fw->time_scale > 0.0)) {
        fw->resume_pending = 1;
        fw->resume_t_s = fw->t_traj_s;
    }
    fw->check.active = 0;
    const endless_fw_state_t prev = fw->state;
    fw->state = ENDLESS_FW_STATE_FAULT;
    fw->state_since_us = fw->now_us;
    if (out->n_events < ENDLESS_FW_MAX_EVENTS) {
        va_list ap;
        va_start(ap, fmt);
        event_fill(&out->events[out->n_events], fw, code, cable, value, limit, fmt, ap);
        va_end(ap);
        out->n_events++;
    } else {
        out->events_dropped++;
    }
    emit(fw, out, ENDLESS_FW_EV_STATE, -1, (double)prev, 0.0, "%s -> FAULT",
         endless_fw_state_str(prev));
}

/* ---- helpers ----------------------------------------------------------------------------- */

static void tx(endless_fw_t *fw, endless_fw_output_t *out, uint8_t bus, const endless_can_frame_t *f)
{
    if (out->n_tx >= ENDLESS_FW_MAX_TX)
        return; /* cannot happen: ENDLESS_FW_MAX_TX covers 2 frames per drive + SYNC per bus */
    out->tx[out->n_tx].bus = bus;
    out->tx[out->n_tx].frame = *f;
    out->n_tx++;
    fw->tx_frames++;
}

static int find_drive(const endless_fw_t *fw, uint8_t bus, uint8_t node)
{
    for (uint8_t i = 0; i < fw->m; i++)
        if (fw->drive[i].bus == bus && fw->drive[i].node == node)
            return i;
    return -1;
}

static int finite6(const double p[6])
{
    for (int i = 0; i < 6; i++)
        if (!isfinite(p[i]))
            return 0;
    return 1;
}

/* angle of R_a^T R_b [rad] */
static double rot_angle(const double Ra[9], const double Rb[9])
{
    double tr = 0.0;
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            tr += Ra[3 * k + i] * Rb[3 * k + i];
    double c = (tr - 1.0) / 2.0;
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    return acos(c);
}

/* |p_a - p_b| + b_max * angle(R_a^T R_b) */
static double pose_distance(const endless_fw_t *fw, const double a[6], const double b[6])
{
    double Ra[9], Rb[9];
    if (endless_rot_from_rpy_f64(a[3], a[4], a[5], Ra) != ENDLESS_OK ||
        endless_rot_from_rpy_f64(b[3], b[4], b[5], Rb) != ENDLESS_OK)
        return INFINITY;
    const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz) + fw->b_max_m * rot_angle(Ra, Rb);
}

/* roll/pitch inside the set's range, yaw inside it or the set is a full turn; axis = the first
 * axis outside (0 roll, 1 pitch, 2 yaw) */
static int orientation_ok(const endless_image_t *img, const double pose[6], int *axis)
{
    const endless_image_orientation_t *o = &img->orientation;
    for (int a = 0; a < 3; a++) {
        if (o->full_turn[a])
            continue;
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
        if (o->full_turn[a])
            continue;
        const double lo = o->min_rad[a];
        const double hi = (o->n[a] <= 1u) ? o->min_rad[a] : o->max_rad[a];
        if (pose[3 + a] < lo)
            pose[3 + a] = lo;
        if (pose[3 + a] > hi)
            pose[3 + a] = hi;
    }
}

static const char *pos_verdict_str(endless_image_pos_t v)
{
    switch (v) {
    case ENDLESS_IMAGE_POS_OK: return "inside";
    case ENDLESS_IMAGE_POS_OUTSIDE_FRAME: return "outside the map grid";
    case ENDLESS_IMAGE_POS_NOT_WORKSPACE: return "outside the workspace map";
    case ENDLESS_IMAGE_POS_INTERFERENCE: return "in the interference map";
    }
    return "unknown verdict";
}

static const char *axis_str(int a)
{
    return a == 0 ? "roll" : (a == 1 ? "pitch" : "yaw");
}

/* IK at a pose given as x, y, z, roll, pitch, yaw */
static endless_status_t ik6(const endless_fw_t *fw, endless_data_f64_t *data, const double p[6])
{
    endless_pose_f64_t pose;
    pose.r[0] = p[0];
    pose.r[1] = p[1];
    pose.r[2] = p[2];
    endless_status_t st = endless_rot_from_rpy_f64(p[3], p[4], p[5], pose.R);
    if (st != ENDLESS_OK)
        return st;
    return endless_ik_f64(&fw->model, &pose, data);
}

/* ---- plans ------------------------------------------------------------------------------- */

/* Trajectory time along a plan at plan time t: after the approach, a resumed trajectory
 * ramps its time rate from 0 to 1 in stop_time_s (tau = t^2 / 2T, then t - T/2). */
static double plan_traj_time(const endless_fw_plan_t *plan, double t)
{
    double u = t - (plan->has_approach ? plan->approach.duration_s : 0.0);
    if (u < 0.0)
        u = 0.0;
    if (plan->ramp_s > 0.0)
        u = (u < plan->ramp_s) ? u * u / (2.0 * plan->ramp_s) : u - plan->ramp_s / 2.0;
    return plan->t_resume_s + u;
}

static endless_status_t plan_sample(const endless_fw_plan_t *plan, const endless_fw_traj_t *traj,
                                    double t, double pose[6], double *t_traj)
{
    if (plan->has_approach && t < plan->approach.duration_s) {
        *t_traj = plan->t_resume_s;
        return endless_fw_approach_sample(&plan->approach, t, pose);
    }
    *t_traj = plan_traj_time(plan, t);
    return endless_fw_traj_sample(traj, *t_traj, pose);
}

static endless_status_t plan_make(endless_fw_t *fw, const endless_fw_traj_t *traj, const double from[6],
                                  double t_resume, endless_fw_plan_t *plan, double *distance)
{
    memset(plan, 0, sizeof *plan);
    plan->t_resume_s = t_resume;
    plan->ramp_s = (t_resume > 0.0) ? fw->params.stop_time_s : 0.0;
    double first[6];
    endless_status_t st = endless_fw_traj_sample(traj, t_resume, first);
    if (st != ENDLESS_OK)
        return st;
    *distance = 0.0;
    if (from != NULL) {
        *distance = pose_distance(fw, from, first);
        if (!isfinite(*distance))
            return ENDLESS_E_NONFINITE;
        /* farther than the tracking tolerance (or than a quarter of the slowest cable's
         * travel in one cycle, so that starting needs no jump a cable could not make) */
        double vmin = fw->max_speed_mps[0];
        for (uint8_t i = 1; i < fw->m; i++)
            vmin = fmin(vmin, fw->max_speed_mps[i]);
        if (*distance > fw->img->control.tracking_tolerance_m || *distance > 0.25 * vmin * fw->dt_s) {
            plan->has_approach = 1;
            /* a cable moves at most `distance`; the quintic's peak acceleration is
             * 10 / sqrt(3) distance / T^2, kept below the slowest winch's limit (10 % margin) */
            double amin = fw->img->winch[0].max_accel_mps2;
            for (uint8_t i = 1; i < fw->m; i++)
                amin = fmin(amin, fw->img->winch[i].max_accel_mps2);
            const double t_acc = 1.1 * sqrt(5.7735026918962576 * *distance / amin);
            st = endless_fw_approach_make(from, first, fw->params.approach_speed_mps,
                                          fw->params.approach_rate_rad_s, fmax(t_acc, 2.0 * fw->dt_s),
                                          &plan->approach);
            if (st != ENDLESS_OK)
                return st;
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
    memset(&fw->check, 0, sizeof fw->check);
    fw->check.active = 1;
    fw->check.n = (uint32_t)ceil(fw->plan.duration_s / fw->dt_s - 1e-9) + 1u;
}

static void refuse(endless_fw_t *fw, endless_fw_event_t *bad, uint32_t idx, double t, int cable,
                   double value, double limit, const char *fmt, ...)
{
    fw->check.index = idx;
    if (bad == NULL)
        return;
    char why[64];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    memset(bad, 0, sizeof *bad);
    bad->cycle = fw->cycle;
    bad->code = ENDLESS_FW_EV_TRAJ_REFUSED;
    bad->severity = ENDLESS_FW_SEV_WARNING;
    bad->state = (int8_t)fw->state;
    bad->cable = (int16_t)cable;
    bad->bus = (int8_t)(cable >= 0 ? fw->drive[cable].bus : -1);
    bad->node = (int8_t)(cable >= 0 ? fw->drive[cable].node : -1);
    bad->value = t;
    bad->limit = limit;
    (void)value;
    snprintf(bad->text, sizeof bad->text, "sample %u at t=%.3f s: %s", (unsigned)idx, t, why);
}

/* Check up to max samples. Returns 0 when more remain, 1 when all passed, -1 when refused. */
static int check_run(endless_fw_t *fw, const endless_fw_traj_t *traj, uint32_t max,
                     endless_fw_event_t *bad)
{
    endless_fw_check_t *c = &fw->check;
    const uint8_t m = fw->m;
    uint32_t done = 0;
    while (done < max && c->index < c->n) {
        uint32_t chunk = c->n - c->index;
        if (chunk > ENDLESS_FW_CHECK_CHUNK)
            chunk = ENDLESS_FW_CHECK_CHUNK;
        if (chunk > max - done)
            chunk = max - done;
        double poses[ENDLESS_FW_CHECK_CHUNK][6];
        double pos[ENDLESS_FW_CHECK_CHUNK][3];
        double times[ENDLESS_FW_CHECK_CHUNK];
        for (uint32_t k = 0; k < chunk; k++) {
            double t = (double)(c->index + k) * fw->dt_s;
            if (t > fw->plan.duration_s)
                t = fw->plan.duration_s;
            times[k] = t;
            double tt = 0.0;
            const endless_status_t st = plan_sample(&fw->plan, traj, t, poses[k], &tt);
            if (st != ENDLESS_OK || !finite6(poses[k])) {
                refuse(fw, bad, c->index + k, t, -1, 0.0, 0.0, "pose not finite");
                return -1;
            }
            pos[k][0] = poses[k][0];
            pos[k][1] = poses[k][1];
            pos[k][2] = poses[k][2];
        }
        size_t first_bad = chunk;
        endless_image_pos_t verdict = ENDLESS_IMAGE_POS_OK;
        endless_status_t st = endless_image_check_path(fw->img, (const double(*)[3])pos, chunk,
                                                       &first_bad, &verdict);
        if (st != ENDLESS_OK) {
            refuse(fw, bad, c->index, times[0], -1, 0.0, 0.0, "map check failed (%s)",
                   endless_status_str(st));
            return -1;
        }
        for (uint32_t k = 0; k < chunk; k++) {
            const uint32_t idx = c->index + k;
            const double t = times[k];
            if ((size_t)k == first_bad) {
                refuse(fw, bad, idx, t, -1, (double)verdict, 0.0, "position (%.3f, %.3f, %.3f) m %s",
                       poses[k][0], poses[k][1], poses[k][2], pos_verdict_str(verdict));
                return -1;
            }
            int axis = 0;
            if (!orientation_ok(fw->img, poses[k], &axis)) {
                refuse(fw, bad, idx, t, -1, poses[k][3 + axis], 0.0,
                       "%s %.4f rad outside the maps' orientation set", axis_str(axis),
                       poses[k][3 + axis]);
                return -1;
            }
            st = ik6(fw, &fw->chk_data, poses[k]);
            if (st != ENDLESS_OK) {
                refuse(fw, bad, idx, t, -1, 0.0, 0.0, "inverse kinematics: %s", endless_status_str(st));
                return -1;
            }
            for (uint8_t i = 0; i < m; i++) {
                const double l = fw->chk_data.length[i];
                int32_t cnt = 0;
                if (endless_fw_winch_counts(&fw->drive[i].winch, l, &cnt) != ENDLESS_OK) {
                    refuse(fw, bad, idx, t, i, l, fw->drive[i].winch.max_length_m,
                           "cable %u length %.4f m out of the winch range", (unsigned)(i + 1), l);
                    return -1;
                }
                const double v = (idx == 0) ? 0.0 : (l - c->len_prev[i]) / fw->dt_s;
                if (fabs(v) > fw->max_speed_mps[i] * (1.0 + 1e-9)) {
                    refuse(fw, bad, idx, t, i, fabs(v), fw->max_speed_mps[i],
                           "cable %u speed %.4f m/s above %.4f m/s", (unsigned)(i + 1), fabs(v),
                           fw->max_speed_mps[i]);
                    return -1;
                }
                const double a = (idx <= 1) ? 0.0 : (v - c->speed_prev[i]) / fw->dt_s;
                const double amax = fw->img->winch[i].max_accel_mps2;
                if (fabs(a) > amax * (1.0 + 1e-9)) {
                    refuse(fw, bad, idx, t, i, fabs(a), amax, "cable %u acceleration %.3f m/s^2 above %.3f",
                           (unsigned)(i + 1), fabs(a), amax);
                    return -1;
                }
                c->len_prev[i] = l;
                c->speed_prev[i] = v;
            }
            double f[ENDLESS_MAX_CABLES];
            endless_fd_info_f64_t info;
            st = endless_fd_icf_f64(&fw->model, &fw->chk_data, fw->img->wrench, &fw->fd_opts, f, &info);
            if (st != ENDLESS_OK) {
                refuse(fw, bad, idx, t, -1, 0.0, 0.0, "no force distribution (%s)",
                       endless_fd_reason_str(info.reason));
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
        fw->check.active)
        return ENDLESS_E_ARG;
    const endless_fw_plan_t saved = fw->plan;
    double dist = 0.0;
    endless_status_t st = plan_make(fw, traj, from, 0.0, &fw->plan, &dist);
    if (st != ENDLESS_OK) {
        fw->plan = saved;
        refuse(fw, bad, 0, 0.0, -1, 0.0, 0.0, "cannot plan (%s)", endless_status_str(st));
        return ENDLESS_E_RANGE;
    }
    check_begin(fw);
    int r = 0;
    while (r == 0)
        r = check_run(fw, traj, 0xFFFFFFFFu, bad);
    if (n_samples != NULL)
        *n_samples = (r > 0) ? fw->check.n : fw->check.index;
    fw->check.active = 0;
    fw->plan = saved;
    return (r > 0) ? ENDLESS_OK : ENDLESS_E_RANGE;
}

/* ---- bus budget -------------------------------------------------------------------------- */

endless_status_t endless_fw_bus_budget(const endless_image_t *img, double rate_hz,
                                       uint16_t hb_producer_ms, uint32_t fd_data_bps,
                                       endless_fw_bus_budget_t *out)
{
    if (img == NULL || out == NULL || !isfinite(rate_hz) || rate_hz <= 0.0 || hb_producer_ms == 0u ||
        img->n_buses == 0u || img->n_buses > ENDLESS_IMAGE_MAX_BUSES)
        return ENDLESS_E_ARG;
    memset(out, 0, sizeof *out);
    out->n_buses = img->n_buses;
    out->limit = img->control.bus_load_limit;
    for (uint8_t i = 0; i < img->model.m; i++)
        if (img->winch[i].bus < img->n_buses)
            out->drives[img->winch[i].bus]++;
    const double hb_per_s = 1000.0 / (double)hb_producer_ms;
    endless_status_t result = ENDLESS_OK;
    double worst = -1.0;
    for (uint8_t b = 0; b < img->n_buses; b++) {
        const endless_image_bus_t *bus = &img->buses[b];
        if (bus->bitrate == 0u)
            return ENDLESS_E_ARG;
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
        if (load > img->control.bus_load_limit)
            result = ENDLESS_E_BUS;
    }
    return result;
}

/* ---- init -------------------------------------------------------------------------------- */

static endless_status_t init_fail(endless_fw_event_t *why, endless_status_t st, int cable, double value,
                                  double limit, const char *fmt, ...)
{
    if (why != NULL) {
        memset(why, 0, sizeof *why);
        why->code = ENDLESS_FW_EV_STATE;
        why->severity = ENDLESS_FW_SEV_FAULT;
        why->cable = (int16_t)cable;
        why->bus = -1;
        why->node = -1;
        why->value = value;
        why->limit = limit;
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(why->text, sizeof why->text, fmt, ap);
        va_end(ap);
    }
    return st;
}

/* interpolation period (0x60C2): period_us = v * 10^(e + 6), v in 1..255, e in -6..-3,
 * the largest exponent that represents it exactly */
static int interp_period(uint32_t period_us, uint8_t *v, int8_t *e)
{
    uint32_t scale = 1000; /* 10^(e + 6) for e = -3 */
    for (int ex = -3; ex >= -6; ex--) {
        if (period_us % scale == 0u && period_us / scale >= 1u && period_us / scale <= 255u) {
            *v = (uint8_t)(period_us / scale);
            *e = (int8_t)ex;
            return 1;
        }
        scale /= 10u;
    }
    return 0;
}

endless_status_t endless_fw_init(endless_fw_t *fw, const endless_image_t *img,
                                 const endless_fw_params_t *params, endless_fw_event_t *why)
{
    if (fw == NULL || img == NULL)
        return init_fail(why, ENDLESS_E_ARG, -1, 0, 0, "no firmware state or image");
    memset(fw, 0, sizeof *fw);
    if (params != NULL)
        fw->params = *params;
    else
        endless_fw_params_default(&fw->params);
    endless_fw_params_t *p = &fw->params;
    if (!isfinite(p->rate_hz) || p->rate_hz < 0.0 || !(p->approach_speed_mps > 0.0) ||
        !(p->approach_rate_rad_s > 0.0) || !(p->stop_time_s > 0.0) || !isfinite(p->stop_time_s) ||
        p->check_samples_per_cycle == 0u || p->sdo_timeout_ms == 0u || p->enable_timeout_ms == 0u ||
        p->boot_timeout_ms == 0u || p->overruns_max == 0u || p->overruns_max > 32u ||
        p->error_window_ms == 0u || p->fk.max_iter == 0u || p->fk.max_iter > 100u ||
        p->tracking_delay_cycles > ENDLESS_FW_TRACK_DELAY_MAX)
        return init_fail(why, ENDLESS_E_ARG, -1, 0, 0, "run parameters out of range");
    if (img->workspace.bits == NULL || img->interference.bits == NULL)
        return init_fail(why, ENDLESS_E_ARG, -1, 0, 0, "image without workspace or interference map");
    fw->img = img;
    const double rate = (p->rate_hz > 0.0) ? p->rate_hz : img->control.rate_hz;
    if (!isfinite(rate) || rate <= 0.0 || rate > 100000.0)
        return init_fail(why, ENDLESS_E_RANGE, -1, rate, 0, "control rate %.3f Hz out of (0, 100000]", rate);
    fw->period_us = (uint32_t)lround(1e6 / rate);
    fw->dt_s = (double)fw->period_us * 1e-6;
    uint8_t iv = 0;
    int8_t ie = 0;
    if (!interp_period(fw->period_us, &iv, &ie))
        return init_fail(why, ENDLESS_E_RANGE, -1, (double)fw->period_us, 0,
                         "period %u us not expressible as 0x60C2 (v * 10^e s, v 1..255)",
                         (unsigned)fw->period_us);
    fw->interp_value = iv;
    fw->interp_exp = ie;
    if (p->overrun_window_cycles == 0u)
        p->overrun_window_cycles = (uint32_t)ceil(rate);
    const endless_image_control_t *ctl = &img->control;
    if (!(ctl->heartbeat_timeout_ms >= 1.0) || !isfinite(ctl->heartbeat_timeout_ms) ||
        !(ctl->tracking_tolerance_m > 0.0) || !(ctl->max_cable_speed_mps > 0.0) ||
        !isfinite(ctl->tracking_tolerance_m) || !isfinite(ctl->max_cable_speed_mps))
        return init_fail(why, ENDLESS_E_RANGE, -1, 0, 0, "image control limits out of range");
    if (p->heartbeat_producer_ms == 0u) {
        const double h = floor(ctl->heartbeat_timeout_ms / 2.0);
        p->heartbeat_producer_ms = (uint16_t)(h < 1.0 ? 1.0 : (h > 65535.0 ? 65535.0 : h));
    }

    fw->model = img->model;
    endless_model_fault_t mf;
    endless_status_t st = endless_data_init_f64(&fw->model, &fw->data, &mf);
    if (st == ENDLESS_OK)
        st = endless_data_init_f64(&fw->model, &fw->fk_data, &mf);
    if (st == ENDLESS_OK)
        st = endless_data_init_f64(&fw->model, &fw->chk_data, &mf);
    if (st != ENDLESS_OK)
        return init_fail(why, st, mf.cable, 0, 0, "model refused: %s", endless_model_field_str(mf.field));
    endless_fd_opts_default_f64(&fw->fd_opts);
    fw->m = fw->model.m;
    if (img->n_buses == 0u || img->n_buses > ENDLESS_IMAGE_MAX_BUSES)
        return init_fail(why, ENDLESS_E_RANGE, -1, img->n_buses, ENDLESS_IMAGE_MAX_BUSES, "bus count %u",
                         (unsigned)img->n_buses);
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_image_winch_t *w = &img->winch[i];
        endless_fw_drive_t *d = &fw->drive[i];
        if (w->bus >= img->n_buses || w->node < 1u || w->node > 127u)
            return init_fail(why, ENDLESS_E_RANGE, i, w->node, 127, "cable %u: bus %u / node %u out of range",
                             (unsigned)(i + 1), (unsigned)w->bus, (unsigned)w->node);
        for (uint8_t j = 0; j < i; j++)
            if (img->winch[j].bus == w->bus && img->winch[j].node == w->node)
                return init_fail(why, ENDLESS_E_RANGE, i, w->node, 0,
                                 "cables %u and %u share node %u on bus %u", (unsigned)(j + 1),
                                 (unsigned)(i + 1), (unsigned)w->node, (unsigned)w->bus);
        double bn = 0.0;
        for (int k = 0; k < 3; k++)
            bn += fw->model.platform[i][k] * fw->model.platform[i][k];
        bn = sqrt(bn);
        if (bn > fw->b_max_m)
            fw->b_max_m = bn;
        double lmax = 0.0;
        for (int c = 0; c < 8; c++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++) {
                const double corner = (c >> k) & 1 ? img->frame_max_m[k] : img->frame_min_m[k];
                const double dd = fw->model.base[i][k] - corner;
                s += dd * dd;
            }
            lmax = fmax(lmax, sqrt(s));
        }
        st = endless_fw_winch_init(w, lmax + bn, fw->model.f_max[i], &d->winch);
        if (st != ENDLESS_OK)
            return init_fail(why, st, i, 0, 0, "cable %u: winch parameters out of range", (unsigned)(i + 1));
        if (!(w->max_speed_mps > 0.0) || !(w->max_accel_mps2 > 0.0))
            return init_fail(why, ENDLESS_E_RANGE, i, 0, 0, "cable %u: winch speed/accel limits", (unsigned)(i + 1));
        d->bus = w->bus;
        d->node = w->node;
        d->fd = img->buses[w->bus].fd ? 1u : 0u;
        d->cia = ENDLESS_CIA402_UNKNOWN;
        fw->max_speed_mps[i] = fmin(ctl->max_cable_speed_mps, w->max_speed_mps);
    }
    endless_fw_bus_budget_t bb;
    st = endless_fw_bus_budget(img, rate, p->heartbeat_producer_ms, p->fd_data_bitrate, &bb);
    if (st == ENDLESS_E_BUS)
        return init_fail(why, st, -1, bb.load[bb.worst_bus], bb.limit,
                         "bus %u (%s) worst-case load %.0f %% above the limit %.0f %%", (unsigned)bb.worst_bus,
                         img->buses[bb.worst_bus].name, bb.load[bb.worst_bus] * 100.0, bb.limit * 100.0);
    if (st != ENDLESS_OK)
        return init_fail(why, st, -1, 0, 0, "bus budget: bad bus parameters");
    fw->state = ENDLESS_FW_STATE_INIT;
    fw->time_scale = 1.0;
    return ENDLESS_OK;
}

endless_status_t endless_fw_set_trajectory(endless_fw_t *fw, const endless_fw_traj_t *traj)
{
    if (fw == NULL)
        return ENDLESS_E_ARG;
    if (fw->state == ENDLESS_FW_STATE_RUNNING || fw->state == ENDLESS_FW_STATE_STOPPING ||
        fw->check.active)
        return ENDLESS_E_STATE;
    if (traj != NULL && (traj->kind == ENDLESS_FW_TRAJ_NONE || !isfinite(traj->duration_s) ||
                         traj->duration_s <= 0.0))
        return ENDLESS_E_ARG;
    fw->traj = traj;
    fw->resume_pending = 0;
    return ENDLESS_OK;
}

/* ---- received frames --------------------------------------------------------------------- */

static void sdo_answer(endless_fw_t *fw, endless_fw_output_t *out, int i, const endless_sdo_t *s);

static void receive(endless_fw_t *fw, const endless_fw_frame_t *rx, endless_fw_output_t *out)
{
    const endless_can_frame_t *f = &rx->frame;
    endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
    uint8_t node = 0;
    fw->rx_frames++;
    if (endless_canopen_classify(f, &kind, &node) != ENDLESS_OK)
        return;
    if (kind == ENDLESS_CANOPEN_KIND_ERROR) {
        fw->error_frames++;
        const uint8_t b = rx->bus;
        if (b >= ENDLESS_IMAGE_MAX_BUSES)
            return;
        if ((f->id & ENDLESS_CAN_ERR_BUSOFF) != 0u) {
            const uint32_t before = out->n_events;
            fault(fw, out, ENDLESS_FW_EV_BUS_OFF, -1, (double)f->id, 0.0, "bus %u (%s) is bus-off",
                  (unsigned)b, b < fw->img->n_buses ? fw->img->buses[b].name : "?");
            if (out->n_events > before)
                out->events[before].bus = (int8_t)b;
            return;
        }
        const uint64_t win = (uint64_t)fw->params.error_window_ms * 1000u;
        if (fw->err_window_count[b] == 0u || fw->now_us - fw->err_window_start_us[b] > win) {
            fw->err_window_start_us[b] = fw->now_us;
            fw->err_window_count[b] = 0;
        }
        fw->err_window_count[b]++;
        if (fw->err_window_count[b] > fw->params.error_frames_max) {
            const uint32_t before = out->n_events;
            fault(fw, out, ENDLESS_FW_EV_ERROR_FRAMES, -1, (double)fw->err_window_count[b],
                  (double)fw->params.error_frames_max, "bus %u: %u error frames within %u ms",
                  (unsigned)b, (unsigned)fw->err_window_count[b], (unsigned)fw->params.error_window_ms);
            if (out->n_events > before)
                out->events[before].bus = (int8_t)b;
        }
        return;
    }
    const int i = find_drive(fw, rx->bus, node);
    if (i < 0)
        return;
    endless_fw_drive_t *d = &fw->drive[i];
    switch (kind) {
    case ENDLESS_CANOPEN_KIND_HEARTBEAT: {
        uint8_t n = 0, s = 0;
        if (endless_canopen_decode_heartbeat(f, &n, &s) != ENDLESS_OK)
            return;
        d->hb_last_us = fw->now_us;
        if (!d->hb_seen) {
            d->hb_seen = 1;
            emit(fw, out, ENDLESS_FW_EV_DRIVE_SEEN, i, (double)s, 0.0, "cable %d: drive node %u seen (state 0x%02X)",
                 i + 1, (unsigned)node, (unsigned)s);
        }
        d->hb_state = s;
        if (d->operational == 1u && s == ENDLESS_CANOPEN_HB_OPERATIONAL)
            d->operational = 2;
        if (d->operational == 2u && s != ENDLESS_CANOPEN_HB_OPERATIONAL) {
            /* rebooted (boot-up: its configuration is gone) or put out of operational: the
             * fault reset goes through PREOP for it */
            d->operational = 0;
            d->sdo_step = 0;
            d->sdo_pending = 0;
            d->sdo_tries = 0;
            d->hb_monitored = 0;
            fault(fw, out, ENDLESS_FW_EV_DRIVE_STATE, i, (double)s, 0.0,
                  "cable %d: drive node %u left operational (heartbeat state 0x%02X)", i + 1,
                  (unsigned)node, (unsigned)s);
        }
        break;
    }
    case ENDLESS_CANOPEN_KIND_TPDO1: {
        endless_canopen_tpdo1_t v;
        uint8_t n = 0;
        if (endless_canopen_decode_tpdo1(f, &n, &v) != ENDLESS_OK)
            return;
        d->tpdo_seen = 1;
        d->statusword = v.statusword;
        const endless_cia402_state_t cs = endless_cia402_decode_statusword(v.statusword);
        if (cs != d->cia)
            d->cia_since_us = fw->now_us;
        d->cia = cs;
        d->actual_pos_cnt = v.actual_pos_cnt;
        d->torque_actual_permille = v.torque_actual_permille;
        break;
    }
    case ENDLESS_CANOPEN_KIND_EMCY: {
        endless_canopen_emcy_t v;
        uint8_t n = 0;
        if (endless_canopen_decode_emcy(f, &n, &v) != ENDLESS_OK)
            return;
        if (v.error_code == 0u) {
            emit(fw, out, ENDLESS_FW_EV_EMCY_CLEARED, i, 0.0, 0.0, "cable %d: drive node %u error reset",
                 i + 1, (unsigned)node);
        } else {
            fault(fw, out, ENDLESS_FW_EV_EMCY, i, (double)v.error_code, (double)v.error_register,
                  "cable %d: EMCY from node %u, error code 0x%04X, register 0x%02X", i + 1,
                  (unsigned)node, (unsigned)v.error_code, (unsigned)v.error_register);
        }
        break;
    }
    case ENDLESS_CANOPEN_KIND_SDO_TX: {
        endless_sdo_t s;
        uint8_t n = 0, dir = 0;
        if (endless_canopen_decode_sdo(f, &n, &dir, &s) != ENDLESS_OK)
            return;
        sdo_answer(fw, out, i, &s);
        break;
    }
    default:
        break;
    }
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
        s->value = fw->interp_value;
        break;
    default:
        s->index = ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD;
        s->subindex = 2;
        s->size = 1;
        s->value = (uint8_t)(fw->interp_exp + 256);
        break;
    }
}

static void sdo_answer(endless_fw_t *fw, endless_fw_output_t *out, int i, const endless_sdo_t *s)
{
    endless_fw_drive_t *d = &fw->drive[i];
    if (!d->sdo_pending || d->sdo_step >= ENDLESS_FW_SDO_STEPS)
        return;
    endless_sdo_t want;
    sdo_request(fw, d->sdo_step, &want);
    if (s->index != want.index || s->subindex != want.subindex)
        return;
    if (s->cmd == ENDLESS_SDO_ABORT) {
        d->sdo_pending = 0;
        fault(fw, out, ENDLESS_FW_EV_SDO, i, (double)s->value, (double)want.index,
              "cable %d: node %u aborted SDO write 0x%04X:%02X (abort code 0x%08X)", i + 1,
              (unsigned)d->node, (unsigned)want.index, (unsigned)want.subindex, (unsigned)s->value);
        return;
    }
    if (s->cmd != ENDLESS_SDO_DOWNLOAD_RSP)
        return;
    d->sdo_pending = 0;
    d->sdo_tries = 0;
    if (want.index == ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER) {
        d->hb_monitored = 1;
        d->hb_last_us = fw->now_us;
    }
    d->sdo_step++;
    if (d->sdo_step == ENDLESS_FW_SDO_STEPS)
        emit(fw, out, ENDLESS_FW_EV_DRIVE_CONFIGURED, i, 0.0, 0.0,
             "cable %d: node %u configured (CSP, heartbeat %u ms, period %u us)", i + 1, (unsigned)d->node,
             (unsigned)fw->params.heartbeat_producer_ms, (unsigned)fw->period_us);
}

static void do_preop(endless_fw_t *fw, endless_fw_output_t *out)
{
    uint8_t all_configured = 1, all_operational = 1;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &fw->drive[i];
        if (d->sdo_step < ENDLESS_FW_SDO_STEPS) {
            all_configured = 0;
            const uint64_t tmo = (uint64_t)fw->params.sdo_timeout_ms * 1000u;
            if (d->sdo_pending && fw->now_us - d->sdo_sent_us > tmo) {
                if (d->sdo_tries >= 2u) {
                    endless_sdo_t want;
                    sdo_request(fw, d->sdo_step, &want);
                    fault(fw, out, ENDLESS_FW_EV_SDO, i, 0.0, (double)want.index,
                          "cable %d: node %u did not answer SDO write 0x%04X:%02X", i + 1,
                          (unsigned)d->node, (unsigned)want.index, (unsigned)want.subindex);
                    return;
                }
                d->sdo_pending = 0;
            }
            if (!d->sdo_pending) {
                endless_sdo_t s;
                endless_can_frame_t f;
                sdo_request(fw, d->sdo_step, &s);
                if (endless_canopen_encode_sdo(d->node, 1, &s, &f) == ENDLESS_OK) {
                    tx(fw, out, d->bus, &f);
                    d->sdo_pending = 1;
                    d->sdo_sent_us = fw->now_us;
                    d->sdo_tries++;
                }
            }
        }
        if (d->operational != 2u)
            all_operational = 0;
    }
    if (all_configured) {
        for (uint8_t i = 0; i < fw->m; i++) {
            endless_fw_drive_t *d = &fw->drive[i];
            if (d->operational == 0u) {
                endless_can_frame_t f;
                if (endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_START, d->node, &f) == ENDLESS_OK)
                    tx(fw, out, d->bus, &f);
                d->operational = 1;
            }
        }
    }
    if (all_configured && all_operational) {
        for (uint8_t i = 0; i < fw->m; i++)
            fw->drive[i].cia_since_us = fw->now_us;
        set_state(fw, out, ENDLESS_FW_STATE_ENABLING);
        return;
    }
    if (fw->now_us - fw->state_since_us > (uint64_t)fw->params.boot_timeout_ms * 1000u) {
        for (uint8_t i = 0; i < fw->m; i++)
            if (fw->drive[i].sdo_step < ENDLESS_FW_SDO_STEPS || fw->drive[i].operational != 2u) {
                fault(fw, out, ENDLESS_FW_EV_BOOT_TIMEOUT, i, 0.0, (double)fw->params.boot_timeout_ms,
                      "cable %d: node %u not configured and operational within %u ms", i + 1,
                      (unsigned)fw->drive[i].node, (unsigned)fw->params.boot_timeout_ms);
                return;
            }
    }
}

/* ---- enable ------------------------------------------------------------------------------ */

/* controlword that moves a drive one step towards operation enabled */
static uint16_t enable_cw(endless_fw_t *fw, endless_fw_drive_t *d)
{
    switch (d->cia) {
    case ENDLESS_CIA402_FAULT:
        /* a rising edge of bit 7; re-armed with 0x0000 when the drive stays in FAULT */
        if (d->cw == ENDLESS_CIA402_CW_FAULT_RESET &&
            fw->now_us - d->cw_since_us > 50000u)
            return ENDLESS_CIA402_CW_DISABLE_VOLTAGE;
        if (d->cw != ENDLESS_CIA402_CW_FAULT_RESET && (d->cw & 0x80u) == 0u)
            return ENDLESS_CIA402_CW_FAULT_RESET;
        return d->cw;
    case ENDLESS_CIA402_FAULT_REACTION_ACTIVE: return ENDLESS_CIA402_CW_DISABLE_VOLTAGE;
    case ENDLESS_CIA402_QUICK_STOP_ACTIVE: return ENDLESS_CIA402_CW_DISABLE_VOLTAGE;
    case ENDLESS_CIA402_READY_TO_SWITCH_ON: return ENDLESS_CIA402_CW_SWITCH_ON;
    case ENDLESS_CIA402_SWITCHED_ON:
    case ENDLESS_CIA402_OPERATION_ENABLED: return ENDLESS_CIA402_CW_ENABLE_OPERATION;
    case ENDLESS_CIA402_SWITCH_ON_DISABLED:
    case ENDLESS_CIA402_NOT_READY:
    case ENDLESS_CIA402_UNKNOWN: break;
    }
    return ENDLESS_CIA402_CW_SHUTDOWN;
}

/* ---- per-cycle control ------------------------------------------------------------------- */

static void measured_lengths(const endless_fw_t *fw, double len[])
{
    for (uint8_t i = 0; i < fw->m; i++)
        (void)endless_fw_winch_length(&fw->drive[i].winch, fw->drive[i].actual_pos_cnt, &len[i]);
}

static int all_tpdo(const endless_fw_t *fw)
{
    for (uint8_t i = 0; i < fw->m; i++)
        if (!fw->drive[i].tpdo_seen)
            return 0;
    return 1;
}

/* FK of the measured lengths into pose_est, warm-started from the last estimate. strict (the
 * first estimate after enable, which becomes the hold pose): converged or a residual below a
 * tenth of the tracking tolerance, else an FK fault. Otherwise the best iterate is kept and its
 * residual (lengths that no pose has, e.g. a winch that stopped following) is part of the
 * tracking error. Returns 0 on failure (fault raised). */
static int estimate(endless_fw_t *fw, endless_fw_output_t *out, uint8_t max_iter, int strict)
{
    double len[ENDLESS_MAX_CABLES];
    measured_lengths(fw, len);
    double pose[6];
    memcpy(pose, fw->pose_est, sizeof pose);
    endless_fw_fk_opts_t o = fw->params.fk;
    o.max_iter = max_iter;
    endless_fw_fk_info_t info = {0, 0.0};
    const endless_status_t st = endless_fw_fk(&fw->model, &fw->fk_data, len, pose, &o, &info);
    const double tol = fw->img->control.tracking_tolerance_m;
    const int usable = (st == ENDLESS_OK || st == ENDLESS_E_TIMEOUT) && finite6(pose) &&
                       isfinite(info.residual_m);
    if (usable && (!strict || st == ENDLESS_OK || info.residual_m <= 0.1 * tol)) {
        memcpy(fw->pose_est, pose, sizeof pose);
        fw->est_valid = 1;
        fw->fk_residual_m = (st == ENDLESS_OK) ? 0.0 : info.residual_m;
        return 1;
    }
    if (st == ENDLESS_E_NONFINITE || (usable == 0 && !finite6(pose)))
        fault(fw, out, ENDLESS_FW_EV_NONFINITE, -1, 0.0, 0.0, "forward kinematics: non-finite pose");
    else
        fault(fw, out, ENDLESS_FW_EV_FK, -1, info.residual_m, 0.1 * tol,
              "forward kinematics failed (%s, residual %.3g m)", endless_status_str(st), info.residual_m);
    return 0;
}

/* IK, ICF and the monitors at pose_cmd; sets len_cmd, speed_cmd, force. 0 on fault. */
static int control(endless_fw_t *fw, endless_fw_output_t *out)
{
    const double *p = fw->pose_cmd;
    if (!finite6(p)) {
        fault(fw, out, ENDLESS_FW_EV_NONFINITE, -1, 0.0, 0.0, "commanded pose not finite");
        return 0;
    }
    int axis = 0;
    if (!orientation_ok(fw->img, p, &axis)) {
        fault(fw, out, ENDLESS_FW_EV_OUTSIDE_MAPS, -1, p[3 + axis],
              fw->img->orientation.max_rad[axis], "commanded %s %.4f rad outside the orientation set",
              axis_str(axis), p[3 + axis]);
        return 0;
    }
    endless_image_pos_t verdict = ENDLESS_IMAGE_POS_OK;
    endless_status_t st = endless_image_check_position(fw->img, p, &verdict);
    if (st != ENDLESS_OK || verdict != ENDLESS_IMAGE_POS_OK) {
        fault(fw, out, ENDLESS_FW_EV_OUTSIDE_MAPS, -1, (double)verdict, 0.0,
              "commanded position (%.3f, %.3f, %.3f) m %s", p[0], p[1], p[2], pos_verdict_str(verdict));
        return 0;
    }
    st = ik6(fw, &fw->data, p);
    if (st != ENDLESS_OK) {
        if (st == ENDLESS_E_NONFINITE)
            fault(fw, out, ENDLESS_FW_EV_NONFINITE, -1, 0.0, 0.0, "inverse kinematics: non-finite");
        else
            fault(fw, out, ENDLESS_FW_EV_IK, -1, 0.0, 0.0, "inverse kinematics: %s", endless_status_str(st));
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        const double l = fw->data.length[i];
        if (!isfinite(l)) {
            fault(fw, out, ENDLESS_FW_EV_NONFINITE, i, 0.0, 0.0, "cable %u length not finite", (unsigned)(i + 1));
            return 0;
        }
        const double v = fw->len_prev_valid ? (l - fw->len_prev[i]) / fw->dt_s : 0.0;
        if (fabs(v) > fw->max_speed_mps[i] * (1.0 + 1e-9)) {
            fault(fw, out, ENDLESS_FW_EV_CABLE_SPEED, i, fabs(v), fw->max_speed_mps[i],
                  "cable %u speed %.4f m/s above the limit %.4f m/s", (unsigned)(i + 1), fabs(v),
                  fw->max_speed_mps[i]);
            return 0;
        }
        fw->len_cmd[i] = l;
        fw->speed_cmd[i] = v;
    }
    double f[ENDLESS_MAX_CABLES];
    endless_fd_info_f64_t info;
    memset(&info, 0, sizeof info);
    st = endless_fd_icf_f64(&fw->model, &fw->data, fw->img->wrench, &fw->fd_opts, f, &info);
    if (st != ENDLESS_OK) {
        if (st == ENDLESS_E_NONFINITE)
            fault(fw, out, ENDLESS_FW_EV_NONFINITE, -1, 0.0, 0.0, "force distribution: non-finite");
        else
            fault(fw, out, ENDLESS_FW_EV_FORCES_INFEASIBLE, info.worst_cable, (double)info.reason, 0.0,
                  "no force distribution at (%.3f, %.3f, %.3f) m: %s", p[0], p[1], p[2],
                  endless_fd_reason_str(info.reason));
        return 0;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        if (!isfinite(f[i])) {
            fault(fw, out, ENDLESS_FW_EV_NONFINITE, i, 0.0, 0.0, "cable %u force not finite", (unsigned)(i + 1));
            return 0;
        }
        fw->force[i] = f[i];
    }
    fw->force_valid = 1;
    memcpy(fw->len_prev, fw->len_cmd, sizeof fw->len_prev);
    fw->len_prev_valid = 1;

    /* the ring of commands sent: this cycle's goes out with this step's RPDOs */
    const uint32_t ring = ENDLESS_FW_TRACK_DELAY_MAX + 1u;
    const double *ref = fw->pose_cmd;
    const uint32_t delay = fw->params.tracking_delay_cycles;
    if (delay > 0u && fw->pose_sent_n > 0u) {
        /* the command of `delay` cycles ago, or the oldest kept right after a (re)start */
        const uint32_t back = (delay <= fw->pose_sent_n) ? delay : fw->pose_sent_n;
        ref = fw->pose_sent[(fw->pose_sent_head + ring - back) % ring];
    }
    double ref_pose[6];
    memcpy(ref_pose, ref, sizeof ref_pose);
    memcpy(fw->pose_sent[fw->pose_sent_head], fw->pose_cmd, sizeof fw->pose_sent[0]);
    fw->pose_sent_head = (fw->pose_sent_head + 1u) % ring;
    if (fw->pose_sent_n < ring)
        fw->pose_sent_n++;

    /* tracking: forward kinematics of what the drives report, against the command they were
     * reporting on (params.tracking_delay_cycles) */
    if (!all_tpdo(fw))
        return 1;
    if (!estimate(fw, out, fw->params.fk.max_iter, 0))
        return 0;
    fw->tracking_error_m = pose_distance(fw, ref_pose, fw->pose_est) + fw->fk_residual_m;
    const double tol = fw->img->control.tracking_tolerance_m;
    if (!isfinite(fw->tracking_error_m)) {
        fault(fw, out, ENDLESS_FW_EV_NONFINITE, -1, 0.0, tol, "tracking error not finite");
        return 0;
    }
    if (fw->tracking_error_m > tol) {
        fault(fw, out, ENDLESS_FW_EV_TRACKING, -1, fw->tracking_error_m, tol,
              "tracking error %.4f m above the tolerance %.4f m", fw->tracking_error_m, tol);
        return 0;
    }
    return 1;
}

/* ---- commands and state logic ------------------------------------------------------------ */

static void ignored(endless_fw_t *fw, endless_fw_output_t *out, uint32_t cmd, const char *name)
{
    emit(fw, out, ENDLESS_FW_EV_COMMAND_IGNORED, -1, (double)cmd, 0.0, "%s ignored in %s", name,
         endless_fw_state_str(fw->state));
}

/* plan from the measured pose to the trajectory at t_resume, and start checking it */
static void start_plan(endless_fw_t *fw, endless_fw_output_t *out, double t_resume)
{
    double dist = 0.0;
    double from[6];
    memcpy(from, fw->pose_est, sizeof from);
    clamp_orientation(fw->img, from);
    const endless_status_t st = plan_make(fw, fw->traj, from, t_resume, &fw->plan, &dist);
    if (st != ENDLESS_OK) {
        emit(fw, out, ENDLESS_FW_EV_TRAJ_REFUSED, -1, 0.0, 0.0, "cannot plan the trajectory (%s)",
             endless_status_str(st));
        return;
    }
    if (fw->plan.has_approach)
        emit(fw, out, ENDLESS_FW_EV_APPROACH, -1, dist, fw->img->control.tracking_tolerance_m,
             "approach of %.3f s prepended: measured pose %.4f m from the first sample",
             fw->plan.approach.duration_s, dist);
    check_begin(fw);
}

static void commands(endless_fw_t *fw, endless_fw_output_t *out, uint32_t cmd)
{
    if (cmd & ENDLESS_FW_CMD_QUIT) {
        fw->quitting = 1;
        switch (fw->state) {
        case ENDLESS_FW_STATE_RUNNING:
            set_state(fw, out, ENDLESS_FW_STATE_STOPPING);
            break;
        case ENDLESS_FW_STATE_READY:
            fw->check.active = 0;
            fw->time_scale = 0.0;
            set_state(fw, out, ENDLESS_FW_STATE_STOPPING);
            break;
        case ENDLESS_FW_STATE_ENABLING:
            /* nothing holds a pose yet: straight to the shutdown of the drives */
            fw->time_scale = 0.0;
            fw->shutting_down = 1;
            set_state(fw, out, ENDLESS_FW_STATE_STOPPING);
            break;
        case ENDLESS_FW_STATE_STOPPING:
        case ENDLESS_FW_STATE_STOPPED:
            break;
        case ENDLESS_FW_STATE_INIT:
        case ENDLESS_FW_STATE_PREOP:
        case ENDLESS_FW_STATE_FAULT:
            fw->nmt_preop_due = 1;
            set_state(fw, out, ENDLESS_FW_STATE_STOPPED);
            break;
        }
        return;
    }
    if (cmd & ENDLESS_FW_CMD_FAULT_RESET) {
        if (fw->state == ENDLESS_FW_STATE_FAULT) {
            emit(fw, out, ENDLESS_FW_EV_FAULT_RESET, -1, 0.0, 0.0, "fault reset");
            for (uint8_t i = 0; i < fw->m; i++) {
                fw->drive[i].cia_since_us = fw->now_us;
                fw->drive[i].saturated = 0;
            }
            memset(fw->err_window_count, 0, sizeof fw->err_window_count);
            fw->overrun_count = 0;
            fw->time_scale = 1.0;
            fw->len_prev_valid = 0;
            fw->pose_sent_n = 0;
            /* a drive lost from NMT needs the whole start-up again */
            uint8_t lost = 0;
            for (uint8_t i = 0; i < fw->m; i++)
                if (fw->drive[i].operational != 2u || fw->drive[i].sdo_step < ENDLESS_FW_SDO_STEPS)
                    lost = 1;
            if (lost) {
                for (uint8_t i = 0; i < fw->m; i++) {
                    if (fw->drive[i].operational != 2u) {
                        fw->drive[i].operational = 0;
                        fw->drive[i].sdo_step = 0;
                        fw->drive[i].sdo_pending = 0;
                        fw->drive[i].sdo_tries = 0;
                        fw->drive[i].hb_monitored = 0; /* re-armed by its 0x1017 write */
                    }
                }
                set_state(fw, out, ENDLESS_FW_STATE_PREOP);
            } else {
                set_state(fw, out, ENDLESS_FW_STATE_ENABLING);
            }
        } else {
            ignored(fw, out, ENDLESS_FW_CMD_FAULT_RESET, "fault reset");
        }
    }
    if (cmd & ENDLESS_FW_CMD_STOP) {
        if (fw->state == ENDLESS_FW_STATE_RUNNING) {
            set_state(fw, out, ENDLESS_FW_STATE_STOPPING);
        } else if (fw->state == ENDLESS_FW_STATE_READY && fw->check.active) {
            fw->check.active = 0;
        } else {
            ignored(fw, out, ENDLESS_FW_CMD_STOP, "stop");
        }
    }
    if (cmd & ENDLESS_FW_CMD_START) {
        if (fw->state == ENDLESS_FW_STATE_READY && !fw->check.active && fw->traj != NULL &&
            fw->est_valid) {
            fw->resume_pending = 0;
            start_plan(fw, out, 0.0);
        } else if (fw->state == ENDLESS_FW_STATE_READY && fw->traj == NULL) {
            emit(fw, out, ENDLESS_FW_EV_COMMAND_IGNORED, -1, (double)ENDLESS_FW_CMD_START, 0.0,
                 "start ignored: no trajectory set");
        } else {
            ignored(fw, out, ENDLESS_FW_CMD_START, "start");
        }
    }
}

/* the drive's frame of this cycle, decided by the state logic */
typedef struct {
    uint8_t send;
    uint16_t cw;
    double length_m;
    double force_n;
} plan_rpdo_t;

static void hold_actual(const endless_fw_t *fw, uint8_t i, plan_rpdo_t *r, uint16_t cw)
{
    const endless_fw_drive_t *d = &fw->drive[i];
    r->send = d->tpdo_seen;
    r->cw = cw;
    (void)endless_fw_winch_length(&d->winch, d->actual_pos_cnt, &r->length_m);
    r->force_n = 0.0;
}

static void enter_ready(endless_fw_t *fw, endless_fw_output_t *out)
{
    if (!fw->est_valid) {
        /* first estimate: start from the centre of the frame box, or the trajectory start */
        double seed[6] = {0};
        for (int k = 0; k < 3; k++)
            seed[k] = 0.5 * (fw->img->frame_min_m[k] + fw->img->frame_max_m[k]);
        if (fw->traj != NULL)
            (void)endless_fw_traj_sample(fw->traj, 0.0, seed);
        memcpy(fw->pose_est, seed, sizeof seed);
    }
    if (!estimate(fw, out, ENDLESS_FW_FK_FIRST_ITER, 1))
        return;
    memcpy(fw->pose_hold, fw->pose_est, sizeof fw->pose_hold);
    clamp_orientation(fw->img, fw->pose_hold);
    memcpy(fw->pose_cmd, fw->pose_hold, sizeof fw->pose_cmd);
    fw->len_prev_valid = 0;
    fw->pose_sent_n = 0;
    fw->time_scale = 1.0;
    set_state(fw, out, ENDLESS_FW_STATE_READY);
    if (fw->resume_pending && fw->traj != NULL)
        start_plan(fw, out, fw->resume_t_s);
}

static void logic(endless_fw_t *fw, endless_fw_output_t *out, plan_rpdo_t r[])
{
    const uint64_t now = fw->now_us;
    switch (fw->state) {
    case ENDLESS_FW_STATE_INIT: {
        if (!fw->reset_comm_sent) {
            /* every drive answers with its boot-up message, also one that booted before us */
            for (uint8_t b = 0; b < fw->img->n_buses; b++) {
                endless_can_frame_t f;
                if (endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_RESET_COMM, 0, &f) == ENDLESS_OK)
                    tx(fw, out, b, &f);
            }
            fw->reset_comm_sent = 1;
        }
        uint8_t all = 1;
        for (uint8_t i = 0; i < fw->m; i++)
            if (!fw->drive[i].hb_seen)
                all = 0;
        if (all) {
            set_state(fw, out, ENDLESS_FW_STATE_PREOP);
            do_preop(fw, out);
        } else if (now - fw->state_since_us > (uint64_t)fw->params.boot_timeout_ms * 1000u) {
            for (uint8_t i = 0; i < fw->m; i++)
                if (!fw->drive[i].hb_seen) {
                    fault(fw, out, ENDLESS_FW_EV_BOOT_TIMEOUT, i, 0.0, (double)fw->params.boot_timeout_ms,
                          "cable %d: no heartbeat from node %u within %u ms", i + 1,
                          (unsigned)fw->drive[i].node, (unsigned)fw->params.boot_timeout_ms);
                    break;
                }
        }
        break;
    }
    case ENDLESS_FW_STATE_PREOP:
        do_preop(fw, out);
        break;
    case ENDLESS_FW_STATE_ENABLING: {
        uint8_t all = 1;
        for (uint8_t i = 0; i < fw->m; i++) {
            endless_fw_drive_t *d = &fw->drive[i];
            if (!d->tpdo_seen) {
                all = 0;
                if (now - fw->state_since_us > (uint64_t)fw->params.enable_timeout_ms * 1000u) {
                    fault(fw, out, ENDLESS_FW_EV_ENABLE_TIMEOUT, i, 0.0, (double)fw->params.enable_timeout_ms,
                          "cable %d: no TPDO from node %u within %u ms", i + 1, (unsigned)d->node,
                          (unsigned)fw->params.enable_timeout_ms);
                    return;
                }
                continue;
            }
            const uint16_t cw = enable_cw(fw, d);
            if (cw != d->cw)
                d->cw_since_us = now;
            hold_actual(fw, i, &r[i], cw);
            if (d->cia != ENDLESS_CIA402_OPERATION_ENABLED) {
                all = 0;
                if (now - d->cia_since_us > (uint64_t)fw->params.enable_timeout_ms * 1000u) {
                    fault(fw, out, ENDLESS_FW_EV_ENABLE_TIMEOUT, i, (double)d->cia,
                          (double)fw->params.enable_timeout_ms, "cable %d: node %u stuck in \"%s\" for %u ms",
                          i + 1, (unsigned)d->node, endless_cia402_state_str(d->cia),
                          (unsigned)fw->params.enable_timeout_ms);
                    return;
                }
            }
        }
        if (all && !fw->quitting) {
            enter_ready(fw, out);
            if (fw->state == ENDLESS_FW_STATE_READY && control(fw, out))
                for (uint8_t i = 0; i < fw->m; i++) {
                    r[i].send = 1;
                    r[i].cw = ENDLESS_CIA402_CW_ENABLE_OPERATION;
                    r[i].length_m = fw->len_cmd[i];
                    r[i].force_n = fw->force[i];
                }
        }
        break;
    }
    case ENDLESS_FW_STATE_READY:
    case ENDLESS_FW_STATE_RUNNING:
    case ENDLESS_FW_STATE_STOPPING: {
        for (uint8_t i = 0; i < fw->m; i++) {
            const endless_fw_drive_t *d = &fw->drive[i];
            if (fw->state == ENDLESS_FW_STATE_STOPPING && fw->shutting_down)
                break;
            if (d->cia == ENDLESS_CIA402_FAULT || d->cia == ENDLESS_CIA402_FAULT_REACTION_ACTIVE) {
                fault(fw, out, ENDLESS_FW_EV_DRIVE_FAULT, i, (double)d->statusword, 0.0,
                      "cable %d: node %u reports %s (statusword 0x%04X)", i + 1, (unsigned)d->node,
                      endless_cia402_state_str(d->cia), (unsigned)d->statusword);
                return;
            }
            if (d->cia != ENDLESS_CIA402_OPERATION_ENABLED) {
                fault(fw, out, ENDLESS_FW_EV_DRIVE_STATE, i, (double)d->cia, 0.0,
                      "cable %d: node %u left operation enabled (%s)", i + 1, (unsigned)d->node,
                      endless_cia402_state_str(d->cia));
                return;
            }
        }
        if (fw->state == ENDLESS_FW_STATE_READY) {
            if (fw->check.active) {
                endless_fw_event_t bad;
                const int c = check_run(fw, fw->traj, fw->params.check_samples_per_cycle, &bad);
                if (c < 0) {
                    fw->check.active = 0;
                    fw->resume_pending = 0;
                    bad.state = (int8_t)fw->state;
                    if (out->n_events < ENDLESS_FW_MAX_EVENTS)
                        out->events[out->n_events++] = bad;
                    else
                        out->events_dropped++;
                } else if (c > 0) {
                    fw->check.active = 0;
                    emit(fw, out, ENDLESS_FW_EV_TRAJ_ACCEPTED, -1, (double)fw->check.n, fw->plan.duration_s,
                         "trajectory accepted: %u samples, %.3f s", (unsigned)fw->check.n, fw->plan.duration_s);
                    fw->t_plan_s = 0.0;
                    fw->time_scale = 1.0;
                    fw->resume_pending = 0;
                    set_state(fw, out, ENDLESS_FW_STATE_RUNNING);
                }
            }
            if (fw->state == ENDLESS_FW_STATE_READY)
                memcpy(fw->pose_cmd, fw->pose_hold, sizeof fw->pose_cmd);
        }
        if (fw->state == ENDLESS_FW_STATE_RUNNING || fw->state == ENDLESS_FW_STATE_STOPPING) {
            if (fw->state == ENDLESS_FW_STATE_STOPPING && fw->time_scale > 0.0) {
                fw->time_scale -= fw->dt_s / fw->params.stop_time_s;
                if (fw->time_scale < 0.0)
                    fw->time_scale = 0.0;
            }
            if (fw->state == ENDLESS_FW_STATE_RUNNING || fw->time_scale > 0.0) {
                fw->t_plan_s += fw->dt_s * fw->time_scale;
                if (fw->t_plan_s > fw->plan.duration_s)
                    fw->t_plan_s = fw->plan.duration_s;
                double tt = 0.0;
                const endless_status_t st = plan_sample(&fw->plan, fw->traj, fw->t_plan_s, fw->pose_cmd, &tt);
                if (st != ENDLESS_OK) {
                    fault(fw, out, ENDLESS_FW_EV_NONFINITE, -1, fw->t_plan_s, 0.0,
                          "trajectory sample at %.3f s: %s", fw->t_plan_s, endless_status_str(st));
                    return;
                }
                fw->t_traj_s = tt;
            }
        }
        if (fw->state == ENDLESS_FW_STATE_STOPPING && fw->shutting_down) {
            uint8_t all = 1;
            for (uint8_t i = 0; i < fw->m; i++) {
                hold_actual(fw, i, &r[i], ENDLESS_CIA402_CW_SHUTDOWN);
                if (fw->drive[i].cia != ENDLESS_CIA402_READY_TO_SWITCH_ON)
                    all = 0;
            }
            if (all || now - fw->state_since_us > (uint64_t)fw->params.enable_timeout_ms * 1000u) {
                fw->nmt_preop_due = 1;
                set_state(fw, out, ENDLESS_FW_STATE_STOPPED);
            }
            return;
        }
        if (!control(fw, out))
            return;
        for (uint8_t i = 0; i < fw->m; i++) {
            r[i].send = 1;
            r[i].cw = ENDLESS_CIA402_CW_ENABLE_OPERATION;
            r[i].length_m = fw->len_cmd[i];
            r[i].force_n = fw->force[i];
        }
        if (fw->state == ENDLESS_FW_STATE_RUNNING && fw->t_plan_s >= fw->plan.duration_s) {
            emit(fw, out, ENDLESS_FW_EV_TRAJ_DONE, -1, fw->t_traj_s, 0.0, "trajectory done at t=%.3f s",
                 fw->t_traj_s);
            memcpy(fw->pose_hold, fw->pose_cmd, sizeof fw->pose_hold);
            set_state(fw, out, ENDLESS_FW_STATE_READY);
        } else if (fw->state == ENDLESS_FW_STATE_STOPPING && fw->time_scale <= 0.0) {
            memcpy(fw->pose_hold, fw->pose_cmd, sizeof fw->pose_hold);
            if (fw->quitting) {
                fw->shutting_down = 1;
                fw->state_since_us = now;
            } else {
                set_state(fw, out, ENDLESS_FW_STATE_READY);
            }
        }
        break;
    }
    case ENDLESS_FW_STATE_FAULT:
    case ENDLESS_FW_STATE_STOPPED:
        break;
    }
}

/* ---- monitors that run in every state ---------------------------------------------------- */

static void monitors(endless_fw_t *fw, endless_fw_output_t *out, uint64_t overruns)
{
    const uint64_t tmo = (uint64_t)llround(fw->img->control.heartbeat_timeout_ms * 1000.0);
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drive[i];
        if (d->hb_monitored && fw->now_us - d->hb_last_us > tmo) {
            fault(fw, out, ENDLESS_FW_EV_HEARTBEAT_TIMEOUT, i, (double)(fw->now_us - d->hb_last_us) / 1000.0,
                  fw->img->control.heartbeat_timeout_ms, "cable %d: no heartbeat from node %u for %.1f ms",
                  i + 1, (unsigned)d->node, (double)(fw->now_us - d->hb_last_us) / 1000.0);
            break;
        }
    }
    if (fw->overruns_seen && overruns > fw->overruns_last) {
        uint64_t fresh = overruns - fw->overruns_last;
        if (fresh > 32u)
            fresh = 32u;
        for (uint64_t k = 0; k < fresh; k++) {
            fw->overrun_cycle[fw->overrun_head] = fw->cycle;
            fw->overrun_head = (fw->overrun_head + 1u) % 32u;
            if (fw->overrun_count < 32u)
                fw->overrun_count++;
        }
        const uint32_t nmax = fw->params.overruns_max;
        if (fw->overrun_count >= nmax) {
            /* the nmax-th most recent overrun */
            const uint32_t idx = (fw->overrun_head + 32u - nmax) % 32u;
            const int64_t span = fw->cycle - fw->overrun_cycle[idx];
            if (span < (int64_t)fw->params.overrun_window_cycles)
                fault(fw, out, ENDLESS_FW_EV_OVERRUNS, -1, (double)nmax, (double)nmax,
                      "%u loop overruns within %lld cycles (limit: %u per %u cycles)", (unsigned)nmax,
                      (long long)span + 1, (unsigned)nmax, (unsigned)fw->params.overrun_window_cycles);
        }
    }
    fw->overruns_last = overruns;
    fw->overruns_seen = 1;
    fw->overruns = overruns;
}

/* ---- output ------------------------------------------------------------------------------ */

/* quick stop on every drive; the target stays what was last sent (or the actual position when
 * nothing was sent yet), the feed-forward is zero */
static void fault_reaction(const endless_fw_t *fw, plan_rpdo_t r[])
{
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drive[i];
        r[i].send = (d->sent || d->tpdo_seen) ? 1u : 0u;
        r[i].cw = ENDLESS_CIA402_CW_QUICK_STOP;
        (void)endless_fw_winch_length(&d->winch, d->sent ? d->target_pos_cnt : d->actual_pos_cnt,
                                      &r[i].length_m);
        r[i].force_n = 0.0;
    }
}

static void emit_frames(endless_fw_t *fw, endless_fw_output_t *out, plan_rpdo_t r[])
{
    if (fw->state == ENDLESS_FW_STATE_STOPPED) {
        if (fw->nmt_preop_due) {
            for (uint8_t b = 0; b < fw->img->n_buses; b++) {
                endless_can_frame_t f;
                if (endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_PREOP, 0, &f) == ENDLESS_OK)
                    tx(fw, out, b, &f);
            }
            fw->nmt_preop_due = 0;
        }
        return;
    }
    if (fw->state == ENDLESS_FW_STATE_FAULT)
        fault_reaction(fw, r);
    /* every RPDO through the gate; one refusal turns the whole cycle into the fault reaction */
    endless_can_frame_t f[ENDLESS_MAX_CABLES];
    uint8_t ok[ENDLESS_MAX_CABLES];
    uint8_t sat[ENDLESS_MAX_CABLES];
    for (int pass = 0; pass < 2; pass++) {
        int refused = -1;
        endless_status_t refused_st = ENDLESS_OK;
        for (uint8_t i = 0; i < fw->m; i++) {
            const endless_fw_drive_t *d = &fw->drive[i];
            ok[i] = 0;
            sat[i] = 0;
            if (!r[i].send)
                continue;
            const endless_status_t st = endless_fw_winch_rpdo(&d->winch, d->node, d->fd, r[i].cw,
                                                              r[i].length_m, r[i].force_n, &f[i], &sat[i]);
            if (st == ENDLESS_OK)
                ok[i] = 1;
            else if (refused < 0) {
                refused = i;
                refused_st = st;
            }
        }
        if (refused < 0 || fw->state == ENDLESS_FW_STATE_FAULT)
            break; /* in FAULT a drive whose last target cannot be re-sent gets nothing */
        const int i = refused;
        fault(fw, out, ENDLESS_FW_EV_RPDO_REFUSED, i, r[i].length_m, fw->drive[i].winch.max_length_m,
              "cable %d: RPDO refused (%s): length %.4g m, force %.4g N", i + 1,
              endless_status_str(refused_st), r[i].length_m, r[i].force_n);
        fault_reaction(fw, r);
    }
    uint8_t any_op = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &fw->drive[i];
        if (d->operational)
            any_op = 1;
        if (!ok[i])
            continue;
        if (sat[i] && !d->saturated)
            emit(fw, out, ENDLESS_FW_EV_TORQUE_SATURATED, i, r[i].force_n,
                 1000.0 / d->winch.permille_per_n, "cable %d: torque offset saturated at %.1f N", i + 1,
                 r[i].force_n);
        d->saturated = sat[i];
        endless_canopen_rpdo1_t v;
        uint8_t n = 0;
        (void)endless_canopen_decode_rpdo1(&f[i], &n, &v);
        d->cw = v.controlword;
        d->target_pos_cnt = v.target_pos_cnt;
        d->torque_offset_permille = v.torque_offset_permille;
        d->sent = 1;
        tx(fw, out, d->bus, &f[i]);
    }
    if (!any_op && fw->state != ENDLESS_FW_STATE_ENABLING)
        return;
    for (uint8_t b = 0; b < fw->img->n_buses; b++) {
        endless_can_frame_t sync;
        if (endless_canopen_encode_sync(fw->img->buses[b].fd ? 1u : 0u, &sync) == ENDLESS_OK)
            tx(fw, out, b, &sync);
    }
}

static void telemetry(const endless_fw_t *fw, endless_fw_telemetry_t *t)
{
    memset(t, 0, sizeof *t);
    t->cycle = fw->cycle;
    t->state = (int8_t)fw->state;
    t->n_cables = (int8_t)fw->m;
    t->n_buses = (int8_t)fw->img->n_buses;
    t->t_traj_s = fw->t_traj_s;
    for (int k = 0; k < 3; k++) {
        t->position_cmd_m[k] = fw->pose_cmd[k];
        t->rpy_cmd_rad[k] = fw->pose_cmd[3 + k];
        t->position_est_m[k] = fw->pose_est[k];
        t->rpy_est_rad[k] = fw->pose_est[3 + k];
    }
    t->tracking_error_m = fw->tracking_error_m;
    double fmin = INFINITY, fmax = 0.0;
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_fw_drive_t *d = &fw->drive[i];
        double lm = 0.0;
        (void)endless_fw_winch_length(&d->winch, d->actual_pos_cnt, &lm);
        t->length_cmd_m[i] = (float)fw->len_cmd[i];
        t->length_meas_m[i] = (float)lm;
        t->cable_speed_mps[i] = (float)fw->speed_cmd[i];
        t->force_n[i] = (float)fw->force[i];
        t->target_pos_cnt[i] = d->target_pos_cnt;
        t->actual_pos_cnt[i] = d->actual_pos_cnt;
        t->torque_offset_permille[i] = d->torque_offset_permille;
        t->torque_actual_permille[i] = d->torque_actual_permille;
        t->statusword[i] = d->statusword;
        t->drive_state[i] = (int8_t)d->cia;
        fmin = fmin < fw->model.f_min[i] ? fmin : fw->model.f_min[i];
        fmax = fmax > fw->model.f_max[i] ? fmax : fw->model.f_max[i];
    }
    t->f_min_n = (float)(fw->m ? fmin : 0.0);
    t->f_max_n = (float)fmax;
    t->period_us = (int32_t)fw->period_us;
    t->overruns = (int64_t)fw->overruns;
    t->can_tx_frames = fw->tx_frames;
    t->can_rx_frames = fw->rx_frames;
    t->can_error_frames = fw->error_frames;
}

endless_status_t endless_fw_step(endless_fw_t *fw, const endless_fw_input_t *in, endless_fw_output_t *out)
{
    if (fw == NULL || in == NULL || out == NULL || fw->img == NULL || (in->rx == NULL && in->n_rx > 0u))
        return ENDLESS_E_ARG;
    if (fw->started && in->now_us < fw->now_us)
        return ENDLESS_E_ARG;
    out->n_tx = 0;
    out->n_events = 0;
    out->events_dropped = 0;
    out->done = 0;
    fw->now_us = in->now_us;
    if (!fw->started) {
        fw->started = 1;
        fw->state_since_us = in->now_us;
    }
    fw->cycle++;

    const uint32_t n_rx = in->n_rx > ENDLESS_FW_MAX_RX ? ENDLESS_FW_MAX_RX : in->n_rx;
    for (uint32_t k = 0; k < n_rx; k++)
        receive(fw, &in->rx[k], out);
    if (in->n_rx > n_rx)
        emit(fw, out, ENDLESS_FW_EV_RX_DROPPED, -1, (double)(in->n_rx - n_rx), ENDLESS_FW_MAX_RX,
             "%u received frames over the per-step maximum dropped", (unsigned)(in->n_rx - n_rx));
    monitors(fw, out, in->overruns);
    commands(fw, out, in->commands);

    plan_rpdo_t r[ENDLESS_MAX_CABLES];
    memset(r, 0, sizeof r);
    logic(fw, out, r);
    emit_frames(fw, out, r);
    telemetry(fw, &out->telemetry);
    out->done = (fw->state == ENDLESS_FW_STATE_STOPPED) ? 1u : 0u;
    return ENDLESS_OK;
}
