/* States, event names and the one table of event texts (events.h). */
#include "endless/protocol/events.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "endless/forces.h"
#include "endless/model.h"
#include "endless/protocol/canopen.h"
#include "endless/status.h"

const char *endless_fw_state_str(endless_fw_state_t state)
{
    switch (state) {
    case ENDLESS_FW_STATE_INIT: return "INIT";
    case ENDLESS_FW_STATE_PREOP: return "PREOP";
    case ENDLESS_FW_STATE_ENABLING: return "ENABLING";
    case ENDLESS_FW_STATE_READY: return "READY";
    case ENDLESS_FW_STATE_RUNNING: return "RUNNING";
    case ENDLESS_FW_STATE_STOPPING: return "STOPPING";
    case ENDLESS_FW_STATE_STOPPED: return "STOPPED";
    case ENDLESS_FW_STATE_FAULT: return "FAULT";
    case ENDLESS_FW_STATE_CHECKING: return "CHECKING";
    case ENDLESS_FW_STATE_QUITTING: return "QUITTING";
    case ENDLESS_FW_STATE_SHUTDOWN: return "SHUTDOWN";
    }
    return "unknown";
}

const char *endless_fw_event_str(endless_fw_event_code_t code)
{
    switch (code) {
    case ENDLESS_FW_EV_STATE: return "state change";
    case ENDLESS_FW_EV_DRIVE_SEEN: return "drive seen";
    case ENDLESS_FW_EV_DRIVE_CONFIGURED: return "drive configured";
    case ENDLESS_FW_EV_TRAJ_ACCEPTED: return "trajectory accepted";
    case ENDLESS_FW_EV_TRAJ_DONE: return "trajectory done";
    case ENDLESS_FW_EV_APPROACH: return "approach";
    case ENDLESS_FW_EV_FAULT_RESET: return "fault reset";
    case ENDLESS_FW_EV_DRIVE_PROBED: return "drive probed";
    case ENDLESS_FW_EV_BUS_RESTARTED: return "bus restarted";
    case ENDLESS_FW_EV_TRAJ_REFUSED: return "trajectory refused";
    case ENDLESS_FW_EV_COMMAND_IGNORED: return "command ignored";
    case ENDLESS_FW_EV_TORQUE_SATURATED: return "torque offset saturated";
    case ENDLESS_FW_EV_RX_DROPPED: return "received frames dropped";
    case ENDLESS_FW_EV_EMCY_CLEARED: return "emergency cleared";
    case ENDLESS_FW_EV_EMCY_WARNING: return "emergency warning";
    case ENDLESS_FW_EV_FORCES_INFEASIBLE: return "force distribution infeasible";
    case ENDLESS_FW_EV_NONFINITE: return "non-finite value";
    case ENDLESS_FW_EV_OUTSIDE_MAPS: return "pose outside the maps";
    case ENDLESS_FW_EV_CABLE_SPEED: return "cable speed limit";
    case ENDLESS_FW_EV_TRACKING: return "tracking error";
    case ENDLESS_FW_EV_DRIVE_FAULT: return "drive fault";
    case ENDLESS_FW_EV_EMCY: return "emergency message";
    case ENDLESS_FW_EV_HEARTBEAT_TIMEOUT: return "heartbeat timeout";
    case ENDLESS_FW_EV_BUS_OFF: return "bus off";
    case ENDLESS_FW_EV_ERROR_FRAMES: return "error-frame storm";
    case ENDLESS_FW_EV_OVERRUNS: return "repeated loop overruns";
    case ENDLESS_FW_EV_SDO: return "SDO configuration failed";
    case ENDLESS_FW_EV_DRIVE_STATE: return "drive state lost";
    case ENDLESS_FW_EV_ENABLE_TIMEOUT: return "enable timeout";
    case ENDLESS_FW_EV_BOOT_TIMEOUT: return "boot timeout";
    case ENDLESS_FW_EV_RPDO_REFUSED: return "RPDO value refused";
    case ENDLESS_FW_EV_FK: return "forward kinematics failed";
    case ENDLESS_FW_EV_IK: return "inverse kinematics failed";
    case ENDLESS_FW_EV_INIT_REFUSED: return "configuration refused";
    case ENDLESS_FW_EV_FEEDBACK_STALE: return "stale feedback";
    case ENDLESS_FW_EV_FORCE_MEASURED: return "measured cable force";
    case ENDLESS_FW_EV_DRIVE_MISMATCH: return "drive mismatch";
    }
    return "unknown";
}

