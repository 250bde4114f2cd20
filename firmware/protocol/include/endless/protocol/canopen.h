/* CANopen / CiA 402 frames: the one place where endless encodes and decodes CAN frames.
 *
 * Used by the firmware (master side) and by the drive simulator `endless winchsim` (drive
 * side), so it is plain C with extern "C" for C++. Byte layouts: docs/can-protocol.md.
 * All multi-byte fields are little-endian (CANopen). No heap, no OS calls; every function
 * is O(1) and callable anywhere (control loop included).
 *
 * Identifiers (11-bit, node = CANopen node id 1..127):
 *   NMT 0x000 [cmd, node]           SYNC 0x080 (0 bytes)       EMCY 0x080 + node (8 bytes)
 *   TPDO1 0x180 + node (8 bytes)    RPDO1 0x200 + node (8 bytes)
 *   SDO response 0x580 + node       SDO request 0x600 + node   (expedited, 8 bytes)
 *   heartbeat 0x700 + node [state]
 */
#ifndef ENDLESS_PROTOCOL_CANOPEN_H
#define ENDLESS_PROTOCOL_CANOPEN_H

#include <stdint.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the frame ------------------------------------------------------------------------- */

#define ENDLESS_CAN_MAX_DLEN 64 /* CAN FD payload; classic frames use at most 8 */

/* endless_can_frame_t.flags */
#define ENDLESS_CAN_FLAG_FD 0x01u  /* CAN FD frame (the port sends it with CANFD_MTU) */
#define ENDLESS_CAN_FLAG_BRS 0x02u /* CAN FD bit-rate switch */
#define ENDLESS_CAN_FLAG_ERR 0x04u /* error frame: id holds the error class bits (below) */
#define ENDLESS_CAN_FLAG_RTR 0x08u /* remote transmission request */

/* Error classes of an error frame (id when ENDLESS_CAN_FLAG_ERR is set): the values of
 * Linux's CAN_ERR_* in <linux/can/error.h>, so the port passes can_id & CAN_ERR_MASK. */
#define ENDLESS_CAN_ERR_TX_TIMEOUT 0x001u
#define ENDLESS_CAN_ERR_LOSTARB 0x002u
#define ENDLESS_CAN_ERR_CRTL 0x004u
#define ENDLESS_CAN_ERR_PROT 0x008u
#define ENDLESS_CAN_ERR_TRX 0x010u
#define ENDLESS_CAN_ERR_ACK 0x020u
#define ENDLESS_CAN_ERR_BUSOFF 0x040u
#define ENDLESS_CAN_ERR_BUSERROR 0x080u
#define ENDLESS_CAN_ERR_RESTARTED 0x100u

/* One CAN or CAN FD frame. id: 11-bit identifier (or error class bits, see flags); len:
 * payload bytes, 0..8 for classic frames, 0..64 (a valid FD length) for FD frames. */
typedef struct {
    uint32_t id;
    uint8_t len;
    uint8_t flags;
    uint8_t data[ENDLESS_CAN_MAX_DLEN];
} endless_can_frame_t;

/* ---- identifiers and constants ---------------------------------------------------------- */

#define ENDLESS_CANOPEN_ID_NMT 0x000u
#define ENDLESS_CANOPEN_ID_SYNC 0x080u
#define ENDLESS_CANOPEN_ID_EMCY 0x080u /* + node */
#define ENDLESS_CANOPEN_ID_TPDO1 0x180u
#define ENDLESS_CANOPEN_ID_RPDO1 0x200u
#define ENDLESS_CANOPEN_ID_SDO_TX 0x580u /* server (drive) -> client (master) */
#define ENDLESS_CANOPEN_ID_SDO_RX 0x600u /* client (master) -> server (drive) */
#define ENDLESS_CANOPEN_ID_HEARTBEAT 0x700u

#define ENDLESS_CANOPEN_NODE_MIN 1u
#define ENDLESS_CANOPEN_NODE_MAX 127u

