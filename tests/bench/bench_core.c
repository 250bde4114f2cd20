/* Benchmark of the portable core: ns per pose for IK + structure matrix + force
 * distribution (CF, ICF, nearest cold, nearest warm-started along turns), in every number
 * format, for Z12 and an 8-cable robot; for nearest also the Newton steps per accepted pose.
 *
 *   endless-bench-core [--json] [--poses N] [--rounds R]
 *
 * Poses are spread uniformly over a box inside the frame with a random yaw (and a small tilt
 * for the 8-cable robot); the same poses are used for every format. nearest-warm runs on
 * turns instead: from each random pose 100 poses 0.01 deg of yaw apart (a 1 kHz loop turning
 * 10 deg/s), warm-started from the previous pose. Each round runs every
 * pose once; the figure reported is the median round (per pose), so that a disturbance of
 * the machine in one round does not move it. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench_loop.h"
#include "robots.h"

#define PI 3.14159265358979323846
#define MAX_POSES 65536

typedef struct {
    const char *robot;
    const char *method;
    const char *format;
    double ns_per_pose;
    double feasible;
    double mean_steps; /* nearest: Newton steps per accepted pose; else -1 */
    int max_steps;
} result_t;

typedef struct {
    double x, y, z, roll, pitch, yaw;
} pose_spec_t;

static pose_spec_t g_specs[MAX_POSES];
static endless_pose_f64_t g_p64[MAX_POSES];
static endless_pose_f32_t g_p32[MAX_POSES];
static endless_pose_q16_t g_p16[MAX_POSES];
static double g_sink;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void make_poses(int n, const double lo[3], const double hi[3], double tilt, uint64_t seed,
                       int turns)
{
    endless_test_rng_t rng;
    endless_test_rng_seed(&rng, seed);
    for (int i = 0; i < n; i++) {
        pose_spec_t *s = &g_specs[i];
        if (turns && i % 100 != 0) {
            *s = g_specs[i - 1];
            s->yaw += 0.01 * PI / 180.0;
        } else {
            s->x = endless_test_rng_uniform(&rng, lo[0], hi[0]);
            s->y = endless_test_rng_uniform(&rng, lo[1], hi[1]);
            s->z = endless_test_rng_uniform(&rng, lo[2], hi[2]);
            s->roll = endless_test_rng_uniform(&rng, -tilt, tilt);
            s->pitch = endless_test_rng_uniform(&rng, -tilt, tilt);
            s->yaw = endless_test_rng_uniform(&rng, -PI, PI);
        }
        endless_test_pose_f64(s->x, s->y, s->z, s->roll, s->pitch, s->yaw, &g_p64[i]);
        endless_test_pose_to_f32(&g_p64[i], &g_p32[i]);
        (void)endless_rot_from_rpy_f32((float)s->roll, (float)s->pitch, (float)s->yaw, g_p32[i].R);
        (void)endless_test_pose_q16(s->x, s->y, s->z, s->roll, s->pitch, s->yaw, &g_p16[i]);
    }
}

static int bench_robot(const char *name, const endless_model_f64_t *m64, const double lo[3],
                       const double hi[3], double tilt, int n, int rounds, result_t *out)
{
    endless_model_f32_t m32;
    endless_model_q16_t m16;
    endless_test_model_to_f32(m64, &m32);
    if (endless_test_model_to_q16(m64, &m16) != 0) {
        fprintf(stderr, "endless-bench-core: %s does not fit Q16.16\n", name);
        exit(1);
    }
    static const char *formats[3] = {"f64", "f32", "q16"};
    static const char *methods[BENCH_METHODS] = {"cf", "icf", "nearest", "nearest-warm"};
    int k = 0;
    double *samples = malloc(sizeof(double) * (size_t)rounds);
    for (int method = 0; method < BENCH_METHODS; method++) {
        make_poses(n, lo, hi, tilt, 99, method == BENCH_NEAREST_WARM);
        for (int fmt = 0; fmt < 3; fmt++) {
            int ok = 0;
            endless_bench_steps_t st = {0, 0};
            for (int r = -1; r < rounds; r++) { /* round -1 warms the caches */
                double t =
                    fmt == 0   ? endless_bench_run_f64(m64, g_p64, method, n, &ok, &g_sink, &st)
                    : fmt == 1 ? endless_bench_run_f32(&m32, g_p32, method, n, &ok, &g_sink, &st)
                               : endless_bench_run_q16(&m16, g_p16, method, n, &ok, &g_sink, &st);
                if (r >= 0) {
                    samples[r] = t;
                }
            }
            qsort(samples, (size_t)rounds, sizeof(double), cmp_double);
            out[k].robot = name;
            out[k].method = methods[method];
            out[k].format = formats[fmt];
            out[k].ns_per_pose = samples[rounds / 2];
            out[k].feasible = (double)ok / n;
            out[k].mean_steps =
                method >= BENCH_NEAREST ? (double)st.steps / (ok > 0 ? ok : 1) : -1.0;
            out[k].max_steps = st.max_steps;
            k++;
        }
    }
    free(samples);
    return k;
}

