/* Robot image parser and writer (common/src/image.c, docs/robot-image.md) on a small golden
 * image made by `endless pack` (tests/data/image/regen.sh): round trip of the fields, every
 * truncation, every single-bit flip, each corruption with its own reason, and the map queries;
 * the writer against the golden images of tests/data/image/golden (written by the C++ writer
 * it replaced), read back by the parser, and its refusals. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "endless/image.h"

extern const uint8_t endless_test_image[];
extern const size_t endless_test_image_size;

enum { SEC_ROBOT = 1, SEC_CABLES, SEC_BUSES, SEC_CONTROL, SEC_ORIENT, SEC_WS_MAP, SEC_IF_MAP };

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void wr32(uint8_t *p, uint32_t v)
{
    for (int k = 0; k < 4; k++) {
        p[k] = (uint8_t)(v >> (8 * k));
    }
}

static void wr64(uint8_t *p, double d)
{
    uint64_t u;
    memcpy(&u, &d, sizeof u);
    for (int k = 0; k < 8; k++) {
        p[k] = (uint8_t)(u >> (8 * k));
    }
}

/* a heap copy of exactly len bytes, so that ASan sees any read past the end */
static uint8_t *copy_image(size_t len)
{
    uint8_t *b = malloc(len == 0 ? 1 : len);
    assert_non_null(b);
    memcpy(b, endless_test_image, len < endless_test_image_size ? len : endless_test_image_size);
    return b;
}

static uint32_t sec_offset(const uint8_t *b, uint32_t id)
{
    const uint32_t n = rd32(b + 16);
    for (uint32_t k = 0; k < n; k++) {
        if (rd32(b + 24 + 16 * k) == id) {
            return rd32(b + 24 + 16 * k + 4);
        }
    }
    fail_msg("section %u not in the table", id);
    return 0;
}

static uint32_t sec_entry(const uint8_t *b, uint32_t id)
{
    const uint32_t n = rd32(b + 16);
    for (uint32_t k = 0; k < n; k++) {
        if (rd32(b + 24 + 16 * k) == id) {
            return 24 + 16 * k;
        }
    }
    fail_msg("section %u not in the table", id);
    return 0;
}

static void fix_crc(uint8_t *b, size_t len)
{
    wr32(b + len - 4, endless_image_crc32(b, len - 4));
}

static int all_zero(const void *p, size_t n)
{
    const uint8_t *q = p;
    for (size_t k = 0; k < n; k++) {
        if (q[k] != 0) {
            return 0;
        }
    }
    return 1;
}

/* parse, expect failure with reason and status; the output is zeroed */
static void expect_reject(const uint8_t *b, size_t len, endless_image_error_t reason,
                          endless_status_t status, const char *field)
{
    endless_image_t img;
    memset(&img, 0xA5, sizeof img);
    endless_image_fault_t f;
    const endless_status_t st = endless_image_parse(b, len, &img, &f);
    if (st != status || f.reason != reason || f.status != status ||
        (field != NULL && strcmp(f.field, field) != 0)) {
        fail_msg("expected %s / %d / %s, got %s / %d / %s", endless_image_error_str(reason),
                 (int)status, field ? field : "*", endless_image_error_str(f.reason), (int)st,
                 f.field);
    }
    assert_true(all_zero(&img, sizeof img));
}

static void test_crc32_known_value(void **state)
{
    (void)state;
    assert_int_equal(endless_image_crc32((const uint8_t *)"123456789", 9), 0xCBF43926u);
    assert_int_equal(endless_image_crc32((const uint8_t *)"", 0), 0u);
}

static void test_golden_parses(void **state)
{
    (void)state;
    endless_image_t img;
    endless_image_fault_t f;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, &f),
                     ENDLESS_OK);
    assert_int_equal(f.reason, ENDLESS_IMAGE_OK);
    assert_int_equal(img.version, ENDLESS_IMAGE_VERSION);
    assert_null(img.certified.bits);
    assert_string_equal(img.robot_name, "endless-z12");
    assert_int_equal(img.model.m, 12);
    assert_int_equal(img.n_buses, 3);
    assert_string_equal(img.buses[2].name, "can2");
    assert_int_equal(img.buses[0].bitrate, 1000000);
    assert_int_equal(img.winch[11].bus, 2);
    assert_int_equal(img.winch[11].node, 4);
    assert_true(img.control.rate_hz == 500.0);
    assert_true(img.control.bus_load_limit == 0.7);
    assert_true(img.model.f_min[0] == 1.0 && img.model.f_max[0] == 10.0);
    assert_true(img.frame_min_m[0] == -2.0 && img.frame_max_m[2] == 3.0);
    assert_int_equal(img.orientation.n[2], 36);
    assert_int_equal(img.orientation.full_turn[2], 1);
    assert_int_equal(img.workspace.nx, 8);
    assert_int_equal(img.workspace.ny, 8);
    assert_int_equal(img.workspace.nz, 6);
    assert_true(img.workspace.cell_m == 0.5);
    assert_true(img.workspace.origin_m[0] == -1.75);
    assert_int_equal(img.interference.nx, 8);
    /* the view points into the buffer */
    assert_true(img.workspace.bits > endless_test_image &&
                img.workspace.bits < endless_test_image + endless_test_image_size);
}

static void test_truncated_at_every_length(void **state)
{
    (void)state;
    for (size_t len = 0; len < endless_test_image_size; len++) {
        uint8_t *b = copy_image(len);
        expect_reject(b, len, ENDLESS_IMAGE_E_TRUNCATED, ENDLESS_E_RANGE, NULL);
        free(b);
    }
}

static void test_longer_buffer_is_size_error(void **state)
{
    (void)state;
    const size_t len = endless_test_image_size + 8;
    uint8_t *b = calloc(len, 1);
    assert_non_null(b);
    memcpy(b, endless_test_image, endless_test_image_size);
    expect_reject(b, len, ENDLESS_IMAGE_E_SIZE, ENDLESS_E_RANGE, "header.total_size");
    free(b);
}

static void test_every_single_bit_flip(void **state)
{
    (void)state;
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    for (size_t at = 0; at < len; at++) {
        for (int bit = 0; bit < 8; bit++) {
            b[at] ^= (uint8_t)(1u << bit);
            endless_image_t img;
            endless_image_fault_t f;
            const endless_status_t st = endless_image_parse(b, len, &img, &f);
            endless_image_error_t want = ENDLESS_IMAGE_E_CRC;
            if (at < 8) {
                want = ENDLESS_IMAGE_E_MAGIC;
            } else if (at < 12) {
                want = ENDLESS_IMAGE_E_VERSION;
            } else if (at < 16) {
                want = rd32(b + 12) > len ? ENDLESS_IMAGE_E_TRUNCATED : ENDLESS_IMAGE_E_SIZE;
            }
            if (st == ENDLESS_OK || f.reason != want) {
                fail_msg("bit %d of byte %zu: expected %s, got %s (%s)", bit, at,
                         endless_image_error_str(want), endless_image_error_str(f.reason), f.field);
            }
            b[at] ^= (uint8_t)(1u << bit);
        }
    }
    free(b);
}

