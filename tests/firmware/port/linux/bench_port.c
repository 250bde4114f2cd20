/* endless-bench-port: figures of the Linux port's loop on this host (docs/benchmarks.md).
 * Not a test: it prints what it measured; the CTest smoke run only checks that it runs.
 *
 *   endless-bench-port [--cycles N] [--rate HZ] [--rt PRIO]
 *
 * Runs with locked memory and SCHED_FIFO --rt (default 50) when permitted, like endless-fw.
 * 1. the control step (endless_fw_step) of Z12 (12 drives, 3 buses) in RUNNING along a full
 *    yaw turn, with the firmware core's simulated drives (tests/firmware/core/fwharness) answering;
 *    only the step is timed (the drives' simulation is not: --wrap=endless_fw_step);
 * 2. wake-up latency of clock_nanosleep(TIMER_ABSTIME, CLOCK_MONOTONIC) at --rate, with
 *    SCHED_FIFO --rt when permitted (the loop of endless-fw, without CAN);
 * 3. handing a telemetry message to the publisher (endless_pub_telemetry: ring push + sem_post)
 *    with the publisher thread publishing to memq://, and the longest LCM publish call. */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "fwharness.h"
#if ENDLESS_PORT_WITH_LCM
#include "publisher.h"
#endif

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* timing of the step called from the harness */
static int64_t *g_step_ns;
static size_t g_step_n, g_step_cap;
static int g_timing;

endless_status_t __real_endless_fw_step(endless_fw_t *fw, const endless_fw_input_t *in,
                                        endless_fw_output_t *out);
endless_status_t __wrap_endless_fw_step(endless_fw_t *fw, const endless_fw_input_t *in,
                                        endless_fw_output_t *out);
endless_status_t __wrap_endless_fw_step(endless_fw_t *fw, const endless_fw_input_t *in,
                                        endless_fw_output_t *out)
{
    const int64_t t0 = now_ns();
    endless_status_t st = __real_endless_fw_step(fw, in, out);
    const int64_t dt = now_ns() - t0;
    if (g_timing && g_step_n < g_step_cap) {
        g_step_ns[g_step_n++] = dt;
    }
    return st;
}

static int cmp64(const void *a, const void *b)
{
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void report(const char *what, int64_t *v, size_t n)
{
    if (n == 0) {
        printf("%s: no samples\n", what);
        return;
    }
    qsort(v, n, sizeof v[0], cmp64);
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
        sum += (double)v[i];
    }
    printf("%s: n=%zu mean=%.2f us median=%.2f us p99=%.2f us p99.9=%.2f us max=%.2f us\n", what, n,
           sum / (double)n / 1e3, (double)v[n / 2] / 1e3,
           (double)v[(size_t)((double)n * 0.99)] / 1e3,
           (double)v[(size_t)((double)n * 0.999)] / 1e3, (double)v[n - 1] / 1e3);
}

