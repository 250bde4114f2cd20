/* Forward kinematics: the platform pose from measured cable lengths.
 *
 * Levenberg-Marquardt on the pose (x, y, z, roll, pitch, yaw) minimising
 * sum_i (|a_i - r - R b_i| - l_i)^2, warm-started from the caller's previous estimate.
 * The Jacobian row of cable i is -[u_i ; (R b_i) x u_i]^T (the structure matrix), the step
 * is solved from (J^T J + lambda diag(J^T J)) dx = -J^T e with the core's 6x6 Cholesky;
 * rotations are updated on the left (R <- exp([w]) R), so no Euler-angle singularity enters
 * the step. Bounded: at most opts->max_iter iterations, each one IK plus one 6x6 solve.
 * In the step's number format (real.h); lengths and the pose cross the API as double. */
#ifndef ENDLESS_FW_FK_H
#define ENDLESS_FW_FK_H

#include <stdint.h>

#include "endless/fw/real.h"
#include "endless/kinematics.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint8_t max_iter; /* iterations, 1..100 (default 10) */
    double tol_m;   /* converged when max_i |residual_i| <= tol_m (default 1e-7 m; 1e-5 m in f32) */
    double lambda0; /* initial damping, relative to diag(J^T J) (default 1e-3) */
} endless_fw_fk_opts_t;

typedef struct {
    uint8_t iterations;
    double residual_m; /* max_i | |l_i(pose)| - l_i | at the returned pose */
} endless_fw_fk_info_t;

/* Defaults above. */
void endless_fw_fk_opts_default(endless_fw_fk_opts_t *opts);

/* Estimate the pose from length_m[0..m-1] [m]. pose[6] holds the warm start on entry and the
 * estimate on return (yaw kept within pi of the warm start, i.e. unwrapped); data is the
 * caller's workspace initialised for model (data_init), its IK fields are overwritten.
 * opts NULL = defaults, info may be NULL.
 * Returns ENDLESS_OK (converged), ENDLESS_E_TIMEOUT (not converged in max_iter: pose holds
 * the best iterate, info its residual), ENDLESS_E_ARG (NULL, bad opts, data not for model),
 * ENDLESS_E_NONFINITE (a length or the warm start; pose untouched), ENDLESS_E_SINGULAR
 * (a zero-length cable or a rank-deficient Jacobian; pose holds the last good iterate).
 * Control loop: O(max_iter * m). */
endless_status_t endless_fw_fk(const endless_fw_model_t *model, endless_fw_data_t *data,
                               const double length_m[], double pose[6],
                               const endless_fw_fk_opts_t *opts, endless_fw_fk_info_t *info);

#ifdef __cplusplus
}
#endif

#endif
