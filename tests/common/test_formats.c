/* float and Q16.16 against double on the same poses (one binary links all three builds).
 *
 * For each robot, N random poses over its workspace: IK lengths, CF and ICF forces. Forces
 * are compared where both formats accept with the same clamped set; the error bound is
 * relative to the force band f_max - f_min. Accept/reject disagreements happen only at the
 * border of the feasible set and are counted and bounded. Output buffers carry guard words. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>

#include <cmocka.h>

#include "endless/forces.h"
#include "robots.h"

#define PI 3.14159265358979323846
#define POSES 2000
#define GUARD_F64 -777.0
#define GUARD_F32 -777.0f
#define GUARD_Q16 ((endless_q16_t)0x5A5A5A5A)

/* Bounds (measured worst values are printed by the test and recorded in docs/numerics.md) */
#define F32_FORCE_REL 2e-3 /* of f_max - f_min; measured 1.4e-3 */
#define Q16_FORCE_REL 5e-3 /* measured 4.6e-3, tighter than the required 1 % */
#define F32_LEN_ABS 2e-6   /* m */
#define Q16_LEN_ABS 1e-4   /* m */
#define DECISION_REL 0.01  /* share of poses where a format decides differently */

typedef struct {
    const char *name;
    endless_model_f64_t m;
    double lo[3], hi[3];
    double tilt;
} robot_case_t;

typedef struct {
    double len_err, force_err;
    int accepted, compared, differ;
} stats_t;

static void note_force_err(stats_t *s, double err)
{
    s->force_err = fmax(s->force_err, err);
}

