/* Robot model of the portable core: anchors and force limits of m cables.
 *
 * Frames: base anchors a_i in the world frame, platform anchors b_i in the platform frame,
 * both in metres; force limits in newtons. A model is read-only after validation; all
 * per-pose results live in a separate endless_data_*_t (see kinematics.h). */
#ifndef ENDLESS_MODEL_H
#define ENDLESS_MODEL_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/scalar.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Which part of a model failed validation. */
typedef enum {
    ENDLESS_MODEL_FIELD_NONE = 0,
    ENDLESS_MODEL_FIELD_COUNT,     /* m outside [ENDLESS_MIN_CABLES, ENDLESS_MAX_CABLES] */
    ENDLESS_MODEL_FIELD_BASE,      /* base anchor not finite / out of range */
    ENDLESS_MODEL_FIELD_PLATFORM,  /* platform anchor not finite / out of range */
    ENDLESS_MODEL_FIELD_F_MIN,     /* f_min not finite or negative */
    ENDLESS_MODEL_FIELD_F_MAX,     /* f_max not finite, out of range, or below f_min */
    ENDLESS_MODEL_FIELD_DUPLICATE, /* two cables with coincident base and platform anchors */
    ENDLESS_MODEL_FIELD_PULLEY     /* pulley flag not 0/1, axis not unit, radius out of range */
} endless_model_field_t;

/* Where a model failed: field, cable index (0-based, -1 when not about one cable) and, for
 * a duplicate, the other cable. */
typedef struct {
    endless_model_field_t field;
    int16_t cable;
    int16_t other;
} endless_model_fault_t;

/* Short name of a field ("f_min", "base anchor", ...); never NULL. */
const char *endless_model_field_str(endless_model_field_t field);

/* Largest |coordinate| [m] and force [N] a model may hold in every format (so that Q16.16
 * sums of squares and of forces cannot overflow before scaling). */
#define ENDLESS_MODEL_MAX_COORD_M 1000
#define ENDLESS_MODEL_MAX_FORCE_N 30000

#define ENDLESS_TEMPLATE "endless/detail/model_t.h"
#include "endless/detail/instantiate.h"

#ifdef __cplusplus
}
#endif

#endif