/* NMT commands (byte 0 of an NMT frame); byte 1 is the node, 0 = all nodes */
#define ENDLESS_CANOPEN_NMT_START 0x01u
#define ENDLESS_CANOPEN_NMT_STOP 0x02u
#define ENDLESS_CANOPEN_NMT_PREOP 0x80u
#define ENDLESS_CANOPEN_NMT_RESET 0x81u
#define ENDLESS_CANOPEN_NMT_RESET_COMM 0x82u

/* Heartbeat states (byte 0 of a heartbeat frame) */
#define ENDLESS_CANOPEN_HB_BOOTUP 0x00u
#define ENDLESS_CANOPEN_HB_STOPPED 0x04u
#define ENDLESS_CANOPEN_HB_OPERATIONAL 0x05u
#define ENDLESS_CANOPEN_HB_PREOP 0x7Fu

/* Object dictionary entries used by endless */
#define ENDLESS_CANOPEN_OD_CYCLE_PERIOD 0x1006u       /* u32 communication cycle [us] */
#define ENDLESS_CANOPEN_OD_CONSUMER_HEARTBEAT 0x1016u /* sub 1: u32 node << 16 | time [ms] */
#define ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER 0x1017u /* u16 [ms], sub 0 */
#define ENDLESS_CANOPEN_OD_IDENTITY 0x1018u /* sub 1..4: u32 vendor, product, revision, serial */
#define ENDLESS_CANOPEN_OD_RPDO1_COMM                                                              \
    0x1400u /* sub 1 u32 COB-ID (bit 31: not valid), sub 2 u8 type */
#define ENDLESS_CANOPEN_OD_RPDO1_MAP 0x1600u /* sub 0 u8 count, sub 1..8 u32 entries */
#define ENDLESS_CANOPEN_OD_TPDO1_COMM 0x1800u
#define ENDLESS_CANOPEN_OD_TPDO1_MAP 0x1A00u
#define ENDLESS_CANOPEN_PDO_NOT_VALID 0x80000000u    /* COB-ID bit 31 */
#define ENDLESS_CANOPEN_OD_ABORT_CONNECTION 0x6007u  /* i16: 0 none, 1 fault, 2 disable, 3 QS */
#define ENDLESS_CANOPEN_OD_QUICK_STOP_OPTION 0x605Au /* i16 */
#define ENDLESS_CANOPEN_OD_MAX_TORQUE 0x6072u        /* u16 [per mille of rated torque] */
#define ENDLESS_CANOPEN_OD_SW_POSITION_LIMIT 0x607Du /* sub 1 min, 2 max: i32 [counts] */
#define ENDLESS_CANOPEN_OD_QUICK_STOP_DECEL 0x6085u  /* u32 [counts/s^2] */
#define ENDLESS_CANOPEN_OD_SUPPORTED_MODES 0x6502u   /* u32, bit 7 = CSP */
#define ENDLESS_CANOPEN_MODES_CSP_BIT 0x80u
#define ENDLESS_CANOPEN_DEVICE_PROFILE_402 402u /* 0x1000 low 16 bits */
/* The PDO1 layout of the codec (RPDO1 and TPDO1 below) as CiA 301 mapping entries
 * (index << 16 | subindex << 8 | bits), the order on the wire. */
#define ENDLESS_CANOPEN_PDO1_ENTRIES 3u
#define ENDLESS_CANOPEN_RPDO1_MAP_0 0x60400010u
#define ENDLESS_CANOPEN_RPDO1_MAP_1 0x607A0020u
#define ENDLESS_CANOPEN_RPDO1_MAP_2 0x60B20010u
#define ENDLESS_CANOPEN_TPDO1_MAP_0 0x60410010u
#define ENDLESS_CANOPEN_TPDO1_MAP_1 0x60640020u
#define ENDLESS_CANOPEN_TPDO1_MAP_2 0x60770010u
#define ENDLESS_CANOPEN_PDO1_CONFIG_STEPS                                                          \
    8u                                         /* SDO writes per PDO (endless_canopen_pdo1_config) \
                                                */
