/* Robot image parser and map queries (docs/robot-image.md). Double-based; no heap. */
#include "endless/image.h"

#include <math.h>
#include <string.h>

/* The layout (ids, sizes, offsets): endless/image_layout.h, the one copy. */

typedef struct {
    uint32_t offset;
    uint32_t size;
} section_t;

typedef struct {
    const uint8_t *buf;
    endless_image_fault_t *fault;
    endless_image_t *out;
} ctx_t;

static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint16_t rd_u16(const uint8_t *p)
{
    return (uint16_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8));
}

static double rd_f64(const uint8_t *p)
{
    uint64_t u = 0;
    for (int k = 7; k >= 0; k--) {
        u = (u << 8) | (uint64_t)p[k];
    }
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

static endless_status_t status_of(endless_image_error_t reason)
{
    switch (reason) {
    case ENDLESS_IMAGE_OK: return ENDLESS_OK;
    case ENDLESS_IMAGE_E_ARG: return ENDLESS_E_ARG;
    case ENDLESS_IMAGE_E_MAGIC: return ENDLESS_E_VERSION;
    case ENDLESS_IMAGE_E_VERSION: return ENDLESS_E_VERSION;
    case ENDLESS_IMAGE_E_CRC: return ENDLESS_E_CRC;
    case ENDLESS_IMAGE_E_NONFINITE: return ENDLESS_E_NONFINITE;
    default: return ENDLESS_E_RANGE;
    }
}

static void copy_name(char *dst, size_t cap, const char *src)
{
    size_t k = 0;
    for (; k + 1 < cap && src[k] != '\0'; k++) {
        dst[k] = src[k];
    }
    dst[k] = '\0';
}

static void put_index(char *dst, size_t cap, const char *prefix, int index, const char *suffix)
{
    /* "prefix[index]suffix" without snprintf (freestanding builds) */
    char num[8];
    int n = 0;
    unsigned v = index < 0 ? 0u : (unsigned)index;
    do {
        num[n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u && n < 7);
    size_t k = 0;
    for (const char *s = prefix; *s != '\0' && k + 1 < cap; s++) {
        dst[k++] = *s;
    }
    if (k + 1 < cap) {
        dst[k++] = '[';
    }
    while (n > 0 && k + 1 < cap) {
        dst[k++] = num[--n];
    }
    if (k + 1 < cap) {
        dst[k++] = ']';
    }
    for (const char *s = suffix; *s != '\0' && k + 1 < cap; s++) {
        dst[k++] = *s;
    }
    dst[k] = '\0';
}

static endless_status_t fail_at(ctx_t *c, endless_image_error_t reason, const char *field,
                                int cable, uint32_t offset)
{
    if (c->fault != NULL) {
        c->fault->reason = reason;
        c->fault->status = status_of(reason);
        copy_name(c->fault->field, sizeof c->fault->field, field);
        c->fault->cable = (int16_t)cable;
        c->fault->offset = offset;
    }
    memset(c->out, 0, sizeof *c->out);
    return status_of(reason);
}

static endless_status_t fail_idx(ctx_t *c, endless_image_error_t reason, const char *prefix,
                                 int index, const char *suffix, int cable, uint32_t offset)
{
    char name[48];
    put_index(name, sizeof name, prefix, index, suffix);
    return fail_at(c, reason, name, cable, offset);
}

/* A finite double at offset off, optionally within [lo, hi] (closed) */
static endless_status_t get_f64(ctx_t *c, uint32_t off, double lo, double hi, const char *field,
                                int cable, double *v)
{
    *v = rd_f64(c->buf + off);
    if (!isfinite(*v)) {
        return fail_at(c, ENDLESS_IMAGE_E_NONFINITE, field, cable, off);
    }
    if (!(*v >= lo && *v <= hi)) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, field, cable, off);
    }
    return ENDLESS_OK;
}

/* same, with a name built as prefix[index]suffix */
static endless_status_t get_f64_idx(ctx_t *c, uint32_t off, double lo, double hi,
                                    const char *prefix, int index, const char *suffix, int cable,
                                    double *v)
{
    *v = rd_f64(c->buf + off);
    if (!isfinite(*v)) {
        return fail_idx(c, ENDLESS_IMAGE_E_NONFINITE, prefix, index, suffix, cable, off);
    }
    if (!(*v >= lo && *v <= hi)) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, prefix, index, suffix, cable, off);
    }
    return ENDLESS_OK;
}

static int zero_bytes(const uint8_t *p, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        if (p[k] != 0u) {
            return 0;
        }
    }
    return 1;
}

/* NUL-terminated string of 1..cap-1 printable ASCII characters, zero after the NUL */
static int good_name(const uint8_t *p, size_t cap, int strict)
{
    size_t n = 0;
    while (n < cap && p[n] != 0u) {
        const uint8_t ch = p[n];
        if (ch < 0x20u || ch > 0x7Eu) {
            return 0;
        }
        if (strict && (ch == ' ' || ch == '/' || ch == ':')) {
            return 0;
        }
        n++;
    }
    return n >= 1u && n < cap && zero_bytes(p + n, cap - n);
}

/* ---- CRC-32 ---------------------------------------------------------------------------- */

uint32_t endless_image_crc32(const uint8_t *data, size_t n)
{
    /* reflected polynomial 0xEDB88320, four bits per step: a 64-byte table instead of 1 KiB
     * (flash on the MCU) at about a quarter of the bitwise loop's time */
    static const uint32_t nibble[16] = {0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu,
                                        0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
                                        0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
                                        0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};
    uint32_t crc = 0xFFFFFFFFu;
    if (data == NULL) {
        return 0u;
    }
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint32_t)data[i];
        crc = (crc >> 4) ^ nibble[crc & 0x0Fu];
        crc = (crc >> 4) ^ nibble[crc & 0x0Fu];
    }
    return crc ^ 0xFFFFFFFFu;
}

const char *endless_image_error_str(endless_image_error_t reason)
{
    switch (reason) {
    case ENDLESS_IMAGE_OK: return "ok";
    case ENDLESS_IMAGE_E_ARG: return "bad argument";
    case ENDLESS_IMAGE_E_TRUNCATED: return "truncated image";
    case ENDLESS_IMAGE_E_MAGIC: return "bad magic (not a robot image)";
    case ENDLESS_IMAGE_E_VERSION: return "unsupported format version";
    case ENDLESS_IMAGE_E_SIZE: return "declared size differs from the image length";
    case ENDLESS_IMAGE_E_CRC: return "CRC mismatch";
    case ENDLESS_IMAGE_E_SECTION: return "bad section table";
    case ENDLESS_IMAGE_E_FIELD: return "field out of range";
    case ENDLESS_IMAGE_E_NONFINITE: return "non-finite number";
    case ENDLESS_IMAGE_E_MODEL: return "invalid robot model";
    case ENDLESS_IMAGE_E_MAP: return "map does not match the frame box";
    default: return "unknown reason";
    }
}

/* ---- sections -------------------------------------------------------------------------- */

static const char *section_name(uint32_t id)
{
    static const char *const names[ENDLESS_IMAGE_N_SECTIONS + 1u] = {
        "section",         "section.robot",       "section.cables",   "section.buses",
        "section.control", "section.orientation", "section.map.ws",   "section.map.if",
        "section.drives",  "section.safety",      "section.map.cert", "section.cable"};
    return id <= ENDLESS_IMAGE_N_SECTIONS ? names[id] : names[0];
}

/* The ids this parser reads: the required ones in every version; from version 2 the
 * optional drive profiles (section 8), safety (9), certified map (10) and cable model (11). */
static int section_known(uint32_t id, uint32_t version)
{
    if (id >= 1u && id <= ENDLESS_IMAGE_N_REQUIRED) {
        return 1;
    }
    return version >= 2u && (id == ENDLESS_IMAGE_SEC_DRIVES || id == ENDLESS_IMAGE_SEC_SAFETY ||
                             id == ENDLESS_IMAGE_SEC_CERT_MAP || id == ENDLESS_IMAGE_SEC_CABLE);
}

