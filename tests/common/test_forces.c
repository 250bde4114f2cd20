/* Closed-form, improved closed-form and nearest force distribution and verify, in the format named
 * by ENDLESS_FMT_*. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "tfmt.h"

#define PI 3.14159265358979323846

#if defined(ENDLESS_FMT_F64)
#define FIG3_RESIDUAL 1e-9 /* the bound for double */
#elif defined(ENDLESS_FMT_F32)
#define FIG3_RESIDUAL 2e-4
#else
#define FIG3_RESIDUAL 2e-2
#endif

static tmodel_t model;
static tdata_t data;

static void load_z12(double fmax)
{
    endless_model_f64_t md;
    endless_test_z12_paper(&md, fmax);
    tmodel_from(&md, &model);
    assert_int_equal(F(data_init)(&model, &data, NULL), ENDLESS_OK);
}

/* ik at a random untilted pose of the frame box; 1 when it succeeded */
static int random_ik(endless_test_rng_t *rng)
{
    tpose_t p;
    tpose_make(endless_test_rng_uniform(rng, -1.5, 1.5), endless_test_rng_uniform(rng, -1.5, 1.5),
               endless_test_rng_uniform(rng, 0.3, 2.7), 0, 0,
               endless_test_rng_uniform(rng, -PI, PI), &p);
    return F(ik)(&model, &p, &data) == ENDLESS_OK;
}

/* The paper's Fig. 3: at r = (0, 0, 1.5) every yaw angle of a full turn has all 12 forces in
 * [1, 10] N. 360 angles, each accepted by ICF and independently verified. */
static void test_fig3_full_turn(void **state)
{
    (void)state;
    load_z12(10.0);
    double worst_res = 0.0;
    for (int k = 0; k < 360; k++) {
        double yaw = -PI + 2.0 * PI * k / 360.0;
        tpose_t p;
        tpose_make(0, 0, 1.5, 0, 0, yaw, &p);
        assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
        tsc_t f[ENDLESS_MAX_CABLES + 1];
        f[12] = from_d(12345.0); /* guard word after the 12 outputs */
        tinfo_t info;
        endless_status_t st = F(fd_icf)(&model, &data, NULL, NULL, f, &info);
        if (st != ENDLESS_OK) {
            fail_msg("yaw %d deg: status %d (%s), reason %s", k - 180, st, endless_status_str(st),
                     endless_fd_reason_str(info.reason));
        }
        assert_int_equal(to_d(f[12]), 12345.0);
        for (int i = 0; i < 12; i++) {
            assert_true(to_d(f[i]) >= 1.0 && to_d(f[i]) <= 10.0);
        }
        tcheck_t chk;
        assert_int_equal(F(fd_verify)(&model, &data, NULL, f, from_d(FIG3_RESIDUAL), &chk),
                         ENDLESS_OK);
        assert_int_equal(chk.worst_cable, -1);
        if (to_d(chk.residual) > worst_res) {
            worst_res = to_d(chk.residual);
        }
        assert_true(info.solves >= 1 && info.solves <= 12 - 5);
    }
    print_message("[%s] Fig. 3 turn: 360/360 feasible, worst residual %.3g\n", FMT_NAME, worst_res);
    assert_true(worst_res <= FIG3_RESIDUAL);
}

/* Poses where ICF clamps exactly cables 1-4 (the only ones with a moment about z): the
 * remaining 8 cables give a rank-5 system. A least-squares answer of it satisfies the bounds
 * but leaves a moment about z unbalanced (found with a rank-unchecked solve, 0.152 N m for
 * the first pose); it must be reported infeasible. */