static void run_case(const robot_case_t *rc, stats_t *s32, stats_t *s16, stats_t *c32, stats_t *c16)
{
    endless_model_f32_t m32;
    endless_model_q16_t m16;
    endless_test_model_to_f32(&rc->m, &m32);
    assert_int_equal(endless_test_model_to_q16(&rc->m, &m16), 0);
    static endless_data_f64_t d64;
    static endless_data_f32_t d32;
    static endless_data_q16_t d16;
    assert_int_equal(endless_data_init_f64(&rc->m, &d64, NULL), ENDLESS_OK);
    assert_int_equal(endless_data_init_f32(&m32, &d32, NULL), ENDLESS_OK);
    assert_int_equal(endless_data_init_q16(&m16, &d16, NULL), ENDLESS_OK);
    const int m = rc->m.m;
    const double band = rc->m.f_max[0] - rc->m.f_min[0];
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 2024);
    for (int n = 0; n < POSES; n++) {
        double x = endless_test_rng_uniform(&rng, rc->lo[0], rc->hi[0]);
        double y = endless_test_rng_uniform(&rng, rc->lo[1], rc->hi[1]);
        double z = endless_test_rng_uniform(&rng, rc->lo[2], rc->hi[2]);
        double roll = endless_test_rng_uniform(&rng, -rc->tilt, rc->tilt);
        double pitch = endless_test_rng_uniform(&rng, -rc->tilt, rc->tilt);
        double yaw = endless_test_rng_uniform(&rng, -PI, PI);
        endless_pose_f64_t p64;
        endless_pose_f32_t p32;
        endless_pose_q16_t p16;
        endless_test_pose_f64(x, y, z, roll, pitch, yaw, &p64);
        endless_test_pose_to_f32(&p64, &p32);
        (void)endless_rot_from_rpy_f32((float)roll, (float)pitch, (float)yaw, p32.R);
        assert_int_equal(endless_test_pose_q16(x, y, z, roll, pitch, yaw, &p16), 0);
        assert_int_equal(endless_ik_f64(&rc->m, &p64, &d64), ENDLESS_OK);
        assert_int_equal(endless_ik_f32(&m32, &p32, &d32), ENDLESS_OK);
        assert_int_equal(endless_ik_q16(&m16, &p16, &d16), ENDLESS_OK);
        for (int i = 0; i < m; i++) {
            s32->len_err = fmax(s32->len_err, fabs((double)d32.length[i] - d64.length[i]));
            s16->len_err =
                fmax(s16->len_err, fabs(endless_q16_to_f64(d16.length[i]) - d64.length[i]));
        }
        for (int method = 0; method < 2; method++) {
            double f64[ENDLESS_MAX_CABLES + 1];
            float f32[ENDLESS_MAX_CABLES + 1];
            endless_q16_t f16[ENDLESS_MAX_CABLES + 1];
            f64[m] = GUARD_F64;
            f32[m] = GUARD_F32;
            f16[m] = GUARD_Q16;
            endless_fd_info_f64_t i64;
            endless_fd_info_f32_t i32;
            endless_fd_info_q16_t i16;
            endless_status_t a, b, c;
            if (method == 0) {
                a = endless_fd_icf_f64(&rc->m, &d64, NULL, NULL, f64, &i64);
                b = endless_fd_icf_f32(&m32, &d32, NULL, NULL, f32, &i32);
                c = endless_fd_icf_q16(&m16, &d16, NULL, NULL, f16, &i16);
            } else {
                a = endless_fd_cf_f64(&rc->m, &d64, NULL, NULL, f64, &i64);
                b = endless_fd_cf_f32(&m32, &d32, NULL, NULL, f32, &i32);
                c = endless_fd_cf_q16(&m16, &d16, NULL, NULL, f16, &i16);
            }
            assert_true(f64[m] == GUARD_F64 && f32[m] == GUARD_F32 && f16[m] == GUARD_Q16);
            stats_t *t32 = method == 0 ? s32 : c32;
            stats_t *t16 = method == 0 ? s16 : c16;
            t32->accepted += (b == ENDLESS_OK);
            t16->accepted += (c == ENDLESS_OK);
            t32->differ += ((a == ENDLESS_OK) != (b == ENDLESS_OK));
            t16->differ += ((a == ENDLESS_OK) != (c == ENDLESS_OK));
            if (a == ENDLESS_OK && b == ENDLESS_OK && i64.clamped_mask == i32.clamped_mask) {
                t32->compared++;
                for (int i = 0; i < m; i++) {
                    note_force_err(t32, fabs((double)f32[i] - f64[i]) / band);
                }
            }
            if (a == ENDLESS_OK && c == ENDLESS_OK && i64.clamped_mask == i16.clamped_mask) {
                t16->compared++;
                for (int i = 0; i < m; i++) {
                    note_force_err(t16, fabs(endless_q16_to_f64(f16[i]) - f64[i]) / band);
                }
            }
            /* whatever the format decided, an accepted answer is inside the bounds */
            for (int i = 0; i < m; i++) {
                if (b == ENDLESS_OK) {
                    assert_true(f32[i] >= m32.f_min[i] && f32[i] <= m32.f_max[i]);
                }
                if (c == ENDLESS_OK) {
                    assert_true(f16[i] >= m16.f_min[i] && f16[i] <= m16.f_max[i]);
                }
            }
        }
    }
}

static void report_and_check(const char *robot, const char *method, const stats_t *s32,
                             const stats_t *s16)
{
    print_message("%-14s %-3s f32: force %.2e of band (%d compared), %d/%d differ | "
                  "q16: force %.2e of band (%d compared), %d/%d differ\n",
                  robot, method, s32->force_err, s32->compared, s32->differ, POSES, s16->force_err,
                  s16->compared, s16->differ, POSES);
    assert_true(s32->len_err <= F32_LEN_ABS);
    assert_true(s16->len_err <= Q16_LEN_ABS);
    assert_true(s32->force_err <= F32_FORCE_REL);
    assert_true(s16->force_err <= Q16_FORCE_REL);
    assert_true(s32->differ <= DECISION_REL * POSES);
    assert_true(s16->differ <= DECISION_REL * POSES);
}

