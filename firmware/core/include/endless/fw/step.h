/* The portable control step of endless-fw.
 *
 * endless_fw_step(fw, in, out) is a pure function of its inputs and of the caller-owned state
 * fw: no clock, no socket, no heap, no file, no formatted text. The port (firmware/port/linux/)
 * runs one period as: wake -> receive (drain its sockets) -> endless_fw_sync and send its
 * SYNC frames at once (the top of the cycle: the drives apply the RPDOs of the last step at
 * this SYNC) -> endless_fw_step with the monotonic time, the frames received, the operator's
 * commands and its overrun count -> send out->tx in order (per bus: heartbeat, NMT and SDO,
 * then the RPDOs that the next cycle's SYNC applies) -> publish out->telemetry (decimated)
 * and every out->events[] entry (their text: endless_fw_event_text, endless/protocol/events.h).
 * This one-cycle pipeline keeps the computation out of the SYNC's jitter and adds one period
 * to the command path (docs/can-protocol.md, "The cycle").
 *
 * The step is four parts, each with its header and state inside endless_fw_t:
 *   drives      (drives.h)      the CiA 402 master of every drive
 *   motion      (motion.h)      plans, pre-check, IK -> forces -> lengths, FK tracking
 *   monitors    (monitors.h)    pure verdicts
 *   supervisor  (supervisor.h)  the state machine: the states and what each does
 * One cycle: received frames -> drives; monitors; operator commands; the supervisor's state
 * (which asks motion for this cycle's lengths and forces) -> per-drive decisions -> drives
 * emit RPDOs (their SYNC is due at the next top); telemetry.
 *
 * Every RPDO passes through endless_fw_winch_rpdo (winch.h): no non-finite or out-of-range
 * value is ever sent. */
#ifndef ENDLESS_FW_STEP_H
#define ENDLESS_FW_STEP_H

#include <stddef.h>
#include <stdint.h>

#include "endless/config.h"
#include "endless/forces.h"
#include "endless/fw/drives.h"
#include "endless/fw/fk.h"
#include "endless/fw/monitors.h"
#include "endless/fw/motion.h"
#include "endless/fw/supervisor.h"
#include "endless/fw/traj.h"
#include "endless/fw/winch.h"
#include "endless/image.h"
#include "endless/kinematics.h"
#include "endless/protocol/canopen.h"
#include "endless/protocol/events.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* received frames handled per step; more are counted, dropped */
#define ENDLESS_FW_MAX_RX 256
/* frames one step may emit (all buses) */
#define ENDLESS_FW_MAX_TX 96
/* events one step may emit; more are counted in events_dropped */
#define ENDLESS_FW_MAX_EVENTS 16
#define ENDLESS_FW_TEXT_LEN 160 /* a buffer for endless_fw_event_text, including the NUL */

/* Decoded CiA 402 state of a drive (telemetry drive_state): the values of
 * endless_cia402_state_t (canopen.h). */
typedef endless_cia402_state_t endless_fw_drive_state_t;

/* ---- inputs and outputs ------------------------------------------------------------------ */

/* A frame with the index of its bus (into endless_image_t.buses). */
typedef struct {
    uint8_t bus;
    endless_can_frame_t frame;
    /* received frames: monotonic time [us] (the clock of now_us) at which the port received
     * it, e.g. from the kernel's receive timestamp; 0 = not stamped (taken as now_us). The
     * heartbeat consumer uses it. Ignored in frames to send. */
    uint64_t rx_us;
} endless_fw_frame_t;

/* endless_fw_input_t.commands (bit set) */
#define ENDLESS_FW_CMD_START 0x1u       /* READY: check and run the trajectory */
#define ENDLESS_FW_CMD_STOP 0x2u        /* RUNNING: slow down and hold (STOPPING -> READY) */
#define ENDLESS_FW_CMD_FAULT_RESET 0x4u /* FAULT: fault reset, re-enable, resume */
#define ENDLESS_FW_CMD_QUIT 0x8u        /* any state: stop, shut the drives down, STOPPED */

typedef struct {
    uint64_t now_us;              /* monotonic time [us]; must not decrease */
    const endless_fw_frame_t *rx; /* frames received since the last step, in order */
    uint32_t n_rx;
    uint32_t commands; /* ENDLESS_FW_CMD_* */
    uint64_t overruns; /* the port's overrun count since start (cumulative) */
} endless_fw_input_t;

/* Telemetry snapshot (mirrors common/lcmtypes/endless_telemetry_t.lcm; the port adds
 * utime, decimation, wake latency, compute time and ENOBUFS counts, which are its own).
 * Arrays hold n_cables meaningful entries, the rest zero. */