static void test_wrong_magic(void **state)
{
    (void)state;
    uint8_t *b = copy_image(endless_test_image_size);
    memcpy(b, "ENDLSIMH", 8);
    fix_crc(b, endless_test_image_size);
    expect_reject(b, endless_test_image_size, ENDLESS_IMAGE_E_MAGIC, ENDLESS_E_VERSION,
                  "header.magic");
    free(b);
}

static void test_future_and_zero_version(void **state)
{
    (void)state;
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    wr32(b + 8, ENDLESS_IMAGE_VERSION + 1u);
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_VERSION, ENDLESS_E_VERSION, "header.version");
    wr32(b + 8, 0);
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_VERSION, ENDLESS_E_VERSION, "header.version");
    free(b);
}

static void test_crc_mismatch(void **state)
{
    (void)state;
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    b[len - 1] ^= 0x80u;
    expect_reject(b, len, ENDLESS_IMAGE_E_CRC, ENDLESS_E_CRC, "crc32");
    free(b);
}

/* modify one u32 of the section table (entry of `id`, field at +at), fix the CRC, expect */
static void section_case(uint32_t id, uint32_t at, uint32_t value, endless_image_error_t reason,
                         const char *field)
{
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    wr32(b + sec_entry(b, id) + at, value);
    fix_crc(b, len);
    expect_reject(b, len, reason, ENDLESS_E_RANGE, field);
    free(b);
}

/* section 8: a byte of drive 0 (or of the section header) set to v is refused as field */
static void drive_case(uint32_t at, uint8_t v, const char *field)
{
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    b[sec_offset(b, ENDLESS_IMAGE_SEC_DRIVES) + at] = v;
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, field);
    free(b);
}

static void test_drives_section(void **state)
{
    (void)state;
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    endless_image_t img;
    /* a profile that uses every field parses back as written */
    const uint32_t d1 = sec_offset(b, ENDLESS_IMAGE_SEC_DRIVES) + ENDLESS_IMAGE_DRIVES_HDR_SIZE +
                        ENDLESS_IMAGE_DRIVE_SIZE;
    wr32(b + d1 + ENDLESS_IMAGE_DRIVE_VENDOR, 0x454E44u);
    wr32(b + d1 + ENDLESS_IMAGE_DRIVE_PRODUCT, 0x402u);
    wr32(b + d1 + ENDLESS_IMAGE_DRIVE_SERIAL, 0x1002u);
    b[d1 + ENDLESS_IMAGE_DRIVE_ID_CHECK] = 1u | 2u | 8u;
    b[d1 + ENDLESS_IMAGE_DRIVE_POLARITY] = 3u;
    b[d1 + ENDLESS_IMAGE_DRIVE_TPDO_TYPE] = 2u;
    b[d1 + ENDLESS_IMAGE_DRIVE_SDO_COUNT] = 1u;
    wr32(b + d1 + ENDLESS_IMAGE_DRIVE_HOME, (uint32_t)-1000);
    b[d1 + ENDLESS_IMAGE_DRIVE_SDO] = 0x10;
    b[d1 + ENDLESS_IMAGE_DRIVE_SDO + 1u] = 0x20;
    b[d1 + ENDLESS_IMAGE_DRIVE_SDO + 2u] = 3u;
    b[d1 + ENDLESS_IMAGE_DRIVE_SDO + 3u] = 2u;
    wr32(b + d1 + ENDLESS_IMAGE_DRIVE_SDO + 4u, 0xBEEFu);
    wr32(b + sec_offset(b, ENDLESS_IMAGE_SEC_DRIVES) + 4u, 5000000u); /* bus 1 is not FD */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "buses[1].fd_data_bitrate");
    wr32(b + sec_offset(b, ENDLESS_IMAGE_SEC_DRIVES) + 4u, 0u);
    fix_crc(b, len);
    assert_int_equal(endless_image_parse(b, len, &img, NULL), ENDLESS_OK);
    assert_int_equal(img.drive[1].vendor_id, 0x454E44u);
    assert_int_equal(img.drive[1].serial, 0x1002u);
    assert_int_equal(img.drive[1].id_check, 11);
    assert_int_equal(img.drive[1].polarity, 3);
    assert_int_equal(img.drive[1].tpdo_type, 2);
    assert_int_equal(img.drive[1].home_cnt, -1000);
    assert_int_equal(img.drive[1].n_sdo, 1);
    assert_int_equal(img.drive[1].sdo[0].index, 0x2010u);
    assert_int_equal(img.drive[1].sdo[0].subindex, 3u);
    assert_int_equal(img.drive[1].sdo[0].value, 0xBEEFu);
    assert_int_equal(img.drive[0].id_check, 0);
    /* a version 1 image has no section 8: the same bytes as version 1 are refused for it, and
     * without it the profiles are the defaults */
    wr32(b + 8, 1u);
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, NULL);
    const uint32_t e8 = sec_entry(b, ENDLESS_IMAGE_SEC_DRIVES);
    const uint32_t last = 24u + 16u * (rd32(b + 16) - 1u);
    memcpy(b + e8, b + last, 16); /* move the last entry into 8's place, drop one */
    memset(b + last, 0, 16);
    wr32(b + 16, rd32(b + 16) - 1u);
    fix_crc(b, len);
    assert_int_equal(endless_image_parse(b, len, &img, NULL), ENDLESS_OK);
    assert_int_equal(img.version, 1u);
    assert_int_equal(img.drive[1].id_check, 0);
    assert_int_equal(img.buses[0].fd_data_bitrate, 0u);
    free(b);
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_ID_CHECK, 1u,
               "drives[0].id_check");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_VENDOR, 1u,
               "drives[0].vendor_id");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_POLARITY, 4u,
               "drives[0].polarity");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_TPDO_TYPE, 241u,
               "drives[0].tpdo_transmission_type");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_SDO_COUNT, 9u,
               "drives[0].sdo_count");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_SDO_COUNT, 1u,
               "drives[0].sdo.index");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_SDO, 1u,
               "drives[0].sdo (unused entry)");
    drive_case(ENDLESS_IMAGE_DRIVES_HDR_SIZE + ENDLESS_IMAGE_DRIVE_RESERVED_8, 1u,
               "drives[0].reserved");
    drive_case(ENDLESS_IMAGE_DRIVES_RESERVED, 1u, "drives.reserved");
}

/* section 9: an image with brakes and force monitors set on some cables round-trips through
 * the writer; the golden image has no section 9 and gets the defaults; each out-of-range
 * byte is refused naming the field and cable */
static uint8_t g_safety[1u << 16];
static size_t g_safety_len;

static void safety_case(uint32_t entry, uint32_t at, int width, double v, const char *field)
{
    uint8_t *b = copy_image(g_safety_len);
    memcpy(b, g_safety, g_safety_len);
    const uint32_t e = sec_offset(b, ENDLESS_IMAGE_SEC_SAFETY) + entry * ENDLESS_IMAGE_SAFETY_SIZE;
    if (width == 1) {
        b[e + at] = (uint8_t)v;
    } else if (width == 2) {
        b[e + at] = (uint8_t)((uint32_t)v & 0xFFu);
        b[e + at + 1u] = (uint8_t)((uint32_t)v >> 8);
    } else {
        wr64(b + e + at, v);
    }
    fix_crc(b, g_safety_len);
    endless_image_fault_t f;
    endless_image_t img;
    expect_reject(b, g_safety_len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, field);
    (void)endless_image_parse(b, g_safety_len, &img, &f);
    assert_int_equal(f.cable, (int)entry);
    free(b);
}