static endless_status_t read_sections(ctx_t *c, uint32_t total, uint32_t version,
                                      section_t sec[ENDLESS_IMAGE_N_SECTIONS + 1u])
{
    const uint8_t *b = c->buf;
    const uint32_t count = rd_u32(b + ENDLESS_IMAGE_HDR_SECTION_COUNT);
    if (count < ENDLESS_IMAGE_N_REQUIRED || count > ENDLESS_IMAGE_MAX_SECTIONS) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "header.section_count", -1,
                       ENDLESS_IMAGE_HDR_SECTION_COUNT);
    }
    if (rd_u32(b + ENDLESS_IMAGE_HDR_RESERVED) != 0u) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "header.reserved", -1, ENDLESS_IMAGE_HDR_RESERVED);
    }
    const uint32_t table_end = ENDLESS_IMAGE_HDR_SIZE + count * ENDLESS_IMAGE_SEC_ENTRY_SIZE;
    const uint32_t data_end = total - ENDLESS_IMAGE_CRC_SIZE;
    if (table_end > data_end) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "header.section_count", -1,
                       ENDLESS_IMAGE_HDR_SECTION_COUNT);
    }
    memset(sec, 0, sizeof(section_t) * (ENDLESS_IMAGE_N_SECTIONS + 1u));
    uint8_t seen[ENDLESS_IMAGE_N_SECTIONS + 1u] = {0};
    for (uint32_t k = 0; k < count; k++) {
        const uint32_t at = ENDLESS_IMAGE_HDR_SIZE + k * ENDLESS_IMAGE_SEC_ENTRY_SIZE;
        const uint32_t id = rd_u32(b + at + ENDLESS_IMAGE_SEC_ID);
        const uint32_t off = rd_u32(b + at + ENDLESS_IMAGE_SEC_OFFSET);
        const uint32_t size = rd_u32(b + at + ENDLESS_IMAGE_SEC_SIZE);
        if (id < 1u || id > ENDLESS_IMAGE_N_SECTIONS || !section_known(id, version)) {
            return fail_idx(c, ENDLESS_IMAGE_E_SECTION, "sections", (int)k, ".id", -1, at);
        }
        if (seen[id] != 0u) {
            return fail_idx(c, ENDLESS_IMAGE_E_SECTION, "sections", (int)k, ".id (duplicate)", -1,
                            at);
        }
        seen[id] = 1u;
        if (rd_u32(b + at + ENDLESS_IMAGE_SEC_RESERVED) != 0u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "sections", (int)k, ".reserved", -1,
                            at + ENDLESS_IMAGE_SEC_RESERVED);
        }
        if (off % 8u != 0u || off < table_end || off > data_end || size > data_end - off) {
            return fail_at(c, ENDLESS_IMAGE_E_SECTION, section_name(id), -1,
                           at + ENDLESS_IMAGE_SEC_OFFSET);
        }
        sec[id].offset = off;
        sec[id].size = size;
    }
    for (uint32_t id = 1; id <= ENDLESS_IMAGE_N_SECTIONS; id++) {
        if (seen[id] == 0u) {
            if (id > ENDLESS_IMAGE_N_REQUIRED) {
                continue; /* optional, absent: offset 0 */
            }
            return fail_at(c, ENDLESS_IMAGE_E_SECTION, section_name(id), -1,
                           ENDLESS_IMAGE_HDR_SECTION_COUNT);
        }
        for (uint32_t o = id + 1u; o <= ENDLESS_IMAGE_N_SECTIONS; o++) {
            if (seen[o] == 0u) {
                continue;
            }
            const section_t a = sec[id], z = sec[o];
            if (seen[o] != 0u && a.offset < z.offset + z.size && z.offset < a.offset + a.size) {
                return fail_at(c, ENDLESS_IMAGE_E_SECTION, section_name(o), -1, 0);
            }
        }
    }
    static const uint32_t fixed[ENDLESS_IMAGE_N_SECTIONS + 1u] = {0,
                                                                  ENDLESS_IMAGE_ROBOT_SIZE,
                                                                  0,
                                                                  0,
                                                                  ENDLESS_IMAGE_CONTROL_SIZE,
                                                                  ENDLESS_IMAGE_ORIENT_SIZE,
                                                                  0,
                                                                  0,
                                                                  0,
                                                                  0,
                                                                  0,
                                                                  0};
    for (uint32_t id = 1; id <= ENDLESS_IMAGE_N_SECTIONS; id++) {
        if (fixed[id] != 0u && sec[id].size != fixed[id]) {
            return fail_at(c, ENDLESS_IMAGE_E_SECTION, section_name(id), -1, sec[id].offset);
        }
    }
    if (sec[ENDLESS_IMAGE_SEC_WS_MAP].size < ENDLESS_IMAGE_MAP_HDR_SIZE ||
        sec[ENDLESS_IMAGE_SEC_IF_MAP].size < ENDLESS_IMAGE_MAP_HDR_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION,
                       section_name(sec[ENDLESS_IMAGE_SEC_WS_MAP].size < ENDLESS_IMAGE_MAP_HDR_SIZE
                                        ? ENDLESS_IMAGE_SEC_WS_MAP
                                        : ENDLESS_IMAGE_SEC_IF_MAP),
                       -1, 0);
    }
    if (seen[ENDLESS_IMAGE_SEC_CERT_MAP] != 0u &&
        sec[ENDLESS_IMAGE_SEC_CERT_MAP].size < ENDLESS_IMAGE_MAP_HDR_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, section_name(ENDLESS_IMAGE_SEC_CERT_MAP), -1,
                       sec[ENDLESS_IMAGE_SEC_CERT_MAP].offset);
    }
    return ENDLESS_OK;
}

/* ---- robot, cables, buses, control, orientation --------------------------------------- */

static endless_status_t read_robot(ctx_t *c, section_t s)
{
    const uint8_t *p = c->buf + s.offset;
    endless_image_t *o = c->out;
    if (!good_name(p + ENDLESS_IMAGE_ROBOT_NAME, ENDLESS_IMAGE_NAME_LEN, 0)) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "robot.name", -1, s.offset);
    }
    memcpy(o->robot_name, p + ENDLESS_IMAGE_ROBOT_NAME, ENDLESS_IMAGE_NAME_LEN);
    const uint8_t m = p[ENDLESS_IMAGE_ROBOT_CABLE_COUNT];
    if (m < ENDLESS_MIN_CABLES || m > ENDLESS_MAX_CABLES) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "robot.cable_count", -1,
                       s.offset + ENDLESS_IMAGE_ROBOT_CABLE_COUNT);
    }
    const uint8_t nb = p[ENDLESS_IMAGE_ROBOT_BUS_COUNT];
    if (nb < 1u || nb > ENDLESS_IMAGE_MAX_BUSES) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "robot.bus_count", -1,
                       s.offset + ENDLESS_IMAGE_ROBOT_BUS_COUNT);
    }
    if (!zero_bytes(p + ENDLESS_IMAGE_ROBOT_RESERVED,
                    ENDLESS_IMAGE_ROBOT_MASS - ENDLESS_IMAGE_ROBOT_RESERVED)) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "robot.reserved", -1,
                       s.offset + ENDLESS_IMAGE_ROBOT_RESERVED);
    }
    o->model.m = m;
    o->n_buses = nb;
    const double L = ENDLESS_MODEL_MAX_COORD_M;
    uint32_t at = s.offset + ENDLESS_IMAGE_ROBOT_MASS;
    endless_status_t st =
        get_f64(c, at, 0.0, 1e6, "robot.platform_mass_kg", -1, &o->platform_mass_kg);
    at = s.offset + ENDLESS_IMAGE_ROBOT_COM;
    for (int k = 0; k < 3 && st == ENDLESS_OK; k++, at += 8) {
        st = get_f64_idx(c, at, -L, L, "robot.platform_com_m", k, "", -1, &o->platform_com_m[k]);
    }
    at = s.offset + ENDLESS_IMAGE_ROBOT_WRENCH;
    for (int k = 0; k < 6 && st == ENDLESS_OK; k++, at += 8) {
        st = get_f64_idx(c, at, -1e9, 1e9, "robot.wrench", k, "", -1, &o->wrench[k]);
    }
    at = s.offset + ENDLESS_IMAGE_ROBOT_FRAME_MIN;
    for (int k = 0; k < 3 && st == ENDLESS_OK; k++, at += 8) {
        st = get_f64_idx(c, at, -L, L, "robot.frame_min_m", k, "", -1, &o->frame_min_m[k]);
    }
    at = s.offset + ENDLESS_IMAGE_ROBOT_FRAME_MAX;
    for (int k = 0; k < 3 && st == ENDLESS_OK; k++, at += 8) {
        st = get_f64_idx(c, at, -L, L, "robot.frame_max_m", k, "", -1, &o->frame_max_m[k]);
        if (st == ENDLESS_OK && !(o->frame_max_m[k] > o->frame_min_m[k])) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "robot.frame_max_m", k, " (<= min)", -1, at);
        }
    }
    at = s.offset + ENDLESS_IMAGE_ROBOT_CABLE_DIAMETER;
    if (st == ENDLESS_OK) {
        st = get_f64(c, at, 0.0, 1.0, "robot.cable_diameter_m", -1, &o->cable_diameter_m);
    }
    return st;
}

static endless_status_t read_cables(ctx_t *c, section_t s)
{
    endless_image_t *o = c->out;
    const int m = o->model.m;
    if (s.size != (uint32_t)m * ENDLESS_IMAGE_CABLE_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "section.cables", -1, s.offset);
    }
    const double inf = HUGE_VAL;
    endless_status_t st = ENDLESS_OK;
    for (int i = 0; i < m; i++) {
        const uint32_t entry = s.offset + (uint32_t)i * ENDLESS_IMAGE_CABLE_SIZE;
        uint32_t at = entry + ENDLESS_IMAGE_CABLE_BASE;
        /* the model's own ranges are endless_model_validate_f64's: only finiteness here, so
         * that a bad anchor or force limit is reported as a model fault */
        for (int k = 0; k < 3 && st == ENDLESS_OK; k++, at += 8) {
            st = get_f64_idx(c, at, -inf, inf, "cables", i, ".base", i, &o->model.base[i][k]);
        }
        at = entry + ENDLESS_IMAGE_CABLE_PLATFORM;
        for (int k = 0; k < 3 && st == ENDLESS_OK; k++, at += 8) {
            st = get_f64_idx(c, at, -inf, inf, "cables", i, ".platform", i,
                             &o->model.platform[i][k]);
        }
        at = entry + ENDLESS_IMAGE_CABLE_F_MIN;
        if (st == ENDLESS_OK) {
            st = get_f64_idx(c, at, -inf, inf, "cables", i, ".f_min", i, &o->model.f_min[i]);
        }
        at = entry + ENDLESS_IMAGE_CABLE_F_MAX;
        if (st == ENDLESS_OK) {
            st = get_f64_idx(c, at, -inf, inf, "cables", i, ".f_max", i, &o->model.f_max[i]);
        }
        endless_image_winch_t *w = &o->winch[i];
        static const char *const wname[5] = {".winch.drum_radius_m", ".winch.gear_ratio",
                                             ".winch.rated_torque_nm", ".winch.max_speed_mps",
                                             ".winch.max_accel_mps2"};
        static const double whi[5] = {10.0, 1e6, 1e6, 100.0, 1e4};
        double *wv[5] = {&w->drum_radius_m, &w->gear_ratio, &w->rated_torque_nm, &w->max_speed_mps,
                         &w->max_accel_mps2};
        static const uint32_t woff[5] = {
            ENDLESS_IMAGE_CABLE_DRUM_RADIUS, ENDLESS_IMAGE_CABLE_GEAR_RATIO,
            ENDLESS_IMAGE_CABLE_RATED_TORQUE, ENDLESS_IMAGE_CABLE_MAX_SPEED,
            ENDLESS_IMAGE_CABLE_MAX_ACCEL};
        for (int k = 0; k < 5 && st == ENDLESS_OK; k++) {
            at = entry + woff[k];
            st = get_f64_idx(c, at, 0.0, whi[k], "cables", i, wname[k], i, wv[k]);
            if (st == ENDLESS_OK && !(*wv[k] > 0.0)) {
                return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, wname[k], i, at);
            }
        }
        if (st != ENDLESS_OK) {
            return st;
        }
        at = entry + ENDLESS_IMAGE_CABLE_ENCODER;
        const uint32_t enc = rd_u32(c->buf + at);
        if (enc < 1u || enc > 0x7FFFFFFFu) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".winch.encoder_counts_per_rev",
                            i, at);
        }
        w->encoder_counts_per_rev = (int32_t)enc;
        w->bus = c->buf[entry + ENDLESS_IMAGE_CABLE_BUS];
        w->node = c->buf[entry + ENDLESS_IMAGE_CABLE_NODE];
        if (w->bus >= o->n_buses) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".winch.bus", i,
                            entry + ENDLESS_IMAGE_CABLE_BUS);
        }
        if (w->node < 1u || w->node > 127u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".winch.node", i,
                            entry + ENDLESS_IMAGE_CABLE_NODE);
        }
        for (int j = 0; j < i; j++) {
            if (o->winch[j].bus == w->bus && o->winch[j].node == w->node) {
                return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".winch.node (duplicate)", i,
                                entry + ENDLESS_IMAGE_CABLE_NODE);
            }
        }
        if (rd_u16(c->buf + entry + ENDLESS_IMAGE_CABLE_RESERVED) != 0u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".reserved", i,
                            entry + ENDLESS_IMAGE_CABLE_RESERVED);
        }
    }
    return st;
}

