/* The calibration file (calibfile.h). */
#include "calibfile.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_TOKENS 20
#define MAX_LINE 512

static endless_status_t fail(endless_calib_error_t *err, uint32_t line, endless_status_t st,
                             const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static endless_status_t fail(endless_calib_error_t *err, uint32_t line, endless_status_t st,
                             const char *fmt, ...)
{
    if (err != NULL) {
        err->line = line;
        va_list ap;
        va_start(ap, fmt);
        (void)vsnprintf(err->text, sizeof err->text, fmt, ap);
        va_end(ap);
    }
    return st;
}

/* an integer in [lo, hi], decimal or 0x hex, the whole token */
static int to_int(const char *s, long long lo, long long hi, long long *v)
{
    if (*s == '\0') {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    const long long x = strtoll(s, &end, 0);
    if (end == s || *end != '\0' || errno == ERANGE || x < lo || x > hi) {
        return 0;
    }
    *v = x;
    return 1;
}

static int to_real(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    const double x = strtod(s, &end);
    if (*s == '\0' || end == s || *end != '\0' || errno == ERANGE || !isfinite(x)) {
        return 0;
    }
    *v = x;
    return 1;
}

typedef struct {
    uint8_t version, robot, crc, pose, cables;
} seen_t;

/* one cable line: tok[0] = "cable" */
static endless_status_t parse_cable(char **tok, int n, uint32_t line, endless_calib_t *c,
                                    endless_calib_error_t *err)
{
    static const char *const key[7] = {"bus",      "node",   "vendor",  "product",
                                       "revision", "serial", "home_cnt"};
    if (n != 16) {
        return fail(err, line, ENDLESS_E_RANGE,
                    "line %" PRIu32 ": a cable line has 16 fields "
                    "(cable I bus B node N vendor V product P revision R serial S home_cnt H), "
                    "found %d",
                    line, n);
    }
    long long idx = 0;
    if (!to_int(tok[1], 1, ENDLESS_MAX_CABLES, &idx) || idx != (long long)c->m + 1) {
        return fail(err, line, ENDLESS_E_RANGE,
                    "line %" PRIu32 ": cable '%s', expected cable %u (cables in order from 1)",
                    line, tok[1], c->m + 1u);
    }
    endless_calib_cable_t *r = &c->cable[c->m];
    for (int k = 0; k < 7; k++) {
        const char *name = tok[2 + 2 * k];
        const char *val = tok[3 + 2 * k];
        if (strcmp(name, key[k]) != 0) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": cable %lld: field %d is '%s', expected '%s'", line, idx,
                        2 + 2 * k + 1, name, key[k]);
        }
        long long v = 0;
        const long long lo = k == 6 ? -ENDLESS_CALIB_HOME_MAX : (k == 1 ? 1 : 0);
        const long long hi = k == 6   ? ENDLESS_CALIB_HOME_MAX
                             : k == 0 ? ENDLESS_IMAGE_MAX_BUSES - 1
                             : k == 1 ? 127
                                      : 0xFFFFFFFFll;
        if (!to_int(val, lo, hi, &v)) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": cable %lld: %s '%s' is not an integer in %lld..%lld",
                        line, idx, key[k], val, lo, hi);
        }
        if (k == 0) {
            r->bus = (uint8_t)v;
        } else if (k == 1) {
            r->node = (uint8_t)v;
        } else if (k == 6) {
            r->home_cnt = (int32_t)v;
        } else {
            r->identity[k - 2] = (uint32_t)v;
        }
    }
    c->m++;
    return ENDLESS_OK;
}