#define ENDLESS_CANOPEN_OD_CONTROLWORD 0x6040u /* u16 */
#define ENDLESS_CANOPEN_OD_STATUSWORD 0x6041u  /* u16 */
#define ENDLESS_CANOPEN_OD_MODE_OF_OPERATION 0x6060u /* i8, sub 0; 8 = CSP */
#define ENDLESS_CANOPEN_OD_POSITION_ACTUAL 0x6064u   /* i32 [counts] */
#define ENDLESS_CANOPEN_OD_RATED_TORQUE 0x6076u      /* u32 [mN m] */
#define ENDLESS_CANOPEN_OD_TORQUE_ACTUAL 0x6077u     /* i16 [per mille of rated torque] */
#define ENDLESS_CANOPEN_OD_TARGET_POSITION 0x607Au   /* i32 [counts] */
#define ENDLESS_CANOPEN_OD_TORQUE_OFFSET 0x60B2u     /* i16 [per mille of rated torque] */
/* interpolation period: sub 1 u8 value, sub 2 i8 exponent (s) */
#define ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD 0x60C2u
#define ENDLESS_CANOPEN_MODE_CSP 8

/* Controlword commands (CiA 402) */
#define ENDLESS_CIA402_CW_DISABLE_VOLTAGE 0x0000u
#define ENDLESS_CIA402_CW_SHUTDOWN 0x0006u
#define ENDLESS_CIA402_CW_SWITCH_ON 0x0007u
#define ENDLESS_CIA402_CW_ENABLE_OPERATION 0x000Fu
#define ENDLESS_CIA402_CW_QUICK_STOP 0x0002u
#define ENDLESS_CIA402_CW_FAULT_RESET 0x0080u /* acts on the rising edge of bit 7 */
/* bit 14 (manufacturer specific in CiA 402), ours: apply the brake (a drive whose brake is
 * commanded by the controlword; docs/safety.md) */
#define ENDLESS_CIA402_CW_BRAKE 0x4000u
/* 0x60FE digital outputs, sub 1 physical outputs u32: bit 0 "set brake" (CiA 402) */
#define ENDLESS_CANOPEN_OD_DIGITAL_OUTPUTS 0x60FEu
#define ENDLESS_CANOPEN_DO_BRAKE 0x00000001u

/* Torque offset / actual range [per mille of rated torque] */
#define ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX 1000

/* SDO abort codes used by endless (CiA 301) */
#define ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT 0x06020000u
#define ENDLESS_CANOPEN_SDO_ABORT_NO_SUBINDEX 0x06090011u
#define ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE 0x06090030u
#define ENDLESS_CANOPEN_SDO_ABORT_LENGTH 0x06070010u
#define ENDLESS_CANOPEN_SDO_ABORT_COMMAND 0x05040001u
#define ENDLESS_CANOPEN_SDO_ABORT_TIMEOUT 0x05040000u /* SDO protocol timed out */
#define ENDLESS_CANOPEN_SDO_ABORT_NOT_MAPPABLE 0x06040041u
#define ENDLESS_CANOPEN_SDO_ABORT_PDO_LENGTH 0x06040042u
#define ENDLESS_CANOPEN_SDO_ABORT_STATE 0x08000022u

/* ---- classification ------------------------------------------------------------------- */

