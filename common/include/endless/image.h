/* Robot image: the one binary the firmware is configured from (written by `endless pack`
 * through endless_image_write).
 *
 * Layout, byte by byte: endless/image_layout.h (meaning: docs/robot-image.md). Little-endian;
 * magic, format version, section table, robot model, winches, buses, control parameters, the
 * orientation set of the maps, the workspace map and the interference map (bit grids over
 * the frame box), CRC-32.
 *
 * The parser and the writer use no heap: the parsed view holds plain values copied out of the
 * image, and the map bit arrays point into the caller's buffer, which must outlive the view
 * and stay unchanged. Work is bounded by the image size (one CRC pass plus O(m^2) model checks).
 * Start-up or host; never in the control loop (the queries below are loop-safe). */
#ifndef ENDLESS_IMAGE_H
#define ENDLESS_IMAGE_H

#include <stddef.h>
#include <stdint.h>

#include "endless/config.h"
#include "endless/image_layout.h"
#include "endless/model.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Why an image was refused: one reason per check, so tests and messages can tell them apart. */
typedef enum {
    ENDLESS_IMAGE_OK = 0,
    ENDLESS_IMAGE_E_ARG,       /* NULL buffer/output */
    ENDLESS_IMAGE_E_TRUNCATED, /* buffer shorter than the header or than the declared size */
    ENDLESS_IMAGE_E_MAGIC,     /* wrong magic */
    ENDLESS_IMAGE_E_VERSION,   /* format version not supported (future or zero) */
    ENDLESS_IMAGE_E_SIZE,      /* declared total size differs from the buffer length */
    ENDLESS_IMAGE_E_CRC,       /* CRC-32 mismatch */
    ENDLESS_IMAGE_E_SECTION,   /* section table: bad id, bounds, overlap or alignment */
    ENDLESS_IMAGE_E_FIELD,     /* a field value out of its range (names the field) */
    ENDLESS_IMAGE_E_NONFINITE, /* NaN or infinity in a float field (names the field) */
    ENDLESS_IMAGE_E_MODEL,     /* the model fails endless_model_validate_f64 */
    ENDLESS_IMAGE_E_MAP        /* map dimensions or origin do not match the frame box / bit count */
} endless_image_error_t;

/* Where parsing failed: reason, status, a field name ("cables[3].winch.node", "map.ws.nx", ...),
 * cable index or -1, and the byte offset of the offending field (or 0). */
typedef struct {
    endless_image_error_t reason;
    endless_status_t status;
    char field[48];
    int16_t cable;
    uint32_t offset;
} endless_image_fault_t;

typedef struct {
    uint8_t bus;                    /* index into endless_image_t.buses */
    uint8_t node;                   /* CANopen node id 1..127, unique per bus */
    double drum_radius_m;           /* > 0 */
    double gear_ratio;              /* motor revolutions per drum revolution, > 0 */
    int32_t encoder_counts_per_rev; /* motor encoder, > 0 */
    double rated_torque_nm;         /* motor rated torque (0x6076), > 0 */
    double max_speed_mps;           /* cable speed limit of the winch, > 0 */
    double max_accel_mps2;          /* > 0 */
} endless_image_winch_t;

typedef struct {
    char name[ENDLESS_IMAGE_BUS_NAME_LEN]; /* NUL-terminated, e.g. "can0" */
    uint32_t bitrate;                      /* nominal bit rate [bit/s] */
    uint8_t fd;                            /* 1 when the bus runs CAN FD */
    uint32_t fd_data_bitrate;              /* section 8: FD data phase [bit/s], 0 = nominal */
} endless_image_bus_t;

/* One extra SDO write of a drive profile (section 8). */
typedef struct {
    uint16_t index;
    uint8_t subindex;
    uint8_t size; /* 1, 2 or 4 bytes */
    uint32_t value;
} endless_image_sdo_t;

