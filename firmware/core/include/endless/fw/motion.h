/* The motion part of the control step: plans, the pre-check, time scaling, and per cycle
 * IK -> force distribution -> cable lengths and feed-forward forces, with forward kinematics
 * of the measured lengths for the tracking error.
 *
 * A plan is an optional approach (a quintic from the measured pose to the trajectory, when
 * it starts away from it) followed by the trajectory from t_resume_s, whose time rate ramps
 * from 0 to 1 when it resumes. The pre-check samples a whole plan at the control period
 * against the maps, the orientation set, IK, the winch range, cable speed and acceleration
 * and the force distribution, a bounded number of samples per cycle. The functions that
 * use the image and the drives take the whole endless_fw_t (firmware/core/src/fw_internal.h);
 * this header holds the part's state. Portable C, no heap. */
#ifndef ENDLESS_FW_MOTION_H
#define ENDLESS_FW_MOTION_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/forces.h"
#include "endless/fw/real.h"
#include "endless/fw/traj.h"
#include "endless/kinematics.h"
#include "endless/model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_FW_CHECK_CHUNK 64    /* samples of one endless_image_check_path call */
#define ENDLESS_FW_TRACK_DELAY_MAX 8 /* largest params.tracking_delay_cycles */

/* The pre-check in progress (samples of a plan: approach then trajectory). */
typedef struct {
    uint32_t index; /* next sample */
    uint32_t n;     /* samples in total */
    double len_prev[ENDLESS_MAX_CABLES];
    double speed_prev[ENDLESS_MAX_CABLES];
} endless_fw_check_t;

/* What runs: an optional approach, then the trajectory from t_resume_s. */
typedef struct {
    uint8_t has_approach;
    endless_fw_approach_t approach;
    double t_resume_s; /* trajectory time where the plan joins it */
    double ramp_s;     /* > 0 when resuming: the trajectory's time rate ramps 0 -> 1 in ramp_s */
    double duration_s; /* approach + (trajectory duration - t_resume_s) */
} endless_fw_plan_t;

/* The coordinated stop: from the last pose sent, its velocity ramps linearly to zero in
 * duration_s, then the pose holds (docs/safety.md). */
typedef struct {
    double pose_last[6]; /* the pose of the last RPDOs sent from a plan or hold */
    double pose_prev[6]; /* ... of the cycle before */
    uint8_t n_sent;      /* poses sent since the last (re)start, saturating at 2 */
    double pose[6];      /* the stop's pose now */
    double vel[6];       /* its initial velocity [per s] */
    double duration_s;   /* from the initial cable speeds at half the winch accelerations */
    double t_s;          /* time since the stop began */
} endless_fw_stop_t;

typedef struct {
    endless_fw_model_t model;   /* the image's model in the step's format (real.h) */
    endless_fw_data_t data;     /* IK + force distribution of the commanded pose */
    endless_fw_data_t fk_data;  /* forward kinematics */
    endless_fw_data_t chk_data; /* pre-check */
    endless_fw_fd_opts_t fd_opts;
    endless_fw_fd_warm_t fd_warm;  /* the nearest forces' warm start along the commanded poses */
    endless_fw_fd_warm_t chk_warm; /* ... along the pre-check's samples */
    uint8_t fd_iterations;         /* Newton steps of the last commanded pose's forces */
    endless_fw_real_t wrench[6];   /* the image's applied wrench */
    double b_norm_m[ENDLESS_MAX_CABLES];      /* |b_i|, the platform anchors' distances [m] */
    double b_max_m;                           /* largest |b_i| (tracking error of orientation) */
    double max_speed_mps[ENDLESS_MAX_CABLES]; /* min(control limit, winch limit) */

    const endless_fw_traj_t *traj;
    endless_fw_plan_t plan;
    endless_fw_check_t check;
    uint8_t resume_valid; /* a trajectory was interrupted at resume_t_s (plan data:
                             the supervisor's guard after a fault reset) */
    double resume_t_s;
    double t_plan_s;   /* time along the plan */
    double time_scale; /* 1 while running, ramps to 0 in STOPPING / QUITTING */

    double pose_cmd[6];                                  /* commanded pose */
    double pose_hold[6];                                 /* READY / STOPPING hold pose */
    double pose_est[6];                                  /* FK estimate (warm start) */
    double pose_sent[ENDLESS_FW_TRACK_DELAY_MAX + 1][6]; /* ring of the last commands sent */
    uint32_t pose_sent_head;                             /* next slot */
    uint32_t pose_sent_n; /* valid entries, 0 after every (re)start of motion */
    uint8_t est_valid;
    double fk_residual_m; /* residual of the last estimate (0 when converged) */
    double len_cmd[ENDLESS_MAX_CABLES];
    double len_prev[ENDLESS_MAX_CABLES];
    uint8_t len_prev_valid;
    double speed_cmd[ENDLESS_MAX_CABLES];
    double force[ENDLESS_MAX_CABLES];
    uint8_t force_valid;
    uint8_t elastic; /* some cable has an EA (image section 11): lengths are unstretched */
    /* the force the commanded (unstretched) lengths were computed for, which FK stretches the
     * measured lengths by: f_min before the first command (the tension assumed at power-up),
     * then the planned force, blended from the old one by the settling's smoothstep */
    double stretch_force[ENDLESS_MAX_CABLES];
    double stretch_from[ENDLESS_MAX_CABLES];
    double settle_w; /* the settling's smoothstep weight of this cycle's command */
    double tracking_error_m;
    double t_traj_s;
    endless_fw_stop_t stop;
    /* after enable: from the measured pose to the hold pose (the measured pose with its
     * orientation brought into the set) with cable speeds at most half the limit */
    uint8_t settling;
    double settle_from[6];
    double settle_t_s;
    double settle_T_s;
} endless_fw_motion_t;

/* Trajectory time along a plan at plan time t_s (after the approach; a resumed trajectory
 * ramps its time rate from 0 to 1 in ramp_s: tau = t^2 / 2T, then t - T/2). */
double endless_fw_plan_traj_time(const endless_fw_plan_t *plan, double t_s);

/* Pose of the plan at plan time t_s and the trajectory time there. Returns the status of
 * the approach or trajectory sample. */
endless_status_t endless_fw_plan_sample(const endless_fw_plan_t *plan,
                                        const endless_fw_traj_t *traj, double t_s, double pose[6],
                                        double *t_traj_s);

#ifdef __cplusplus
}
#endif

#endif
