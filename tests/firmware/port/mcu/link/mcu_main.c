/* Bare-metal link program of the core: calls every public function of one number format
 * (compiled with ENDLESS_FMT_F64, _F32 or _Q16) on the Endless Z12 of the paper, so that the
 * linker has to pull in the whole core and everything it needs from newlib and libgcc.
 * scripts/mcu-check measures the ELF and, for q16 on the Cortex-M0, proves that nothing of
 * it is floating point. The program is linked, not run: results go to volatile sinks.
 *
 * Constants are written as decimal literals and turned into the format at compile time
 * (MCU_S, MCU_A): only static initialisers use them, so even an -O0 q16 build has no
 * floating point at run time. */
#include <stddef.h>
#include <stdint.h>

#include "endless/forces.h"
#include "endless/kinematics.h"
#include "endless/linalg.h"
#include "endless/model.h"
#include "endless/scalar.h"
#include "endless/status.h"

#if defined(ENDLESS_FMT_Q16)
#define ENDLESS_SFX _q16
typedef endless_q16_t mcu_s_t;
typedef endless_acc_q16_t mcu_a_t;
/* decimal literal -> Q16.16 (scalar) and Q32.32 (accumulator), rounded to nearest */
#define MCU_S(x) ((endless_q16_t)((x)*65536.0 + (((x) >= 0) ? 0.5 : -0.5)))
#define MCU_A(x) ((endless_acc_q16_t)((x)*4294967296.0 + (((x) >= 0) ? 0.5 : -0.5)))
#elif defined(ENDLESS_FMT_F32)
#define ENDLESS_SFX _f32
typedef endless_f32_t mcu_s_t;
typedef endless_acc_f32_t mcu_a_t;
#define MCU_S(x) ((endless_f32_t)(x))
#define MCU_A(x) ((endless_acc_f32_t)(x))
#elif defined(ENDLESS_FMT_F64)
#define ENDLESS_SFX _f64
typedef endless_f64_t mcu_s_t;
typedef endless_acc_f64_t mcu_a_t;
#define MCU_S(x) ((endless_f64_t)(x))
#define MCU_A(x) ((endless_acc_f64_t)(x))
#else
#error "compile with one of ENDLESS_FMT_F64, ENDLESS_FMT_F32, ENDLESS_FMT_Q16"
#endif

#include "endless/detail/tmpl.h"

/* Endless Z12 (Pott & Miermeister, Table 1, with r_B = 2, r_P = 0.3 m): base anchors
 * on the corners (-2, 2), (2, 2), (2, -2), (-2, -2) of layers z = 3, 2, 0 m; platform anchors
 * (0.3, 0, 0.5), (0, 0, 0.3), (0, 0, 0) m per layer; f in [1, 10] N. */
#define S3(x, y, z)                                                                                \
    {                                                                                              \
        MCU_S(x), MCU_S(y), MCU_S(z)                                                               \
    }
static const ENDLESS_T(model) k_z12 = {
    .m = 12,
    .base = {S3(-2.0, 2.0, 3.0), S3(2.0, 2.0, 3.0), S3(2.0, -2.0, 3.0), S3(-2.0, -2.0, 3.0),
             S3(-2.0, 2.0, 2.0), S3(2.0, 2.0, 2.0), S3(2.0, -2.0, 2.0), S3(-2.0, -2.0, 2.0),
             S3(-2.0, 2.0, 0.0), S3(2.0, 2.0, 0.0), S3(2.0, -2.0, 0.0), S3(-2.0, -2.0, 0.0)},
    .platform = {S3(0.3, 0.0, 0.5), S3(0.3, 0.0, 0.5), S3(0.3, 0.0, 0.5), S3(0.3, 0.0, 0.5),
                 S3(0.0, 0.0, 0.3), S3(0.0, 0.0, 0.3), S3(0.0, 0.0, 0.3), S3(0.0, 0.0, 0.3),
                 S3(0.0, 0.0, 0.0), S3(0.0, 0.0, 0.0), S3(0.0, 0.0, 0.0), S3(0.0, 0.0, 0.0)},
    .f_min = {MCU_S(1.0), MCU_S(1.0), MCU_S(1.0), MCU_S(1.0), MCU_S(1.0), MCU_S(1.0), MCU_S(1.0),
              MCU_S(1.0), MCU_S(1.0), MCU_S(1.0), MCU_S(1.0), MCU_S(1.0)},
    .f_max = {MCU_S(10.0), MCU_S(10.0), MCU_S(10.0), MCU_S(10.0), MCU_S(10.0), MCU_S(10.0),
              MCU_S(10.0), MCU_S(10.0), MCU_S(10.0), MCU_S(10.0), MCU_S(10.0), MCU_S(10.0)},
};
#undef S3

/* Fig. 3 of the paper: r = (0, 0, 1.5) m is feasible for every yaw; a yaw of 0.5 rad. */
static const mcu_s_t k_position_m[3] = {MCU_S(0.0), MCU_S(0.0), MCU_S(1.5)};
static const mcu_s_t k_rpy_rad[3] = {MCU_S(0.0), MCU_S(0.0), MCU_S(0.5)};
static const mcu_s_t k_tol_residual = MCU_S(0.01); /* [N] */

/* a symmetric positive definite 6x6 (4 on the diagonal, 1 elsewhere) in the accumulator
 * format, and a right-hand side, for chol6_factor/solve on their own */