typedef struct {
    int64_t cycle;
    int8_t state; /* endless_fw_state_t */
    int8_t n_cables;
    int8_t n_buses;
    double t_traj_s; /* time along the trajectory [s] */
    double position_cmd_m[3];
    double rpy_cmd_rad[3];    /* yaw unwrapped */
    double position_est_m[3]; /* forward kinematics of the measured lengths */
    double rpy_est_rad[3];
    double tracking_error_m; /* |p_cmd - p_est| + b_max * angle(R_cmd^T R_est)
                                + the FK residual max_i |l_i(p_est) - l_meas_i| */
    float length_cmd_m[ENDLESS_MAX_CABLES];
    float length_meas_m[ENDLESS_MAX_CABLES];
    float cable_speed_mps[ENDLESS_MAX_CABLES]; /* commanded */
    float force_n[ENDLESS_MAX_CABLES];         /* nearest feasible forces of the commanded pose */
    int8_t fd_iterations; /* their Newton steps (warm-started from the last cycle) */
    float f_min_n;        /* smallest f_min of the model [N] */
    float f_max_n;        /* largest f_max of the model [N] */
    int32_t target_pos_cnt[ENDLESS_MAX_CABLES];         /* 0x607A sent */
    int32_t actual_pos_cnt[ENDLESS_MAX_CABLES];         /* 0x6064 received */
    int16_t torque_offset_permille[ENDLESS_MAX_CABLES]; /* 0x60B2 sent */
    int16_t torque_actual_permille[ENDLESS_MAX_CABLES]; /* 0x6077 received */
    uint16_t statusword[ENDLESS_MAX_CABLES];            /* 0x6041 received */
    int8_t drive_state[ENDLESS_MAX_CABLES];             /* endless_fw_drive_state_t */
    int32_t period_us;                                  /* nominal period */
    int64_t overruns;                                   /* as passed in */
    int64_t can_tx_frames; /* frames emitted by the step since init, all buses */
    int64_t can_rx_frames; /* frames passed in since init (error frames included) */
    int64_t can_error_frames;
} endless_fw_telemetry_t;

typedef struct {
    endless_fw_frame_t tx[ENDLESS_FW_MAX_TX]; /* to send in this order */
    uint32_t n_tx;
    endless_fw_event_t events[ENDLESS_FW_MAX_EVENTS];
    uint32_t n_events;
    uint32_t events_dropped;
    endless_fw_telemetry_t telemetry;
    uint8_t done; /* 1 in STOPPED: the port may exit */
    /* bit b: bus b went bus-off in this step; the port asks its controller for a restart
     * (SocketCAN: IFLA_CAN_RESTART). The bus is back at its CAN_ERR_RESTARTED error frame:
     * its drives are probed again at the fault reset (docs/safety.md) */
    uint32_t bus_restart;
} endless_fw_output_t;

/* ---- parameters -------------------------------------------------------------------------- */

/* Run parameters (the image holds the robot; these are the run's). */
typedef struct {
    double rate_hz;                   /* 0: the image's control.rate_hz */
    uint32_t fd_data_bitrate;         /* CAN FD data phase [bit/s] of every FD bus whose image
                                         entry has none; 0: the nominal bit rate */
    uint16_t heartbeat_producer_ms;   /* written to 0x1017; 0: heartbeat_timeout_ms / 2 (>= 1);
                                         also the period of the master's own heartbeat */
    uint8_t master_node;              /* the master's node id (heartbeat 0x700 + id, consumed
                                         through 0x1016 by every drive); 0: 127 */
    uint32_t boot_timeout_ms;         /* INIT/PREOP: heartbeats, SDO answers, operational (5000) */
    uint32_t sdo_timeout_ms;          /* per SDO write; one retry, then fault (100) */
    uint32_t enable_timeout_ms;       /* per CiA 402 transition (1000) */
    double approach_speed_mps;        /* approach: platform speed (0.05) */
    double approach_rate_rad_s;       /* approach: angular rate (0.2) */
    double stop_time_s;               /* STOPPING: time to slow the trajectory to zero (0.5) */
    uint32_t error_frames_max;        /* error-frame storm: more than this ... (10) */
    uint32_t error_window_ms;         /* ... within this window on one bus (1000) */
    uint32_t overruns_max;            /* repeated overruns: this many ... (5) */
    uint32_t overrun_window_cycles;   /* ... within this many cycles; 0: one second (0) */
    double max_plan_s;                /* the longest plan the pre-check covers [s] (3600: 1.8 M
                                         samples at 500 Hz, a few seconds of start-up check) */
    uint32_t check_samples_per_cycle; /* pre-check work per cycle in CHECKING (25: about 55 us
                                         on a 2-core x86 host, 0.4 ms in the HIL VM's virtual
                                         time; 100 overran its 2 ms period: docs/benchmarks.md) */
    uint32_t tpdo_max_age_cycles;     /* stale feedback: an enabled drive whose last TPDO1 is
                                         older than this many cycles is a fault (10) */
    uint32_t
        tracking_delay_cycles; /* the tracking error compares the measured pose with the command
                                  sent this many cycles earlier, 0..ENDLESS_FW_TRACK_DELAY_MAX:
                                  the RPDO of step k is applied at SYNC k + 1 (the top of cycle
                                  k + 1), the drive reports its position at that SYNC, and the
                                  step of cycle k + 2 reads it (2) */
    endless_fw_fk_opts_t fk;   /* forward kinematics (fk.h defaults) */
    uint8_t calibrating;       /* 1: calibration (endless-fw --calibrate): the start-up runs,
                                  then the firmware stays in PREOP with every drive configured
                                  and operational (TPDOs on SYNC), nothing is enabled; see
                                  endless_fw_calibrate (0) */
} endless_fw_params_t;

