/* The supervisor: the state machine of the control step (supervisor.h). */
#include "endless/fw/supervisor.h"

#include <string.h>

#include "fw_internal.h"

/* ---- events, states, faults, frames -------------------------------------------------------- */

void fw_push_event(endless_fw_t *fw, endless_fw_output_t *out, const endless_fw_event_t *v)
{
    if (out->n_events >= ENDLESS_FW_MAX_EVENTS) {
        out->events_dropped++;
        return;
    }
    endless_fw_event_t *e = &out->events[out->n_events];
    *e = *v;
    e->cycle = fw->cycle;
    e->state = (int8_t)fw->sup.state;
    out->n_events++;
}

void fw_set_state(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_state_t s)
{
    if (fw->sup.state == s) {
        return;
    }
    const endless_fw_state_t prev = fw->sup.state;
    fw->sup.state = s;
    fw->sup.start_pending = 0u; /* a START waiting for the settling belongs to that READY */
    fw->sup.state_since_us = fw->now_us;
    fw->sup.state_cycle = fw->cycle;
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_STATE, NULL, -1);
    v.value = (double)prev;
    fw_push_event(fw, out, &v);
}

/* Faults after which every drive can still be commanded (docs/safety.md): the monitors of
 * motion, the maps, a stale drive's feedback, the loop's timing, one bus's errors. */
static int commandable(int code)
{
    switch (code) {
    case ENDLESS_FW_EV_TRACKING:
    case ENDLESS_FW_EV_OUTSIDE_MAPS:
    case ENDLESS_FW_EV_CABLE_SPEED:
    case ENDLESS_FW_EV_FORCES_INFEASIBLE:
    case ENDLESS_FW_EV_FK:
    case ENDLESS_FW_EV_FEEDBACK_STALE:
    case ENDLESS_FW_EV_OVERRUNS:
    case ENDLESS_FW_EV_BUS_OFF:
    case ENDLESS_FW_EV_FORCE_MEASURED:
    case ENDLESS_FW_EV_ERROR_FRAMES: return 1;
    default: return 0;
    }
}

void fw_fault(endless_fw_t *fw, endless_fw_output_t *out, const endless_fw_event_t *v)
{
    const endless_fw_state_t s = fw->sup.state;
    /* the end of a fault (SHUTDOWN after QUIT in FAULT) goes on with the fault's reaction: a
     * fault that persists (a lost heartbeat) must not take it back to FAULT */
    const int ending_fault = s == ENDLESS_FW_STATE_SHUTDOWN && fw->sup.end_from_fault;
    if ((s == ENDLESS_FW_STATE_FAULT || ending_fault) &&
        fw->sup.reaction == ENDLESS_FW_REACTION_COORDINATED && !commandable(v->code)) {
        /* a drive or its communication lost during the coordinated stop: quick stop */
        fw->sup.reaction = ENDLESS_FW_REACTION_QUICK_STOP;
        fw_push_event(fw, out, v);
        return;
    }
    if (s == ENDLESS_FW_STATE_FAULT || s == ENDLESS_FW_STATE_STOPPED || ending_fault) {
        return;
    }
    endless_fw_motion_t *mo = &fw->motion;
    if (s == ENDLESS_FW_STATE_RUNNING || (s == ENDLESS_FW_STATE_STOPPING && mo->time_scale > 0.0)) {
        mo->resume_valid = 1;
        mo->resume_t_s = mo->t_traj_s;
    }
    const int holding = s == ENDLESS_FW_STATE_READY || s == ENDLESS_FW_STATE_CHECKING ||
                        s == ENDLESS_FW_STATE_RUNNING || s == ENDLESS_FW_STATE_STOPPING ||
                        s == ENDLESS_FW_STATE_QUITTING;
    fw->sup.reaction = (holding && commandable(v->code) && fw_motion_stop_begin(fw))
                           ? ENDLESS_FW_REACTION_COORDINATED
                           : ENDLESS_FW_REACTION_QUICK_STOP;
    fw->sup.state = ENDLESS_FW_STATE_FAULT;
    fw->sup.state_since_us = fw->now_us;
    fw->sup.state_cycle = fw->cycle;
    fw_push_event(fw, out, v);
    endless_fw_event_t st;
    endless_fw_verdict(&st, ENDLESS_FW_EV_STATE, NULL, -1);
    st.value = (double)s;
    fw_push_event(fw, out, &st);
}

