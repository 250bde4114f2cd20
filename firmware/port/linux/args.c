/* Command line of endless-fw (args.h). */
#include "args.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: endless-fw --image FILE --can IF[,IF...] [--trajectory SPEC] [--rate HZ]\n"
    "                  [--lcm URL|off] [--channel PREFIX] [--decimation N]\n"
    "                  [--rt LOOP[,PUB[,LOG]]] [--cpu LOOP[,PUB[,LOG]]] [--allow-non-rt]\n"
    "                  [--duration S] [--max-overruns N] [--master-node N] [--hold-on-fault]\n"
    "                  [--calibration FILE | --pre-homed] [--calibrate X,Y,Z[,R,P,Y]]\n"
    "                  [--quiet]\n"
    "  --image FILE       robot image written by `endless pack` (the only configuration)\n"
    "  --can IF,...       one SocketCAN interface per bus of the image, in its bus order\n"
    "  --trajectory SPEC  turn[:X,Y,Z[,DURATION_S[,TURNS]]]  (default turn:0,0,1.5,20,1)\n"
    "                     hold[:X,Y,Z[,DURATION_S]]          (default hold:0,0,1.5,10)\n"
    "                     FILE: CSV lines t,x,y,z,roll,pitch,yaw [s, m, rad];\n"
    "                     a header may name deg: t,x,y,z,roll_deg,pitch_deg,yaw_deg\n"
    "  --rate HZ          loop rate (default: the image's control rate)\n"
    "  --lcm URL|off      LCM provider (default: LCM's default URL); off: no telemetry\n"
    "  --channel PREFIX   LCM channels PREFIX_TELEMETRY and PREFIX_EVENT (default ENDLESS)\n"
    "  --decimation N     publish telemetry every N cycles (default 10); events always\n"
    "  --rt LOOP[,PUB[,LOG]]  SCHED_FIFO priorities 1..99 of the loop (default 80, above\n"
    "                     PREEMPT_RT's IRQ threads at 50), the telemetry publisher and the\n"
    "                     logger (default 0: normal scheduling; each below the loop's)\n"
    "  --cpu LOOP[,PUB[,LOG]]  the CPU each of those threads runs on (- or absent: any)\n"
    "  --allow-non-rt     run even if memory cannot be locked or SCHED_FIFO is refused\n"
    "                     (a warning each); needed for --rt 0 (normal scheduling)\n"
    "  --duration S       controlled stop after S seconds (default: end of the trajectory)\n"
    "  --max-overruns N   fault after N loop overruns within one second (1..32, default 5)\n"
    "  --master-node N    the master's CANopen node id, heartbeat 0x700 + N (1..127,\n"
    "                     default 127; not a drive's node)\n"
    "  --hold-on-fault    on a fault stay in FAULT (drives quick-stopped) until SIGUSR1\n"
    "                     (fault reset, re-enable, resume) or SIGINT/SIGTERM; default: stop\n"
    "  --calibration FILE the drives' calibration (default: the image's path with .img\n"
    "                     replaced by .calib); a run refuses a missing file, another\n"
    "                     robot or image, a drive whose bus, node or 0x1018 differ\n"
    "  --pre-homed        no calibration: the drives already count from the image's\n"
    "                     home_cnt (a simulator or drives homed by their own procedure)\n"
    "  --calibrate X,Y,Z[,ROLL,PITCH,YAW]  the platform stands at this pose [m, rad]: run\n"
    "                     the start-up, read every drive's position, write the\n"
    "                     calibration file (atomically) and exit; enables nothing\n"
    "  --quiet            only warnings, errors and the summary line\n"
    "exit codes: 0 completed or stopped on request, 2 usage or input error, 3 configuration\n"
    "refused (image, bus load, trajectory), 4 fault stop, 5 system error (CAN, LCM, clock)\n";

const char *endless_fwargs_usage(void)
{
    return usage;
}

static endless_status_t bad(char *msg, size_t msg_len, const char *fmt, ...)
{
    if (msg != NULL && msg_len > 0) {
        va_list ap;
        va_start(ap, fmt);
        (void)vsnprintf(msg, msg_len, fmt, ap);
        va_end(ap);
    }
    return ENDLESS_E_ARG;
}

/* A whole-string finite number. */
static int to_double(const char *s, double *v)
{
    if (s == NULL || *s == '\0') {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    double x = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(x)) {
        return 0;
    }
    *v = x;
    return 1;
}