typedef enum {
    ENDLESS_CANOPEN_KIND_UNKNOWN = 0, /* an id endless does not use (or a node out of 1..127) */
    ENDLESS_CANOPEN_KIND_ERROR,       /* error frame (ENDLESS_CAN_FLAG_ERR) */
    ENDLESS_CANOPEN_KIND_NMT,
    ENDLESS_CANOPEN_KIND_SYNC,
    ENDLESS_CANOPEN_KIND_EMCY,
    ENDLESS_CANOPEN_KIND_TPDO1,
    ENDLESS_CANOPEN_KIND_RPDO1,
    ENDLESS_CANOPEN_KIND_SDO_TX, /* 0x580 + node: response of a drive */
    ENDLESS_CANOPEN_KIND_SDO_RX, /* 0x600 + node: request to a drive */
    ENDLESS_CANOPEN_KIND_HEARTBEAT
} endless_canopen_kind_t;

/* Kind and node of a frame from its id and flags (RTR frames are UNKNOWN: endless uses none).
 * *node is the node id for per-node kinds, 0 otherwise. Returns ENDLESS_OK (also for
 * UNKNOWN), ENDLESS_E_ARG (NULL). Any context. */
endless_status_t endless_canopen_classify(const endless_can_frame_t *frame,
                                          endless_canopen_kind_t *kind, uint8_t *node);

/* Short name of a kind ("TPDO1", ...); never NULL. */
const char *endless_canopen_kind_str(endless_canopen_kind_t kind);

/* ---- process data --------------------------------------------------------------------- */

/* RPDO1 (master -> drive), 8 bytes: controlword u16 (0x6040), target position i32 counts
 * (0x607A), torque offset i16 per mille of rated torque (0x60B2). */
typedef struct {
    uint16_t controlword;
    int32_t target_pos_cnt;
    int16_t torque_offset_permille;
} endless_canopen_rpdo1_t;

/* TPDO1 (drive -> master), 8 bytes: statusword u16 (0x6041), position actual i32 counts
 * (0x6064), torque actual i16 per mille (0x6077). */
typedef struct {
    uint16_t statusword;
    int32_t actual_pos_cnt;
    int16_t torque_actual_permille;
} endless_canopen_tpdo1_t;

/* Encode RPDO1 for node. The torque offset must lie in [-1000, 1000] per mille.
 * fd: 1 sets ENDLESS_CAN_FLAG_FD (same 8-byte payload). Returns ENDLESS_OK, ENDLESS_E_ARG
 * (NULL, node out of 1..127), ENDLESS_E_RANGE (torque offset); frame untouched on error.
 * The firmware never calls this directly: every RPDO goes through endless_fw_winch_rpdo
 * (winch.h), which also checks the value it came from. */
endless_status_t endless_canopen_encode_rpdo1(uint8_t node, const endless_canopen_rpdo1_t *v,
                                              uint8_t fd, endless_can_frame_t *frame);
/* Decode RPDO1 (drive side). Returns ENDLESS_OK, ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE (not
 * an RPDO1 id, len != 8, error/RTR frame); *v untouched on error. */
endless_status_t endless_canopen_decode_rpdo1(const endless_can_frame_t *frame, uint8_t *node,
                                              endless_canopen_rpdo1_t *v);
/* Encode TPDO1 (drive side); fd as for RPDO1. Returns ENDLESS_OK, ENDLESS_E_ARG. */
endless_status_t endless_canopen_encode_tpdo1(uint8_t node, const endless_canopen_tpdo1_t *v,
                                              uint8_t fd, endless_can_frame_t *frame);
/* Decode TPDO1. Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_RANGE (not TPDO1, len != 8). */
endless_status_t endless_canopen_decode_tpdo1(const endless_can_frame_t *frame, uint8_t *node,
                                              endless_canopen_tpdo1_t *v);

/* ---- network management, SYNC, heartbeat, EMCY ---------------------------------------- */

/* NMT command cmd (ENDLESS_CANOPEN_NMT_*) to node (0 = all). Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, node > 127, unknown cmd). */
endless_status_t endless_canopen_encode_nmt(uint8_t cmd, uint8_t node, endless_can_frame_t *frame);
/* Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_RANGE (not NMT, len != 2, unknown cmd). */
endless_status_t endless_canopen_decode_nmt(const endless_can_frame_t *frame, uint8_t *cmd,
                                            uint8_t *node);