/* Fill the defaults given above. */
void endless_fw_params_default(endless_fw_params_t *p);

/* ---- bus budget -------------------------------------------------------------------------- */

typedef struct {
    uint8_t n_buses;
    uint8_t drives[ENDLESS_IMAGE_MAX_BUSES];
    double bits_per_s[ENDLESS_IMAGE_MAX_BUSES]; /* classic: worst-case bits per second */
    double load[ENDLESS_IMAGE_MAX_BUSES];       /* fraction of the bus time, worst case */
    int8_t worst_bus;                           /* index of the largest load */
    double limit;                               /* control.bus_load_limit */
} endless_fw_bus_budget_t;

/* The data-phase bit rate of a bus [bit/s]: the image's fd_data_bitrate of the bus (section
 * 8), else fd_data_bps (the run's), else the nominal rate; a classic bus: its nominal rate.
 * 0 for NULL. Frames of an FD bus whose data rate is above the nominal one carry the
 * bit-rate switch (ENDLESS_CAN_FLAG_BRS). O(1); anywhere. */
uint32_t endless_fw_data_bitrate(const endless_image_bus_t *bus, uint32_t fd_data_bps);

/* Worst-case load of every bus at rate_hz: per cycle one RPDO1 and one TPDO1 (8 bytes) per
 * drive on the bus and one SYNC, plus each drive's heartbeat (1 byte) every hb_producer_ms.
 * Classic buses: bits from endless_canopen_frame_bits over the bit rate; FD buses: frame
 * times from endless_canopen_fd_frame_ns with data phase fd_data_bps (0 = nominal).
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, rate <= 0 or not finite, hb 0), ENDLESS_E_BUS
 * (some bus above control.bus_load_limit: out filled, worst_bus names it). Start-up. */
endless_status_t endless_fw_bus_budget(const endless_image_t *img, double rate_hz,
                                       uint16_t hb_producer_ms, uint32_t fd_data_bps,
                                       endless_fw_bus_budget_t *out);

/* ---- the firmware state ------------------------------------------------------------------ */

/* The whole state: the run's configuration and the four parts. */
struct endless_fw {
    const endless_image_t *img;
    endless_fw_params_t params;
    uint8_t m; /* cables (= drives) */
    uint32_t period_us;
    double dt_s;
    uint64_t now_us;
    int64_t cycle; /* steps since init */
    endless_fw_drives_t drives;
    endless_fw_motion_t motion;
    endless_fw_monitors_t mon;
    endless_fw_supervisor_t sup;
};
typedef struct endless_fw endless_fw_t;

/* Initialise fw from a parsed image and run parameters (NULL = defaults). Checks the image's
 * winches and buses (a node used twice on a bus, a bus index out of range), the rate against
 * the interpolation period encodable in 0x60C2 (a period of v * 10^e s, v in 1..255,
 * e in -6..-3), and the bus budget. img must outlive fw. why (may be NULL) receives the
 * reason as an event on failure. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, bad params),
 * ENDLESS_E_RANGE (image values, rate), ENDLESS_E_BUS (bus budget), or the model's status.
 * fw is in state INIT after success. Start-up. */
endless_status_t endless_fw_init(endless_fw_t *fw, const endless_image_t *img,
                                 const endless_fw_params_t *params, endless_fw_event_t *why);

/* Set the trajectory START runs (traj must outlive its use; NULL clears it). Allowed in every
 * state except CHECKING, RUNNING, STOPPING and QUITTING (ENDLESS_E_STATE). Returns ENDLESS_OK,
 * ENDLESS_E_ARG (kind NONE, duration not finite or <= 0), ENDLESS_E_STATE. Start-up or between
 * steps. */
endless_status_t endless_fw_set_trajectory(endless_fw_t *fw, const endless_fw_traj_t *traj);