static void test_rank_deficient_z12(void **state)
{
    (void)state;
    const struct {
        double fmax, x, y, z, yaw;
    } cases[] = {
        {100.0, 0.51055916216965036, 0.80980339063425877, 0.24131672067273396, 0.24483686777572711},
        {10.0, 0.66286409777668354, 0.18808399677764953, 0.50565494684369272, -2.8847954032897816},
        {100.0, 1.1832774337236205, -0.44487026941939489, 0.27207365376427073, -1.6516100110559886},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        load_z12(cases[c].fmax);
        tpose_t p;
        tpose_make(cases[c].x, cases[c].y, cases[c].z, 0, 0, cases[c].yaw, &p);
        assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
        tsc_t f[ENDLESS_MAX_CABLES];
        tinfo_t info;
        assert_int_equal(F(fd_icf)(&model, &data, NULL, NULL, f, &info), ENDLESS_E_INFEASIBLE);
        assert_int_equal(info.reason, ENDLESS_FD_RANK);
        assert_int_equal(info.clamped_mask, 0xFu);
        assert_int_equal(info.solves, 5);
        /* the last iterate is not a valid distribution and verify says so */
        assert_int_equal(F(fd_verify)(&model, &data, NULL, f, from_d(1e-3), NULL),
                         ENDLESS_E_INFEASIBLE);
    }
    /* also for any tolerance: with rank_tol 0 the Cholesky may pass on rounding noise, and
     * the residual check must still refuse (f64 and f32; q16 sums are exact so the pivot is
     * exactly 0 and the rank check itself refuses) */
    load_z12(100.0);
    tpose_t p;
    tpose_make(cases[0].x, cases[0].y, cases[0].z, 0, 0, cases[0].yaw, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    topts_t o;
    F(fd_opts_default)(&o);
    o.rank_tol = 0;
    tsc_t f[ENDLESS_MAX_CABLES];
    tinfo_t info;
    assert_int_equal(F(fd_icf)(&model, &data, NULL, &o, f, &info), ENDLESS_E_INFEASIBLE);
    assert_true(info.reason == ENDLESS_FD_RANK || info.reason == ENDLESS_FD_RESIDUAL ||
                info.reason == ENDLESS_FD_TOO_FEW);
}

/* Far from the centre CF fails, ICF succeeds after clamping, and both are verified. */
static void test_cf_and_icf_agree(void **state)
{
    (void)state;
    load_z12(10.0);
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 11);
    int cf_ok = 0, icf_ok = 0, icf_only = 0, overflows = 0;
    for (int n = 0; n < 3000; n++) {
        if (!random_ik(&rng)) {
            continue;
        }
        tsc_t fc[ENDLESS_MAX_CABLES], fi[ENDLESS_MAX_CABLES];
        tinfo_t ic, ii;
        endless_status_t sc = F(fd_cf)(&model, &data, NULL, NULL, fc, &ic);
        endless_status_t si = F(fd_icf)(&model, &data, NULL, NULL, fi, &ii);
        assert_true(sc == ENDLESS_OK || sc == ENDLESS_E_INFEASIBLE);
#if defined(ENDLESS_FMT_Q16)
        /* a reduced system with a pivot just above the rank tolerance can have a solution
         * beyond Q16.16: reported as overflow (no distribution), never as a wrong answer */
        if (si == ENDLESS_E_OVERFLOW) {
            assert_int_equal(ii.reason, ENDLESS_FD_NUMERIC);
            overflows++;
            continue;
        }
#endif
        assert_true(si == ENDLESS_OK || si == ENDLESS_E_INFEASIBLE);
        if (sc == ENDLESS_OK) {
            cf_ok++;
            /* CF feasible: ICF takes the same first solve and stops there */
            assert_int_equal(si, ENDLESS_OK);
            assert_int_equal(ii.solves, 1);
            for (int i = 0; i < 12; i++) {
                assert_int_equal(fc[i], fi[i]);
            }
        } else {
            assert_int_equal(ic.reason, ENDLESS_FD_BOUNDS);
            assert_true(ic.worst_cable >= 0 && ic.worst_cable < 12);
            /* the unconstrained CF answer is in equilibrium, only out of bounds */
            tcheck_t chk;
            assert_int_equal(F(fd_verify)(&model, &data, NULL, fc, from_d(1e6), &chk),
                             ENDLESS_E_INFEASIBLE);
            assert_int_equal(chk.worst_cable, ic.worst_cable);
            assert_true(to_d(chk.residual) <= 100 * FIG3_RESIDUAL);
        }
        if (si == ENDLESS_OK) {
            icf_ok++;
            icf_only += (sc != ENDLESS_OK);
            assert_int_equal(F(fd_verify)(&model, &data, NULL, fi, from_d(FIG3_RESIDUAL), NULL),
                             ENDLESS_OK);
        }
        assert_true(ii.solves <= 12 - 5);
    }
    print_message("[%s] 3000 poses: CF %d, ICF %d feasible (%d by ICF only), %d overflows\n",
                  FMT_NAME, cf_ok, icf_ok, icf_only, overflows);
    assert_true(overflows <= 50);
    assert_true(icf_ok > cf_ok);
    assert_true(icf_only > 100);
}

