/* Trajectories (traj.h). */
#include "endless/fw/traj.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define ENDLESS_PI 3.14159265358979323846

static int finite6(const double p[6])
{
    for (int i = 0; i < 6; i++) {
        if (!isfinite(p[i])) {
            return 0;
        }
    }
    return 1;
}

/* quintic 0 -> 1 with zero speed and acceleration at both ends */
static double quintic(double tau)
{
    if (tau <= 0.0) {
        return 0.0;
    }
    if (tau >= 1.0) {
        return 1.0;
    }
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

endless_status_t endless_fw_traj_hold(const double pose[6], double duration_s,
                                      endless_fw_traj_t *out)
{
    if (pose == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!finite6(pose) || !isfinite(duration_s)) {
        return ENDLESS_E_NONFINITE;
    }
    if (duration_s <= 0.0) {
        return ENDLESS_E_RANGE;
    }
    memset(out, 0, sizeof *out);
    out->kind = ENDLESS_FW_TRAJ_HOLD;
    out->duration_s = duration_s;
    memcpy(out->pose0, pose, sizeof out->pose0);
    return ENDLESS_OK;
}

endless_status_t endless_fw_traj_yaw_turn(const double pose[6], double duration_s, double turns,
                                          endless_fw_traj_t *out)
{
    if (pose == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!finite6(pose) || !isfinite(duration_s) || !isfinite(turns)) {
        return ENDLESS_E_NONFINITE;
    }
    if (duration_s <= 0.0 || turns == 0.0 || fabs(turns) > 1000.0) {
        return ENDLESS_E_RANGE;
    }
    memset(out, 0, sizeof *out);
    out->kind = ENDLESS_FW_TRAJ_YAW_TURN;
    out->duration_s = duration_s;
    out->turns = turns;
    memcpy(out->pose0, pose, sizeof out->pose0);
    return ENDLESS_OK;
}

/* append src (at most max characters) to the NUL-terminated dst of capacity cap */
static void str_append(char *dst, size_t cap, const char *src, size_t max)
{
    size_t n = strlen(dst);
    for (size_t k = 0; k < max && src[k] != '\0' && n + 1u < cap; k++) {
        dst[n++] = src[k];
    }
    dst[n] = '\0';
}

/* err->text = what (the port prefixes "line L, column C: ") */
static void csv_fail(endless_fw_csv_error_t *err, uint32_t line, uint32_t col, const char *what)
{
    if (err == NULL) {
        return;
    }
    err->line = line;
    err->column = col;
    err->text[0] = '\0';
    str_append(err->text, sizeof err->text, what, sizeof err->text);
}

static int is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r';
}

/* The unit of one header field [b, e): the text inside a trailing [..] or (..), else after
 * the last '_' or ' ' (none: no unit). Returns 1 and sets *scale to the factor to radians
 * for "rad" (or no unit) and "deg", 0 for anything else (*u, *ulen: the unit text). */
static int header_angle_unit(const char *b, const char *e, double *scale, const char **u,
                             size_t *ulen)
{
    while (e > b && is_space(e[-1])) {
        e--;
    }
    const char *ub = e;
    const char *ue = e;
    if (e > b && (e[-1] == ']' || e[-1] == ')')) {
        const char open = (e[-1] == ']') ? '[' : '(';
        ue = e - 1;
        ub = ue;
        while (ub > b && ub[-1] != open) {
            ub--;
        }
        if (ub == b) {
            ub = ue; /* no opening bracket: no unit */
        }
    } else {
        while (ub > b && ub[-1] != '_' && ub[-1] != ' ') {
            ub--;
        }
        if (ub == b) {
            ub = ue; /* a bare name: no unit */
        }
    }
    *u = ub;
    *ulen = (size_t)(ue - ub);
    if (*ulen == 0u || (*ulen == 3u && strncmp(ub, "rad", 3) == 0)) {
        *scale = 1.0;
        return 1;
    }
    if (*ulen == 3u && strncmp(ub, "deg", 3) == 0) {
        *scale = ENDLESS_PI / 180.0;
        return 1;
    }
    return 0;
}

/* A header line [s, end): the angle units of its fields 5..7 (roll, pitch, yaw) into
 * scale[3]. Returns 0 and fills err for an angle column with another unit. */
