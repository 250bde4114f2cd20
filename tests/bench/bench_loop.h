#ifndef ENDLESS_BENCH_LOOP_H
#define ENDLESS_BENCH_LOOP_H
#include "endless/forces.h"
/* Method of one timed loop: CF, ICF, nearest from a cold start on every pose, nearest
 * warm-started from the previous pose (the poses form turns) */
enum { BENCH_CF = 0, BENCH_ICF, BENCH_NEAREST, BENCH_NEAREST_WARM, BENCH_METHODS };
/* Newton steps of nearest over the accepted poses of one loop */
typedef struct {
    long steps;
    int max_steps;
} endless_bench_steps_t;
/* ns per pose of IK + distribution over poses[0..n); *ok counts the feasible poses; the
 * forces are summed into *sink so that nothing is optimised away; steps (may be NULL) gets
 * nearest's step counts */
double endless_bench_run_f64(const endless_model_f64_t *m, const endless_pose_f64_t *poses,
                             int method, int n, int *ok, double *sink,
                             endless_bench_steps_t *steps);
double endless_bench_run_f32(const endless_model_f32_t *m, const endless_pose_f32_t *poses,
                             int method, int n, int *ok, double *sink,
                             endless_bench_steps_t *steps);
double endless_bench_run_q16(const endless_model_q16_t *m, const endless_pose_q16_t *poses,
                             int method, int n, int *ok, double *sink,
                             endless_bench_steps_t *steps);
#endif
