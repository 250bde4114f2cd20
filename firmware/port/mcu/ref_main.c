/* endless-mcu-ref: the host side of the emulated Cortex-M4F run (docs/mcu.md).
 *
 *   endless-mcu-ref --image ROBOT.img                  print the run's lines (run.h)
 *   endless-mcu-ref --image ROBOT.img --compare FILE   run on the host and compare with the
 *                                                      lines the MCU printed (FILE)
 *
 * The comparison: the same T lines (cycle, state) in the same order, the commanded pose
 * within ENDLESS_MCU_POSE_TOL and every force within ENDLESS_MCU_FORCE_TOL of the host's;
 * the same event codes in the same cycles; the same D line. It prints the largest
 * differences and one line naming the first mismatch. Exit status: 0 match, 1 mismatch or
 * a failed run, 2 usage or input error. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run.h"

uint32_t endless_mcu_ticks(void)
{
    return 0; /* the host has no board clock: no S line of step ticks */
}

/* Bounds (docs/mcu.md): both sides run the same C in IEEE 754 double (the M4F in software,
 * its FPU being single precision); they differ only where libm differs (newlib's and
 * glibc's sin, cos, atan2 within an ulp or two), which the ICF and FK iterations carry
 * into the results. */
#if defined(ENDLESS_FW_F32)
/* the f32 step: newlib's and glibc's sinf/cosf differ by an ulp; the nearest forces'
 * warm-started Newton steps then stop at different iterates, each within the solver's
 * float tolerance (residual 1e-5 of the force scale): measured 3.5e-4 N for forces up to
 * 7.5 N of a [1, 10] N band */
#define ENDLESS_MCU_FORCE_TOL 1e-3 /* N */
#else
#define ENDLESS_MCU_FORCE_TOL 1e-6 /* N */
#endif
#define ENDLESS_MCU_POSE_TOL 1e-9 /* m, rad */
#define MAX_LINES 8192

typedef struct {
    char **line;
    size_t n;
} lines_t;

static void collect(void *ctx, const char *line)
{
    lines_t *l = ctx;
    if (l->n >= MAX_LINES) {
        return;
    }
    l->line[l->n] = malloc(strlen(line) + 1);
    if (l->line[l->n] == NULL) {
        fprintf(stderr, "endless-mcu-ref: out of memory\n");
        exit(1);
    }
    strcpy(l->line[l->n], line);
    ++l->n;
}

static void print_line(void *ctx, const char *line)
{
    (void)ctx;
    puts(line);
}

static unsigned char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "endless-mcu-ref: '%s': %s\n", path, strerror(errno));
        return NULL;
    }
    size_t cap = 1 << 16, n = 0;
    unsigned char *buf = malloc(cap);
    while (buf != NULL) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap) {
            break;
        }
        cap *= 2;
        unsigned char *nb = realloc(buf, cap);
        if (nb == NULL) {
            free(buf);
        }
        buf = nb;
    }
    fclose(f);
    if (buf == NULL) {
        fprintf(stderr, "endless-mcu-ref: out of memory reading '%s'\n", path);
    }
    *len = n;
    return buf;
}

/* fields of a T line: cycle, state, then doubles from hex */
typedef struct {
    long cycle;
    int state;
    int n;
    double v[5 + 32];
} tline_t;

static int parse_t(const char *s, tline_t *t)
{
    char *end;
    if (s[0] != 'T' || s[1] != ' ') {
        return -1;
    }
    t->cycle = strtol(s + 2, &end, 10);
    t->state = (int)strtol(end, &end, 10);
    t->n = 0;
    while (*end == ' ' && t->n < (int)(sizeof t->v / sizeof t->v[0])) {
        char *e2;
        unsigned long long bits = strtoull(end + 1, &e2, 16);
        if (e2 - (end + 1) != 16) {
            return -1;
        }
        memcpy(&t->v[t->n], &bits, sizeof(double));
        ++t->n;
        end = e2;
    }
    return (*end == '\0' || *end == '\r') && t->n >= 5 ? 0 : -1;
}

