/* The drives part of the control step: the CiA 402 master of every winch drive.
 *
 * One endless_fw_drive_t per cable holds what the master knows of its drive (NMT and
 * heartbeat, the start-up SDO configuration, the CiA 402 state from the statusword, the
 * feedback of TPDO1) and what it last sent (controlword, target, feed-forward). The part
 * decodes the received frames into that state, runs the start-up SDO sequence, chooses the
 * controlword of the enable sequence, and turns the supervisor's per-drive decision
 * (endless_fw_rpdo_plan_t) into RPDO1 frames through the gate of winch.h; the SYNC that makes
 * the drives apply them goes out at the top of the next cycle (endless_fw_sync, step.h).
 * It never decides a state: what it finds goes to the monitors (monitors.h) as facts and
 * to the supervisor as verdicts. Portable C, no heap; every function is O(m) or O(1). */
#ifndef ENDLESS_FW_DRIVES_H
#define ENDLESS_FW_DRIVES_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/fw/winch.h"
#include "endless/protocol/canopen.h"

#ifdef __cplusplus
extern "C" {
#endif

/* start-up SDO transfers per drive without the profile's extra writes (drives.c:
 * startup_step; the sequence is docs/can-protocol.md "Start-up sequence") */
#define ENDLESS_FW_SDO_STEPS 42u

/* the probe of a drive before anything is reset (INIT) */
enum {
    ENDLESS_FW_PROBE_ASK = 0,   /* statusword upload to send */
    ENDLESS_FW_PROBE_WAIT = 1,  /* ... sent, waiting */
    ENDLESS_FW_PROBE_WAIT2 = 2, /* no answer: NMT pre-operational sent, asked again */
    ENDLESS_FW_PROBE_BOOT = 3,  /* NMT reset communication sent: waiting for its boot-up */
    ENDLESS_FW_PROBE_DONE = 4   /* booted again, or found enabled and kept (not reset) */
};

/* What the master knows of one drive (one per cable). */
typedef struct {
    uint8_t bus;
    uint8_t node;
    uint8_t fd;
    endless_fw_winch_t winch;
    /* received */
    uint8_t hb_seen;
    uint8_t hb_state;
    uint64_t hb_last_us;
    uint8_t hb_monitored; /* heartbeat timeout armed (after 0x1017 was confirmed) */
    uint8_t tpdo_seen;
    int64_t tpdo_cycle; /* the step's cycle that received the last TPDO1 */
    uint16_t statusword;
    endless_cia402_state_t cia;
    uint64_t cia_since_us; /* when cia last changed (enable timeout) */
    int32_t actual_pos_cnt;
    int16_t torque_actual_permille;
    /* start-up: probe and configuration */
    uint8_t probe;        /* ENDLESS_FW_PROBE_* */
    uint8_t kept_enabled; /* found enabled at start: never reset, configured as it is */
    uint64_t probe_sent_us;
    uint8_t configured;   /* every start-up transfer confirmed */
    uint32_t identity[4]; /* 0x1018:01..04 as read */
    uint8_t sdo_step;     /* next start-up transfer, 0..the drive's count (drives.c) */
    uint8_t sdo_pending;
    uint8_t sdo_tries;
    uint64_t sdo_sent_us;
    uint8_t operational; /* 0 not started, 1 NMT start sent, 2 operational */
    /* sent */
    uint8_t sent;         /* an RPDO was sent: target_pos_cnt is valid */
    uint16_t cw;          /* last controlword */
    uint64_t cw_since_us; /* when the controlword last changed */
    int32_t target_pos_cnt;
    int16_t torque_offset_permille;
    uint8_t saturated;
    /* enabling: the target latched once, at the drive's first command (issue 16 finding 8) */
    uint8_t hold_latched;
    int32_t hold_cnt;
} endless_fw_drive_t;

/* The supervisor's decision for one drive in one cycle. */
typedef struct {
    uint8_t send;
    uint16_t cw;
    double length_m;
    double force_n;
} endless_fw_rpdo_plan_t;

/* The drives part. */
typedef struct {
    endless_fw_drive_t drive[ENDLESS_MAX_CABLES];
    uint8_t m;
    uint8_t interp_value; /* 0x60C2: period = interp_value * 10^interp_exp s */
    int8_t interp_exp;
    int64_t tx_frames; /* frames emitted since init, all buses */
    int64_t rx_frames; /* frames received since init (error frames included) */
    int64_t error_frames;
    uint8_t master_node;        /* the master's heartbeat id 0x700 + this */
    uint64_t master_hb_next_us; /* when the master's next heartbeat is due */
    uint8_t sync_due; /* the last step queued RPDOs (or is enabling): SYNC at the next top */
    uint8_t bus_off[ENDLESS_IMAGE_MAX_BUSES]; /* bus-off seen, not restarted since */
} endless_fw_drives_t;

/* Index of the drive at (bus, node), or -1. */
int endless_fw_drives_find(const endless_fw_drives_t *d, uint8_t bus, uint8_t node);

/* Controlword that moves drive d one step towards operation enabled at now_us (a fault
 * reset is a rising edge of bit 7, re-armed with 0x0000 after 50 ms in FAULT). */
uint16_t endless_fw_drives_enable_cw(const endless_fw_drive_t *d, uint64_t now_us);

/* Measured cable lengths of every drive from its position actual [m]. */
void endless_fw_drives_lengths(const endless_fw_drives_t *d, double len_m[]);

/* 1 when every drive has sent a TPDO1. */
int endless_fw_drives_all_tpdo(const endless_fw_drives_t *d);

/* A plan that holds drive i at its position actual with controlword cw (sent only once a
 * TPDO1 told where it is), feed-forward zero. */
void endless_fw_drives_hold_actual(const endless_fw_drives_t *d, uint8_t i, uint16_t cw,
                                   endless_fw_rpdo_plan_t *r);

/* Forget drive i's start-up configuration (it rebooted or left NMT operational): the next
 * PREOP configures it again and re-arms its heartbeat monitor. */
void endless_fw_drives_forget_config(endless_fw_drive_t *d);

#ifdef __cplusplus
}
#endif

#endif