static void usage(FILE *to)
{
    fprintf(to,
            "usage: endless-bench-core [--json] [--poses N (1..%d, default 20000)] "
            "[--rounds R (1..1000, default 15)]\n",
            MAX_POSES);
}

static int parse_int(const char *opt, const char *arg, int lo, int hi, int *out)
{
    char *end = NULL;
    long v = arg ? strtol(arg, &end, 10) : 0;
    if (arg == NULL || *arg == '\0' || *end != '\0' || v < lo || v > hi) {
        fprintf(stderr, "endless-bench-core: %s expects an integer in [%d, %d], got '%s'\n", opt,
                lo, hi, arg ? arg : "");
        return -1;
    }
    *out = (int)v;
    return 0;
}

int main(int argc, char **argv)
{
    int json = 0, n = 20000, rounds = 15;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--json") == 0) {
            json = 1;
        } else if (strcmp(argv[i], "--poses") == 0) {
            if (parse_int("--poses", i + 1 < argc ? argv[++i] : NULL, 1, MAX_POSES, &n) != 0) {
                return 2;
            }
        } else if (strcmp(argv[i], "--rounds") == 0) {
            if (parse_int("--rounds", i + 1 < argc ? argv[++i] : NULL, 1, 1000, &rounds) != 0) {
                return 2;
            }
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "endless-bench-core: unknown argument '%s'\n", argv[i]);
            usage(stderr);
            return 2;
        }
    }
    result_t res[2 * 3 * BENCH_METHODS];
    int k = 0;
    endless_model_f64_t z12, cube8;
    endless_test_z12_paper(&z12, 10.0);
    endless_test_cube8(&cube8, 10.0);
    const double zlo[3] = {-1.6, -1.6, 0.2}, zhi[3] = {1.6, 1.6, 2.8};
    const double clo[3] = {-1.5, -1.5, 0.5}, chi[3] = {1.5, 1.5, 2.5};
    k += bench_robot("z12", &z12, zlo, zhi, 0.0, n, rounds, &res[k]);
    k += bench_robot("cube8", &cube8, clo, chi, 0.2, n, rounds, &res[k]);
    if (json) {
        printf("{\"poses\": %d, \"rounds\": %d, \"statistic\": \"median round\", \"results\": [\n",
               n, rounds);
        for (int i = 0; i < k; i++) {
            printf("  {\"robot\": \"%s\", \"method\": \"%s\", \"format\": \"%s\", "
                   "\"ns_per_pose\": %.1f, \"feasible_fraction\": %.4f",
                   res[i].robot, res[i].method, res[i].format, res[i].ns_per_pose, res[i].feasible);
            if (res[i].mean_steps >= 0) {
                printf(", \"mean_steps\": %.3f, \"max_steps\": %d", res[i].mean_steps,
                       res[i].max_steps);
            }
            printf("}%s\n", i + 1 < k ? "," : "");
        }
        printf("]}\n");
    } else {
        printf("IK + structure matrix + force distribution, %d poses, median of %d rounds\n", n,
               rounds);
        printf("%-6s %-12s %-4s %12s %10s %11s %9s\n", "robot", "method", "fmt", "ns/pose",
               "feasible", "mean steps", "max steps");
        for (int i = 0; i < k; i++) {
            printf("%-6s %-12s %-4s %12.1f %9.1f%%", res[i].robot, res[i].method, res[i].format,
                   res[i].ns_per_pose, 100.0 * res[i].feasible);
            if (res[i].mean_steps >= 0) {
                printf(" %11.3f %9d", res[i].mean_steps, res[i].max_steps);
            }
            printf("\n");
        }
    }
    return g_sink == 12345.678 ? 3 : 0; /* keeps the results observable */
}