static endless_status_t read_buses(ctx_t *c, section_t s)
{
    endless_image_t *o = c->out;
    if (s.size != (uint32_t)o->n_buses * ENDLESS_IMAGE_BUS_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "section.buses", -1, s.offset);
    }
    for (int k = 0; k < o->n_buses; k++) {
        const uint32_t at = s.offset + (uint32_t)k * ENDLESS_IMAGE_BUS_SIZE;
        const uint8_t *p = c->buf + at;
        if (!good_name(p + ENDLESS_IMAGE_BUS_NAME, ENDLESS_IMAGE_BUS_NAME_LEN, 1)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", k, ".name", -1, at);
        }
        for (int j = 0; j < k; j++) {
            if (memcmp(o->buses[j].name, p + ENDLESS_IMAGE_BUS_NAME, ENDLESS_IMAGE_BUS_NAME_LEN) ==
                0) {
                return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", k, ".name (duplicate)", -1, at);
            }
        }
        memcpy(o->buses[k].name, p + ENDLESS_IMAGE_BUS_NAME, ENDLESS_IMAGE_BUS_NAME_LEN);
        const uint32_t rate = rd_u32(p + ENDLESS_IMAGE_BUS_BITRATE);
        if (rate < 1u || rate > 0x7FFFFFFFu) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", k, ".bitrate", -1,
                            at + ENDLESS_IMAGE_BUS_BITRATE);
        }
        o->buses[k].bitrate = rate;
        if (p[ENDLESS_IMAGE_BUS_FD] > 1u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", k, ".fd", -1,
                            at + ENDLESS_IMAGE_BUS_FD);
        }
        o->buses[k].fd = p[ENDLESS_IMAGE_BUS_FD];
        if (!zero_bytes(p + ENDLESS_IMAGE_BUS_RESERVED,
                        ENDLESS_IMAGE_BUS_SIZE - ENDLESS_IMAGE_BUS_RESERVED)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", k, ".reserved", -1,
                            at + ENDLESS_IMAGE_BUS_RESERVED);
        }
    }
    return ENDLESS_OK;
}

static endless_status_t read_control(ctx_t *c, section_t s)
{
    endless_image_control_t *k = &c->out->control;
    static const char *const name[5] = {"control.rate_hz", "control.max_cable_speed_mps",
                                        "control.tracking_tolerance_m",
                                        "control.heartbeat_timeout_ms", "control.bus_load_limit"};
    static const double hi[5] = {100000.0, 100.0, 10.0, 1e6, 1.0};
    static const uint32_t off[5] = {
        ENDLESS_IMAGE_CONTROL_RATE, ENDLESS_IMAGE_CONTROL_MAX_CABLE_SPEED,
        ENDLESS_IMAGE_CONTROL_TRACKING_TOL, ENDLESS_IMAGE_CONTROL_HEARTBEAT_TIMEOUT,
        ENDLESS_IMAGE_CONTROL_BUS_LOAD_LIMIT};
    double *v[5] = {&k->rate_hz, &k->max_cable_speed_mps, &k->tracking_tolerance_m,
                    &k->heartbeat_timeout_ms, &k->bus_load_limit};
    for (uint32_t j = 0; j < 5u; j++) {
        const uint32_t at = s.offset + off[j];
        endless_status_t st = get_f64(c, at, 0.0, hi[j], name[j], -1, v[j]);
        if (st != ENDLESS_OK) {
            return st;
        }
        if (!(*v[j] > 0.0)) {
            return fail_at(c, ENDLESS_IMAGE_E_FIELD, name[j], -1, at);
        }
    }
    return ENDLESS_OK;
}

#define IMG_PI 3.14159265358979323846
#define IMG_TWO_PI 6.28318530717958647692

static endless_status_t read_orientation(ctx_t *c, section_t s)
{
    endless_image_orientation_t *r = &c->out->orientation;
    static const char *const axis[3] = {"roll", "pitch", "yaw"};
    const uint8_t *p = c->buf + s.offset;
    double count = 1.0;
    for (int a = 0; a < 3; a++) {
        const uint32_t at_min = s.offset + ENDLESS_IMAGE_ORIENT_MIN + 8u * (uint32_t)a;
        const uint32_t at_max = s.offset + ENDLESS_IMAGE_ORIENT_MAX + 8u * (uint32_t)a;
        const uint32_t at_n = s.offset + ENDLESS_IMAGE_ORIENT_N + 2u * (uint32_t)a;
        const uint32_t at_ft = s.offset + ENDLESS_IMAGE_ORIENT_FULL_TURN + (uint32_t)a;
        endless_status_t st = get_f64_idx(c, at_min, -4.0 * IMG_PI, 4.0 * IMG_PI,
                                          "orientation.min_rad", a, "", -1, &r->min_rad[a]);
        if (st == ENDLESS_OK) {
            st = get_f64_idx(c, at_max, -4.0 * IMG_PI, 4.0 * IMG_PI, "orientation.max_rad", a, "",
                             -1, &r->max_rad[a]);
        }
        if (st != ENDLESS_OK) {
            return st;
        }
        r->n[a] = rd_u16(c->buf + at_n);
        r->full_turn[a] = c->buf[at_ft];
        if (r->n[a] < 1u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "orientation.n", a, "", -1, at_n);
        }
        if (r->full_turn[a] > 1u || (r->full_turn[a] == 1u &&
                                     !(fabs(r->max_rad[a] - r->min_rad[a] - IMG_TWO_PI) <= 1e-9))) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "orientation.full_turn", a, "", -1, at_ft);
        }
        if (!(r->max_rad[a] >= r->min_rad[a]) ||
            (r->n[a] == 1u && r->max_rad[a] != r->min_rad[a] && r->full_turn[a] == 0u)) {
            (void)axis;
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "orientation.max_rad", a, "", -1, at_max);
        }
        count *= (double)r->n[a];
    }
    if (count > 1e7) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "orientation.n (product > 1e7)", -1,
                       s.offset + ENDLESS_IMAGE_ORIENT_N);
    }
    if (!zero_bytes(p + ENDLESS_IMAGE_ORIENT_RESERVED,
                    ENDLESS_IMAGE_ORIENT_SIZE - ENDLESS_IMAGE_ORIENT_RESERVED)) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "orientation.reserved", -1,
                       s.offset + ENDLESS_IMAGE_ORIENT_RESERVED);
    }
    return ENDLESS_OK;
}

/* ---- maps ------------------------------------------------------------------------------ */

/* "map.ws" + ".nx" into dst (cap bytes); returns dst */
static const char *map_field(char *dst, size_t cap, const char *pfx, const char *suffix)
{
    size_t k = 0;
    for (const char *s = pfx; *s != '\0' && k + 1u < cap; s++) {
        dst[k++] = *s;
    }
    for (const char *s = suffix; *s != '\0' && k + 1u < cap; s++) {
        dst[k++] = *s;
    }
    dst[k] = '\0';
    return dst;
}

