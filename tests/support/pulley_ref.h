/* An independent construction of the pulley model (docs/cable-model.md) in double, for the
 * tests of the core (tests/common/test_pulley.c) and of the firmware (tests/firmware/core/
 * test_cable.c): for each swivel angle the cable wraps from a_i until the straight part stops
 * cutting into the pulley (the smallest wrap angle with (p - q) . (q - c) >= 0, found by a
 * scan and bisection), with the swivel angle that puts p in the pulley's plane found by a scan
 * and bisection too. No closed form is shared with the core (common/src/kinematics.c). */
#ifndef ENDLESS_TEST_PULLEY_REF_H
#define ENDLESS_TEST_PULLEY_REF_H

#include <math.h>
#include <string.h>

#define REF_PI 3.14159265358979323846

static inline void ref_unit3(double v[3])
{
    const double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= n;
    v[1] /= n;
    v[2] /= n;
}

typedef struct {
    double a[3], w[3], x[3], y[3], rp, p[3];
} ref_t;

static inline void ref_point(const ref_t *r, double gamma, double phi, double e[3], double c[3],
                             double q[3])
{
    for (int k = 0; k < 3; k++) {
        e[k] = cos(gamma) * r->x[k] + sin(gamma) * r->y[k];
        c[k] = r->a[k] + r->rp * e[k];
        /* the cable arrives along -w at a = c - rp e and turns towards -w, then +e */
        q[k] = c[k] - r->rp * cos(phi) * e[k] - r->rp * sin(phi) * r->w[k];
    }
}

static inline double ref_cut(const ref_t *r, double gamma, double phi)
{
    double e[3], c[3], q[3], s = 0;
    ref_point(r, gamma, phi, e, c, q);
    for (int k = 0; k < 3; k++) {
        s += (r->p[k] - q[k]) * (q[k] - c[k]);
    }
    return s;
}

/* path length for one swivel angle; *wrap the angle */
static inline double ref_path(const ref_t *r, double gamma, double *wrap)
{
    const int n = 4000;
    double lo = 0, hi = 0;
    if (ref_cut(r, gamma, 0) < 0) {
        for (int j = 1; j <= n; j++) {
            hi = 2 * REF_PI * j / n;
            if (ref_cut(r, gamma, hi) >= 0) {
                break;
            }
            lo = hi;
        }
        for (int it = 0; it < 60; it++) {
            const double mid = 0.5 * (lo + hi);
            if (ref_cut(r, gamma, mid) >= 0) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
    }
    double e[3], c[3], q[3];
    ref_point(r, gamma, hi, e, c, q);
    const double dx = r->p[0] - q[0], dy = r->p[1] - q[1], dz = r->p[2] - q[2];
    *wrap = hi;
    return r->rp * hi + sqrt(dx * dx + dy * dy + dz * dz);
}

/* signed distance of p from the pulley's plane, and its side along e */
static inline double ref_plane(const ref_t *r, double gamma)
{
    double s = 0;
    for (int k = 0; k < 3; k++) {
        const double e1 = cos(gamma) * r->x[(k + 1) % 3] + sin(gamma) * r->y[(k + 1) % 3];
        const double e2 = cos(gamma) * r->x[(k + 2) % 3] + sin(gamma) * r->y[(k + 2) % 3];
        const double n = r->w[(k + 1) % 3] * e2 - r->w[(k + 2) % 3] * e1; /* (w x e)_k */
        s += (r->p[k] - r->a[k]) * n;
    }
    return s;
}
static inline double ref_side(const ref_t *r, double gamma)
{
    double s = 0;
    for (int k = 0; k < 3; k++) {
        s += (r->p[k] - r->a[k]) * (cos(gamma) * r->x[k] + sin(gamma) * r->y[k]);
    }
    return s;
}

static inline double ref_length(const double a[3], const double w[3], double rp, const double p[3],
                                double *wrap)
{
    ref_t r;
    memcpy(r.a, a, sizeof r.a);
    memcpy(r.w, w, sizeof r.w);
    memcpy(r.p, p, sizeof r.p);
    r.rp = rp;
    /* Gram-Schmidt from the world axis that is not w's largest component */
    const double t[3] = {fabs(w[0]) < 0.9 ? 1.0 : 0.0, fabs(w[0]) < 0.9 ? 0.0 : 1.0, 0.0};
    const double tw = t[0] * w[0] + t[1] * w[1] + t[2] * w[2];
    for (int k = 0; k < 3; k++) {
        r.x[k] = t[k] - tw * w[k];
    }
    ref_unit3(r.x);
    r.y[0] = w[1] * r.x[2] - w[2] * r.x[1];
    r.y[1] = w[2] * r.x[0] - w[0] * r.x[2];
    r.y[2] = w[0] * r.x[1] - w[1] * r.x[0];
    /* the swivel angle puts p in the pulley's plane: (p - a) . n(gamma) = 0 with
     * n = w x e, on the side where (p - a) . e >= 0; bisection from a sign change found on a
     * grid over the full turn */
    double lo = 0, hi = 0;
    int found = 0;
    for (int j = 0; j < 720 && !found; j++) {
        const double g1 = -REF_PI + 2 * REF_PI * j / 720, g2 = -REF_PI + 2 * REF_PI * (j + 1) / 720;
        const double s1 = ref_plane(&r, g1), s2 = ref_plane(&r, g2);
        if ((s1 <= 0) != (s2 <= 0) && ref_side(&r, 0.5 * (g1 + g2)) > 0) {
            lo = g1;
            hi = g2;
            found = 1;
        }
    }
    if (!found) {
        *wrap = 0; /* p on the axis: no swivel angle matters */
        return ref_path(&r, 0, wrap);
    }
    const int up = ref_plane(&r, hi) > 0;
    for (int it = 0; it < 80; it++) {
        const double mid = 0.5 * (lo + hi);
        if ((ref_plane(&r, mid) > 0) == up) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return ref_path(&r, 0.5 * (lo + hi), wrap);
}

#endif