endless_fw_severity_t endless_fw_event_severity(endless_fw_event_code_t code)
{
    if ((int)code >= 100) {
        return ENDLESS_FW_SEV_FAULT;
    }
    return ((int)code >= 20) ? ENDLESS_FW_SEV_WARNING : ENDLESS_FW_SEV_INFO;
}

/* ---- the table ----------------------------------------------------------------------------- */

#define SAMPLE "sample {aux0:%u} at t={value:%.3f} s: "

static const endless_fw_event_template_t k_templates[] = {
    {ENDLESS_FW_EV_STATE, 0, "{prev} -> {state}"},
    {ENDLESS_FW_EV_DRIVE_SEEN, 0, "cable {cable}: drive node {node} seen (state 0x{value:%02X})"},
    {ENDLESS_FW_EV_DRIVE_CONFIGURED, 0,
     "cable {cable}: node {node} configured (CSP, heartbeat {aux0:%u} ms, period {aux1:%u} us)"},
    {ENDLESS_FW_EV_TRAJ_ACCEPTED, 0, "trajectory accepted: {value:%u} samples, {limit:%.3f} s"},
    {ENDLESS_FW_EV_TRAJ_DONE, 0, "trajectory done at t={value:%.3f} s"},
    {ENDLESS_FW_EV_APPROACH, 0,
     "approach of {aux0:%.3f} s prepended: measured pose {value:%.4f} m from the first sample"},
    {ENDLESS_FW_EV_FAULT_RESET, 0, "fault reset"},
    {ENDLESS_FW_EV_BUS_RESTARTED, 0,
     "bus {bus} ({busname}) restarted after bus-off: its drives are probed again at the fault "
     "reset"},
    {ENDLESS_FW_EV_DRIVE_PROBED, 0,
     "cable {cable}: node {node} found \"{arg:cia}\" (statusword 0x{value:%04X}): reset "
     "communication"},
    {ENDLESS_FW_EV_DRIVE_PROBED, ENDLESS_FW_DETAIL_PROBE_KEPT,
     "cable {cable}: node {node} found \"{arg:cia}\" (statusword 0x{value:%04X}): left "
     "enabled, not reset"},
    {ENDLESS_FW_EV_DRIVE_PROBED, ENDLESS_FW_DETAIL_PROBE_SILENT,
     "cable {cable}: node {node} answered no SDO: reset communication"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_PLAN,
     "cannot plan the trajectory ({arg:status})"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_NONFINITE, SAMPLE "pose not finite"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_MAP_CHECK,
     SAMPLE "map check failed ({arg:status})"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_POSITION,
     SAMPLE "position ({aux1:%.3f}, {aux2:%.3f}, {aux3:%.3f}) m {arg:verdict}"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_ORIENTATION,
     SAMPLE "{arg:axis} {aux1:%.4g} rad outside the maps' orientation set"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_IK,
     SAMPLE "inverse kinematics: {arg:status}"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_WINCH_RANGE,
     SAMPLE "cable {cable} length {aux1:%.4f} m out of the winch range"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_SPEED,
     SAMPLE "cable {cable} speed {aux1:%.4f} m/s above {limit:%.4f} m/s"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_ACCEL,
     SAMPLE "cable {cable} acceleration {aux1:%.3f} m/s^2 above {limit:%.3f}"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_FORCES,
     SAMPLE "no force distribution ({arg:fdreason})"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_DURATION,
     "a plan of {value:%.6g} s is longer than the {limit:%.6g} s a pre-check may cover"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_TOO_FAST,
     "cable {cable} may move at up to {aux1:%.4g} m/s between samples, over 4 times its limit "
     "{limit:%.4g} m/s: faster than the loop can represent"},
    {ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_TURN_RATE,
     "the platform may turn {aux1:%.4g} rad in one period (limit {limit:%.3g} rad): faster than "
     "the "
     "loop can represent"},
    {ENDLESS_FW_EV_COMMAND_IGNORED, 0, "{value:command} ignored in {state}"},
    {ENDLESS_FW_EV_COMMAND_IGNORED, ENDLESS_FW_DETAIL_NO_TRAJECTORY,
     "start ignored: no trajectory set"},
    {ENDLESS_FW_EV_TORQUE_SATURATED, 0, "cable {cable}: torque offset saturated at {value:%.1f} N"},
    {ENDLESS_FW_EV_RX_DROPPED, 0, "{value:%u} received frames over the per-step maximum dropped"},
    {ENDLESS_FW_EV_EMCY_CLEARED, 0, "cable {cable}: drive node {node} error reset"},
    {ENDLESS_FW_EV_EMCY_WARNING, 0,
     "cable {cable}: EMCY warning from node {node}, error code 0x{value:%04X}, register "
     "0x{limit:%02X}"},
    {ENDLESS_FW_EV_FORCES_INFEASIBLE, 0,
     "no force distribution at ({aux0:%.3f}, {aux1:%.3f}, {aux2:%.3f}) m: {value:fdreason}"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_POSE, "commanded pose not finite"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_IK, "inverse kinematics: non-finite"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_LENGTH, "cable {cable} length not finite"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_FORCES, "force distribution: non-finite"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_FORCE, "cable {cable} force not finite"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_FK, "forward kinematics: non-finite pose"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_TRACKING, "tracking error not finite"},
    {ENDLESS_FW_EV_NONFINITE, ENDLESS_FW_DETAIL_NF_SAMPLE,
     "trajectory sample at {value:%.3f} s: {arg:status}"},
    {ENDLESS_FW_EV_OUTSIDE_MAPS, 0,
     "commanded position ({aux0:%.3f}, {aux1:%.3f}, {aux2:%.3f}) m {value:verdict}"},
    {ENDLESS_FW_EV_OUTSIDE_MAPS, ENDLESS_FW_DETAIL_MAPS_ORIENTATION,
     "commanded {arg:axis} {value:%.4g} rad outside the orientation set"},
    {ENDLESS_FW_EV_CABLE_SPEED, 0,
     "cable {cable} speed {value:%.4f} m/s above the limit {limit:%.4f} m/s"},
    {ENDLESS_FW_EV_TRACKING, 0, "tracking error {value:%.4f} m above the tolerance {limit:%.4f} m"},
    {ENDLESS_FW_EV_DRIVE_FAULT, 0,
     "cable {cable}: node {node} reports {arg:cia} (statusword 0x{value:%04X})"},
    {ENDLESS_FW_EV_EMCY, 0,
     "cable {cable}: EMCY from node {node}, error code 0x{value:%04X}, register 0x{limit:%02X}"},
    {ENDLESS_FW_EV_HEARTBEAT_TIMEOUT, 0,
     "cable {cable}: no heartbeat from node {node} for {value:%.1f} ms"},
    {ENDLESS_FW_EV_BUS_OFF, 0, "bus {bus} ({busname}) is bus-off"},
    {ENDLESS_FW_EV_ERROR_FRAMES, 0, "bus {bus}: {value:%u} error frames within {aux0:%u} ms"},
    {ENDLESS_FW_EV_OVERRUNS, 0,
     "{value:%u} loop overruns within {aux0:%d} cycles (limit: {limit:%u} per {aux1:%u} cycles)"},
    {ENDLESS_FW_EV_SDO, 0,
     "cable {cable}: node {node} aborted SDO transfer 0x{limit:%04X}:{aux0:%02X} (abort code "
     "0x{value:%08X})"},
    {ENDLESS_FW_EV_SDO, ENDLESS_FW_DETAIL_SDO_TIMEOUT,
     "cable {cable}: node {node} did not answer SDO transfer 0x{limit:%04X}:{aux0:%02X}"},
    {ENDLESS_FW_EV_DRIVE_MISMATCH, ENDLESS_FW_DETAIL_MISMATCH_DEVICE_TYPE,
     "cable {cable}: node {node} is not a CiA 402 drive (0x1000 = 0x{value:%08X}, expected "
     "profile {limit:%u} in the low word)"},
    {ENDLESS_FW_EV_DRIVE_MISMATCH, ENDLESS_FW_DETAIL_MISMATCH_IDENTITY,
     "cable {cable}: node {node} is another drive: 0x1018:{aux1:%02X} = 0x{value:%08X}, "
     "expected 0x{limit:%08X}"},
    {ENDLESS_FW_EV_DRIVE_MISMATCH, ENDLESS_FW_DETAIL_MISMATCH_MODES,
     "cable {cable}: node {node} does not support CSP (0x6502 = 0x{value:%08X})"},
    {ENDLESS_FW_EV_DRIVE_MISMATCH, ENDLESS_FW_DETAIL_MISMATCH_READBACK,
     "cable {cable}: node {node} read back 0x{aux0:%04X}:{aux1:%02X} = 0x{value:%08X}, "
     "written 0x{limit:%08X}"},
    {ENDLESS_FW_EV_DRIVE_STATE, 0, "cable {cable}: node {node} left operation enabled ({arg:cia})"},
    {ENDLESS_FW_EV_DRIVE_STATE, ENDLESS_FW_DETAIL_DRIVE_NMT,
     "cable {cable}: drive node {node} left operational (heartbeat state 0x{value:%02X})"},
    {ENDLESS_FW_EV_ENABLE_TIMEOUT, 0,
     "cable {cable}: node {node} stuck in \"{arg:cia}\" for {limit:%u} ms"},
    {ENDLESS_FW_EV_ENABLE_TIMEOUT, ENDLESS_FW_DETAIL_ENABLE_NO_TPDO,
     "cable {cable}: no TPDO from node {node} within {limit:%u} ms"},
    {ENDLESS_FW_EV_BOOT_TIMEOUT, 0,
     "cable {cable}: no heartbeat from node {node} within {limit:%u} ms"},
    {ENDLESS_FW_EV_BOOT_TIMEOUT, ENDLESS_FW_DETAIL_BOOT_NOT_OPERATIONAL,
     "cable {cable}: node {node} not configured and operational within {limit:%u} ms"},
    {ENDLESS_FW_EV_RPDO_REFUSED, 0,
     "cable {cable}: RPDO refused ({arg:status}): length {value:%.4g} m, force {aux0:%.4g} N"},
    {ENDLESS_FW_EV_FK, 0, "forward kinematics failed ({arg:status}, residual {value:%.3g} m)"},
    {ENDLESS_FW_EV_IK, 0, "inverse kinematics: {arg:status}"},
    {ENDLESS_FW_EV_FEEDBACK_STALE, 0,
     "cable {cable}: no TPDO from node {node} for {value:%u} cycles (limit {limit:%u})"},
    {ENDLESS_FW_EV_FORCE_MEASURED, 0,
     "cable {cable}: slack, measured force {value:%.3g} N below {limit:%.3g} N (node {node})"},
    {ENDLESS_FW_EV_FORCE_MEASURED, ENDLESS_FW_DETAIL_FORCE_OVERLOAD,
     "cable {cable}: overload, measured force {value:%.3g} N above {limit:%.3g} N (node "
     "{node})"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_ARGS, "no firmware state or image"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_PARAMS, "run parameters out of range"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_NO_MAPS,
     "image without workspace or interference map"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_RATE,
     "control rate {value:%.3f} Hz out of (0, 100000]"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_PERIOD,
     "period {value:%u} us not expressible as 0x60C2 (v * 10^e s, v 1..255)"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_CONTROL,
     "image control limits out of range"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_MODEL, "model refused: {arg:modelfield}"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_BUS_COUNT, "bus count {value:%u}"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_NODE,
     "cable {cable}: bus {aux0:%u} / node {value:%u} out of range"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_SHARED,
     "cables {aux0:%u} and {cable} share node {value:%u} on bus {aux1:%u}"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_WINCH,
     "cable {cable}: winch parameters out of range"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_WINCH_LIMITS,
     "cable {cable}: winch speed/accel limits"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_BUS_LOAD,
     "bus {bus} ({busname}) worst-case load {aux0:%.0f} % above the limit {aux1:%.0f} %"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_BUS_PARAMS,
     "bus budget: bad bus parameters"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_MASTER_NODE,
     "master node {value:%u} is also a drive's node on bus {aux0:%u}"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_HOME,
     "cable {cable}: home count and cable range do not fit 32-bit counts"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_HEARTBEAT,
     "heartbeat producer {value:%.0f} ms, sent on {aux1:%.0f} us cycles, does not fit the "
     "consumer timeout {aux0:%.0f} ms"},
    {ENDLESS_FW_EV_INIT_REFUSED, ENDLESS_FW_DETAIL_INIT_CALIBRATION,
     "cable {cable}: calibration refused: position {aux1:%.0f} at length {aux0:%.4f} m gives "
     "home count {value:%.0f}, beyond +-2^30, 32-bit counts or the 0x607D limits"},
};