int main(int argc, char **argv)
{
    long cycles = 20000;
    double rate = 1000.0;
    int rt = 50;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--cycles") == 0) {
            cycles = strtol(argv[i + 1], NULL, 10);
        } else if (strcmp(argv[i], "--rate") == 0) {
            rate = strtod(argv[i + 1], NULL);
        } else if (strcmp(argv[i], "--rt") == 0) {
            rt = (int)strtol(argv[i + 1], NULL, 10);
        } else {
            fprintf(stderr, "endless-bench-port: unknown option '%s'\n", argv[i]);
            return 2;
        }
    }
    if (cycles < 10 || cycles > 10000000 || !(rate > 0.0 && rate <= 20000.0) || rt < 0 || rt > 99) {
        fprintf(stderr, "endless-bench-port: --cycles 10..1e7, --rate (0, 20000], --rt 0..99\n");
        return 2;
    }
    g_step_ns = calloc((size_t)cycles, sizeof *g_step_ns);
    int64_t *lat = calloc((size_t)cycles, sizeof *lat);
    if (g_step_ns == NULL || lat == NULL) {
        return 1;
    }
    g_step_cap = (size_t)cycles;

    /* the whole run as the loop of endless-fw runs: locked memory, SCHED_FIFO when permitted */
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        printf("note: mlockall: %s\n", strerror(errno));
    }
    const char *sched = "SCHED_OTHER";
    if (rt > 0) {
        struct sched_param sp = {.sched_priority = rt};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
            sched = "SCHED_FIFO";
        } else {
            printf("note: SCHED_FIFO %d: %s\n", rt, strerror(errno));
        }
    }
    /* ---- 1. the step of Z12 in RUNNING ---- */
    fwh_t *h = calloc(1, sizeof *h);
    if (h == NULL || fwh_init(h) != ENDLESS_OK) {
        fprintf(stderr, "endless-bench-port: harness init failed\n");
        return 1;
    }
    endless_fw_traj_t t;
    const double turn_s = (double)cycles / 500.0 + 10.0; /* the turn outlasts the timed cycles */
    if (endless_fw_traj_yaw_turn(fwh_centre, turn_s, 1.0, &t) != ENDLESS_OK ||
        endless_fw_set_trajectory(&h->fw, &t) != ENDLESS_OK || !fwh_ready(h)) {
        fprintf(stderr, "endless-bench-port: Z12 did not reach READY\n");
        return 1;
    }
    fwh_step(h, ENDLESS_FW_CMD_START);
    if (!fwh_run_until(h, ENDLESS_FW_STATE_RUNNING, (int)(turn_s * 500.0))) {
        fprintf(stderr, "endless-bench-port: Z12 did not start running\n");
        return 1;
    }
    g_timing = 1;
    long ran = 0;
    for (; ran < cycles && h->fw.sup.state == ENDLESS_FW_STATE_RUNNING; ++ran) {
        fwh_step(h, 0);
    }
    g_timing = 0;
    printf("step: Z12 (m = %d, 3 buses, 500 Hz), RUNNING a yaw turn of %.0f s, %ld cycles, %s%s\n",
           h->img.model.m, turn_s, ran, sched,
           h->fw.sup.state == ENDLESS_FW_STATE_RUNNING ? "" : " (left RUNNING early)");
    report("endless_fw_step", g_step_ns, g_step_n);
    free(h);

    /* ---- 2. wake-up latency ---- */
    const int64_t period = (int64_t)llround(1e9 / rate);
    int64_t deadline = now_ns() + period;
    for (long i = 0; i < cycles; ++i) {
        struct timespec ts = {(time_t)(deadline / 1000000000), (long)(deadline % 1000000000)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
        lat[i] = now_ns() - deadline;
        deadline += period;
    }
    printf("wake-up: clock_nanosleep TIMER_ABSTIME at %g Hz, %s, %ld cycles\n", rate, sched,
           cycles);
    report("wake-up latency", lat, (size_t)cycles);

#if ENDLESS_PORT_WITH_LCM
    /* ---- 3. handing telemetry to the publisher ---- */
    static endless_pub_t pub;
    lcm_t *lcm = lcm_create("memq://");
    if (lcm == NULL || endless_pub_start(&pub, lcm, NULL, 0) != ENDLESS_OK) {
        fprintf(stderr, "endless-bench-port: memq publisher failed\n");
        return 1;
    }
    endless_telemetry_t m;
    memset(&m, 0, sizeof m);
    m.n_cables = 12;
    long pushes = cycles < 20000 ? cycles : 20000;
    deadline = now_ns() + period;
    for (long i = 0; i < pushes; ++i) {
        /* paced like the loop at --rate with decimation 1 (the worst case) */
        struct timespec ts = {(time_t)(deadline / 1000000000), (long)(deadline % 1000000000)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        }
        deadline += period;
        m.cycle = i;
        const int64_t t0 = now_ns();
        (void)endless_pub_telemetry(&pub, &m);
        lat[i] = now_ns() - t0;
    }
    endless_pub_stop(&pub);
    endless_pub_stats_t s;
    endless_pub_stats(&pub, &s);
    printf("publisher: endless_pub_telemetry at %g Hz (decimation 1), memq://, %ld messages: "
           "published %llu, "
           "dropped %llu, ring high water %llu of %d, longest lcm publish %.1f us\n",
           rate, pushes, (unsigned long long)s.telemetry_published,
           (unsigned long long)s.telemetry_dropped, (unsigned long long)s.telemetry_high_water,
           ENDLESS_PUB_TELEMETRY_SLOTS, (double)s.publish_max_ns / 1e3);
    report("endless_pub_telemetry (loop side)", lat, (size_t)pushes);
    lcm_destroy(lcm);
#endif
    free(lat);
    free(g_step_ns);
    return 0;
}