#define G4 MCU_A(4.0)
#define G1 MCU_A(1.0)
static const mcu_a_t k_gram[36] = {G4, G1, G1, G1, G1, G1, G1, G4, G1, G1, G1, G1,
                                   G1, G1, G4, G1, G1, G1, G1, G1, G1, G4, G1, G1,
                                   G1, G1, G1, G1, G4, G1, G1, G1, G1, G1, G1, G4};
#undef G4
#undef G1
static const mcu_s_t k_rhs[6] = {MCU_S(1.0), MCU_S(2.0), MCU_S(3.0),
                                 MCU_S(4.0), MCU_S(5.0), MCU_S(6.0)};

#if defined(ENDLESS_FMT_Q16)
static const endless_q16_t k_angle_rad = MCU_S(0.5);
static const endless_q16_t k_two = MCU_S(2.0);
static const endless_acc_q16_t k_two_acc = MCU_A(2.0);
#endif

/* Workspace in .bss, as a firmware would hold it (its size shows in the bss column). */
static ENDLESS_T(data) s_data;
static ENDLESS_T(chol6) s_chol;

/* Sinks the compiler must write: every status and a digest of every result. */
#define MCU_CALLS 20
static volatile int32_t g_status[MCU_CALLS];
static volatile mcu_s_t g_result;
static volatile uintptr_t g_text;

static void sink(const mcu_s_t *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        g_result = v[i];
    }
}

int main(void)
{
    size_t k = 0;
    endless_model_fault_t fault;
    ENDLESS_T(pose) pose;
    mcu_s_t rpy[3];
    mcu_s_t quat[4];
    mcu_s_t f[ENDLESS_MAX_CABLES];
    mcu_s_t x[6];
    ENDLESS_T(fd_opts) opts;
    ENDLESS_T(fd_info) info;
    ENDLESS_T(fd_check) check;

    g_status[k++] = ENDLESS_N(model_validate)(&k_z12, &fault);
    g_text = (uintptr_t)endless_model_field_str(fault.field);
    g_status[k++] = ENDLESS_N(data_init)(&k_z12, &s_data, &fault);

    g_status[k++] = ENDLESS_N(rot_from_rpy)(k_rpy_rad[0], k_rpy_rad[1], k_rpy_rad[2], pose.R);
    g_status[k++] = ENDLESS_N(rot_to_rpy)(pose.R, &rpy[0], &rpy[1], &rpy[2]);
    sink(rpy, 3);
    g_status[k++] = ENDLESS_N(rot_to_quat)(pose.R, quat);
    sink(quat, 4);
    g_status[k++] = ENDLESS_N(rot_from_quat)(quat, pose.R);
    sink(pose.R, 9);
    for (size_t i = 0; i < 3; i++) {
        pose.r[i] = k_position_m[i];
    }

    g_status[k++] = ENDLESS_N(ik)(&k_z12, &pose, &s_data);
    sink(s_data.length, k_z12.m);

    ENDLESS_N(fd_opts_default)(&opts);
    g_status[k++] = ENDLESS_N(fd_cf)(&k_z12, &s_data, NULL, &opts, f, &info);
    g_text = (uintptr_t)endless_fd_reason_str(info.reason);
    g_status[k++] = ENDLESS_N(fd_icf)(&k_z12, &s_data, NULL, &opts, f, &info);
    sink(f, k_z12.m);
    /* the warm-started ICF from the empty clamp set: fd_icf's result, through its own code */
    g_status[k++] = ENDLESS_N(fd_icf_warm)(&k_z12, &s_data, NULL, &opts, 0u, 0u, f, &info);
    sink(f, k_z12.m);
    static ENDLESS_T(fd_warm) s_warm;
    ENDLESS_N(fd_warm_reset)(&s_warm);
    g_status[k++] = ENDLESS_N(fd_nearest)(&k_z12, &s_data, NULL, &opts, &s_warm, f, &info);
    sink(f, k_z12.m);
    g_status[k++] = ENDLESS_N(fd_verify)(&k_z12, &s_data, NULL, f, k_tol_residual, &check);
    sink(&check.residual, 1);

    g_status[k++] = ENDLESS_N(chol6_factor)(6u, k_gram, opts.rank_tol, &s_chol);
    g_status[k++] = ENDLESS_N(chol6_solve)(&s_chol, k_rhs, x);
    sink(x, 6);

#if defined(ENDLESS_FMT_Q16)
    endless_q16_t s;
    endless_q16_t c;
    uint8_t domain_err = 0;
    uint8_t overflow = 0;
    endless_q16_sincos(k_angle_rad, &s, &c);
    x[0] = endless_q16_atan2(s, c);
    x[1] = endless_q16_sqrt(k_two, &domain_err);
    x[2] = endless_q16_sqrt_acc(k_two_acc, &domain_err, &overflow);
    x[3] = endless_q16_from_int(3);
    sink(x, 4);
    g_status[k++] = (int32_t)domain_err + (int32_t)overflow;
#endif

    int failures = 0;
    for (size_t i = 0; i < k; i++) {
        failures += (g_status[i] != 0) ? 1 : 0;
    }
    g_text = (uintptr_t)endless_status_str((endless_status_t)g_status[0]);
    return failures;
}