const endless_fw_event_template_t *endless_fw_event_templates(size_t *n)
{
    if (n != NULL) {
        *n = sizeof k_templates / sizeof k_templates[0];
    }
    return k_templates;
}

static const char *find_template(int16_t code, uint8_t detail)
{
    const size_t n = sizeof k_templates / sizeof k_templates[0];
    for (size_t k = 0; k < n; k++) {
        if (k_templates[k].code == code && k_templates[k].detail == detail) {
            return k_templates[k].text;
        }
    }
    return NULL;
}

/* ---- the formatter ------------------------------------------------------------------------- */

typedef struct {
    char *buf;
    size_t size;
    size_t len; /* the whole length, also past size */
} sink_t;

static void put(sink_t *s, const char *p, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        if (s->len + 1u < s->size) {
            s->buf[s->len] = p[k];
        }
        s->len++;
    }
}

static void puts_(sink_t *s, const char *p)
{
    put(s, p, strlen(p));
}

static const char *axis_name(long a)
{
    return a == 0 ? "roll" : (a == 1 ? "pitch" : (a == 2 ? "yaw" : "axis?"));
}

static const char *verdict_name(long v)
{
    switch (v) {
    case 0: return "inside";
    case 1: return "outside the map grid";
    case 2: return "outside the workspace map";
    case 3: return "in the interference map";
    case 4: return "outside the certified map";
    default: return "unknown verdict";
    }
}

