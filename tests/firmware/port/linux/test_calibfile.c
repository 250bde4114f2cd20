/* The calibration file (firmware/port/linux/calibfile.h): what the writer writes the parser
 * reads back equal; each bad file is refused with one sentence naming its line; the check
 * against the image refuses another robot, image, cable count or bus/node and leaves the image
 * untouched, and otherwise puts the home counts and all four identity fields into it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "calibfile.h"

static void sample(endless_calib_t *c)
{
    memset(c, 0, sizeof *c);
    strcpy(c->robot_name, "endless-z12");
    c->image_crc32 = 0x2144DF1Cu;
    const double pose[6] = {0.1, -0.2, 1.5, 0.01, -0.02, 3.0};
    memcpy(c->pose, pose, sizeof pose);
    c->m = 12;
    for (uint8_t i = 0; i < 12; i++) {
        c->cable[i].bus = (uint8_t)(i / 4u);
        c->cable[i].node = (uint8_t)(i % 4u + 1u);
        c->cable[i].identity[0] = 0x000000E5u;
        c->cable[i].identity[1] = 0x00402001u;
        c->cable[i].identity[2] = 0x00010000u + i;
        c->cable[i].identity[3] = 0xE5000000u + i * 7919u;
        c->cable[i].home_cnt = (int32_t)(i % 2u ? -1 : 1) * (int32_t)(i * 123457u);
    }
    c->cable[11].home_cnt = -(1 << 30);
}

static size_t write_sample(char *buf, size_t cap)
{
    endless_calib_t c;
    sample(&c);
    size_t len = 0;
    assert_int_equal(endless_calib_format(&c, buf, cap, &len), ENDLESS_OK);
    return len;
}

static void test_round_trip(void **state)
{
    (void)state;
    char buf[ENDLESS_CALIB_MAX_BYTES];
    const size_t len = write_sample(buf, sizeof buf);
    assert_int_equal(strlen(buf), len);
    endless_calib_t want, got;
    sample(&want);
    endless_calib_error_t err;
    assert_int_equal(endless_calib_parse(buf, len, &got, &err), ENDLESS_OK);
    assert_memory_equal(&want, &got, sizeof want);
    /* CRLF line ends, comments and blank lines are read too */
    char crlf[2 * ENDLESS_CALIB_MAX_BYTES];
    size_t n = 0;
    n += (size_t)sprintf(crlf, "# a comment\r\n\r\n");
    for (size_t k = 0; k < len; k++) {
        if (buf[k] == '\n') {
            crlf[n++] = '\r';
        }
        crlf[n++] = buf[k];
    }
    assert_int_equal(endless_calib_parse(crlf, n, &got, &err), ENDLESS_OK);
    assert_memory_equal(&want, &got, sizeof want);
    /* a small buffer is an overflow, never a cut file */
    size_t l2 = 0;
    assert_int_equal(endless_calib_format(&want, buf, len, &l2), ENDLESS_E_OVERFLOW);
    assert_int_equal(endless_calib_format(&want, buf, len + 1u, &l2), ENDLESS_OK);
}

static void test_format_refuses(void **state)
{
    (void)state;
    char buf[ENDLESS_CALIB_MAX_BYTES];
    size_t len = 0;
    endless_calib_t c;
    sample(&c);
    c.pose[4] = NAN;
    assert_int_equal(endless_calib_format(&c, buf, sizeof buf, &len), ENDLESS_E_NONFINITE);
    sample(&c);
    c.cable[3].home_cnt = (1 << 30) + 1;
    assert_int_equal(endless_calib_format(&c, buf, sizeof buf, &len), ENDLESS_E_RANGE);
    sample(&c);
    c.cable[3].node = 0;
    assert_int_equal(endless_calib_format(&c, buf, sizeof buf, &len), ENDLESS_E_RANGE);
    sample(&c);
    c.m = 0;
    assert_int_equal(endless_calib_format(&c, buf, sizeof buf, &len), ENDLESS_E_ARG);
    sample(&c);
    strcpy(c.robot_name, "two words");
    assert_int_equal(endless_calib_format(&c, buf, sizeof buf, &len), ENDLESS_E_ARG);
    assert_int_equal(endless_calib_format(NULL, buf, sizeof buf, &len), ENDLESS_E_ARG);
}