void fw_tx(endless_fw_t *fw, endless_fw_output_t *out, uint8_t bus, const endless_can_frame_t *f)
{
    if (out->n_tx >= ENDLESS_FW_MAX_TX) {
        return; /* cannot happen: ENDLESS_FW_MAX_TX covers 2 frames per drive + SYNC per bus */
    }
    out->tx[out->n_tx].bus = bus;
    out->tx[out->n_tx].frame = *f;
    out->n_tx++;
    fw->drives.tx_frames++;
}

/* ---- commands ------------------------------------------------------------------------------ */

static void ignored(endless_fw_t *fw, endless_fw_output_t *out, uint32_t cmd, uint8_t detail)
{
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_COMMAND_IGNORED, NULL, -1);
    v.detail = detail;
    v.value = (double)cmd;
    fw_push_event(fw, out, &v);
}

/* START in READY: a trajectory a fault interrupted resumes where it stopped, else it starts */
static void start(endless_fw_t *fw, endless_fw_output_t *out)
{
    const double t0 = fw->motion.resume_valid ? fw->motion.resume_t_s : 0.0;
    if (fw_motion_start_plan(fw, out, t0)) {
        fw_set_state(fw, out, ENDLESS_FW_STATE_CHECKING);
    }
}

static void cmd_quit(endless_fw_t *fw, endless_fw_output_t *out)
{
    switch (fw->sup.state) {
    case ENDLESS_FW_STATE_RUNNING:
    case ENDLESS_FW_STATE_STOPPING: fw_set_state(fw, out, ENDLESS_FW_STATE_QUITTING); break;
    case ENDLESS_FW_STATE_READY:
    case ENDLESS_FW_STATE_CHECKING:
        fw->motion.time_scale = 0.0;
        fw_set_state(fw, out, ENDLESS_FW_STATE_QUITTING);
        break;
    case ENDLESS_FW_STATE_ENABLING:
        /* nothing holds a pose yet: straight to the shutdown of the drives */
        fw->motion.time_scale = 0.0;
        fw_set_state(fw, out, ENDLESS_FW_STATE_SHUTDOWN);
        break;
    case ENDLESS_FW_STATE_FAULT:
        /* the default end of a fault: hold (the fault's reaction goes on), brake, switch off */
        fw->sup.end_from_fault = 1;
        fw_set_state(fw, out, ENDLESS_FW_STATE_SHUTDOWN);
        break;
    case ENDLESS_FW_STATE_INIT:
    case ENDLESS_FW_STATE_PREOP: fw_set_state(fw, out, ENDLESS_FW_STATE_STOPPED); break;
    case ENDLESS_FW_STATE_QUITTING:
    case ENDLESS_FW_STATE_SHUTDOWN:
    case ENDLESS_FW_STATE_STOPPED: break;
    }
}

static void cmd_fault_reset(endless_fw_t *fw, endless_fw_output_t *out)
{
    if (fw->sup.state != ENDLESS_FW_STATE_FAULT) {
        ignored(fw, out, ENDLESS_FW_CMD_FAULT_RESET, 0);
        return;
    }
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_FAULT_RESET, NULL, -1);
    fw_push_event(fw, out, &v);
    for (uint8_t i = 0; i < fw->m; i++) {
        fw->drives.drive[i].cia_since_us = fw->now_us;
        fw->drives.drive[i].saturated = 0;
        fw->drives.drive[i].hold_latched = 0;
    }
    endless_fw_mon_reset(&fw->mon);
    fw->motion.time_scale = 1.0;
    fw->motion.len_prev_valid = 0;
    fw->motion.pose_sent_n = 0;
    /* a drive lost from NMT needs the whole start-up again; one of a bus restarted after
     * bus-off first the probe of its state (INIT probes only those) */
    uint8_t lost = 0;
    uint8_t probe = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        if (fw->drives.drive[i].operational != 2u || !fw->drives.drive[i].configured) {
            lost = 1;
        }
        if (fw->drives.drive[i].probe != ENDLESS_FW_PROBE_DONE) {
            probe = 1;
        }
    }
    if (probe) {
        fw_set_state(fw, out, ENDLESS_FW_STATE_INIT);
    } else if (lost) {
        for (uint8_t i = 0; i < fw->m; i++) {
            if (fw->drives.drive[i].operational != 2u) {
                endless_fw_drives_forget_config(&fw->drives.drive[i]);
            }
        }
        fw_set_state(fw, out, ENDLESS_FW_STATE_PREOP);
    } else {
        fw_set_state(fw, out, ENDLESS_FW_STATE_ENABLING);
    }
}

