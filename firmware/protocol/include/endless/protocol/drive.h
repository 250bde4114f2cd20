/* The reference CiA 402 drive: the drive side of docs/can-protocol.md, in one place.
 *
 * One endless_drive_t is one CANopen node (a winch drive). It is pure: frames go in through
 * endless_drive_receive with the time they arrived, time advances through endless_drive_poll,
 * and every frame the drive sends is appended to the caller's endless_drive_tx_t. Caller-owned
 * state, no heap, no OS calls, every loop bounded by a constant of this header. Used by the
 * firmware tests (tests/firmware/core/fwharness.c), the emulated board run
 * (firmware/port/mcu/loopback.c) and the drive simulator (`endless winchsim`, WinchSim).
 *
 * What the drive does:
 *   NMT        boot-up heartbeat at the first poll, then pre-operational; start, stop,
 *              pre-operational, reset node (the application restarts: CiA 402 state, objects
 *              and heartbeat period back to their boot values) and reset communication (the
 *              heartbeat period back to its boot value, CiA 301); both send a boot-up again
 *   heartbeat  producer with the period of 0x1017 (writable by SDO), state byte = NMT state
 *   SDO        expedited server (pre-operational and operational) over the object dictionary
 *              0x1000, 0x1001, 0x1006, 0x1016 sub 0/1, 0x1017, 0x1018 sub 0..4, 0x1400 sub
 *              0..2, 0x1600 sub 0..8, 0x1800 sub 0..2, 0x1A00 sub 0..8, 0x6007, 0x6040,
 *              0x6041, 0x605A, 0x6060, 0x6061, 0x6064, 0x6072, 0x6076, 0x6077, 0x607A, 0x607D
 *              sub 0..2, 0x6085, 0x60B2, 0x60C2 sub 1/2, 0x6502; aborts with the CiA 301
 *              codes: no object 0x06020000, no subindex 0x06090011, read only 0x06010002,
 *              length 0x06070010, value range 0x06090030, not mappable 0x06040041, PDO
 *              too long 0x06040042, device state 0x08000022 (a PDO's mapping or COB-ID
 *              changed while the PDO is valid, an entry while its count is not 0)
 *   PDO        RPDO1 and TPDO1 with the mapping of 0x1600 / 0x1A00 (CiA 301: bit 31 of the
 *              COB-ID 0x1400:01 / 0x1800:01 disables). Factory mapping (not endless's):
 *              RPDO1 = 0x6040 only, TPDO1 = 0x6041 only, TPDO type 255 (sent when its data
 *              changes). An RPDO1 whose length is not the mapping's is not processed
 *              (EMCY 0x8210). Reset communication restores the factory communication
 *              objects (0x1006, 0x1016, 0x1017, 0x1400..0x1A00), reset node also 0x6000..
 *   heartbeat consumer  0x1016:01 = node << 16 | time [ms]: once that node's heartbeat was
 *              heard, a gap longer than the time is a heartbeat event: EMCY 0x8130 (error
 *              register bit 4) and, in OPERATION ENABLED, the reaction of 0x6007 (1 fault,
 *              2 disable voltage, 3 quick stop)
 *   RPDO1      (operational) the mapped objects: controlword through endless_cia402_next,
 *              target position, torque offset; a fault reset (rising edge of bit 7 in FAULT)
 *              sends EMCY 0x0000
 *   SYNC       (operational) one CSP step, then TPDO1 after every n-th SYNC (type n 1..240;
 *              statusword, position actual, torque actual = torque offset +
 *              torque_permille_per_m x following error [m] as mapped)
 *   CSP        first-order lag toward the target (exact discretisation over the SYNC
 *              interval, bounded to [0.1, 50] ms) plus the target's own speed between SYNCs
 *              (velocity feed-forward), speed and acceleration limited; toward a target at
 *              rest never faster than it can still stop there; lag_s = 0: ideal, the
 *              position actual is the target at each SYNC, no limits
 *   load       (motion model, not ideal) the position loop has the finite stiffness
 *              torque_permille_per_m: the motor torque is torque offset + stiffness x
 *              following error, and the winch settles where it balances the cable's load
 *              (load_permille, set by the caller: the torque the cable puts on the motor,
 *              > 0 pulls the cable out, the CiA 402 direction of longer cable). A
 *              feed-forward of the holding torque -load leaves no following error; any other
 *              leaves (offset + load) / stiffness, and torque actual is -load in both cases
 *              once settled
 *   brake      brake_mode: automatic (applied whenever the power stage is off), by the
 *              controlword bit ENDLESS_DRIVE_CW_BRAKE, or by bit 0 of 0x60FE sub 1 (CiA 402
 *              "set brake"); it holds after brake_engage_ms and lets go after
 *              brake_release_ms. A held winch does not move; with the brake commanded by the
 *              master, a winch with the power stage off and the brake open runs out under
 *              its load (the platform drops); an automatic brake keeps the torque until it
 *              holds. Counted: stats.moved_braked (motion commanded against a closed brake),
 *              stats.unbraked_off (SYNCs with the power off, the brake open and a load)
 *   faults     endless_drive_emcy: EMCY, fault reaction (decelerate), FAULT; quick stop
 *              decelerates, then SWITCH ON DISABLED (quick stop option 2) or stays in QUICK
 *              STOP ACTIVE (option 6)
 *   hooks      endless_drive_faults_t: injected misbehaviour for tests and the simulator
 */
