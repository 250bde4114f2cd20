/* Test side of the one-source scheme: a unit test compiled with ENDLESS_FMT_F64/F32/Q16
 * uses these names for the format under test and converts to and from double to assert. */
#ifndef ENDLESS_TEST_TFMT_H
#define ENDLESS_TEST_TFMT_H

#include <math.h>
#include <stdint.h>

#include "endless/forces.h"
#include "endless/kinematics.h"
#include "endless/linalg.h"
#include "endless/model.h"
#include "robots.h"

#if defined(ENDLESS_FMT_F64)
#define ENDLESS_SFX _f64
typedef double tsc_t;
typedef double tacc_t;
#define FMT_NAME "f64"
static inline double to_d(tsc_t v)
{
    return v;
}
static inline tsc_t from_d(double v)
{
    return v;
}
static inline tacc_t acc_from_d(double v)
{
    return v;
}
#define TOL_ANGLE 1e-12
#define TOL_UNIT 1e-12
#define TOL_LEN 1e-12
#elif defined(ENDLESS_FMT_F32)
#define ENDLESS_SFX _f32
typedef float tsc_t;
typedef float tacc_t;
#define FMT_NAME "f32"
static inline double to_d(tsc_t v)
{
    return (double)v;
}
static inline tsc_t from_d(double v)
{
    return (float)v;
}
static inline tacc_t acc_from_d(double v)
{
    return (float)v;
}
#define TOL_ANGLE 2e-6
#define TOL_UNIT 2e-6
#define TOL_LEN 2e-6
#elif defined(ENDLESS_FMT_Q16)
#define ENDLESS_SFX _q16
typedef int32_t tsc_t;
typedef int64_t tacc_t;
#define FMT_NAME "q16"
static inline double to_d(tsc_t v)
{
    return endless_q16_to_f64(v);
}
static inline tsc_t from_d(double v)
{
    endless_q16_t q;
    (void)endless_q16_from_f64(v, &q);
    return q;
}
static inline tacc_t acc_from_d(double v)
{
    return (int64_t)llround(v * 4294967296.0);
}
#define TOL_ANGLE 1e-4
#define TOL_UNIT 1e-4
#define TOL_LEN 1e-4
#else
#error "compile with ENDLESS_FMT_*"
#endif

#include "endless/detail/tmpl.h"
#define F(name) ENDLESS_N(name)
typedef ENDLESS_T(model) tmodel_t;
typedef ENDLESS_T(pose) tpose_t;
typedef ENDLESS_T(data) tdata_t;
typedef ENDLESS_T(fd_info) tinfo_t;
typedef ENDLESS_T(fd_opts) topts_t;
typedef ENDLESS_T(fd_warm) tfwarm_t;
typedef ENDLESS_T(fd_check) tcheck_t;
typedef ENDLESS_T(chol6) tchol_t;

/* model of this format from a double model */
static inline void tmodel_from(const endless_model_f64_t *in, tmodel_t *out)
{
    out->m = in->m;
    for (int i = 0; i < ENDLESS_MAX_CABLES; i++) {
        for (int k = 0; k < 3; k++) {
            out->base[i][k] = from_d(in->base[i][k]);
            out->platform[i][k] = from_d(in->platform[i][k]);
        }
        out->f_min[i] = from_d(in->f_min[i]);
        out->f_max[i] = from_d(in->f_max[i]);
        out->pulley[i] = in->pulley[i];
        for (int k = 0; k < 3; k++) {
            out->pulley_axis[i][k] = from_d(in->pulley_axis[i][k]);
        }
        out->pulley_radius_m[i] = from_d(in->pulley_radius_m[i]);
    }
}

/* pose of this format: position converted, rotation computed by this format's core */
static inline void tpose_make(double x, double y, double z, double roll, double pitch, double yaw,
                              tpose_t *p)
{
    p->r[0] = from_d(x);
    p->r[1] = from_d(y);
    p->r[2] = from_d(z);
    (void)F(rot_from_rpy)(from_d(roll), from_d(pitch), from_d(yaw), p->R);
}

#endif
