/* Test harness of the firmware core: a Z12 image filled in memory and CiA 402 drives (the
 * reference drive of the protocol library) that answer the step's frames (the "mocked port":
 * the step is pure, so a test feeds it inputs and looks at its outputs). */
#ifndef ENDLESS_FW_HARNESS_H
#define ENDLESS_FW_HARNESS_H

#include <stdint.h>

#include "endless/protocol/canopen.h"
#include "endless/protocol/drive.h"
#include "endless/fw/step.h"
#include "endless/image.h"

#define FWH_MAX_RX 512
#define FWH_MAP_N 40 /* cells per axis */

/* One drive: the reference drive (endless/protocol/drive.h: a position loop of lag FWH_LAG_S and
 * stiffness FWH_STIFFNESS, the winch's speed and acceleration limits, quick stop option 6, no
 * heartbeat until configured) and a mirror of its state that the tests read and write.
 * fwh_step copies the hook fields, cia and the cable load into `drv` before the step and the
 * rest back after. The cable load: load_n when load_given, else the force of the firmware's
 * last distribution (the platform in equilibrium at the commanded forces), 0 before one. */
#define FWH_LAG_S 0.002     /* position loop lag [s] */
#define FWH_STIFFNESS 2.0e5 /* position loop stiffness [per mille per m] */
typedef struct {
    uint8_t bus, node;
    uint8_t nmt;                /* heartbeat state byte */
    endless_cia402_state_t cia; /* written by a test: forced into the drive at the next step */
    uint16_t cw, prev_cw;
    int32_t target_cnt;
    int32_t pos_cnt;
    int16_t torque_permille;
    uint16_t hb_ms; /* producer time written by SDO */
    int8_t mode;
    uint8_t interp_v;
    int8_t interp_e;
    uint64_t hb_next_us;
    /* injected behaviour (endless_drive_faults_t) */
    uint8_t silent;        /* sends nothing at all (heartbeat lost) */
    uint8_t frozen;        /* stops following the target */
    uint32_t late_tpdo_us; /* every TPDO1 this late (the drive's late-TPDO hook) */
    uint8_t hb_stop;       /* the heartbeat producer stops, the rest goes on */
    uint8_t ignore_sdo;
    uint32_t abort_index; /* abort an SDO write to this index */
    uint8_t no_enable;    /* ignores the controlword */
    int sdo_writes;
    int rpdos;
    uint8_t load_given; /* 1: the cable load is load_n, else the firmware's last forces */
    double load_n;      /* [N] */
    endless_drive_t drv;
} fwh_drive_t;

typedef struct {
    uint8_t ws_bits[(FWH_MAP_N * FWH_MAP_N * FWH_MAP_N + 7) / 8];
    uint8_t if_bits[(FWH_MAP_N * FWH_MAP_N * FWH_MAP_N + 7) / 8];
    endless_image_t img;
    endless_fw_params_t params;
    endless_fw_t fw;
    endless_fw_output_t out;
    fwh_drive_t drive[ENDLESS_MAX_CABLES];
    endless_fw_frame_t rx[FWH_MAX_RX];
    uint32_t n_rx;
    endless_fw_frame_t inject[16]; /* extra frames for the next step */
    uint32_t n_inject;
    uint8_t bus_down[ENDLESS_IMAGE_MAX_BUSES]; /* 1: the bus is off, no frame passes either way */
    uint64_t now_us;
    uint64_t overruns;
    endless_fw_frame_t sync[ENDLESS_IMAGE_MAX_BUSES]; /* the last cycle's top (endless_fw_sync) */
    uint32_t n_sync;
    /* the last cycle's frames as the buses saw them: the top's SYNCs, then the step's out.tx */
    endless_fw_frame_t frames[ENDLESS_IMAGE_MAX_BUSES + ENDLESS_FW_MAX_TX];
    uint32_t n_frames;
    /* what the steps produced, summed since fwh_init */
    int bad_frames; /* RPDOs with an out-of-range value, or in FAULT neither the quick stop
                       nor (coordinated stop) enable operation */
    /* the frame checks of every coordinated stop (issue 16): each cycle's targets against the
     * IK of the stop's pose, and the targets' steps against the winches' limits */
    int stop_cycles;          /* cycles of coordinated stops seen */
    double stop_ik_err_max_m; /* largest |target length - IK(pose)| over them */
    int stop_limit_bad;       /* steps over the speed limit, or speed changes over accel */
    int32_t last_target[ENDLESS_MAX_CABLES];
    double last_speed[ENDLESS_MAX_CABLES];
    int last_target_valid;
    int steps;
    uint64_t step_ns; /* CLOCK_MONOTONIC time of the last endless_fw_step call (benchmark) */
} fwh_t;

/* Z12 of the paper (f in [1, 100] N, w = 0), 3 buses of 1 Mbit/s with 4 drives each, 500 Hz,
 * maps: every cell set over x, y in [-1, 1], z in [0.4, 2.4] (cell 0.05 m), yaw full turn. */
void fwh_image(fwh_t *h);
/* Called at the end of fwh_image when not NULL: a test's changes to the image (section 11). */
extern void (*fwh_image_edit)(endless_image_t *img);
/* fwh_image + params defaults + endless_fw_init + the drives; returns the init status. */
int fwh_init(fwh_t *h);
/* One cycle with commands, in the ports' order: the top's SYNC (endless_fw_sync, delivered to
 * the drives at now), the step, its frames to the drives; the drives' answers are the next
 * step's input. */
void fwh_step(fwh_t *h, uint32_t commands);
/* Every drive ideal from now on (lag 0: the position is the target at each SYNC, no limits). */
void fwh_ideal(fwh_t *h);
/* Step until the state is reached or max steps pass; returns 1 when reached. */
int fwh_run_until(fwh_t *h, endless_fw_state_t state, int max_steps);
/* From init to READY (drives boot, configure, enable). Returns 1 when reached. */
int fwh_ready(fwh_t *h);
/* Was event code emitted in the last step? Returns its index or -1. */
int fwh_event(const fwh_t *h, int code);
/* Step until event code appears (within max steps); returns its index in h->out or -1. */
int fwh_wait_event(fwh_t *h, int code, int max_steps);
/* Count of RPDOs with controlword cw in the last step's output, and of drives covered. */
int fwh_count_rpdo(const fwh_t *h, uint16_t cw);
/* Set or clear the map bit of the cell containing p (workspace map). */
void fwh_map_set(fwh_t *h, const double p[3], int value);
/* Power-cycle drive i: boot-up heartbeat, pre-operational, switch on disabled, no heartbeat
 * producer time until configured again. */
void fwh_reboot(fwh_t *h, int i);
/* A new run of the firmware (endless_fw_init again) on the drives as they are: the restart
 * after a crash. Returns the init status. */
int fwh_restart(fwh_t *h);
/* Time passes (us) for the drives alone: no firmware step, nobody reads their frames. */
void fwh_drives_idle(fwh_t *h, uint64_t us);
/* SDO downloads of a drive's start-up without the profile's extra writes */
#define FWH_STARTUP_WRITES 28
/* The text of an event (endless_fw_event_text with the bus names of the last fwh_image);
 * one of 4 rotating buffers, so that a few may be used in one expression. */
const char *fwh_text(const endless_fw_event_t *e);
/* The centre pose used by the tests: (0, 0, 1.2) m, no rotation. */
extern const double fwh_centre[6];

#endif