static void commands(endless_fw_t *fw, endless_fw_output_t *out, uint32_t cmd)
{
    if (cmd & ENDLESS_FW_CMD_QUIT) {
        cmd_quit(fw, out);
        return;
    }
    if (cmd & ENDLESS_FW_CMD_FAULT_RESET) {
        cmd_fault_reset(fw, out);
    }
    if (cmd & ENDLESS_FW_CMD_STOP) {
        if (fw->sup.state == ENDLESS_FW_STATE_READY && fw->sup.start_pending) {
            fw->sup.start_pending = 0u; /* the START that waited for the settling is withdrawn */
        } else if (fw->sup.state == ENDLESS_FW_STATE_RUNNING) {
            fw_set_state(fw, out, ENDLESS_FW_STATE_STOPPING);
        } else if (fw->sup.state == ENDLESS_FW_STATE_CHECKING) {
            fw_set_state(fw, out, ENDLESS_FW_STATE_READY);
        } else {
            ignored(fw, out, ENDLESS_FW_CMD_STOP, 0);
        }
    }
    if (cmd & ENDLESS_FW_CMD_START) {
        if (fw->sup.state == ENDLESS_FW_STATE_READY && fw->motion.traj != NULL &&
            fw->motion.est_valid && !fw->motion.settling) {
            start(fw, out);
        } else if (fw->sup.state == ENDLESS_FW_STATE_READY && fw->motion.traj != NULL) {
            /* READY, but the platform still settles into the measured pose (the stretch of an
             * elastic cable ramps in): START acts on this READY once it has settled */
            fw->sup.start_pending = 1u;
        } else if (fw->sup.state == ENDLESS_FW_STATE_READY && fw->motion.traj == NULL) {
            ignored(fw, out, ENDLESS_FW_CMD_START, ENDLESS_FW_DETAIL_NO_TRAJECTORY);
        } else {
            ignored(fw, out, ENDLESS_FW_CMD_START, 0);
        }
    }
}

/* ---- the states ---------------------------------------------------------------------------- */

static int timed_out(const endless_fw_t *fw, uint64_t since_us, uint32_t ms)
{
    return fw->now_us - since_us > (uint64_t)ms * 1000u;
}

static void boot_timeout(endless_fw_t *fw, endless_fw_output_t *out, int i, uint8_t detail)
{
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_BOOT_TIMEOUT, &fw->drives, i);
    v.detail = detail;
    v.limit = (double)fw->params.boot_timeout_ms;
    fw_fault(fw, out, &v);
}

static void enable_timeout(endless_fw_t *fw, endless_fw_output_t *out, int i, uint8_t detail)
{
    endless_fw_event_t v;
    endless_fw_verdict(&v, ENDLESS_FW_EV_ENABLE_TIMEOUT, &fw->drives, i);
    v.detail = detail;
    v.value = (double)fw->drives.drive[i].cia;
    v.arg = (int16_t)fw->drives.drive[i].cia;
    v.limit = (double)(fw->params.calibrating ? fw->params.boot_timeout_ms
                                              : fw->params.enable_timeout_ms);
    fw_fault(fw, out, &v);
}

static void state_preop(endless_fw_t *fw, endless_fw_output_t *out)
{
    if (fw_drives_preop(fw, out)) {
        if (fw->params.calibrating) {
            /* configured, operational, TPDOs on SYNC: the port reads them; a drive that
             * sends none within the boot timeout would leave the calibration waiting */
            for (uint8_t i = 0; i < fw->m; i++) {
                if (!fw->drives.drive[i].tpdo_seen &&
                    timed_out(fw, fw->sup.state_since_us, fw->params.boot_timeout_ms)) {
                    enable_timeout(fw, out, i, ENDLESS_FW_DETAIL_ENABLE_NO_TPDO);
                    return;
                }
            }
            return;
        }
        for (uint8_t i = 0; i < fw->m; i++) {
            fw->drives.drive[i].cia_since_us = fw->now_us;
            fw->drives.drive[i].hold_latched = 0;
        }
        fw_set_state(fw, out, ENDLESS_FW_STATE_ENABLING);
        return;
    }
    if (fw->sup.state == ENDLESS_FW_STATE_PREOP &&
        timed_out(fw, fw->sup.state_since_us, fw->params.boot_timeout_ms)) {
        for (uint8_t i = 0; i < fw->m; i++) {
            if (!fw->drives.drive[i].configured || fw->drives.drive[i].operational != 2u) {
                boot_timeout(fw, out, i, ENDLESS_FW_DETAIL_BOOT_NOT_OPERATIONAL);
                return;
            }
        }
    }
}