/* the sample with line `line` (1-based) replaced by `with` (NULL: removed); parsed */
static endless_status_t edited(int line, const char *with, endless_calib_error_t *err)
{
    char buf[ENDLESS_CALIB_MAX_BYTES];
    const size_t len = write_sample(buf, sizeof buf);
    char out[2 * ENDLESS_CALIB_MAX_BYTES];
    size_t n = 0;
    int at = 1;
    for (size_t k = 0; k < len;) {
        const char *nl = memchr(buf + k, '\n', len - k);
        const size_t l = (size_t)(nl - (buf + k)) + 1u;
        if (at == line) {
            if (with != NULL) {
                n += (size_t)sprintf(out + n, "%s\n", with);
            }
        } else {
            memcpy(out + n, buf + k, l);
            n += l;
        }
        k += l;
        at++;
    }
    endless_calib_t c;
    const endless_status_t st = endless_calib_parse(out, n, &c, err);
    if (st != ENDLESS_OK) {
        endless_calib_t zero;
        memset(&zero, 0, sizeof zero);
        assert_memory_equal(&c, &zero, sizeof c); /* nothing half-read */
    }
    return st;
}

static void bad(int line, const char *with, endless_status_t want, uint32_t at, const char *text)
{
    endless_calib_error_t err;
    const endless_status_t st = edited(line, with, &err);
    if (st != want || err.line != at || strstr(err.text, text) == NULL ||
        strchr(err.text, '\n') != NULL) {
        fail_msg("line %d -> '%s': status %d line %u '%s', want %d line %u '%s'", line,
                 with ? with : "(removed)", st, err.line, err.text, want, at, text);
    }
}

static void test_bad_files(void **state)
{
    (void)state;
    /* line 1 version, 2 comment, 3 robot, 4 image_crc32, 5 pose, 6 cables, 7.. cable 1.. */
    bad(1, "endless-image 1", ENDLESS_E_VERSION, 1, "line 1: not a calibration file");
    bad(1, "endless-calibration 2", ENDLESS_E_VERSION, 1, "version '2', this firmware reads");
    bad(3, "robot", ENDLESS_E_RANGE, 3, "line 3: 'robot' takes 1 value, found 0");
    bad(3, "robot a-name-longer-than-thirty-one-chars", ENDLESS_E_RANGE, 3, "longer than 31");
    bad(3, NULL, ENDLESS_E_RANGE, 17, "no 'robot' line");
    bad(4, "image_crc32 12345678", ENDLESS_E_RANGE, 4, "not a 32-bit hex number");
    bad(4, "image_crc32 0x123456789", ENDLESS_E_RANGE, 4, "not a 32-bit hex number");
    bad(5, "pose 0 0 1.5 0 0 nan", ENDLESS_E_RANGE, 5, "pose value 6 'nan' is not a finite");
    bad(5, "pose 0 0 1.5", ENDLESS_E_RANGE, 5, "'pose' takes 6 values, found 3");
    bad(6, "cables 99", ENDLESS_E_RANGE, 6, "cables '99' is not a count in 1..");
    bad(6, "cables 11", ENDLESS_E_RANGE, 18, "more cable lines than 'cables 11'");
    bad(6, NULL, ENDLESS_E_RANGE, 6, "a cable line before the 'cables M' line");
    bad(8, NULL, ENDLESS_E_RANGE, 8, "cable '3', expected cable 2");
    bad(18, NULL, ENDLESS_E_RANGE, 17, "11 cable lines, 'cables 12' says 12");
    bad(7, "robot endless-z9", ENDLESS_E_RANGE, 7, "a second 'robot' line");
    bad(7, "home 1", ENDLESS_E_RANGE, 7, "unknown record 'home'");
    bad(7, "cable 1 bus 0 node 0 vendor 0x1 product 0x2 revision 0x3 serial 0x4 home_cnt 5",
        ENDLESS_E_RANGE, 7, "cable 1: node '0' is not an integer in 1..127");
    bad(7, "cable 1 bus 9 node 1 vendor 0x1 product 0x2 revision 0x3 serial 0x4 home_cnt 5",
        ENDLESS_E_RANGE, 7, "cable 1: bus '9' is not an integer in 0..");
    bad(7, "cable 1 bus 0 node 1 vendor 0x1 product 0x2 revision 0x3 serial 4x home_cnt 5",
        ENDLESS_E_RANGE, 7, "cable 1: serial '4x' is not an integer");
    bad(7,
        "cable 1 bus 0 node 1 vendor 0x1 product 0x2 revision 0x3 serial 0x4 home_cnt 1073741825",
        ENDLESS_E_RANGE, 7, "home_cnt '1073741825' is not an integer in -1073741824..1073741824");
    bad(7, "cable 1 bus 0 node 1 vendor 0x1 product 0x2 revision 0x3 home_cnt 5 serial 0x4",
        ENDLESS_E_RANGE, 7, "cable 1: field 13 is 'home_cnt', expected 'serial'");
    bad(7, "cable 1 bus 0 node 1 vendor 0x1", ENDLESS_E_RANGE, 7, "a cable line has 16 fields");
    bad(7, "cable 1  bus 0", ENDLESS_E_RANGE, 7, "two spaces or a leading space");
    bad(7, "robot x ", ENDLESS_E_RANGE, 7, "trailing space");
    bad(7, "cable 1 bus 0 node 1 vendor 0x1 product 0x2 revision 0x3 serial 0x4 home_cnt \xc3\xa9",
        ENDLESS_E_RANGE, 7, "column 78: byte 0xC3 is not printable ASCII");
    endless_calib_error_t err;
    endless_calib_t c;
    assert_int_equal(endless_calib_parse("", 0, &c, &err), ENDLESS_E_VERSION);
    assert_non_null(strstr(err.text, "no 'endless-calibration' line"));
    assert_int_equal(endless_calib_parse(NULL, 0, &c, &err), ENDLESS_E_ARG);
}

