/* traj.h: hold, yaw turn, approach, CSV parsing (errors name line and column) and sampling. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <string.h>

#include <cmocka.h>

#include <stdlib.h>

#include "endless/fw/step.h"
#include "endless/fw/traj.h"
#include "fwharness.h"

#define PI 3.14159265358979323846

static void test_hold_and_turn(void **state)
{
    (void)state;
    const double p[6] = {0.1, -0.2, 1.2, 0.0, 0.0, 0.5};
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_hold(p, 2.0, &t), ENDLESS_OK);
    double q[6];
    assert_int_equal(endless_fw_traj_sample(&t, 1.0, q), ENDLESS_OK);
    assert_memory_equal(p, q, sizeof q);
    assert_int_equal(endless_fw_traj_yaw_turn(p, 10.0, 1.0, &t), ENDLESS_OK);
    assert_int_equal(endless_fw_traj_sample(&t, 0.0, q), ENDLESS_OK);
    assert_true(fabs(q[5] - 0.5) < 1e-12);
    assert_int_equal(endless_fw_traj_sample(&t, 5.0, q), ENDLESS_OK);
    assert_true(fabs(q[5] - (0.5 + PI)) < 1e-12); /* the quintic is symmetric */
    assert_int_equal(endless_fw_traj_sample(&t, 10.0, q), ENDLESS_OK);
    assert_true(fabs(q[5] - (0.5 + 2.0 * PI)) < 1e-12);
    assert_int_equal(endless_fw_traj_sample(&t, 99.0, q), ENDLESS_OK); /* clamped */
    assert_true(fabs(q[5] - (0.5 + 2.0 * PI)) < 1e-12);
    assert_true(q[0] == 0.1 && q[1] == -0.2 && q[2] == 1.2);
    assert_int_equal(endless_fw_traj_sample(&t, NAN, q), ENDLESS_E_NONFINITE);
    assert_int_equal(endless_fw_traj_yaw_turn(p, 0.0, 1.0, &t), ENDLESS_E_RANGE);
    assert_int_equal(endless_fw_traj_yaw_turn(p, 1.0, 0.0, &t), ENDLESS_E_RANGE);
    const double bad[6] = {0, 0, NAN, 0, 0, 0};
    assert_int_equal(endless_fw_traj_hold(bad, 1.0, &t), ENDLESS_E_NONFINITE);
}

static void test_approach(void **state)
{
    (void)state;
    const double a[6] = {0, 0, 1, 0, 0, 0};
    const double b[6] = {0.3, 0.4, 1, 0, 0, 0.1};
    endless_fw_approach_t ap;
    assert_int_equal(endless_fw_approach_make(a, b, 0.1, 0.2, 0.0, &ap), ENDLESS_OK);
    /* 0.5 m at 0.1 m/s mean 5 s, peak of the quintic 15/8 of the mean: 9.375 s */
    assert_true(fabs(ap.duration_s - 5.0 * 15.0 / 8.0) < 1e-12);
    double q[6];
    assert_int_equal(endless_fw_approach_sample(&ap, ap.duration_s / 2.0, q), ENDLESS_OK);
    assert_true(fabs(q[0] - 0.15) < 1e-12 && fabs(q[5] - 0.05) < 1e-12);
    /* the peak speed is the limit: finite difference at the middle */
    double q2[6];
    const double h = 1e-4;
    endless_fw_approach_sample(&ap, ap.duration_s / 2.0 + h, q2);
    const double v = hypot(q2[0] - q[0], q2[1] - q[1]) / h;
    assert_true(fabs(v - 0.1) < 1e-4);
    assert_int_equal(endless_fw_approach_make(a, b, 0.0, 0.2, 0.0, &ap), ENDLESS_E_RANGE);
}

static const char good[] = "# a comment\n"
                           "t,x,y,z,roll,pitch,yaw\n"
                           "\n"
                           "1.0, 0, 0, 1.2, 0, 0, 0\n"
                           "2.0, 0.1, 0, 1.2, 0, 0, 0.5\r\n"
                           "  4.0,0.1,0.1,1.3,0.01,-0.01,1.0\n";

