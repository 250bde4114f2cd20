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
 * bad input.
 *
 * hil_cable_check --plant PLANT.csv IMAGE TELEMETRY.csv: the simulated robot against the
 * plan (winchsim --plant-log; IMAGE is the plant's robot). Each RUNNING message is matched to
 * the plant's equilibrium of its cycle (the row whose SYNC targets are the message's, rows
 * taken in order) or of one of the next two cycles, whichever has the drums nearest the
 * targets (the drives' pipeline), and compared with the plan, within a tolerance derived
 * from the counts:
 *   the drum of cable j holds its commanded unstretched length to
 *     d_j = (0.5 + |pos_j - target_j|) / counts_per_m_j   (rounding, then the drive's lag),
 *   k_j = EA_j / l0_j, and with the platform's stiffness K = A^T diag(k) A (the geometric term
 *   f / EA of it left out) the linear response to those length errors obeys
 *     sum_j k_j dl_j^2 <= E = sum_j k_j d_j^2        (dl_j = l_j(plant pose) - l_j(commanded))
 *     |f_j - f_plan,j| <= sqrt(k_j E)                 (the tension of cable j)
 *   (K^-1/2 A^T diag(k)^1/2 has norm 1); both are asserted with the factor 1.25 for the
 *   neglected terms. Lengths by pulley_ref.h again, nothing of the plant's or the core's.
 * Prints one line (matched messages, the largest pose error, the largest tension error and
 * its tolerance); exit 0 within, 1 when a message is off or fewer than 90 % matched, 2 on
 * bad input. --holding takes the READY and CHECKING messages as well (state 3, 8). */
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

static endless_image_t img;

static int load_image(const char *path)
{
    FILE *fi = fopen(path, "rb");
    if (fi == NULL) {
        fprintf(stderr, "hil_cable_check: %s: cannot open\n", path);
        return 2;
    }
    static uint8_t buf[64u << 20];
    const size_t len = fread(buf, 1, sizeof buf, fi);
    fclose(fi);
    endless_image_fault_t fault;
    if (endless_image_parse(buf, len, &img, &fault) != ENDLESS_OK) {
        fprintf(stderr, "hil_cable_check: %s: %s: %s\n", path,
                endless_image_error_str(fault.reason), fault.field);
        return 2;
    }
    return 0;
}

/* R = Rz(yaw) Ry(pitch) Rx(roll), the telemetry's rpy_cmd_rad_* */
static void rot_rpy(const double a[3], double R[3][3])
{
    const double cr = cos(a[0]), sr = sin(a[0]), cp = cos(a[1]), sp = sin(a[1]);
    const double cy = cos(a[2]), sy = sin(a[2]);
    R[0][0] = cy * cp;
    R[0][1] = cy * sp * sr - sy * cr;
    R[0][2] = cy * sp * cr + sy * sr;
    R[1][0] = sy * cp;
    R[1][1] = sy * sp * sr + cy * cr;
    R[1][2] = sy * sp * cr - cy * sr;
    R[2][0] = -sp;
    R[2][1] = cp * sr;
    R[2][2] = cp * cr;
}

/* cable i's length over its pulley at a pose, by pulley_ref.h */
static double ref_cable(int i, const double r[3], double R[3][3])
{
    double p[3], wrap = 0.0;
    for (int k = 0; k < 3; k++) {
        p[k] = r[k] + R[k][0] * img.model.platform[i][0] + R[k][1] * img.model.platform[i][1] +
               R[k][2] * img.model.platform[i][2];
    }
    const double *base = img.model.base[i];
    const double dx = base[0] - p[0], dy = base[1] - p[1], dz = base[2] - p[2];
    return img.model.pulley[i] != 0u
               ? ref_length(base, img.model.pulley_axis[i], img.model.pulley_radius_m[i], p, &wrap)
               : sqrt(dx * dx + dy * dy + dz * dz);
}

static double counts_per_m(int i)
{
    const endless_image_winch_t *w = &img.winch[i];
    return (double)w->encoder_counts_per_rev * w->gear_ratio / (2.0 * REF_PI * w->drum_radius_m);
}

static int plant_main(const char *plant_path, const char *image_path, const char *tele_path,
                      int holding);

int main(int argc, char **argv)
{
    if (argc == 5 && strcmp(argv[1], "--plant") == 0) {
        return plant_main(argv[2], argv[3], argv[4], 0);
    }
    if (argc == 6 && strcmp(argv[1], "--plant") == 0 && strcmp(argv[3], "--holding") == 0) {
        return plant_main(argv[2], argv[4], argv[5], 1);
    }
    if (argc != 3) {
        fprintf(stderr,
                "usage: hil_cable_check [--plant PLANT.csv [--holding]] IMAGE TELEMETRY.csv\n");
        return 2;
    }
    if (load_image(argv[1]) != 0) {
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
        cpm[i] = counts_per_m(i);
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
        double R[3][3];
        rot_rpy(a, R);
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

/* one CSV file with its header's columns */
typedef struct {
    FILE *f;
    char header[MAX_LINE], line[MAX_LINE];
    char *names[MAX_COLS], *v[MAX_COLS];
    int nh;
} csv_t;

static int csv_open(csv_t *c, const char *path)
{
    c->f = fopen(path, "r");
    if (c->f == NULL || fgets(c->header, sizeof c->header, c->f) == NULL) {
        fprintf(stderr, "hil_cable_check: %s: cannot open or empty\n", path);
        return 2;
    }
    c->nh = split(c->header, c->names, MAX_COLS);
    return 0;
}

/* the next row with all columns; 0 at the end */
static int csv_next(csv_t *c)
{
    while (fgets(c->line, sizeof c->line, c->f) != NULL) {
        if (split(c->line, c->v, MAX_COLS) == c->nh) {
            return 1;
        }
    }
    return 0;
}

static int cols(const csv_t *c, const char *prefix, int first, int n, int *out)
{
    char name[64];
    int ok = 1;
    for (int i = 0; i < n; i++) {
        snprintf(name, sizeof name, first < 0 ? "%s" : "%s%d", prefix, i + first);
        if (first < 0 && i > 0) {
            break;
        }
        out[i] = col((char **)c->names, c->nh, name);
        ok &= out[i] >= 0;
    }
    return ok;
}

#define PLANT_ROWS_MAX 400000

static int plant_main(const char *plant_path, const char *image_path, const char *tele_path,
                      int holding)
{
    if (load_image(image_path) != 0) {
        return 2;
    }
    const int m = img.model.m;
    for (int i = 0; i < m; i++) {
        if (!(img.ea_n[i] > 0.0)) {
            fprintf(stderr, "hil_cable_check: %s: cable %d has no E A (the plant's robot)\n",
                    image_path, i + 1);
            return 2;
        }
    }
    static csv_t pc, tc;
    if (csv_open(&pc, plant_path) != 0 || csv_open(&tc, tele_path) != 0) {
        return 2;
    }
    int p_pos[3], p_rpy[3], p_tgt[ENDLESS_MAX_CABLES], p_cnt[ENDLESS_MAX_CABLES],
        p_f[ENDLESS_MAX_CABLES], t_pos[3], t_rpy[3], t_tgt[ENDLESS_MAX_CABLES],
        t_f[ENDLESS_MAX_CABLES], t_state;
    static const char *const pn[3] = {"x_m", "y_m", "z_m"}, *const pa[3] = {"roll_rad", "pitch_rad",
                                                                            "yaw_rad"};
    static const char *const tn[3] = {"position_cmd_m_x", "position_cmd_m_y", "position_cmd_m_z"};
    static const char *const ta[3] = {"rpy_cmd_rad_roll", "rpy_cmd_rad_pitch", "rpy_cmd_rad_yaw"};
    int ok = cols(&tc, "state", -1, 1, &t_state);
    for (int k = 0; k < 3; k++) {
        ok &= cols(&pc, pn[k], -1, 1, &p_pos[k]) & cols(&pc, pa[k], -1, 1, &p_rpy[k]) &
              cols(&tc, tn[k], -1, 1, &t_pos[k]) & cols(&tc, ta[k], -1, 1, &t_rpy[k]);
    }
    ok &= cols(&pc, "target_cnt_", 1, m, p_tgt) & cols(&pc, "pos_cnt_", 1, m, p_cnt) &
          cols(&pc, "tension_n_", 1, m, p_f) & cols(&tc, "target_pos_cnt_", 1, m, t_tgt) &
          cols(&tc, "force_n_", 1, m, t_f);
    if (!ok) {
        fprintf(stderr,
                "hil_cable_check: a column is missing in %s (x_m.., target_cnt_*, "
                "pos_cnt_*, tension_n_*) or %s (state, position_cmd_m_*, rpy_cmd_rad_*, "
                "target_pos_cnt_*, force_n_*) for %d cables\n",
                plant_path, tele_path, m);
        return 2;
    }
    /* the plant's rows, in order (one per cycle) */
    typedef struct {
        double r[3], a[3], pos[ENDLESS_MAX_CABLES], f[ENDLESS_MAX_CABLES];
        int32_t tgt[ENDLESS_MAX_CABLES];
    } prow_t;
    static prow_t rows[PLANT_ROWS_MAX];
    long np = 0;
    while (np < PLANT_ROWS_MAX && csv_next(&pc)) {
        prow_t *r = &rows[np++];
        for (int k = 0; k < 3; k++) {
            r->r[k] = strtod(pc.v[p_pos[k]], NULL);
            r->a[k] = strtod(pc.v[p_rpy[k]], NULL);
        }
        for (int i = 0; i < m; i++) {
            r->tgt[i] = (int32_t)strtol(pc.v[p_tgt[i]], NULL, 10);
            r->pos[i] = strtod(pc.v[p_cnt[i]], NULL);
            r->f[i] = strtod(pc.v[p_f[i]], NULL);
        }
    }
    fclose(pc.f);
    const double margin = 1.25;
    long running = 0, matched = 0, off = 0, first_off = -1;
    long next = 0;
    double dx_max = 0.0, da_max = 0.0, df_max = 0.0, df_tol_at = 0.0, e_ratio_max = 0.0;
    double lag_max = 0.0;
    int df_cable = 0;
    while (csv_next(&tc)) {
        const int state = atoi(tc.v[t_state]);
        /* --holding: READY and CHECKING too (the firmware holds a pose there) */
        if (state != 4 && !(holding && (state == 3 || state == 8))) {
            continue;
        }
        running++;
        int32_t tgt[ENDLESS_MAX_CABLES];
        for (int i = 0; i < m; i++) {
            tgt[i] = (int32_t)strtol(tc.v[t_tgt[i]], NULL, 10);
        }
        long j = next;
        for (; j < np; j++) {
            int same = 1;
            for (int i = 0; i < m && same; i++) {
                same = rows[j].tgt[i] == tgt[i];
            }
            if (same) {
                break;
            }
        }
        if (j >= np) {
            continue;
        }
        next = j + 1;
        matched++;
        /* a drum reaches its target a cycle or two after the SYNC that starts the move (the
         * CSP pipeline, docs/can-protocol.md "The cycle"): of this cycle's equilibrium and
         * the next two, the one whose drums are nearest the targets */
        long best = j;
        double best_lag = INFINITY;
        for (long q = j; q < np && q <= j + 2; q++) {
            double lag = 0.0;
            for (int i = 0; i < m; i++) {
                lag = fmax(lag, fabs(rows[q].pos[i] - (double)tgt[i]));
            }
            if (lag < best_lag) {
                best_lag = lag;
                best = q;
            }
        }
        const prow_t *p = &rows[best];
        double rc[3], ac[3], Rc[3][3], Rp[3][3];
        for (int k = 0; k < 3; k++) {
            rc[k] = strtod(tc.v[t_pos[k]], NULL);
            ac[k] = strtod(tc.v[t_rpy[k]], NULL);
        }
        rot_rpy(ac, Rc);
        rot_rpy(p->a, Rp);
        double budget = 0.0, energy = 0.0, k_c[ENDLESS_MAX_CABLES];
        for (int i = 0; i < m; i++) {
            const double cpm = counts_per_m(i);
            const double lc = ref_cable(i, rc, Rc), lp = ref_cable(i, p->r, Rp);
            const double f = strtod(tc.v[t_f[i]], NULL);
            const double l0 = lc / (1.0 + f / img.ea_n[i]);
            const double lag = fabs(p->pos[i] - (double)tgt[i]);
            const double d = (0.5 + lag) / cpm;
            k_c[i] = img.ea_n[i] / l0;
            budget += k_c[i] * d * d;
            energy += k_c[i] * (lp - lc) * (lp - lc);
            lag_max = fmax(lag_max, lag);
        }
        int bad = energy > margin * margin * budget;
        e_ratio_max = fmax(e_ratio_max, sqrt(energy / budget));
        for (int i = 0; i < m; i++) {
            const double df = fabs(p->f[i] - strtod(tc.v[t_f[i]], NULL));
            const double tol = margin * sqrt(k_c[i] * budget);
            if (df / tol > (df_max > 0.0 ? df_max / df_tol_at : 0.0)) {
                df_max = df;
                df_tol_at = tol;
                df_cable = i + 1;
            }
            bad |= df > tol;
        }
        double dx2 = 0.0, tr = 0.0;
        for (int k = 0; k < 3; k++) {
            dx2 += (p->r[k] - rc[k]) * (p->r[k] - rc[k]);
            for (int q = 0; q < 3; q++) {
                tr += Rp[q][k] * Rc[q][k];
            }
        }
        dx_max = fmax(dx_max, sqrt(dx2));
        da_max = fmax(da_max, acos(fmax(-1.0, fmin(1.0, 0.5 * (tr - 1.0)))));
        if (bad) {
            if (off == 0) {
                first_off = running;
            }
            off++;
        }
    }
    fclose(tc.f);
    if (running == 0) {
        printf("no telemetry message in RUNNING\n");
        return 1;
    }
    printf("plant: %ld of %ld RUNNING messages matched to its equilibria (%ld rows); pose off "
           "the command by up to %.3f mm, %.3f mrad; sqrt(sum k dl^2) up to %.2f of its bound; "
           "largest tension error %.3f N (cable %d, tolerance %.3f N); drive lag up to %.1f "
           "counts",
           matched, running, np, 1e3 * dx_max, 1e3 * da_max, e_ratio_max, df_max, df_cable,
           df_tol_at, lag_max);
    if (off > 0 || 10 * matched < 9 * running) {
        printf("; %ld messages off by more than the tolerance (first: RUNNING message %ld)%s\n",
               off, first_off, 10 * matched < 9 * running ? "; fewer than 90 % matched" : "");
        return 1;
    }
    printf("\n");
    return 0;
}