static int to_long(const char *s, long *v)
{
    if (s == NULL || *s == '\0') {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    long x = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE) {
        return 0;
    }
    *v = x;
    return 1;
}

static endless_status_t parse_can(const char *v, endless_fwargs_t *out, char *msg, size_t msg_len)
{
    out->n_can = 0;
    const char *p = v;
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t n = comma ? (size_t)(comma - p) : strlen(p);
        if (n == 0) {
            return bad(msg, msg_len, "--can: empty interface name in '%s'", v);
        }
        if (n >= ENDLESS_FWARGS_IFNAME_LEN) {
            return bad(msg, msg_len, "--can: interface name '%.*s' longer than %d characters",
                       (int)n, p, ENDLESS_FWARGS_IFNAME_LEN - 1);
        }
        if (out->n_can == ENDLESS_FWARGS_MAX_BUSES) {
            return bad(msg, msg_len, "--can: more than %d interfaces in '%s'",
                       ENDLESS_FWARGS_MAX_BUSES, v);
        }
        for (size_t i = 0; i < n; ++i) {
            if (p[i] == '/' || p[i] == ' ' || p[i] == ':') {
                return bad(msg, msg_len, "--can: '%.*s' is not an interface name", (int)n, p);
            }
        }
        memcpy(out->can[out->n_can], p, n);
        out->can[out->n_can][n] = '\0';
        for (uint32_t j = 0; j < out->n_can; ++j) {
            if (strcmp(out->can[j], out->can[out->n_can]) == 0) {
                return bad(msg, msg_len, "--can: interface '%s' given twice", out->can[j]);
            }
        }
        ++out->n_can;
        if (comma == NULL) {
            return ENDLESS_OK;
        }
        p = comma + 1;
    }
}

/* turn[:X,Y,Z[,D[,T]]] or hold[:X,Y,Z[,D]]; anything else is a file name. */
/* comma-separated finite numbers of option opt into f[0, cap); *n = how many. More than cap:
 * ENDLESS_E_RANGE with no message (the caller says what the option takes). */
static endless_status_t parse_numbers(const char *opt, const char *v, const char *p, int cap,
                                      double f[], int *n, char *msg, size_t msg_len)
{
    char field[64];
    *n = 0;
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if (*n == cap) {
            return ENDLESS_E_RANGE;
        }
        if (len == 0 || len >= sizeof field) {
            return bad(msg, msg_len, "%s: field %d of '%s' is empty or too long", opt, *n + 1, v);
        }
        memcpy(field, p, len);
        field[len] = '\0';
        if (!to_double(field, &f[*n])) {
            return bad(msg, msg_len, "%s: field %d of '%s' ('%s') is not a finite number", opt,
                       *n + 1, v, field);
        }
        ++*n;
        if (comma == NULL) {
            return ENDLESS_OK;
        }
        p = comma + 1;
    }
}

/* --calibrate X,Y,Z[,ROLL,PITCH,YAW] [m, rad] */
static endless_status_t parse_pose(const char *v, endless_fwargs_t *out, char *msg, size_t msg_len)
{
    int n = 0;
    double f[6] = {0};
    endless_status_t st = parse_numbers("--calibrate", v, v, 6, f, &n, msg, msg_len);
    if (st == ENDLESS_E_RANGE || (st == ENDLESS_OK && n != 3 && n != 6)) {
        return bad(msg, msg_len,
                   "--calibrate: '%s' is not X,Y,Z or X,Y,Z,ROLL,PITCH,YAW [m, rad] (%d numbers)",
                   v, n);
    }
    if (st != ENDLESS_OK) {
        return st;
    }
    memcpy(out->calib_pose, f, sizeof f);
    out->calibrate = 1;
    return ENDLESS_OK;
}