/* Check a whole trajectory as START will, from the pose `from` (the measured pose; NULL: the
 * trajectory's first sample, no approach): the approach (when |from - first sample| is above
 * the tracking tolerance, or above a quarter of the slowest cable's travel in one period at
 * its speed limit) and every sample at the control period, against the maps
 * (endless_image_check_path), the orientation set, IK and ICF, the cable speed limit
 * (min of control.max_cable_speed_mps and the winch's) and the winch acceleration limit.
 * bad (may be NULL) receives the first bad sample as an ENDLESS_FW_EV_TRAJ_REFUSED event
 * (value = its time [s], text = index, time and reason); *n_samples (may be NULL) the count
 * checked. Returns ENDLESS_OK, ENDLESS_E_RANGE (refused), ENDLESS_E_ARG. Uses fw's
 * pre-check scratch: not in CHECKING (ENDLESS_E_ARG). Start-up (O(samples)). */
endless_status_t endless_fw_check_trajectory(endless_fw_t *fw, const endless_fw_traj_t *traj,
                                             const double from[6], endless_fw_event_t *bad,
                                             uint32_t *n_samples);

/* The same check, calling progress(ctx, done, total) every few thousand samples while it
 * runs (not after the last), so that a port can show how far a long check has come.
 * progress NULL: as endless_fw_check_trajectory. */
typedef void (*endless_fw_check_progress_fn)(void *ctx, uint32_t done, uint32_t total);
endless_status_t endless_fw_check_trajectory_progress(
    endless_fw_t *fw, const endless_fw_traj_t *traj, const double from[6], endless_fw_event_t *bad,
    uint32_t *n_samples, endless_fw_check_progress_fn progress, void *ctx);

/* The last frames before the port exits without another step (the step refused its input,
 * the clock failed): the drive-level fault reaction, a quick stop to every drive that was
 * commanded or has reported (its last target, or its actual position, zero feed-forward),
 * then SYNC on every bus so that synchronous drives take it. Changes no state but the frame
 * counters; out's frames and events are rewritten (no events). Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, no image). */
endless_status_t endless_fw_final_stop(endless_fw_t *fw, endless_fw_output_t *out);

/* The top of a cycle: SYNC on every bus (tx: room for ENDLESS_IMAGE_MAX_BUSES frames) when
 * the last step queued RPDOs or is enabling the drives, else none (*n_tx = 0). The port calls
 * it after its wake and its receive, sends these frames at once, then runs endless_fw_step;
 * so SYNC's jitter is the wake latency alone, and CiA 402 synchronous drives (RPDO
 * transmission type 1) apply at this SYNC the RPDOs the last step sent. Once per step: a
 * second call, or a step without it, sends no SYNC for that cycle. Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, no image). O(buses). */
endless_status_t endless_fw_sync(endless_fw_t *fw, endless_fw_frame_t tx[], uint32_t *n_tx);

/* Calibration (params.calibrating): 1 when every drive is configured, operational and has
 * sent a TPDO1 (its position actual 0x6064 and its identity 0x1018 are known), else 0.
 * Anywhere. */
int endless_fw_calibration_ready(const endless_fw_t *fw);

/* The home counts (the count at zero cable length, the drive profile's home_cnt) that make
 * the drives' present positions the cable lengths of pose [m, rad] (x, y, z, roll, pitch,
 * yaw): home_cnt[i] = actual - pos_sign * round(l_i * counts_per_m), l_i the length the
 * firmware commands there before its first force (the IK, pulley-aware with image section 11,
 * unstretched at f_min with an EA). Refused: a pose whose IK fails or is not finite
 * (ENDLESS_FW_EV_IK / _NONFINITE), a length outside [0, the winch's longest], a home count beyond
 * +-2^30 or one whose range does not fit 32-bit counts, a present position outside the software
 * position limits (0x607D) that home count gives (ENDLESS_FW_EV_INIT_REFUSED, detail
 * INIT_CALIBRATION, value = the home count). Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, pose not
 * finite), ENDLESS_E_STATE (not endless_fw_calibration_ready), ENDLESS_E_RANGE (refused: why, may
 * be NULL, says which cable); home_cnt untouched on error. Uses the pre-check's IK scratch.
 * Start-up (O(m)). */
endless_status_t endless_fw_calibrate(endless_fw_t *fw, const double pose[6], int32_t home_cnt[],
                                      endless_fw_event_t *why);

/* One control cycle. out is fully rewritten (frames, events, telemetry). Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, rx NULL with n_rx > 0, time going backwards: nothing is sent).
 * A fault is not an error of the call: it is an event and the FAULT state.
 * Control loop: bounded by ENDLESS_FW_MAX_RX frames, m drives, one IK + ICF, FK
 * (params.fk.max_iter iterations) and params.check_samples_per_cycle pre-check samples. */
endless_status_t endless_fw_step(endless_fw_t *fw, const endless_fw_input_t *in,
                                 endless_fw_output_t *out);

#ifdef __cplusplus
}
#endif

#endif