static void test_safety_section(void **state)
{
    (void)state;
    static endless_image_t img, back;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, NULL),
                     ENDLESS_OK);
    for (int i = 0; i < img.model.m; i++) {
        assert_int_equal(img.brake[i].mode, ENDLESS_IMAGE_BRAKE_DRIVE);
        assert_int_equal(img.force_monitor[i].given, 0);
    }
    img.brake[0].mode = ENDLESS_IMAGE_BRAKE_CONTROLWORD;
    img.brake[0].engage_ms = 120;
    img.brake[0].release_ms = 80;
    img.brake[2].mode = ENDLESS_IMAGE_BRAKE_OUTPUT;
    img.brake[2].engage_ms = ENDLESS_IMAGE_BRAKE_MAX_MS;
    img.force_monitor[3].given = 1;
    img.force_monitor[3].slack_margin_n = img.model.f_min[3];
    img.force_monitor[3].overload_margin_n = 0.0;
    img.force_monitor[3].filter_ms = 1000.0 / img.control.rate_hz;
    assert_int_equal(endless_image_write(&img, g_safety, sizeof g_safety, &g_safety_len, NULL),
                     ENDLESS_OK);
    /* one more table entry and the section (both multiples of the alignment) */
    assert_int_equal(g_safety_len, endless_test_image_size + ENDLESS_IMAGE_SEC_ENTRY_SIZE +
                                       (size_t)img.model.m * ENDLESS_IMAGE_SAFETY_SIZE);
    assert_int_equal(endless_image_parse(g_safety, g_safety_len, &back, NULL), ENDLESS_OK);
    assert_int_equal(back.brake[0].mode, ENDLESS_IMAGE_BRAKE_CONTROLWORD);
    assert_int_equal(back.brake[0].engage_ms, 120);
    assert_int_equal(back.brake[0].release_ms, 80);
    assert_int_equal(back.brake[2].mode, ENDLESS_IMAGE_BRAKE_OUTPUT);
    assert_int_equal(back.brake[2].engage_ms, ENDLESS_IMAGE_BRAKE_MAX_MS);
    assert_int_equal(back.brake[1].mode, ENDLESS_IMAGE_BRAKE_DRIVE);
    assert_int_equal(back.force_monitor[3].given, 1);
    assert_true(back.force_monitor[3].slack_margin_n == img.model.f_min[3]);
    assert_true(back.force_monitor[3].filter_ms == 1000.0 / img.control.rate_hz);
    assert_int_equal(back.force_monitor[4].given, 0);

    /* the writer refuses what the parser refuses, naming the field */
    endless_image_fault_t f;
    uint8_t *tmp = malloc(sizeof g_safety);
    size_t n = 0;
    img.brake[5].engage_ms = 10; /* with the drive's own brake */
    assert_int_equal(endless_image_write(&img, tmp, sizeof g_safety, &n, &f), ENDLESS_E_RANGE);
    assert_string_equal(f.field, "safety[5].engage_ms");
    assert_int_equal(n, 0);
    img.brake[5].engage_ms = 0;
    img.force_monitor[6].given = 1;
    img.force_monitor[6].filter_ms = 20.0;
    img.force_monitor[6].overload_margin_n = img.model.f_max[6] * 1.5;
    assert_int_equal(endless_image_write(&img, tmp, sizeof g_safety, &n, &f), ENDLESS_E_RANGE);
    assert_string_equal(f.field, "safety[6].overload_margin_n");
    free(tmp);

    const double period_ms = 1000.0 / img.control.rate_hz;
    safety_case(1, ENDLESS_IMAGE_SAFETY_BRAKE_MODE, 1, 3, "safety[1].brake_mode");
    safety_case(1, ENDLESS_IMAGE_SAFETY_ENGAGE, 2, 1, "safety[1].engage_ms");
    safety_case(0, ENDLESS_IMAGE_SAFETY_RELEASE, 2, 2001, "safety[0].release_ms");
    safety_case(0, ENDLESS_IMAGE_SAFETY_RESERVED, 2, 1, "safety[0].reserved");
    safety_case(1, ENDLESS_IMAGE_SAFETY_FM_GIVEN, 1, 2, "safety[1].force_monitor_given");
    safety_case(1, ENDLESS_IMAGE_SAFETY_SLACK, 8, 0.5, "safety[1].slack_margin_n");
    safety_case(3, ENDLESS_IMAGE_SAFETY_SLACK, 8, img.model.f_min[3] + 1e-9,
                "safety[3].slack_margin_n");
    safety_case(3, ENDLESS_IMAGE_SAFETY_OVERLOAD, 8, -1.0, "safety[3].overload_margin_n");
    safety_case(3, ENDLESS_IMAGE_SAFETY_FILTER, 8, 0.99 * period_ms, "safety[3].filter_ms");
    safety_case(3, ENDLESS_IMAGE_SAFETY_FILTER, 8, 1000.5, "safety[3].filter_ms");

    /* a version 1 image knows no section 9 */
    uint8_t *b = copy_image(g_safety_len);
    memcpy(b, g_safety, g_safety_len);
    wr32(b + 8, 1u);
    fix_crc(b, g_safety_len);
    expect_reject(b, g_safety_len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, NULL);
    free(b);
}

static void test_section_table(void **state)
{
    (void)state;
    const uint32_t total = (uint32_t)endless_test_image_size;
    /* offset out of bounds, at the CRC, misaligned, size past the end */
    section_case(SEC_CABLES, 4, total, ENDLESS_IMAGE_E_SECTION, "section.cables");
    section_case(SEC_CABLES, 4, 0x7FFFFFF8u, ENDLESS_IMAGE_E_SECTION, "section.cables");
    section_case(SEC_WS_MAP, 8, 0xFFFFFFF0u, ENDLESS_IMAGE_E_SECTION, "section.map.ws");
    section_case(SEC_ROBOT, 4, 140, ENDLESS_IMAGE_E_SECTION, "section.robot");
    section_case(SEC_ROBOT, 4, 0, ENDLESS_IMAGE_E_SECTION, "section.robot"); /* in the header */
    /* overlap: control placed on the cables */
    {
        const size_t len = endless_test_image_size;
        uint8_t *b = copy_image(len);
        wr32(b + sec_entry(b, SEC_CONTROL) + 4, sec_offset(b, SEC_CABLES));
        fix_crc(b, len);
        expect_reject(b, len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, NULL);
        free(b);
    }
    /* unknown and duplicate ids, wrong fixed size, wrong cable section size */
    section_case(SEC_IF_MAP, 0, 99, ENDLESS_IMAGE_E_SECTION, "sections[6].id");
    section_case(SEC_IF_MAP, 0, SEC_WS_MAP, ENDLESS_IMAGE_E_SECTION, "sections[6].id (duplicate)");
    section_case(SEC_CONTROL, 8, 32, ENDLESS_IMAGE_E_SECTION, "section.control");
    section_case(SEC_CABLES, 8, 11 * 112, ENDLESS_IMAGE_E_SECTION, "section.cables");
    section_case(SEC_ROBOT, 12, 1, ENDLESS_IMAGE_E_FIELD, "sections[0].reserved");
    /* section count */
    {
        const size_t len = endless_test_image_size;
        uint8_t *b = copy_image(len);
        wr32(b + 16, 6);
        fix_crc(b, len);
        expect_reject(b, len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, "header.section_count");
        wr32(b + 16, 1000000);
        fix_crc(b, len);
        expect_reject(b, len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, "header.section_count");
        free(b);
    }
}