static endless_status_t read_map(ctx_t *c, section_t s, const char *pfx, endless_image_map_t *m)
{
    const uint8_t *p = c->buf + s.offset;
    const endless_image_t *o = c->out;
    char name[48];
#define MAPNAME(suffix) map_field(name, sizeof name, pfx, suffix)
    endless_status_t st = get_f64(c, s.offset + ENDLESS_IMAGE_MAP_CELL, 1e-4, 100.0,
                                  MAPNAME(".cell_m"), -1, &m->cell_m);
    if (st != ENDLESS_OK) {
        return st;
    }
    for (int a = 0; a < 3; a++) {
        st = get_f64(c, s.offset + ENDLESS_IMAGE_MAP_ORIGIN + 8u * (uint32_t)a,
                     -ENDLESS_MODEL_MAX_COORD_M - 100.0, ENDLESS_MODEL_MAX_COORD_M + 100.0,
                     MAPNAME(".origin_m"), -1, &m->origin_m[a]);
        if (st != ENDLESS_OK) {
            return st;
        }
    }
    m->nx = rd_u16(p + ENDLESS_IMAGE_MAP_NX);
    m->ny = rd_u16(p + ENDLESS_IMAGE_MAP_NY);
    m->nz = rd_u16(p + ENDLESS_IMAGE_MAP_NZ);
    if (rd_u16(p + ENDLESS_IMAGE_MAP_RESERVED_16) != 0u ||
        rd_u32(p + ENDLESS_IMAGE_MAP_RESERVED_32) != 0u) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, MAPNAME(".reserved"), -1,
                       s.offset + ENDLESS_IMAGE_MAP_RESERVED_16);
    }
    /* the grid of the host tools: floor(len / cell) cells per axis, centre of cell 0 at
     * min + cell / 2 (host/lib/src/workspace.cpp) */
    const uint16_t dims[3] = {m->nx, m->ny, m->nz};
    static const char *const dname[3] = {".nx", ".ny", ".nz"};
    static const uint32_t doff[3] = {ENDLESS_IMAGE_MAP_NX, ENDLESS_IMAGE_MAP_NY,
                                     ENDLESS_IMAGE_MAP_NZ};
    for (int a = 0; a < 3; a++) {
        const double len = o->frame_max_m[a] - o->frame_min_m[a];
        const double want = floor(len / m->cell_m + 1e-9);
        if (dims[a] < 1u || (double)dims[a] != want) {
            return fail_at(c, ENDLESS_IMAGE_E_MAP, MAPNAME(dname[a]), -1, s.offset + doff[a]);
        }
        const double centre = o->frame_min_m[a] + 0.5 * m->cell_m;
        if (!(fabs(m->origin_m[a] - centre) <= 1e-9 * (1.0 + fabs(centre)))) {
            return fail_at(c, ENDLESS_IMAGE_E_MAP, MAPNAME(".origin_m"), -1,
                           s.offset + ENDLESS_IMAGE_MAP_ORIGIN + 8u * (uint32_t)a);
        }
    }
    const double cells = (double)m->nx * (double)m->ny * (double)m->nz;
    if (cells > ENDLESS_IMAGE_MAX_CELLS) {
        return fail_at(c, ENDLESS_IMAGE_E_MAP, MAPNAME(".cells"), -1,
                       s.offset + ENDLESS_IMAGE_MAP_NX);
    }
    const uint32_t ncell = (uint32_t)m->nx * (uint32_t)m->ny * (uint32_t)m->nz;
    const uint32_t nbytes = rd_u32(p + ENDLESS_IMAGE_MAP_BYTES);
    if (nbytes != (ncell + 7u) / 8u) {
        return fail_at(c, ENDLESS_IMAGE_E_MAP, MAPNAME(".bytes"), -1,
                       s.offset + ENDLESS_IMAGE_MAP_BYTES);
    }
    if (s.size != ENDLESS_IMAGE_MAP_BITS + nbytes) {
        return fail_at(c, ENDLESS_IMAGE_E_MAP, MAPNAME(".bytes (section size)"), -1,
                       s.offset + ENDLESS_IMAGE_MAP_BYTES);
    }
    m->bits = p + ENDLESS_IMAGE_MAP_BITS;
    if (ncell % 8u != 0u && (m->bits[nbytes - 1u] >> (ncell % 8u)) != 0u) {
        return fail_at(c, ENDLESS_IMAGE_E_MAP, MAPNAME(".bits (padding)"), -1,
                       s.offset + ENDLESS_IMAGE_MAP_BITS + nbytes - 1u);
    }
#undef MAPNAME
    return ENDLESS_OK;
}

/* ---- 8 drives ---------------------------------------------------------------------------- */

static int pdo_object(uint16_t index)
{
    return index >= 0x1400u && index <= 0x1BFFu;
}

static endless_status_t read_drive(ctx_t *c, uint32_t entry, int i, endless_image_drive_t *d)
{
    const uint8_t *p = c->buf + entry;
    d->vendor_id = rd_u32(p + ENDLESS_IMAGE_DRIVE_VENDOR);
    d->product_code = rd_u32(p + ENDLESS_IMAGE_DRIVE_PRODUCT);
    d->revision = rd_u32(p + ENDLESS_IMAGE_DRIVE_REVISION);
    d->serial = rd_u32(p + ENDLESS_IMAGE_DRIVE_SERIAL);
    d->id_check = p[ENDLESS_IMAGE_DRIVE_ID_CHECK];
    const uint8_t idc = d->id_check;
    const uint8_t both = ENDLESS_IMAGE_ID_VENDOR | ENDLESS_IMAGE_ID_PRODUCT;
    if (idc > 15u || (idc != 0u && (idc & both) != both)) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".id_check", i,
                        entry + ENDLESS_IMAGE_DRIVE_ID_CHECK);
    }
    static const char *const idname[4] = {".vendor_id", ".product_code", ".revision", ".serial"};
    const uint32_t idv[4] = {d->vendor_id, d->product_code, d->revision, d->serial};
    for (uint32_t k = 0; k < 4u; k++) {
        if ((idc & (1u << k)) == 0u && idv[k] != 0u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, idname[k], i, entry + 4u * k);
        }
    }
    d->polarity = p[ENDLESS_IMAGE_DRIVE_POLARITY];
    if (d->polarity > 3u) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".polarity", i,
                        entry + ENDLESS_IMAGE_DRIVE_POLARITY);
    }
    d->rpdo_type = p[ENDLESS_IMAGE_DRIVE_RPDO_TYPE];
    d->tpdo_type = p[ENDLESS_IMAGE_DRIVE_TPDO_TYPE];
    if (d->rpdo_type > 240u) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".rpdo_transmission_type", i,
                        entry + ENDLESS_IMAGE_DRIVE_RPDO_TYPE);
    }
    if (d->tpdo_type > 240u) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".tpdo_transmission_type", i,
                        entry + ENDLESS_IMAGE_DRIVE_TPDO_TYPE);
    }
    d->n_sdo = p[ENDLESS_IMAGE_DRIVE_SDO_COUNT];
    if (d->n_sdo > ENDLESS_IMAGE_DRIVE_MAX_SDO) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".sdo_count", i,
                        entry + ENDLESS_IMAGE_DRIVE_SDO_COUNT);
    }
    if (!zero_bytes(p + ENDLESS_IMAGE_DRIVE_RESERVED_8, 3u) ||
        rd_u32(p + ENDLESS_IMAGE_DRIVE_RESERVED_32) != 0u) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".reserved", i,
                        entry + ENDLESS_IMAGE_DRIVE_RESERVED_8);
    }
    d->home_cnt = (int32_t)rd_u32(p + ENDLESS_IMAGE_DRIVE_HOME);
    if (d->home_cnt > (1 << 30) || d->home_cnt < -(1 << 30)) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".home_cnt", i,
                        entry + ENDLESS_IMAGE_DRIVE_HOME);
    }
    for (uint32_t k = 0; k < ENDLESS_IMAGE_DRIVE_MAX_SDO; k++) {
        const uint32_t at = entry + ENDLESS_IMAGE_DRIVE_SDO + k * ENDLESS_IMAGE_DRIVE_SDO_SIZE;
        endless_image_sdo_t *w = &d->sdo[k];
        w->index = rd_u16(c->buf + at);
        w->subindex = c->buf[at + 2u];
        w->size = c->buf[at + 3u];
        w->value = rd_u32(c->buf + at + 4u);
        if (k >= d->n_sdo) {
            if (!zero_bytes(c->buf + at, ENDLESS_IMAGE_DRIVE_SDO_SIZE)) {
                return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".sdo (unused entry)", i,
                                at);
            }
            continue;
        }
        if (w->index < 0x1000u || pdo_object(w->index)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".sdo.index", i, at);
        }
        if (w->size != 1u && w->size != 2u && w->size != 4u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".sdo.size", i, at + 3u);
        }
        if (w->size < 4u && (w->value >> (8u * w->size)) != 0u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "drives", i, ".sdo.value", i, at + 4u);
        }
    }
    return ENDLESS_OK;
}

static endless_status_t read_drives(ctx_t *c, section_t s)
{
    endless_image_t *o = c->out;
    if (s.offset == 0u) {
        return ENDLESS_OK; /* absent: the defaults */
    }
    if (s.size != ENDLESS_IMAGE_DRIVES_HDR_SIZE + (uint32_t)o->model.m * ENDLESS_IMAGE_DRIVE_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "section.drives", -1, s.offset);
    }
    for (int b = 0; b < ENDLESS_IMAGE_MAX_BUSES; b++) {
        const uint32_t at = s.offset + ENDLESS_IMAGE_DRIVES_FD_DATA_BITRATE + 4u * (uint32_t)b;
        const uint32_t r = rd_u32(c->buf + at);
        if (b >= o->n_buses) {
            if (r != 0u) {
                return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", b, ".fd_data_bitrate", -1, at);
            }
            continue;
        }
        if (r != 0u && (!o->buses[b].fd || r < o->buses[b].bitrate || r > 0x7FFFFFFFu)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "buses", b, ".fd_data_bitrate", -1, at);
        }
        o->buses[b].fd_data_bitrate = r;
    }
    if (!zero_bytes(c->buf + s.offset + ENDLESS_IMAGE_DRIVES_RESERVED,
                    ENDLESS_IMAGE_DRIVES_HDR_SIZE - ENDLESS_IMAGE_DRIVES_RESERVED)) {
        return fail_at(c, ENDLESS_IMAGE_E_FIELD, "drives.reserved", -1,
                       s.offset + ENDLESS_IMAGE_DRIVES_RESERVED);
    }
    for (int i = 0; i < o->model.m; i++) {
        const uint32_t entry =
            s.offset + ENDLESS_IMAGE_DRIVES_HDR_SIZE + (uint32_t)i * ENDLESS_IMAGE_DRIVE_SIZE;
        const endless_status_t st = read_drive(c, entry, i, &o->drive[i]);
        if (st != ENDLESS_OK) {
            return st;
        }
    }
    return ENDLESS_OK;
}

/* ---- 9 safety ----------------------------------------------------------------------------- */