/* the clamp set of an accepted ICF distribution and which of its cables are at f_max */
static uint32_t at_max_of(const tinfo_t *info, const tsc_t f[])
{
    uint32_t mx = 0;
    for (int i = 0; i < 12; i++) {
        if ((info->clamped_mask >> i & 1u) != 0u && f[i] == model.f_max[i]) {
            mx |= 1u << i;
        }
    }
    return mx;
}

/* fd_icf_warm: started from ICF's own final clamp set it takes one solve and keeps that set;
 * from no set (bits beyond m only) it is fd_icf; from a random set every accepted vector
 * verifies, and too few free cables are refused; along a turn, warm-started from the previous
 * yaw's set, it needs fewer solves than cold ICF, fallbacks included. */
static void test_icf_warm(void **state)
{
    (void)state;
    load_z12(10.0);
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, 23);
    int same = 0, random_ok = 0, random_no = 0;
    for (int n = 0; n < 2000; n++) {
        if (!random_ik(&rng)) {
            continue;
        }
        tsc_t fi[ENDLESS_MAX_CABLES], fw[ENDLESS_MAX_CABLES];
        tinfo_t ii, iw;
        const endless_status_t si = F(fd_icf)(&model, &data, NULL, NULL, fi, &ii);
        const endless_status_t s0 =
            F(fd_icf_warm)(&model, &data, NULL, NULL, 0xFFFFF000u, 0u, fw, &iw);
        assert_int_equal(s0, si);
        if (si == ENDLESS_OK) {
            assert_memory_equal(fi, fw, 12 * sizeof(tsc_t));
            same++;
            const endless_status_t sw = F(fd_icf_warm)(&model, &data, NULL, NULL, ii.clamped_mask,
                                                       at_max_of(&ii, fi), fw, &iw);
            assert_int_equal(sw, ENDLESS_OK);
            assert_int_equal(iw.solves, 1);
            assert_int_equal(iw.clamped_mask, ii.clamped_mask);
            assert_int_equal(F(fd_verify)(&model, &data, NULL, fw, from_d(FIG3_RESIDUAL), NULL),
                             ENDLESS_OK);
        }
        /* a random start: 0-6 cables, each at a random bound */
        uint32_t cl = 0, mx = 0;
        const int k = (int)endless_test_rng_uniform(&rng, 0.0, 7.0);
        for (int j = 0; j < k; j++) {
            const int c = (int)endless_test_rng_uniform(&rng, 0.0, 12.0) % 12;
            cl |= 1u << c;
            mx |= endless_test_rng_uniform(&rng, 0.0, 1.0) < 0.5 ? 1u << c : 0u;
        }
        const endless_status_t sr = F(fd_icf_warm)(&model, &data, NULL, NULL, cl, mx, fw, &iw);
#if defined(ENDLESS_FMT_Q16)
        if (sr == ENDLESS_E_OVERFLOW) {
            continue;
        }
#endif
        assert_true(sr == ENDLESS_OK || sr == ENDLESS_E_INFEASIBLE);
        if (sr == ENDLESS_OK) {
            random_ok++;
            assert_int_equal(iw.clamped_mask & cl, cl);
            assert_int_equal(F(fd_verify)(&model, &data, NULL, fw, from_d(FIG3_RESIDUAL), NULL),
                             ENDLESS_OK);
        } else {
            random_no++;
        }
    }
    /* too few free cables: refused before any solve */
    tsc_t fw[ENDLESS_MAX_CABLES];
    tinfo_t iw;
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    assert_int_equal(F(fd_icf_warm)(&model, &data, NULL, NULL, 0x7Fu, 0u, fw, &iw),
                     ENDLESS_E_INFEASIBLE);
    assert_int_equal(iw.reason, ENDLESS_FD_TOO_FEW);
    assert_int_equal(iw.solves, 0);
    /* a turn at r = (1.0, -0.6, 1.8), where ICF clamps (a rejected start falls back to ICF's
     * set, as PoseEvaluator::feasible_warm does) */
    int cold = 0, warm = 0, turn_ok = 0, turn_fallback = 0;
    uint32_t cl = 0, mx = 0;
    for (int k = 0; k < 360; k++) {
        tpose_make(1.0, -0.6, 1.8, 0, 0, -PI + 2.0 * PI * k / 360.0, &p);
        assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
        tsc_t fi[ENDLESS_MAX_CABLES];
        tinfo_t ii;
        if (F(fd_icf)(&model, &data, NULL, NULL, fi, &ii) != ENDLESS_OK) {
            cl = 0;
            mx = 0;
            continue;
        }
        turn_ok++;
        cold += ii.solves;
        if (F(fd_icf_warm)(&model, &data, NULL, NULL, cl, mx, fw, &iw) == ENDLESS_OK) {
            warm += iw.solves;
            cl = iw.clamped_mask;
            mx = at_max_of(&iw, fw);
        } else {
            turn_fallback++;
            warm += iw.solves + ii.solves;
            cl = ii.clamped_mask;
            mx = at_max_of(&ii, fi);
        }
    }
    print_message("[%s] icf_warm: %d poses as ICF; random sets %d accepted, %d refused; turn: "
                  "%d yaws by ICF, %d solves warm (%d fallbacks), %d cold\n",
                  FMT_NAME, same, random_ok, random_no, turn_ok, warm, turn_fallback, cold);
    assert_true(same > 300 && random_ok > 100 && turn_ok > 100);
    assert_true(warm < cold);
}