static endless_status_t parse_line(char *s, uint32_t line, seen_t *seen, endless_calib_t *c,
                                   long long *want_m, endless_calib_error_t *err)
{
    char *tok[MAX_TOKENS];
    int n = 0;
    for (char *p = s; *p != '\0';) {
        if (*p == ' ') {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": two spaces or a leading space (fields are separated by "
                        "one space)",
                        line);
        }
        if (n == MAX_TOKENS) {
            return fail(err, line, ENDLESS_E_RANGE, "line %" PRIu32 ": more than %d fields", line,
                        MAX_TOKENS);
        }
        tok[n++] = p;
        char *sp = strchr(p, ' ');
        if (sp == NULL) {
            break;
        }
        *sp = '\0';
        p = sp + 1;
        if (*p == '\0') {
            return fail(err, line, ENDLESS_E_RANGE, "line %" PRIu32 ": trailing space", line);
        }
    }
    if (!seen->version) {
        long long v = 0;
        if (n != 2 || strcmp(tok[0], "endless-calibration") != 0) {
            return fail(err, line, ENDLESS_E_VERSION,
                        "line %" PRIu32 ": not a calibration file (the first line must be "
                        "'endless-calibration %u')",
                        line, ENDLESS_CALIB_VERSION);
        }
        if (!to_int(tok[1], 0, 0xFFFFFFFFll, &v) || v != ENDLESS_CALIB_VERSION) {
            return fail(err, line, ENDLESS_E_VERSION,
                        "line %" PRIu32 ": calibration format version '%s', this firmware reads "
                        "version %u",
                        line, tok[1], ENDLESS_CALIB_VERSION);
        }
        seen->version = 1;
        return ENDLESS_OK;
    }
    uint8_t *flag = NULL;
    int fields = 0;
    if (strcmp(tok[0], "robot") == 0) {
        flag = &seen->robot;
        fields = 2;
    } else if (strcmp(tok[0], "image_crc32") == 0) {
        flag = &seen->crc;
        fields = 2;
    } else if (strcmp(tok[0], "pose") == 0) {
        flag = &seen->pose;
        fields = 7;
    } else if (strcmp(tok[0], "cables") == 0) {
        flag = &seen->cables;
        fields = 2;
    } else if (strcmp(tok[0], "cable") == 0) {
        if (!seen->cables) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": a cable line before the 'cables M' line", line);
        }
        if ((long long)c->m >= *want_m) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": more cable lines than 'cables %lld'", line, *want_m);
        }
        return parse_cable(tok, n, line, c, err);
    } else {
        return fail(err, line, ENDLESS_E_RANGE,
                    "line %" PRIu32 ": unknown record '%.40s' (robot, image_crc32, pose, cables, "
                    "cable)",
                    line, tok[0]);
    }
    if (*flag) {
        return fail(err, line, ENDLESS_E_RANGE, "line %" PRIu32 ": a second '%s' line", line,
                    tok[0]);
    }
    if (n != fields) {
        return fail(err, line, ENDLESS_E_RANGE, "line %" PRIu32 ": '%s' takes %d value%s, found %d",
                    line, tok[0], fields - 1, fields == 2 ? "" : "s", n - 1);
    }
    *flag = 1;
    long long v = 0;
    if (flag == &seen->robot) {
        if (strlen(tok[1]) >= sizeof c->robot_name) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": robot name longer than %u characters", line,
                        (unsigned)sizeof c->robot_name - 1u);
        }
        memcpy(c->robot_name, tok[1], strlen(tok[1]) + 1u);
    } else if (flag == &seen->crc) {
        if (strncmp(tok[1], "0x", 2) != 0 || !to_int(tok[1], 0, 0xFFFFFFFFll, &v)) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": image_crc32 '%s' is not a 32-bit hex number 0x...", line,
                        tok[1]);
        }
        c->image_crc32 = (uint32_t)v;
    } else if (flag == &seen->pose) {
        for (int k = 0; k < 6; k++) {
            if (!to_real(tok[1 + k], &c->pose[k])) {
                return fail(err, line, ENDLESS_E_RANGE,
                            "line %" PRIu32 ": pose value %d '%s' is not a finite number", line,
                            k + 1, tok[1 + k]);
            }
        }
    } else {
        if (!to_int(tok[1], 1, ENDLESS_MAX_CABLES, &v)) {
            return fail(err, line, ENDLESS_E_RANGE,
                        "line %" PRIu32 ": cables '%s' is not a count in 1..%d", line, tok[1],
                        ENDLESS_MAX_CABLES);
        }
        *want_m = v;
    }
    return ENDLESS_OK;
}

