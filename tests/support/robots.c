#include "robots.h"

#include <math.h>
#include <string.h>

#include "endless/linalg.h"

static void set3(double v[3], double x, double y, double z)
{
    v[0] = x;
    v[1] = y;
    v[2] = z;
}

void endless_test_z12(endless_model_f64_t *m, double rB, double rP, double HB, double hB, double HP,
                      double hP, double fmin, double fmax)
{
    memset(m, 0, sizeof *m);
    m->m = 12;
    /* corners in each layer: (-rB, rB), (rB, rB), (rB, -rB), (-rB, -rB) */
    const double cx[4] = {-rB, rB, rB, -rB};
    const double cy[4] = {rB, rB, -rB, -rB};
    const double z[3] = {HB, hB, 0.0};
    for (int layer = 0; layer < 3; layer++) {
        for (int c = 0; c < 4; c++) {
            int i = 4 * layer + c;
            set3(m->base[i], cx[c], cy[c], z[layer]);
            if (layer == 0) {
                set3(m->platform[i], rP, 0.0, HP);
            } else if (layer == 1) {
                set3(m->platform[i], 0.0, 0.0, hP);
            } else {
                set3(m->platform[i], 0.0, 0.0, 0.0);
            }
            m->f_min[i] = fmin;
            m->f_max[i] = fmax;
        }
    }
}

void endless_test_z12_paper(endless_model_f64_t *m, double fmax)
{
    endless_test_z12(m, 2.0, 0.3, 3.0, 2.0, 0.5, 0.3, 1.0, fmax);
}

void endless_test_cube8(endless_model_f64_t *m, double fmax)
{
    memset(m, 0, sizeof *m);
    m->m = 8;
    const double sx[4] = {1, 1, -1, -1};
    const double sy[4] = {1, -1, -1, 1};
    for (int c = 0; c < 4; c++) {
        /* upper cables to the frame top, lower cables to the floor; the platform anchors
         * are mirrored (crossed) so that the cables also resist a moment about z */
        set3(m->base[c], 2.0 * sx[c], 2.0 * sy[c], 3.0);
        set3(m->platform[c], 0.1 * sx[c], -0.1 * sy[c], 0.1);
        set3(m->base[4 + c], 2.0 * sx[c], 2.0 * sy[c], 0.0);
        set3(m->platform[4 + c], -0.1 * sx[c], 0.1 * sy[c], -0.1);
    }
    for (int i = 0; i < 8; i++) {
        m->f_min[i] = 1.0;
        m->f_max[i] = fmax;
    }
}

void endless_test_model_to_f32(const endless_model_f64_t *in, endless_model_f32_t *out)
{
    memset(out, 0, sizeof *out);
    out->m = in->m;
    for (int i = 0; i < in->m; i++) {
        for (int k = 0; k < 3; k++) {
            out->base[i][k] = (float)in->base[i][k];
            out->platform[i][k] = (float)in->platform[i][k];
        }
        out->f_min[i] = (float)in->f_min[i];
        out->f_max[i] = (float)in->f_max[i];
        out->pulley[i] = in->pulley[i];
        for (int k = 0; k < 3; k++) {
            out->pulley_axis[i][k] = (float)in->pulley_axis[i][k];
        }
        out->pulley_radius_m[i] = (float)in->pulley_radius_m[i];
    }
}

int endless_test_model_to_q16(const endless_model_f64_t *in, endless_model_q16_t *out)
{
    int bad = 0;
    memset(out, 0, sizeof *out);
    out->m = in->m;
    for (int i = 0; i < in->m; i++) {
        for (int k = 0; k < 3; k++) {
            bad |= endless_q16_from_f64(in->base[i][k], &out->base[i][k]);
            bad |= endless_q16_from_f64(in->platform[i][k], &out->platform[i][k]);
        }
        bad |= endless_q16_from_f64(in->f_min[i], &out->f_min[i]);
        bad |= endless_q16_from_f64(in->f_max[i], &out->f_max[i]);
        out->pulley[i] = in->pulley[i];
        for (int k = 0; k < 3; k++) {
            bad |= endless_q16_from_f64(in->pulley_axis[i][k], &out->pulley_axis[i][k]);
        }
        bad |= endless_q16_from_f64(in->pulley_radius_m[i], &out->pulley_radius_m[i]);
    }
    return bad ? -1 : 0;
}

void endless_test_pose_f64(double x, double y, double z, double roll, double pitch, double yaw,
                           endless_pose_f64_t *p)
{
    set3(p->r, x, y, z);
    (void)endless_rot_from_rpy_f64(roll, pitch, yaw, p->R);
}

void endless_test_pose_to_f32(const endless_pose_f64_t *in, endless_pose_f32_t *out)
{
    for (int k = 0; k < 3; k++) {
        out->r[k] = (float)in->r[k];
    }
    for (int k = 0; k < 9; k++) {
        out->R[k] = (float)in->R[k];
    }
}

int endless_test_pose_to_q16(const endless_pose_f64_t *in, endless_pose_q16_t *out)
{
    int bad = 0;
    for (int k = 0; k < 3; k++) {
        bad |= endless_q16_from_f64(in->r[k], &out->r[k]);
    }
    for (int k = 0; k < 9; k++) {
        bad |= endless_q16_from_f64(in->R[k], &out->R[k]);
    }
    return bad ? -1 : 0;
}

int endless_test_pose_q16(double x, double y, double z, double roll, double pitch, double yaw,
                          endless_pose_q16_t *p)
{
    int bad = 0;
    endless_q16_t a[3];
    bad |= endless_q16_from_f64(x, &p->r[0]);
    bad |= endless_q16_from_f64(y, &p->r[1]);
    bad |= endless_q16_from_f64(z, &p->r[2]);
    bad |= endless_q16_from_f64(roll, &a[0]);
    bad |= endless_q16_from_f64(pitch, &a[1]);
    bad |= endless_q16_from_f64(yaw, &a[2]);
    if (endless_rot_from_rpy_q16(a[0], a[1], a[2], p->R) != ENDLESS_OK) {
        bad = -1;
    }
    return bad ? -1 : 0;
}

void endless_test_rng_seed(endless_test_rng_t *r, uint64_t seed)
{
    r->s = seed ? seed : 0x9E3779B97F4A7C15ull;
}

double endless_test_rng_uniform(endless_test_rng_t *r, double lo, double hi)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    uint64_t v = r->s * 2685821657736338717ull;
    return lo + (hi - lo) * ((double)(v >> 11) / 9007199254740992.0);
}
