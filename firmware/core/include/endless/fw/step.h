/* The portable control step of endless-fw.
 *
 * endless_fw_step(fw, in, out) is a pure function of its inputs and of the caller-owned state
 * fw: no clock, no socket, no heap, no file. The port (firmware/port/linux/) calls it once
 * per period with the monotonic time, the frames received since the last call, the
 * operator's commands and its overrun count, then sends out->tx in order (per bus: NMT and
 * SDO first, then the RPDOs, then SYNC), publishes out->telemetry (decimated) and every
 * out->events[] entry.
 *
 * Firmware states (ENDLESS_FW_STATE_*, docs/telemetry.md "Event codes and states"):
 *   INIT     NMT reset communication on every bus, then waiting for every drive's
 *            heartbeat (its boot-up message)
 *   PREOP    expedited SDO writes to each drive: 0x6060 = 8 (CSP), 0x1017 heartbeat
 *            producer time, 0x60C2 interpolation period; then NMT start, wait operational
 *   ENABLING controlword shutdown -> switch on -> enable operation per drive (statusword
 *            masks 0x4F / 0x6F), targets = the drives' actual positions; fault reset
 *            (0x0080 rising edge) for a drive that reports FAULT
 *   READY    every drive enabled, holding the pose estimated from the measured lengths;
 *            START checks the trajectory (a few samples per cycle, see params) and runs it
 *   RUNNING  trajectory sample -> IK -> ICF -> monitors -> RPDOs + SYNC
 *   STOPPING STOP/QUIT: the trajectory time slows to zero in params.stop_time_s, then holds;
 *            QUIT then shuts the drives down (controlword shutdown, NMT pre-operational)
 *   STOPPED  after QUIT: nothing more is sent; out->done = 1
 *   FAULT    any monitor: quick stop on every drive, an event naming the cause; FAULT_RESET
 *            -> ENABLING again -> READY, and an interrupted trajectory resumes from where it
 *            stopped after a checked approach from the measured pose.
 *
 * Every RPDO passes through endless_fw_winch_rpdo (winch.h): no non-finite or out-of-range
 * value is ever sent. */
#ifndef ENDLESS_FW_STEP_H
#define ENDLESS_FW_STEP_H

#include <stddef.h>
#include <stdint.h>

#include "endless/config.h"
#include "endless/forces.h"
#include "endless/protocol/canopen.h"
#include "endless/fw/fk.h"
#include "endless/fw/traj.h"
#include "endless/fw/winch.h"
#include "endless/image.h"
#include "endless/kinematics.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_FW_MAX_RX 256    /* received frames handled per step; more are counted, dropped */
#define ENDLESS_FW_MAX_TX 96     /* frames one step may emit (all buses) */
#define ENDLESS_FW_MAX_EVENTS 16 /* events one step may emit; more are counted in events_dropped */
#define ENDLESS_FW_TEXT_LEN 96   /* event text, including the NUL */
#define ENDLESS_FW_CHECK_CHUNK 64 /* samples of one endless_image_check_path call */
#define ENDLESS_FW_TRACK_DELAY_MAX 8 /* largest params.tracking_delay_cycles */

/* ---- states ------------------------------------------------------------------------------ */

typedef enum {
    ENDLESS_FW_STATE_INIT = 0,
    ENDLESS_FW_STATE_PREOP = 1,
    ENDLESS_FW_STATE_ENABLING = 2,
    ENDLESS_FW_STATE_READY = 3,
    ENDLESS_FW_STATE_RUNNING = 4,
    ENDLESS_FW_STATE_STOPPING = 5,
    ENDLESS_FW_STATE_STOPPED = 6,
    ENDLESS_FW_STATE_FAULT = 7
} endless_fw_state_t;

/* Decoded CiA 402 state of a drive (telemetry drive_state): the values of
 * endless_cia402_state_t (canopen.h). */
typedef endless_cia402_state_t endless_fw_drive_state_t;

/* Short name of a state ("RUNNING", ...); never NULL. */
const char *endless_fw_state_str(endless_fw_state_t state);

/* ---- events ------------------------------------------------------------------------------ */

