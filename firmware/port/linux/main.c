/* endless-fw: the Linux port of the controller firmware (firmware/README.md, "Linux port").
 *
 * Start-up (everything checked before the first frame): arguments, robot image, bus budget,
 * trajectory pre-check; then the CAN sockets, LCM, memory locking and SCHED_FIFO. The loop
 * sleeps to absolute deadlines on CLOCK_MONOTONIC, drains the sockets, sends the SYNC of the
 * cycle's top (endless_fw_sync), runs the portable step (firmware/core), sends its frames
 * (the RPDOs that the next SYNC applies) and hands telemetry and events to the publisher
 * thread. SIGINT/SIGTERM: controlled stop (QUIT: slow down, hold, shut the drives down, NMT
 * pre-operational), then a summary line. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include "args.h"
#include "calibfile.h"
#include "canframe.h"
#include "endless/fw/step.h"
#include "endless/image.h"
#include "socketcan.h"
#include "spsc.h"
#include "supervise.h"
#include "txq.h"
#if ENDLESS_PORT_WITH_LCM
#include <lcm/lcm.h>

#include "publisher.h"
#include "telemetry.h"
#endif

enum {
    EXIT_DONE = 0,    /* trajectory completed, or stopped on request (signal, --duration) */
    EXIT_USAGE = 2,   /* bad argument, unreadable file, malformed trajectory file */
    EXIT_REFUSED = 3, /* image refused, bus load over the limit, trajectory refused */
    EXIT_FAULT = 4,   /* a fault stopped the robot (or the stop did not finish in time) */
    EXIT_SYSTEM = 5   /* CAN socket, LCM, thread or clock failure */
};

#define MAX_IMAGE_BYTES (64u * 1024u * 1024u)
#define MAX_TRAJ_BYTES (8u * 1024u * 1024u)
#define MAX_WAYPOINTS 50000u
#define STOP_GRACE_S 5.0 /* QUIT must reach STOPPED within stop_time_s + this */

static volatile sig_atomic_t g_signal = 0;
static volatile sig_atomic_t g_fault_reset = 0;

static endless_image_t g_img;
static endless_fw_t g_fw;
static endless_fw_output_t g_out;
static endless_fw_frame_t g_rx[ENDLESS_FW_MAX_RX];
static endless_fw_waypoint_t g_wp[MAX_WAYPOINTS];
static endless_socketcan_t g_can[ENDLESS_IMAGE_MAX_BUSES];
static endless_txq_t g_txq[ENDLESS_IMAGE_MAX_BUSES];
static endless_txq_item_t g_batch[ENDLESS_IMAGE_MAX_BUSES][ENDLESS_FW_MAX_TX];
#if ENDLESS_PORT_WITH_LCM
static endless_pub_t g_pub;
#endif

static uint8_t *g_image_buf; /* the image file's bytes: g_img points into them */

/* Every return from main frees what start-up allocated (atexit). */
static void release(void)
{
    free(g_image_buf);
    g_image_buf = NULL;
    for (size_t b = 0; b < ENDLESS_IMAGE_MAX_BUSES; ++b) {
        endless_socketcan_close(&g_can[b]);
    }
}