static void state_init(endless_fw_t *fw, endless_fw_output_t *out)
{
    /* each drive's state is read before anything is reset; only a drive whose power stage
     * is off gets NMT reset communication (docs/can-protocol.md) */
    if (fw_drives_probe(fw, out)) {
        fw_set_state(fw, out, ENDLESS_FW_STATE_PREOP);
        state_preop(fw, out);
    } else if (timed_out(fw, fw->sup.state_since_us, fw->params.boot_timeout_ms)) {
        for (uint8_t i = 0; i < fw->m; i++) {
            if (fw->drives.drive[i].probe != ENDLESS_FW_PROBE_DONE) {
                boot_timeout(fw, out, i, 0);
                break;
            }
        }
    }
}

/* the plan-commanded lengths and forces of every drive */
static void command_all(endless_fw_t *fw, endless_fw_rpdo_plan_t r[])
{
    fw_motion_sent(fw);
    for (uint8_t i = 0; i < fw->m; i++) {
        r[i].send = 1;
        r[i].cw = ENDLESS_CIA402_CW_ENABLE_OPERATION;
        r[i].length_m = fw->motion.len_cmd[i];
        r[i].force_n = fw->motion.force[i];
    }
}

/* ---- brakes and the end of a run ----------------------------------------------------------- */

static int any_brake(const endless_fw_t *fw)
{
    for (uint8_t i = 0; i < fw->m; i++) {
        if (fw->img->brake[i].mode != ENDLESS_IMAGE_BRAKE_DRIVE) {
            return 1;
        }
    }
    return 0;
}

/* the longest engage (applied) or release time of the master-commanded brakes, in us, plus
 * one period: the command takes effect up to a cycle after the step that sent it (an SDO
 * after that cycle's SYNC), the switch-off or the first motion at a SYNC (the HIL's brakes
 * scenario measured 149.6 ms between the 0x60FE:1 write and the shutdown RPDO for 150 ms);
 * 0 without such a brake */
static uint64_t brake_wait_us(const endless_fw_t *fw, uint8_t applied)
{
    uint32_t ms = 0;
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_image_brake_t *b = &fw->img->brake[i];
        const uint32_t t = applied ? b->engage_ms : b->release_ms;
        if (b->mode != ENDLESS_IMAGE_BRAKE_DRIVE && t > ms) {
            ms = t;
        }
    }
    return any_brake(fw) ? (uint64_t)ms * 1000u + fw->period_us : 0u;
}

/* the brake command: controlword bit 14 rides on the RPDOs (brake_cw); 0x60FE:1 is written
 * once per change by an expedited SDO */
static void brake_command(endless_fw_t *fw, endless_fw_output_t *out, uint8_t applied)
{
    if (fw->sup.brake_applied == applied) {
        return;
    }
    fw->sup.brake_applied = applied;
    fw->sup.brake_since_us = fw->now_us;
    for (uint8_t i = 0; i < fw->m; i++) {
        if (fw->img->brake[i].mode != ENDLESS_IMAGE_BRAKE_OUTPUT) {
            continue;
        }
        endless_sdo_t sdo;
        memset(&sdo, 0, sizeof sdo);
        sdo.cmd = ENDLESS_SDO_DOWNLOAD_REQ;
        sdo.index = ENDLESS_CANOPEN_OD_DIGITAL_OUTPUTS;
        sdo.subindex = 1;
        sdo.size = 4;
        sdo.value = applied ? ENDLESS_CANOPEN_DO_BRAKE : 0u;
        endless_can_frame_t f;
        if (endless_canopen_encode_sdo(fw->img->winch[i].node, 1, &sdo, &f) == ENDLESS_OK) {
            fw_tx(fw, out, fw->img->winch[i].bus, &f);
        }
    }
}

/* the brake bit on every RPDO of a cable whose brake the controlword commands */
static void brake_cw(const endless_fw_t *fw, endless_fw_rpdo_plan_t r[])
{
    if (!fw->sup.brake_applied) {
        return;
    }
    for (uint8_t i = 0; i < fw->m; i++) {
        if (fw->img->brake[i].mode == ENDLESS_IMAGE_BRAKE_CONTROLWORD) {
            r[i].cw = (uint16_t)(r[i].cw | ENDLESS_CIA402_CW_BRAKE);
        }
    }
}

