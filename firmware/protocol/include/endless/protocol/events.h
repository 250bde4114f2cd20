/* The firmware's states and events as data: the enums, their names, and the one table of
 * event texts.
 *
 * The control step (firmware/core) emits events as numbers only (code, detail, cable, bus,
 * node, value, limit, aux[], arg): no text, no printf, so the Cortex-M build links no
 * formatted output. The text a person reads is made from this table by
 * endless_fw_event_text(), which the Linux port (LCM events, stderr), the monitor and the
 * generated event table of docs/telemetry.md use. Portable C11, no heap; only
 * endless_fw_event_text() formats numbers (snprintf), and a build that never calls it links
 * no formatting. */
#ifndef ENDLESS_PROTOCOL_EVENTS_H
#define ENDLESS_PROTOCOL_EVENTS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- states ------------------------------------------------------------------------------ */

/* The supervisor's states (firmware/core/include/endless/fw/supervisor.h says what each
 * does). The values are the telemetry's `state` and never change meaning. */
typedef enum {
    ENDLESS_FW_STATE_INIT = 0,     /* probe every drive, reset the ones not enabled, boot-ups */
    ENDLESS_FW_STATE_PREOP = 1,    /* SDO configuration of every drive, NMT start */
    ENDLESS_FW_STATE_ENABLING = 2, /* CiA 402 enable sequence of every drive */
    ENDLESS_FW_STATE_READY = 3,    /* enabled, holding the measured pose */
    ENDLESS_FW_STATE_RUNNING = 4,  /* following the plan */
    ENDLESS_FW_STATE_STOPPING = 5, /* STOP: the plan's time slows to zero, then READY */
    ENDLESS_FW_STATE_STOPPED = 6,  /* after QUIT: drives shut down and pre-operational */
    ENDLESS_FW_STATE_FAULT = 7,    /* a fault: the fault reaction */
    ENDLESS_FW_STATE_CHECKING = 8, /* READY while the pre-check of a plan runs */
    ENDLESS_FW_STATE_QUITTING = 9, /* QUIT: the plan's time slows to zero, then SHUTDOWN */
    ENDLESS_FW_STATE_SHUTDOWN = 10 /* controlword shutdown to every drive, then STOPPED */
} endless_fw_state_t;

#define ENDLESS_FW_STATE_COUNT 11

/* Short name of a state ("RUNNING", ...); never NULL ("unknown" out of range). */
const char *endless_fw_state_str(endless_fw_state_t state);

/* ---- events ------------------------------------------------------------------------------ */

typedef enum {
    ENDLESS_FW_SEV_INFO = 0,
    ENDLESS_FW_SEV_WARNING = 1,
    ENDLESS_FW_SEV_FAULT = 2
} endless_fw_severity_t;

/* Event codes: codes < 20 are information, 20..99 warnings, >= 100 faults (their reaction
 * is the FAULT state). What value, limit, aux[] and arg hold per code: the table of
 * docs/telemetry.md, generated from endless_fw_event_templates(). */
typedef enum {
    ENDLESS_FW_EV_STATE = 1,
    ENDLESS_FW_EV_DRIVE_SEEN = 2,
    ENDLESS_FW_EV_DRIVE_CONFIGURED = 3,
    ENDLESS_FW_EV_TRAJ_ACCEPTED = 4,
    ENDLESS_FW_EV_TRAJ_DONE = 5,
    ENDLESS_FW_EV_APPROACH = 6,
    ENDLESS_FW_EV_FAULT_RESET = 7,
    ENDLESS_FW_EV_DRIVE_PROBED = 8,  /* a drive's state before anything was reset (INIT) */
    ENDLESS_FW_EV_BUS_RESTARTED = 9, /* a bus-off bus is back (CAN_ERR_RESTARTED) */
    ENDLESS_FW_EV_TRAJ_REFUSED = 20,
    ENDLESS_FW_EV_COMMAND_IGNORED = 21,
    ENDLESS_FW_EV_TORQUE_SATURATED = 22,
    ENDLESS_FW_EV_RX_DROPPED = 23,
    ENDLESS_FW_EV_EMCY_CLEARED = 24,
    ENDLESS_FW_EV_EMCY_WARNING =
        25, /* EMCY with an empty error register: the drive is not in error */

    ENDLESS_FW_EV_FORCES_INFEASIBLE = 100,
    ENDLESS_FW_EV_NONFINITE = 101,
    ENDLESS_FW_EV_OUTSIDE_MAPS = 102,
    ENDLESS_FW_EV_CABLE_SPEED = 103,
    ENDLESS_FW_EV_TRACKING = 104,
    ENDLESS_FW_EV_DRIVE_FAULT = 105,
    ENDLESS_FW_EV_EMCY = 106,
    ENDLESS_FW_EV_HEARTBEAT_TIMEOUT = 107,
    ENDLESS_FW_EV_BUS_OFF = 108,
    ENDLESS_FW_EV_ERROR_FRAMES = 109,
    ENDLESS_FW_EV_OVERRUNS = 110,
    ENDLESS_FW_EV_SDO = 111,
    ENDLESS_FW_EV_DRIVE_STATE = 112,
    ENDLESS_FW_EV_ENABLE_TIMEOUT = 113,
    ENDLESS_FW_EV_BOOT_TIMEOUT = 114,
    ENDLESS_FW_EV_RPDO_REFUSED = 115,
    ENDLESS_FW_EV_FK = 116,
    ENDLESS_FW_EV_IK = 117,
    ENDLESS_FW_EV_INIT_REFUSED = 118,   /* endless_fw_init's reason (never emitted by the step) */
    ENDLESS_FW_EV_FEEDBACK_STALE = 119, /* an enabled drive's TPDO1 is older than the limit */
    ENDLESS_FW_EV_FORCE_MEASURED = 120, /* a cable's force from torque actual: slack / overload */
    ENDLESS_FW_EV_DRIVE_MISMATCH = 125  /* start-up: a drive's object differs from the expected */
} endless_fw_event_code_t;