#ifndef ENDLESS_PROTOCOL_DRIVE_H
#define ENDLESS_PROTOCOL_DRIVE_H

#include <stdint.h>

#include "endless/protocol/canopen.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* TPDOs the late-TPDO hook can hold back at once (more are dropped: stats.late_dropped) */
#define ENDLESS_DRIVE_LATE_MAX 32u
/* entries of the dictionary (endless_drive_receive walks them once per SDO request; an entry
 * is one index with a range of subindices) */
#define ENDLESS_DRIVE_OD_SIZE 36u
#define ENDLESS_DRIVE_PDO_MAP_MAX 8u /* mapping entries per PDO */

#define ENDLESS_DRIVE_OD_DEVICE_TYPE 0x1000u    /* u32, 0x00020192: CiA 402 servo drive */
#define ENDLESS_DRIVE_OD_ERROR_REGISTER 0x1001u /* u8 */
#define ENDLESS_DRIVE_OD_MODE_DISPLAY 0x6061u   /* i8 */
#define ENDLESS_DRIVE_DEVICE_TYPE 0x00020192u
#define ENDLESS_DRIVE_VENDOR_ID 0x00454E44u /* the reference drive's 0x1018:01 */
#define ENDLESS_DRIVE_PRODUCT_CODE 0x00000402u
#define ENDLESS_DRIVE_REVISION 0x00020000u
#define ENDLESS_DRIVE_SERIAL_BASE 0x00001000u     /* serial number = base + node by default */
#define ENDLESS_DRIVE_SUPPORTED_MODES 0x000003A5u /* 0x6502: pp, pv, hm, csp, csv, cst */
#define ENDLESS_DRIVE_EMCY_PDO_LENGTH 0x8210u
#define ENDLESS_DRIVE_EMCY_HEARTBEAT 0x8130u
#define ENDLESS_DRIVE_SDO_ABORT_READ_ONLY 0x06010002u