/* write a double at byte `at` of section `id`, fix the CRC, expect */
static void f64_case(uint32_t id, uint32_t at, double v, endless_image_error_t reason,
                     endless_status_t status, const char *field, int cable)
{
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    wr64(b + sec_offset(b, id) + at, v);
    fix_crc(b, len);
    expect_reject(b, len, reason, status, field);
    endless_image_t img;
    endless_image_fault_t f;
    (void)endless_image_parse(b, len, &img, &f);
    assert_int_equal(f.cable, cable);
    free(b);
}

static void test_nonfinite_fields(void **state)
{
    (void)state;
    /* cable 3: base x at 3 * 112 */
    f64_case(SEC_CABLES, 3 * 112, NAN, ENDLESS_IMAGE_E_NONFINITE, ENDLESS_E_NONFINITE,
             "cables[3].base", 3);
    f64_case(SEC_CABLES, 5 * 112 + 7 * 8, INFINITY, ENDLESS_IMAGE_E_NONFINITE, ENDLESS_E_NONFINITE,
             "cables[5].f_max", 5);
    f64_case(SEC_ROBOT, 40, NAN, ENDLESS_IMAGE_E_NONFINITE, ENDLESS_E_NONFINITE,
             "robot.platform_mass_kg", -1);
    f64_case(SEC_CONTROL, 0, NAN, ENDLESS_IMAGE_E_NONFINITE, ENDLESS_E_NONFINITE, "control.rate_hz",
             -1);
    f64_case(SEC_WS_MAP, 24, NAN, ENDLESS_IMAGE_E_NONFINITE, ENDLESS_E_NONFINITE, "map.ws.cell_m",
             -1);
    f64_case(SEC_ORIENT, 16, -INFINITY, ENDLESS_IMAGE_E_NONFINITE, ENDLESS_E_NONFINITE,
             "orientation.min_rad[2]", -1);
}

static void test_field_ranges(void **state)
{
    (void)state;
    f64_case(SEC_CONTROL, 0, -500.0, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "control.rate_hz", -1);
    f64_case(SEC_CONTROL, 32, 1.5, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "control.bus_load_limit",
             -1);
    f64_case(SEC_CABLES, 2 * 112 + 64, 0.0, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE,
             "cables[2].winch.drum_radius_m", 2);
    /* frame max below min */
    f64_case(SEC_ROBOT, 40 + 8 * 13, -3.0, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE,
             "robot.frame_max_m[0] (<= min)", -1);
    /* a yaw full turn that is not 2 pi */
    f64_case(SEC_ORIENT, 40, 3.0, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE,
             "orientation.full_turn[2]", -1);
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    const uint32_t c7 = sec_offset(b, SEC_CABLES) + 7 * 112;
    b[c7 + 108] = 3; /* bus index: 3 buses */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "cables[7].winch.bus");
    b[c7 + 108] = 1;
    b[c7 + 109] = 0; /* node 0 */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "cables[7].winch.node");
    b[c7 + 109] = 1; /* cable 4 is bus 1 node 1 */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE,
                  "cables[7].winch.node (duplicate)");
    memcpy(b, endless_test_image, len);
    memcpy(b + sec_offset(b, SEC_BUSES) + 24, "can0", 4); /* bus 1 named like bus 0 */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "buses[1].name (duplicate)");
    memcpy(b, endless_test_image, len);
    b[sec_offset(b, SEC_ROBOT) + 32] = 6; /* cable count */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_FIELD, ENDLESS_E_RANGE, "robot.cable_count");
    free(b);
}

static void test_model_fault(void **state)
{
    (void)state;
    /* f_max below f_min on cable 4: the core's validation names it */
    f64_case(SEC_CABLES, 4 * 112 + 7 * 8, 0.5, ENDLESS_IMAGE_E_MODEL, ENDLESS_E_RANGE,
             "cables[4] f_max", 4);
    /* base anchor beyond the core's coordinate limit */
    f64_case(SEC_CABLES, 1 * 112, 2000.0, ENDLESS_IMAGE_E_MODEL, ENDLESS_E_RANGE,
             "cables[1] base anchor", 1);
}

static void test_map_mismatch(void **state)
{
    (void)state;
    const size_t len = endless_test_image_size;
    uint8_t *b = copy_image(len);
    const uint32_t ws = sec_offset(b, SEC_WS_MAP), ifm = sec_offset(b, SEC_IF_MAP);
    b[ws + 32] = 9; /* nx: the frame is 8 cells of 0.5 m */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.ws.nx");
    memcpy(b, endless_test_image, len);
    b[ifm + 36] = 5; /* nz */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.if.nz");
    memcpy(b, endless_test_image, len);
    wr32(b + ws + 40, 47); /* byte count */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.ws.bytes");
    memcpy(b, endless_test_image, len);
    wr64(b + ws + 8, -1.70); /* origin y off the cell centre */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.ws.origin_m");
    memcpy(b, endless_test_image, len);
    wr64(b + ws + 24, 0.4); /* cell: 10 cells of 0.4 m, the map says 8 */
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_MAP, ENDLESS_E_RANGE, "map.ws.nx");
    free(b);
}

/* ---- queries on a modified golden image ---------------------------------------------- */

typedef struct {
    uint8_t *buf;
    endless_image_t img;
} qfix_t;

/* every bit of both maps set, then ws cell (3,3,3) and interference cell (5,2,1) cleared */
static int q_setup(void **state)
{
    qfix_t *q = calloc(1, sizeof *q);
    const size_t len = endless_test_image_size;
    q->buf = copy_image(len);
    const uint32_t ws = sec_offset(q->buf, SEC_WS_MAP), ifm = sec_offset(q->buf, SEC_IF_MAP);
    memset(q->buf + ws + 48, 0xFF, 48); /* 384 cells: no padding bits */
    memset(q->buf + ifm + 48, 0xFF, 48);
    const uint32_t a = 3 + 8 * (3 + 8 * 3), c = 5 + 8 * (2 + 8 * 1);
    q->buf[ws + 48 + a / 8] &= (uint8_t) ~(1u << (a % 8));
    q->buf[ifm + 48 + c / 8] &= (uint8_t) ~(1u << (c % 8));
    fix_crc(q->buf, len);
    if (endless_image_parse(q->buf, len, &q->img, NULL) != ENDLESS_OK) {
        return -1;
    }
    *state = q;
    return 0;
}

static int q_teardown(void **state)
{
    qfix_t *q = *state;
    free(q->buf);
    free(q);
    return 0;
}

/* centre of cell (i, j, k) plus (dx, dy, dz) cells */
static void at(const endless_image_t *img, double i, double j, double k, double p[3])
{
    p[0] = img->workspace.origin_m[0] + i * img->workspace.cell_m;
    p[1] = img->workspace.origin_m[1] + j * img->workspace.cell_m;
    p[2] = img->workspace.origin_m[2] + k * img->workspace.cell_m;
}