static const char *command_name(long c)
{
    switch (c) {
    case 1: return "start";
    case 2: return "stop";
    case 4: return "fault reset";
    case 8: return "quit";
    default: return "command";
    }
}

/* one placeholder: name[:fmt] */
static void field(sink_t *s, const endless_fw_event_t *e, const char *const *bus_names,
                  uint8_t n_buses, const char *name, size_t name_len, const char *fmt,
                  size_t fmt_len)
{
    char nm[16];
    char fm[16];
    if (name_len >= sizeof nm || fmt_len >= sizeof fm) {
        puts_(s, "{?}");
        return;
    }
    memcpy(nm, name, name_len);
    nm[name_len] = '\0';
    memcpy(fm, fmt, fmt_len);
    fm[fmt_len] = '\0';

    char tmp[64];
    if (strcmp(nm, "cable") == 0) {
        (void)snprintf(tmp, sizeof tmp, "%d", (int)e->cable + 1);
        puts_(s, tmp);
        return;
    }
    if (strcmp(nm, "node") == 0 || strcmp(nm, "bus") == 0) {
        (void)snprintf(tmp, sizeof tmp, "%u", (unsigned)(uint8_t)(nm[0] == 'n' ? e->node : e->bus));
        puts_(s, tmp);
        return;
    }
    if (strcmp(nm, "busname") == 0) {
        const int b = e->bus;
        puts_(s, (bus_names != NULL && b >= 0 && b < (int)n_buses && bus_names[b] != NULL)
                     ? bus_names[b]
                     : "?");
        return;
    }
    if (strcmp(nm, "state") == 0) {
        puts_(s, endless_fw_state_str((endless_fw_state_t)e->state));
        return;
    }
    if (strcmp(nm, "prev") == 0) {
        puts_(s, endless_fw_state_str((endless_fw_state_t)(long)e->value));
        return;
    }
    double v = 0.0;
    if (strcmp(nm, "value") == 0) {
        v = e->value;
    } else if (strcmp(nm, "limit") == 0) {
        v = e->limit;
    } else if (strcmp(nm, "arg") == 0) {
        v = (double)e->arg;
    } else if (strncmp(nm, "aux", 3) == 0 && nm[3] >= '0' &&
               nm[3] < (char)('0' + ENDLESS_FW_EVENT_AUX) && nm[4] == '\0') {
        v = e->aux[nm[3] - '0'];
    } else {
        puts_(s, "{?}");
        return;
    }
    const long iv = isfinite(v) && fabs(v) < 9.2e18 ? (long)v : 0L;
    const char *named = NULL;
    if (strcmp(fm, "status") == 0) {
        named = endless_status_str((endless_status_t)iv);
    } else if (strcmp(fm, "fdreason") == 0) {
        named = endless_fd_reason_str((endless_fd_reason_t)iv);
    } else if (strcmp(fm, "cia") == 0) {
        named = endless_cia402_state_str((endless_cia402_state_t)iv);
    } else if (strcmp(fm, "axis") == 0) {
        named = axis_name(iv);
    } else if (strcmp(fm, "verdict") == 0) {
        named = verdict_name(iv);
    } else if (strcmp(fm, "command") == 0) {
        named = command_name(iv);
    } else if (strcmp(fm, "modelfield") == 0) {
        named = endless_model_field_str((endless_model_field_t)iv);
    } else if (strcmp(fm, "state") == 0) {
        named = endless_fw_state_str((endless_fw_state_t)iv);
    }
    if (named != NULL) {
        puts_(s, named);
        return;
    }
    if (fm[0] == '\0') {
        (void)snprintf(tmp, sizeof tmp, "%g", v);
    } else {
        const char conv = fm[strlen(fm) - 1u];
        if (fm[0] != '%' || strchr(fm + 1, '%') != NULL) {
            puts_(s, "{?}");
            return;
        }
        if (conv == 'd') {
            (void)snprintf(tmp, sizeof tmp, "%ld", iv);
        } else if (conv == 'u' || conv == 'x' || conv == 'X') {
            char f2[20];
            /* the width/precision part of fm, then the conversion with the l modifier */
            const size_t body = strlen(fm) - 1u;
            memcpy(f2, fm, body);
            f2[body] = 'l';
            f2[body + 1u] = conv;
            f2[body + 2u] = '\0';
            (void)snprintf(tmp, sizeof tmp, f2, (unsigned long)iv);
        } else if (conv == 'f' || conv == 'g' || conv == 'e') {
            (void)snprintf(tmp, sizeof tmp, fm, v);
        } else {
            puts_(s, "{?}");
            return;
        }
    }
    puts_(s, tmp);
}