/* statusword bits beyond the state pattern (CiA 402) */
#define ENDLESS_DRIVE_SW_REMOTE 0x0200u
#define ENDLESS_DRIVE_SW_TARGET_REACHED 0x0400u
#define ENDLESS_DRIVE_SW_FOLLOWING 0x1000u /* CSP: the drive follows the command value */
/* controlword bit 14 (manufacturer specific in CiA 402): apply the brake (brake_mode 1) */
#define ENDLESS_DRIVE_CW_BRAKE ENDLESS_CIA402_CW_BRAKE
/* 0x60FE sub 1 bit 0 (CiA 402 digital outputs, "set brake"): apply the brake (brake_mode 2) */
#define ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS ENDLESS_CANOPEN_OD_DIGITAL_OUTPUTS
#define ENDLESS_DRIVE_DO_BRAKE ENDLESS_CANOPEN_DO_BRAKE
/* brake_mode */
#define ENDLESS_DRIVE_BRAKE_AUTO 0u        /* applied whenever the power stage is off */
#define ENDLESS_DRIVE_BRAKE_CONTROLWORD 1u /* applied while controlword bit 14 is set */
#define ENDLESS_DRIVE_BRAKE_OUTPUT 2u      /* applied while 0x60FE:1 bit 0 is set */

typedef struct {
    uint8_t node;                 /* CANopen node id 1..127 */
    uint8_t fd;                   /* 1: TPDO1 as a CAN FD frame (same 8-byte payload) */
    uint8_t quick_stop_option;    /* 0x605A: 2 (to SWITCH ON DISABLED once stopped) or 6 (stay) */
    uint16_t heartbeat_ms;        /* 0x1017 at boot and after a reset; 0 = no heartbeat */
    uint32_t rated_torque_mnm;    /* 0x6076 [mN m] */
    double counts_per_m;          /* encoder counts per metre of cable, > 0 */
    double lag_s;                 /* first-order lag of the position loop [s], 0..10; 0 = ideal */
    double max_speed_mps;         /* cable speed limit [m/s], > 0 (ignored when ideal) */
    double max_accel_mps2;        /* [m/s^2], > 0 (ignored when ideal) */
    double torque_permille_per_m; /* position loop stiffness: per mille per metre of following
                                     error (torque actual and the settling under load), >= 0 */
    uint32_t serial;              /* 0x1018:04; 0 = ENDLESS_DRIVE_SERIAL_BASE + node */
    uint8_t brake_mode;           /* ENDLESS_DRIVE_BRAKE_* */
    uint16_t brake_engage_ms;     /* from the command to a holding brake */
    uint16_t brake_release_ms;    /* from the command to an open brake */
} endless_drive_config_t;

/* Injected misbehaviour; all 0 = a correct drive. The caller sets and clears them at any
 * time between calls. */
typedef struct {
    uint8_t silent;              /* hears nothing and sends nothing (TPDO, heartbeat, SDO, EMCY);
                                    the winch moves on */
    uint8_t heartbeat_stop;      /* the heartbeat producer stops; everything else as usual */
    uint8_t frozen;              /* the winch stops following the target (brakes to a stand) */
    uint8_t ignore_sdo;          /* SDO requests get no answer */
    uint8_t no_enable;           /* the controlword is ignored: the CiA 402 state does not move */
    uint16_t abort_index;        /* SDO writes to this index are aborted (0 = none) ... */
    uint32_t abort_code;         /* ... with this code (0: value range, 0x06090030) */
    uint32_t late_tpdo_us;       /* every TPDO1 leaves this long after its SYNC (0 = on time) */
    uint8_t wrong_identity;      /* 0x1018 reports another product code and serial number */
    uint8_t bad_readback;        /* mapping entries read back (0x1600/0x1A00 sub 1..8) with the
                                    subindex off by one, as a drive that ignored the write */
    uint16_t abort_upload_index; /* SDO reads of this index are aborted with abort_code */
} endless_drive_faults_t;

/* Counters since endless_drive_init. */
typedef struct {
    uint32_t rpdos;        /* RPDO1 frames taken (operational, valid) */
    uint32_t rpdo_bad;     /* RPDO1 of a wrong length or a torque offset out of range */
    uint32_t sdo_writes;   /* SDO download requests received (answered or not) */
    uint32_t bad_frames;   /* NMT / SDO frames for this node that do not decode */
    uint32_t target_jumps; /* RPDOs while enabled in CSP whose target is more than 0.1 s at the
                              speed limit away from the position */
    uint32_t fault_resets; /* FAULT left by a fault reset */
    uint32_t tx_dropped;   /* frames that did not fit the caller's endless_drive_tx_t */
    uint32_t late_dropped; /* TPDOs the late-TPDO hook could not hold */
    uint32_t moved_braked; /* SYNCs in OPERATION ENABLED whose target moved against a
                              closed (or closing) brake */
    uint32_t unbraked_off; /* SYNCs with the power stage off, the brake open and a load */
} endless_drive_stats_t;