static void say(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void say(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("endless-fw: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void on_stop(int sig)
{
    g_signal = sig;
}

static void on_usr1(int sig)
{
    (void)sig;
    g_fault_reset = 1;
}

/* Touch the stack the loop may use once, so that no page fault happens in the loop (with
 * mlockall(MCL_FUTURE) the pages stay). */
static void prefault_stack(void)
{
    volatile unsigned char buf[256 * 1024];
    for (size_t i = 0; i < sizeof buf; i += 4096) {
        buf[i] = 0;
    }
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int64_t real_us(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int64_t real_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

#if ENDLESS_PORT_WITH_LCM
static int32_t sat_us(int64_t ns)
{
    int64_t us = ns / 1000;
    if (us > INT32_MAX) {
        return INT32_MAX;
    }
    if (us < INT32_MIN) {
        return INT32_MIN;
    }
    return (int32_t)us;
}
#endif

/* Read a whole file into a malloc'ed buffer (start-up only). 0 on success, else errno. */
static int read_file(const char *path, size_t max, uint8_t **buf, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return errno;
    }
    struct stat st;
    if (fstat(fileno(f), &st) != 0) {
        int e = errno;
        fclose(f);
        return e;
    }
    if (!S_ISREG(st.st_mode)) {
        fclose(f);
        return S_ISDIR(st.st_mode) ? EISDIR : ENOTSUP; /* ENOTSUP: not a regular file */
    }
    if ((uint64_t)st.st_size > max) {
        fclose(f);
        return EFBIG;
    }
    size_t n = (size_t)st.st_size;
    uint8_t *b = malloc(n + 1u);
    if (b == NULL) {
        fclose(f);
        return ENOMEM;
    }
    size_t got = n ? fread(b, 1, n, f) : 0;
    int bad = ferror(f);
    fclose(f);
    if (got != n || bad) {
        free(b);
        return EIO;
    }
    b[n] = 0;
    *buf = b;
    *len = n;
    return 0;
}

static endless_status_t send_frame(void *ctx, const struct canfd_frame *frame, int fd, int *again)
{
    return endless_socketcan_send(ctx, frame, fd, again);
}

/* Lines for stderr leave the loop through a ring and are written by a logger thread: a write
 * to a terminal or a serial console can take milliseconds, which the loop must not wait for.
 * A full ring drops the line and counts it (the summary says how many). */
#define LOG_SLOTS 256
typedef struct {
    int64_t cycle;
    int16_t code; /* event code, 0 for a port line */
    int8_t severity;
    endless_fw_event_t ev; /* an event's numbers: the logger thread makes its text */
    char text[ENDLESS_FW_TEXT_LEN + 32];
} log_line_t;
static const char *g_bus_names[ENDLESS_IMAGE_MAX_BUSES];
static log_line_t g_log_buf[LOG_SLOTS];
static endless_spsc_t g_log;
static _Atomic int g_log_stop;

static void print_line(const log_line_t *l)
{
    static const char *sev[] = {"info", "warning", "FAULT"};
    const char *s = (l->severity >= 0 && l->severity <= 2) ? sev[l->severity] : "?";
    if (l->code != 0) {
        char text[ENDLESS_FW_TEXT_LEN + 32];
        (void)endless_fw_event_text(&l->ev, g_bus_names, g_img.n_buses, text, sizeof text);
        say("cycle %" PRId64 ": %s: %s (%s)", l->cycle, s, text,
            endless_fw_event_str((endless_fw_event_code_t)l->code));
    } else {
        say("cycle %" PRId64 ": %s: %s", l->cycle, s, l->text);
    }
}

static void *logger(void *arg)
{
    (void)arg;
    const struct timespec poll = {0, 20 * 1000 * 1000L};
    log_line_t l;
    for (;;) {
        const int stop = atomic_load(&g_log_stop);
        while (endless_spsc_pop(&g_log, &l)) {
            print_line(&l);
        }
        if (stop) {
            return NULL;
        }
        (void)nanosleep(&poll, NULL);
    }
}

static void log_event(const endless_fw_event_t *ev, int quiet)
{
    if (quiet && ev->severity == ENDLESS_FW_SEV_INFO) {
        return;
    }
    log_line_t l;
    l.cycle = ev->cycle;
    l.code = ev->code;
    l.severity = ev->severity;
    l.ev = *ev;
    l.text[0] = '\0';
    (void)endless_spsc_push(&g_log, &l);
}

static void log_port(int64_t cycle, int8_t severity, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void log_port(int64_t cycle, int8_t severity, const char *fmt, ...)
{
    log_line_t l;
    l.cycle = cycle;
    l.code = 0;
    l.severity = severity;
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(l.text, sizeof l.text, fmt, ap);
    va_end(ap);
    (void)endless_spsc_push(&g_log, &l);
}

/* ---- one run: start-up, cycles, summary --------------------------------------------------- */

/* What a run of endless-fw holds between start-up, its cycles and the summary. */
typedef struct {
    endless_fwargs_t args;
    endless_fw_params_t params;
    endless_fw_bus_budget_t budget;
    endless_fw_traj_t traj;
    uint32_t n_checked;
    double rate_hz;
    pthread_t log_thread;
    int log_started;
#if ENDLESS_PORT_WITH_LCM
    lcm_t *lcm;
#endif
    endless_port_sup_t sup;
    int64_t period_ns;
    int64_t t_start;
    int64_t deadline;
    uint64_t cycles;
    uint64_t overruns;
    int64_t lat_max;
    int64_t compute_max;
    int64_t lat_sum;
    uint64_t rx_pending_cycles;
    int64_t last_drain_ns; /* monotonic start of the last drain that emptied every socket */
    int fail_code;         /* a system or step failure overrides the supervisor's exit code */
    const char *fail_reason;
    uint8_t err_warned[ENDLESS_IMAGE_MAX_BUSES];
    uint32_t image_crc32;  /* of the whole image file: the calibration's tie to it */
    char calib_path[4096]; /* --calibration, or the default next to the image */
    int calibrated;        /* --calibrate: the file is written (or refused) */
    char calib_note[320];  /* the start-up line about the calibration */
} run_t;

static run_t g_run;

/* the image file, parsed, and its buses against --can; 0 or an exit code */
static int load_image(run_t *r)
{
    for (size_t b = 0; b < ENDLESS_IMAGE_MAX_BUSES; ++b) {
        g_can[b].fd = -1;
    }
    (void)atexit(release);
    size_t image_len = 0;
    int e = read_file(r->args.image_path, MAX_IMAGE_BYTES, &g_image_buf, &image_len);
    if (e != 0) {
        say("--image '%s': %s", r->args.image_path,
            e == EFBIG     ? "larger than 64 MiB"
            : e == ENOTSUP ? "not a regular file"
                           : strerror(e));
        return EXIT_USAGE;
    }
    r->image_crc32 = endless_image_crc32(g_image_buf, image_len);
    endless_image_fault_t ifault;
    endless_status_t st = endless_image_parse(g_image_buf, image_len, &g_img, &ifault);
    if (st != ENDLESS_OK) {
        if (ifault.cable >= 0) {
            say("image '%s' refused: %s, field '%s' (cable %d) at byte %" PRIu32,
                r->args.image_path, endless_image_error_str(ifault.reason),
                ifault.field[0] ? ifault.field : "-", ifault.cable, ifault.offset);
        } else {
            say("image '%s' refused: %s, field '%s' at byte %" PRIu32, r->args.image_path,
                endless_image_error_str(ifault.reason), ifault.field[0] ? ifault.field : "-",
                ifault.offset);
        }
        return EXIT_REFUSED;
    }
    if (r->args.n_can != g_img.n_buses) {
        say("--can: %" PRIu32 " interface%s given, image '%s' (%s) has %u bus%s", r->args.n_can,
            r->args.n_can == 1 ? "" : "s", r->args.image_path, g_img.robot_name, g_img.n_buses,
            g_img.n_buses == 1 ? "" : "es");
        return EXIT_USAGE;
    }
    for (uint8_t b = 0; b < g_img.n_buses && b < ENDLESS_IMAGE_MAX_BUSES; ++b) {
        g_bus_names[b] = g_img.buses[b].name;
    }
    return 0;
}

/* run parameters, the bus budget and the firmware state; 0 or an exit code */
static int configure(run_t *r)
{
    endless_fw_params_default(&r->params);
    r->params.rate_hz = r->args.rate_hz;
    if (r->args.max_overruns > 0) {
        r->params.overruns_max = r->args.max_overruns;
    }
    r->params.master_node = r->args.master_node;
    r->params.calibrating = r->args.calibrate ? 1u : 0u;
    r->rate_hz = r->args.rate_hz > 0.0 ? r->args.rate_hz : g_img.control.rate_hz;
    uint16_t hb_ms = r->params.heartbeat_producer_ms;
    if (hb_ms == 0) {
        double h = g_img.control.heartbeat_timeout_ms / 2.0;
        hb_ms = (uint16_t)(h < 1.0 ? 1.0 : (h > 65535.0 ? 65535.0 : h));
    }
    endless_status_t st =
        endless_fw_bus_budget(&g_img, r->rate_hz, hb_ms, r->params.fd_data_bitrate, &r->budget);
    if (st == ENDLESS_E_BUS) {
        int b = r->budget.worst_bus;
        say("bus load refused: bus %d (%s, %" PRIu32
            " bit/s%s) with %u drives at %g Hz needs %.1f %% of "
            "the bus, limit %.1f %%",
            b, g_img.buses[b].name, g_img.buses[b].bitrate, g_img.buses[b].fd ? ", FD" : "",
            r->budget.drives[b], r->rate_hz, 100.0 * r->budget.load[b], 100.0 * r->budget.limit);
        return EXIT_REFUSED;
    }
    if (st != ENDLESS_OK) {
        say("bus budget of image '%s' at %g Hz: %s", r->args.image_path, r->rate_hz,
            endless_status_str(st));
        return EXIT_REFUSED;
    }
    endless_fw_event_t why;
    memset(&why, 0, sizeof why);
    st = endless_fw_init(&g_fw, &g_img, &r->params, &why);
    if (st != ENDLESS_OK) {
        char text[ENDLESS_FW_TEXT_LEN];
        (void)endless_fw_event_text(&why, g_bus_names, g_img.n_buses, text, sizeof text);
        say("configuration refused: %s (%s)", why.code != 0 ? text : "-", endless_status_str(st));
        return EXIT_REFUSED;
    }
    return 0;
}

/* the trajectory of --trajectory, checked whole before anything moves; 0 or an exit code */

/* the angle of a refusal again in degrees when the CSV's header gave that angle in degrees
 * (the core's texts say rad); "" otherwise */
static const char *in_user_unit(const endless_fw_traj_t *t, const endless_fw_event_t *bad)
{
    static char buf[64];
    const double d = 180.0 / 3.14159265358979323846;
    buf[0] = '\0';
    if (bad->code != ENDLESS_FW_EV_TRAJ_REFUSED) {
        return buf;
    }
    if (bad->detail == ENDLESS_FW_DETAIL_REFUSED_ORIENTATION && bad->arg >= 0 && bad->arg < 3 &&
        (t->angle_deg & (1u << bad->arg)) != 0u) {
        (void)snprintf(buf, sizeof buf, " (%.4g deg, as the trajectory gives it)", bad->aux[1] * d);
    } else if (bad->detail == ENDLESS_FW_DETAIL_REFUSED_TURN_RATE && t->angle_deg != 0u) {
        (void)snprintf(buf, sizeof buf, " (%.4g deg in one period, limit %.3g deg)",
                       bad->aux[1] * d, bad->limit * d);
    }
    return buf;
}

/* Progress of a long start-up check on stderr (docs/output.md): nothing for the first
 * second; then on a terminal one line rewritten in place, otherwise a line every 5 s. */
typedef struct {
    double t0, last;
    int tty, shown;
} check_progress_t;

static double mono_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void check_progress(void *ctx, uint32_t done, uint32_t total)
{
    check_progress_t *p = ctx;
    const double now = mono_s();
    if (now - p->t0 < 1.0 || (!p->tty && p->shown && now - p->last < 5.0) || total == 0u) {
        return;
    }
    const double f = (double)done / (double)total;
    const double left = (f > 0.0) ? (now - p->t0) * (1.0 - f) / f : 0.0;
    fprintf(stderr,
            "%sendless-fw: checking the trajectory: %.0f%% (%" PRIu32 "/%" PRIu32
            " samples), %.0f s left%s",
            p->tty ? "\r" : "", 100.0 * f, done, total, left, p->tty ? "\x1b[K" : "\n");
    p->last = now;
    p->shown = 1;
}

static int load_trajectory(run_t *r)
{
    endless_status_t st = ENDLESS_OK;
    const endless_fwargs_t *a = &r->args;
    const double pose0[6] = {
        a->traj_position_m[0], a->traj_position_m[1], a->traj_position_m[2], 0, 0, 0};
    if (a->calibrate) {
        /* nothing moves; the pose is checked as a hold would be (maps, IK, forces) */
        st = endless_fw_traj_hold(a->calib_pose, 1.0, &r->traj);
    } else if (a->traj == ENDLESS_FWARGS_TRAJ_TURN) {
        st = endless_fw_traj_yaw_turn(pose0, a->traj_duration_s, a->traj_turns, &r->traj);
    } else if (a->traj == ENDLESS_FWARGS_TRAJ_HOLD) {
        st = endless_fw_traj_hold(pose0, a->traj_duration_s, &r->traj);
    } else {
        uint8_t *text = NULL;
        size_t text_len = 0;
        const int e = read_file(a->traj_path, MAX_TRAJ_BYTES, &text, &text_len);
        if (e != 0) {
            say("--trajectory '%s': %s", a->traj_path,
                e == EFBIG     ? "larger than 8 MiB"
                : e == ENOTSUP ? "not a regular file"
                               : strerror(e));
            return EXIT_USAGE;
        }
        endless_fw_csv_error_t cerr;
        memset(&cerr, 0, sizeof cerr);
        st = endless_fw_traj_parse_csv((const char *)text, text_len, g_wp, MAX_WAYPOINTS, &r->traj,
                                       &cerr);
        free(text);
        if (st != ENDLESS_OK) {
            say("--trajectory '%s':%" PRIu32 ":%" PRIu32 ": line %" PRIu32 ", column %" PRIu32
                ": %s",
                a->traj_path, cerr.line, cerr.column, cerr.line, cerr.column,
                cerr.text[0] ? cerr.text : endless_status_str(st));
            return EXIT_USAGE;
        }
    }
    if (st != ENDLESS_OK) {
        say("--trajectory: %s", endless_status_str(st));
        return EXIT_USAGE;
    }
    endless_fw_event_t bad;
    memset(&bad, 0, sizeof bad);
    check_progress_t prog = {mono_s(), 0.0, isatty(STDERR_FILENO) != 0, 0};
    st = endless_fw_check_trajectory_progress(&g_fw, &r->traj, NULL, &bad, &r->n_checked,
                                              r->args.quiet ? NULL : check_progress, &prog);
    if (prog.shown && prog.tty) {
        fputc('\n', stderr);
    }
    if (st != ENDLESS_OK) {
        char text[ENDLESS_FW_TEXT_LEN];
        (void)endless_fw_event_text(&bad, g_bus_names, g_img.n_buses, text, sizeof text);
        say("trajectory refused: %s%s", bad.code != 0 ? text : endless_status_str(st),
            in_user_unit(&r->traj, &bad));
        return EXIT_REFUSED;
    }
    st = endless_fw_set_trajectory(&g_fw, &r->traj);
    if (st != ENDLESS_OK) {
        say("trajectory: %s", endless_status_str(st));
        return EXIT_REFUSED;
    }
    return 0;
}

/* one raw socket per bus with the drives' receive filters; 0 or an exit code */
static int open_can(run_t *r)
{
    for (uint32_t b = 0; b < r->args.n_can; ++b) {
        uint8_t nodes[ENDLESS_MAX_CABLES];
        size_t n = 0;
        for (uint32_t i = 0; i < g_fw.m; ++i) {
            if (g_img.winch[i].bus == b) {
                nodes[n++] = g_img.winch[i].node;
            }
        }
        int err = 0;
        if (n == 0) {
            say("image '%s': bus %u (%s) has no drive", r->args.image_path, b, g_img.buses[b].name);
            return EXIT_REFUSED;
        }
        const endless_status_t st =
            endless_socketcan_open(&g_can[b], r->args.can[b], nodes, n, g_img.buses[b].fd, &err);
        if (st != ENDLESS_OK) {
            if (err == 0 && st == ENDLESS_E_BUS) {
                say("--can %s: bus %u is CAN FD in the image but the interface MTU is %d (classic)",
                    r->args.can[b], b, g_can[b].mtu);
            } else {
                say("--can %s: cannot open a raw CAN socket: %s", r->args.can[b],
                    err ? strerror(err) : endless_status_str(st));
            }
            for (uint32_t k = 0; k < b; ++k) {
                endless_socketcan_close(&g_can[k]);
            }
            return EXIT_SYSTEM;
        }
        (void)endless_txq_init(&g_txq[b]);
        if (!r->args.quiet) {
            say("bus %u: %s -> %s, %zu drive%s, %s bus (interface MTU %d), worst-case load %.1f %%",
                b, g_img.buses[b].name, r->args.can[b], n, n == 1 ? "" : "s",
                g_img.buses[b].fd ? "CAN FD" : "classic", g_can[b].mtu, 100.0 * r->budget.load[b]);
        }
    }
    return 0;
}

/* the LCM publisher thread (or the warning of a build without LCM); 0 or an exit code */
static int start_lcm(run_t *r)
{
#if ENDLESS_PORT_WITH_LCM
    r->lcm = NULL;
    if (!r->args.lcm_off) {
        r->lcm = lcm_create(r->args.lcm_url);
        if (r->lcm == NULL) {
            say("--lcm %s: LCM could not be created",
                r->args.lcm_url ? r->args.lcm_url : "(default)");
            for (uint32_t b = 0; b < r->args.n_can; ++b) {
                endless_socketcan_close(&g_can[b]);
            }
            return EXIT_SYSTEM;
        }
        /* poll at half the telemetry period, within [1, 20] ms: fewer wake-ups on slow machines */
        double poll_us = 0.5e6 * (double)r->args.decimation / r->rate_hz;
        poll_us = poll_us < 1000.0 ? 1000.0 : (poll_us > 20000.0 ? 20000.0 : poll_us);
        if (endless_pub_start(&g_pub, r->lcm, r->args.channel, (uint32_t)poll_us) != ENDLESS_OK) {
            say("LCM publisher thread could not be started");
            lcm_destroy(r->lcm);
            return EXIT_SYSTEM;
        }
    }
#else
    if (!r->args.lcm_off && !r->args.quiet) {
        say("warning: built without LCM (ENDLESS_WITH_LCM=OFF): no telemetry");
    }
#endif
    return 0;
}

/* one thread's SCHED_FIFO priority (prio > 0) and CPU (cpu >= 0); 0 or an errno */
static int thread_rt(pthread_t t, int prio, int cpu)
{
    if (cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET((size_t)cpu, &set);
        const int e = pthread_setaffinity_np(t, sizeof set, &set);
        if (e != 0) {
            return e;
        }
    }
    if (prio > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = prio;
        return pthread_setschedparam(t, SCHED_FIFO, &sp);
    }
    return 0;
}

/* signals, locked memory, real-time scheduling and CPUs of the loop (this thread), the
 * publisher and the logger; 0, or EXIT_SYSTEM when one cannot be had and --allow-non-rt
 * was not given (then each failure is a warning) */
static int realtime(run_t *r)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    sa.sa_handler = on_stop;
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);
    sa.sa_handler = on_usr1;
    (void)sigaction(SIGUSR1, &sa, NULL);
    sa.sa_handler = SIG_IGN;
    (void)sigaction(SIGPIPE, &sa, NULL);

    const int allow = r->args.allow_non_rt;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        say("%smlockall: %s (page faults would delay the loop)%s", allow ? "warning: " : "",
            strerror(errno), allow ? "" : "; --allow-non-rt runs anyway");
        if (!allow) {
            return EXIT_SYSTEM;
        }
    } else {
        prefault_stack();
    }
    static const char *const who[3] = {"loop", "publisher", "logger"};
    for (int k = 0; k < 3; k++) {
        const int prio = r->args.rt_prio_thread[k];
        const int cpu = r->args.cpu[k];
        pthread_t t = pthread_self();
        if (k == 1) {
#if ENDLESS_PORT_WITH_LCM
            if (r->lcm == NULL) {
                continue;
            }
            t = g_pub.thread;
#else
            continue;
#endif
        } else if (k == 2) {
            t = r->log_thread;
        }
        const int e = thread_rt(t, prio, cpu);
        if (e != 0) {
            say("%sthe %s thread: SCHED_FIFO %d, CPU %d: %s%s", allow ? "warning: " : "", who[k],
                prio, cpu, strerror(e), allow ? "" : "; --allow-non-rt runs anyway");
            if (!allow) {
                return EXIT_SYSTEM;
            }
        }
    }
    return 0;
}

/* ---- calibration (docs/flashing.md "Calibration") ---- */

/* the calibration file's path: --calibration, else the image's with .img replaced by .calib
 * (or .calib appended) */
static int calib_path(run_t *r)
{
    const char *p = r->args.calib_path;
    int n = 0;
    if (p != NULL) {
        n = snprintf(r->calib_path, sizeof r->calib_path, "%s", p);
    } else {
        const char *img = r->args.image_path;
        size_t len = strlen(img);
        if (len > 4 && strcmp(img + len - 4, ".img") == 0) {
            len -= 4;
        }
        n = snprintf(r->calib_path, sizeof r->calib_path, "%.*s.calib", (int)len, img);
    }
    if (n < 0 || (size_t)n >= sizeof r->calib_path) {
        say("calibration file name too long (%d characters)", n);
        return EXIT_USAGE;
    }
    return 0;
}

/* the calibration file read, checked against the image and put into its drive profiles
 * (home counts, every identity field expected); --calibrate: only that its path can be
 * written over; --pre-homed: nothing. 0 or an exit code */
static int load_calibration(run_t *r)
{
    if (r->args.pre_homed) {
        (void)snprintf(r->calib_note, sizeof r->calib_note,
                       "--pre-homed: no calibration, the drives count from the image's home "
                       "counts");
        return 0;
    }
    int rc = calib_path(r);
    if (rc != 0) {
        return rc;
    }
    if (r->args.calibrate) {
        struct stat st;
        if (lstat(r->calib_path, &st) == 0 && !S_ISREG(st.st_mode)) {
            say("--calibrate: '%s' exists and is not a regular file (not replaced)", r->calib_path);
            return EXIT_USAGE;
        }
        (void)snprintf(r->calib_note, sizeof r->calib_note,
                       "--calibrate: the drives' positions at the pose go to '%.200s'",
                       r->calib_path);
        return 0;
    }
    uint8_t *text = NULL;
    size_t len = 0;
    const int e = read_file(r->calib_path, ENDLESS_CALIB_MAX_BYTES * 4u, &text, &len);
    if (e != 0) {
        say("calibration '%s': %s%s", r->calib_path,
            e == EFBIG     ? "too large for a calibration file"
            : e == ENOTSUP ? "not a regular file"
                           : strerror(e),
            e == ENOENT ? " (calibrate first: endless-fw --calibrate X,Y,Z at a known pose; "
                          "--pre-homed for drives already referenced)"
                        : "");
        return EXIT_REFUSED;
    }
    endless_calib_t cal;
    endless_calib_error_t err;
    endless_status_t st = endless_calib_parse((const char *)text, len, &cal, &err);
    free(text);
    if (st != ENDLESS_OK) {
        say("calibration '%s': %s", r->calib_path, err.text);
        return EXIT_USAGE;
    }
    st = endless_calib_apply(&cal, r->image_crc32, &g_img, &err);
    if (st != ENDLESS_OK) {
        say("calibration '%s' refused: %s", r->calib_path, err.text);
        return EXIT_REFUSED;
    }
    (void)snprintf(r->calib_note, sizeof r->calib_note,
                   "calibration '%.200s': %u drives, home counts; identities incl. serial "
                   "checked at start-up",
                   r->calib_path, cal.m);
    return 0;
}

/* write text to path atomically: a temporary file beside it, fsync, rename; 0 or an errno */
static int write_atomic(const char *path, const char *text, size_t len)
{
    char tmp[4096 + 32];
    const int n = snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    if (n < 0 || (size_t)n >= sizeof tmp) {
        return ENAMETOOLONG;
    }
    const int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
        return errno;
    }
    size_t done = 0;
    int e = 0;
    while (done < len && e == 0) {
        const ssize_t w = write(fd, text + done, len - done);
        if (w < 0 && errno != EINTR) {
            e = errno;
        } else if (w > 0) {
            done += (size_t)w;
        }
    }
    if (e == 0 && fsync(fd) != 0) {
        e = errno;
    }
    if (close(fd) != 0 && e == 0) {
        e = errno;
    }
    struct stat st;
    if (e == 0 && lstat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
        e = ENOTSUP; /* became something else meanwhile: not replaced */
    }
    if (e == 0 && rename(tmp, path) != 0) {
        e = errno;
    }
    if (e != 0) {
        (void)unlink(tmp);
    }
    return e;
}

/* --calibrate, once every drive reports: the home counts of the pose, the file written; the
 * run then ends (exit 0 written, 3 refused, 5 not written). Runs in the loop, in PREOP,
 * where nothing is enabled and nothing waits on the period. */
static void calibrate_now(run_t *r, int64_t elapsed)
{
    r->calibrated = 1;
    int32_t home[ENDLESS_MAX_CABLES];
    endless_fw_event_t why;
    memset(&why, 0, sizeof why);
    const endless_status_t st = endless_fw_calibrate(&g_fw, r->args.calib_pose, home, &why);
    if (st != ENDLESS_OK) {
        char text[ENDLESS_FW_TEXT_LEN];
        (void)endless_fw_event_text(&why, g_bus_names, g_img.n_buses, text, sizeof text);
        log_port((int64_t)r->cycles, ENDLESS_FW_SEV_FAULT, "calibration refused: %s",
                 why.code != 0 ? text : endless_status_str(st));
        endless_port_sup_quit(&r->sup, elapsed, "calibration refused", ENDLESS_SUP_EXIT_REFUSED);
        return;
    }
    endless_calib_t cal;
    memset(&cal, 0, sizeof cal);
    memcpy(cal.robot_name, g_img.robot_name, sizeof cal.robot_name);
    cal.robot_name[sizeof cal.robot_name - 1u] = '\0';
    cal.image_crc32 = r->image_crc32;
    memcpy(cal.pose, r->args.calib_pose, sizeof cal.pose);
    cal.m = g_fw.m;
    for (uint8_t i = 0; i < g_fw.m; i++) {
        const endless_fw_drive_t *d = &g_fw.drives.drive[i];
        cal.cable[i].bus = d->bus;
        cal.cable[i].node = d->node;
        memcpy(cal.cable[i].identity, d->identity, sizeof cal.cable[i].identity);
        cal.cable[i].home_cnt = home[i];
    }
    static char text[ENDLESS_CALIB_MAX_BYTES];
    size_t len = 0;
    endless_status_t fs = endless_calib_format(&cal, text, sizeof text, &len);
    const int e = fs == ENDLESS_OK ? write_atomic(r->calib_path, text, len) : 0;
    if (fs != ENDLESS_OK || e != 0) {
        log_port((int64_t)r->cycles, ENDLESS_FW_SEV_FAULT, "calibration '%s' not written: %s",
                 r->calib_path, fs != ENDLESS_OK ? endless_status_str(fs) : strerror(e));
        r->fail_code = EXIT_SYSTEM;
        r->fail_reason = "calibration not written";
        endless_port_sup_quit(&r->sup, elapsed, "calibration not written", ENDLESS_SUP_EXIT_FAULT);
        return;
    }
    log_port((int64_t)r->cycles, ENDLESS_FW_SEV_INFO,
             "calibrated %u drives at (%g, %g, %g) m, (%g, %g, %g) rad: wrote '%s'", cal.m,
             cal.pose[0], cal.pose[1], cal.pose[2], cal.pose[3], cal.pose[4], cal.pose[5],
             r->calib_path);
    endless_port_sup_quit(&r->sup, elapsed, "calibrated", ENDLESS_SUP_EXIT_DONE);
}

/* everything before the first cycle; 0 or an exit code */
static int start_up(run_t *r)
{
    int rc = load_image(r);
    if (rc == 0) {
        rc = load_calibration(r);
    }
    if (rc == 0) {
        rc = configure(r);
    }
    if (rc == 0) {
        rc = load_trajectory(r);
    }
    if (rc != 0) {
        return rc;
    }
    (void)endless_spsc_init(&g_log, g_log_buf, LOG_SLOTS, sizeof g_log_buf[0]);
    atomic_init(&g_log_stop, 0);
    if (pthread_create(&r->log_thread, NULL, logger, NULL) != 0) {
        say("the logger thread could not be started");
        return EXIT_SYSTEM;
    }
    r->log_started = 1;
    rc = open_can(r);
    if (rc == 0) {
        rc = start_lcm(r);
    }
    if (rc != 0) {
        return rc;
    }
    rc = realtime(r);
    if (rc != 0) {
        return rc;
    }
    /* the core's period, the one written to 0x1006 and 0x60C2: the loop runs at exactly it */
    r->period_ns = (int64_t)g_fw.period_us * 1000;
    if (!r->args.quiet) {
        say("%s: %u cables, %u buses, %g Hz (period %" PRId64
            " us), trajectory of %.3f s checked (%" PRIu32 " samples), decimation %" PRIu32,
            g_img.robot_name, g_fw.m, g_img.n_buses, r->rate_hz, r->period_ns / 1000,
            r->traj.duration_s, r->n_checked, r->args.decimation);
        say("%s", r->calib_note);
    }
    endless_port_sup_init(&r->sup, r->args.hold_on_fault, r->args.duration_s,
                          r->params.stop_time_s + STOP_GRACE_S);
    r->sup.bus_names = g_bus_names;
    r->sup.n_buses = g_img.n_buses;
    return 0;
}

/* ---- one cycle ---- */

/* a kernel receive time (CLOCK_REALTIME) as the step's monotonic microseconds: never before
 * the last drain that emptied the sockets (every frame read now arrived after it), so that a
 * step of the real-time clock cannot make a fresh heartbeat look old; 0: no stamp */
static uint64_t rx_stamp_us(const run_t *r, int64_t rx_real_ns, int64_t mono_minus_real_ns)
{
    if (rx_real_ns <= 0) {
        return 0;
    }
    int64_t t = rx_real_ns + mono_minus_real_ns;
    if (t < r->last_drain_ns) {
        t = r->last_drain_ns;
    }
    return (t > 0) ? (uint64_t)(t / 1000) : 0u;
}

/* drain the sockets, one frame per bus in turn so that no bus starves the others; each frame
 * carries its kernel receive time (heartbeats that waited through a stall are not fresh) */
static uint32_t drain_rx(run_t *r)
{
    const int64_t drain_ns = mono_ns();
    const int64_t mono_minus_real = drain_ns - real_ns();
    uint32_t n_rx = 0;
    int more = 1;
    while (more && n_rx < ENDLESS_FW_MAX_RX) {
        more = 0;
        for (uint32_t b = 0; b < r->args.n_can && n_rx < ENDLESS_FW_MAX_RX; ++b) {
            struct canfd_frame lf;
            int fd = 0, got = 0;
            int64_t rx_real = 0;
            if (endless_socketcan_recv_at(&g_can[b], &lf, &fd, &got, &rx_real) != ENDLESS_OK ||
                !got) {
                continue;
            }
            more = 1;
            endless_socketcan_err_t ek = endless_socketcan_error_kind(&lf);
            if ((ek == ENDLESS_SOCKETCAN_ERR_BUSOFF || ek == ENDLESS_SOCKETCAN_ERR_PASSIVE) &&
                r->err_warned[b] < (uint8_t)ek) {
                r->err_warned[b] = (uint8_t)ek;
                log_port((int64_t)r->cycles, ENDLESS_FW_SEV_WARNING, "bus %u (%s): %s", b,
                         r->args.can[b], endless_socketcan_err_str(ek));
            }
            if (endless_port_frame_from_linux(&lf, fd, &g_rx[n_rx].frame) == ENDLESS_OK) {
                g_rx[n_rx].bus = (uint8_t)b;
                g_rx[n_rx].rx_us = rx_stamp_us(r, rx_real, mono_minus_real);
                ++n_rx;
            }
        }
    }
    if (n_rx == ENDLESS_FW_MAX_RX) {
        ++r->rx_pending_cycles; /* the rest waits in the socket for the next cycle */
    } else {
        r->last_drain_ns = drain_ns;
    }
    return n_rx;
}

/* frames of the core, per bus in their order */
static void send_frames(const run_t *r, const endless_fw_frame_t *tx, uint32_t n_tx)
{
    uint32_t n_batch[ENDLESS_IMAGE_MAX_BUSES] = {0};
    for (uint32_t i = 0; i < n_tx; ++i) {
        uint8_t b = tx[i].bus;
        int fd = 0;
        if (b >= r->args.n_can) {
            continue;
        }
        endless_txq_item_t *it = &g_batch[b][n_batch[b]];
        if (endless_port_frame_to_linux(&tx[i].frame, &it->frame, &fd) == ENDLESS_OK) {
            it->fd = (uint8_t)fd;
            ++n_batch[b];
        }
    }
    for (uint32_t b = 0; b < r->args.n_can; ++b) {
        (void)endless_txq_push(&g_txq[b], g_batch[b], n_batch[b]);
        (void)endless_txq_flush(&g_txq[b], send_frame, &g_can[b], NULL);
    }
}

/* the step's frames */
static void send_tx(const run_t *r)
{
    send_frames(r, g_out.tx, g_out.n_tx);
}

/* bus-off (docs/safety.md): the controller of each bus the step names is asked for a restart;
 * a refusal (vcan has no controller: EOPNOTSUPP; restart-ms set: the kernel restarts it) is a
 * warning line, and the run goes on in its fault */
static void restart_buses(const run_t *r)
{
    for (uint32_t b = 0; b < r->args.n_can && g_out.bus_restart != 0u; ++b) {
        if ((g_out.bus_restart & (1u << b)) == 0u) {
            continue;
        }
        int err = 0;
        if (endless_socketcan_restart(g_can[b].ifindex, &err) == ENDLESS_OK) {
            log_port((int64_t)r->cycles, ENDLESS_FW_SEV_WARNING,
                     "bus %u (%s): bus-off, controller restart requested", b, r->args.can[b]);
        } else {
            log_port((int64_t)r->cycles, ENDLESS_FW_SEV_WARNING,
                     "bus %u (%s): bus-off, controller restart refused: %s", b, r->args.can[b],
                     strerror(err));
        }
    }
}

/* the top of the cycle (endless_fw_sync): SYNC on every bus before the step computes, so that
 * its jitter is the wake latency alone; the drives apply the last step's RPDOs at it */
static void send_sync(const run_t *r)
{
    endless_fw_frame_t sync[ENDLESS_IMAGE_MAX_BUSES];
    uint32_t n = 0;
    if (endless_fw_sync(&g_fw, sync, &n) == ENDLESS_OK) {
        send_frames(r, sync, n);
    }
}

/* the step's events to the logger and the publisher; telemetry at its decimation */
static void publish(const run_t *r, int64_t utime, int64_t lat, int64_t compute)
{
    for (uint32_t i = 0; i < g_out.n_events; ++i) {
        const endless_fw_event_t *ev = &g_out.events[i];
        log_event(ev, r->args.quiet);
#if ENDLESS_PORT_WITH_LCM
        if (r->lcm != NULL) {
            endless_pub_event_t pe;
            (void)endless_port_event_copy(ev, g_bus_names, g_img.n_buses, utime, &pe);
            (void)endless_pub_event(&g_pub, &pe);
        }
#endif
    }
#if ENDLESS_PORT_WITH_LCM
    if (r->lcm != NULL && (g_out.telemetry.cycle % (int64_t)r->args.decimation) == 0) {
        endless_port_timing_t tm;
        tm.utime_us = utime;
        tm.decimation = (int32_t)r->args.decimation;
        tm.wake_latency_us = sat_us(lat);
        tm.wake_latency_max_us = sat_us(r->lat_max);
        tm.compute_us = sat_us(compute);
        tm.compute_max_us = sat_us(r->compute_max);
        tm.overruns = (int64_t)r->overruns;
        tm.can_tx_frames = tm.can_rx_frames = tm.can_error_frames = tm.can_tx_enobufs = 0;
        for (uint32_t b = 0; b < r->args.n_can; ++b) {
            tm.can_tx_frames += (int64_t)g_can[b].stats.tx_frames;
            tm.can_rx_frames += (int64_t)g_can[b].stats.rx_frames;
            tm.can_error_frames += (int64_t)g_can[b].stats.rx_errors;
            tm.can_tx_enobufs += (int64_t)g_can[b].stats.tx_enobufs;
        }
        endless_telemetry_t msg_t;
        if (endless_port_telemetry_copy(&g_out.telemetry, &tm, &msg_t) == ENDLESS_OK) {
            (void)endless_pub_telemetry(&g_pub, &msg_t);
        }
    }
#else
    (void)utime;
    (void)lat;
    (void)compute;
#endif
}

/* the exit without another step: a quick stop to every drive (endless_fw_final_stop) */
static void final_stop(run_t *r)
{
    if (endless_fw_final_stop(&g_fw, &g_out) == ENDLESS_OK) {
        send_tx(r);
        say("sent a quick stop to every drive before exiting");
    }
}

/* one period: wait, receive, SYNC, step, send, publish; 1 when the loop ends */
static int cycle(run_t *r)
{
    struct timespec ts = {(time_t)(r->deadline / 1000000000), (long)(r->deadline % 1000000000)};
    int rc;
    while ((rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL)) == EINTR) {
    }
    if (rc != 0) {
        say("clock_nanosleep: %s", strerror(rc));
        r->fail_code = EXIT_SYSTEM;
        r->fail_reason = "clock failure";
        final_stop(r);
        return 1;
    }
    const int64_t woke = mono_ns();
    const int64_t lat = woke - r->deadline;
    const int64_t utime = real_us();
    if (lat > r->lat_max) {
        r->lat_max = lat;
    }
    r->lat_sum += lat;
    /* the receive first, so that the drives' answers to this SYNC are the next step's */
    const uint32_t n_rx = drain_rx(r);
    send_sync(r);

    const int64_t elapsed = woke - r->t_start;
    int fault_reset = g_fault_reset;
    const uint32_t cmd = endless_port_sup_commands(&r->sup, elapsed, (int)g_signal, &fault_reset);
    if (!fault_reset) {
        g_fault_reset = 0;
    }
    endless_fw_input_t in = {(uint64_t)(woke / 1000), g_rx, n_rx, cmd, r->overruns};
    const int64_t t0 = mono_ns();
    const endless_status_t st = endless_fw_step(&g_fw, &in, &g_out);
    const int64_t compute = mono_ns() - t0;
    if (compute > r->compute_max) {
        r->compute_max = compute;
    }
    ++r->cycles;
    if (st != ENDLESS_OK) {
        say("control step refused its input: %s", endless_status_str(st));
        r->fail_code = EXIT_FAULT;
        r->fail_reason = "step error";
        final_stop(r);
        return 1;
    }
    send_tx(r);
    restart_buses(r);
    publish(r, utime, lat, compute);
    if (r->args.calibrate && !r->calibrated && endless_fw_calibration_ready(&g_fw)) {
        calibrate_now(r, elapsed);
    }
    if (endless_port_sup_after(&r->sup, &g_out, elapsed)) {
        if (!g_out.done) {
            say("the controlled stop did not finish within %.1f s", r->sup.stop_limit_s);
        }
        return 1;
    }
    /* overrun: the work ended after the next deadline; every missed period counts */
    r->deadline = endless_port_next_deadline(r->deadline, mono_ns(), r->period_ns, &r->overruns);
    return 0;
}