static void run_robot(const robot_case_t *rc)
{
    stats_t s32 = {0}, s16 = {0}, c32 = {0}, c16 = {0};
    run_case(rc, &s32, &s16, &c32, &c16);
    assert_true(s32.compared > POSES / 20); /* the comparison is not vacuous */
    print_message("%-14s IK  f32: length %.2e m | q16: length %.2e m\n", rc->name, s32.len_err,
                  s16.len_err);
    report_and_check(rc->name, "ICF", &s32, &s16);
    report_and_check(rc->name, "CF", &c32, &c16);
}

static void test_z12(void **state)
{
    (void)state;
    robot_case_t rc = {"z12/10N", {0}, {-1.6, -1.6, 0.2}, {1.6, 1.6, 2.8}, 0.0};
    endless_test_z12_paper(&rc.m, 10.0);
    run_robot(&rc);
    rc.name = "z12/100N";
    endless_test_z12_paper(&rc.m, 100.0);
    run_robot(&rc);
    rc.name = "z12/100N/tilt";
    rc.tilt = 0.2;
    run_robot(&rc);
}

static void test_cube8(void **state)
{
    (void)state;
    robot_case_t rc = {"cube8/10N", {0}, {-1.5, -1.5, 0.5}, {1.5, 1.5, 2.5}, 0.3};
    endless_test_cube8(&rc.m, 10.0);
    run_robot(&rc);
    rc.name = "cube8/100N";
    endless_test_cube8(&rc.m, 100.0);
    run_robot(&rc);
}

/* The q16 force error bound of docs/numerics.md ("q16 nearest: a derived error bound"), checked
 * on one pose both formats accept with the same active set S (free cables) and the same
 * sides of the clamped ones, |S| >= 6 and A_S of rank 6. Delta = f16 - f64 splits into its
 * part in range(A_S), of length sqrt(v^T G^-1 v) with G = A_S^T A_S and v = A_S^T Delta_S =
 * r16 - r64 - A_C^T Delta_C (the f64 residuals of both answers, the clamped cables' rounding),
 * and its part in null(A_S^T), which is P_N (f16_S - f_m + A_S mu16) because f64_S - f_m lies in
 * range(A_S): at most the quantisation (A_S - A16_S) mu16 of the structure matrix times
 * q16's own multipliers mu16 plus 2 LSB per cable (its rounding of f_m - A16 mu16 and of the
 * midpoint of the inward-rounded bounds). Returns 1 checked, 0 not applicable, -1 violated. */
typedef struct {
    int checked;
    int skipped;
    double worst_err;       /* largest |f16 - f64|_2 [N] */
    double worst_err_bound; /* its bound */
    double worst_ratio;     /* largest |f16 - f64|_2 / bound */
    double worst_bound;
    double worst_v; /* largest |v|_inf [N or N m] */
    int within_1pc; /* poses whose bound is <= 1 % of the band */
} q16_bound_t;

