/* The calibration file: the drives' count offsets measured at a known pose (`endless-fw
 * --calibrate`), tied to the drives' identities and to the robot image. The one definition of
 * the format (docs/flashing.md, "Calibration"); text, one record per line:
 *
 *   endless-calibration 1
 *   robot NAME                       the image's robot name
 *   image_crc32 0xXXXXXXXX           CRC-32 of the whole image file it was measured with
 *   pose X Y Z ROLL PITCH YAW        the known pose [m, rad] (information for the reader)
 *   cables M
 *   cable I bus B node N vendor 0xV product 0xP revision 0xR serial 0xS home_cnt H
 *                                    one per cable, I = 1..M in order
 *
 * Fields are separated by single spaces; '#' starts a comment line; blank lines are ignored.
 * home_cnt is the drive's count at zero cable length (the drive profile's home_cnt, which the
 * calibration replaces), |home_cnt| <= 2^30. Hosted C (stdio), no heap; start-up only. */
#ifndef ENDLESS_PORT_CALIBFILE_H
#define ENDLESS_PORT_CALIBFILE_H

#include <stddef.h>
#include <stdint.h>

#include "endless/image.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_CALIB_VERSION 1u
#define ENDLESS_CALIB_HOME_MAX (1l << 30) /* |home_cnt| bound, as the image's */
#define ENDLESS_CALIB_TEXT_LEN 160u
/* the largest file endless_calib_format writes (12 cables: about 1.5 kB) */
#define ENDLESS_CALIB_MAX_BYTES (256u + 160u * ENDLESS_MAX_CABLES)

typedef struct {
    uint8_t bus;
    uint8_t node;
    uint32_t identity[4]; /* 0x1018:01..04: vendor id, product code, revision, serial */
    int32_t home_cnt;     /* the count at zero cable length */
} endless_calib_cable_t;

typedef struct {
    char robot_name[ENDLESS_IMAGE_NAME_LEN];
    uint32_t image_crc32;
    double pose[6]; /* x, y, z [m], roll, pitch, yaw [rad] */
    uint8_t m;
    endless_calib_cable_t cable[ENDLESS_MAX_CABLES];
} endless_calib_t;

/* Where a parse or a check failed: line (1-based, 0 when not about a line) and one sentence. */
typedef struct {
    uint32_t line;
    char text[ENDLESS_CALIB_TEXT_LEN];
} endless_calib_error_t;

/* Parse text[0, len) (need not be NUL-terminated). Returns ENDLESS_OK, ENDLESS_E_ARG (NULL),
 * ENDLESS_E_VERSION (not a calibration file or another version), ENDLESS_E_RANGE (any other
 * fault: a missing, unknown, repeated or malformed line or field, a value out of range, a
 * cable count or order that does not match); err (may be NULL) names the line and what was
 * wrong. On failure *out is zeroed. O(len). */
endless_status_t endless_calib_parse(const char *text, size_t len, endless_calib_t *out,
                                     endless_calib_error_t *err);

/* Write c as the text above into buf[0, cap), NUL-terminated; *len = bytes without the NUL.
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, m = 0 or > ENDLESS_MAX_CABLES, a robot name that is
 * empty or has a space or control character), ENDLESS_E_NONFINITE (pose), ENDLESS_E_RANGE
 * (a home_cnt beyond 2^30, a node outside 1..127), ENDLESS_E_OVERFLOW (cap too small); buf
 * holds nothing valid on failure. What it writes, endless_calib_parse reads back equal. */
endless_status_t endless_calib_format(const endless_calib_t *c, char *buf, size_t cap, size_t *len);

/* Check c against the image img (file CRC image_crc32) and put its home counts and identities
 * into img's drive profiles: home_cnt replaced, all four identity fields expected and
 * compared at start-up (so a swapped or replaced drive is refused by its 0x1018).
 * Refused: another robot name or image CRC, another cable count, a cable whose bus or node is
 * not the image's. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE (a mismatch:
 * err says which, img untouched). Start-up, before endless_fw_init. */
endless_status_t endless_calib_apply(const endless_calib_t *c, uint32_t image_crc32,
                                     endless_image_t *img, endless_calib_error_t *err);

#ifdef __cplusplus
}
#endif

#endif
