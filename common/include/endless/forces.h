/* Force distribution: closed form (CF), improved closed form (ICF) and verification.
 *
 * CF (eq. 4): f = f_m - A (A^T A)^-1 (w + A^T f_m), f_m = (f_min + f_max) / 2, solved with
 * a 6x6 Cholesky factor of A^T A; feasible when every f_i is within its bounds.
 * ICF (the paper's "advanced closed form"): while a force is out of bounds, clamp the worst
 * violator to its bound, move its contribution into the wrench, drop it and solve again on
 * the remaining cables. It fails when fewer than 6 cables remain, when the reduced A^T A
 * loses rank (rank check of the Cholesky factor), or when the equilibrium residual of the
 * result exceeds its tolerance: a least-squares answer that satisfies the bounds but not
 * A^T f + w = 0 is never accepted. At most m - 6 + 1 solves. fd_icf_warm starts it from a
 * given clamp set (the previous pose's, along neighbouring poses: usually one solve).
 *
 * Nearest (endless_fd_nearest_*): the force vector nearest to f_m that satisfies A^T f + w = 0
 * and f_min <= f <= f_max (the projection Dykstra converges to), by a semi-smooth Newton
 * method on the dual; see its declaration in detail/forces_t.h and docs/feasibility.md.
 *
 * Internally forces are solved scaled by 2^-s with 2^s >= max f_max (data->f_shift), so that
 * in the q16 build sums over the cables stay far inside Q16.16; outputs are in newtons.
 * Scaled bounds are rounded inwards, so q16 results never leave [f_min, f_max]. */
#ifndef ENDLESS_FORCES_H
#define ENDLESS_FORCES_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/kinematics.h"
#include "endless/scalar.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Why a distribution was rejected. */
typedef enum {
    ENDLESS_FD_OK = 0,
    ENDLESS_FD_BOUNDS,    /* CF: a force outside its bounds */
    ENDLESS_FD_TOO_FEW,   /* ICF: fewer than 6 free cables remain */
    ENDLESS_FD_RANK,      /* the (reduced) A^T A lost rank: rank check of the Cholesky factor */
    ENDLESS_FD_RESIDUAL,  /* the result violates equilibrium beyond the residual tolerance */
    ENDLESS_FD_NUMERIC,   /* overflow or non-finite intermediate (status says which) */
    ENDLESS_FD_SEPARATED, /* nearest: a separating direction proves -w outside the wrench set */
    ENDLESS_FD_MAXITER    /* nearest: no verdict within the iteration cap (a rejection) */
} endless_fd_reason_t;

/* fd_nearest: largest and default opts.max_iter, the bisection steps of its line search and
 * its doublings of a step that is far too short (at most 2^30) */
#define ENDLESS_FD_NEAREST_MAX_ITER 100u
#define ENDLESS_FD_NEAREST_DEFAULT_ITER 30u
#define ENDLESS_FD_NEAREST_LS_STEPS 24u
#define ENDLESS_FD_NEAREST_EXPAND 30u

/* Short name of a reason ("bounds", "rank", ...); never NULL. */
const char *endless_fd_reason_str(endless_fd_reason_t reason);

#define ENDLESS_TEMPLATE "endless/detail/forces_t.h"
#include "endless/detail/instantiate.h"

#ifdef __cplusplus
}
#endif

#endif