static int parse_header(const char *line_start, const char *s, const char *end, uint32_t line,
                        double scale[3], endless_fw_csv_error_t *err)
{
    const char *b = s;
    for (int f = 0; f < 7 && b <= end; f++) {
        const char *e = b;
        while (e < end && *e != ',') {
            e++;
        }
        if (f >= 4) {
            const char *u = NULL;
            size_t ulen = 0;
            if (!header_angle_unit(b, e, &scale[f - 4], &u, &ulen)) {
                char what[80] = "unknown angle unit '";
                str_append(what, sizeof what, u, ulen < 16u ? ulen : 16u);
                str_append(what, sizeof what, "' (want deg or rad, or none for rad)", 40);
                csv_fail(err, line, (uint32_t)(u - line_start + 1), what);
                return 0;
            }
        }
        if (e >= end) {
            break;
        }
        b = e + 1;
        while (b < end && is_space(*b)) {
            b++;
        }
    }
    return 1;
}

endless_status_t endless_fw_traj_parse_csv(const char *text, size_t len, endless_fw_waypoint_t *wp,
                                           uint32_t cap, endless_fw_traj_t *out,
                                           endless_fw_csv_error_t *err)
{
    if (text == NULL || wp == NULL || out == NULL || cap < 2u) {
        csv_fail(err, 0, 0, "no text or storage (or capacity below 2)");
        return ENDLESS_E_ARG;
    }
    uint32_t n = 0;
    uint32_t line = 0;
    double t0 = 0.0, t_prev = 0.0;
    uint8_t first_content = 1;
    double angle_scale[3] = {1.0, 1.0, 1.0}; /* to rad: from the header's units */
    size_t pos = 0;
    while (pos < len && text[pos] != '\0') {
        line++;
        size_t end = pos;
        while (end < len && text[end] != '\0' && text[end] != '\n') {
            end++;
        }
        size_t s = pos;
        while (s < end && is_space(text[s])) {
            s++;
        }
        const size_t next = (end < len && text[end] == '\n') ? end + 1 : end;
        if (s == end || text[s] == '#') {
            pos = next;
            continue;
        }
        if (first_content &&
            ((text[s] >= 'a' && text[s] <= 'z') || (text[s] >= 'A' && text[s] <= 'Z')) &&
            !(end - s >= 3u &&
              (strncmp(text + s, "nan", 3) == 0 || strncmp(text + s, "inf", 3) == 0))) {
            first_content = 0; /* header: its angle columns may name deg or rad */
            if (!parse_header(text + pos, text + s, text + end, line, angle_scale, err)) {
                return ENDLESS_E_RANGE;
            }
            pos = next;
            continue;
        }
        first_content = 0;
        if (n >= cap) {
            csv_fail(err, line, 1, "too many waypoints for the storage");
            return ENDLESS_E_RANGE;
        }
        double v[7];
        size_t p = pos;
        for (int f = 0; f < 7; f++) {
            while (p < end && is_space(text[p])) {
                p++;
            }
            const uint32_t col = (uint32_t)(p - pos + 1);
            size_t q = p;
            while (q < end && text[q] != ',' && !is_space(text[q])) {
                q++;
            }
            char buf[48];
            const size_t flen = q - p;
            if (flen == 0) {
                csv_fail(err, line, col,
                         f == 0 ? "empty field t"
                                : "missing or empty field (want t,x,y,z,roll,pitch,yaw)");
                return ENDLESS_E_RANGE;
            }
            if (flen >= sizeof buf) {
                csv_fail(err, line, col, "field too long for a number");
                return ENDLESS_E_RANGE;
            }
            memcpy(buf, text + p, flen);
            buf[flen] = '\0';
            char *stop = NULL;
            const double x = strtod(buf, &stop);
            if (stop != buf + flen) {
                char what[64] = "not a number: \"";
                str_append(what, sizeof what, buf, 24);
                str_append(what, sizeof what, "\"", 1);
                csv_fail(err, line, col + (uint32_t)(stop - buf), what);
                return ENDLESS_E_RANGE;
            }
            if (!isfinite(x)) {
                csv_fail(err, line, col, "value is not finite");
                return ENDLESS_E_NONFINITE;
            }
            v[f] = x;
            p = q;
            while (p < end && is_space(text[p])) {
                p++;
            }
            if (f < 6) {
                if (p >= end || text[p] != ',') {
                    csv_fail(err, line, (uint32_t)(p - pos + 1),
                             "expected ',' and 7 fields (t,x,y,z,roll,pitch,yaw)");
                    return ENDLESS_E_RANGE;
                }
                p++;
            } else if (p < end) {
                csv_fail(err, line, (uint32_t)(p - pos + 1), "more than 7 fields");
                return ENDLESS_E_RANGE;
            }
        }
        if (n > 0 && !(v[0] > t_prev)) {
            csv_fail(err, line, 1, "time not after the previous waypoint's");
            return ENDLESS_E_RANGE;
        }
        if (n == 0) {
            t0 = v[0];
        }
        t_prev = v[0];
        wp[n].t_s = v[0] - t0;
        for (int k = 0; k < 6; k++) {
            wp[n].pose[k] = (k < 3) ? v[k + 1] : v[k + 1] * angle_scale[k - 3];
        }
        n++;
        pos = next;
    }
    if (n < 2u) {
        csv_fail(err, line > 0u ? line : 1u, 1, "fewer than 2 waypoints");
        return ENDLESS_E_RANGE;
    }
    memset(out, 0, sizeof *out);
    out->kind = ENDLESS_FW_TRAJ_CSV;
    out->wp = wp;
    out->n_wp = n;
    out->duration_s = wp[n - 1].t_s;
    for (int k = 0; k < 3; k++) {
        if (angle_scale[k] != 1.0) {
            out->angle_deg |= (uint8_t)(1u << k);
        }
    }
    return ENDLESS_OK;
}