/* The drive profile of one cable (section 8; defaults when the section is absent). */
typedef struct {
    uint32_t vendor_id; /* 0x1018:01 .. :04 expected, compared where id_check says */
    uint32_t product_code;
    uint32_t revision;
    uint32_t serial;
    uint8_t id_check;  /* ENDLESS_IMAGE_ID_* bits */
    uint8_t polarity;  /* ENDLESS_IMAGE_REVERSE_* bits; 0: counts and torque grow paying out */
    uint8_t rpdo_type; /* RPDO1 transmission type 1..240, 0 = 1 */
    uint8_t tpdo_type; /* TPDO1 transmission type 1..240, 0 = 1 */
    uint8_t n_sdo;     /* extra SDO writes, 0..ENDLESS_IMAGE_DRIVE_MAX_SDO */
    int32_t home_cnt;  /* the drive's count at zero cable length */
    endless_image_sdo_t sdo[ENDLESS_IMAGE_DRIVE_MAX_SDO];
} endless_image_drive_t;

#define ENDLESS_IMAGE_ID_VENDOR 1u
#define ENDLESS_IMAGE_ID_PRODUCT 2u
#define ENDLESS_IMAGE_ID_REVISION 4u
#define ENDLESS_IMAGE_ID_SERIAL 8u
#define ENDLESS_IMAGE_REVERSE_POSITION 1u
#define ENDLESS_IMAGE_REVERSE_TORQUE 2u

/* A zeroed endless_image_drive_t is the profile of a drive without section 8: no identity
 * check, counts and torque growing as the cable pays out, home 0, transmission types 1, no
 * extra SDO. */

typedef struct {
    double rate_hz;              /* control loop rate */
    double max_cable_speed_mps;  /* safety limit on every cable */
    double tracking_tolerance_m; /* pose error limit (FK on measured lengths) */
    double heartbeat_timeout_ms; /* consumer heartbeat timeout per drive */
    double bus_load_limit;       /* (0, 1]: worst-case load refused above this */
} endless_image_control_t;

/* The orientation set the maps hold for: roll x pitch x yaw, each n samples from min with
 * step (max - min) / n when the range is a full turn ("yaw:N": [-pi, pi), n samples),
 * otherwise (max - min) / (n - 1) (ends included); n = 1 means the single value min. */
typedef struct {
    double min_rad[3];
    double max_rad[3];
    uint16_t n[3];
    uint8_t full_turn[3]; /* 1: the range is [min, min + 2 pi) sampled without its end */
} endless_image_orientation_t;

/* A bit grid over the frame box: cell (i, j, k) has centre origin_m + (i, j, k) * cell_m,
 * bit index i + nx * (j + ny * k), bit b of byte b / 8 is (b % 8) (LSB first). */
typedef struct {
    double origin_m[3]; /* centre of cell (0, 0, 0), world frame */
    double cell_m;      /* > 0 */
    uint16_t nx, ny, nz;
    const uint8_t *bits; /* into the caller's image buffer; (nx*ny*nz + 7) / 8 bytes */
} endless_image_map_t;

/* ---- section 9 SAFETY: per-cable brake. An image without the section (or a cable without
 * a brake) gets the default of zeros: the drive manages its own brake (ENDLESS_IMAGE_BRAKE_DRIVE).
 */
#define ENDLESS_IMAGE_BRAKE_DRIVE 0u       /* the drive applies its brake itself at power-off */
#define ENDLESS_IMAGE_BRAKE_CONTROLWORD 1u /* applied while controlword bit 14 is set */
#define ENDLESS_IMAGE_BRAKE_OUTPUT 2u      /* applied while 0x60FE sub 1 bit 0 is set */
typedef struct {
    uint8_t mode;        /* ENDLESS_IMAGE_BRAKE_* */
    uint16_t engage_ms;  /* from the command to a holding brake; 0 with BRAKE_DRIVE */
    uint16_t release_ms; /* from the command to an open brake; 0 with BRAKE_DRIVE */
} endless_image_brake_t;
/* The measured-force monitor's defaults, for a cable whose monitor is not given (the one
 * place of these numbers: the firmware and the host read them here): slack below
 * f_min - SLACK_FRACTION f_min, overload above f_max + OVERLOAD_FRACTION f_max, a first-order
 * low-pass of FILTER_MS. */