static void test_verify(void **state)
{
    (void)state;
    load_z12(10.0);
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0.4, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    tsc_t f[ENDLESS_MAX_CABLES];
    assert_int_equal(F(fd_icf)(&model, &data, NULL, NULL, f, NULL), ENDLESS_OK);
    tcheck_t chk;
    /* a force below its bound */
    tsc_t g[ENDLESS_MAX_CABLES];
    memcpy(g, f, sizeof g);
    g[6] = from_d(0.5);
    assert_int_equal(F(fd_verify)(&model, &data, NULL, g, from_d(1e6), &chk), ENDLESS_E_INFEASIBLE);
    assert_int_equal(chk.worst_cable, 6);
    assert_true(fabs(to_d(chk.worst_excess) - 0.5) < 1e-3);
    /* in bounds but out of equilibrium */
    memcpy(g, f, sizeof g);
    g[2] = (to_d(g[2]) > 5.0) ? from_d(to_d(g[2]) - 1.0) : from_d(to_d(g[2]) + 1.0);
    assert_int_equal(F(fd_verify)(&model, &data, NULL, g, from_d(0.1), &chk), ENDLESS_E_INFEASIBLE);
    assert_int_equal(chk.worst_cable, -1);
    assert_true(to_d(chk.residual) > 0.1);
    /* an applied wrench the solution does not balance */
    const tsc_t w[6] = {from_d(1.0), 0, 0, 0, 0, 0};
    assert_int_equal(F(fd_verify)(&model, &data, w, f, from_d(0.5), &chk), ENDLESS_E_INFEASIBLE);
    /* and one that the distribution does balance */
    assert_int_equal(F(fd_icf)(&model, &data, w, NULL, f, NULL), ENDLESS_OK);
    assert_int_equal(F(fd_verify)(&model, &data, w, f, from_d(FIG3_RESIDUAL), &chk), ENDLESS_OK);
}

static void test_bad_input(void **state)
{
    (void)state;
    load_z12(10.0);
    tsc_t f[ENDLESS_MAX_CABLES];
    /* no ik yet */
    assert_int_equal(F(fd_cf)(&model, &data, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_icf)(&model, &data, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_verify)(&model, &data, NULL, f, from_d(1), NULL), ENDLESS_E_ARG);
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    assert_int_equal(F(fd_cf)(NULL, &data, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_icf)(&model, NULL, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_icf)(&model, &data, NULL, NULL, NULL, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_verify)(&model, &data, NULL, NULL, from_d(1), NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_verify)(&model, &data, NULL, f, from_d(-1), NULL), ENDLESS_E_ARG);
    /* f untouched on argument errors */
    for (int i = 0; i < 12; i++) {
        f[i] = from_d(7.0);
    }
    tmodel_t other = model;
    other.m = 8;
    assert_int_equal(F(fd_icf)(&other, &data, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(to_d(f[i]), 7.0);
    }
#if !defined(ENDLESS_FMT_Q16)
    tsc_t w[6] = {0, 0, (tsc_t)NAN, 0, 0, 0};
    assert_int_equal(F(fd_cf)(&model, &data, w, NULL, f, NULL), ENDLESS_E_NONFINITE);
    assert_int_equal(F(fd_icf)(&model, &data, w, NULL, f, NULL), ENDLESS_E_NONFINITE);
    assert_int_equal(F(fd_verify)(&model, &data, w, f, from_d(1), NULL), ENDLESS_E_NONFINITE);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(to_d(f[i]), 7.0);
    }
    w[2] = 0;
    f[3] = (tsc_t)INFINITY;
    assert_int_equal(F(fd_verify)(&model, &data, w, f, from_d(1), NULL), ENDLESS_E_NONFINITE);
#endif
}