/* ---- the end ---- */

/* threads stopped, sockets closed, the one summary line; returns the exit code */
static int summary(run_t *r)
{
    if (r->log_started) {
        atomic_store(&g_log_stop, 1);
        (void)pthread_join(r->log_thread, NULL);
    }
    const uint64_t log_dropped = atomic_load(&g_log.dropped);
#if ENDLESS_PORT_WITH_LCM
    endless_pub_stats_t ps;
    memset(&ps, 0, sizeof ps);
    if (r->lcm != NULL) {
        endless_pub_stop(&g_pub);
        endless_pub_stats(&g_pub, &ps);
        lcm_destroy(r->lcm);
    }
#endif
    const int exit_code = r->fail_code ? r->fail_code : r->sup.exit_code;
    uint64_t tx = 0, rx = 0, errf = 0, enobufs = 0, txerr = 0;
    for (uint32_t b = 0; b < r->args.n_can; ++b) {
        tx += g_can[b].stats.tx_frames;
        rx += g_can[b].stats.rx_frames;
        errf += g_can[b].stats.rx_errors;
        enobufs += g_can[b].stats.tx_enobufs;
        txerr += g_can[b].stats.tx_errors;
        endless_socketcan_close(&g_can[b]);
    }
    fprintf(stderr,
            "endless-fw: summary: cycles=%" PRIu64 " overruns=%" PRIu64 " latency_max_us=%" PRId64
            " latency_mean_us=%.1f compute_max_us=%" PRId64 " tx_frames=%" PRIu64
            " rx_frames=%" PRIu64 " error_frames=%" PRIu64 " enobufs=%" PRIu64 " tx_errors=%" PRIu64
            " rx_full_cycles=%" PRIu64 " log_dropped=%" PRIu64
#if ENDLESS_PORT_WITH_LCM
            " telemetry=%" PRIu64 " telemetry_dropped=%" PRIu64 " events=%" PRIu64
            " events_dropped=%" PRIu64 " lcm_publish_max_us=%" PRId64
#endif
            " state=%s reason=\"%s\" exit=%d\n",
            r->cycles, r->overruns, r->lat_max / 1000,
            r->cycles ? (double)r->lat_sum / (double)r->cycles / 1000.0 : 0.0,
            r->compute_max / 1000, tx, rx, errf, enobufs, txerr, r->rx_pending_cycles, log_dropped,
#if ENDLESS_PORT_WITH_LCM
            ps.telemetry_published, ps.telemetry_dropped, ps.events_published, ps.events_dropped,
            ps.publish_max_ns / 1000,
#endif
            endless_fw_state_str(r->sup.last_state),
            r->fail_reason ? r->fail_reason : r->sup.reason, exit_code);
    return exit_code;
}

int main(int argc, char **argv)
{
    run_t *r = &g_run;
    char msg[256];
    if (endless_fwargs_parse(argc, argv, &r->args, msg, sizeof msg) != ENDLESS_OK) {
        say("%s", msg);
        return EXIT_USAGE;
    }
    if (r->args.help) {
        fputs(endless_fwargs_usage(), stdout);
        return EXIT_DONE;
    }
    const int rc = start_up(r);
    if (rc != 0) {
        if (r->log_started) {
            atomic_store(&g_log_stop, 1);
            (void)pthread_join(r->log_thread, NULL);
        }
        return rc;
    }
    r->t_start = mono_ns();
    r->deadline = r->t_start + r->period_ns;
    while (!cycle(r)) {
    }
    return summary(r);
}