static endless_status_t read_safety_entry(ctx_t *c, uint32_t entry, int i)
{
    endless_image_t *o = c->out;
    const uint8_t *p = c->buf + entry;
    endless_image_brake_t *b = &o->brake[i];
    b->mode = p[ENDLESS_IMAGE_SAFETY_BRAKE_MODE];
    b->engage_ms = rd_u16(p + ENDLESS_IMAGE_SAFETY_ENGAGE);
    b->release_ms = rd_u16(p + ENDLESS_IMAGE_SAFETY_RELEASE);
    if (b->mode > ENDLESS_IMAGE_BRAKE_OUTPUT) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "safety", i, ".brake_mode", i,
                        entry + ENDLESS_IMAGE_SAFETY_BRAKE_MODE);
    }
    /* a drive that manages its brake times it itself: a time there would be a dead value */
    const uint32_t tmax = b->mode == ENDLESS_IMAGE_BRAKE_DRIVE ? 0u : ENDLESS_IMAGE_BRAKE_MAX_MS;
    if (b->engage_ms > tmax) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "safety", i, ".engage_ms", i,
                        entry + ENDLESS_IMAGE_SAFETY_ENGAGE);
    }
    if (b->release_ms > tmax) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "safety", i, ".release_ms", i,
                        entry + ENDLESS_IMAGE_SAFETY_RELEASE);
    }
    if (rd_u16(p + ENDLESS_IMAGE_SAFETY_RESERVED) != 0u) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "safety", i, ".reserved", i,
                        entry + ENDLESS_IMAGE_SAFETY_RESERVED);
    }
    endless_image_force_monitor_t *fm = &o->force_monitor[i];
    fm->given = p[ENDLESS_IMAGE_SAFETY_FM_GIVEN];
    if (fm->given > 1u) {
        return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "safety", i, ".force_monitor_given", i,
                        entry + ENDLESS_IMAGE_SAFETY_FM_GIVEN);
    }
    const int given = fm->given != 0u;
    const double f_min = o->model.f_min[i], f_max = o->model.f_max[i];
    /* the control section is read before: one loop period is the shortest filter */
    const double period_ms = 1000.0 / o->control.rate_hz;
    endless_status_t st =
        get_f64_idx(c, entry + ENDLESS_IMAGE_SAFETY_SLACK, 0.0, given ? f_min : 0.0, "safety", i,
                    ".slack_margin_n", i, &fm->slack_margin_n);
    if (st == ENDLESS_OK) {
        st = get_f64_idx(c, entry + ENDLESS_IMAGE_SAFETY_OVERLOAD, 0.0, given ? f_max : 0.0,
                         "safety", i, ".overload_margin_n", i, &fm->overload_margin_n);
    }
    if (st == ENDLESS_OK) {
        st = get_f64_idx(c, entry + ENDLESS_IMAGE_SAFETY_FILTER, given ? period_ms : 0.0,
                         given ? ENDLESS_IMAGE_FM_MAX_FILTER_MS : 0.0, "safety", i, ".filter_ms", i,
                         &fm->filter_ms);
    }
    return st;
}

static endless_status_t read_safety(ctx_t *c, section_t s)
{
    if (s.offset == 0u) {
        return ENDLESS_OK; /* absent: the defaults */
    }
    if (s.size != (uint32_t)c->out->model.m * ENDLESS_IMAGE_SAFETY_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "section.safety", -1, s.offset);
    }
    for (int i = 0; i < c->out->model.m; i++) {
        const endless_status_t st =
            read_safety_entry(c, s.offset + (uint32_t)i * ENDLESS_IMAGE_SAFETY_SIZE, i);
        if (st != ENDLESS_OK) {
            return st;
        }
    }
    return ENDLESS_OK;
}

/* ---- 11 cable model ------------------------------------------------------------------------ */

static endless_status_t read_cable_model(ctx_t *c, section_t s)
{
    endless_image_t *o = c->out;
    if (s.offset == 0u) {
        return ENDLESS_OK; /* absent: straight, rigid cables (the model's pulley fields 0) */
    }
    if (s.size != (uint32_t)o->model.m * ENDLESS_IMAGE_CABLE_MODEL_SIZE) {
        return fail_at(c, ENDLESS_IMAGE_E_SECTION, "section.cable", -1, s.offset);
    }
    for (int i = 0; i < o->model.m; i++) {
        const uint32_t e = s.offset + (uint32_t)i * ENDLESS_IMAGE_CABLE_MODEL_SIZE;
        const uint8_t flag = c->buf[e + ENDLESS_IMAGE_CABLE_MODEL_PULLEY];
        if (flag > 1u) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".pulley (flag 0 or 1)", i,
                            e + ENDLESS_IMAGE_CABLE_MODEL_PULLEY);
        }
        if (!zero_bytes(c->buf + e + ENDLESS_IMAGE_CABLE_MODEL_RESERVED,
                        ENDLESS_IMAGE_CABLE_MODEL_AXIS - ENDLESS_IMAGE_CABLE_MODEL_RESERVED)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".cable_model.reserved", i,
                            e + ENDLESS_IMAGE_CABLE_MODEL_RESERVED);
        }
        double w[3], r = 0.0, ea = 0.0;
        endless_status_t st = ENDLESS_OK;
        for (int k = 0; k < 3 && st == ENDLESS_OK; k++) {
            st = get_f64_idx(c, e + ENDLESS_IMAGE_CABLE_MODEL_AXIS + 8u * (uint32_t)k, -1.01, 1.01,
                             "cables", i, ".pulley.axis", i, &w[k]);
        }
        if (st == ENDLESS_OK) {
            st = get_f64_idx(c, e + ENDLESS_IMAGE_CABLE_MODEL_RADIUS, 0.0, 1.0, "cables", i,
                             ".pulley.radius_m", i, &r);
        }
        if (st == ENDLESS_OK) {
            st = get_f64_idx(c, e + ENDLESS_IMAGE_CABLE_MODEL_EA, 0.0, 1e9, "cables", i, ".ea_n", i,
                             &ea);
        }
        if (st != ENDLESS_OK) {
            return st;
        }
        if (ea != 0.0 && ea < 1.0) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".ea_n (0 or [1, 1e9])", i,
                            e + ENDLESS_IMAGE_CABLE_MODEL_EA);
        }
        const double n2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        if (flag == 0u && (n2 != 0.0 || r != 0.0)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".pulley (0 with an axis)", i,
                            e + ENDLESS_IMAGE_CABLE_MODEL_AXIS);
        }
        /* the core's rule (endless_model_validate_f64): |w| = 1 within 1e-3 */
        if (flag == 1u && !(n2 >= 0.998 && n2 <= 1.002)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".pulley.axis (not unit)", i,
                            e + ENDLESS_IMAGE_CABLE_MODEL_AXIS);
        }
        if (flag == 1u && !(r >= 1e-3)) {
            return fail_idx(c, ENDLESS_IMAGE_E_FIELD, "cables", i, ".pulley.radius_m", i,
                            e + ENDLESS_IMAGE_CABLE_MODEL_RADIUS);
        }
        o->model.pulley[i] = flag;
        for (int k = 0; k < 3; k++) {
            o->model.pulley_axis[i][k] = w[k];
        }
        o->model.pulley_radius_m[i] = r;
        o->ea_n[i] = ea;
    }
    return ENDLESS_OK;
}

/* ---- parse ----------------------------------------------------------------------------- */

endless_status_t endless_image_parse(const uint8_t *buf, size_t len, endless_image_t *out,
                                     endless_image_fault_t *fault)
{
    if (fault != NULL) {
        memset(fault, 0, sizeof *fault);
        fault->cable = -1;
    }
    if (out == NULL || buf == NULL) {
        if (fault != NULL) {
            fault->reason = ENDLESS_IMAGE_E_ARG;
            fault->status = ENDLESS_E_ARG;
            copy_name(fault->field, sizeof fault->field, buf == NULL ? "buf" : "out");
        }
        if (out != NULL) {
            memset(out, 0, sizeof *out);
        }
        return ENDLESS_E_ARG;
    }
    ctx_t c = {buf, fault, out};
    memset(out, 0, sizeof *out);
    if (len < ENDLESS_IMAGE_HDR_SIZE) {
        return fail_at(&c, ENDLESS_IMAGE_E_TRUNCATED, "header", -1, (uint32_t)len);
    }
    if (memcmp(buf + ENDLESS_IMAGE_HDR_MAGIC, ENDLESS_IMAGE_MAGIC, ENDLESS_IMAGE_MAGIC_LEN) != 0) {
        return fail_at(&c, ENDLESS_IMAGE_E_MAGIC, "header.magic", -1, ENDLESS_IMAGE_HDR_MAGIC);
    }
    const uint32_t version = rd_u32(buf + ENDLESS_IMAGE_HDR_VERSION);
    if (version == 0u || version > ENDLESS_IMAGE_VERSION) {
        return fail_at(&c, ENDLESS_IMAGE_E_VERSION, "header.version", -1,
                       ENDLESS_IMAGE_HDR_VERSION);
    }
    const uint32_t total = rd_u32(buf + ENDLESS_IMAGE_HDR_TOTAL_SIZE);
    if ((size_t)total > len) {
        return fail_at(&c, ENDLESS_IMAGE_E_TRUNCATED, "header.total_size", -1,
                       ENDLESS_IMAGE_HDR_TOTAL_SIZE);
    }
    if ((size_t)total != len || total < ENDLESS_IMAGE_HDR_SIZE + ENDLESS_IMAGE_CRC_SIZE) {
        return fail_at(&c, ENDLESS_IMAGE_E_SIZE, "header.total_size", -1,
                       ENDLESS_IMAGE_HDR_TOTAL_SIZE);
    }
    const uint32_t crc = rd_u32(buf + total - ENDLESS_IMAGE_CRC_SIZE);
    if (endless_image_crc32(buf, total - ENDLESS_IMAGE_CRC_SIZE) != crc) {
        return fail_at(&c, ENDLESS_IMAGE_E_CRC, "crc32", -1, total - ENDLESS_IMAGE_CRC_SIZE);
    }
    section_t sec[ENDLESS_IMAGE_N_SECTIONS + 1u];
    endless_status_t st = read_sections(&c, total, version, sec);
    if (st == ENDLESS_OK) {
        st = read_robot(&c, sec[ENDLESS_IMAGE_SEC_ROBOT]);
    }
    if (st == ENDLESS_OK) {
        st = read_buses(&c, sec[ENDLESS_IMAGE_SEC_BUSES]);
    }
    if (st == ENDLESS_OK) {
        st = read_cables(&c, sec[ENDLESS_IMAGE_SEC_CABLES]);
    }
    if (st == ENDLESS_OK) {
        st = read_cable_model(&c, sec[ENDLESS_IMAGE_SEC_CABLE]);
    }
    if (st == ENDLESS_OK) {
        st = read_control(&c, sec[ENDLESS_IMAGE_SEC_CONTROL]);
    }
    if (st == ENDLESS_OK) {
        st = read_orientation(&c, sec[ENDLESS_IMAGE_SEC_ORIENT]);
    }
    if (st == ENDLESS_OK) {
        endless_model_fault_t mf;
        const endless_status_t ms = endless_model_validate_f64(&out->model, &mf);
        if (ms != ENDLESS_OK) {
            const char *what = endless_model_field_str(mf.field);
            char name[48];
            if (mf.cable >= 0) {
                const char *pre = "cables";
                put_index(name, sizeof name, pre, mf.cable, "");
                size_t n = strlen(name);
                if (n + 2u < sizeof name) {
                    name[n++] = ' ';
                    copy_name(name + n, sizeof name - n, what);
                }
            } else {
                copy_name(name, sizeof name, what);
            }
            const uint32_t at = mf.cable >= 0 ? sec[ENDLESS_IMAGE_SEC_CABLES].offset +
                                                    (uint32_t)mf.cable * ENDLESS_IMAGE_CABLE_SIZE
                                              : sec[ENDLESS_IMAGE_SEC_ROBOT].offset +
                                                    ENDLESS_IMAGE_ROBOT_CABLE_COUNT;
            (void)fail_at(&c, ENDLESS_IMAGE_E_MODEL, name, mf.cable, at);
            if (fault != NULL) {
                fault->status = ms;
            }
            return ms;
        }
    }
    if (st == ENDLESS_OK) {
        st = read_map(&c, sec[ENDLESS_IMAGE_SEC_WS_MAP], "map.ws", &out->workspace);
    }
    if (st == ENDLESS_OK) {
        st = read_map(&c, sec[ENDLESS_IMAGE_SEC_IF_MAP], "map.if", &out->interference);
    }
    if (st == ENDLESS_OK && sec[ENDLESS_IMAGE_SEC_CERT_MAP].offset != 0u) {
        st = read_map(&c, sec[ENDLESS_IMAGE_SEC_CERT_MAP], "map.cert", &out->certified);
        if (st == ENDLESS_OK && out->certified.cell_m != out->workspace.cell_m) {
            st = fail_at(&c, ENDLESS_IMAGE_E_MAP, "map.cert.cell_m (not the workspace map's)", -1,
                         sec[ENDLESS_IMAGE_SEC_CERT_MAP].offset + ENDLESS_IMAGE_MAP_CELL);
        }
    }
    if (st == ENDLESS_OK) {
        st = read_drives(&c, sec[ENDLESS_IMAGE_SEC_DRIVES]);
    }
    if (st == ENDLESS_OK) {
        st = read_safety(&c, sec[ENDLESS_IMAGE_SEC_SAFETY]);
    }
    if (st == ENDLESS_OK) {
        out->version = version;
    }
    return st;
}