/* every winch moved at most one count since the last cycle, for ENDLESS_FW_STANDSTILL_CYCLES */
static int standstill(endless_fw_t *fw)
{
    uint8_t still = 1;
    for (uint8_t i = 0; i < fw->m; i++) {
        const int32_t a = fw->drives.drive[i].actual_pos_cnt;
        const int64_t d = (int64_t)a - (int64_t)fw->sup.last_actual[i];
        if (d > 1 || d < -1) {
            still = 0;
        }
        fw->sup.last_actual[i] = a;
    }
    fw->sup.still_cycles = still ? fw->sup.still_cycles + 1u : 0u;
    return fw->sup.still_cycles >= ENDLESS_FW_STANDSTILL_CYCLES;
}

static void state_enabling(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[])
{
    uint8_t all = 1;
    for (uint8_t i = 0; i < fw->m; i++) {
        endless_fw_drive_t *d = &fw->drives.drive[i];
        if (!d->tpdo_seen) {
            all = 0;
            if (timed_out(fw, fw->sup.state_since_us, fw->params.enable_timeout_ms)) {
                enable_timeout(fw, out, i, ENDLESS_FW_DETAIL_ENABLE_NO_TPDO);
                return;
            }
            continue;
        }
        const uint16_t cw = endless_fw_drives_enable_cw(d, fw->now_us);
        if (cw != d->cw) {
            d->cw_since_us = fw->now_us;
        }
        /* the target is latched once: an enabled winch under load holds it while slower
         * drives finish (it used to follow the actual position every cycle, a damper) */
        if (!d->hold_latched) {
            d->hold_latched = 1;
            d->hold_cnt = d->actual_pos_cnt;
        }
        endless_fw_drives_hold_actual(&fw->drives, i, cw, &r[i]);
        (void)endless_fw_winch_length(&d->winch, d->hold_cnt, &r[i].length_m);
        if (d->cia != ENDLESS_CIA402_OPERATION_ENABLED) {
            all = 0;
            if (timed_out(fw, d->cia_since_us, fw->params.enable_timeout_ms)) {
                enable_timeout(fw, out, i, 0);
                return;
            }
        }
    }
    if (!all) {
        return;
    }
    if (any_brake(fw)) {
        /* released only once every drive holds its winch, and READY once they are open */
        brake_command(fw, out, 0);
        if (fw->now_us - fw->sup.brake_since_us < brake_wait_us(fw, 0)) {
            return;
        }
    }
    if (!fw_motion_hold_measured(fw, out)) {
        return;
    }
    /* never a motion by itself after enabling (also after a fault reset): START resumes */
    fw_set_state(fw, out, ENDLESS_FW_STATE_READY);
    endless_fw_mon_forces_restart(&fw->mon);
    if (fw_motion_control(fw, out)) {
        command_all(fw, r);
    }
}

static void state_checking(endless_fw_t *fw, endless_fw_output_t *out)
{
    endless_fw_event_t bad;
    const int c = fw_motion_check_run(fw, fw->params.check_samples_per_cycle, &bad);
    if (c < 0) {
        fw->motion.resume_valid = 0;
        fw_set_state(fw, out, ENDLESS_FW_STATE_READY);
        fw_push_event(fw, out, &bad);
    } else if (c > 0) {
        endless_fw_event_t v;
        endless_fw_verdict(&v, ENDLESS_FW_EV_TRAJ_ACCEPTED, NULL, -1);
        v.value = (double)fw->motion.check.n;
        v.limit = fw->motion.plan.duration_s;
        fw_push_event(fw, out, &v);
        fw->motion.t_plan_s = 0.0;
        fw->motion.time_scale = 1.0;
        fw->motion.resume_valid = 0;
        fw_set_state(fw, out, ENDLESS_FW_STATE_RUNNING);
    }
}

