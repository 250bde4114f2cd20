/* Private to firmware/core: the functions the four parts of the step call across parts.
 * They take the whole endless_fw_t because each part reads the run's configuration (image,
 * parameters, period) and the other parts' state; each writes only its own part, except
 * the supervisor, which owns the state and the fault. */
#ifndef ENDLESS_FW_INTERNAL_H
#define ENDLESS_FW_INTERNAL_H

#include "endless/fw/step.h"

/* ---- events and frames (supervisor.c) ---- */

/* Append event v (cycle and state filled in here); counted in events_dropped when full. */
void fw_push_event(endless_fw_t *fw, endless_fw_output_t *out, const endless_fw_event_t *v);
/* The state change to s, with its event (nothing when s is the state). */
void fw_set_state(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_state_t s);
/* The one way into FAULT: verdict v becomes the event naming the cause; ignored in FAULT
 * and STOPPED (the first fault of a run counts until reset). */
void fw_fault(endless_fw_t *fw, endless_fw_output_t *out, const endless_fw_event_t *v);
/* Frame f on bus into out->tx. */
void fw_tx(endless_fw_t *fw, endless_fw_output_t *out, uint8_t bus, const endless_can_frame_t *f);

/* The supervisor's part of one cycle: operator commands, the state's work, the per-drive
 * decisions into r, and the frames (RPDOs + SYNC, or NMT on entering STOPPED). */
void fw_supervise(endless_fw_t *fw, endless_fw_output_t *out, uint32_t cmd,
                  endless_fw_rpdo_plan_t r[]);

/* ---- drives.c ---- */

endless_status_t fw_drives_init(endless_fw_t *fw, endless_fw_event_t *why);
void fw_drives_receive(endless_fw_t *fw, const endless_fw_frame_t *rx, endless_fw_output_t *out);
/* The probe of every drive before anything is reset (statusword by SDO; NMT reset
 * communication only for a drive that is not powered); 1 when every drive is through. */
int fw_drives_probe(endless_fw_t *fw, endless_fw_output_t *out);
/* The start-up SDO transfers and NMT start; 1 when every drive is configured and operational. */
int fw_drives_preop(endless_fw_t *fw, endless_fw_output_t *out);
/* The master's own heartbeat (0x700 + master node) on every bus when it is due. */
void fw_drives_master_heartbeat(endless_fw_t *fw, endless_fw_output_t *out);
/* The drives' own stop objects (0x605A, 0x6007, 0x6085) for drive i: the one place. */
typedef struct {
    int16_t quick_stop_option;
    int16_t abort_connection;
    uint32_t quick_stop_decel_cnt_s2;
} endless_fw_stop_objects_t;
void fw_drives_stop_objects(const endless_fw_t *fw, uint8_t i, endless_fw_stop_objects_t *o);
/* NMT cmd to all nodes on every bus. */
void fw_drives_nmt_all(endless_fw_t *fw, endless_fw_output_t *out, uint8_t cmd);
/* The fault reaction of every drive into r. */
void fw_drives_fault_reaction(const endless_fw_t *fw, endless_fw_rpdo_plan_t r[]);
/* The RPDOs of r through the gate; the SYNC that applies them is due at the next top. */
void fw_drives_emit(endless_fw_t *fw, endless_fw_output_t *out, endless_fw_rpdo_plan_t r[]);
/* SYNC on every bus into tx (n_buses frames), with the bus's bit-rate switch; returns the count. */
uint32_t fw_drives_sync_frames(const endless_fw_t *fw, endless_fw_frame_t tx[]);

/* ---- motion.c: helpers shared with plan.c ---- */

int fw_finite6(const double p[6]);
/* |p_a - p_b| + b_max * angle(R_a^T R_b) */
double fw_pose_distance(const endless_fw_t *fw, const double a[6], const double b[6]);
/* roll/pitch/yaw inside the image's orientation set; axis = the first outside */
int fw_orientation_ok(const endless_image_t *img, const double pose[6], int *axis);
/* the nearest pose whose roll/pitch/yaw lie in the set */
void fw_clamp_orientation(const endless_image_t *img, double pose[6]);
/* IK at x, y, z, roll, pitch, yaw in the step's format */
endless_status_t fw_ik6(const endless_fw_t *fw, endless_fw_data_t *data, const double p[6]);
/* The elastic cable (image section 11, docs/cable-model.md): the unstretched length the winch
 * commands for the geometric length l at the planned force f, l0 = l / (1 + f / EA) (never
 * longer than l), and its inverse l = l0 (1 + f / EA); without an EA both return the length. */
double fw_unstretched(const endless_fw_t *fw, uint8_t i, double l, double f);
double fw_stretched(const endless_fw_t *fw, uint8_t i, double l0, double f);

/* ---- motion.c and plan.c ---- */

endless_status_t fw_motion_init(endless_fw_t *fw, endless_fw_event_t *why);
/* IK, forces and the monitors at motion.pose_cmd: len_cmd, speed_cmd, force; 0 on fault. */
int fw_motion_control(endless_fw_t *fw, endless_fw_output_t *out);
/* FK of the measured lengths into pose_est (strict: the first estimate); 0 on fault. */
int fw_motion_estimate(endless_fw_t *fw, endless_fw_output_t *out, uint8_t max_iter, int strict);
/* The plan from the measured pose to the trajectory at t_resume_s; 1 when its pre-check
 * may begin (the check is reset), 0 when it cannot be planned (event emitted). */
int fw_motion_start_plan(endless_fw_t *fw, endless_fw_output_t *out, double t_resume_s);
/* Pre-check up to max samples: 0 more remain, 1 all passed, -1 refused (bad filled). */
int fw_motion_check_run(endless_fw_t *fw, uint32_t max, endless_fw_event_t *bad);
/* Records the pose whose RPDOs this cycle sends (the coordinated stop starts from it). */
void fw_motion_sent(endless_fw_t *fw);
/* Begins a coordinated stop from the last poses sent; 0 when there is none to stop from. */
int fw_motion_stop_begin(endless_fw_t *fw);
/* One cycle of the coordinated stop: its pose, IK, speed check, forces into len_cmd / force;
 * 0 when it cannot be commanded (why filled: the verdict that leaves only a quick stop). */
int fw_motion_stop_cycle(endless_fw_t *fw, endless_fw_event_t *why);
/* READY / CHECKING: pose_cmd = the hold pose, or this cycle's pose of the settling toward it. */
void fw_motion_hold_pose(endless_fw_t *fw);
/* The hold pose from a fresh strict estimate (first estimate seeded); 0 on fault. */
int fw_motion_hold_measured(endless_fw_t *fw, endless_fw_output_t *out);

#endif
