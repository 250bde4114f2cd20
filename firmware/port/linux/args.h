/* Command line of endless-fw (firmware/README.md, "Linux port"):
 *
 *   endless-fw --image FILE --can IF[,IF...] [--trajectory SPEC] [--rate HZ] [--lcm URL|off]
 *              [--channel PREFIX] [--decimation N] [--rt LOOP[,PUB[,LOG]]]
 *              [--cpu LOOP[,PUB[,LOG]]] [--allow-non-rt] [--duration S]
 *              [--max-overruns N] [--hold-on-fault] [--calibration FILE | --pre-homed]
 *              [--calibrate X,Y,Z[,ROLL,PITCH,YAW]] [--quiet]
 *
 * SPEC: turn[:X,Y,Z[,DURATION_S[,TURNS]]]   full yaw turn(s) at (X, Y, Z) [m]; default
 *                                           (0, 0, 1.5), 20 s, 1 turn (TURNS may be negative)
 *       hold[:X,Y,Z[,DURATION_S]]           hold (X, Y, Z) [m], zero orientation; default
 *                                           (0, 0, 1.5) for 10 s
 *       anything else                       a CSV trajectory file (t,x,y,z,roll,pitch,yaw)
 * Pure (no I/O, no allocation): one error line in msg naming the option and what was wrong. */
#ifndef ENDLESS_PORT_ARGS_H
#define ENDLESS_PORT_ARGS_H

#include <stddef.h>
#include <stdint.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_FWARGS_MAX_BUSES 8
#define ENDLESS_FWARGS_IFNAME_LEN 16 /* IFNAMSIZ, with the NUL */

typedef enum {
    ENDLESS_FWARGS_TRAJ_TURN = 0,
    ENDLESS_FWARGS_TRAJ_HOLD,
    ENDLESS_FWARGS_TRAJ_FILE
} endless_fwargs_traj_t;

typedef struct {
    const char *image_path;                                        /* --image, required */
    char can[ENDLESS_FWARGS_MAX_BUSES][ENDLESS_FWARGS_IFNAME_LEN]; /* --can, in bus order */
    uint32_t n_can;
    endless_fwargs_traj_t traj; /* --trajectory, default turn */
    double traj_position_m[3];  /* turn / hold position, world frame */
    double traj_duration_s;     /* turn / hold duration */
    double traj_turns;          /* turn */
    const char *traj_path;      /* FILE */
    double rate_hz;             /* --rate; 0 = the image's control.rate_hz */
    const char *lcm_url;        /* --lcm; NULL = LCM's default, "off" -> lcm_off */
    int lcm_off;                /* 1: no telemetry */
    const char *channel;        /* --channel: LCM channel prefix, default ENDLESS */
    uint32_t decimation;        /* --decimation, default 10 */
    int rt_prio;                /* --rt's first value: the loop's, default 80; 0 = no SCHED_FIFO */
    int rt_prio_thread[3];      /* --rt LOOP,PUB,LOG: 0 = normal scheduling (PUB, LOG default) */
    int cpu[3];                 /* --cpu LOOP,PUB,LOG: -1 = not pinned (default) */
    int allow_non_rt;           /* --allow-non-rt: warn (not refuse) without mlockall/SCHED_FIFO */
    double duration_s;          /* --duration; 0 = until the trajectory ends */
    uint32_t max_overruns; /* --max-overruns: fault after N overruns in 1 s; 0 = core default (5) */
    uint8_t master_node;   /* --master-node: 1..127; 0 = core default (127) */
    int hold_on_fault;     /* --hold-on-fault: stay in FAULT, SIGUSR1 resets */
    int quiet;             /* --quiet: no start-up lines, summary only */
    const char *calib_path; /* --calibration FILE; NULL = the default (calibfile.h) */
    int pre_homed;          /* --pre-homed: no calibration file, the image's home counts */
    int calibrate;          /* --calibrate given: calibrate at calib_pose and exit */
    double calib_pose[6];   /* x, y, z [m], roll, pitch, yaw [rad] */
    int help;               /* --help: print usage, exit 0 */
} endless_fwargs_t;

#define ENDLESS_FWARGS_DEFAULT_DECIMATION 10u
#define ENDLESS_FWARGS_DEFAULT_RT_PRIO 80
#define ENDLESS_FWARGS_DEFAULT_TURN_S 20.0
#define ENDLESS_FWARGS_DEFAULT_HOLD_S 10.0
#define ENDLESS_FWARGS_MAX_RATE_HZ 20000.0

/* Parse argv[1..argc-1] into *out. Options take their value as the next argument or after
 * '=' (--rate=500). Ranges: --rate (0, 20000] Hz, --decimation 1..1000000, --rt 0..99 each
 * (publisher and logger below the loop; 0 for the loop only with --allow-non-rt), --cpu 0..1023,
 * --max-overruns 1..32,
 * --duration (0, 1e6] s, --channel 1..48 of
 * [A-Za-z0-9_./-], turn/hold numbers finite, durations (0, 1e6] s, turns non-zero with
 * |turns| <= 1000, at most 8 interfaces of 1..15 characters, --calibrate 3 or 6 finite
 * numbers; --pre-homed not with --calibration or --calibrate, --calibrate not with
 * --trajectory or --duration.
 * Returns ENDLESS_OK, or ENDLESS_E_ARG with one line in msg (capacity msg_len, always
 * NUL-terminated when msg_len > 0) naming the option and the value; with --help, ENDLESS_OK
 * and out->help = 1 (other options are not checked). Start-up. */
endless_status_t endless_fwargs_parse(int argc, char *const argv[], endless_fwargs_t *out,
                                      char *msg, size_t msg_len);

/* The usage text (several lines, ends with a newline); never NULL. */
const char *endless_fwargs_usage(void);

#ifdef __cplusplus
}
#endif

#endif