/* READY, CHECKING, RUNNING, STOPPING, QUITTING: the platform is held or moved */
static void state_moving(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[])
{
    endless_fw_motion_t *mo = &fw->motion;
    endless_fw_event_t v;
    if (endless_fw_mon_drives_enabled(&fw->drives, &v) ||
        endless_fw_mon_feedback(&fw->drives, fw->cycle, fw->params.tpdo_max_age_cycles, &v) ||
        endless_fw_mon_forces(&fw->mon, &fw->drives, fw->img, fw->dt_s,
                              fw->params.tracking_delay_cycles + 2u, &v)) {
        fw_fault(fw, out, &v);
        return;
    }
    if (fw->sup.state == ENDLESS_FW_STATE_CHECKING) {
        state_checking(fw, out);
    }
    endless_fw_state_t s = fw->sup.state;
    if (s == ENDLESS_FW_STATE_READY || s == ENDLESS_FW_STATE_CHECKING) {
        fw_motion_hold_pose(fw);
    } else {
        const int slowing = (s == ENDLESS_FW_STATE_STOPPING || s == ENDLESS_FW_STATE_QUITTING);
        if (slowing && mo->time_scale > 0.0) {
            mo->time_scale -= fw->dt_s / fw->params.stop_time_s;
            if (mo->time_scale < 0.0) {
                mo->time_scale = 0.0;
            }
        }
        if (!slowing || mo->time_scale > 0.0) {
            mo->t_plan_s += fw->dt_s * mo->time_scale;
            if (mo->t_plan_s > mo->plan.duration_s) {
                mo->t_plan_s = mo->plan.duration_s;
            }
            double tt = 0.0;
            const endless_status_t st =
                endless_fw_plan_sample(&mo->plan, mo->traj, mo->t_plan_s, mo->pose_cmd, &tt);
            if (st != ENDLESS_OK) {
                endless_fw_verdict(&v, ENDLESS_FW_EV_NONFINITE, NULL, -1);
                v.detail = ENDLESS_FW_DETAIL_NF_SAMPLE;
                v.value = mo->t_plan_s;
                v.arg = (int16_t)st;
                fw_fault(fw, out, &v);
                return;
            }
            mo->t_traj_s = tt;
        }
    }
    if (!fw_motion_control(fw, out)) {
        return;
    }
    command_all(fw, r);
    s = fw->sup.state;
    if (s == ENDLESS_FW_STATE_RUNNING && mo->t_plan_s >= mo->plan.duration_s) {
        endless_fw_verdict(&v, ENDLESS_FW_EV_TRAJ_DONE, NULL, -1);
        v.value = mo->t_traj_s;
        fw_push_event(fw, out, &v);
        memcpy(mo->pose_hold, mo->pose_cmd, sizeof mo->pose_hold);
        fw_set_state(fw, out, ENDLESS_FW_STATE_READY);
    } else if ((s == ENDLESS_FW_STATE_STOPPING || s == ENDLESS_FW_STATE_QUITTING) &&
               mo->time_scale <= 0.0) {
        memcpy(mo->pose_hold, mo->pose_cmd, sizeof mo->pose_hold);
        fw_set_state(fw, out,
                     s == ENDLESS_FW_STATE_QUITTING ? ENDLESS_FW_STATE_SHUTDOWN
                                                    : ENDLESS_FW_STATE_READY);
    }
}

static void state_fault(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[]);

/* SHUTDOWN (QUIT, the end of a fault): hold until every winch stands still (no exit while a
 * drive moves), apply the brakes and wait their engage time, then switch off: shutdown, or
 * disable voltage for a drive in QUICK STOP ACTIVE; STOPPED when all are off */
