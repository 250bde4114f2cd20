/* The number format of the control step's numerics.
 *
 * The per-cycle numerics of the step (IK, force distribution, forward kinematics) run in
 * one format of the core, chosen when the firmware core is compiled: double by default
 * (target endless::fw_core), single precision with ENDLESS_FW_F32 (target
 * endless::fw_core_f32, for a Cortex-M4F's FPU). Everything else of the step (time, plans,
 * the trajectory, cable lengths handed to the winch gate, telemetry) stays double: a few
 * operations per cycle, and the image and the trajectory are double at their source.
 * The wrappers are static inline functions, not macros (STYLE rule 11). */
#ifndef ENDLESS_FW_REAL_H
#define ENDLESS_FW_REAL_H

#include <math.h>

#include "endless/forces.h"
#include "endless/kinematics.h"
#include "endless/linalg.h"
#include "endless/model.h"

#ifdef __cplusplus
extern "C" {
#endif

#if defined(ENDLESS_FW_F32)

typedef float endless_fw_real_t;
typedef endless_model_f32_t endless_fw_model_t;
typedef endless_data_f32_t endless_fw_data_t;
typedef endless_pose_f32_t endless_fw_pose_t;
typedef endless_fd_opts_f32_t endless_fw_fd_opts_t;
typedef endless_fd_info_f32_t endless_fw_fd_info_t;
typedef endless_chol6_f32_t endless_fw_chol6_t;
typedef endless_fd_warm_f32_t endless_fw_fd_warm_t;
#define ENDLESS_FW_FORMAT "f32"
#define ENDLESS_FW_FK_TOL_M 1e-5 /* a float length of a few metres resolves about 0.3 um */

static inline float endless_fw_r_sqrt(float x)
{
    return sqrtf(x);
}
static inline float endless_fw_r_sin(float x)
{
    return sinf(x);
}
static inline float endless_fw_r_cos(float x)
{
    return cosf(x);
}
static inline float endless_fw_r_fabs(float x)
{
    return fabsf(x);
}
static inline float endless_fw_r_fmax(float a, float b)
{
    return fmaxf(a, b);
}
static inline endless_status_t
endless_fw_r_data_init(const endless_fw_model_t *m, endless_fw_data_t *d, endless_model_fault_t *f)
{
    return endless_data_init_f32(m, d, f);
}
static inline endless_status_t endless_fw_r_ik(const endless_fw_model_t *m,
                                               const endless_fw_pose_t *p, endless_fw_data_t *d)
{
    return endless_ik_f32(m, p, d);
}
static inline endless_status_t endless_fw_r_rot_from_rpy(float r, float p, float y, float R[9])
{
    return endless_rot_from_rpy_f32(r, p, y, R);
}
static inline endless_status_t endless_fw_r_rot_to_rpy(const float R[9], float *r, float *p,
                                                       float *y)
{
    return endless_rot_to_rpy_f32(R, r, p, y);
}
static inline void endless_fw_r_fd_opts_default(endless_fw_fd_opts_t *o)
{
    endless_fd_opts_default_f32(o);
}
static inline endless_status_t endless_fw_r_fd_icf(const endless_fw_model_t *m,
                                                   endless_fw_data_t *d, const float w[6],
                                                   const endless_fw_fd_opts_t *o, float f[],
                                                   endless_fw_fd_info_t *info)
{
    return endless_fd_icf_f32(m, d, w, o, f, info);
}
static inline endless_status_t endless_fw_r_fd_nearest(const endless_fw_model_t *m,
                                                       endless_fw_data_t *d, const float w[6],
                                                       const endless_fw_fd_opts_t *o,
                                                       endless_fw_fd_warm_t *warm, float f[],
                                                       endless_fw_fd_info_t *info)
{
    return endless_fd_nearest_f32(m, d, w, o, warm, f, info);
}
static inline void endless_fw_r_fd_warm_reset(endless_fw_fd_warm_t *warm)
{
    endless_fd_warm_reset_f32(warm);
}
static inline endless_status_t endless_fw_r_chol6_factor(uint8_t n, const float G[36], float tol,
                                                         endless_fw_chol6_t *c)
{
    return endless_chol6_factor_f32(n, G, tol, c);
}
static inline endless_status_t endless_fw_r_chol6_solve(const endless_fw_chol6_t *c,
                                                        const float b[6], float x[6])
{
    return endless_chol6_solve_f32(c, b, x);
}

#else

typedef double endless_fw_real_t;
typedef endless_model_f64_t endless_fw_model_t;
typedef endless_data_f64_t endless_fw_data_t;
typedef endless_pose_f64_t endless_fw_pose_t;
typedef endless_fd_opts_f64_t endless_fw_fd_opts_t;
typedef endless_fd_info_f64_t endless_fw_fd_info_t;
typedef endless_chol6_f64_t endless_fw_chol6_t;
typedef endless_fd_warm_f64_t endless_fw_fd_warm_t;
#define ENDLESS_FW_FORMAT "f64"
#define ENDLESS_FW_FK_TOL_M 1e-7

static inline double endless_fw_r_sqrt(double x)
{
    return sqrt(x);
}
static inline double endless_fw_r_sin(double x)
{
    return sin(x);
}
static inline double endless_fw_r_cos(double x)
{
    return cos(x);
}
static inline double endless_fw_r_fabs(double x)
{
    return fabs(x);
}
static inline double endless_fw_r_fmax(double a, double b)
{
    return fmax(a, b);
}
static inline endless_status_t
endless_fw_r_data_init(const endless_fw_model_t *m, endless_fw_data_t *d, endless_model_fault_t *f)
{
    return endless_data_init_f64(m, d, f);
}
static inline endless_status_t endless_fw_r_ik(const endless_fw_model_t *m,
                                               const endless_fw_pose_t *p, endless_fw_data_t *d)
{
    return endless_ik_f64(m, p, d);
}
static inline endless_status_t endless_fw_r_rot_from_rpy(double r, double p, double y, double R[9])
{
    return endless_rot_from_rpy_f64(r, p, y, R);
}
static inline endless_status_t endless_fw_r_rot_to_rpy(const double R[9], double *r, double *p,
                                                       double *y)
{
    return endless_rot_to_rpy_f64(R, r, p, y);
}
static inline void endless_fw_r_fd_opts_default(endless_fw_fd_opts_t *o)
{
    endless_fd_opts_default_f64(o);
}
static inline endless_status_t endless_fw_r_fd_icf(const endless_fw_model_t *m,
                                                   endless_fw_data_t *d, const double w[6],
                                                   const endless_fw_fd_opts_t *o, double f[],
                                                   endless_fw_fd_info_t *info)
{
    return endless_fd_icf_f64(m, d, w, o, f, info);
}
static inline endless_status_t endless_fw_r_fd_nearest(const endless_fw_model_t *m,
                                                       endless_fw_data_t *d, const double w[6],
                                                       const endless_fw_fd_opts_t *o,
                                                       endless_fw_fd_warm_t *warm, double f[],
                                                       endless_fw_fd_info_t *info)
{
    return endless_fd_nearest_f64(m, d, w, o, warm, f, info);
}
static inline void endless_fw_r_fd_warm_reset(endless_fw_fd_warm_t *warm)
{
    endless_fd_warm_reset_f64(warm);
}
static inline endless_status_t endless_fw_r_chol6_factor(uint8_t n, const double G[36], double tol,
                                                         endless_fw_chol6_t *c)
{
    return endless_chol6_factor_f64(n, G, tol, c);
}
static inline endless_status_t endless_fw_r_chol6_solve(const endless_fw_chol6_t *c,
                                                        const double b[6], double x[6])
{
    return endless_chol6_solve_f64(c, b, x);
}

#endif

/* The image's double model in the step's format (the f64 build copies it). */
static inline void endless_fw_r_model_from_f64(const endless_model_f64_t *in,
                                               endless_fw_model_t *out)
{
    out->m = in->m;
    for (int i = 0; i < ENDLESS_MAX_CABLES; i++) {
        for (int k = 0; k < 3; k++) {
            out->base[i][k] = (endless_fw_real_t)in->base[i][k];
            out->platform[i][k] = (endless_fw_real_t)in->platform[i][k];
        }
        out->f_min[i] = (endless_fw_real_t)in->f_min[i];
        out->f_max[i] = (endless_fw_real_t)in->f_max[i];
        out->pulley[i] = in->pulley[i];
        for (int k = 0; k < 3; k++) {
            out->pulley_axis[i][k] = (endless_fw_real_t)in->pulley_axis[i][k];
        }
        out->pulley_radius_m[i] = (endless_fw_real_t)in->pulley_radius_m[i];
    }
}

#ifdef __cplusplus
}
#endif

#endif