static endless_image_pos_t verdict_at(const endless_image_t *img, double i, double j, double k)
{
    double p[3];
    at(img, i, j, k, p);
    endless_image_pos_t v = ENDLESS_IMAGE_POS_OK;
    assert_int_equal(endless_image_check_position(img, p, &v), ENDLESS_OK);
    return v;
}

static void test_position_queries(void **state)
{
    const qfix_t *q = *state;
    const endless_image_t *img = &q->img;
    assert_int_equal(endless_image_map_bit(&img->workspace, 3, 3, 3), 0);
    assert_int_equal(endless_image_map_bit(&img->workspace, 3, 3, 2), 1);
    assert_int_equal(endless_image_map_bit(&img->interference, 5, 2, 1), 0);
    assert_int_equal(endless_image_map_bit(&img->workspace, 8, 0, 0), 0); /* outside */
    /* far from both cleared cells */
    assert_int_equal(verdict_at(img, 0.5, 6.5, 4.5), ENDLESS_IMAGE_POS_OK);
    /* every position whose 8 surrounding centres include (3,3,3) is refused */
    assert_int_equal(verdict_at(img, 3.0, 3.0, 3.0), ENDLESS_IMAGE_POS_NOT_WORKSPACE);
    assert_int_equal(verdict_at(img, 2.01, 2.01, 2.01), ENDLESS_IMAGE_POS_NOT_WORKSPACE);
    assert_int_equal(verdict_at(img, 3.99, 3.99, 3.99), ENDLESS_IMAGE_POS_NOT_WORKSPACE);
    assert_int_equal(verdict_at(img, 2.5, 3.7, 3.2), ENDLESS_IMAGE_POS_NOT_WORKSPACE);
    /* ... and one whose neighbourhood does not touch it is accepted */
    assert_int_equal(verdict_at(img, 4.01, 3.5, 3.5), ENDLESS_IMAGE_POS_OK);
    assert_int_equal(verdict_at(img, 1.99, 3.5, 3.5), ENDLESS_IMAGE_POS_OK);
    /* interference cell (5,2,1) */
    assert_int_equal(verdict_at(img, 4.5, 1.5, 0.5), ENDLESS_IMAGE_POS_INTERFERENCE);
    assert_int_equal(verdict_at(img, 5.5, 2.5, 1.5), ENDLESS_IMAGE_POS_INTERFERENCE);
    assert_int_equal(verdict_at(img, 6.5, 2.5, 1.5), ENDLESS_IMAGE_POS_OK);
    /* the hull of the centres is inside, anything beyond outside */
    assert_int_equal(verdict_at(img, 0.0, 0.0, 0.0), ENDLESS_IMAGE_POS_OK);
    assert_int_equal(verdict_at(img, 7.0, 7.0, 5.0), ENDLESS_IMAGE_POS_OK);
    assert_int_equal(verdict_at(img, -0.01, 0.0, 0.0), ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    assert_int_equal(verdict_at(img, 7.0, 7.01, 5.0), ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    assert_int_equal(verdict_at(img, 3.0, 3.0, 5.2), ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    assert_int_equal(verdict_at(img, 1e300, 0.0, 0.0), ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    assert_int_equal(verdict_at(img, -1e300, 0.0, 0.0), ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    /* not finite, NULL */
    double p[3] = {0.0, NAN, 1.0};
    endless_image_pos_t v = ENDLESS_IMAGE_POS_OK;
    assert_int_equal(endless_image_check_position(img, p, &v), ENDLESS_E_NONFINITE);
    assert_int_equal(v, ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
    p[1] = INFINITY;
    assert_int_equal(endless_image_check_position(img, p, &v), ENDLESS_E_NONFINITE);
    assert_int_equal(endless_image_check_position(NULL, p, &v), ENDLESS_E_ARG);
    assert_int_equal(endless_image_check_position(img, NULL, &v), ENDLESS_E_ARG);
    assert_int_equal(endless_image_check_position(img, p, NULL), ENDLESS_E_ARG);
    endless_image_t empty;
    memset(&empty, 0, sizeof empty);
    v = ENDLESS_IMAGE_POS_OK;
    assert_int_equal(endless_image_check_position(&empty, p, &v), ENDLESS_E_ARG);
    assert_int_equal(v, ENDLESS_IMAGE_POS_OUTSIDE_FRAME);
}

static void test_path_query(void **state)
{
    const qfix_t *q = *state;
    const endless_image_t *img = &q->img;
    double path[6][3];
    for (int s = 0; s < 6; s++) {
        at(img, 0.5 + 0.2 * s, 6.5, 4.5, path[s]);
    }
    size_t bad = 99;
    endless_image_pos_t v = ENDLESS_IMAGE_POS_NOT_WORKSPACE;
    assert_int_equal(endless_image_check_path(img, (const double(*)[3])path, 6, &bad, &v),
                     ENDLESS_OK);
    assert_int_equal(bad, 6);
    assert_int_equal(v, ENDLESS_IMAGE_POS_OK);
    at(img, 3.2, 3.2, 3.2, path[3]);
    at(img, 5.5, 2.5, 1.5, path[4]);
    assert_int_equal(endless_image_check_path(img, (const double(*)[3])path, 6, &bad, &v),
                     ENDLESS_OK);
    assert_int_equal(bad, 3);
    assert_int_equal(v, ENDLESS_IMAGE_POS_NOT_WORKSPACE);
    assert_int_equal(endless_image_check_path(img, (const double(*)[3])(path + 4), 2, &bad, &v),
                     ENDLESS_OK);
    assert_int_equal(bad, 0);
    assert_int_equal(v, ENDLESS_IMAGE_POS_INTERFERENCE);
    path[1][2] = NAN;
    assert_int_equal(endless_image_check_path(img, (const double(*)[3])path, 6, &bad, &v),
                     ENDLESS_E_NONFINITE);
    assert_int_equal(bad, 1);
    assert_int_equal(endless_image_check_path(img, (const double(*)[3])path, 0, &bad, &v),
                     ENDLESS_OK);
    assert_int_equal(bad, 0);
    assert_int_equal(endless_image_check_path(img, NULL, 0, &bad, &v), ENDLESS_OK);
    assert_int_equal(endless_image_check_path(img, NULL, 2, &bad, &v), ENDLESS_E_ARG);
    assert_int_equal(endless_image_check_path(NULL, (const double(*)[3])path, 2, &bad, &v),
                     ENDLESS_E_ARG);
    assert_int_equal(endless_image_check_path(img, (const double(*)[3])path, 2, NULL, &v),
                     ENDLESS_E_ARG);
}

static void test_orientation_at(void **state)
{
    const qfix_t *q = *state;
    const endless_image_orientation_t *o = &q->img.orientation;
    double rpy[3] = {9, 9, 9};
    const double pi = 3.14159265358979323846;
    assert_int_equal(endless_image_orientation_at(o, 0, rpy), ENDLESS_OK);
    assert_true(rpy[0] == 0.0 && rpy[1] == 0.0 && rpy[2] == -pi);
    assert_int_equal(endless_image_orientation_at(o, 35, rpy), ENDLESS_OK);
    assert_true(rpy[2] == -pi + 2.0 * pi * 35.0 / 36.0);
    assert_int_equal(endless_image_orientation_at(o, 36, rpy), ENDLESS_E_RANGE);
    assert_int_equal(endless_image_orientation_at(NULL, 0, rpy), ENDLESS_E_ARG);
    /* a range set, ends included: roll slowest */
    endless_image_orientation_t r;
    memset(&r, 0, sizeof r);
    r.n[0] = 3;
    r.n[1] = 1;
    r.n[2] = 2;
    r.min_rad[0] = -0.2;
    r.max_rad[0] = 0.2;
    r.min_rad[2] = 1.0;
    r.max_rad[2] = 2.0;
    assert_int_equal(endless_image_orientation_at(&r, 5, rpy), ENDLESS_OK);
    assert_true(rpy[0] == 0.2 && rpy[1] == 0.0 && rpy[2] == 2.0);
    assert_int_equal(endless_image_orientation_at(&r, 2, rpy), ENDLESS_OK);
    assert_true(rpy[0] == 0.0 && rpy[2] == 1.0);
}

static void test_null_arguments(void **state)
{
    (void)state;
    endless_image_t img;
    endless_image_fault_t f;
    assert_int_equal(endless_image_parse(NULL, 10, &img, &f), ENDLESS_E_ARG);
    assert_int_equal(f.reason, ENDLESS_IMAGE_E_ARG);
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, NULL, &f),
                     ENDLESS_E_ARG);
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, NULL),
                     ENDLESS_OK);
    for (int r = ENDLESS_IMAGE_OK; r <= ENDLESS_IMAGE_E_MAP; r++) {
        assert_non_null(endless_image_error_str((endless_image_error_t)r));
        for (int s = ENDLESS_IMAGE_OK; s < r; s++) {
            assert_true(strcmp(endless_image_error_str((endless_image_error_t)r),
                               endless_image_error_str((endless_image_error_t)s)) != 0);
        }
    }
    assert_string_equal(endless_image_error_str((endless_image_error_t)99), "unknown reason");
}

/* ---- writer ---------------------------------------------------------------------------- */

#define GUARD 0xA5u
#define N_GUARD 16u

typedef struct {
    uint8_t *bytes;
    size_t len;
} file_t;

static file_t read_golden(const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", ENDLESS_IMAGE_GOLDEN_DIR, name);
    FILE *fp = fopen(path, "rb");
    if (fp == NULL) {
        fail_msg("cannot open %s", path);
    }
    file_t f = {malloc(1u << 20), 0};
    assert_non_null(f.bytes);
    f.len = fread(f.bytes, 1, 1u << 20, fp);
    assert_true(feof(fp));
    fclose(fp);
    return f;
}

/* the image names of golden/cases.txt (first word of each line that is not a comment) */
static size_t golden_names(char names[][64], size_t cap)
{
    char path[512], line[512];
    snprintf(path, sizeof path, "%s/cases.txt", ENDLESS_IMAGE_GOLDEN_DIR);
    FILE *fp = fopen(path, "r");
    if (fp == NULL) {
        fail_msg("cannot open %s", path);
    }
    size_t n = 0;
    while (fgets(line, sizeof line, fp) != NULL && n < cap) {
        if (line[0] != '#' && sscanf(line, "%63s", names[n]) == 1) {
            n++;
        }
    }
    fclose(fp);
    return n;
}

/* write img into an exact-size heap buffer followed by guard bytes; returns the buffer */
static uint8_t *write_guarded(const endless_image_t *img, size_t *len)
{
    size_t need = 0;
    assert_int_equal(endless_image_write_size(img, &need), ENDLESS_OK);
    uint8_t *out = malloc(need + N_GUARD);
    assert_non_null(out);
    memset(out, GUARD, need + N_GUARD);
    endless_image_fault_t f;
    const endless_status_t st = endless_image_write(img, out, need, len, &f);
    if (st != ENDLESS_OK) {
        fail_msg("write refused: %s: %s", endless_image_error_str(f.reason), f.field);
    }
    assert_int_equal(*len, need);
    for (size_t k = 0; k < N_GUARD; k++) {
        assert_int_equal(out[need + k], GUARD);
    }
    return out;
}

static void expect_same_bytes(const uint8_t *golden, size_t glen, const endless_image_t *img,
                              const char *what)
{
    size_t len = 0;
    uint8_t *out = write_guarded(img, &len);
    if (len != glen) {
        fail_msg("%s: %zu bytes written, golden %zu", what, len, glen);
    }
    for (size_t k = 0; k < len; k++) {
        if (out[k] != golden[k]) {
            fail_msg("%s: byte %zu is 0x%02x, golden 0x%02x", what, k, out[k], golden[k]);
        }
    }
    free(out);
}

/* parse each golden image and write it again: the bytes must be the C++ writer's */
static void test_write_golden_identical(void **state)
{
    (void)state;
    char names[16][64];
    const size_t n = golden_names(names, 16);
    assert_true(n >= 4u);
    for (size_t g = 0; g < n; g++) {
        file_t f = read_golden(names[g]);
        endless_image_t img;
        endless_image_fault_t fault;
        assert_int_equal(endless_image_parse(f.bytes, f.len, &img, &fault), ENDLESS_OK);
        expect_same_bytes(f.bytes, f.len, &img, names[g]);
        free(f.bytes);
    }
    endless_image_t img;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, NULL),
                     ENDLESS_OK);
    expect_same_bytes(endless_test_image, endless_test_image_size, &img, "z12-small");
}

