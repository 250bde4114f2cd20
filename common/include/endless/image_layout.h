/* Robot image layout, format version 2 (version 1 images, without the optional sections,
 * still parse): the section ids, the sizes and the byte offset of
 * every field. The one copy of the layout: the parser and the writer (common/src/image.c)
 * use these names, docs/robot-image.md describes the meaning and points here.
 *
 * Little-endian; u8/u16/u32 unsigned, f64 IEEE 754 binary64, every f64 finite. Offsets of
 * the header are from the start of the image, the others from the start of their section
 * (or of the cable / bus entry). Every section starts at a multiple of ENDLESS_IMAGE_ALIGN;
 * padding between and after sections is zero and covered by the CRC. "reserved" fields are
 * zero. The valid range of each field (what endless_image_parse() accepts) is given after
 * the type; units are SI unless the field name says otherwise.
 *
 *   [0, 24)                     header
 *   [24, 24 + 16 section_count) section table
 *   aligned                     the sections, in any order, not overlapping: 1..7 required,
 *                               8.. optional (version 2; absent = the defaults)
 *   [total_size - 4, total_size) CRC-32 of [0, total_size - 4) (endless_image_crc32) */
#ifndef ENDLESS_IMAGE_LAYOUT_H
#define ENDLESS_IMAGE_LAYOUT_H

#define ENDLESS_IMAGE_MAGIC "ENDLSIMG" /* 8 bytes, no terminator in the file */
#define ENDLESS_IMAGE_MAGIC_LEN 8u
#define ENDLESS_IMAGE_VERSION 2u
#define ENDLESS_IMAGE_ALIGN 8u
#define ENDLESS_IMAGE_CRC_SIZE 4u

/* ---- header ---------------------------------------------------------------------------- */
#define ENDLESS_IMAGE_HDR_SIZE 24u
#define ENDLESS_IMAGE_HDR_MAGIC 0u          /* u8[8]: ENDLESS_IMAGE_MAGIC */
#define ENDLESS_IMAGE_HDR_VERSION 8u        /* u32: 1 .. ENDLESS_IMAGE_VERSION */
#define ENDLESS_IMAGE_HDR_TOTAL_SIZE 12u    /* u32: the buffer length, >= 28 */
#define ENDLESS_IMAGE_HDR_SECTION_COUNT 16u /* u32: 7 .. 16, the table inside the image */
#define ENDLESS_IMAGE_HDR_RESERVED 20u      /* u32: 0 */

/* ---- section table: section_count entries from ENDLESS_IMAGE_HDR_SIZE ------------------- */
#define ENDLESS_IMAGE_SEC_ENTRY_SIZE 16u
#define ENDLESS_IMAGE_MAX_SECTIONS 16u
/* u32: 1 .. ENDLESS_IMAGE_N_SECTIONS (version 1: .. ENDLESS_IMAGE_N_REQUIRED), each at most
 * once, 1 .. ENDLESS_IMAGE_N_REQUIRED exactly once */
#define ENDLESS_IMAGE_SEC_ID 0u
#define ENDLESS_IMAGE_SEC_OFFSET 4u    /* u32: aligned, in [table end, total_size - 4) */
#define ENDLESS_IMAGE_SEC_SIZE 8u      /* u32: the section's size below */
#define ENDLESS_IMAGE_SEC_RESERVED 12u /* u32: 0 */

/* Section ids (`endless pack` writes them in id order; version 1 has exactly 1..7). */
#define ENDLESS_IMAGE_SEC_ROBOT 1u   /* ENDLESS_IMAGE_ROBOT_SIZE bytes */
#define ENDLESS_IMAGE_SEC_CABLES 2u  /* ENDLESS_IMAGE_CABLE_SIZE x cable_count */
#define ENDLESS_IMAGE_SEC_BUSES 3u   /* ENDLESS_IMAGE_BUS_SIZE x bus_count */
#define ENDLESS_IMAGE_SEC_CONTROL 4u /* ENDLESS_IMAGE_CONTROL_SIZE */
#define ENDLESS_IMAGE_SEC_ORIENT 5u  /* ENDLESS_IMAGE_ORIENT_SIZE */
#define ENDLESS_IMAGE_SEC_WS_MAP 6u  /* workspace map: ENDLESS_IMAGE_MAP_HDR_SIZE + bytes */
#define ENDLESS_IMAGE_SEC_IF_MAP 7u  /* interference-free map: the same */
#define ENDLESS_IMAGE_SEC_DRIVES                                                                   \
    8u /* optional: ENDLESS_IMAGE_DRIVES_HDR_SIZE + DRIVE_SIZE x cables */
