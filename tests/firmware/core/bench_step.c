/* endless-bench-fwstep: time of one endless_fw_step on the Z12 test image (12 drives, 3 buses)
 * with simulated drives, per firmware phase; and the pre-check throughput. Not a test: the
 * figures go to docs/benchmarks.md. Usage: endless-bench-fwstep [--cycles N] [--json] */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fwharness.h"

typedef struct {
    double sum_ns, max_ns;
    long n;
    double *v; /* every sample, for the 99th percentile */
    long cap;
} acc_t;

static void add(acc_t *a, uint64_t ns)
{
    a->sum_ns += (double)ns;
    if ((double)ns > a->max_ns) {
        a->max_ns = (double)ns;
    }
    if (a->n < a->cap) {
        a->v[a->n] = (double)ns;
    }
    a->n++;
}

static int cmp(const void *x, const void *y)
{
    const double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

static double mean_us(const acc_t *a)
{
    return a->sum_ns / (double)a->n / 1e3;
}

static double p99_us(acc_t *a)
{
    const long n = a->n < a->cap ? a->n : a->cap;
    qsort(a->v, (size_t)n, sizeof(double), cmp);
    return a->v[(long)(0.99 * (double)(n - 1))] / 1e3;
}

static acc_t acc_new(long cap)
{
    acc_t a = {0, 0, 0, calloc((size_t)cap, sizeof(double)), cap};
    if (a.v == NULL) {
        exit(1);
    }
    return a;
}

int main(int argc, char **argv)
{
    long cycles = 20000;
    int json = 0;
    for (int k = 1; k < argc; k++) {
        if (strcmp(argv[k], "--cycles") == 0 && k + 1 < argc) {
            cycles = strtol(argv[++k], NULL, 10);
        } else if (strcmp(argv[k], "--json") == 0) {
            json = 1;
        } else {
            fprintf(stderr,
                    "endless-bench-fwstep: unknown argument '%s' (usage: [--cycles N] [--json])\n",
                    argv[k]);
            return 2;
        }
    }
    if (cycles < 100) {
        fprintf(stderr, "endless-bench-fwstep: --cycles must be at least 100\n");
        return 2;
    }
    fwh_t *h = calloc(1, sizeof *h);
    if (h == NULL || fwh_init(h) != 0 || !fwh_ready(h)) {
        fprintf(stderr, "endless-bench-fwstep: the test robot did not reach READY\n");
        return 1;
    }
    const double duration = (double)cycles * 0.002;
    endless_fw_traj_t t;
    /* the firmware's default pre-check budget, not the harness's (fwharness.c) */
    endless_fw_params_t defaults;
    endless_fw_params_default(&defaults);
    h->fw.params.check_samples_per_cycle = defaults.check_samples_per_cycle;
    endless_fw_traj_yaw_turn(fwh_centre, duration, duration / 10.0, &t);
    endless_fw_set_trajectory(&h->fw, &t);

    acc_t hold = acc_new(1000), check = acc_new(cycles + 10), run = acc_new(cycles + 10);
    for (int s = 0; s < 500; s++) {
        fwh_step(h, 0);
        add(&hold, h->step_ns);
    }
    fwh_step(h, ENDLESS_FW_CMD_START);
    while (h->fw.sup.state == ENDLESS_FW_STATE_CHECKING) {
        fwh_step(h, 0);
        add(&check, h->step_ns);
    }
    while (h->fw.sup.state == ENDLESS_FW_STATE_RUNNING) {
        fwh_step(h, 0);
        add(&run, h->step_ns);
    }
    if (h->fw.sup.state != ENDLESS_FW_STATE_READY || h->bad_frames != 0) {
        fprintf(stderr, "endless-bench-fwstep: the run did not end in READY (state %d)\n",
                h->fw.sup.state);
        return 1;
    }
    /* the whole pre-check at once, as the port may do at start-up */
    struct timespec t0, t1;
    uint32_t n = 0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    const endless_status_t st = endless_fw_check_trajectory(&h->fw, &t, NULL, NULL, &n);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    const double check_s =
        (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    if (st != ENDLESS_OK) {
        fprintf(stderr, "endless-bench-fwstep: pre-check refused the benchmark trajectory\n");
        return 1;
    }
    const double hm = mean_us(&hold), h99 = p99_us(&hold), cm = mean_us(&check),
                 c99 = p99_us(&check);
    const double rm = mean_us(&run), r99 = p99_us(&run);
    const double per = check_s / (double)n * 1e6;
    if (json) {
        printf("{\"hold_mean_us\": %.2f, \"hold_p99_us\": %.2f, \"hold_max_us\": %.2f, "
               "\"check_mean_us\": %.2f, "
               "\"check_p99_us\": %.2f, \"check_max_us\": %.2f, \"run_mean_us\": %.2f, "
               "\"run_p99_us\": %.2f, "
               "\"run_max_us\": %.2f, \"run_cycles\": %ld, \"precheck_us_per_sample\": %.3f}\n",
               hm, h99, hold.max_ns / 1e3, cm, c99, check.max_ns / 1e3, rm, r99, run.max_ns / 1e3,
               run.n, per);
    } else {
        printf("endless_fw_step, Z12 (12 drives, 3 buses), simulated drives:\n");
        printf("  READY hold          mean %8.2f us  p99 %8.2f us  max %8.2f us  (%ld cycles)\n",
               hm, h99, hold.max_ns / 1e3, hold.n);
        printf("  CHECKING (pre-check) mean %8.2f us  p99 %8.2f us  max %8.2f us  (%ld cycles, %u "
               "samples per cycle)\n",
               cm, c99, check.max_ns / 1e3, check.n, h->fw.params.check_samples_per_cycle);
        printf("  RUNNING             mean %8.2f us  p99 %8.2f us  max %8.2f us  (%ld cycles)\n",
               rm, r99, run.max_ns / 1e3, run.n);
        printf("endless_fw_check_trajectory: %u samples in %.3f s (%.3f us per sample)\n", n,
               check_s, per);
    }
    free(hold.v);
    free(check.v);
    free(run.v);
    free(h);
    return 0;
}