/* SYNC: id 0x080, no data. fd as for RPDO1. Returns ENDLESS_OK, ENDLESS_E_ARG. */
endless_status_t endless_canopen_encode_sync(uint8_t fd, endless_can_frame_t *frame);
/* Heartbeat of node with state (ENDLESS_CANOPEN_HB_*). Returns ENDLESS_OK, ENDLESS_E_ARG
 * (NULL, node out of 1..127, unknown state). */
endless_status_t endless_canopen_encode_heartbeat(uint8_t node, uint8_t state,
                                                  endless_can_frame_t *frame);
/* Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_RANGE (not a heartbeat, len != 1). The state
 * byte is returned as received (bit 7, the toggle bit of node guarding, cleared). */
endless_status_t endless_canopen_decode_heartbeat(const endless_can_frame_t *frame, uint8_t *node,
                                                  uint8_t *state);

/* EMCY 0x080 + node, 8 bytes: error code u16, error register u8 (0x1001), 5 bytes
 * manufacturer-specific. Error code 0x0000 means "error reset / no error". */
typedef struct {
    uint16_t error_code;
    uint8_t error_register;
    uint8_t manufacturer[5];
} endless_canopen_emcy_t;

/* Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, node out of 1..127). */
endless_status_t endless_canopen_encode_emcy(uint8_t node, const endless_canopen_emcy_t *v,
                                             endless_can_frame_t *frame);
/* Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_RANGE (not EMCY, len != 8). */
endless_status_t endless_canopen_decode_emcy(const endless_can_frame_t *frame, uint8_t *node,
                                             endless_canopen_emcy_t *v);

/* ---- SDO (expedited only) ------------------------------------------------------------- */

typedef enum {
    ENDLESS_SDO_DOWNLOAD_REQ = 0, /* write request: ccs 1, expedited, size indicated (1..4 B) */
    ENDLESS_SDO_DOWNLOAD_RSP,     /* write confirmed: scs 3 (byte 0 = 0x60) */
    ENDLESS_SDO_UPLOAD_REQ,       /* read request: ccs 2 (byte 0 = 0x40) */
    ENDLESS_SDO_UPLOAD_RSP,       /* read answer: scs 2, expedited, size indicated (1..4 B) */
    ENDLESS_SDO_ABORT             /* abort transfer (byte 0 = 0x80), value = abort code */
} endless_sdo_cmd_t;

/* One expedited SDO message. value holds the data little-endian-decoded into the low
 * `size` bytes (1..4, for DOWNLOAD_REQ and UPLOAD_RSP; ignored otherwise) or the abort code. */
typedef struct {
    endless_sdo_cmd_t cmd;
    uint16_t index;
    uint8_t subindex;
    uint8_t size;
    uint32_t value;
} endless_sdo_t;

/* The k-th (0..ENDLESS_CANOPEN_PDO1_CONFIG_STEPS - 1) SDO write that gives node's RPDO1
 * (tpdo 0) or TPDO1 (tpdo 1) the layout of this codec, in the CiA 301 order: COB-ID with bit
 * 31 set (disable), mapping count 0, the three entries, count 3, transmission type, COB-ID
 * without bit 31 (enable). type: 1..240, 0 = 1. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL,
 * node, k). Start-up and tests. */
endless_status_t endless_canopen_pdo1_config(uint8_t node, int tpdo, uint8_t type, uint8_t k,
                                             endless_sdo_t *s);

/* Encode an SDO message for node: requests (DOWNLOAD_REQ, UPLOAD_REQ, and ABORT from the
 * master) on 0x600 + node when to_drive is 1, responses (DOWNLOAD_RSP, UPLOAD_RSP, ABORT
 * from the drive) on 0x580 + node when to_drive is 0. Always 8 bytes, unused bytes 0.
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL, node out of 1..127, size not 1..4 where needed,
 * a command that does not go in that direction, value wider than size). */