/* tangent at waypoint k (finite differences, zero at the ends) */
static double tangent(const endless_fw_waypoint_t *wp, uint32_t n, uint32_t k, int axis)
{
    if (k == 0 || k + 1 >= n) {
        return 0.0;
    }
    return (wp[k + 1].pose[axis] - wp[k - 1].pose[axis]) / (wp[k + 1].t_s - wp[k - 1].t_s);
}

endless_status_t endless_fw_traj_sample(const endless_fw_traj_t *traj, double t_s, double pose[6])
{
    if (traj == NULL || pose == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!isfinite(t_s)) {
        return ENDLESS_E_NONFINITE;
    }
    double t = t_s < 0.0 ? 0.0 : t_s;
    if (t > traj->duration_s) {
        t = traj->duration_s;
    }
    double r[6];
    switch (traj->kind) {
    case ENDLESS_FW_TRAJ_HOLD: memcpy(r, traj->pose0, sizeof r); break;
    case ENDLESS_FW_TRAJ_YAW_TURN:
        memcpy(r, traj->pose0, sizeof r);
        r[5] += 2.0 * ENDLESS_PI * traj->turns * quintic(t / traj->duration_s);
        break;
    case ENDLESS_FW_TRAJ_CSV: {
        const endless_fw_waypoint_t *wp = traj->wp;
        const uint32_t n = traj->n_wp;
        if (wp == NULL || n < 2u) {
            return ENDLESS_E_ARG;
        }
        uint32_t lo = 0, hi = n - 1u; /* wp[lo].t <= t <= wp[hi].t */
        while (hi - lo > 1u) {
            const uint32_t mid = lo + (hi - lo) / 2u;
            if (wp[mid].t_s <= t) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        const double h = wp[hi].t_s - wp[lo].t_s;
        const double s = (h > 0.0) ? (t - wp[lo].t_s) / h : 0.0;
        const double s2 = s * s, s3 = s2 * s;
        const double h00 = 2.0 * s3 - 3.0 * s2 + 1.0, h10 = s3 - 2.0 * s2 + s;
        const double h01 = -2.0 * s3 + 3.0 * s2, h11 = s3 - s2;
        for (int a = 0; a < 6; a++) {
            r[a] = h00 * wp[lo].pose[a] + h10 * h * tangent(wp, n, lo, a) + h01 * wp[hi].pose[a] +
                   h11 * h * tangent(wp, n, hi, a);
        }
        break;
    }
    case ENDLESS_FW_TRAJ_NONE:
    default: return ENDLESS_E_ARG;
    }
    if (!finite6(r)) {
        return ENDLESS_E_NONFINITE;
    }
    memcpy(pose, r, sizeof r);
    return ENDLESS_OK;
}

/* max |a s^2 + b s + c| over s in [0, 1] */
static double quad_abs_max(double a, double b, double c)
{
    double m = fmax(fabs(c), fabs(a + b + c));
    if (a != 0.0) {
        const double s = -b / (2.0 * a);
        if (s > 0.0 && s < 1.0) {
            m = fmax(m, fabs((a * s + b) * s + c));
        }
    }
    return m;
}

endless_status_t endless_fw_traj_rate_bound(const endless_fw_traj_t *traj, double *lin_mps,
                                            double *ang_rad_s)
{
    if (traj == NULL || lin_mps == NULL || ang_rad_s == NULL) {
        return ENDLESS_E_ARG;
    }
    double lin = 0.0, ang = 0.0;
    switch (traj->kind) {
    case ENDLESS_FW_TRAJ_HOLD: break;
    case ENDLESS_FW_TRAJ_YAW_TURN:
        ang = 15.0 / 8.0 * 2.0 * ENDLESS_PI * fabs(traj->turns) / traj->duration_s;
        break;
    case ENDLESS_FW_TRAJ_CSV: {
        const endless_fw_waypoint_t *wp = traj->wp;
        const uint32_t n = traj->n_wp;
        if (wp == NULL || n < 2u) {
            return ENDLESS_E_ARG;
        }
        for (uint32_t k = 0; k + 1u < n; k++) {
            const double h = wp[k + 1].t_s - wp[k].t_s;
            if (!(h > 0.0)) {
                return ENDLESS_E_ARG;
            }
            double l2 = 0.0, asum = 0.0;
            for (int a = 0; a < 6; a++) {
                /* dp/dt = (A s^2 + B s + C) with the Hermite basis' derivatives over h */
                const double dp = wp[k + 1].pose[a] - wp[k].pose[a];
                const double m0 = tangent(wp, n, k, a), m1 = tangent(wp, n, k + 1u, a);
                const double A = (-6.0 * dp) / h + 3.0 * m0 + 3.0 * m1;
                const double B = (6.0 * dp) / h - 4.0 * m0 - 2.0 * m1;
                const double mx = quad_abs_max(A, B, m0);
                if (a < 3) {
                    l2 += mx * mx;
                } else {
                    asum += mx;
                }
            }
            lin = fmax(lin, sqrt(l2));
            ang = fmax(ang, asum);
        }
        break;
    }
    case ENDLESS_FW_TRAJ_NONE:
    default: return ENDLESS_E_ARG;
    }
    if (!isfinite(lin) || !isfinite(ang)) {
        return ENDLESS_E_NONFINITE;
    }
    *lin_mps = lin;
    *ang_rad_s = ang;
    return ENDLESS_OK;
}

endless_status_t endless_fw_approach_make(const double from[6], const double to[6],
                                          double speed_mps, double rate_rad_s, double min_s,
                                          endless_fw_approach_t *out)
{
    if (from == NULL || to == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!finite6(from) || !finite6(to) || !isfinite(speed_mps) || !isfinite(rate_rad_s) ||
        !isfinite(min_s)) {
        return ENDLESS_E_NONFINITE;
    }
    if (speed_mps <= 0.0 || rate_rad_s <= 0.0 || min_s < 0.0) {
        return ENDLESS_E_RANGE;
    }
    const double dx = to[0] - from[0], dy = to[1] - from[1], dz = to[2] - from[2];
    const double dp = sqrt(dx * dx + dy * dy + dz * dz);
    double da = 0.0;
    for (int k = 3; k < 6; k++) {
        da = fmax(da, fabs(to[k] - from[k]));
    }
    double d = fmax(dp / speed_mps, da / rate_rad_s) * 15.0 / 8.0;
    if (d < min_s) {
        d = min_s;
    }
    memcpy(out->from, from, sizeof out->from);
    memcpy(out->to, to, sizeof out->to);
    out->duration_s = d;
    return ENDLESS_OK;
}

endless_status_t endless_fw_approach_sample(const endless_fw_approach_t *a, double t_s,
                                            double pose[6])
{
    if (a == NULL || pose == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!isfinite(t_s)) {
        return ENDLESS_E_NONFINITE;
    }
    const double s = (a->duration_s > 0.0) ? quintic(t_s / a->duration_s) : 1.0;
    double r[6];
    for (int k = 0; k < 6; k++) {
        r[k] = a->from[k] + (a->to[k] - a->from[k]) * s;
    }
    if (!finite6(r)) {
        return ENDLESS_E_NONFINITE;
    }
    memcpy(pose, r, sizeof r);
    return ENDLESS_OK;
}