/* every field the writer takes comes back from the parser */
static void test_write_read_back(void **state)
{
    (void)state;
    endless_image_t img, back;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, NULL),
                     ENDLESS_OK);
    memset(img.robot_name, 0, sizeof img.robot_name);
    memcpy(img.robot_name, "read-back", 9);
    img.platform_mass_kg = 2.5;
    img.platform_com_m[2] = -0.125;
    img.wrench[5] = 0.75;
    img.cable_diameter_m = 0.006;
    img.model.base[3][1] = -1.5;
    img.model.platform[7][0] = 0.25;
    img.model.f_min[5] = 2.0;
    img.model.f_max[5] = 20.0;
    img.winch[4].drum_radius_m = 0.04;
    img.winch[4].gear_ratio = 7.0;
    img.winch[4].rated_torque_nm = 1.25;
    img.winch[4].max_speed_mps = 1.5;
    img.winch[4].max_accel_mps2 = 3.0;
    img.winch[4].encoder_counts_per_rev = 65536;
    img.winch[4].node = 9;
    memcpy(img.buses[1].name, "vcan7", 6);
    img.buses[1].bitrate = 500000;
    img.buses[1].fd = 1;
    img.control.rate_hz = 250.0;
    img.control.heartbeat_timeout_ms = 40.0;
    img.control.bus_load_limit = 0.5;
    img.orientation.n[2] = 12;
    uint8_t bits[2][48];
    for (int k = 0; k < 48; k++) {
        bits[0][k] = (uint8_t)(37 * k + 11);
        bits[1][k] = (uint8_t)~bits[0][k];
    }
    img.workspace.bits = bits[0];
    img.interference.bits = bits[1];
    size_t len = 0;
    uint8_t *out = write_guarded(&img, &len);
    assert_int_equal(len, endless_test_image_size);
    assert_int_equal(endless_image_parse(out, len, &back, NULL), ENDLESS_OK);
    assert_int_equal(back.version, ENDLESS_IMAGE_VERSION);
    assert_string_equal(back.robot_name, "read-back");
    assert_true(back.platform_mass_kg == 2.5 && back.platform_com_m[2] == -0.125);
    assert_true(back.wrench[5] == 0.75 && back.cable_diameter_m == 0.006);
    assert_true(back.model.base[3][1] == -1.5 && back.model.platform[7][0] == 0.25);
    assert_true(back.model.f_min[5] == 2.0 && back.model.f_max[5] == 20.0);
    assert_memory_equal(&back.winch[4], &img.winch[4], sizeof img.winch[4]);
    assert_string_equal(back.buses[1].name, "vcan7");
    assert_int_equal(back.buses[1].bitrate, 500000);
    assert_int_equal(back.buses[1].fd, 1);
    assert_memory_equal(&back.control, &img.control, sizeof img.control);
    assert_memory_equal(&back.orientation, &img.orientation, sizeof img.orientation);
    assert_memory_equal(back.workspace.bits, bits[0], 48);
    assert_memory_equal(back.interference.bits, bits[1], 48);
    assert_true(back.workspace.origin_m[1] == img.workspace.origin_m[1]);
    free(out);
}