endless_status_t endless_calib_parse(const char *text, size_t len, endless_calib_t *out,
                                     endless_calib_error_t *err)
{
    if (err != NULL) {
        memset(err, 0, sizeof *err);
    }
    if (text == NULL || out == NULL) {
        if (out != NULL) {
            memset(out, 0, sizeof *out);
        }
        return fail(err, 0, ENDLESS_E_ARG, "no text or no output");
    }
    memset(out, 0, sizeof *out);
    seen_t seen;
    memset(&seen, 0, sizeof seen);
    long long want_m = 0;
    uint32_t line = 0;
    size_t pos = 0;
    endless_status_t st = ENDLESS_OK;
    while (pos < len && st == ENDLESS_OK) {
        ++line;
        size_t end = pos;
        while (end < len && text[end] != '\n') {
            ++end;
        }
        size_t n = end - pos;
        if (n > 0 && text[pos + n - 1] == '\r') {
            --n;
        }
        char buf[MAX_LINE];
        if (n >= sizeof buf) {
            st = fail(err, line, ENDLESS_E_RANGE, "line %" PRIu32 ": longer than %d characters",
                      line, MAX_LINE - 1);
            break;
        }
        memcpy(buf, text + pos, n);
        buf[n] = '\0';
        pos = end + 1;
        for (size_t k = 0; k < n; ++k) {
            const unsigned char ch = (unsigned char)buf[k];
            if (ch < 0x20u || ch >= 0x7Fu) {
                st = fail(err, line, ENDLESS_E_RANGE,
                          "line %" PRIu32 ", column %zu: byte 0x%02X is not printable ASCII", line,
                          k + 1u, ch);
                break;
            }
        }
        if (st != ENDLESS_OK || n == 0 || buf[0] == '#') {
            continue;
        }
        st = parse_line(buf, line, &seen, out, &want_m, err);
    }
    if (st == ENDLESS_OK) {
        static const char *const names[] = {"endless-calibration", "robot", "image_crc32", "pose",
                                            "cables"};
        const uint8_t have[] = {seen.version, seen.robot, seen.crc, seen.pose, seen.cables};
        for (size_t k = 0; k < sizeof have; ++k) {
            if (!have[k]) {
                st = fail(err, line, k == 0 ? ENDLESS_E_VERSION : ENDLESS_E_RANGE,
                          "no '%s' line (the file ends at line %" PRIu32 ")", names[k], line);
                break;
            }
        }
    }
    if (st == ENDLESS_OK && (long long)out->m != want_m) {
        st = fail(err, line, ENDLESS_E_RANGE,
                  "%u cable line%s, 'cables %lld' says %lld (the file ends at line %" PRIu32 ")",
                  out->m, out->m == 1u ? "" : "s", want_m, want_m, line);
    }
    if (st != ENDLESS_OK) {
        memset(out, 0, sizeof *out);
    }
    return st;
}

static int name_ok(const char *s)
{
    if (s[0] == '\0' || s[0] == '#') {
        return 0;
    }
    for (size_t k = 0; s[k] != '\0'; ++k) {
        if (k + 1u >= ENDLESS_IMAGE_NAME_LEN || s[k] <= ' ' || s[k] >= 0x7F) {
            return 0;
        }
    }
    return 1;
}

