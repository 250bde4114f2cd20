/* The pulley model of the core's inverse kinematics (docs/cable-model.md), in the format named
 * by ENDLESS_FMT_*, against an independent construction in double: for each swivel angle the
 * cable wraps from a_i until the straight part stops cutting into the pulley (the smallest
 * wrap angle with (p - q) . (q - c) >= 0, found by a scan and bisection), with the swivel
 * angle that puts p in the pulley's plane found by a scan and bisection too (no closed form
 * is shared with the core). The structure-matrix column is checked against central
 * differences of the core's own length (f64). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "pulley_ref.h"
#include "tfmt.h"

#define PI 3.14159265358979323846

static void assert_near(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol)) {
        fail_msg("%s [%s]: got %.9g, want %.9g (tol %.3g)", what, FMT_NAME, got, want, tol);
    }
}

static endless_model_f64_t md;
static tmodel_t model;
static tdata_t data;

static void unit3(double v[3])
{
    const double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= n;
    v[1] /= n;
    v[2] /= n;
}

/* Z12 with a pulley on every cable: the axis points outwards and up or down (towards where a
 * winch on the frame would be), radii 3 to 8 cm */
static int setup(void **state)
{
    (void)state;
    endless_test_z12_paper(&md, 10.0);
    for (int i = 0; i < 12; i++) {
        double w[3] = {md.base[i][0], md.base[i][1], (i < 4) ? 2.0 : ((i < 8) ? -1.0 : -2.5)};
        unit3(w);
        md.pulley[i] = 1;
        memcpy(md.pulley_axis[i], w, sizeof w);
        md.pulley_radius_m[i] = 0.03 + 0.005 * i;
    }
    tmodel_from(&md, &model);
    return F(data_init)(&model, &data, NULL) == ENDLESS_OK ? 0 : -1;
}

/* ---- tests --------------------------------------------------------------------------------- */
static const double k_poses[][6] = {
    {0, 0, 1.5, 0, 0, 0},
    {0.5, -0.3, 1.2, 0.1, -0.2, 0.7},
    {-1.2, 1.0, 2.4, 0, 0, 2.5},
    {1.5, 1.5, 0.4, -0.3, 0.2, -1.0},
    {0.2, -1.6, 2.7, 0.4, 0.1, 3.0},
    {0, 0, 0.8, 0, 0, PI},
};
#define N_POSES (sizeof k_poses / sizeof k_poses[0])

static void test_pulley_against_construction(void **state)
{
    (void)state;
    /* q16 rounds the leave point's angle to about 2 LSB of atan2: 1e-4 rad x 8 cm */
    const double tol = (to_d(from_d(0.1)) == 0.1) ? 2e-6 : 5e-4;
    for (size_t n = 0; n < N_POSES; n++) {
        const double *ps = k_poses[n];
        tpose_t p;
        tpose_make(ps[0], ps[1], ps[2], ps[3], ps[4], ps[5], &p);
        assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
        endless_pose_f64_t pd;
        endless_test_pose_f64(ps[0], ps[1], ps[2], ps[3], ps[4], ps[5], &pd);
        for (int i = 0; i < 12; i++) {
            double pa[3];
            for (int k = 0; k < 3; k++) {
                pa[k] = pd.r[k];
                for (int j = 0; j < 3; j++) {
                    pa[k] += pd.R[3 * k + j] * md.platform[i][j];
                }
            }
            double wrap;
            const double l =
                ref_length(md.base[i], md.pulley_axis[i], md.pulley_radius_m[i], pa, &wrap);
            char what[64];
            snprintf(what, sizeof what, "pose %zu cable %d length", n, i + 1);
            assert_near(to_d(data.length[i]), l, tol, what);
            snprintf(what, sizeof what, "pose %zu cable %d wrap", n, i + 1);
            assert_near(to_d(data.wrap[i]), wrap, tol / md.pulley_radius_m[i] * 4, what);
            snprintf(what, sizeof what, "pose %zu cable %d arc + free", n, i + 1);
            assert_near(to_d(data.length[i]),
                        md.pulley_radius_m[i] * to_d(data.wrap[i]) + to_d(data.free_length[i]), tol,
                        what);
            /* the pulley makes the cable longer than the straight segment from a_i */
            const double sx = md.base[i][0] - pa[0], sy = md.base[i][1] - pa[1],
                         sz = md.base[i][2] - pa[2];
            snprintf(what, sizeof what, "pose %zu cable %d not shorter", n, i + 1);
            if (!(to_d(data.length[i]) >= sqrt(sx * sx + sy * sy + sz * sz) - tol)) {
                fail_msg("%s [%s]", what, FMT_NAME);
            }
        }
    }
}

#if defined(ENDLESS_FMT_F64)
/* the column of A^T is minus the gradient of the length: dl/dr = -u, dl/dtheta = -(R b x u)
 * (theta: a small rotation about a world axis, R -> Rot(theta) R) */