/* the writer refuses with the parser's reason and field, writes nothing, reports len 0 */
static void write_case(const endless_image_t *img, endless_status_t status,
                       endless_image_error_t reason, const char *field)
{
    uint8_t buf[4096];
    memset(buf, GUARD, sizeof buf);
    size_t len = 99;
    endless_image_fault_t f;
    const endless_status_t st = endless_image_write(img, buf, sizeof buf, &len, &f);
    if (st != status || f.reason != reason || strcmp(f.field, field) != 0) {
        fail_msg("expected %d / %s / %s, got %d / %s / %s", (int)status,
                 endless_image_error_str(reason), field, (int)st, endless_image_error_str(f.reason),
                 f.field);
    }
    assert_int_equal(len, 0);
    for (size_t k = 0; k < sizeof buf; k++) {
        /* untouched, or zeroed when the parser refused what was written */
        assert_true(buf[k] == GUARD || buf[k] == 0u);
    }
}

static void test_write_refusals(void **state)
{
    (void)state;
    endless_image_t good;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &good, NULL),
                     ENDLESS_OK);
    endless_image_t img = good;
    img.model.m = 6;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_FIELD, "robot.cable_count");
    img = good;
    img.n_buses = ENDLESS_IMAGE_MAX_BUSES + 1;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_FIELD, "robot.bus_count");
    img = good;
    img.workspace.nz = 0;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_MAP, "map.ws.cells");
    img = good;
    img.interference.nx = 7;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_MAP, "map.if.cells (grids differ)");
    img = good;
    img.workspace.bits = NULL;
    write_case(&img, ENDLESS_E_ARG, ENDLESS_IMAGE_E_ARG, "map.ws.bits");
    /* what only the parser knows: written, parsed, refused, zeroed */
    img = good;
    img.platform_mass_kg = NAN;
    write_case(&img, ENDLESS_E_NONFINITE, ENDLESS_IMAGE_E_NONFINITE, "robot.platform_mass_kg");
    img = good;
    img.winch[2].node = 0;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_FIELD, "cables[2].winch.node");
    img = good;
    memcpy(img.buses[0].name, "can 0", 6);
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_FIELD, "buses[0].name");
    img = good;
    img.workspace.origin_m[0] += 0.01;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_MAP, "map.ws.origin_m");
    img = good;
    img.model.f_min[4] = 50.0;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_MODEL, "cables[4] f_max");
    img = good;
    img.orientation.full_turn[0] = 1;
    write_case(&img, ENDLESS_E_RANGE, ENDLESS_IMAGE_E_FIELD, "orientation.full_turn[0]");
}

static void test_write_arguments_and_capacity(void **state)
{
    (void)state;
    endless_image_t img;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, NULL),
                     ENDLESS_OK);
    size_t need = 1;
    assert_int_equal(endless_image_write_size(NULL, &need), ENDLESS_E_ARG);
    assert_int_equal(need, 0);
    assert_int_equal(endless_image_write_size(&img, NULL), ENDLESS_E_ARG);
    assert_int_equal(endless_image_write_size(&img, &need), ENDLESS_OK);
    assert_int_equal(need, endless_test_image_size);

    uint8_t buf[4096];
    size_t len = 0;
    endless_image_fault_t f;
    assert_int_equal(endless_image_write(NULL, buf, sizeof buf, &len, &f), ENDLESS_E_ARG);
    assert_string_equal(f.field, "img");
    assert_int_equal(endless_image_write(&img, NULL, sizeof buf, &len, &f), ENDLESS_E_ARG);
    assert_string_equal(f.field, "buf");
    assert_int_equal(endless_image_write(&img, buf, sizeof buf, NULL, &f), ENDLESS_E_ARG);
    assert_string_equal(f.field, "len");
    assert_int_equal(endless_image_write(&img, buf, sizeof buf, &len, NULL), ENDLESS_OK);

    /* one byte short: nothing written, the size needed reported */
    memset(buf, GUARD, sizeof buf);
    assert_int_equal(endless_image_write(&img, buf, need - 1, &len, &f), ENDLESS_E_OVERFLOW);
    assert_int_equal(len, need);
    assert_int_equal(f.reason, ENDLESS_IMAGE_E_TRUNCATED);
    assert_string_equal(f.field, "cap");
    for (size_t k = 0; k < sizeof buf; k++) {
        assert_int_equal(buf[k], GUARD);
    }
    /* a larger buffer: exactly need bytes written, the rest untouched */
    assert_int_equal(endless_image_write(&img, buf, sizeof buf, &len, &f), ENDLESS_OK);
    assert_int_equal(len, need);
    assert_memory_equal(buf, endless_test_image, need);
    for (size_t k = need; k < sizeof buf; k++) {
        assert_int_equal(buf[k], GUARD);
    }
}

static void test_bits_from_cells(void **state)
{
    (void)state;
    uint8_t cells[13] = {1, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 2};
    uint8_t bits[3] = {GUARD, GUARD, GUARD};
    assert_int_equal(endless_image_bits_from_cells(cells, 13, bits, 2), ENDLESS_OK);
    assert_int_equal(bits[0], 0x89u); /* cells 0, 3, 7 */
    assert_int_equal(bits[1], 0x16u); /* cells 9, 10, 12; bits 13..15 zero */
    assert_int_equal(bits[2], GUARD);
    assert_int_equal(endless_image_bits_from_cells(cells, 13, bits, 1), ENDLESS_E_OVERFLOW);
    assert_int_equal(bits[0], 0x89u);
    assert_int_equal(endless_image_bits_from_cells(NULL, 13, bits, 2), ENDLESS_E_ARG);
    assert_int_equal(endless_image_bits_from_cells(cells, 13, NULL, 2), ENDLESS_E_ARG);
    assert_int_equal(endless_image_bits_from_cells(NULL, 0, NULL, 0), ENDLESS_OK);
    /* the parser's reading of the same bits */
    endless_image_map_t m = {{0, 0, 0}, 1.0, 13, 1, 1, bits};
    for (uint32_t i = 0; i < 13; i++) {
        assert_int_equal(endless_image_map_bit(&m, i, 0, 0), cells[i] != 0);
    }
}

/* Section 11 (cable model): an image without it has straight, rigid cables; the writer adds
 * it for a pulley or an EA, the parser gives the fields back and names each bad one. */