#define ENDLESS_IMAGE_FM_DEFAULT_SLACK_FRACTION 0.5
#define ENDLESS_IMAGE_FM_DEFAULT_OVERLOAD_FRACTION 0.2
#define ENDLESS_IMAGE_FM_DEFAULT_FILTER_MS 20.0
/* the measured-force monitor of a cable (section 9 SAFETY); given 0: the defaults above and
 * the other fields 0 */
typedef struct {
    uint8_t given;
    double slack_margin_n;    /* slack below f_min - slack_margin_n: [0, f_min] */
    double overload_margin_n; /* overload above f_max + overload_margin_n: [0, f_max] */
    double filter_ms;         /* first-order low-pass of the measured force: one loop period
                                 (1000 / rate_hz) .. 1000 */
} endless_image_force_monitor_t;

typedef struct {
    uint32_t version;
    char robot_name[ENDLESS_IMAGE_NAME_LEN];
    endless_model_f64_t model; /* anchors and force limits, validated */
    endless_image_winch_t winch[ENDLESS_MAX_CABLES];
    endless_image_drive_t drive[ENDLESS_MAX_CABLES]; /* section 8, or the defaults */
    uint8_t n_buses;
    endless_image_bus_t buses[ENDLESS_IMAGE_MAX_BUSES];
    endless_image_control_t control;
    double platform_mass_kg;
    double platform_com_m[3];
    double wrench[6]; /* applied wrench [N, N m] */
    double frame_min_m[3];
    double frame_max_m[3];
    double cable_diameter_m;
    endless_image_orientation_t orientation;
    endless_image_map_t workspace;    /* bit set: the cell is in the total-orientation workspace */
    endless_image_map_t interference; /* bit set: the cell is free of cable-cable interference */
    endless_image_brake_t brake[ENDLESS_MAX_CABLES]; /* section 9 SAFETY (zeros without it) */
    endless_image_force_monitor_t force_monitor[ENDLESS_MAX_CABLES]; /* section 9 SAFETY */
    /* optional (section 10, version >= 2; bits NULL: none): bit set: every pose of the cell is
     * proved feasible for the whole orientation set; the grid of the workspace map */
    endless_image_map_t certified;
    /* optional (section 11 CABLE, version >= 2): the pulleys are in model (pulley,
     * pulley_axis, pulley_radius_m; all zero without the section); ea_n: axial stiffness
     * E A [N] per cable, 0 = rigid (the default). The writer writes the section when some
     * cable has a pulley or ea_n > 0. */
    double ea_n[ENDLESS_MAX_CABLES];
} endless_image_t;

/* Parse and validate an image. buf/len: the whole image (the view points into buf).
 * Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_RANGE (truncated, size, section, field, map),
 * ENDLESS_E_CRC, ENDLESS_E_VERSION (bad magic or version), ENDLESS_E_NONFINITE, or the
 * model's status (reason ENDLESS_IMAGE_E_MODEL);
 * fault (may be NULL) says which check failed. On failure *out is zeroed. */
endless_status_t endless_image_parse(const uint8_t *buf, size_t len, endless_image_t *out,
                                     endless_image_fault_t *fault);

/* Bytes endless_image_write needs for img: header, table, the eight sections and the
 * certified map when img->certified.bits is not NULL, the cable model when a cable has a
 * pulley or an EA (each padded to
 * ENDLESS_IMAGE_ALIGN) and the CRC, from img->model.m, img->n_buses and the workspace map's
 * nx, ny, nz. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE (a cable count,
 * bus count or map size the format cannot hold, or an interference map whose grid is not the
 * workspace map's: *size = 0). O(1); anywhere. */
endless_status_t endless_image_write_size(const endless_image_t *img, size_t *size);

