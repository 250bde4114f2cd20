/* hil_cable_check IMAGE TELEMETRY.csv: the cable-model scenario's check of the counts the
 * firmware sent (scenarios/cable-model.sh). For every telemetry message in RUNNING (state 4)
 * and every cable: the platform anchor at the commanded pose (position_cmd_m_*, rpy_cmd_rad_*,
 * R = Rz(yaw) Ry(pitch) Rx(roll)), the cable's length over its pulley from the independent
 * construction of tests/support/pulley_ref.h (scan and bisection, nothing of the core's
 * kinematics), the unstretched length l0 = l / (1 + f / EA) for the message's force_n_*, and
 * the count home + sign round(l0 counts_per_m) against target_pos_cnt_*. The image gives the
 * anchors, pulleys, EA and winches (section 11 is checked against the robot file by
 * analysis.test_pack).
 *
 * Prints one line: rows, targets, the largest |target - reference| in counts, and how far the
 * pulley and the stretch moved the lengths from the straight rigid cable. Exit 0 when every
 * target is within 1 count of the reference, 1 otherwise or without a RUNNING message, 2 on
 * bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endless/image.h"
#include "pulley_ref.h"

#define MAX_LINE 65536
#define MAX_COLS 1024

static int split(char *line, char *cols[], int cap)
{
    int n = 0;
    char *p = line;
    while (n < cap) {
        cols[n++] = p;
        char *c = strchr(p, ',');
        if (c == NULL) {
            break;
        }
        *c = '\0';
        p = c + 1;
    }
    char *end = cols[n - 1] + strlen(cols[n - 1]);
    while (end > cols[n - 1] && (end[-1] == '\n' || end[-1] == '\r')) {
        *--end = '\0';
    }
    return n;
}

static int col(char *names[], int n, const char *want)
{
    for (int k = 0; k < n; k++) {
        if (strcmp(names[k], want) == 0) {
            return k;
        }
    }
    return -1;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: hil_cable_check IMAGE TELEMETRY.csv\n");
        return 2;
    }
    FILE *fi = fopen(argv[1], "rb");
    if (fi == NULL) {
        fprintf(stderr, "hil_cable_check: %s: cannot open\n", argv[1]);
        return 2;
    }
    static uint8_t buf[64u << 20];
    const size_t len = fread(buf, 1, sizeof buf, fi);
    fclose(fi);
    static endless_image_t img;
    endless_image_fault_t fault;
    if (endless_image_parse(buf, len, &img, &fault) != ENDLESS_OK) {
        fprintf(stderr, "hil_cable_check: %s: %s: %s\n", argv[1],
                endless_image_error_str(fault.reason), fault.field);
        return 2;
    }
    const int m = img.model.m;
    int with_pulley = 0, with_ea = 0;
    for (int i = 0; i < m; i++) {
        with_pulley += img.model.pulley[i] != 0u;
        with_ea += img.ea_n[i] > 0.0;
    }
    if (with_pulley == 0 && with_ea == 0) {
        fprintf(stderr, "hil_cable_check: %s has no cable model (section 11)\n", argv[1]);
        return 2;
    }
    FILE *fc = fopen(argv[2], "r");
    if (fc == NULL) {
        fprintf(stderr, "hil_cable_check: %s: cannot open\n", argv[2]);
        return 2;
    }
    static char header[MAX_LINE], line[MAX_LINE];
    char *names[MAX_COLS], *v[MAX_COLS];
    if (fgets(header, sizeof header, fc) == NULL) {
        fprintf(stderr, "hil_cable_check: %s: empty\n", argv[2]);
        fclose(fc);
        return 2;
    }
    const int nh = split(header, names, MAX_COLS);
    int c_state = col(names, nh, "state"), c_pos[3], c_rpy[3], c_f[ENDLESS_MAX_CABLES],
        c_t[ENDLESS_MAX_CABLES];
    static const char *const axis[3] = {"x", "y", "z"};
    static const char *const rpy[3] = {"roll", "pitch", "yaw"};
    int missing = c_state < 0;
    char name[64];
    for (int k = 0; k < 3; k++) {
        snprintf(name, sizeof name, "position_cmd_m_%s", axis[k]);
        c_pos[k] = col(names, nh, name);
        snprintf(name, sizeof name, "rpy_cmd_rad_%s", rpy[k]);
        c_rpy[k] = col(names, nh, name);
        missing |= c_pos[k] < 0 || c_rpy[k] < 0;
    }
    for (int i = 0; i < m; i++) {
        snprintf(name, sizeof name, "force_n_%d", i + 1);
        c_f[i] = col(names, nh, name);
        snprintf(name, sizeof name, "target_pos_cnt_%d", i + 1);
        c_t[i] = col(names, nh, name);
        missing |= c_f[i] < 0 || c_t[i] < 0;
    }
    if (missing) {
        fprintf(stderr,
                "hil_cable_check: %s: a column is missing (state, position_cmd_m_*, "
                "rpy_cmd_rad_*, force_n_*, target_pos_cnt_*)\n",
                argv[2]);
        fclose(fc);
        return 2;
    }
    double cpm[ENDLESS_MAX_CABLES];
    for (int i = 0; i < m; i++) {
        const endless_image_winch_t *w = &img.winch[i];
        cpm[i] =
            (double)w->encoder_counts_per_rev * w->gear_ratio / (2.0 * REF_PI * w->drum_radius_m);
    }
    long rows = 0, targets = 0, bad = 0;
    double err_max = 0.0, pulley_max = 0.0, stretch_max = 0.0, model_cnt_max = 0.0;
    long first_bad_row = -1;
    int first_bad_cable = -1;
    while (fgets(line, sizeof line, fc) != NULL) {
        const int n = split(line, v, MAX_COLS);
        if (n != nh || atoi(v[c_state]) != 4) {
            continue;
        }
        rows++;
        double r[3], a[3];
        for (int k = 0; k < 3; k++) {
            r[k] = strtod(v[c_pos[k]], NULL);
            a[k] = strtod(v[c_rpy[k]], NULL);
        }
        const double cr = cos(a[0]), sr = sin(a[0]), cp = cos(a[1]), sp = sin(a[1]);
        const double cy = cos(a[2]), sy = sin(a[2]);
        const double R[3][3] = {{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr},
                                {sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr},
                                {-sp, cp * sr, cp * cr}};
        for (int i = 0; i < m; i++) {
            double p[3];
            for (int k = 0; k < 3; k++) {
                p[k] = r[k] + R[k][0] * img.model.platform[i][0] +
                       R[k][1] * img.model.platform[i][1] + R[k][2] * img.model.platform[i][2];
            }
            const double *base = img.model.base[i];
            const double dx = base[0] - p[0], dy = base[1] - p[1], dz = base[2] - p[2];
            const double straight = sqrt(dx * dx + dy * dy + dz * dz);
            double wrap = 0.0;
            const double l = img.model.pulley[i] != 0u
                                 ? ref_length(base, img.model.pulley_axis[i],
                                              img.model.pulley_radius_m[i], p, &wrap)
                                 : straight;
            const double f = strtod(v[c_f[i]], NULL);
            const double ea = img.ea_n[i];
            const double l0 = ea > 0.0 ? l / (1.0 + f / ea) : l;
            const int sign =
                (img.drive[i].polarity & ENDLESS_IMAGE_REVERSE_POSITION) != 0u ? -1 : 1;
            const double want = (double)img.drive[i].home_cnt + sign * l0 * cpm[i];
            const double got = strtod(v[c_t[i]], NULL);
            const double err = fabs(got - want);
            if (err > 1.0) {
                if (bad == 0) {
                    first_bad_row = rows;
                    first_bad_cable = i + 1;
                }
                bad++;
            }
            err_max = fmax(err_max, err);
            pulley_max = fmax(pulley_max, fabs(l - straight));
            stretch_max = fmax(stretch_max, l - l0);
            model_cnt_max = fmax(model_cnt_max, fabs(l0 - straight) * cpm[i]);
            targets++;
        }
    }
    fclose(fc);
    if (rows == 0) {
        printf("no telemetry message in RUNNING\n");
        return 1;
    }
    printf("%ld RUNNING messages, %ld targets: max |target - independent pulley + stretch "
           "reference| %.3f counts; the model moved lengths by up to %.1f mm (pulley) and "
           "%.2f mm (stretch), up to %.0f counts from the straight rigid cable",
           rows, targets, err_max, 1e3 * pulley_max, 1e3 * stretch_max, model_cnt_max);
    if (bad > 0) {
        printf("; %ld targets more than 1 count off, first: message %ld cable %d\n", bad,
               first_bad_row, first_bad_cable);
        return 1;
    }
    printf("\n");
    return 0;
}