static endless_status_t parse_traj(const char *v, endless_fwargs_t *out, char *msg, size_t msg_len)
{
    int turn = strncmp(v, "turn", 4) == 0 && (v[4] == '\0' || v[4] == ':');
    int hold = strncmp(v, "hold", 4) == 0 && (v[4] == '\0' || v[4] == ':');
    if (!turn && !hold) {
        if (*v == '\0') {
            return bad(msg, msg_len, "--trajectory: empty value");
        }
        out->traj = ENDLESS_FWARGS_TRAJ_FILE;
        out->traj_path = v;
        return ENDLESS_OK;
    }
    out->traj = turn ? ENDLESS_FWARGS_TRAJ_TURN : ENDLESS_FWARGS_TRAJ_HOLD;
    out->traj_duration_s = turn ? ENDLESS_FWARGS_DEFAULT_TURN_S : ENDLESS_FWARGS_DEFAULT_HOLD_S;
    if (v[4] == '\0') {
        return ENDLESS_OK;
    }
    const char *name = turn ? "turn" : "hold";
    const int max_fields = turn ? 5 : 4;
    double f[5] = {0};
    int n = 0;
    endless_status_t st = parse_numbers("--trajectory", v, v + 5, max_fields, f, &n, msg, msg_len);
    if (st == ENDLESS_E_RANGE) {
        return bad(msg, msg_len, "--trajectory: %s takes at most %d numbers (%s) in '%s'", name,
                   max_fields, turn ? "X,Y,Z,DURATION_S,TURNS" : "X,Y,Z,DURATION_S", v);
    }
    if (st != ENDLESS_OK) {
        return st;
    }
    if (n < 3) {
        return bad(msg, msg_len, "--trajectory: %s needs X,Y,Z (got %d number%s in '%s')", name, n,
                   n == 1 ? "" : "s", v);
    }
    out->traj_position_m[0] = f[0];
    out->traj_position_m[1] = f[1];
    out->traj_position_m[2] = f[2];
    if (n >= 4) {
        if (!(f[3] > 0.0 && f[3] <= 1e6)) {
            return bad(msg, msg_len, "--trajectory: duration %g s in '%s' is not in (0, 1e6]", f[3],
                       v);
        }
        out->traj_duration_s = f[3];
    }
    if (n == 5) {
        if (f[4] == 0.0 || fabs(f[4]) > 1000.0) {
            return bad(msg, msg_len,
                       "--trajectory: turns %g in '%s' must be non-zero, |turns| <= 1000", f[4], v);
        }
        out->traj_turns = f[4];
    }
    return ENDLESS_OK;
}

/* LOOP[,PUB[,LOG]]: up to three integers in lo..hi, '-' or an absent field for "not given"
 * (none: -1 for --cpu, 0 for --rt, whose loop field may not be '-'); the loop's field is
 * required */
static endless_status_t parse_threads(const char *v, const char *opt, long lo, long hi, int none,
                                      int out[3], char *msg, size_t msg_len)
{
    static const char *const who[3] = {"loop", "publisher", "logger"};
    out[0] = out[1] = out[2] = none;
    const char *p = v;
    for (int k = 0; k < 3; k++) {
        const char *e = strchr(p, ',');
        const size_t n = (e != NULL) ? (size_t)(e - p) : strlen(p);
        char buf[24];
        if (n >= sizeof buf) {
            return bad(msg, msg_len, "%s: the %s's value '%.24s...' is too long", opt, who[k], p);
        }
        memcpy(buf, p, n);
        buf[n] = '\0';
        long l = 0;
        if (n == 0 || strcmp(buf, "-") == 0) {
            if (k == 0 && (n == 0 || none == 0)) {
                return bad(msg, msg_len, "%s: empty value for the loop in '%s'", opt, v);
            }
        } else if (!to_long(buf, &l)) {
            return bad(msg, msg_len, "%s: the %s's '%s' is not an integer", opt, who[k], buf);
        } else if (l < lo || l > hi) {
            return bad(msg, msg_len, "%s: the %s's %s is not in %ld..%ld", opt, who[k], buf, lo,
                       hi);
        } else {
            out[k] = (int)l;
        }
        if (e == NULL) {
            return ENDLESS_OK;
        }
        p = e + 1;
    }
    return bad(msg, msg_len, "%s: more than three values in '%s' (loop, publisher, logger)", opt,
               v);
}