/* Short name of an event code ("tracking error", ...); never NULL. */
const char *endless_fw_event_str(endless_fw_event_code_t code);

/* Severity of a code (from its range). */
endless_fw_severity_t endless_fw_event_severity(endless_fw_event_code_t code);

/* Sub-reasons (endless_fw_event_t.detail), per code; 0 is each code's plain case. */
enum {
    /* ENDLESS_FW_EV_TRAJ_REFUSED */
    ENDLESS_FW_DETAIL_REFUSED_PLAN = 1, /* arg = status */
    ENDLESS_FW_DETAIL_REFUSED_NONFINITE = 2,
    ENDLESS_FW_DETAIL_REFUSED_MAP_CHECK = 3,   /* arg = status */
    ENDLESS_FW_DETAIL_REFUSED_POSITION = 4,    /* aux[1..3] = position [m], arg = map verdict */
    ENDLESS_FW_DETAIL_REFUSED_ORIENTATION = 5, /* aux[1] = angle [rad], arg = axis */
    ENDLESS_FW_DETAIL_REFUSED_IK = 6,          /* arg = status */
    ENDLESS_FW_DETAIL_REFUSED_WINCH_RANGE = 7, /* aux[1] = length [m] */
    ENDLESS_FW_DETAIL_REFUSED_SPEED = 8,       /* aux[1] = speed [m/s] */
    ENDLESS_FW_DETAIL_REFUSED_ACCEL = 9,       /* aux[1] = acceleration [m/s^2] */
    ENDLESS_FW_DETAIL_REFUSED_FORCES = 10,     /* arg = force-distribution reason */
    ENDLESS_FW_DETAIL_REFUSED_DURATION = 11,   /* value = plan duration [s], limit = the most [s] */
    ENDLESS_FW_DETAIL_REFUSED_TOO_FAST =
        12, /* aux[1] = cable speed bound [m/s], limit = its limit */
    ENDLESS_FW_DETAIL_REFUSED_TURN_RATE = 13, /* aux[1] = rotation bound per period [rad], limit */
    /* ENDLESS_FW_EV_COMMAND_IGNORED */
    ENDLESS_FW_DETAIL_NO_TRAJECTORY = 1,
    /* ENDLESS_FW_EV_NONFINITE */
    ENDLESS_FW_DETAIL_NF_POSE = 1,
    ENDLESS_FW_DETAIL_NF_IK = 2,
    ENDLESS_FW_DETAIL_NF_LENGTH = 3,
    ENDLESS_FW_DETAIL_NF_FORCES = 4,
    ENDLESS_FW_DETAIL_NF_FORCE = 5,
    ENDLESS_FW_DETAIL_NF_FK = 6,
    ENDLESS_FW_DETAIL_NF_TRACKING = 7,
    ENDLESS_FW_DETAIL_NF_SAMPLE = 8, /* value = plan time [s], arg = status */
    /* ENDLESS_FW_EV_OUTSIDE_MAPS */
    ENDLESS_FW_DETAIL_MAPS_ORIENTATION = 1, /* value = angle [rad], arg = axis */
    /* ENDLESS_FW_EV_SDO: value = abort code, limit = index, aux[0] = subindex, aux[1] = 1
     * for an upload */
    ENDLESS_FW_DETAIL_SDO_TIMEOUT = 1,
    /* ENDLESS_FW_EV_DRIVE_PROBED: value = statusword, arg = CiA 402 state */
    ENDLESS_FW_DETAIL_PROBE_KEPT = 1,   /* enabled: not reset, configured as it is */
    ENDLESS_FW_DETAIL_PROBE_SILENT = 2, /* no SDO answer: reset communication */
    /* ENDLESS_FW_EV_DRIVE_MISMATCH: value = found, limit = expected, aux[0] = index,
     * aux[1] = subindex */
    ENDLESS_FW_DETAIL_MISMATCH_DEVICE_TYPE = 1, /* 0x1000 low word not 402 */
    ENDLESS_FW_DETAIL_MISMATCH_IDENTITY = 2,    /* 0x1018: another or a swapped drive */
    ENDLESS_FW_DETAIL_MISMATCH_MODES = 3,       /* 0x6502 without CSP (bit 7) */
    ENDLESS_FW_DETAIL_MISMATCH_READBACK = 4,    /* a PDO object read back differs */
    /* ENDLESS_FW_EV_DRIVE_STATE */
    ENDLESS_FW_DETAIL_DRIVE_NMT = 1,
    /* ENDLESS_FW_EV_ENABLE_TIMEOUT */
    ENDLESS_FW_DETAIL_ENABLE_NO_TPDO = 1,
    /* ENDLESS_FW_EV_BOOT_TIMEOUT */
    ENDLESS_FW_DETAIL_BOOT_NOT_OPERATIONAL = 1,
    /* ENDLESS_FW_EV_INIT_REFUSED */
    ENDLESS_FW_DETAIL_INIT_ARGS = 1,
    ENDLESS_FW_DETAIL_INIT_PARAMS = 2,
    ENDLESS_FW_DETAIL_INIT_NO_MAPS = 3,
    ENDLESS_FW_DETAIL_INIT_RATE = 4,   /* value = rate [Hz] */
    ENDLESS_FW_DETAIL_INIT_PERIOD = 5, /* value = period [us] */
    ENDLESS_FW_DETAIL_INIT_CONTROL = 6,
    ENDLESS_FW_DETAIL_INIT_MODEL = 7,     /* arg = model field */
    ENDLESS_FW_DETAIL_INIT_BUS_COUNT = 8, /* value = buses */
    ENDLESS_FW_DETAIL_INIT_NODE = 9,      /* aux[0] = bus, value = node */
    ENDLESS_FW_DETAIL_INIT_SHARED = 10, /* aux[0] = other cable index, aux[1] = bus, value = node */
    ENDLESS_FW_DETAIL_INIT_WINCH = 11,
    ENDLESS_FW_DETAIL_INIT_WINCH_LIMITS = 12,
    ENDLESS_FW_DETAIL_INIT_BUS_LOAD = 13, /* bus, value = load, limit = limit (fractions) */
    ENDLESS_FW_DETAIL_INIT_BUS_PARAMS = 14,
    ENDLESS_FW_DETAIL_INIT_MASTER_NODE = 15, /* value = master node, aux[0] = bus */
    ENDLESS_FW_DETAIL_INIT_HOME = 16,        /* cable: home count + range beyond int32 */
    /* value = producer [ms], aux[0] = heartbeat timeout [ms], aux[1] = period [us] */
    ENDLESS_FW_DETAIL_INIT_HEARTBEAT = 17,
    ENDLESS_FW_DETAIL_INIT_CALIBRATION = 18, /* cable: value = home count, aux[0] = length
                                                [m], aux[1] = position actual [counts] */
    ENDLESS_FW_DETAIL_FORCE_OVERLOAD = 1     /* 120: above the overload limit (0: slack) */
};