/* ---- writer ---------------------------------------------------------------------------- */

static void wr_u16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
}

static void wr_u32(uint8_t *p, uint32_t v)
{
    for (uint32_t k = 0; k < 4u; k++) {
        p[k] = (uint8_t)((v >> (8u * k)) & 0xFFu);
    }
}

static void wr_f64(uint8_t *p, double d)
{
    uint64_t u;
    memcpy(&u, &d, sizeof u);
    for (uint32_t k = 0; k < 8u; k++) {
        p[k] = (uint8_t)((u >> (8u * k)) & 0xFFu);
    }
}

static void wr_f64s(uint8_t *p, const double *v, uint32_t n)
{
    for (uint32_t k = 0; k < n; k++) {
        wr_f64(p + 8u * k, v[k]);
    }
}

/* the name up to its NUL (at most cap bytes); the rest of the field stays zero */
static void wr_name(uint8_t *p, const char *name, size_t cap)
{
    for (size_t k = 0; k < cap && name[k] != '\0'; k++) {
        p[k] = (uint8_t)name[k];
    }
}

static uint64_t align_up(uint64_t n)
{
    return (n + (ENDLESS_IMAGE_ALIGN - 1u)) / ENDLESS_IMAGE_ALIGN * ENDLESS_IMAGE_ALIGN;
}

static endless_status_t write_fault(endless_image_fault_t *fault, endless_image_error_t reason,
                                    endless_status_t status, const char *field)
{
    if (fault != NULL) {
        memset(fault, 0, sizeof *fault);
        fault->reason = reason;
        fault->status = status;
        copy_name(fault->field, sizeof fault->field, field);
        fault->cable = -1;
    }
    return status;
}

/* Section 9 is written only when a cable's brake or force monitor is not the default, so
 * that the images of robots without them stay as they were. */
static int write_has_safety(const endless_image_t *img)
{
    for (uint32_t i = 0; i < img->model.m && i < ENDLESS_MAX_CABLES; i++) {
        const endless_image_brake_t *b = &img->brake[i];
        const endless_image_force_monitor_t *fm = &img->force_monitor[i];
        if (b->mode != 0u || b->engage_ms != 0u || b->release_ms != 0u || fm->given != 0u ||
            fm->slack_margin_n != 0.0 || fm->overload_margin_n != 0.0 || fm->filter_ms != 0.0) {
            return 1;
        }
    }
    return 0;
}

/* Whether img needs section 11: a cable with a pulley or an EA (m as the writer checks it). */
static int has_cable_model(const endless_image_t *img)
{
    for (uint32_t i = 0; i < img->model.m && i < ENDLESS_MAX_CABLES; i++) {
        if (img->model.pulley[i] != 0u || img->ea_n[i] != 0.0) {
            return 1;
        }
    }
    return 0;
}

/* The sections the writer writes: the required ones and the optional ones img carries. */
static uint32_t write_section_count(const endless_image_t *img)
{
    /* the required ones, the drives (always written), safety, the certified map and the cable
     * model when the image has them */
    return ENDLESS_IMAGE_N_REQUIRED + 1u + (uint32_t)write_has_safety(img) +
           (img->certified.bits != NULL ? 1u : 0u) + (has_cable_model(img) ? 1u : 0u);
}

/* Section offsets (index = id, 0 for an absent optional one) and the total size, in id order
 * as `endless pack` writes. */
