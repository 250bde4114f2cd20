/* Test robots and format conversions shared by the unit tests, the reference tests and the
 * benchmark. Geometry of Z12: ../shared/reference/README.md (the paper's Table 1). */
#ifndef ENDLESS_TEST_ROBOTS_H
#define ENDLESS_TEST_ROBOTS_H

#include <stdint.h>

#include "endless/forces.h"
#include "endless/kinematics.h"
#include "endless/model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Z12 of the paper's Table 1 with r_B, r_P, H_B, h_B, H_P, h_P [m], f in [fmin, fmax]. */
void endless_test_z12(endless_model_f64_t *m, double rB, double rP, double HB, double hB, double HP,
                      double hP, double fmin, double fmax);
/* Z12 as in the paper: r_B 2, r_P 0.3, H_B 3, h_B 2, H_P 0.5, h_P 0.3, f in [1, fmax]. */
void endless_test_z12_paper(endless_model_f64_t *m, double fmax);
/* A classic 8-cable spatial robot of crossed type: base anchors on the corners of a
 * 4 x 4 x 3 m frame, platform a 0.2 m cube; f in [1, fmax]. */
void endless_test_cube8(endless_model_f64_t *m, double fmax);

/* Conversions of a model and a pose; return 0, or -1 when a value does not fit Q16.16. */
void endless_test_model_to_f32(const endless_model_f64_t *in, endless_model_f32_t *out);
int endless_test_model_to_q16(const endless_model_f64_t *in, endless_model_q16_t *out);
void endless_test_pose_f64(double x, double y, double z, double roll, double pitch, double yaw,
                           endless_pose_f64_t *p);
void endless_test_pose_to_f32(const endless_pose_f64_t *in, endless_pose_f32_t *out);
int endless_test_pose_to_q16(const endless_pose_f64_t *in, endless_pose_q16_t *out);
/* The pose of the q16 build for the same angles: rotation computed by the q16 core itself
 * from the Q16.16 angles (what a board without FPU does). */
int endless_test_pose_q16(double x, double y, double z, double roll, double pitch, double yaw,
                          endless_pose_q16_t *p);

/* Deterministic pseudo-random numbers (xorshift64*), so that tests are repeatable. */
typedef struct {
    uint64_t s;
} endless_test_rng_t;
void endless_test_rng_seed(endless_test_rng_t *r, uint64_t seed);
double endless_test_rng_uniform(endless_test_rng_t *r, double lo, double hi);

#ifdef __cplusplus
}
#endif

#endif
