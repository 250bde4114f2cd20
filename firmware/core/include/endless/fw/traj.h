/* Trajectories of the firmware: a hold, a full yaw turn at a position, and waypoints from a
 * CSV text, all sampled as poses (x, y, z [m], roll, pitch, yaw [rad], world frame, yaw
 * unwrapped) at any time t in [0, duration].
 *
 * Storage is the caller's: a CSV trajectory points at an array of waypoints the caller owns
 * (endless_fw_traj_parse_csv fills it from a text buffer the port read from a file). No heap,
 * no OS calls. Limits (maps, orientation set, cable speed and acceleration) are not checked
 * here but by the pre-check of the control step (step.h), on the samples the loop will send. */
#ifndef ENDLESS_FW_TRAJ_H
#define ENDLESS_FW_TRAJ_H

#include <stddef.h>
#include <stdint.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One waypoint: time [s] and pose x, y, z [m], roll, pitch, yaw [rad]. */
typedef struct {
    double t_s;
    double pose[6];
} endless_fw_waypoint_t;

typedef enum {
    ENDLESS_FW_TRAJ_NONE = 0,
    ENDLESS_FW_TRAJ_HOLD,     /* pose0 for duration_s */
    ENDLESS_FW_TRAJ_YAW_TURN, /* pose0, yaw += 2 pi turns s(t / duration), s quintic 0 -> 1 */
    ENDLESS_FW_TRAJ_CSV       /* waypoints, cubic Hermite (C1) between them, zero end speeds */
} endless_fw_traj_kind_t;

typedef struct {
    endless_fw_traj_kind_t kind;
    double duration_s;
    double pose0[6];                 /* HOLD, YAW_TURN */
    double turns;                    /* YAW_TURN, may be negative */
    const endless_fw_waypoint_t *wp; /* CSV: caller storage, t_s shifted so wp[0].t_s = 0 */
    uint32_t n_wp;
    /* CSV: bit k (0 roll, 1 pitch, 2 yaw) set when the header gave that angle in degrees
     * (the poses are radians; a port prints the angle back in the user's unit) */
    uint8_t angle_deg;
} endless_fw_traj_t;

/* Hold pose for duration_s (> 0). Returns ENDLESS_OK, ENDLESS_E_ARG (NULL),
 * ENDLESS_E_NONFINITE, ENDLESS_E_RANGE (duration <= 0). Start-up. */
endless_status_t endless_fw_traj_hold(const double pose[6], double duration_s,
                                      endless_fw_traj_t *out);

/* A yaw turn of `turns` full turns (non-zero, |turns| <= 1000) about the platform's z at pose
 * in duration_s (> 0), with a quintic time profile (zero speed and acceleration at both
 * ends). Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_NONFINITE, ENDLESS_E_RANGE. Start-up. */
endless_status_t endless_fw_traj_yaw_turn(const double pose[6], double duration_s, double turns,
                                          endless_fw_traj_t *out);

/* Why a CSV text was refused: 1-based line and column of the offending character/field and
 * what was wrong there (a person reads "line L, column C: text"). */
typedef struct {
    uint32_t line;
    uint32_t column;
    char text[80];
} endless_fw_csv_error_t;

/* Parse a CSV trajectory: one waypoint per line "t,x,y,z,roll,pitch,yaw" (s, m, rad),
 * separated by commas (spaces/tabs around fields allowed); blank lines and lines starting
 * with '#' are skipped; the first non-blank line may be a header whose first field starts
 * with a letter. The header's roll, pitch and yaw fields may name their unit, "deg" or "rad",
 * after '_' or ' ' or in [] or () (yaw_deg, "yaw [deg]"; no unit: rad); any other unit
 * there is refused at its column. Times strictly increasing, at least 2 waypoints, at most cap; the
 * times are shifted so that the first is 0. text need not be NUL-terminated (len bytes are read; a
 * NUL ends it early). On success out->kind = CSV, out->wp = wp. Returns ENDLESS_OK, ENDLESS_E_ARG
 * (NULL), ENDLESS_E_RANGE (syntax, count, times: err says line, column and what),
 * ENDLESS_E_NONFINITE (nan/inf field). out untouched on error; wp may be partly written.
 * Start-up; O(len). */
endless_status_t endless_fw_traj_parse_csv(const char *text, size_t len, endless_fw_waypoint_t *wp,
                                           uint32_t cap, endless_fw_traj_t *out,
                                           endless_fw_csv_error_t *err);

/* Pose at time t_s (clamped to [0, duration]). Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, kind
 * NONE, CSV without waypoints), ENDLESS_E_NONFINITE (t_s, or a non-finite result).
 * Control loop: O(log n_wp). */
endless_status_t endless_fw_traj_sample(const endless_fw_traj_t *traj, double t_s, double pose[6]);

/* Upper bounds of the trajectory's speeds over its whole duration, from its definition (not
 * from samples): *lin_mps >= |dp/dt| and *ang_rad_s >= |droll/dt| + |dpitch/dt| + |dyaw/dt|,
 * which bounds the platform's angular speed. Hold: 0, 0. Yaw turn: the quintic's peak rate
 * 15/8 * 2 pi |turns| / duration. CSV: per segment and axis the maximum of the Hermite
 * derivative (a quadratic in the segment's parameter: its ends and its vertex); the linear
 * bound is the root of the sum of the squared per-axis maxima. Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, kind NONE, CSV without waypoints), ENDLESS_E_NONFINITE. O(n_wp). */
endless_status_t endless_fw_traj_rate_bound(const endless_fw_traj_t *traj, double *lin_mps,
                                            double *ang_rad_s);

/* A straight approach from pose `from` to pose `to`: position and roll/pitch/yaw interpolated
 * with a quintic profile; duration = max(|dp| / speed_mps, |drpy|_inf / rate_rad_s) * 15/8
 * (the quintic's peak speed is 15/8 of the mean), at least min_s. Returns ENDLESS_OK,
 * ENDLESS_E_ARG, ENDLESS_E_NONFINITE, ENDLESS_E_RANGE (speed or rate <= 0). */
typedef struct {
    double from[6];
    double to[6];
    double duration_s;
} endless_fw_approach_t;

endless_status_t endless_fw_approach_make(const double from[6], const double to[6],
                                          double speed_mps, double rate_rad_s, double min_s,
                                          endless_fw_approach_t *out);
/* Pose of an approach at t_s (clamped). Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_NONFINITE. */
endless_status_t endless_fw_approach_sample(const endless_fw_approach_t *a, double t_s,
                                            double pose[6]);

#ifdef __cplusplus
}
#endif

#endif