endless_status_t endless_canopen_encode_sdo(uint8_t node, uint8_t to_drive, const endless_sdo_t *v,
                                            endless_can_frame_t *frame);
/* Decode an expedited SDO frame (either direction; *to_drive tells which, may be NULL).
 * Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_RANGE (not an SDO id, len != 8, a segmented
 * or block transfer, a command byte endless does not use). */
endless_status_t endless_canopen_decode_sdo(const endless_can_frame_t *frame, uint8_t *node,
                                            uint8_t *to_drive, endless_sdo_t *v);

/* ---- CiA 402 state machine ------------------------------------------------------------ */

typedef enum {
    ENDLESS_CIA402_UNKNOWN = 0,           /* no statusword yet, or a pattern of no state */
    ENDLESS_CIA402_NOT_READY,             /* xxxx xxxx x0xx 0000 (mask 0x4F = 0x00) */
    ENDLESS_CIA402_SWITCH_ON_DISABLED,    /* mask 0x4F = 0x40 */
    ENDLESS_CIA402_READY_TO_SWITCH_ON,    /* mask 0x6F = 0x21 */
    ENDLESS_CIA402_SWITCHED_ON,           /* mask 0x6F = 0x23 */
    ENDLESS_CIA402_OPERATION_ENABLED,     /* mask 0x6F = 0x27 */
    ENDLESS_CIA402_QUICK_STOP_ACTIVE,     /* mask 0x6F = 0x07 */
    ENDLESS_CIA402_FAULT_REACTION_ACTIVE, /* mask 0x4F = 0x0F */
    ENDLESS_CIA402_FAULT                  /* mask 0x4F = 0x08 */
} endless_cia402_state_t;

/* The drive state a statusword reports (masks 0x4F / 0x6F). Any context. */
endless_cia402_state_t endless_cia402_decode_statusword(uint16_t statusword);

/* The statusword bits 0-6 of a state (what a drive reports; bit 4 "voltage enabled" set
 * except in NOT_READY/SWITCH_ON_DISABLED); 0 for UNKNOWN. Drive side / tests. */
uint16_t endless_cia402_statusword_of(endless_cia402_state_t state);

/* Drive side: the state after a drive in `state` receives controlword cw, where prev_cw is
 * the controlword received before (for the fault reset edge). Transitions of CiA 402
 * (device control) without the drive-internal ones: NOT_READY -> SWITCH_ON_DISABLED and
 * FAULT_REACTION_ACTIVE -> FAULT happen in the drive and are left to the caller.
 * Any context. */
endless_cia402_state_t endless_cia402_next(endless_cia402_state_t state, uint16_t prev_cw,
                                           uint16_t cw);

/* Short name of a state ("operation enabled", ...); never NULL. */
const char *endless_cia402_state_str(endless_cia402_state_t state);

/* ---- bus timing ----------------------------------------------------------------------- */

/* Worst-case length on the wire [bits] of a classic data frame with an 11-bit id and len
 * (0..8) data bytes, including worst-case stuff bits and the 3-bit intermission:
 * 44 + 8 len + floor((34 + 8 len - 1) / 4) + 3, i.e. 55 for SYNC, 135 for 8 bytes.
 * Returns 0 for len > 8. */
uint32_t endless_canopen_frame_bits(uint8_t len);

/* Worst-case duration [ns] of a CAN FD frame (11-bit id, len a valid FD length 0..64) with
 * the arbitration and end fields at nominal_bps and the data phase (ESI..CRC) at data_bps
 * (equal to nominal_bps without bit-rate switch). docs/can-protocol.md has the bit counts.
 * Returns 0 for a bad length or a zero bit rate. */
uint64_t endless_canopen_fd_frame_ns(uint8_t len, uint32_t nominal_bps, uint32_t data_bps);

#ifdef __cplusplus
}
#endif

#endif