/* A wrench far beyond what the cables can hold: the float formats report it infeasible; in
 * Q16.16 the solution of A^T A y = v leaves the format and must come back as overflow, never
 * as a wrapped-around "feasible" answer. */
static void test_huge_wrench(void **state)
{
    (void)state;
    load_z12(2.0);
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    const tsc_t w[6] = {0, 0, 0, 0, 0, from_d(30000.0)};
    tsc_t f[ENDLESS_MAX_CABLES];
    tinfo_t info;
    endless_status_t st = F(fd_cf)(&model, &data, w, NULL, f, &info);
#if defined(ENDLESS_FMT_Q16)
    assert_int_equal(st, ENDLESS_E_OVERFLOW);
    assert_int_equal(info.reason, ENDLESS_FD_NUMERIC);
    assert_int_equal(F(fd_icf)(&model, &data, w, NULL, f, &info), ENDLESS_E_OVERFLOW);
#else
    assert_int_equal(st, ENDLESS_E_INFEASIBLE);
    assert_int_equal(F(fd_icf)(&model, &data, w, NULL, f, &info), ENDLESS_E_INFEASIBLE);
#endif
}

/* ---- nearest (semi-smooth Newton) ---- */

#if defined(ENDLESS_FMT_F64)
#define NEAR_FORCE_TOL 1e-9 /* agreement of two answers of the same problem [N] */
#define NEAR_COLD_ITER 30   /* the default cap; measured largest: docs/feasibility.md */
#define NEAR_DIST_REL 1e-9  /* |f - f_m|^2 against ICF's: relative rounding */
#define NEAR_VI 1e-9
#elif defined(ENDLESS_FMT_F32)
#define NEAR_FORCE_TOL 2e-3
#define NEAR_COLD_ITER 30
#define NEAR_DIST_REL 1e-3 /* equilibrium within 2e-5 2^s moves the optimum by that much */
#define NEAR_VI 1e-3
#else
#define NEAR_FORCE_TOL 3e-2
#define NEAR_COLD_ITER 30
#define NEAR_DIST_REL 1e-2
/* (f_icf - f)^T (f - f_m) >= -NEAR_VI f_max^2: the q16 tolerance 2^-10 2^s on equilibrium
 * moves the optimum by up to about 0.1 N at f_max 100 */
#define NEAR_VI 1e-2
#endif

static double dist2_mid(const tsc_t f[], int m)
{
    double s = 0.0;
    for (int i = 0; i < m; i++) {
        const double d = to_d(f[i]) - 0.5 * (to_d(model.f_min[i]) + to_d(model.f_max[i]));
        s += d * d;
    }
    return s;
}

/* Where CF is feasible, nearest's cold first step is CF and it stops after it. Where ICF is
 * feasible, nearest is too and its forces are no farther from f_m (ICF's are feasible, and
 * nearest's are the nearest feasible ones): the variational inequality
 * (f_icf - f_n)^T (f_n - f_m) >= 0 holds within rounding. Every accepted vector verifies. */