static void test_pulley_gradient(void **state)
{
    (void)state;
    const double h = 1e-6;
    for (size_t n = 0; n < N_POSES; n++) {
        const double *ps = k_poses[n];
        tpose_t p0;
        tpose_make(ps[0], ps[1], ps[2], ps[3], ps[4], ps[5], &p0);
        assert_int_equal(F(ik)(&model, &p0, &data), ENDLESS_OK);
        double col[6][12];
        for (int k = 0; k < 6; k++) {
            for (int i = 0; i < 12; i++) {
                col[k][i] = data.at[k][i];
            }
        }
        for (int k = 0; k < 6; k++) {
            double lp[12], lm[12];
            for (int sgn = -1; sgn <= 1; sgn += 2) {
                tpose_t p = p0;
                if (k < 3) {
                    p.r[k] += sgn * h;
                } else {
                    double Rd[9];
                    const double a = sgn * h;
                    const double ax = (k == 3) ? a : 0, ay = (k == 4) ? a : 0,
                                 az = (k == 5) ? a : 0;
                    /* exact rotation about a world axis by angle a */
                    double rr[9];
                    (void)endless_rot_from_rpy_f64(ax, ay, az, rr);
                    for (int r = 0; r < 3; r++) {
                        for (int c = 0; c < 3; c++) {
                            Rd[3 * r + c] = 0;
                            for (int j = 0; j < 3; j++) {
                                Rd[3 * r + c] += rr[3 * r + j] * p0.R[3 * j + c];
                            }
                        }
                    }
                    memcpy(p.R, Rd, sizeof Rd);
                }
                assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
                memcpy(sgn < 0 ? lm : lp, data.length, sizeof lp);
            }
            for (int i = 0; i < 12; i++) {
                char what[64];
                snprintf(what, sizeof what, "pose %zu cable %d dl/dx[%d]", n, i + 1, k);
                assert_near(-(lp[i] - lm[i]) / (2 * h), col[k][i], 1e-7, what);
            }
        }
    }
}
#endif

/* a model without pulleys: free length = length, leave point = a_i, no wrap */
static void test_no_pulley_unchanged(void **state)
{
    (void)state;
    endless_model_f64_t plain;
    endless_test_z12_paper(&plain, 10.0);
    tmodel_t mp;
    memset(&mp, 0, sizeof mp);
    tmodel_from(&plain, &mp);
    tdata_t dp;
    assert_int_equal(F(data_init)(&mp, &dp, NULL), ENDLESS_OK);
    tpose_t p;
    tpose_make(0.3, -0.2, 1.4, 0.1, 0, 1.0, &p);
    assert_int_equal(F(ik)(&mp, &p, &dp), ENDLESS_OK);
    for (int i = 0; i < 12; i++) {
        assert_true(dp.free_length[i] == dp.length[i]);
        assert_true(dp.wrap[i] == 0);
        for (int k = 0; k < 3; k++) {
            assert_true(dp.leave[i][k] == mp.base[i][k]);
        }
    }
}

static void test_pulley_validation(void **state)
{
    (void)state;
    endless_model_fault_t fault;
    tmodel_t bad = model;
    bad.pulley[3] = 2;
    assert_int_equal(F(model_validate)(&bad, &fault), ENDLESS_E_RANGE);
    assert_int_equal(fault.field, ENDLESS_MODEL_FIELD_PULLEY);
    assert_int_equal(fault.cable, 3);
    bad = model;
    bad.pulley_axis[5][0] = from_d(0.5 * to_d(bad.pulley_axis[5][0]));
    assert_int_equal(F(model_validate)(&bad, &fault), ENDLESS_E_RANGE);
    assert_int_equal(fault.cable, 5);
    bad = model;
    bad.pulley_radius_m[0] = from_d(0.0);
    assert_int_equal(F(model_validate)(&bad, &fault), ENDLESS_E_RANGE);
    bad = model;
    bad.pulley_radius_m[0] = from_d(1.5);
    assert_int_equal(F(model_validate)(&bad, &fault), ENDLESS_E_RANGE);
    assert_int_equal(fault.field, ENDLESS_MODEL_FIELD_PULLEY);
    /* a platform anchor inside the pulley's circle has no tangent */
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    const double c[3] = {md.base[10][0] + 0.5 * md.pulley_radius_m[10] * md.base[10][0] / 2.0,
                         md.base[10][1] + 0.5 * md.pulley_radius_m[10] * md.base[10][1] / 2.0,
                         md.base[10][2]};
    tpose_make(c[0], c[1], c[2], 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_E_SINGULAR);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pulley_against_construction),
#if defined(ENDLESS_FMT_F64)
        cmocka_unit_test(test_pulley_gradient),
#endif
        cmocka_unit_test(test_no_pulley_unchanged),
        cmocka_unit_test(test_pulley_validation),
    };
    return cmocka_run_group_tests_name("pulley_" FMT_NAME, tests, setup, NULL);
}