static int q16_bound_check(const endless_model_f64_t *m64, const endless_data_f64_t *d64,
                           const endless_data_q16_t *d16, const double w[6], const double f64[],
                           const endless_q16_t f16[], uint32_t clamped64,
                           const endless_fd_warm_q16_t *warm16, q16_bound_t *qb)
{
    const int m = m64->m;
    const double lsb = ldexp(1.0, (int)d16->f_shift - 16); /* one scaled LSB in newtons */
    double dl[ENDLESS_MAX_CABLES];
    uint32_t clamped16 = 0;
    for (int i = 0; i < m; i++) {
        const double x = endless_q16_to_f64(f16[i]);
        dl[i] = x - f64[i];
        const double lo = m64->f_min[i];
        const double hi = m64->f_max[i];
        /* q16 clamps to its bounds rounded inwards: within one LSB of the model's */
        if (x <= lo + lsb || x >= hi - lsb) {
            clamped16 |= 1u << i;
        }
        if ((clamped64 & (1u << i)) != 0u && (fabs(x - f64[i]) > lsb)) {
            qb->skipped++; /* another side, or q16 free: another active set */
            return 0;
        }
    }
    int k_free = 0;
    for (int i = 0; i < m; i++) {
        k_free += (clamped64 & (1u << i)) == 0u;
    }
    if (clamped16 != clamped64 || k_free < 6) {
        qb->skipped++;
        return 0;
    }
    /* v = r16 - r64 - A_C^T Delta_C and G = A_S^T A_S, in f64 */
    double v[6];
    double G[36] = {0};
    for (int a = 0; a < 6; a++) {
        double r16 = w[a];
        double r64 = w[a];
        double dc = 0.0;
        for (int i = 0; i < m; i++) {
            r16 += d64->at[a][i] * endless_q16_to_f64(f16[i]);
            r64 += d64->at[a][i] * f64[i];
            if ((clamped64 & (1u << i)) != 0u) {
                dc += d64->at[a][i] * dl[i];
            }
        }
        v[a] = r16 - r64 - dc;
        for (int b = 0; b < 6; b++) {
            for (int i = 0; i < m; i++) {
                if ((clamped64 & (1u << i)) == 0u) {
                    G[6 * a + b] += d64->at[a][i] * d64->at[b][i];
                }
            }
        }
    }
    endless_chol6_f64_t ch;
    double x[6];
    if (endless_chol6_factor_f64(6, G, 1e-12, &ch) != ENDLESS_OK ||
        endless_chol6_solve_f64(&ch, v, x) != ENDLESS_OK) {
        qb->skipped++;
        return 0;
    }
    double vgv = 0.0;
    for (int a = 0; a < 6; a++) {
        vgv += v[a] * x[a];
    }
    /* q16's multipliers in unscaled rows and newtons: z_i = f_m,i - sum_k at_ki mu_k */
    const int e = warm16->row_shift;
    double mu[6];
    for (int a = 0; a < 6; a++) {
        const int sh = (a < 3) ? ((e < 0) ? -e : 0) : ((e > 0) ? e : 0);
        mu[a] = ldexp(endless_q16_to_f64(warm16->lambda[a]), sh + (int)d16->f_shift);
    }
    double qa = 0.0;
    double err2 = 0.0;
    for (int i = 0; i < m; i++) {
        if ((clamped64 & (1u << i)) != 0u) {
            continue;
        }
        double s = 0.0;
        for (int a = 0; a < 6; a++) {
            s += (d64->at[a][i] - endless_q16_to_f64(d16->at[a][i])) * mu[a];
        }
        qa += s * s;
        err2 += dl[i] * dl[i];
    }
    const double bound = sqrt(fmax(vgv, 0.0)) + sqrt(qa) + 2.0 * lsb * sqrt((double)k_free);
    const double err = sqrt(err2);
    qb->checked++;
    if (err > qb->worst_err) {
        qb->worst_err = err;
        qb->worst_err_bound = bound;
    }
    qb->worst_ratio = fmax(qb->worst_ratio, err / bound);
    qb->worst_bound = fmax(qb->worst_bound, bound);
    for (int a = 0; a < 6; a++) {
        qb->worst_v = fmax(qb->worst_v, fabs(v[a]));
    }
    qb->within_1pc += bound <= 0.01 * (m64->f_max[0] - m64->f_min[0]);
    /* the f64 answer's own error (its residual tolerance, 1e-10 2^s) and f64 rounding */
    return (err <= bound * (1.0 + 1e-9) + 1e-9 * lsb) ? 1 : -1;
}

/* nearest in f32 and q16 against f64 on NEAR_POSES poses with wrenches, for Z12, cube8 and
 * Z12 scaled by 10 (20 x 20 x 30 m frame, 3 m platform). Every pose where two formats both
 * accept is compared: nearest is unique, so no same-clamped-set filter is needed. */