/* Where a call appends the frames the drive sends: frame[n..cap-1] are free. */
typedef struct {
    endless_can_frame_t *frame;
    uint32_t cap;
    uint32_t n;
} endless_drive_tx_t;

typedef struct {
    uint64_t due_us;
    endless_can_frame_t frame; /* the TPDO1 as it was built at its SYNC */
} endless_drive_late_t;

/* One PDO: communication parameter (COB-ID with bit 31 = not valid, transmission type) and
 * mapping (count, entries index << 16 | sub << 8 | bits). */
typedef struct {
    uint32_t cob_id;
    uint8_t type;
    uint8_t n;
    uint32_t map[ENDLESS_DRIVE_PDO_MAP_MAX];
} endless_drive_pdo_t;

/* The communication and drive objects the start-up configures (their values; defaults at
 * reset communication / reset node). */
typedef struct {
    endless_drive_pdo_t rpdo;     /* 0x1400 / 0x1600 */
    endless_drive_pdo_t tpdo;     /* 0x1800 / 0x1A00 */
    uint32_t cycle_period_us;     /* 0x1006 */
    uint32_t consumer_hb;         /* 0x1016:01 node << 16 | ms; 0 = off */
    int16_t abort_connection;     /* 0x6007 */
    uint32_t quick_stop_decel;    /* 0x6085 [counts/s^2] */
    uint16_t max_torque_permille; /* 0x6072 */
    int32_t sw_limit_cnt[2];      /* 0x607D:01 min, :02 max */
    uint8_t sync_count;           /* SYNCs since the last synchronous TPDO */
    uint8_t tpdo_last[8];         /* event-driven TPDO: the data last sent */
    uint8_t tpdo_last_len;        /* 0: nothing sent yet */
    uint8_t master_seen;          /* the consumed heartbeat was heard */
    uint8_t master_lost;          /* its heartbeat event happened (until heard again) */
    uint8_t qs_option_boot;       /* cfg.quick_stop_option at init: 0x605A after reset node */
    uint64_t master_last_us;
} endless_drive_od_t;

/* The drive's state. Read any field; write only `fault` and `load_permille` (and, in tests,
 * `cia` to force a state). */
typedef struct {
    endless_drive_config_t cfg;
    endless_drive_faults_t fault;
    endless_drive_stats_t stats;
    uint8_t booted; /* 0 until the first poll (the boot-up heartbeat) */
    uint8_t nmt;    /* heartbeat state byte, ENDLESS_CANOPEN_HB_* */
    endless_cia402_state_t cia;
    uint16_t cw;           /* the last controlword (for the fault reset edge) */
    int8_t mode;           /* 0x6060 */
    uint8_t interp_period; /* 0x60C2 sub 1 */
    int8_t interp_exp;     /* 0x60C2 sub 2 */
    uint16_t heartbeat_ms; /* 0x1017 */
    uint64_t next_heartbeat_us;
    int32_t target_cnt;             /* 0x607A */
    int16_t torque_offset_permille; /* 0x60B2 */
    uint8_t error_register;         /* 0x1001 */
    uint16_t emcy_code;             /* the error code of the last EMCY, 0 after a reset */
    double pos_cnt;                 /* position [counts] */
    double vel_cnt_s;               /* velocity [counts/s] */
    uint8_t synced;                 /* a SYNC was seen (last_sync_us valid) */
    uint64_t last_sync_us;
    endless_drive_late_t late[ENDLESS_DRIVE_LATE_MAX]; /* held-back TPDOs, a ring */
    uint32_t late_head, late_n;
    endless_drive_od_t od; /* the configurable objects (PDOs, heartbeat consumer, limits) */
    double load_permille;  /* the cable's torque on the motor (caller-set, > 0 pulls out) */
    uint32_t digital_out;  /* 0x60FE sub 1 */
    uint8_t brake_applied; /* the brake command now (from brake_mode) */
    uint8_t brake_closed;  /* 1: the brake holds (brake_engage_ms after it was applied) */
    uint64_t brake_cmd_us; /* when brake_applied last changed */
    int32_t prev_target;   /* the target at the previous SYNC */
    uint8_t followed;      /* the drive followed the target at the previous SYNC */
} endless_drive_t;