static void test_nearest_random(void **state)
{
    (void)state;
    const double fmaxes[] = {10.0, 100.0};
    for (int fi_ = 0; fi_ < 2; fi_++) {
        load_z12(fmaxes[fi_]);
        endless_test_rng_t rng;
        endless_test_rng_seed(&rng, 23u + (uint64_t)fi_);
        int n_ok = 0, icf_ok = 0, cf_ok = 0, sep = 0, maxit = 0, rank = 0, other = 0, overflows = 0;
        int worst_it = 0;
        long it_sum = 0;
        double worst_vi = 0.0, worst_cf = 0.0;
        for (int n = 0; n < 3000; n++) {
            tpose_t p;
            tpose_make(endless_test_rng_uniform(&rng, -1.5, 1.5),
                       endless_test_rng_uniform(&rng, -1.5, 1.5),
                       endless_test_rng_uniform(&rng, 0.3, 2.7), 0, 0,
                       endless_test_rng_uniform(&rng, -PI, PI), &p);
            tsc_t w[6] = {0, 0, 0, 0, 0, 0};
            if (n % 2 == 1) {
                for (int k = 0; k < 3; k++) {
                    w[k] = from_d(0.1 * fmaxes[fi_] * endless_test_rng_uniform(&rng, -1, 1));
                    w[3 + k] = from_d(0.02 * fmaxes[fi_] * endless_test_rng_uniform(&rng, -1, 1));
                }
            }
            if (F(ik)(&model, &p, &data) != ENDLESS_OK) {
                continue;
            }
            tsc_t fc[ENDLESS_MAX_CABLES], fi[ENDLESS_MAX_CABLES], fn[ENDLESS_MAX_CABLES + 1];
            fn[12] = from_d(4321.0);
            tinfo_t ic, ii, in;
            const endless_status_t sc = F(fd_cf)(&model, &data, w, NULL, fc, &ic);
            const endless_status_t si = F(fd_icf)(&model, &data, w, NULL, fi, &ii);
            const endless_status_t sn = F(fd_nearest)(&model, &data, w, NULL, NULL, fn, &in);
            assert_int_equal(to_d(fn[12]), 4321.0);
            if (sn == ENDLESS_OK) {
                n_ok++;
                it_sum += in.iterations;
                worst_it = (in.iterations > worst_it) ? in.iterations : worst_it;
                /* the documented tolerance: residual_rel 2^s max(1, 2^-row_shift) */
                topts_t o;
                F(fd_opts_default)(&o);
                const double tol = to_d(o.residual_rel) * ldexp(1.0, data.f_shift) *
                                   ldexp(1.0, in.row_shift < 0 ? -in.row_shift : 0);
                assert_int_equal(F(fd_verify)(&model, &data, w, fn, from_d(tol), NULL), ENDLESS_OK);
            } else if (sn == ENDLESS_E_INFEASIBLE) {
                sep += in.reason == ENDLESS_FD_SEPARATED;
                maxit += in.reason == ENDLESS_FD_MAXITER;
                rank += in.reason == ENDLESS_FD_RANK;
                other += in.reason != ENDLESS_FD_SEPARATED && in.reason != ENDLESS_FD_MAXITER &&
                         in.reason != ENDLESS_FD_RANK;
            } else {
#if defined(ENDLESS_FMT_Q16)
                /* dual variables beyond Q16.16: a rejection, never a wrong answer */
                assert_int_equal(sn, ENDLESS_E_OVERFLOW);
                overflows++;
                continue;
#endif
                other++;
            }
            if (sc == ENDLESS_OK) {
                cf_ok++;
                if (sn != ENDLESS_OK) {
                    fail_msg("pose %d: CF feasible, nearest status %d reason %s after %d steps", n,
                             sn, endless_fd_reason_str(in.reason), in.iterations);
                }
                assert_int_equal(in.iterations, 1);
                for (int i = 0; i < 12; i++) {
                    const double d = fabs(to_d(fc[i]) - to_d(fn[i]));
                    worst_cf = (d > worst_cf) ? d : worst_cf;
                }
            }
            if (si == ENDLESS_OK) {
                icf_ok++;
                if (sn != ENDLESS_OK) {
                    fail_msg("pose %d: ICF feasible, nearest status %d reason %s after %d steps", n,
                             sn, endless_fd_reason_str(in.reason), in.iterations);
                }
                double vi = 0.0;
                for (int i = 0; i < 12; i++) {
                    const double mid = 0.5 * (to_d(model.f_min[i]) + to_d(model.f_max[i]));
                    vi += (to_d(fi[i]) - to_d(fn[i])) * (to_d(fn[i]) - mid);
                }
                worst_vi = (vi < worst_vi) ? vi : worst_vi;
                if (!(dist2_mid(fn, 12) <= dist2_mid(fi, 12) * (1.0 + NEAR_DIST_REL) +
                                               12 * NEAR_FORCE_TOL * fmaxes[fi_])) {
                    fail_msg("pose %d: |f_n - f_m|^2 %.6g > |f_icf - f_m|^2 %.6g (%d steps)", n,
                             dist2_mid(fn, 12), dist2_mid(fi, 12), in.iterations);
                }
            }
        }
        print_message(
            "[%s] nearest, Z12 f in [1, %g], 3000 poses: CF %d, ICF %d, nearest %d "
            "feasible; rejected: separated %d, cap %d, rank %d, overflow %d, other %d; steps mean "
            "%.2f, largest %d; |f - f_cf| <= %.2g where CF is feasible; worst "
            "(f_icf - f)^T (f - f_m) %.2g\n",
            FMT_NAME, fmaxes[fi_], cf_ok, icf_ok, n_ok, sep, maxit, rank, overflows, other,
            (double)it_sum / (n_ok > 0 ? n_ok : 1), worst_it, worst_cf, worst_vi);
        assert_true(worst_cf <= NEAR_FORCE_TOL);
        assert_true(worst_vi >= -NEAR_VI * fmaxes[fi_] * fmaxes[fi_]);
        assert_true(worst_it <= NEAR_COLD_ITER);
        assert_true(n_ok > icf_ok);
#if defined(ENDLESS_FMT_Q16)
        /* q16: a converged answer the final verify refuses (reason residual), rare */
        assert_true(other + overflows <= 10);
#else
        assert_int_equal(other, 0);
        assert_int_equal(overflows, 0);
#endif
    }
}