typedef enum {
    ENDLESS_FW_SEV_INFO = 0,
    ENDLESS_FW_SEV_WARNING = 1,
    ENDLESS_FW_SEV_FAULT = 2
} endless_fw_severity_t;

/* Event codes. value/limit units per code (docs/telemetry.md). Codes >= 100 are faults:
 * their reaction is quick stop on every drive and the FAULT state. */
typedef enum {
    ENDLESS_FW_EV_STATE = 1,            /* info: state change; value = previous state */
    ENDLESS_FW_EV_DRIVE_SEEN = 2,       /* info: first heartbeat of a drive; value = its state byte */
    ENDLESS_FW_EV_DRIVE_CONFIGURED = 3, /* info: the start-up SDO writes of a drive were confirmed */
    ENDLESS_FW_EV_TRAJ_ACCEPTED = 4,    /* info: pre-check passed; value = samples, limit = duration [s] */
    ENDLESS_FW_EV_TRAJ_DONE = 5,        /* info: the trajectory's end was reached; value = t [s] */
    ENDLESS_FW_EV_APPROACH = 6,         /* info: approach prepended; value = distance [m], limit = tolerance [m] */
    ENDLESS_FW_EV_FAULT_RESET = 7,      /* info: fault reset commanded */
    ENDLESS_FW_EV_TRAJ_REFUSED = 20,    /* warning: pre-check failed; value = sample time [s],
                                           limit = the limit, text = index, time and reason */
    ENDLESS_FW_EV_COMMAND_IGNORED = 21, /* warning: a command not valid in the state; value = command bit */
    ENDLESS_FW_EV_TORQUE_SATURATED = 22,/* warning: a torque offset hit +-1000 per mille; value = force [N],
                                           limit = force of 1000 per mille [N] (once per cable until it clears) */
    ENDLESS_FW_EV_RX_DROPPED = 23,      /* warning: more than ENDLESS_FW_MAX_RX frames in one step; value = dropped */
    ENDLESS_FW_EV_EMCY_CLEARED = 24,    /* info: EMCY with error code 0 (error reset) */

    ENDLESS_FW_EV_FORCES_INFEASIBLE = 100, /* ICF found no distribution; value = fd reason */
    ENDLESS_FW_EV_NONFINITE = 101,         /* a NaN/inf pose, length or force; value = 0 */
    ENDLESS_FW_EV_OUTSIDE_MAPS = 102,      /* commanded pose outside the maps or the orientation set;
                                              value = image_pos verdict, or the angle [rad]
                                              outside the set */
    ENDLESS_FW_EV_CABLE_SPEED = 103,       /* value = |cable speed| [m/s], limit [m/s] */
    ENDLESS_FW_EV_TRACKING = 104,          /* value = tracking error [m], limit = tolerance [m] */
    ENDLESS_FW_EV_DRIVE_FAULT = 105,       /* statusword reports FAULT / fault reaction; value = statusword */
    ENDLESS_FW_EV_EMCY = 106,              /* EMCY received; value = error code, limit = error register */
    ENDLESS_FW_EV_HEARTBEAT_TIMEOUT = 107, /* value = time since last heartbeat [ms], limit = timeout [ms] */
    ENDLESS_FW_EV_BUS_OFF = 108,           /* error frame with the bus-off class; value = error class bits */
    ENDLESS_FW_EV_ERROR_FRAMES = 109,      /* error-frame storm; value = frames in the window, limit = max */
    ENDLESS_FW_EV_OVERRUNS = 110,          /* repeated overruns; value = overruns in the window, limit = max */
    ENDLESS_FW_EV_SDO = 111,               /* SDO abort or no answer; value = abort code (0: timeout),
                                              limit = object index */
    ENDLESS_FW_EV_DRIVE_STATE = 112,       /* a drive left operation enabled or its NMT state changed;
                                              value = CiA 402 state or heartbeat state */
    ENDLESS_FW_EV_ENABLE_TIMEOUT = 113,    /* a drive did not reach the next CiA 402 state in time;
                                              value = its state, limit = timeout [ms] */
    ENDLESS_FW_EV_BOOT_TIMEOUT = 114,      /* no heartbeat / not operational in time; limit = timeout [ms] */
    ENDLESS_FW_EV_RPDO_REFUSED = 115,      /* the RPDO gate refused a value; value = the value */
    ENDLESS_FW_EV_FK = 116,                /* forward kinematics failed; value = residual [m] */
    ENDLESS_FW_EV_IK = 117                 /* inverse kinematics failed (singular pose) */
} endless_fw_event_code_t;