#define ENDLESS_IMAGE_N_REQUIRED 7u    /* ids 1..7: in every image */
#define ENDLESS_IMAGE_SEC_SAFETY 9u    /* optional: ENDLESS_IMAGE_SAFETY_SIZE x cables */
#define ENDLESS_IMAGE_SEC_CERT_MAP 10u /* optional: certified-inside map: the map header + bits */
#define ENDLESS_IMAGE_SEC_CABLE 11u    /* optional: cable model: CABLE_MODEL_SIZE x cables */
#define ENDLESS_IMAGE_N_SECTIONS 11u   /* the largest id this parser knows */

/* ---- 1 robot --------------------------------------------------------------------------- */
#define ENDLESS_IMAGE_ROBOT_SIZE 176u
#define ENDLESS_IMAGE_NAME_LEN 32u /* robot name field, including the terminating NUL */
/* u8[32]: 1 .. 31 printable ASCII characters, NUL-terminated, zero after the NUL */
#define ENDLESS_IMAGE_ROBOT_NAME 0u
#define ENDLESS_IMAGE_ROBOT_CABLE_COUNT 32u     /* u8: ENDLESS_MIN_CABLES .. ENDLESS_MAX_CABLES */
#define ENDLESS_IMAGE_ROBOT_BUS_COUNT 33u       /* u8: 1 .. ENDLESS_IMAGE_MAX_BUSES */
#define ENDLESS_IMAGE_ROBOT_RESERVED 34u        /* u8[6]: 0 */
#define ENDLESS_IMAGE_ROBOT_MASS 40u            /* f64 platform_mass_kg: [0, 1e6] */
#define ENDLESS_IMAGE_ROBOT_COM 48u             /* f64[3] platform_com_m, platform: |x| <= 1000 */
#define ENDLESS_IMAGE_ROBOT_WRENCH 72u          /* f64[6] applied wrench [N, N m]: |x| <= 1e9 */
#define ENDLESS_IMAGE_ROBOT_FRAME_MIN 120u      /* f64[3] frame_min_m, world: |x| <= 1000 */
#define ENDLESS_IMAGE_ROBOT_FRAME_MAX 144u      /* f64[3] frame_max_m: |x| <= 1000, > min */
#define ENDLESS_IMAGE_ROBOT_CABLE_DIAMETER 168u /* f64 cable_diameter_m: [0, 1] */

/* ---- 2 cables: one entry per cable, cable 0 first ---------------------------------------- */
#define ENDLESS_IMAGE_CABLE_SIZE 112u
/* anchors and force limits: finite here, then endless_model_validate_f64 */
#define ENDLESS_IMAGE_CABLE_BASE 0u          /* f64[3] base anchor a_i [m], world */
#define ENDLESS_IMAGE_CABLE_PLATFORM 24u     /* f64[3] platform anchor b_i [m], platform */
#define ENDLESS_IMAGE_CABLE_F_MIN 48u        /* f64 f_min [N] */
#define ENDLESS_IMAGE_CABLE_F_MAX 56u        /* f64 f_max [N] */
#define ENDLESS_IMAGE_CABLE_DRUM_RADIUS 64u  /* f64 winch.drum_radius_m: (0, 10] */
#define ENDLESS_IMAGE_CABLE_GEAR_RATIO 72u   /* f64 winch.gear_ratio (motor/drum rev): (0, 1e6] */
#define ENDLESS_IMAGE_CABLE_RATED_TORQUE 80u /* f64 winch.rated_torque_nm: (0, 1e6] */
#define ENDLESS_IMAGE_CABLE_MAX_SPEED 88u    /* f64 winch.max_speed_mps: (0, 100] */
#define ENDLESS_IMAGE_CABLE_MAX_ACCEL 96u    /* f64 winch.max_accel_mps2: (0, 1e4] */
#define ENDLESS_IMAGE_CABLE_ENCODER 104u     /* u32 winch.encoder_counts_per_rev: 1 .. 2^31 - 1 */
#define ENDLESS_IMAGE_CABLE_BUS 108u         /* u8 winch.bus: < bus_count */
#define ENDLESS_IMAGE_CABLE_NODE 109u        /* u8 winch.node: CANopen 1 .. 127, unique per bus */
#define ENDLESS_IMAGE_CABLE_RESERVED 110u    /* u16: 0 */