/* Along a turn at 0.01 deg steps through the yaw where ICF's forces jump 2.7 N: warm-started
 * nearest gives the cold answer, in about one step per pose, and its forces move by little. */
static void test_nearest_warm_turn(void **state)
{
    (void)state;
    load_z12(10.0);
    tfwarm_t warm;
    F(fd_warm_reset)(&warm);
    double worst_diff = 0.0, worst_jump = 0.0;
    long steps = 0;
    int n = 0;
    tsc_t prev[ENDLESS_MAX_CABLES];
    for (int k = 0; k <= 200; k++) {
        const double yaw = (119.5 + 0.01 * k) * PI / 180.0;
        tpose_t p;
        tpose_make(1.0, -0.6, 1.8, 0, 0, yaw, &p);
        assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
        tsc_t fw[ENDLESS_MAX_CABLES], fc[ENDLESS_MAX_CABLES];
        tinfo_t iw, ic;
        assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, &warm, fw, &iw), ENDLESS_OK);
        assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, NULL, fc, &ic), ENDLESS_OK);
        assert_int_equal(warm.valid, 1);
        for (int i = 0; i < 12; i++) {
            const double d = fabs(to_d(fw[i]) - to_d(fc[i]));
            worst_diff = (d > worst_diff) ? d : worst_diff;
            if (k > 0) {
                const double j = fabs(to_d(fw[i]) - to_d(prev[i]));
                worst_jump = (j > worst_jump) ? j : worst_jump;
            }
            prev[i] = fw[i];
        }
        if (k > 0) {
            steps += iw.iterations;
            n++;
        }
    }
    print_message("[%s] warm turn 119.5..121.5 deg at 0.01 deg: mean %.2f steps, |warm - cold| "
                  "<= %.2g N, largest force change between neighbours %.3g N\n",
                  FMT_NAME, (double)steps / n, worst_diff, worst_jump);
    assert_true(worst_diff <= NEAR_FORCE_TOL);
    assert_true((double)steps / n <= 1.2);
#if !defined(ENDLESS_FMT_Q16)
    assert_true(worst_jump <= 0.01); /* the goal: 10 mN where ICF jumps 2.7 N */
#else
    assert_true(worst_jump <= 0.01 + 2 * NEAR_FORCE_TOL);
#endif
    /* a rejected pose keeps the warm start */
    tsc_t saved = warm.lambda[0];
    const tsc_t big[6] = {0, 0, from_d(1000.0), 0, 0, 0};
    tsc_t f[ENDLESS_MAX_CABLES];
    tinfo_t info;
    const endless_status_t st = F(fd_nearest)(&model, &data, big, NULL, &warm, f, &info);
    assert_true(st == ENDLESS_E_INFEASIBLE || st == ENDLESS_E_OVERFLOW);
    assert_int_equal(warm.lambda[0], saved);
    assert_int_equal(warm.valid, 1);
    /* garbage in the warm start only costs steps */
    for (int k = 0; k < 6; k++) {
        warm.lambda[k] = from_d(k % 2 ? 3.0 : -2.0);
    }
    warm.row_shift = 3;
    tsc_t fg[ENDLESS_MAX_CABLES], f0[ENDLESS_MAX_CABLES];
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, &warm, fg, &info), ENDLESS_OK);
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, NULL, f0, &info), ENDLESS_OK);
    for (int i = 0; i < 12; i++) {
        assert_true(fabs(to_d(fg[i]) - to_d(f0[i])) <= NEAR_FORCE_TOL);
    }
}

/* Certified rejections: a wrench beyond what the cables can pull (separating direction) and
 * a robot whose structure matrix has rank 5 everywhere (Z12 without cables 1-4). */