/* One event (mirrors common/lcmtypes/endless_event_t.lcm without utime, which the port sets). */
typedef struct {
    int64_t cycle;
    int16_t code;     /* endless_fw_event_code_t */
    int8_t severity;  /* endless_fw_severity_t */
    int8_t state;     /* firmware state after the event */
    int16_t cable;    /* cable index 0.., or -1 */
    int8_t bus;       /* bus index, or -1 */
    int8_t node;      /* CANopen node id, or -1 */
    double value;
    double limit;
    char text[ENDLESS_FW_TEXT_LEN]; /* one human line naming the cause, NUL-terminated */
} endless_fw_event_t;

/* Short name of an event code ("tracking error", ...); never NULL. */
const char *endless_fw_event_str(endless_fw_event_code_t code);

/* ---- inputs and outputs ------------------------------------------------------------------ */

/* A frame with the index of its bus (into endless_image_t.buses). */
typedef struct {
    uint8_t bus;
    endless_can_frame_t frame;
} endless_fw_frame_t;

/* endless_fw_input_t.commands (bit set) */
#define ENDLESS_FW_CMD_START 0x1u       /* READY: check and run the trajectory */
#define ENDLESS_FW_CMD_STOP 0x2u        /* RUNNING: slow down and hold (STOPPING -> READY) */
#define ENDLESS_FW_CMD_FAULT_RESET 0x4u /* FAULT: fault reset, re-enable, resume */
#define ENDLESS_FW_CMD_QUIT 0x8u        /* any state: stop, shut the drives down, STOPPED */

typedef struct {
    uint64_t now_us;                /* monotonic time [us]; must not decrease */
    const endless_fw_frame_t *rx;   /* frames received since the last step, in order */
    uint32_t n_rx;
    uint32_t commands;              /* ENDLESS_FW_CMD_* */
    uint64_t overruns;              /* the port's overrun count since start (cumulative) */
} endless_fw_input_t;

/* Telemetry snapshot (mirrors common/lcmtypes/endless_telemetry_t.lcm; the port adds
 * utime, decimation, wake latency, compute time and ENOBUFS counts, which are its own).
 * Arrays hold n_cables meaningful entries, the rest zero. */
typedef struct {
    int64_t cycle;
    int8_t state;                       /* endless_fw_state_t */
    int8_t n_cables;
    int8_t n_buses;
    double t_traj_s;                    /* time along the trajectory [s] */
    double position_cmd_m[3];
    double rpy_cmd_rad[3];              /* yaw unwrapped */
    double position_est_m[3];           /* forward kinematics of the measured lengths */
    double rpy_est_rad[3];
    double tracking_error_m;            /* |p_cmd - p_est| + b_max * angle(R_cmd^T R_est)
                                           + the FK residual max_i |l_i(p_est) - l_meas_i| */
    float length_cmd_m[ENDLESS_MAX_CABLES];
    float length_meas_m[ENDLESS_MAX_CABLES];
    float cable_speed_mps[ENDLESS_MAX_CABLES];   /* commanded */
    float force_n[ENDLESS_MAX_CABLES];           /* ICF of the commanded pose */
    float f_min_n;                      /* smallest f_min of the model [N] */
    float f_max_n;                      /* largest f_max of the model [N] */
    int32_t target_pos_cnt[ENDLESS_MAX_CABLES];  /* 0x607A sent */
    int32_t actual_pos_cnt[ENDLESS_MAX_CABLES];  /* 0x6064 received */
    int16_t torque_offset_permille[ENDLESS_MAX_CABLES]; /* 0x60B2 sent */
    int16_t torque_actual_permille[ENDLESS_MAX_CABLES]; /* 0x6077 received */
    uint16_t statusword[ENDLESS_MAX_CABLES];     /* 0x6041 received */
    int8_t drive_state[ENDLESS_MAX_CABLES];      /* endless_fw_drive_state_t */
    int32_t period_us;                  /* nominal period */
    int64_t overruns;                   /* as passed in */
    int64_t can_tx_frames;              /* frames emitted by the step since init, all buses */
    int64_t can_rx_frames;              /* frames passed in since init (error frames included) */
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
} endless_fw_output_t;