static void state_shutdown(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[])
{
    endless_fw_supervisor_t *sup = &fw->sup;
    endless_fw_event_t why;
    if (sup->end_phase < 2u) {
        if (sup->end_from_fault) {
            state_fault(fw, out, r);
        } else if (fw->motion.force_valid && endless_fw_drives_all_tpdo(&fw->drives) &&
                   endless_fw_mon_drives_enabled(&fw->drives, &why) == 0) {
            command_all(fw, r); /* the held pose of QUITTING */
        } else {
            for (uint8_t i = 0; i < fw->m; i++) {
                const endless_fw_drive_t *d = &fw->drives.drive[i];
                endless_fw_drives_hold_actual(&fw->drives, i,
                                              d->sent ? d->cw : ENDLESS_CIA402_CW_SHUTDOWN, &r[i]);
            }
        }
        const int still = standstill(fw);
        if (sup->end_phase == 0u && still) {
            brake_command(fw, out, 1);
            sup->end_phase = 1;
        }
        if (sup->end_phase == 1u && fw->now_us - sup->brake_since_us >= brake_wait_us(fw, 1)) {
            sup->end_phase = 2;
        }
        if (sup->end_phase < 2u) {
            return;
        }
    }
    uint8_t all = 1;
    for (uint8_t i = 0; i < fw->m; i++) {
        const endless_cia402_state_t c = fw->drives.drive[i].cia;
        const uint16_t cw = (c == ENDLESS_CIA402_QUICK_STOP_ACTIVE || c == ENDLESS_CIA402_FAULT ||
                             c == ENDLESS_CIA402_FAULT_REACTION_ACTIVE)
                                ? ENDLESS_CIA402_CW_DISABLE_VOLTAGE
                                : ENDLESS_CIA402_CW_SHUTDOWN;
        endless_fw_drives_hold_actual(&fw->drives, i, cw, &r[i]);
        /* a drive whose heartbeat is lost cannot confirm anything: it stops by its own
         * communication-loss reaction (0x6007), and waiting for it would only delay the end */
        const endless_fw_drive_t *d = &fw->drives.drive[i];
        const int lost = d->hb_monitored && (double)(fw->now_us - d->hb_last_us) >
                                                fw->img->control.heartbeat_timeout_ms * 1000.0;
        if (!lost && c != ENDLESS_CIA402_READY_TO_SWITCH_ON &&
            c != ENDLESS_CIA402_SWITCH_ON_DISABLED && c != ENDLESS_CIA402_FAULT) {
            all = 0;
        }
    }
    if (all || timed_out(fw, sup->state_since_us, fw->params.enable_timeout_ms)) {
        fw_set_state(fw, out, ENDLESS_FW_STATE_STOPPED);
    }
}

/* FAULT: the coordinated stop while every drive follows it, else the quick stop */
static void state_fault(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[])
{
    if (fw->sup.reaction == ENDLESS_FW_REACTION_COORDINATED) {
        endless_fw_event_t v;
        if (endless_fw_mon_drives_enabled(&fw->drives, &v) || !fw_motion_stop_cycle(fw, &v)) {
            /* a drive left OPERATION ENABLED, or the stop's pose cannot be commanded: the
             * drives stop on their own */
            fw->sup.reaction = ENDLESS_FW_REACTION_QUICK_STOP;
            fw_push_event(fw, out, &v);
        } else {
            command_all(fw, r);
            return;
        }
    }
    fw_drives_fault_reaction(fw, r);
}

/* ---- one cycle ----------------------------------------------------------------------------- */

void fw_supervise(endless_fw_t *fw, endless_fw_output_t *out, uint32_t cmd,
                  endless_fw_rpdo_plan_t r[])
{
    commands(fw, out, cmd);
    /* a START that waited in READY for the settling (the last cycle ended it) */
    if (fw->sup.state == ENDLESS_FW_STATE_READY && fw->sup.start_pending &&
        fw->motion.traj != NULL && fw->motion.est_valid && !fw->motion.settling) {
        fw->sup.start_pending = 0u;
        start(fw, out);
    }
    fw_drives_master_heartbeat(fw, out);
    switch (fw->sup.state) {
    case ENDLESS_FW_STATE_INIT: state_init(fw, out); break;
    case ENDLESS_FW_STATE_PREOP: state_preop(fw, out); break;
    case ENDLESS_FW_STATE_ENABLING: state_enabling(fw, out, r); break;
    case ENDLESS_FW_STATE_READY:
    case ENDLESS_FW_STATE_CHECKING:
    case ENDLESS_FW_STATE_RUNNING:
    case ENDLESS_FW_STATE_STOPPING:
    case ENDLESS_FW_STATE_QUITTING: state_moving(fw, out, r); break;
    case ENDLESS_FW_STATE_SHUTDOWN: state_shutdown(fw, out, r); break;
    case ENDLESS_FW_STATE_FAULT:
    case ENDLESS_FW_STATE_STOPPED: break;
    }
    if (fw->sup.state == ENDLESS_FW_STATE_STOPPED) {
        /* on entry: NMT pre-operational, then nothing more is sent */
        if (fw->sup.state_cycle == fw->cycle) {
            fw_drives_nmt_all(fw, out, ENDLESS_CANOPEN_NMT_PREOP);
        }
        return;
    }
    if (fw->sup.state == ENDLESS_FW_STATE_FAULT) {
        state_fault(fw, out, r);
    }
    brake_cw(fw, r);
    fw_drives_emit(fw, out, r);
}