/* ---- 3 buses: one entry per bus ---------------------------------------------------------- */
#define ENDLESS_IMAGE_BUS_SIZE 24u
#define ENDLESS_IMAGE_MAX_BUSES 8
#define ENDLESS_IMAGE_BUS_NAME_LEN 16 /* including the terminating NUL */
/* u8[16]: a SocketCAN name, 1 .. 15 printable ASCII characters without space, '/', ':',
 * NUL-terminated, zero after the NUL, unique */
#define ENDLESS_IMAGE_BUS_NAME 0u
#define ENDLESS_IMAGE_BUS_BITRATE 16u  /* u32 bit/s: 1 .. 2^31 - 1 */
#define ENDLESS_IMAGE_BUS_FD 20u       /* u8: 0 classic CAN, 1 CAN FD */
#define ENDLESS_IMAGE_BUS_RESERVED 21u /* u8[3]: 0 */

/* ---- 4 control ------------------------------------------------------------------------- */
#define ENDLESS_IMAGE_CONTROL_SIZE 40u
#define ENDLESS_IMAGE_CONTROL_RATE 0u               /* f64 rate_hz: (0, 100000] */
#define ENDLESS_IMAGE_CONTROL_MAX_CABLE_SPEED 8u    /* f64 max_cable_speed_mps: (0, 100] */
#define ENDLESS_IMAGE_CONTROL_TRACKING_TOL 16u      /* f64 tracking_tolerance_m: (0, 10] */
#define ENDLESS_IMAGE_CONTROL_HEARTBEAT_TIMEOUT 24u /* f64 heartbeat_timeout_ms: (0, 1e6] */
#define ENDLESS_IMAGE_CONTROL_BUS_LOAD_LIMIT 32u    /* f64 fraction of the bitrate: (0, 1] */

/* ---- 5 orientation set (roll, pitch, yaw per array) ------------------------------------- */
#define ENDLESS_IMAGE_ORIENT_SIZE 64u
#define ENDLESS_IMAGE_ORIENT_MIN 0u /* f64[3] min_rad: |x| <= 4 pi */
/* f64[3] max_rad: |x| <= 4 pi, >= min_rad; = min_rad when n = 1 and not a full turn */
#define ENDLESS_IMAGE_ORIENT_MAX 24u
#define ENDLESS_IMAGE_ORIENT_N 48u /* u16[3] samples: >= 1, product <= 1e7 */
/* u8[3] full_turn: 0 or 1; 1 requires max_rad - min_rad = 2 pi (within 1e-9) */
#define ENDLESS_IMAGE_ORIENT_FULL_TURN 54u
#define ENDLESS_IMAGE_ORIENT_RESERVED 57u /* u8[7]: 0 */

/* ---- 6 workspace map, 7 interference-free map: a header, then the bits -------------------- */
#define ENDLESS_IMAGE_MAP_HDR_SIZE 48u
/* f64[3] origin_m, world: centre of cell (0, 0, 0) = frame_min_m + cell_m / 2 within
 * 1e-9 (1 + |x|) */