/* ---- parameters -------------------------------------------------------------------------- */

/* Run parameters (the image holds the robot; these are the run's). */
typedef struct {
    double rate_hz;                  /* 0: the image's control.rate_hz */
    uint32_t fd_data_bitrate;        /* CAN FD data phase [bit/s]; 0: the nominal bit rate */
    uint16_t heartbeat_producer_ms;  /* written to 0x1017; 0: heartbeat_timeout_ms / 2 (>= 1) */
    uint32_t boot_timeout_ms;        /* INIT/PREOP: heartbeats, SDO answers, operational (5000) */
    uint32_t sdo_timeout_ms;         /* per SDO write; one retry, then fault (100) */
    uint32_t enable_timeout_ms;      /* per CiA 402 transition (1000) */
    double approach_speed_mps;       /* approach: platform speed (0.05) */
    double approach_rate_rad_s;      /* approach: angular rate (0.2) */
    double stop_time_s;              /* STOPPING: time to slow the trajectory to zero (0.5) */
    uint32_t error_frames_max;       /* error-frame storm: more than this ... (10) */
    uint32_t error_window_ms;        /* ... within this window on one bus (1000) */
    uint32_t overruns_max;           /* repeated overruns: this many ... (5) */
    uint32_t overrun_window_cycles;  /* ... within this many cycles; 0: one second (0) */
    uint32_t check_samples_per_cycle;/* pre-check work per cycle in READY (100: about
                                        0.2 ms on a 2-core x86 host, docs/benchmarks.md) */
    uint32_t tracking_delay_cycles;  /* the tracking error compares the measured pose with the command
                                        sent this many cycles earlier, 0..ENDLESS_FW_TRACK_DELAY_MAX:
                                        a drive reports at SYNC k the position of cycle k's target,
                                        which the step of cycle k + 1 reads (1) */
    endless_fw_fk_opts_t fk;         /* forward kinematics (fk.h defaults) */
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

/* Per drive (one per cable). */
typedef struct {
    uint8_t bus;
    uint8_t node;
    uint8_t fd;
    endless_fw_winch_t winch;
    /* received */
    uint8_t hb_seen;
    uint8_t hb_state;
    uint64_t hb_last_us;
    uint8_t hb_monitored;           /* heartbeat timeout armed (after 0x1017 was confirmed) */
    uint8_t tpdo_seen;
    uint16_t statusword;
    endless_cia402_state_t cia;
    uint64_t cia_since_us;          /* when cia last changed (enable timeout) */
    int32_t actual_pos_cnt;
    int16_t torque_actual_permille;
    /* start-up configuration */
    uint8_t sdo_step;               /* next SDO write, 0..ENDLESS_FW_SDO_STEPS */
    uint8_t sdo_pending;
    uint8_t sdo_tries;
    uint64_t sdo_sent_us;
    uint8_t operational;
    /* sent */
    uint8_t sent;                   /* an RPDO was sent: target_pos_cnt is valid */
    uint16_t cw;                    /* last controlword */
    uint64_t cw_since_us;           /* when the controlword last changed */
    int32_t target_pos_cnt;
    int16_t torque_offset_permille;
    uint8_t saturated;
    /* error frames of this drive's bus are counted per bus in endless_fw_t */
} endless_fw_drive_t;

/* The pre-check in progress (samples of a plan: approach then trajectory). */
typedef struct {
    uint8_t active;
    uint32_t index;       /* next sample */
    uint32_t n;           /* samples in total */
    double len_prev[ENDLESS_MAX_CABLES];
    double speed_prev[ENDLESS_MAX_CABLES];
} endless_fw_check_t;

/* What runs: an optional approach, then the trajectory from t_resume_s. */
typedef struct {
    uint8_t has_approach;
    endless_fw_approach_t approach;
    double t_resume_s;    /* trajectory time where the plan joins it */
    double ramp_s;        /* > 0 when resuming: the trajectory's time rate ramps 0 -> 1 in ramp_s */
    double duration_s;    /* approach + (trajectory duration - t_resume_s) */
} endless_fw_plan_t;

typedef struct {
    const endless_image_t *img;
    endless_fw_params_t params;
    endless_model_f64_t model;
    endless_data_f64_t data;      /* IK + ICF of the commanded pose */
    endless_data_f64_t fk_data;   /* forward kinematics */
    endless_data_f64_t chk_data;  /* pre-check */
    endless_fd_opts_f64_t fd_opts;
    uint8_t m;
    uint32_t period_us;
    double dt_s;
    uint8_t interp_value;         /* 0x60C2: period = interp_value * 10^interp_exp s */
    int8_t interp_exp;
    double b_max_m;               /* largest |b_i| (tracking error of orientation) */
    double max_speed_mps[ENDLESS_MAX_CABLES]; /* min(control limit, winch limit) */
    endless_fw_drive_t drive[ENDLESS_MAX_CABLES];

    endless_fw_state_t state;
    uint64_t state_since_us;
    uint64_t now_us;
    uint8_t started;              /* first step seen */
    int64_t cycle;

    const endless_fw_traj_t *traj;
    endless_fw_plan_t plan;
    endless_fw_check_t check;
    uint8_t plan_ready;           /* the plan passed its pre-check */
    uint8_t resume_pending;       /* a trajectory was interrupted by a fault */
    double resume_t_s;            /* trajectory time where it was interrupted */
    double t_plan_s;              /* time along the plan */
    double time_scale;            /* 1 while running, ramps to 0 in STOPPING */
    uint8_t quitting;
    uint8_t shutting_down;        /* STOPPING after QUIT: controlword shutdown sent */
    uint8_t reset_comm_sent;      /* INIT: NMT reset communication sent */
    uint8_t nmt_preop_due;        /* STOPPED: NMT pre-operational still to send */

    double pose_cmd[6];           /* commanded pose */
    double pose_hold[6];          /* READY / STOPPING hold pose */
    double pose_est[6];           /* FK estimate (warm start) */
    double pose_sent[ENDLESS_FW_TRACK_DELAY_MAX + 1][6]; /* ring of the last commands sent */
    uint32_t pose_sent_head;      /* next slot */
    uint32_t pose_sent_n;         /* valid entries, 0 after every (re)start of motion */
    uint8_t est_valid;
    double fk_residual_m;         /* residual of the last estimate (0 when converged) */
    double len_cmd[ENDLESS_MAX_CABLES];
    double len_prev[ENDLESS_MAX_CABLES];
    uint8_t len_prev_valid;
    double speed_cmd[ENDLESS_MAX_CABLES];
    double force[ENDLESS_MAX_CABLES];
    uint8_t force_valid;
    double tracking_error_m;
    double t_traj_s;

    /* monitors */
    uint64_t err_window_start_us[ENDLESS_IMAGE_MAX_BUSES];
    uint32_t err_window_count[ENDLESS_IMAGE_MAX_BUSES];
    uint64_t overruns_last;
    uint8_t overruns_seen;
    int64_t overrun_cycle[32];    /* ring of the cycles with new overruns */
    uint32_t overrun_head;
    uint32_t overrun_count;

    /* counters */
    int64_t tx_frames;
    int64_t rx_frames;
    int64_t error_frames;
    uint64_t overruns;
} endless_fw_t;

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
 * state except RUNNING and STOPPING (ENDLESS_E_STATE). Returns ENDLESS_OK, ENDLESS_E_ARG
 * (kind NONE, duration not finite or <= 0), ENDLESS_E_STATE. Start-up or between steps. */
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
 * pre-check scratch: not while a START check is in progress. Start-up (O(samples)). */
endless_status_t endless_fw_check_trajectory(endless_fw_t *fw, const endless_fw_traj_t *traj,
                                             const double from[6], endless_fw_event_t *bad,
                                             uint32_t *n_samples);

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