#define NEAR_POSES 40000

static void near_case(const char *name, const endless_model_f64_t *m64, const double lo[3],
                      const double hi[3], double tilt, double wscale)
{
    endless_model_f32_t m32;
    endless_model_q16_t m16;
    endless_test_model_to_f32(m64, &m32);
    assert_int_equal(endless_test_model_to_q16(m64, &m16), 0);
    static endless_data_f64_t d64;
    static endless_data_f32_t d32;
    static endless_data_q16_t d16;
    assert_int_equal(endless_data_init_f64(m64, &d64, NULL), ENDLESS_OK);
    assert_int_equal(endless_data_init_f32(&m32, &d32, NULL), ENDLESS_OK);
    assert_int_equal(endless_data_init_q16(&m16, &d16, NULL), ENDLESS_OK);
    const int m = m64->m;
    const double band = m64->f_max[0] - m64->f_min[0];
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 77);
    double e32 = 0.0, e16 = 0.0;
    int both64 = 0, ok64 = 0, differ32 = 0, differ16 = 0, n = 0;
    double worst_pose[6] = {0};
    q16_bound_t qb = {0};
    for (int k = 0; k < NEAR_POSES; k++) {
        const double x = endless_test_rng_uniform(&rng, lo[0], hi[0]);
        const double y = endless_test_rng_uniform(&rng, lo[1], hi[1]);
        const double z = endless_test_rng_uniform(&rng, lo[2], hi[2]);
        const double roll = endless_test_rng_uniform(&rng, -tilt, tilt);
        const double pitch = endless_test_rng_uniform(&rng, -tilt, tilt);
        const double yaw = endless_test_rng_uniform(&rng, -PI, PI);
        double w[6];
        for (int a = 0; a < 6; a++) {
            w[a] = (k % 2) ? wscale * (a < 3 ? 0.1 : 0.02) * endless_test_rng_uniform(&rng, -1, 1)
                           : 0.0;
        }
        endless_pose_f64_t p64;
        endless_pose_f32_t p32;
        endless_pose_q16_t p16;
        endless_test_pose_f64(x, y, z, roll, pitch, yaw, &p64);
        endless_test_pose_to_f32(&p64, &p32);
        if (endless_test_pose_q16(x, y, z, roll, pitch, yaw, &p16) != 0) {
            continue;
        }
        if (endless_ik_f64(m64, &p64, &d64) != ENDLESS_OK ||
            endless_ik_f32(&m32, &p32, &d32) != ENDLESS_OK ||
            endless_ik_q16(&m16, &p16, &d16) != ENDLESS_OK) {
            continue;
        }
        float w32[6];
        endless_q16_t w16[6];
        for (int a = 0; a < 6; a++) {
            w32[a] = (float)w[a];
            assert_int_equal(endless_q16_from_f64(w[a], &w16[a]), ENDLESS_OK);
        }
        double f64[ENDLESS_MAX_CABLES + 1];
        float f32[ENDLESS_MAX_CABLES + 1];
        endless_q16_t f16[ENDLESS_MAX_CABLES + 1];
        f64[m] = GUARD_F64;
        f32[m] = GUARD_F32;
        f16[m] = GUARD_Q16;
        endless_fd_info_f64_t i64;
        endless_fd_warm_q16_t warm16; /* reset: a cold call, only to read its multipliers */
        endless_fd_warm_reset_q16(&warm16);
        const int a64 = endless_fd_nearest_f64(m64, &d64, w, NULL, NULL, f64, &i64) == ENDLESS_OK;
        const int a32 =
            endless_fd_nearest_f32(&m32, &d32, w32, NULL, NULL, f32, NULL) == ENDLESS_OK;
        const int a16 =
            endless_fd_nearest_q16(&m16, &d16, w16, NULL, &warm16, f16, NULL) == ENDLESS_OK;
        assert_true(f64[m] == GUARD_F64 && f32[m] == GUARD_F32 && f16[m] == GUARD_Q16);
        n++;
        ok64 += a64;
        differ32 += a64 != a32;
        differ16 += a64 != a16;
        if (a64 && a32 && a16) {
            both64++;
        }
        if (a64 && a16) {
            const int c =
                q16_bound_check(m64, &d64, &d16, w, f64, f16, i64.clamped_mask, &warm16, &qb);
            assert_true(c >= 0);
        }
        for (int i = 0; i < m; i++) {
            if (a64 && a32) {
                e32 = fmax(e32, fabs((double)f32[i] - f64[i]) / band);
            }
            if (a64 && a16) {
                const double e = fabs(endless_q16_to_f64(f16[i]) - f64[i]) / band;
                if (e > e16) {
                    e16 = e;
                    const double wp[6] = {x, y, z, roll, pitch, yaw};
                    for (int a = 0; a < 6; a++) {
                        worst_pose[a] = wp[a];
                    }
                }
            }
        }
    }
    print_message("%-16s nearest, %d poses (half with wrenches): f64 accepts %d; worst force "
                  "error / band f32 %.2e, q16 %.2e (at r = (%.4f, %.4f, %.4f), rpy = (%.4f, "
                  "%.4f, %.4f)); decisions differ f32 %d, q16 %d\n",
                  name, n, ok64, e32, e16, worst_pose[0], worst_pose[1], worst_pose[2],
                  worst_pose[3], worst_pose[4], worst_pose[5], differ32, differ16);
    print_message("%-16s q16 bound: %d poses of the same active set (%d not: other set or < 6 "
                  "free), force error <= bound on all; largest error %.3e N (bound %.3e N), "
                  "largest error / bound %.3f, largest bound %.3e N; bound <= 1 %% of the band "
                  "on %d; largest |v| %.3e\n",
                  name, qb.checked, qb.skipped, qb.worst_err, qb.worst_err_bound, qb.worst_ratio,
                  qb.worst_bound, qb.within_1pc, qb.worst_v);
    assert_true(n >= NEAR_POSES * 9 / 10);
    assert_true(both64 > n / 20);
    assert_true(qb.checked > both64 / 2);
    /* no force bound asserted yet: where the feasible set is thin the optimum moves far
     * within the formats' equilibrium tolerances (measured: docs/numerics.md) */
    assert_true(differ32 <= n * DECISION_REL);
    assert_true(differ16 <= n * DECISION_REL);
}