static void cable_case(const uint8_t *good, size_t len, uint32_t at, int cable, double v, int byte,
                       endless_image_error_t reason, const char *field)
{
    uint8_t *b = malloc(len);
    assert_non_null(b);
    memcpy(b, good, len);
    const uint32_t e = sec_offset(b, ENDLESS_IMAGE_SEC_CABLE) +
                       (uint32_t)cable * ENDLESS_IMAGE_CABLE_MODEL_SIZE + at;
    if (byte >= 0) {
        b[e] = (uint8_t)byte;
    } else {
        wr64(b + e, v);
    }
    fix_crc(b, len);
    expect_reject(b, len, reason,
                  reason == ENDLESS_IMAGE_E_NONFINITE ? ENDLESS_E_NONFINITE : ENDLESS_E_RANGE,
                  field);
    free(b);
}

static void test_cable_section(void **state)
{
    (void)state;
    endless_image_t img, back;
    assert_int_equal(endless_image_parse(endless_test_image, endless_test_image_size, &img, NULL),
                     ENDLESS_OK);
    for (int i = 0; i < img.model.m; i++) {
        assert_int_equal(img.model.pulley[i], 0);
        assert_true(img.model.pulley_radius_m[i] == 0.0 && img.ea_n[i] == 0.0);
    }
    const size_t plain = endless_test_image_size;
    /* cable 1: a pulley; cable 4: a pulley and an EA; cable 6: an EA only */
    img.model.pulley[1] = 1;
    img.model.pulley_axis[1][2] = -1.0;
    img.model.pulley_radius_m[1] = 0.025;
    img.model.pulley[4] = 1;
    img.model.pulley_axis[4][0] = 0.6;
    img.model.pulley_axis[4][1] = 0.8;
    img.model.pulley_radius_m[4] = 0.05;
    img.ea_n[4] = 20000.0;
    img.ea_n[6] = 1.0;
    size_t len = 0;
    uint8_t *out = write_guarded(&img, &len);
    assert_int_equal(len,
                     plain + 8u * ((16u + img.model.m * ENDLESS_IMAGE_CABLE_MODEL_SIZE + 7u) / 8u));
    assert_int_equal(endless_image_parse(out, len, &back, NULL), ENDLESS_OK);
    for (int i = 0; i < img.model.m; i++) {
        assert_int_equal(back.model.pulley[i], img.model.pulley[i]);
        assert_memory_equal(back.model.pulley_axis[i], img.model.pulley_axis[i],
                            3 * sizeof(double));
        assert_true(back.model.pulley_radius_m[i] == img.model.pulley_radius_m[i]);
        assert_true(back.ea_n[i] == img.ea_n[i]);
    }
    const uint32_t e = sec_entry(out, ENDLESS_IMAGE_SEC_CABLE);
    assert_int_equal(rd32(out + e + 8), img.model.m * ENDLESS_IMAGE_CABLE_MODEL_SIZE);

    const uint32_t P = ENDLESS_IMAGE_CABLE_MODEL_PULLEY, A = ENDLESS_IMAGE_CABLE_MODEL_AXIS;
    const uint32_t R = ENDLESS_IMAGE_CABLE_MODEL_RADIUS, EA = ENDLESS_IMAGE_CABLE_MODEL_EA;
    const endless_image_error_t F = ENDLESS_IMAGE_E_FIELD;
    cable_case(out, len, P, 1, 0, 2, F, "cables[1].pulley (flag 0 or 1)");
    cable_case(out, len, ENDLESS_IMAGE_CABLE_MODEL_RESERVED + 3u, 1, 0, 1, F,
               "cables[1].cable_model.reserved");
    cable_case(out, len, A + 16u, 1, -0.9, -1, F, "cables[1].pulley.axis (not unit)");
    cable_case(out, len, A, 1, 1.5, -1, F, "cables[1].pulley.axis");
    cable_case(out, len, A + 8u, 4, NAN, -1, ENDLESS_IMAGE_E_NONFINITE, "cables[4].pulley.axis");
    cable_case(out, len, R, 1, 5e-4, -1, F, "cables[1].pulley.radius_m");
    cable_case(out, len, R, 1, 1.5, -1, F, "cables[1].pulley.radius_m");
    cable_case(out, len, R, 0, 0.02, -1, F, "cables[0].pulley (0 with an axis)");
    cable_case(out, len, A, 0, 1.0, -1, F, "cables[0].pulley (0 with an axis)");
    cable_case(out, len, EA, 6, 0.5, -1, F, "cables[6].ea_n (0 or [1, 1e9])");
    cable_case(out, len, EA, 6, -1.0, -1, F, "cables[6].ea_n");
    cable_case(out, len, EA, 6, 2e9, -1, F, "cables[6].ea_n");
    cable_case(out, len, EA, 6, INFINITY, -1, ENDLESS_IMAGE_E_NONFINITE, "cables[6].ea_n");
    /* a section of the wrong size */
    uint8_t *b = malloc(len);
    assert_non_null(b);
    memcpy(b, out, len);
    wr32(b + e + 8, ENDLESS_IMAGE_CABLE_MODEL_SIZE);
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, "section.cable");
    /* version 1 does not know the section */
    memcpy(b, out, len);
    wr32(b + 8, 1u);
    fix_crc(b, len);
    expect_reject(b, len, ENDLESS_IMAGE_E_SECTION, ENDLESS_E_RANGE, NULL);
    free(b);
    free(out);
    /* without a pulley or an EA the writer leaves the section out: the image of before */
    memset(img.model.pulley, 0, sizeof img.model.pulley);
    memset(img.model.pulley_axis, 0, sizeof img.model.pulley_axis);
    memset(img.model.pulley_radius_m, 0, sizeof img.model.pulley_radius_m);
    memset(img.ea_n, 0, sizeof img.ea_n);
    expect_same_bytes(endless_test_image, endless_test_image_size, &img,
                      "z12-small, no cable model");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_known_value),
        cmocka_unit_test(test_golden_parses),
        cmocka_unit_test(test_truncated_at_every_length),
        cmocka_unit_test(test_longer_buffer_is_size_error),
        cmocka_unit_test(test_every_single_bit_flip),
        cmocka_unit_test(test_wrong_magic),
        cmocka_unit_test(test_future_and_zero_version),
        cmocka_unit_test(test_crc_mismatch),
        cmocka_unit_test(test_section_table),
        cmocka_unit_test(test_nonfinite_fields),
        cmocka_unit_test(test_field_ranges),
        cmocka_unit_test(test_model_fault),
        cmocka_unit_test(test_map_mismatch),
        cmocka_unit_test_setup_teardown(test_position_queries, q_setup, q_teardown),
        cmocka_unit_test_setup_teardown(test_path_query, q_setup, q_teardown),
        cmocka_unit_test_setup_teardown(test_orientation_at, q_setup, q_teardown),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_write_golden_identical),
        cmocka_unit_test(test_write_read_back),
        cmocka_unit_test(test_write_refusals),
        cmocka_unit_test(test_write_arguments_and_capacity),
        cmocka_unit_test(test_bits_from_cells),
        cmocka_unit_test(test_drives_section),
        cmocka_unit_test(test_safety_section),
        cmocka_unit_test(test_cable_section),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
