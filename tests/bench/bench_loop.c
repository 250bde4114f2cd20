/* The timed loop of endless-bench-core, compiled once per number format (ENDLESS_FMT_*). */
#define _POSIX_C_SOURCE 200809L
#include <time.h>

#include "bench_loop.h"
#include "tfmt.h"

double ENDLESS_N(bench_run)(const tmodel_t *m, const tpose_t *poses, int method, int n, int *ok,
                            double *sink, endless_bench_steps_t *steps)
{
    static tdata_t d;
    (void)F(data_init)(m, &d, NULL);
    tsc_t f[ENDLESS_MAX_CABLES] = {0};
    tfwarm_t warm;
    F(fd_warm_reset)(&warm);
    tinfo_t info;
    long nsteps = 0;
    int max_steps = 0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int good = 0;
    for (int i = 0; i < n; i++) {
        endless_status_t st = F(ik)(m, &poses[i], &d);
        if (st == ENDLESS_OK) {
            switch (method) {
            case BENCH_CF: st = F(fd_cf)(m, &d, NULL, NULL, f, NULL); break;
            case BENCH_ICF: st = F(fd_icf)(m, &d, NULL, NULL, f, NULL); break;
            default:
                st = F(fd_nearest)(m, &d, NULL, NULL, method == BENCH_NEAREST_WARM ? &warm : NULL,
                                   f, &info);
                if (st == ENDLESS_OK) {
                    nsteps += info.iterations;
                    max_steps = (info.iterations > max_steps) ? info.iterations : max_steps;
                }
                break;
            }
        }
        good += (st == ENDLESS_OK);
        *sink += to_d(f[0]);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    *ok = good;
    if (steps != NULL) {
        steps->steps = nsteps;
        steps->max_steps = max_steps;
    }
    return ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / n;
}