/* WinchSim's drive: node, classic frames, quick stop option 2, heartbeat 50 ms, 2000 mN m,
 * 130379.7 counts/m, lag 10 ms, 1 m/s, 5 m/s^2, 10000 per mille per metre. Returns
 * ENDLESS_OK, ENDLESS_E_ARG (NULL). Start-up. */
endless_status_t endless_drive_config_default(endless_drive_config_t *cfg, uint8_t node);

/* A drive powered but not yet booted (NMT state boot-up, SWITCH ON DISABLED, no faults),
 * its winch at pos_cnt [counts], also the target. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL),
 * ENDLESS_E_RANGE (node, quick stop option, non-finite or out-of-range numbers or position);
 * *d zeroed on error. Start-up. */
endless_status_t endless_drive_init(endless_drive_t *d, const endless_drive_config_t *cfg,
                                    double pos_cnt);

/* Time advances to t_us [us, non-decreasing over all calls]: the boot-up heartbeat at the
 * first poll, held-back TPDOs that are due, a heartbeat when due (a late poll sends one
 * heartbeat, not a burst). Frames go to tx. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL). O(1)
 * plus ENDLESS_DRIVE_LATE_MAX. */
endless_status_t endless_drive_poll(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx);

/* A frame seen on the drive's bus at t_us (call endless_drive_poll(t_us) first). Frames for
 * other nodes, and frames the drive does not consume (TPDOs, heartbeats, EMCY, error frames),
 * are ignored. Returns ENDLESS_OK (also when ignored), ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE
 * (an NMT, SDO or RPDO1 frame for this node that is malformed; counted in stats).
 * O(ENDLESS_DRIVE_OD_SIZE). */
endless_status_t endless_drive_receive(endless_drive_t *d, const endless_can_frame_t *frame,
                                       uint64_t t_us, endless_drive_tx_t *tx);

/* Power cycle at t_us: as an NMT reset node (boot-up heartbeat, pre-operational, SWITCH ON
 * DISABLED, objects back to their boot values; the winch keeps its position). Returns
 * ENDLESS_OK, ENDLESS_E_ARG. */
endless_status_t endless_drive_reset(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx);

/* An internal error with EMCY error code (0x0001..0xFFFF): error register bit 0, EMCY,
 * FAULT REACTION ACTIVE while the winch moves (then FAULT), else FAULT. Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, code 0). */
endless_status_t endless_drive_emcy(endless_drive_t *d, uint16_t code, endless_drive_tx_t *tx);

/* The statusword the drive reports now (state pattern, remote, target reached, following). */
uint16_t endless_drive_statusword(const endless_drive_t *d);

/* Torque actual [per mille of rated torque] now: in OPERATION ENABLED and QUICK STOP ACTIVE
 * the torque offset plus stiffness x following error, else 0; clamped to +-1000. */
int16_t endless_drive_torque_permille(const endless_drive_t *d);

/* 1 when the brake holds the winch now. */
int endless_drive_brake_closed(const endless_drive_t *d);
/* Position actual [counts], rounded and saturated to int32. */
int32_t endless_drive_position_cnt(const endless_drive_t *d);

/* The earliest time [us] something is due (boot-up, heartbeat, a held-back TPDO);
 * UINT64_MAX when nothing is. */
uint64_t endless_drive_next_due_us(const endless_drive_t *d);

#ifdef __cplusplus
}
#endif

#endif