endless_status_t endless_fwargs_parse(int argc, char *const argv[], endless_fwargs_t *out,
                                      char *msg, size_t msg_len)
{
    if (msg != NULL && msg_len > 0) {
        msg[0] = '\0';
    }
    if (out == NULL || argv == NULL || argc < 1) {
        return bad(msg, msg_len, "internal: no arguments");
    }
    memset(out, 0, sizeof *out);
    out->traj = ENDLESS_FWARGS_TRAJ_TURN;
    out->traj_position_m[2] = 1.5;
    out->traj_duration_s = ENDLESS_FWARGS_DEFAULT_TURN_S;
    out->traj_turns = 1.0;
    out->decimation = ENDLESS_FWARGS_DEFAULT_DECIMATION;
    out->rt_prio = ENDLESS_FWARGS_DEFAULT_RT_PRIO;
    out->rt_prio_thread[0] = ENDLESS_FWARGS_DEFAULT_RT_PRIO;
    for (int k = 0; k < 3; k++) {
        out->cpu[k] = -1;
    }

    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            out->help = 1;
            return ENDLESS_OK;
        }
    }
    int seen_image = 0, seen_can = 0, seen_traj = 0, seen_rate = 0, seen_lcm = 0, seen_dec = 0,
        seen_rt = 0, seen_cpu = 0, seen_dur = 0, seen_channel = 0, seen_overruns = 0,
        seen_master = 0, seen_calibrate = 0, seen_calibration = 0;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        if (strcmp(a, "--quiet") == 0) {
            out->quiet = 1;
            continue;
        }
        if (strcmp(a, "--hold-on-fault") == 0) {
            out->hold_on_fault = 1;
            continue;
        }
        if (strcmp(a, "--allow-non-rt") == 0) {
            out->allow_non_rt = 1;
            continue;
        }
        if (strcmp(a, "--pre-homed") == 0) {
            out->pre_homed = 1;
            continue;
        }
        if (strncmp(a, "--", 2) != 0) {
            return bad(msg, msg_len, "unexpected argument '%s' (options start with --; see --help)",
                       a);
        }
        char name[32];
        const char *eq = strchr(a, '=');
        size_t nlen = eq ? (size_t)(eq - a) : strlen(a);
        if (nlen >= sizeof name) {
            return bad(msg, msg_len, "unknown option '%.40s' (see --help)", a);
        }
        memcpy(name, a, nlen);
        name[nlen] = '\0';
        int *seen = NULL;
        if (strcmp(name, "--image") == 0) {
            seen = &seen_image;
        } else if (strcmp(name, "--can") == 0) {
            seen = &seen_can;
        } else if (strcmp(name, "--trajectory") == 0) {
            seen = &seen_traj;
        } else if (strcmp(name, "--rate") == 0) {
            seen = &seen_rate;
        } else if (strcmp(name, "--lcm") == 0) {
            seen = &seen_lcm;
        } else if (strcmp(name, "--decimation") == 0) {
            seen = &seen_dec;
        } else if (strcmp(name, "--rt") == 0) {
            seen = &seen_rt;
        } else if (strcmp(name, "--cpu") == 0) {
            seen = &seen_cpu;
        } else if (strcmp(name, "--duration") == 0) {
            seen = &seen_dur;
        } else if (strcmp(name, "--channel") == 0) {
            seen = &seen_channel;
        } else if (strcmp(name, "--max-overruns") == 0) {
            seen = &seen_overruns;
        } else if (strcmp(name, "--master-node") == 0) {
            seen = &seen_master;
        } else if (strcmp(name, "--calibrate") == 0) {
            seen = &seen_calibrate;
        } else if (strcmp(name, "--calibration") == 0) {
            seen = &seen_calibration;
        } else {
            return bad(msg, msg_len, "unknown option '%s' (see --help)", name);
        }
        if (*seen) {
            return bad(msg, msg_len, "%s given twice", name);
        }
        *seen = 1;
        const char *v;
        if (eq != NULL) {
            v = eq + 1;
        } else {
            if (i + 1 >= argc) {
                return bad(msg, msg_len, "%s needs a value", name);
            }
            v = argv[++i];
        }
        double d = 0.0;
        long l = 0;
        if (seen == &seen_image) {
            if (*v == '\0') {
                return bad(msg, msg_len, "--image: empty file name");
            }
            out->image_path = v;
        } else if (seen == &seen_can) {
            endless_status_t st = parse_can(v, out, msg, msg_len);
            if (st != ENDLESS_OK) {
                return st;
            }
        } else if (seen == &seen_traj) {
            endless_status_t st = parse_traj(v, out, msg, msg_len);
            if (st != ENDLESS_OK) {
                return st;
            }
        } else if (seen == &seen_rate) {
            if (!to_double(v, &d)) {
                return bad(msg, msg_len, "--rate: '%s' is not a finite number", v);
            }
            /* below 1 Hz the period (a few seconds at most in 0x60C2) cannot be expressed */
            if (!(d >= 1.0 && d <= ENDLESS_FWARGS_MAX_RATE_HZ)) {
                return bad(msg, msg_len, "--rate: %s Hz is not in [1, %g]", v,
                           ENDLESS_FWARGS_MAX_RATE_HZ);
            }
            out->rate_hz = d;
        } else if (seen == &seen_lcm) {
            if (*v == '\0') {
                return bad(msg, msg_len, "--lcm: empty URL (give a URL or 'off')");
            }
            if (strcmp(v, "off") == 0) {
                out->lcm_off = 1;
            } else if (strstr(v, "://") == NULL) {
                return bad(msg, msg_len,
                           "--lcm: '%s' is not a URL (provider://address?options) or 'off'", v);
            } else {
                out->lcm_url = v;
            }
        } else if (seen == &seen_dec) {
            if (!to_long(v, &l)) {
                return bad(msg, msg_len, "--decimation: '%s' is not an integer", v);
            }
            if (l < 1 || l > 1000000) {
                return bad(msg, msg_len, "--decimation: %s is not in 1..1000000", v);
            }
            out->decimation = (uint32_t)l;
        } else if (seen == &seen_rt) {
            endless_status_t st =
                parse_threads(v, "--rt", 0, 99, 0, out->rt_prio_thread, msg, msg_len);
            if (st != ENDLESS_OK) {
                return st;
            }
            out->rt_prio = out->rt_prio_thread[0];
            for (int k = 1; k < 3; k++) {
                if (out->rt_prio_thread[k] > 0 && out->rt_prio_thread[k] >= out->rt_prio) {
                    return bad(
                        msg, msg_len, "--rt: the %s's priority %d is not below the loop's %d",
                        k == 1 ? "publisher" : "logger", out->rt_prio_thread[k], out->rt_prio);
                }
            }
        } else if (seen == &seen_cpu) {
            endless_status_t st = parse_threads(v, "--cpu", 0, 1023, -1, out->cpu, msg, msg_len);
            if (st != ENDLESS_OK) {
                return st;
            }
        } else if (seen == &seen_overruns) {
            if (!to_long(v, &l)) {
                return bad(msg, msg_len, "--max-overruns: '%s' is not an integer", v);
            }
            if (l < 1 || l > 32) {
                return bad(msg, msg_len, "--max-overruns: %s is not in 1..32", v);
            }
            out->max_overruns = (uint32_t)l;
        } else if (seen == &seen_master) {
            if (!to_long(v, &l)) {
                return bad(msg, msg_len, "--master-node: '%s' is not an integer", v);
            }
            if (l < 1 || l > 127) {
                return bad(msg, msg_len, "--master-node: %s is not a node id in 1..127", v);
            }
            out->master_node = (uint8_t)l;
        } else if (seen == &seen_calibrate) {
            endless_status_t st = parse_pose(v, out, msg, msg_len);
            if (st != ENDLESS_OK) {
                return st;
            }
        } else if (seen == &seen_calibration) {
            if (*v == '\0') {
                return bad(msg, msg_len, "--calibration: empty file name");
            }
            out->calib_path = v;
        } else if (seen == &seen_channel) {
            size_t n = strlen(v);
            if (n == 0 || n > 48) {
                return bad(msg, msg_len, "--channel: prefix '%s' must have 1..48 characters", v);
            }
            for (size_t k = 0; k < n; ++k) {
                char c = v[k];
                if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                      c == '_' || c == '-' || c == '.' || c == '/')) {
                    return bad(
                        msg, msg_len,
                        "--channel: '%c' in '%s' is not a letter, digit, '_', '-', '.' or '/'", c,
                        v);
                }
            }
            out->channel = v;
        } else {
            if (!to_double(v, &d)) {
                return bad(msg, msg_len, "--duration: '%s' is not a finite number", v);
            }
            if (!(d > 0.0 && d <= 1e6)) {
                return bad(msg, msg_len, "--duration: %s s is not in (0, 1e6]", v);
            }
            out->duration_s = d;
        }
    }
    if (!seen_image) {
        return bad(msg, msg_len, "--image is required (see --help)");
    }
    if (!seen_can) {
        return bad(msg, msg_len, "--can is required (see --help)");
    }
    if (out->pre_homed && (seen_calibration || seen_calibrate)) {
        return bad(msg, msg_len, "--pre-homed reads no calibration: not with %s",
                   seen_calibrate ? "--calibrate" : "--calibration");
    }
    if (seen_calibrate && (seen_traj || seen_dur)) {
        return bad(msg, msg_len, "--calibrate moves nothing: not with %s",
                   seen_traj ? "--trajectory" : "--duration");
    }
    if (out->rt_prio == 0 && !out->allow_non_rt) {
        return bad(msg, msg_len,
                   "--rt 0 (normal scheduling) needs --allow-non-rt: the loop would not be "
                   "real-time");
    }
    return ENDLESS_OK;
}