static void test_csv_good(void **state)
{
    (void)state;
    endless_fw_waypoint_t wp[8];
    endless_fw_traj_t t;
    endless_fw_csv_error_t err;
    assert_int_equal(endless_fw_traj_parse_csv(good, strlen(good), wp, 8, &t, &err), ENDLESS_OK);
    assert_int_equal(t.kind, ENDLESS_FW_TRAJ_CSV);
    assert_int_equal(t.n_wp, 3);
    assert_true(t.duration_s == 3.0);
    assert_true(wp[0].t_s == 0.0 && wp[1].t_s == 1.0 && wp[2].t_s == 3.0);
    double q[6];
    /* through the waypoints */
    assert_int_equal(endless_fw_traj_sample(&t, 1.0, q), ENDLESS_OK);
    assert_true(fabs(q[0] - 0.1) < 1e-12 && fabs(q[5] - 0.5) < 1e-12);
    assert_int_equal(endless_fw_traj_sample(&t, 3.0, q), ENDLESS_OK);
    assert_true(fabs(q[2] - 1.3) < 1e-12 && fabs(q[3] - 0.01) < 1e-12);
    /* zero speed at the ends, continuous speed at an inner waypoint */
    double a[6], b[6];
    const double h = 1e-6;
    endless_fw_traj_sample(&t, 0.0, a);
    endless_fw_traj_sample(&t, h, b);
    assert_true(fabs(b[0] - a[0]) / h < 1e-3);
    double l[6], r[6], c[6];
    endless_fw_traj_sample(&t, 1.0 - h, l);
    endless_fw_traj_sample(&t, 1.0, c);
    endless_fw_traj_sample(&t, 1.0 + h, r);
    assert_true(fabs((c[5] - l[5]) / h - (r[5] - c[5]) / h) < 1e-3);
    /* text without a terminating NUL: only len bytes are read */
    char buf[64];
    const char two[] = "0,0,0,1,0,0,0\n1,0,0,1,0,0,0\nGARBAGE";
    memcpy(buf, two, sizeof two);
    assert_int_equal(endless_fw_traj_parse_csv(buf, 28, wp, 8, &t, &err), ENDLESS_OK);
    assert_int_equal(t.n_wp, 2);
}

static void expect_error(const char *text, uint32_t line, uint32_t col, endless_status_t st)
{
    endless_fw_waypoint_t wp[4];
    endless_fw_traj_t t;
    memset(&t, 0x33, sizeof t);
    endless_fw_csv_error_t err;
    memset(&err, 0, sizeof err);
    assert_int_equal(endless_fw_traj_parse_csv(text, strlen(text), wp, 4, &t, &err), st);
    if (err.line != line || err.column != col) {
        print_error("for \"%s\": %s\n", text, err.text);
    }
    assert_int_equal(err.line, line);
    assert_int_equal(err.column, col);
    assert_true(err.text[0] != '\0');      /* what was wrong; the port prefixes line and column */
    assert_int_equal(t.n_wp, 0x33333333u); /* untouched */
}

static void test_csv_errors(void **state)
{
    (void)state;
    /* a bad number: column of the first bad character */
    expect_error("0,0,0,1,0,0,0\n1,0,0,1x,0,0,0\n", 2, 8, ENDLESS_E_RANGE);
    /* a missing field at the end of the line */
    expect_error("0,0,0,1,0,0,0\n1,0,0,1,0,0\n", 2, 12, ENDLESS_E_RANGE);
    /* an empty field */
    expect_error("0,0,,1,0,0,0\n", 1, 5, ENDLESS_E_RANGE);
    /* too many fields */
    expect_error("0,0,0,1,0,0,0,9\n", 1, 14, ENDLESS_E_RANGE);
    /* time not increasing, after comments */
    expect_error("# c\n0,0,0,1,0,0,0\n# c\n0,0,0,1,0,0,0\n", 4, 1, ENDLESS_E_RANGE);
    /* non-finite value */
    expect_error("0,0,0,1,0,0,0\n1,0,0,1,0,nan,0\n", 2, 11, ENDLESS_E_NONFINITE);
    expect_error("0,0,0,1,0,0,0\n1,inf,0,1,0,0,0\n", 2, 3, ENDLESS_E_NONFINITE);
    /* one waypoint only */
    expect_error("0,0,0,1,0,0,0\n", 1, 1, ENDLESS_E_RANGE);
    /* more waypoints than storage (4) */
    expect_error("0,0,0,1,0,0,0\n1,0,0,1,0,0,0\n2,0,0,1,0,0,0\n3,0,0,1,0,0,0\n4,0,0,1,0,0,0\n", 5,
                 1, ENDLESS_E_RANGE);
    /* a header line after data is an error at column 1 */
    expect_error("0,0,0,1,0,0,0\nt,x,y,z,r,p,y\n", 2, 1, ENDLESS_E_RANGE);
    /* an angle column of the header with a unit that is not deg or rad: at the unit */
    expect_error("t,x,y,z,roll,pitch,yaw_grad\n0,0,0,1,0,0,0\n1,0,0,1,0,0,0\n", 1, 24,
                 ENDLESS_E_RANGE);
    expect_error("t [s],x,y,z,roll [turn],pitch,yaw\n0,0,0,1,0,0,0\n1,0,0,1,0,0,0\n", 1, 19,
                 ENDLESS_E_RANGE);
}