/* Serialise img into buf[0, cap) as `endless pack` does: the eight sections in id order, then
 * section 10 when img->certified.bits is not NULL (its grid must be the workspace map's),
 * section 11 when a cable has a pulley or an EA, all
 * reserved and padding bytes zero, the CRC last. Written: every field of img that the parser
 * fills (robot_name and bus names up to their NUL), the maps' origin, cell, dimensions and
 * bits ((nx ny nz + 7) / 8 bytes from map.bits, LSB first); img->version is not read (the
 * writer writes ENDLESS_IMAGE_VERSION). The result is then parsed, so that an image the
 * firmware would refuse is never handed out: the writer checks its input with the parser's
 * own rules and names the field as endless_image_parse does.
 * Returns ENDLESS_OK (*len = bytes written), ENDLESS_E_ARG (NULL img, buf, len or map bits),
 * ENDLESS_E_RANGE (see endless_image_write_size), ENDLESS_E_OVERFLOW (cap smaller than
 * endless_image_write_size: buf untouched, *len = the size needed), or any
 * status of endless_image_parse on the result (buf[0, size) zeroed, *len = 0). On the other
 * failures *len = 0 and buf is untouched. fault (may be NULL) names the field as the parser
 * does (reason ENDLESS_IMAGE_E_ARG for NULL, E_TRUNCATED for a small cap).
 * Stack: one endless_image_t for the check. O(size); host or start-up, not the control loop. */
endless_status_t endless_image_write(const endless_image_t *img, uint8_t *buf, size_t cap,
                                     size_t *len, endless_image_fault_t *fault);

/* Pack one byte per cell (cells[b] != 0: bit b set, x fastest) into a map bit array of
 * (n + 7) / 8 bytes, LSB first, unused bits of the last byte 0. Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL with n > 0), ENDLESS_E_OVERFLOW (cap < (n + 7) / 8: bits untouched).
 * O(n); host or start-up. */
endless_status_t endless_image_bits_from_cells(const uint8_t *cells, size_t n, uint8_t *bits,
                                               size_t cap);

/* Short name of a reason ("bad magic", "CRC mismatch", ...); never NULL. */
const char *endless_image_error_str(endless_image_error_t reason);

/* CRC-32 (IEEE 802.3, reflected, init and final xor 0xFFFFFFFF) of n bytes. */
uint32_t endless_image_crc32(const uint8_t *data, size_t n);

/* Verdict of a position query. */
typedef enum {
    ENDLESS_IMAGE_POS_OK = 0,        /* inside both maps (conservative, docs/robot-image.md) */
    ENDLESS_IMAGE_POS_OUTSIDE_FRAME, /* outside the map grid */
    ENDLESS_IMAGE_POS_NOT_WORKSPACE, /* a cell it touches is not in the workspace map */
    ENDLESS_IMAGE_POS_INTERFERENCE,  /* a cell it touches is not interference-free */
    ENDLESS_IMAGE_POS_NOT_CERTIFIED  /* the image has a certified map, and a cell it touches
                                        is not certified inside */
} endless_image_pos_t;

/* Is position p [m, world frame] in the workspace and interference-free maps (and in the
 * certified map when the image has one), for every orientation of the image's set? O(1); control
 * loop. ENDLESS_E_ARG (NULL), ENDLESS_E_NONFINITE (p not finite: *verdict = OUTSIDE_FRAME). */
endless_status_t endless_image_check_position(const endless_image_t *img, const double p_m[3],
                                              endless_image_pos_t *verdict);

/* Check n sampled positions (p_m[i][0..2]) before motion. On the first sample that is not
 * ENDLESS_IMAGE_POS_OK, *first_bad = its index and *verdict its verdict; when all pass,
 * *first_bad = n and *verdict = OK. O(n). Start-up. ENDLESS_E_ARG, ENDLESS_E_NONFINITE. */
endless_status_t endless_image_check_path(const endless_image_t *img, const double (*p_m)[3],
                                          size_t n, size_t *first_bad,
                                          endless_image_pos_t *verdict);

/* Bit (i, j, k) of a parsed map: 1 or 0; 0 for indices outside the grid or a NULL map.
 * O(1); control loop. */
int endless_image_map_bit(const endless_image_map_t *map, uint32_t i, uint32_t j, uint32_t k);

/* Orientation number `index` of the set (roll slowest, yaw fastest, the order of the host's
 * OrientationSet), as roll, pitch, yaw [rad]. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL),
 * ENDLESS_E_RANGE (index >= n[0] n[1] n[2], or a count of 0; rpy_rad untouched).
 * O(1); anywhere. */
endless_status_t endless_image_orientation_at(const endless_image_orientation_t *set,
                                              uint32_t index, double rpy_rad[3]);

#ifdef __cplusplus
}
#endif

#endif