endless_status_t endless_calib_format(const endless_calib_t *c, char *buf, size_t cap, size_t *len)
{
    if (c == NULL || buf == NULL || len == NULL || c->m == 0u || c->m > ENDLESS_MAX_CABLES ||
        !name_ok(c->robot_name)) {
        return ENDLESS_E_ARG;
    }
    for (int k = 0; k < 6; k++) {
        if (!isfinite(c->pose[k])) {
            return ENDLESS_E_NONFINITE;
        }
    }
    for (uint8_t i = 0; i < c->m; i++) {
        const endless_calib_cable_t *r = &c->cable[i];
        if (r->home_cnt > ENDLESS_CALIB_HOME_MAX || r->home_cnt < -ENDLESS_CALIB_HOME_MAX ||
            r->node < 1u || r->node > 127u || r->bus >= ENDLESS_IMAGE_MAX_BUSES) {
            return ENDLESS_E_RANGE;
        }
    }
    size_t used = 0;
    int w = snprintf(buf, cap,
                     "endless-calibration %u\n"
                     "# written by endless-fw --calibrate; docs/flashing.md \"Calibration\"\n"
                     "robot %s\nimage_crc32 0x%08" PRIX32 "\npose %.17g %.17g %.17g %.17g %.17g "
                     "%.17g\ncables %u\n",
                     ENDLESS_CALIB_VERSION, c->robot_name, c->image_crc32, c->pose[0], c->pose[1],
                     c->pose[2], c->pose[3], c->pose[4], c->pose[5], c->m);
    if (w < 0 || (size_t)w >= cap) {
        return ENDLESS_E_OVERFLOW;
    }
    used = (size_t)w;
    for (uint8_t i = 0; i < c->m; i++) {
        const endless_calib_cable_t *r = &c->cable[i];
        w = snprintf(buf + used, cap - used,
                     "cable %u bus %u node %u vendor 0x%08" PRIX32 " product 0x%08" PRIX32
                     " revision 0x%08" PRIX32 " serial 0x%08" PRIX32 " home_cnt %" PRId32 "\n",
                     i + 1u, r->bus, r->node, r->identity[0], r->identity[1], r->identity[2],
                     r->identity[3], r->home_cnt);
        if (w < 0 || (size_t)w >= cap - used) {
            return ENDLESS_E_OVERFLOW;
        }
        used += (size_t)w;
    }
    *len = used;
    return ENDLESS_OK;
}

endless_status_t endless_calib_apply(const endless_calib_t *c, uint32_t image_crc32,
                                     endless_image_t *img, endless_calib_error_t *err)
{
    if (err != NULL) {
        memset(err, 0, sizeof *err);
    }
    if (c == NULL || img == NULL) {
        return fail(err, 0, ENDLESS_E_ARG, "no calibration or no image");
    }
    if (strcmp(c->robot_name, img->robot_name) != 0) {
        return fail(err, 0, ENDLESS_E_RANGE,
                    "made for robot '%s', the image is robot '%s' (calibrate this robot)",
                    c->robot_name, img->robot_name);
    }
    if (c->image_crc32 != image_crc32) {
        return fail(err, 0, ENDLESS_E_RANGE,
                    "made with image CRC-32 0x%08" PRIX32 ", this image is 0x%08" PRIX32
                    " (a changed image needs a new calibration)",
                    c->image_crc32, image_crc32);
    }
    if (c->m != img->model.m) {
        return fail(err, 0, ENDLESS_E_RANGE, "has %u cables, the image %u", c->m, img->model.m);
    }
    for (uint8_t i = 0; i < c->m; i++) {
        const endless_calib_cable_t *r = &c->cable[i];
        if (r->bus != img->winch[i].bus || r->node != img->winch[i].node) {
            return fail(err, 0, ENDLESS_E_RANGE,
                        "cable %u: bus %u node %u, the image has bus %u node %u", i + 1u, r->bus,
                        r->node, img->winch[i].bus, img->winch[i].node);
        }
    }
    for (uint8_t i = 0; i < c->m; i++) {
        endless_image_drive_t *d = &img->drive[i];
        const endless_calib_cable_t *r = &c->cable[i];
        d->home_cnt = r->home_cnt;
        d->vendor_id = r->identity[0];
        d->product_code = r->identity[1];
        d->revision = r->identity[2];
        d->serial = r->identity[3];
        d->id_check = ENDLESS_IMAGE_ID_VENDOR | ENDLESS_IMAGE_ID_PRODUCT |
                      ENDLESS_IMAGE_ID_REVISION | ENDLESS_IMAGE_ID_SERIAL;
    }
    return ENDLESS_OK;
}