static void test_nearest_infeasible(void **state)
{
    (void)state;
    load_z12(10.0);
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0.3, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    const tsc_t big[6] = {0, 0, from_d(1000.0), 0, 0, 0};
    tsc_t f[ENDLESS_MAX_CABLES];
    tinfo_t info;
    const endless_status_t st = F(fd_nearest)(&model, &data, big, NULL, NULL, f, &info);
#if defined(ENDLESS_FMT_Q16)
    /* q16: the dual variables of a wrench this far out leave the format first */
    assert_true(st == ENDLESS_E_INFEASIBLE || st == ENDLESS_E_OVERFLOW);
    if (st == ENDLESS_E_INFEASIBLE)
#else
    assert_int_equal(st, ENDLESS_E_INFEASIBLE);
#endif
    {
        assert_int_equal(info.reason, ENDLESS_FD_SEPARATED);
        for (int i = 0; i < 12; i++) {
            assert_true(to_d(f[i]) >= 1.0 && to_d(f[i]) <= 10.0);
        }
    }
    /* a wrench just outside: 2 N more along z than the largest the cables can hold */
    tsc_t wz[6] = {0, 0, 0, 0, 0, 0};
    {
        double uz = 0.0;
        for (int i = 0; i < 12; i++) {
            uz += 10.0 * fabs(to_d(data.at[2][i]));
        }
        wz[2] = from_d(uz + 2.0);
    }
    assert_int_equal(F(fd_nearest)(&model, &data, wz, NULL, NULL, f, &info), ENDLESS_E_INFEASIBLE);
    assert_int_equal(info.reason, ENDLESS_FD_SEPARATED);
    endless_model_f64_t md;
    endless_test_z12_paper(&md, 10.0);
    for (int i = 0; i < 8; i++) {
        for (int k = 0; k < 3; k++) {
            md.base[i][k] = md.base[i + 4][k];
            md.platform[i][k] = md.platform[i + 4][k];
        }
        md.f_min[i] = md.f_min[i + 4];
        md.f_max[i] = md.f_max[i + 4];
    }
    md.m = 8;
    tmodel_from(&md, &model);
    assert_int_equal(F(data_init)(&model, &data, NULL), ENDLESS_OK);
    tpose_make(0.1, -0.2, 1.2, 0, 0, 0.2, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, NULL, f, &info),
                     ENDLESS_E_INFEASIBLE);
    assert_int_equal(info.reason, ENDLESS_FD_RANK);
}

static void test_nearest_bad_input(void **state)
{
    (void)state;
    load_z12(10.0);
    tsc_t f[ENDLESS_MAX_CABLES];
    for (int i = 0; i < 12; i++) {
        f[i] = from_d(7.0);
    }
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    tpose_t p;
    tpose_make(0, 0, 1.5, 0, 0, 0, &p);
    assert_int_equal(F(ik)(&model, &p, &data), ENDLESS_OK);
    assert_int_equal(F(fd_nearest)(NULL, &data, NULL, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_nearest)(&model, NULL, NULL, NULL, NULL, f, NULL), ENDLESS_E_ARG);
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, NULL, NULL, NULL, NULL), ENDLESS_E_ARG);
    topts_t o;
    F(fd_opts_default)(&o);
    o.max_iter = 0;
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, &o, NULL, f, NULL), ENDLESS_E_ARG);
    o.max_iter = ENDLESS_FD_NEAREST_MAX_ITER + 1u;
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, &o, NULL, f, NULL), ENDLESS_E_ARG);
#if !defined(ENDLESS_FMT_Q16)
    const tsc_t w[6] = {0, 0, (tsc_t)NAN, 0, 0, 0};
    assert_int_equal(F(fd_nearest)(&model, &data, w, NULL, NULL, f, NULL), ENDLESS_E_NONFINITE);
#endif
    for (int i = 0; i < 12; i++) {
        assert_int_equal(to_d(f[i]), 7.0);
    }
    /* a cap of one step: CF's step, enough at the centre; far out no verdict */
    o.max_iter = 1;
    tinfo_t info;
    assert_int_equal(F(fd_nearest)(&model, &data, NULL, &o, NULL, f, &info), ENDLESS_OK);
    assert_int_equal(info.iterations, 1);
    assert_int_equal(info.solves, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fig3_full_turn),     cmocka_unit_test(test_rank_deficient_z12),
        cmocka_unit_test(test_cf_and_icf_agree),   cmocka_unit_test(test_verify),
        cmocka_unit_test(test_bad_input),          cmocka_unit_test(test_huge_wrench),
        cmocka_unit_test(test_nearest_random),     cmocka_unit_test(test_nearest_warm_turn),
        cmocka_unit_test(test_nearest_infeasible), cmocka_unit_test(test_nearest_bad_input),
        cmocka_unit_test(test_icf_warm),
    };
    return cmocka_run_group_tests_name("forces_" FMT_NAME, tests, NULL, NULL);
}