/* the header names the angle unit per column (issue 18: angles with units) */
static void test_csv_units(void **state)
{
    (void)state;
    const char *deg[] = {
        "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n0,0,0,1,0,0,0\n1,0,0,1,1,-2,90\n",
        "t [s], x [m], y [m], z [m], roll [deg], pitch [deg], yaw [deg]\n0,0,0,1,0,0,0\n"
        "1,0,0,1,1,-2,90\n",
        "t,x,y,z,roll(deg),pitch(deg),yaw(deg)\n0,0,0,1,0,0,0\n1,0,0,1,1,-2,90\n",
    };
    const double d2r = 3.14159265358979323846 / 180.0;
    for (size_t k = 0; k < sizeof deg / sizeof deg[0]; k++) {
        endless_fw_waypoint_t wp[4];
        endless_fw_traj_t t;
        endless_fw_csv_error_t err;
        assert_int_equal(endless_fw_traj_parse_csv(deg[k], strlen(deg[k]), wp, 4, &t, &err),
                         ENDLESS_OK);
        assert_true(fabs(wp[1].pose[3] - 1.0 * d2r) < 1e-15);
        assert_true(fabs(wp[1].pose[4] + 2.0 * d2r) < 1e-15);
        assert_true(fabs(wp[1].pose[5] - 90.0 * d2r) < 1e-15);
        assert_true(wp[1].pose[2] == 1.0); /* lengths are not scaled */
    }
    /* rad, or no unit, and units mixed per column */
    const char mixed[] = "t,x,y,z,roll_rad,pitch,yaw_deg\n0,0,0,1,0,0,0\n1,0,0,1,0.5,0.25,180\n";
    endless_fw_waypoint_t wp[4];
    endless_fw_traj_t t;
    endless_fw_csv_error_t err;
    assert_int_equal(endless_fw_traj_parse_csv(mixed, strlen(mixed), wp, 4, &t, &err), ENDLESS_OK);
    assert_true(wp[1].pose[3] == 0.5 && wp[1].pose[4] == 0.25);
    assert_true(fabs(wp[1].pose[5] - 3.14159265358979323846) < 1e-15);
}

/* the start-up check reports its progress: done grows to below total, total is the sample
 * count, and the verdict and count are those of the check without progress */
typedef struct {
    uint32_t calls, last_done, total;
    int monotonic;
} progress_log_t;

static void log_progress(void *ctx, uint32_t done, uint32_t total)
{
    progress_log_t *p = ctx;
    if (done <= p->last_done && p->calls > 0u) {
        p->monotonic = 0;
    }
    p->calls++;
    p->last_done = done;
    p->total = total;
}

static void test_check_progress(void **state)
{
    (void)state;
    fwh_t *h = calloc(1, sizeof *h);
    assert_non_null(h);
    assert_int_equal(fwh_init(h), ENDLESS_OK);
    endless_fw_traj_t t;
    assert_int_equal(endless_fw_traj_yaw_turn(fwh_centre, 40.0, 1.0, &t), ENDLESS_OK);
    uint32_t n_plain = 0, n_prog = 0;
    endless_fw_event_t bad;
    assert_int_equal(endless_fw_check_trajectory(&h->fw, &t, NULL, &bad, &n_plain), ENDLESS_OK);
    progress_log_t log = {0, 0, 0, 1};
    assert_int_equal(
        endless_fw_check_trajectory_progress(&h->fw, &t, NULL, &bad, &n_prog, log_progress, &log),
        ENDLESS_OK);
    assert_int_equal(n_prog, n_plain);
    assert_true(n_plain > 20000u);             /* 40 s at 500 Hz */
    assert_true(log.calls >= n_plain / 8192u); /* every few thousand samples */
    assert_true(log.monotonic);
    assert_int_equal(log.total, n_plain);
    assert_true(log.last_done < log.total);
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hold_and_turn), cmocka_unit_test(test_approach),
        cmocka_unit_test(test_csv_good),      cmocka_unit_test(test_csv_errors),
        cmocka_unit_test(test_csv_units),     cmocka_unit_test(test_check_progress),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