static void test_nearest_formats(void **state)
{
    (void)state;
    endless_model_f64_t md;
    const double zlo[3] = {-1.6, -1.6, 0.2}, zhi[3] = {1.6, 1.6, 2.8};
    endless_test_z12_paper(&md, 100.0);
    near_case("z12/100N/tilt", &md, zlo, zhi, 0.2, 100.0);
    endless_test_cube8(&md, 100.0);
    const double clo[3] = {-1.5, -1.5, 0.5}, chi[3] = {1.5, 1.5, 2.5};
    near_case("cube8/100N", &md, clo, chi, 0.3, 100.0);
    /* Z12 ten times larger: anchors x 10 (frame 40 x 40 x 30 m, platform radius 3 m) */
    endless_test_z12_paper(&md, 1000.0);
    for (int i = 0; i < md.m; i++) {
        for (int k = 0; k < 3; k++) {
            md.base[i][k] *= 10.0;
            md.platform[i][k] *= 10.0;
        }
    }
    const double blo[3] = {-16.0, -16.0, 2.0}, bhi[3] = {16.0, 16.0, 28.0};
    near_case("z12x10/1000N", &md, blo, bhi, 0.2, 1000.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_z12),
        cmocka_unit_test(test_cube8),
        cmocka_unit_test(test_nearest_formats),
    };
    return cmocka_run_group_tests_name("formats", tests, NULL, NULL);
}