static void image(endless_image_t *img)
{
    memset(img, 0, sizeof *img);
    strcpy(img->robot_name, "endless-z12");
    img->model.m = 12;
    for (uint8_t i = 0; i < 12; i++) {
        img->winch[i].bus = (uint8_t)(i / 4u);
        img->winch[i].node = (uint8_t)(i % 4u + 1u);
        img->drive[i].home_cnt = 17;
        img->drive[i].id_check = ENDLESS_IMAGE_ID_VENDOR;
        img->drive[i].vendor_id = 0x000000E5u;
    }
}

static void refused(const endless_calib_t *c, uint32_t crc, const char *text)
{
    endless_image_t img, before;
    image(&img);
    before = img;
    endless_calib_error_t err;
    assert_int_equal(endless_calib_apply(c, crc, &img, &err), ENDLESS_E_RANGE);
    if (strstr(err.text, text) == NULL) {
        fail_msg("'%s' lacks '%s'", err.text, text);
    }
    assert_memory_equal(&img, &before, sizeof img);
}

static void test_apply(void **state)
{
    (void)state;
    endless_calib_t c;
    sample(&c);
    endless_image_t img;
    image(&img);
    endless_calib_error_t err;
    assert_int_equal(endless_calib_apply(&c, 0x2144DF1Cu, &img, &err), ENDLESS_OK);
    for (int i = 0; i < 12; i++) {
        assert_int_equal(img.drive[i].home_cnt, c.cable[i].home_cnt);
        assert_int_equal(img.drive[i].id_check, 15);
        assert_int_equal(img.drive[i].vendor_id, c.cable[i].identity[0]);
        assert_int_equal(img.drive[i].product_code, c.cable[i].identity[1]);
        assert_int_equal(img.drive[i].revision, c.cable[i].identity[2]);
        assert_int_equal(img.drive[i].serial, c.cable[i].identity[3]);
    }
    refused(&c, 0x2144DF1Du, "made with image CRC-32 0x2144DF1C, this image is 0x2144DF1D");
    strcpy(c.robot_name, "endless-z9");
    refused(&c, 0x2144DF1Cu, "made for robot 'endless-z9', the image is robot 'endless-z12'");
    sample(&c);
    c.m = 11;
    refused(&c, 0x2144DF1Cu, "has 11 cables, the image 12");
    sample(&c);
    c.cable[5].node = 3; /* two nodes swapped in the file */
    c.cable[6].node = 2;
    refused(&c, 0x2144DF1Cu, "cable 6: bus 1 node 3, the image has bus 1 node 2");
    assert_int_equal(endless_calib_apply(NULL, 0, &img, &err), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_format_refuses),
        cmocka_unit_test(test_bad_files),
        cmocka_unit_test(test_apply),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