#define ENDLESS_FW_EVENT_AUX 4

/* One event: numbers only (the LCM endless_event_t without utime and text, which the port
 * adds). */
typedef struct {
    int64_t cycle;
    int16_t code;    /* endless_fw_event_code_t */
    int8_t severity; /* endless_fw_severity_t */
    int8_t state;    /* firmware state after the event */
    int16_t cable;   /* cable index 0.., or -1 */
    int8_t bus;      /* bus index, or -1 */
    int8_t node;     /* CANopen node id, or -1 */
    uint8_t detail;  /* ENDLESS_FW_DETAIL_* of the code, 0: the plain case */
    int16_t arg;     /* a small enumerated argument (a status, a state, an axis, ...) */
    double value;
    double limit;
    double aux[ENDLESS_FW_EVENT_AUX];
} endless_fw_event_t;

/* One line of the text table: the template of (code, detail). Placeholders in braces:
 * {cable} (1-based), {node}, {bus}, {busname}, {state} (the state after the event), {prev}
 * (value as a state), {value}, {limit}, {aux0}..{aux3}, {arg}, each optionally with a
 * format after a colon: a printf conversion for one number (%.3f, %u, %04X; integer
 * conversions take the number rounded toward zero) or a name table for an integer: status,
 * fdreason, cia, axis, verdict, command, modelfield, state. */
typedef struct {
    int16_t code;
    uint8_t detail;
    const char *text;
} endless_fw_event_template_t;

/* The whole table (n entries); for documentation and tests. */
const endless_fw_event_template_t *endless_fw_event_templates(size_t *n);

/* The text of an event: its template filled in, NUL-terminated, truncated to size. bus_names
 * (may be NULL) names the buses for {busname} (n_buses entries). Returns the length the
 * whole text has (as snprintf). Host and port; not in the control loop. */
size_t endless_fw_event_text(const endless_fw_event_t *e, const char *const *bus_names,
                             uint8_t n_buses, char *buf, size_t size);

#ifdef __cplusplus
}
#endif

#endif