static endless_status_t write_layout(const endless_image_t *img, uint64_t at[], uint64_t size[],
                                     uint64_t *total, endless_image_fault_t *fault)
{
    if (img->model.m < ENDLESS_MIN_CABLES || img->model.m > ENDLESS_MAX_CABLES) {
        return write_fault(fault, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "robot.cable_count");
    }
    if (img->n_buses < 1u || img->n_buses > ENDLESS_IMAGE_MAX_BUSES) {
        return write_fault(fault, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "robot.bus_count");
    }
    const endless_image_map_t *ws = &img->workspace, *fr = &img->interference;
    const double cells = (double)ws->nx * (double)ws->ny * (double)ws->nz;
    if (ws->nx < 1u || ws->ny < 1u || ws->nz < 1u || cells > ENDLESS_IMAGE_MAX_CELLS) {
        return write_fault(fault, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.ws.cells");
    }
    if (fr->nx != ws->nx || fr->ny != ws->ny || fr->nz != ws->nz) {
        return write_fault(fault, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE,
                           "map.if.cells (grids differ)");
    }
    const endless_image_map_t *ce = &img->certified;
    if (ce->bits != NULL &&
        (ce->nx != ws->nx || ce->ny != ws->ny || ce->nz != ws->nz || ce->cell_m != ws->cell_m)) {
        return write_fault(fault, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE,
                           "map.cert.cells (grids differ)");
    }
    const uint64_t map_bytes = ((uint64_t)ws->nx * ws->ny * ws->nz + 7u) / 8u;
    size[0] = 0u;
    size[ENDLESS_IMAGE_SEC_ROBOT] = ENDLESS_IMAGE_ROBOT_SIZE;
    size[ENDLESS_IMAGE_SEC_CABLES] = (uint64_t)img->model.m * ENDLESS_IMAGE_CABLE_SIZE;
    size[ENDLESS_IMAGE_SEC_BUSES] = (uint64_t)img->n_buses * ENDLESS_IMAGE_BUS_SIZE;
    size[ENDLESS_IMAGE_SEC_CONTROL] = ENDLESS_IMAGE_CONTROL_SIZE;
    size[ENDLESS_IMAGE_SEC_ORIENT] = ENDLESS_IMAGE_ORIENT_SIZE;
    size[ENDLESS_IMAGE_SEC_WS_MAP] = ENDLESS_IMAGE_MAP_BITS + map_bytes;
    size[ENDLESS_IMAGE_SEC_IF_MAP] = ENDLESS_IMAGE_MAP_BITS + map_bytes;
    for (uint32_t id = ENDLESS_IMAGE_N_REQUIRED + 1u; id <= ENDLESS_IMAGE_N_SECTIONS; id++) {
        size[id] = 0u;
    }
    size[ENDLESS_IMAGE_SEC_DRIVES] =
        ENDLESS_IMAGE_DRIVES_HDR_SIZE + (uint64_t)img->model.m * ENDLESS_IMAGE_DRIVE_SIZE;
    if (write_has_safety(img)) {
        size[ENDLESS_IMAGE_SEC_SAFETY] = (uint64_t)img->model.m * ENDLESS_IMAGE_SAFETY_SIZE;
    }
    if (ce->bits != NULL) {
        size[ENDLESS_IMAGE_SEC_CERT_MAP] = ENDLESS_IMAGE_MAP_BITS + map_bytes;
    }
    if (has_cable_model(img)) {
        size[ENDLESS_IMAGE_SEC_CABLE] = (uint64_t)img->model.m * ENDLESS_IMAGE_CABLE_MODEL_SIZE;
    }
    uint64_t end =
        ENDLESS_IMAGE_HDR_SIZE + (uint64_t)write_section_count(img) * ENDLESS_IMAGE_SEC_ENTRY_SIZE;
    at[0] = 0u;
    for (uint32_t id = 1; id <= ENDLESS_IMAGE_N_SECTIONS; id++) {
        at[id] = 0u;
        if (size[id] == 0u) {
            continue; /* an optional section the image does not carry */
        }
        at[id] = align_up(end);
        end = at[id] + size[id];
    }
    *total = align_up(end) + ENDLESS_IMAGE_CRC_SIZE;
    /* at most 2 maps of 250 MB: far below the u32 total_size, kept as a check */
    if (*total > 0xFFFFFFFFu) {
        return write_fault(fault, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.ws.cells");
    }
    return ENDLESS_OK;
}

endless_status_t endless_image_write_size(const endless_image_t *img, size_t *size)
{
    if (img == NULL || size == NULL) {
        if (size != NULL) {
            *size = 0;
        }
        return ENDLESS_E_ARG;
    }
    uint64_t at[ENDLESS_IMAGE_N_SECTIONS + 1u], sz[ENDLESS_IMAGE_N_SECTIONS + 1u], total = 0;
    const endless_status_t st = write_layout(img, at, sz, &total, NULL);
    *size = st == ENDLESS_OK ? (size_t)total : 0u;
    return st;
}

static void write_map(uint8_t *p, const endless_image_map_t *m)
{
    const uint32_t n = (uint32_t)m->nx * m->ny * m->nz;
    const uint32_t nbytes = (uint32_t)((n + 7ull) / 8u);
    wr_f64s(p + ENDLESS_IMAGE_MAP_ORIGIN, m->origin_m, 3u);
    wr_f64(p + ENDLESS_IMAGE_MAP_CELL, m->cell_m);
    wr_u16(p + ENDLESS_IMAGE_MAP_NX, m->nx);
    wr_u16(p + ENDLESS_IMAGE_MAP_NY, m->ny);
    wr_u16(p + ENDLESS_IMAGE_MAP_NZ, m->nz);
    wr_u32(p + ENDLESS_IMAGE_MAP_BYTES, nbytes);
    memcpy(p + ENDLESS_IMAGE_MAP_BITS, m->bits, nbytes);
}

static void write_drives(const endless_image_t *img, uint8_t *p)
{
    for (uint32_t b = 0; b < img->n_buses; b++) {
        wr_u32(p + ENDLESS_IMAGE_DRIVES_FD_DATA_BITRATE + 4u * b, img->buses[b].fd_data_bitrate);
    }
    for (uint32_t i = 0; i < img->model.m; i++) {
        const endless_image_drive_t *d = &img->drive[i];
        uint8_t *e = p + ENDLESS_IMAGE_DRIVES_HDR_SIZE + i * ENDLESS_IMAGE_DRIVE_SIZE;
        wr_u32(e + ENDLESS_IMAGE_DRIVE_VENDOR, d->vendor_id);
        wr_u32(e + ENDLESS_IMAGE_DRIVE_PRODUCT, d->product_code);
        wr_u32(e + ENDLESS_IMAGE_DRIVE_REVISION, d->revision);
        wr_u32(e + ENDLESS_IMAGE_DRIVE_SERIAL, d->serial);
        e[ENDLESS_IMAGE_DRIVE_ID_CHECK] = d->id_check;
        e[ENDLESS_IMAGE_DRIVE_POLARITY] = d->polarity;
        e[ENDLESS_IMAGE_DRIVE_RPDO_TYPE] = d->rpdo_type;
        e[ENDLESS_IMAGE_DRIVE_TPDO_TYPE] = d->tpdo_type;
        e[ENDLESS_IMAGE_DRIVE_SDO_COUNT] = d->n_sdo;
        wr_u32(e + ENDLESS_IMAGE_DRIVE_HOME, (uint32_t)d->home_cnt);
        for (uint32_t k = 0; k < d->n_sdo && k < ENDLESS_IMAGE_DRIVE_MAX_SDO; k++) {
            uint8_t *w = e + ENDLESS_IMAGE_DRIVE_SDO + k * ENDLESS_IMAGE_DRIVE_SDO_SIZE;
            wr_u16(w, d->sdo[k].index);
            w[2] = d->sdo[k].subindex;
            w[3] = d->sdo[k].size;
            wr_u32(w + 4u, d->sdo[k].value);
        }
    }
}

static void write_safety(const endless_image_t *img, uint8_t *p)
{
    for (uint32_t i = 0; i < img->model.m; i++) {
        uint8_t *e = p + i * ENDLESS_IMAGE_SAFETY_SIZE;
        const endless_image_brake_t *b = &img->brake[i];
        const endless_image_force_monitor_t *fm = &img->force_monitor[i];
        e[ENDLESS_IMAGE_SAFETY_BRAKE_MODE] = b->mode;
        e[ENDLESS_IMAGE_SAFETY_FM_GIVEN] = fm->given;
        wr_u16(e + ENDLESS_IMAGE_SAFETY_ENGAGE, b->engage_ms);
        wr_u16(e + ENDLESS_IMAGE_SAFETY_RELEASE, b->release_ms);
        wr_f64(e + ENDLESS_IMAGE_SAFETY_SLACK, fm->slack_margin_n);
        wr_f64(e + ENDLESS_IMAGE_SAFETY_OVERLOAD, fm->overload_margin_n);
        wr_f64(e + ENDLESS_IMAGE_SAFETY_FILTER, fm->filter_ms);
    }
}

static void write_sections(const endless_image_t *img, uint8_t *buf, const uint64_t at[])
{
    uint8_t *p = buf + at[ENDLESS_IMAGE_SEC_ROBOT];
    wr_name(p + ENDLESS_IMAGE_ROBOT_NAME, img->robot_name, ENDLESS_IMAGE_NAME_LEN);
    p[ENDLESS_IMAGE_ROBOT_CABLE_COUNT] = img->model.m;
    p[ENDLESS_IMAGE_ROBOT_BUS_COUNT] = img->n_buses;
    wr_f64(p + ENDLESS_IMAGE_ROBOT_MASS, img->platform_mass_kg);
    wr_f64s(p + ENDLESS_IMAGE_ROBOT_COM, img->platform_com_m, 3u);
    wr_f64s(p + ENDLESS_IMAGE_ROBOT_WRENCH, img->wrench, 6u);
    wr_f64s(p + ENDLESS_IMAGE_ROBOT_FRAME_MIN, img->frame_min_m, 3u);
    wr_f64s(p + ENDLESS_IMAGE_ROBOT_FRAME_MAX, img->frame_max_m, 3u);
    wr_f64(p + ENDLESS_IMAGE_ROBOT_CABLE_DIAMETER, img->cable_diameter_m);

    for (uint32_t i = 0; i < img->model.m; i++) {
        const endless_image_winch_t *w = &img->winch[i];
        p = buf + at[ENDLESS_IMAGE_SEC_CABLES] + i * ENDLESS_IMAGE_CABLE_SIZE;
        wr_f64s(p + ENDLESS_IMAGE_CABLE_BASE, img->model.base[i], 3u);
        wr_f64s(p + ENDLESS_IMAGE_CABLE_PLATFORM, img->model.platform[i], 3u);
        wr_f64(p + ENDLESS_IMAGE_CABLE_F_MIN, img->model.f_min[i]);
        wr_f64(p + ENDLESS_IMAGE_CABLE_F_MAX, img->model.f_max[i]);
        wr_f64(p + ENDLESS_IMAGE_CABLE_DRUM_RADIUS, w->drum_radius_m);
        wr_f64(p + ENDLESS_IMAGE_CABLE_GEAR_RATIO, w->gear_ratio);
        wr_f64(p + ENDLESS_IMAGE_CABLE_RATED_TORQUE, w->rated_torque_nm);
        wr_f64(p + ENDLESS_IMAGE_CABLE_MAX_SPEED, w->max_speed_mps);
        wr_f64(p + ENDLESS_IMAGE_CABLE_MAX_ACCEL, w->max_accel_mps2);
        wr_u32(p + ENDLESS_IMAGE_CABLE_ENCODER, (uint32_t)w->encoder_counts_per_rev);
        p[ENDLESS_IMAGE_CABLE_BUS] = w->bus;
        p[ENDLESS_IMAGE_CABLE_NODE] = w->node;
    }

    for (uint32_t k = 0; k < img->n_buses; k++) {
        const endless_image_bus_t *b = &img->buses[k];
        p = buf + at[ENDLESS_IMAGE_SEC_BUSES] + k * ENDLESS_IMAGE_BUS_SIZE;
        wr_name(p + ENDLESS_IMAGE_BUS_NAME, b->name, ENDLESS_IMAGE_BUS_NAME_LEN);
        wr_u32(p + ENDLESS_IMAGE_BUS_BITRATE, b->bitrate);
        p[ENDLESS_IMAGE_BUS_FD] = b->fd;
    }

    const endless_image_control_t *k = &img->control;
    p = buf + at[ENDLESS_IMAGE_SEC_CONTROL];
    wr_f64(p + ENDLESS_IMAGE_CONTROL_RATE, k->rate_hz);
    wr_f64(p + ENDLESS_IMAGE_CONTROL_MAX_CABLE_SPEED, k->max_cable_speed_mps);
    wr_f64(p + ENDLESS_IMAGE_CONTROL_TRACKING_TOL, k->tracking_tolerance_m);
    wr_f64(p + ENDLESS_IMAGE_CONTROL_HEARTBEAT_TIMEOUT, k->heartbeat_timeout_ms);
    wr_f64(p + ENDLESS_IMAGE_CONTROL_BUS_LOAD_LIMIT, k->bus_load_limit);

    const endless_image_orientation_t *r = &img->orientation;
    p = buf + at[ENDLESS_IMAGE_SEC_ORIENT];
    wr_f64s(p + ENDLESS_IMAGE_ORIENT_MIN, r->min_rad, 3u);
    wr_f64s(p + ENDLESS_IMAGE_ORIENT_MAX, r->max_rad, 3u);
    for (uint32_t a = 0; a < 3u; a++) {
        wr_u16(p + ENDLESS_IMAGE_ORIENT_N + 2u * a, r->n[a]);
        p[ENDLESS_IMAGE_ORIENT_FULL_TURN + a] = r->full_turn[a];
    }

    write_map(buf + at[ENDLESS_IMAGE_SEC_WS_MAP], &img->workspace);
    write_map(buf + at[ENDLESS_IMAGE_SEC_IF_MAP], &img->interference);
    write_drives(img, buf + at[ENDLESS_IMAGE_SEC_DRIVES]);
    if (at[ENDLESS_IMAGE_SEC_SAFETY] != 0u) {
        write_safety(img, buf + at[ENDLESS_IMAGE_SEC_SAFETY]);
    }
    if (img->certified.bits != NULL) {
        write_map(buf + at[ENDLESS_IMAGE_SEC_CERT_MAP], &img->certified);
    }
    if (at[ENDLESS_IMAGE_SEC_CABLE] != 0u) {
        for (uint32_t i = 0; i < img->model.m; i++) {
            p = buf + at[ENDLESS_IMAGE_SEC_CABLE] + i * ENDLESS_IMAGE_CABLE_MODEL_SIZE;
            p[ENDLESS_IMAGE_CABLE_MODEL_PULLEY] = img->model.pulley[i];
            wr_f64s(p + ENDLESS_IMAGE_CABLE_MODEL_AXIS, img->model.pulley_axis[i], 3u);
            wr_f64(p + ENDLESS_IMAGE_CABLE_MODEL_RADIUS, img->model.pulley_radius_m[i]);
            wr_f64(p + ENDLESS_IMAGE_CABLE_MODEL_EA, img->ea_n[i]);
        }
    }
}

endless_status_t endless_image_write(const endless_image_t *img, uint8_t *buf, size_t cap,
                                     size_t *len, endless_image_fault_t *fault)
{
    if (len != NULL) {
        *len = 0;
    }
    if (img == NULL || buf == NULL || len == NULL) {
        return write_fault(fault, ENDLESS_IMAGE_E_ARG, ENDLESS_E_ARG,
                           img == NULL   ? "img"
                           : buf == NULL ? "buf"
                                         : "len");
    }
    if (img->workspace.bits == NULL || img->interference.bits == NULL) {
        return write_fault(fault, ENDLESS_IMAGE_E_ARG, ENDLESS_E_ARG,
                           img->workspace.bits == NULL ? "map.ws.bits" : "map.if.bits");
    }
    uint64_t at[ENDLESS_IMAGE_N_SECTIONS + 1u], sz[ENDLESS_IMAGE_N_SECTIONS + 1u], total = 0;
    endless_status_t st = write_layout(img, at, sz, &total, fault);
    if (st != ENDLESS_OK) {
        return st;
    }
    if ((uint64_t)cap < total) {
        *len = (size_t)total;
        return write_fault(fault, ENDLESS_IMAGE_E_TRUNCATED, ENDLESS_E_OVERFLOW, "cap");
    }
    const uint32_t size = (uint32_t)total;
    memset(buf, 0, size);
    memcpy(buf + ENDLESS_IMAGE_HDR_MAGIC, ENDLESS_IMAGE_MAGIC, ENDLESS_IMAGE_MAGIC_LEN);
    wr_u32(buf + ENDLESS_IMAGE_HDR_VERSION, ENDLESS_IMAGE_VERSION);
    wr_u32(buf + ENDLESS_IMAGE_HDR_TOTAL_SIZE, size);
    wr_u32(buf + ENDLESS_IMAGE_HDR_SECTION_COUNT, write_section_count(img));
    uint32_t entry = 0;
    for (uint32_t id = 1; id <= ENDLESS_IMAGE_N_SECTIONS; id++) {
        if (sz[id] == 0u) {
            continue;
        }
        uint8_t *e = buf + ENDLESS_IMAGE_HDR_SIZE + entry * ENDLESS_IMAGE_SEC_ENTRY_SIZE;
        entry++;
        wr_u32(e + ENDLESS_IMAGE_SEC_ID, id);
        wr_u32(e + ENDLESS_IMAGE_SEC_OFFSET, (uint32_t)at[id]);
        wr_u32(e + ENDLESS_IMAGE_SEC_SIZE, (uint32_t)sz[id]);
    }
    write_sections(img, buf, at);
    wr_u32(buf + size - ENDLESS_IMAGE_CRC_SIZE,
           endless_image_crc32(buf, size - ENDLESS_IMAGE_CRC_SIZE));

    /* what the firmware would refuse is never handed out */
    endless_image_t check;
    st = endless_image_parse(buf, size, &check, fault);
    if (st != ENDLESS_OK) {
        memset(buf, 0, size);
        return st;
    }
    *len = size;
    return ENDLESS_OK;
}

endless_status_t endless_image_bits_from_cells(const uint8_t *cells, size_t n, uint8_t *bits,
                                               size_t cap)
{
    if ((cells == NULL || bits == NULL) && n > 0u) {
        return ENDLESS_E_ARG;
    }
    const size_t nbytes = n / 8u + (n % 8u != 0u ? 1u : 0u);
    if (cap < nbytes) {
        return ENDLESS_E_OVERFLOW;
    }
    if (nbytes > 0u) {
        memset(bits, 0, nbytes);
    }
    for (size_t b = 0; b < n; b++) {
        if (cells[b] != 0u) {
            bits[b / 8u] = (uint8_t)(bits[b / 8u] | (1u << (b % 8u)));
        }
    }
    return ENDLESS_OK;
}

/* ---- queries --------------------------------------------------------------------------- */

int endless_image_map_bit(const endless_image_map_t *map, uint32_t i, uint32_t j, uint32_t k)
{
    if (map == NULL || map->bits == NULL || i >= map->nx || j >= map->ny || k >= map->nz) {
        return 0;
    }
    const uint32_t b = i + (uint32_t)map->nx * (j + (uint32_t)map->ny * k);
    return (map->bits[b / 8u] >> (b % 8u)) & 1;
}

/* The lower corner (lo) of the 2x2x2 cell-centre neighbourhood of p, and whether p is in
 * the hull of the centres; lo[a] + 1 may equal n[a] only when n[a] == 1. */
static int neighbourhood(const endless_image_map_t *m, const double p[3], uint32_t lo[3],
                         uint32_t hi[3])
{
    const uint16_t n[3] = {m->nx, m->ny, m->nz};
    for (int a = 0; a < 3; a++) {
        const double u = (p[a] - m->origin_m[a]) / m->cell_m;
        const double top = (double)(n[a] - 1u);
        if (!(u >= 0.0 && u <= top)) {
            return 0;
        }
        uint32_t i = (uint32_t)u; /* u in [0, 65534]: the cast is exact floor */
        if (i + 1u > (uint32_t)(n[a] - 1u)) {
            i = n[a] >= 2u ? (uint32_t)(n[a] - 2u) : 0u;
        }
        lo[a] = i;
        hi[a] = n[a] >= 2u ? i + 1u : i;
    }
    return 1;
}

static int all_set(const endless_image_map_t *m, const uint32_t lo[3], const uint32_t hi[3])
{
    for (uint32_t k = lo[2]; k <= hi[2]; k++) {
        for (uint32_t j = lo[1]; j <= hi[1]; j++) {
            for (uint32_t i = lo[0]; i <= hi[0]; i++) {
                if (!endless_image_map_bit(m, i, j, k)) {
                    return 0;
                }
            }
        }
    }
    return 1;
}

endless_status_t endless_image_check_position(const endless_image_t *img, const double p_m[3],
                                              endless_image_pos_t *verdict)
{
    if (img == NULL || p_m == NULL || verdict == NULL || img->workspace.bits == NULL ||
        img->interference.bits == NULL) {
        if (verdict != NULL) {
            *verdict = ENDLESS_IMAGE_POS_OUTSIDE_FRAME;
        }
        return ENDLESS_E_ARG;
    }
    *verdict = ENDLESS_IMAGE_POS_OUTSIDE_FRAME;
    if (!isfinite(p_m[0]) || !isfinite(p_m[1]) || !isfinite(p_m[2])) {
        return ENDLESS_E_NONFINITE;
    }
    uint32_t lo[3], hi[3];
    if (!neighbourhood(&img->workspace, p_m, lo, hi)) {
        return ENDLESS_OK;
    }
    if (!all_set(&img->workspace, lo, hi)) {
        *verdict = ENDLESS_IMAGE_POS_NOT_WORKSPACE;
    } else if (!all_set(&img->interference, lo, hi)) {
        *verdict = ENDLESS_IMAGE_POS_INTERFERENCE;
    } else if (img->certified.bits != NULL && !all_set(&img->certified, lo, hi)) {
        *verdict = ENDLESS_IMAGE_POS_NOT_CERTIFIED;
    } else {
        *verdict = ENDLESS_IMAGE_POS_OK;
    }
    return ENDLESS_OK;
}

endless_status_t endless_image_check_path(const endless_image_t *img, const double (*p_m)[3],
                                          size_t n, size_t *first_bad, endless_image_pos_t *verdict)
{
    if (img == NULL || (p_m == NULL && n > 0u) || first_bad == NULL || verdict == NULL) {
        if (first_bad != NULL) {
            *first_bad = 0;
        }
        if (verdict != NULL) {
            *verdict = ENDLESS_IMAGE_POS_OUTSIDE_FRAME;
        }
        return ENDLESS_E_ARG;
    }
    for (size_t i = 0; i < n; i++) {
        const endless_status_t st = endless_image_check_position(img, p_m[i], verdict);
        if (st != ENDLESS_OK || *verdict != ENDLESS_IMAGE_POS_OK) {
            *first_bad = i;
            return st;
        }
    }
    *first_bad = n;
    *verdict = ENDLESS_IMAGE_POS_OK;
    return ENDLESS_OK;
}

endless_status_t endless_image_orientation_at(const endless_image_orientation_t *set,
                                              uint32_t index, double rpy_rad[3])
{
    if (set == NULL || rpy_rad == NULL) {
        return ENDLESS_E_ARG;
    }
    const uint32_t total = (uint32_t)set->n[0] * set->n[1] * set->n[2];
    if (set->n[0] < 1u || set->n[1] < 1u || set->n[2] < 1u || index >= total) {
        return ENDLESS_E_RANGE;
    }
    /* roll slowest, yaw fastest (the host's range:... order) */
    const uint32_t idx[3] = {index / ((uint32_t)set->n[1] * set->n[2]),
                             (index / set->n[2]) % set->n[1], index % set->n[2]};
    for (int a = 0; a < 3; a++) {
        const double lo = set->min_rad[a], span = set->max_rad[a] - set->min_rad[a];
        if (set->n[a] == 1u) {
            rpy_rad[a] = lo;
        } else if (set->full_turn[a] != 0u) {
            rpy_rad[a] = lo + span * (double)idx[a] / (double)set->n[a];
        } else {
            rpy_rad[a] = lo + span * (double)idx[a] / (double)(set->n[a] - 1u);
        }
    }
    return ENDLESS_OK;
}