size_t endless_fw_event_text(const endless_fw_event_t *e, const char *const *bus_names,
                             uint8_t n_buses, char *buf, size_t size)
{
    sink_t s = {buf, size, 0};
    if (e == NULL) {
        if (buf != NULL && size > 0u) {
            buf[0] = '\0';
        }
        return 0;
    }
    if (buf == NULL) {
        s.size = 0;
    }
    const char *t = find_template(e->code, e->detail);
    if (t == NULL) {
        t = find_template(e->code, 0);
    }
    if (t == NULL) {
        puts_(&s, endless_fw_event_str((endless_fw_event_code_t)e->code));
    } else {
        const char *p = t;
        while (*p != '\0') {
            if (*p == '{') {
                const char *end = strchr(p, '}');
                if (end == NULL) {
                    puts_(&s, p);
                    break;
                }
                const char *colon = memchr(p, ':', (size_t)(end - p));
                const char *name = p + 1;
                const size_t name_len = (size_t)((colon != NULL ? colon : end) - name);
                const char *fmt = colon != NULL ? colon + 1 : end;
                const size_t fmt_len = (size_t)(end - fmt);
                field(&s, e, bus_names, n_buses, name, name_len, fmt, fmt_len);
                p = end + 1;
            } else {
                put(&s, p, 1);
                p++;
            }
        }
    }
    if (s.size > 0u) {
        s.buf[s.len < s.size ? s.len : s.size - 1u] = '\0';
    }
    return s.len;
}