#define ENDLESS_IMAGE_MAP_ORIGIN 0u
#define ENDLESS_IMAGE_MAP_CELL 24u /* f64 cell_m: [1e-4, 100] */
/* u16 nx, ny, nz: floor((frame_max - frame_min) / cell_m + 1e-9) per axis, >= 1, product
 * <= ENDLESS_IMAGE_MAX_CELLS; both maps have the same grid */
#define ENDLESS_IMAGE_MAP_NX 32u
#define ENDLESS_IMAGE_MAP_NY 34u
#define ENDLESS_IMAGE_MAP_NZ 36u
#define ENDLESS_IMAGE_MAP_RESERVED_16 38u /* u16: 0 */
#define ENDLESS_IMAGE_MAP_BYTES 40u       /* u32: ceil(nx ny nz / 8); section size 48 + bytes */
#define ENDLESS_IMAGE_MAP_RESERVED_32 44u /* u32: 0 */
/* u8[bytes]: bit b = i + nx (j + ny k) is bit (b mod 8) of byte b / 8 (LSB first); the
 * unused bits of the last byte are 0 */
#define ENDLESS_IMAGE_MAP_BITS 48u
#define ENDLESS_IMAGE_MAX_CELLS 2000000000.0

/* ---- 8 drives (optional): per-bus CAN FD data bit rate, then one drive profile per cable ---- */
/* Absent: every field zero, which is each field's default (fd_data_bitrate = the nominal rate,
 * no identity check, transmission types 1, polarities as documented, home 0, no extra SDO). */
#define ENDLESS_IMAGE_DRIVES_HDR_SIZE 40u
/* u32[ENDLESS_IMAGE_MAX_BUSES] data-phase bit rate [bit/s] per bus: 0 (= nominal) or, on an
 * FD bus, nominal .. 2^31 - 1; 0 on a classic bus */
#define ENDLESS_IMAGE_DRIVES_FD_DATA_BITRATE 0u
#define ENDLESS_IMAGE_DRIVES_RESERVED 32u /* u8[8]: 0 */
#define ENDLESS_IMAGE_DRIVE_SIZE 96u
#define ENDLESS_IMAGE_DRIVE_MAX_SDO 8u
/* u32 expected 0x1018:01 vendor id, :02 product code, :03 revision, :04 serial number; a field
 * whose bit in DRIVE_ID_CHECK is 0 is not compared and is 0 */
#define ENDLESS_IMAGE_DRIVE_VENDOR 0u
#define ENDLESS_IMAGE_DRIVE_PRODUCT 4u
#define ENDLESS_IMAGE_DRIVE_REVISION 8u
#define ENDLESS_IMAGE_DRIVE_SERIAL 12u
/* u8: bit 0 vendor, 1 product, 2 revision, 3 serial; 0 or 3 + any of bits 2, 3 (the vendor and
 * product code together) */
#define ENDLESS_IMAGE_DRIVE_ID_CHECK 16u
/* u8 polarity: bit 0 set = counts grow as the cable reels in (default: as it pays out), bit 1
 * set = positive torque reels in (default: pays out); other bits 0 */
#define ENDLESS_IMAGE_DRIVE_POLARITY 17u
/* u8 RPDO1 transmission type: 0 (= the default, 1) .. 240 (synchronous: applied at the next
 * SYNC); u8 TPDO1 transmission type: 0 (= the default, 1) .. 240 (sent after every n-th SYNC) */
#define ENDLESS_IMAGE_DRIVE_RPDO_TYPE 18u
#define ENDLESS_IMAGE_DRIVE_TPDO_TYPE 19u
#define ENDLESS_IMAGE_DRIVE_SDO_COUNT 20u  /* u8: 0 .. ENDLESS_IMAGE_DRIVE_MAX_SDO */
#define ENDLESS_IMAGE_DRIVE_RESERVED_8 21u /* u8[3]: 0 */
/* i32 home_cnt: the count the drive reports at zero cable length; |x| <= 2^30 */
#define ENDLESS_IMAGE_DRIVE_HOME 24u
#define ENDLESS_IMAGE_DRIVE_RESERVED_32 28u /* u32: 0 */
/* extra SDO writes, 8 bytes each, sent in order after the start-up writes: u16 index
 * (0x1000 .. 0xFFFF, not a PDO object 0x1400 .. 0x1BFF), u8 subindex, u8 size (1, 2 or 4),
 * u32 value (< 2^(8 size)); unused entries zero */