static int compare(const lines_t *host, const char *path)
{
    size_t len = 0;
    unsigned char *text = slurp(path, &len);
    if (text == NULL) {
        return 2;
    }
    lines_t mcu = {calloc(MAX_LINES, sizeof(char *)), 0};
    /* the MCU's lines: T, E and D lines only (QEMU may add its own) */
    char *p = (char *)text, *stop = (char *)text + len;
    while (p < stop && mcu.n < MAX_LINES) {
        char *nl = memchr(p, '\n', (size_t)(stop - p));
        size_t l = nl ? (size_t)(nl - p) : (size_t)(stop - p);
        if (l > 0 && p[l - 1] == '\r') {
            --l;
        }
        if (l >= 2 && (p[0] == 'T' || p[0] == 'E' || p[0] == 'D') && p[1] == ' ') {
            p[l] = '\0';
            mcu.line[mcu.n++] = p;
        }
        p += (nl ? (size_t)(nl - p) + 1 : l);
        if (!nl) {
            break;
        }
    }
    double df_max = 0.0, dp_max = 0.0, f_abs_max = 0.0;
    size_t n_t = 0, n_e = 0;
    int bad = 0;
    if (mcu.n != host->n) {
        fprintf(stderr, "endless-mcu-ref: %s has %zu lines, the host run %zu\n", path, mcu.n,
                host->n);
        bad = 1;
    }
    for (size_t i = 0; i < mcu.n && i < host->n && !bad; ++i) {
        const char *a = mcu.line[i], *b = host->line[i];
        if (a[0] != b[0]) {
            fprintf(stderr, "endless-mcu-ref: line %zu: MCU '%.40s' where the host has '%.40s'\n",
                    i + 1, a, b);
            bad = 1;
        } else if (a[0] == 'T') {
            tline_t ta, tb;
            if (parse_t(a, &ta) != 0 || parse_t(b, &tb) != 0) {
                fprintf(stderr, "endless-mcu-ref: line %zu: malformed T line '%.60s'\n", i + 1, a);
                bad = 1;
                break;
            }
            if (ta.cycle != tb.cycle || ta.state != tb.state || ta.n != tb.n) {
                fprintf(stderr,
                        "endless-mcu-ref: line %zu: MCU cycle %ld state %d with %d values, host "
                        "cycle %ld state %d with %d\n",
                        i + 1, ta.cycle, ta.state, ta.n, tb.cycle, tb.state, tb.n);
                bad = 1;
                break;
            }
            ++n_t;
            for (int k = 0; k < ta.n; ++k) {
                const double d = fabs(ta.v[k] - tb.v[k]);
                if (!(d == d)) {
                    fprintf(stderr, "endless-mcu-ref: cycle %ld: value %d is not a number\n",
                            ta.cycle, k);
                    bad = 1;
                } else if (k < 5) {
                    dp_max = fmax(dp_max, d);
                    if (d > ENDLESS_MCU_POSE_TOL && !bad) {
                        fprintf(stderr,
                                "endless-mcu-ref: cycle %ld: pose value %d differs by %.3g (bound "
                                "%.1g)\n",
                                ta.cycle, k, d, ENDLESS_MCU_POSE_TOL);
                        bad = 1;
                    }
                } else {
                    df_max = fmax(df_max, d);
                    f_abs_max = fmax(f_abs_max, fabs(tb.v[k]));
                    if (d > ENDLESS_MCU_FORCE_TOL && !bad) {
                        fprintf(stderr,
                                "endless-mcu-ref: cycle %ld: force of cable %d: MCU %.9f N, host "
                                "%.9f N (bound %.1g N)\n",
                                ta.cycle, k - 5, ta.v[k], tb.v[k], ENDLESS_MCU_FORCE_TOL);
                        bad = 1;
                    }
                }
            }
        } else {
            /* E and D lines: event codes and counts must agree; E texts may print numbers */
            long ca = 0, cb = 0;
            int codea = -1, codeb = -1;
            if (a[0] == 'E') {
                ++n_e;
                sscanf(a, "E %ld %d", &ca, &codea);
                sscanf(b, "E %ld %d", &cb, &codeb);
                if (ca != cb || codea != codeb) {
                    fprintf(stderr, "endless-mcu-ref: line %zu: MCU event '%.60s', host '%.60s'\n",
                            i + 1, a, b);
                    bad = 1;
                }
            } else if (strcmp(a, b) != 0) {
                fprintf(stderr, "endless-mcu-ref: MCU ended '%s', host '%s'\n", a, b);
                bad = 1;
            }
        }
    }
    if (n_t == 0 && !bad) {
        fprintf(stderr, "endless-mcu-ref: %s holds no force line\n", path);
        bad = 1;
    }
    printf("compared %zu force lines and %zu events: max |df| = %.3g N (bound %.1g N, forces up to "
           "%.3f N), "
           "max |dpose| = %.3g (bound %.1g)\n",
           n_t, n_e, df_max, ENDLESS_MCU_FORCE_TOL, f_abs_max, dp_max, ENDLESS_MCU_POSE_TOL);
    free(mcu.line);
    free(text);
    return bad ? 1 : 0;
}

int main(int argc, char **argv)
{
    const char *image = NULL, *cmp = NULL;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--image") == 0 && i + 1 < argc) {
            image = argv[++i];
        } else if (strcmp(argv[i], "--compare") == 0 && i + 1 < argc) {
            cmp = argv[++i];
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            puts("usage: endless-mcu-ref --image ROBOT.img [--compare MCU_OUTPUT]");
            return 0;
        } else {
            fprintf(stderr,
                    "endless-mcu-ref: unknown or incomplete argument '%s' (usage: --image "
                    "ROBOT.img [--compare FILE])\n",
                    argv[i]);
            return 2;
        }
    }
    if (image == NULL) {
        fprintf(stderr, "endless-mcu-ref: --image is required\n");
        return 2;
    }
    size_t len = 0;
    unsigned char *buf = slurp(image, &len);
    if (buf == NULL) {
        return 2;
    }
    lines_t host = {calloc(MAX_LINES, sizeof(char *)), 0};
    uint32_t n_force = 0;
    endless_status_t st = endless_mcu_run(buf, len, cmp ? collect : print_line, &host, &n_force);
    int rc = 0;
    if (st != ENDLESS_OK) {
        fprintf(stderr, "endless-mcu-ref: the host run failed: %s\n", endless_status_str(st));
        for (size_t i = 0; i < host.n; ++i) {
            if (host.line[i][0] != 'T') {
                fprintf(stderr, "  %s\n", host.line[i]);
            }
        }
        rc = 1;
    } else if (cmp != NULL) {
        rc = compare(&host, cmp);
    }
    for (size_t i = 0; i < host.n; ++i) {
        free(host.line[i]);
    }
    free(host.line);
    free(buf);
    return rc;
}
