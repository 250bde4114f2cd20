#ifndef ENDLESS_BENCH_LOOP_H
#define ENDLESS_BENCH_LOOP_H
#include "endless/forces.h"
/* ns per pose of IK + distribution over poses[0..n), CF (icf = 0) or ICF; *ok counts the
 * feasible poses; the forces are summed into *sink so that nothing is optimised away */
double endless_bench_run_f64(const endless_model_f64_t *m, const endless_pose_f64_t *poses,
                             int icf, int n, int *ok, double *sink);
double endless_bench_run_f32(const endless_model_f32_t *m, const endless_pose_f32_t *poses,
                             int icf, int n, int *ok, double *sink);
double endless_bench_run_q16(const endless_model_q16_t *m, const endless_pose_q16_t *poses,
                             int icf, int n, int *ok, double *sink);
#endif