#define ENDLESS_IMAGE_DRIVE_SDO 32u
#define ENDLESS_IMAGE_DRIVE_SDO_SIZE 8u
/* ---- 9 safety (optional): per cable, the brake and the measured-force monitor ----------------
 * Absent: every field zero, each field's default (the drive manages its brake, the monitor's
 * default limits). `endless pack` writes the section only when a cable differs from that. */
#define ENDLESS_IMAGE_SAFETY_SIZE 32u
/* u8 brake mode: 0 the drive's own, 1 controlword bit 14, 2 0x60FE:1 bit 0 (ENDLESS_IMAGE_BRAKE_*)
 */
#define ENDLESS_IMAGE_SAFETY_BRAKE_MODE 0u
#define ENDLESS_IMAGE_SAFETY_FM_GIVEN                                                              \
    1u /* u8: 0 (the monitor's defaults, its f64 fields 0) or 1                                    \
        */
/* u16 engage_ms, release_ms: 0 .. ENDLESS_IMAGE_BRAKE_MAX_MS; 0 with brake mode 0 */
#define ENDLESS_IMAGE_SAFETY_ENGAGE 2u
#define ENDLESS_IMAGE_SAFETY_RELEASE 4u
#define ENDLESS_IMAGE_SAFETY_RESERVED 6u /* u16: 0 */
/* f64 slack_margin_n: [0, f_min] (the slack limit f_min - margin stays >= 0 N) */
#define ENDLESS_IMAGE_SAFETY_SLACK 8u
/* f64 overload_margin_n: [0, f_max] (the overload limit f_max + margin at most 2 f_max) */
#define ENDLESS_IMAGE_SAFETY_OVERLOAD 16u
/* f64 filter_ms: [1000 / rate_hz, ENDLESS_IMAGE_FM_MAX_FILTER_MS] (one loop period to 1 s) */
#define ENDLESS_IMAGE_SAFETY_FILTER 24u
#define ENDLESS_IMAGE_BRAKE_MAX_MS 2000u
#define ENDLESS_IMAGE_FM_MAX_FILTER_MS 1000.0

/* ---- 10 certified-inside map (optional): the header and bits of a map (6, 7) ----------------
 * the grid of the workspace map; bit set: every pose of the cell (the cube of side cell_m
 * around its centre) is proved wrench-feasible at every orientation of the set (the closed
 * yaw interval, or the full turn), by `endless pack --certify` (docs/workspace.md). Present:
 * the firmware accepts a position only where this map is set too. */

/* ---- 11 cable model (optional): per cable, cable 0 first, the pulley and the stretch ---------
 * (docs/cable-model.md). Absent: every cable straight from a_i and rigid, as in the paper;
 * `endless pack` writes it only for a robot with a pulley or an EA on some cable. */
#define ENDLESS_IMAGE_CABLE_MODEL_SIZE 48u
/* u8: 0 no pulley (axis and radius then 0), 1 a swivelling pulley at the base anchor */
#define ENDLESS_IMAGE_CABLE_MODEL_PULLEY 0u
#define ENDLESS_IMAGE_CABLE_MODEL_RESERVED 1u /* u8[7]: 0 */
/* f64[3] swivel axis w, world, from a_i towards the winch: |w| = 1 within 1e-3 */
#define ENDLESS_IMAGE_CABLE_MODEL_AXIS 8u
#define ENDLESS_IMAGE_CABLE_MODEL_RADIUS 32u /* f64 pulley radius [m]: [1e-3, 1] */
/* f64 axial stiffness E A [N]: 0 (rigid) or [1, 1e9]; the firmware commands the unstretched
 * length l / (1 + f / EA) for the planned force f */
#define ENDLESS_IMAGE_CABLE_MODEL_EA 40u

#endif
