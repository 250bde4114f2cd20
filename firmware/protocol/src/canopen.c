/* CANopen / CiA 402 frame codec (canopen.h). */
#include "endless/protocol/canopen.h"

#include <string.h>

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* two's complement reinterpretation without implementation-defined conversions */
static int32_t s32_of(uint32_t u)
{
    return (u <= 0x7FFFFFFFu) ? (int32_t)u : (int32_t)(u - 0x80000000u) - 0x7FFFFFFF - 1;
}

static int16_t s16_of(uint16_t u)
{
    return (u <= 0x7FFFu) ? (int16_t)u : (int16_t)((int32_t)u - 65536);
}

static uint32_t u32_of(int32_t s)
{
    return (s >= 0) ? (uint32_t)s : (uint32_t)(s + 0x7FFFFFFF + 1) + 0x80000000u;
}

static uint16_t u16_of(int16_t s)
{
    return (uint16_t)((s >= 0) ? (int32_t)s : (int32_t)s + 65536);
}

static int node_ok(uint8_t node)
{
    return node >= ENDLESS_CANOPEN_NODE_MIN && node <= ENDLESS_CANOPEN_NODE_MAX;
}

static void frame_clear(endless_can_frame_t *f, uint32_t id, uint8_t len, uint8_t fd)
{
    memset(f, 0, sizeof *f);
    f->id = id;
    f->len = len;
    f->flags = fd ? ENDLESS_CAN_FLAG_FD : 0u;
}

/* a data frame (not error, not RTR) with this base id for some node, of exactly len bytes */
static int data_frame(const endless_can_frame_t *f, uint32_t base, uint8_t len, uint8_t *node)
{
    if ((f->flags & (ENDLESS_CAN_FLAG_ERR | ENDLESS_CAN_FLAG_RTR)) != 0u || f->len != len) {
        return 0;
    }
    if (f->id <= base || f->id > base + ENDLESS_CANOPEN_NODE_MAX) {
        return 0;
    }
    *node = (uint8_t)(f->id - base);
    return 1;
}

endless_status_t endless_canopen_classify(const endless_can_frame_t *frame,
                                          endless_canopen_kind_t *kind, uint8_t *node)
{
    if (frame == NULL || kind == NULL || node == NULL) {
        return ENDLESS_E_ARG;
    }
    *node = 0;
    if ((frame->flags & ENDLESS_CAN_FLAG_ERR) != 0u) {
        *kind = ENDLESS_CANOPEN_KIND_ERROR;
        return ENDLESS_OK;
    }
    *kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
    if ((frame->flags & ENDLESS_CAN_FLAG_RTR) != 0u || frame->id > 0x7FFu) {
        return ENDLESS_OK;
    }
    const uint32_t id = frame->id;
    if (id == ENDLESS_CANOPEN_ID_NMT) {
        *kind = ENDLESS_CANOPEN_KIND_NMT;
        return ENDLESS_OK;
    }
    if (id == ENDLESS_CANOPEN_ID_SYNC) {
        *kind = ENDLESS_CANOPEN_KIND_SYNC;
        return ENDLESS_OK;
    }
    static const struct {
        uint32_t base;
        endless_canopen_kind_t kind;
    } table[] = {
        {ENDLESS_CANOPEN_ID_EMCY, ENDLESS_CANOPEN_KIND_EMCY},
        {ENDLESS_CANOPEN_ID_TPDO1, ENDLESS_CANOPEN_KIND_TPDO1},
        {ENDLESS_CANOPEN_ID_RPDO1, ENDLESS_CANOPEN_KIND_RPDO1},
        {ENDLESS_CANOPEN_ID_SDO_TX, ENDLESS_CANOPEN_KIND_SDO_TX},
        {ENDLESS_CANOPEN_ID_SDO_RX, ENDLESS_CANOPEN_KIND_SDO_RX},
        {ENDLESS_CANOPEN_ID_HEARTBEAT, ENDLESS_CANOPEN_KIND_HEARTBEAT},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (id > table[i].base && id <= table[i].base + ENDLESS_CANOPEN_NODE_MAX) {
            *kind = table[i].kind;
            *node = (uint8_t)(id - table[i].base);
            return ENDLESS_OK;
        }
    }
    return ENDLESS_OK;
}

const char *endless_canopen_kind_str(endless_canopen_kind_t kind)
{
    switch (kind) {
    case ENDLESS_CANOPEN_KIND_ERROR: return "error frame";
    case ENDLESS_CANOPEN_KIND_NMT: return "NMT";
    case ENDLESS_CANOPEN_KIND_SYNC: return "SYNC";
    case ENDLESS_CANOPEN_KIND_EMCY: return "EMCY";
    case ENDLESS_CANOPEN_KIND_TPDO1: return "TPDO1";
    case ENDLESS_CANOPEN_KIND_RPDO1: return "RPDO1";
    case ENDLESS_CANOPEN_KIND_SDO_TX: return "SDO response";
    case ENDLESS_CANOPEN_KIND_SDO_RX: return "SDO request";
    case ENDLESS_CANOPEN_KIND_HEARTBEAT: return "heartbeat";
    case ENDLESS_CANOPEN_KIND_UNKNOWN: break;
    }
    return "unknown";
}

endless_status_t endless_canopen_encode_rpdo1(uint8_t node, const endless_canopen_rpdo1_t *v,
                                              uint8_t fd, endless_can_frame_t *frame)
{
    if (v == NULL || frame == NULL || !node_ok(node)) {
        return ENDLESS_E_ARG;
    }
    if (v->torque_offset_permille > ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX ||
        v->torque_offset_permille < -ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX) {
        return ENDLESS_E_RANGE;
    }
    frame_clear(frame, ENDLESS_CANOPEN_ID_RPDO1 + node, 8, fd);
    put_u16(frame->data, v->controlword);
    put_u32(frame->data + 2, u32_of(v->target_pos_cnt));
    put_u16(frame->data + 6, u16_of(v->torque_offset_permille));
    return ENDLESS_OK;
}

endless_status_t endless_canopen_decode_rpdo1(const endless_can_frame_t *frame, uint8_t *node,
                                              endless_canopen_rpdo1_t *v)
{
    if (frame == NULL || node == NULL || v == NULL) {
        return ENDLESS_E_ARG;
    }
    uint8_t n = 0;
    if (!data_frame(frame, ENDLESS_CANOPEN_ID_RPDO1, 8, &n)) {
        return ENDLESS_E_RANGE;
    }
    *node = n;
    v->controlword = get_u16(frame->data);
    v->target_pos_cnt = s32_of(get_u32(frame->data + 2));
    v->torque_offset_permille = s16_of(get_u16(frame->data + 6));
    return ENDLESS_OK;
}

endless_status_t endless_canopen_encode_tpdo1(uint8_t node, const endless_canopen_tpdo1_t *v,
                                              uint8_t fd, endless_can_frame_t *frame)
{
    if (v == NULL || frame == NULL || !node_ok(node)) {
        return ENDLESS_E_ARG;
    }
    frame_clear(frame, ENDLESS_CANOPEN_ID_TPDO1 + node, 8, fd);
    put_u16(frame->data, v->statusword);
    put_u32(frame->data + 2, u32_of(v->actual_pos_cnt));
    put_u16(frame->data + 6, u16_of(v->torque_actual_permille));
    return ENDLESS_OK;
}

endless_status_t endless_canopen_decode_tpdo1(const endless_can_frame_t *frame, uint8_t *node,
                                              endless_canopen_tpdo1_t *v)
{
    if (frame == NULL || node == NULL || v == NULL) {
        return ENDLESS_E_ARG;
    }
    uint8_t n = 0;
    if (!data_frame(frame, ENDLESS_CANOPEN_ID_TPDO1, 8, &n)) {
        return ENDLESS_E_RANGE;
    }
    *node = n;
    v->statusword = get_u16(frame->data);
    v->actual_pos_cnt = s32_of(get_u32(frame->data + 2));
    v->torque_actual_permille = s16_of(get_u16(frame->data + 6));
    return ENDLESS_OK;
}

static int nmt_cmd_ok(uint8_t cmd)
{
    return cmd == ENDLESS_CANOPEN_NMT_START || cmd == ENDLESS_CANOPEN_NMT_STOP ||
           cmd == ENDLESS_CANOPEN_NMT_PREOP || cmd == ENDLESS_CANOPEN_NMT_RESET ||
           cmd == ENDLESS_CANOPEN_NMT_RESET_COMM;
}

endless_status_t endless_canopen_encode_nmt(uint8_t cmd, uint8_t node, endless_can_frame_t *frame)
{
    if (frame == NULL || node > ENDLESS_CANOPEN_NODE_MAX || !nmt_cmd_ok(cmd)) {
        return ENDLESS_E_ARG;
    }
    frame_clear(frame, ENDLESS_CANOPEN_ID_NMT, 2, 0);
    frame->data[0] = cmd;
    frame->data[1] = node;
    return ENDLESS_OK;
}

endless_status_t endless_canopen_decode_nmt(const endless_can_frame_t *frame, uint8_t *cmd,
                                            uint8_t *node)
{
    if (frame == NULL || cmd == NULL || node == NULL) {
        return ENDLESS_E_ARG;
    }
    if ((frame->flags & (ENDLESS_CAN_FLAG_ERR | ENDLESS_CAN_FLAG_RTR)) != 0u ||
        frame->id != ENDLESS_CANOPEN_ID_NMT || frame->len != 2 || !nmt_cmd_ok(frame->data[0]) ||
        frame->data[1] > ENDLESS_CANOPEN_NODE_MAX) {
        return ENDLESS_E_RANGE;
    }
    *cmd = frame->data[0];
    *node = frame->data[1];
    return ENDLESS_OK;
}

endless_status_t endless_canopen_encode_sync(uint8_t fd, endless_can_frame_t *frame)
{
    if (frame == NULL) {
        return ENDLESS_E_ARG;
    }
    frame_clear(frame, ENDLESS_CANOPEN_ID_SYNC, 0, fd);
    return ENDLESS_OK;
}

static int hb_state_ok(uint8_t s)
{
    return s == ENDLESS_CANOPEN_HB_BOOTUP || s == ENDLESS_CANOPEN_HB_STOPPED ||
           s == ENDLESS_CANOPEN_HB_OPERATIONAL || s == ENDLESS_CANOPEN_HB_PREOP;
}

endless_status_t endless_canopen_encode_heartbeat(uint8_t node, uint8_t state,
                                                  endless_can_frame_t *frame)
{
    if (frame == NULL || !node_ok(node) || !hb_state_ok(state)) {
        return ENDLESS_E_ARG;
    }
    frame_clear(frame, ENDLESS_CANOPEN_ID_HEARTBEAT + node, 1, 0);
    frame->data[0] = state;
    return ENDLESS_OK;
}

endless_status_t endless_canopen_decode_heartbeat(const endless_can_frame_t *frame, uint8_t *node,
                                                  uint8_t *state)
{
    if (frame == NULL || node == NULL || state == NULL) {
        return ENDLESS_E_ARG;
    }
    uint8_t n = 0;
    if (!data_frame(frame, ENDLESS_CANOPEN_ID_HEARTBEAT, 1, &n)) {
        return ENDLESS_E_RANGE;
    }
    *node = n;
    *state = (uint8_t)(frame->data[0] & 0x7Fu);
    return ENDLESS_OK;
}

endless_status_t endless_canopen_encode_emcy(uint8_t node, const endless_canopen_emcy_t *v,
                                             endless_can_frame_t *frame)
{
    if (v == NULL || frame == NULL || !node_ok(node)) {
        return ENDLESS_E_ARG;
    }
    frame_clear(frame, ENDLESS_CANOPEN_ID_EMCY + node, 8, 0);
    put_u16(frame->data, v->error_code);
    frame->data[2] = v->error_register;
    memcpy(frame->data + 3, v->manufacturer, 5);
    return ENDLESS_OK;
}

endless_status_t endless_canopen_decode_emcy(const endless_can_frame_t *frame, uint8_t *node,
                                             endless_canopen_emcy_t *v)
{
    if (frame == NULL || node == NULL || v == NULL) {
        return ENDLESS_E_ARG;
    }
    uint8_t n = 0;
    if (!data_frame(frame, ENDLESS_CANOPEN_ID_EMCY, 8, &n)) {
        return ENDLESS_E_RANGE;
    }
    *node = n;
    v->error_code = get_u16(frame->data);
    v->error_register = frame->data[2];
    memcpy(v->manufacturer, frame->data + 3, 5);
    return ENDLESS_OK;
}

/* Expedited command bytes: download request 0x23 | (4 - size) << 2 (e = 1, s = 1),
 * download response 0x60, upload request 0x40, upload response 0x43 | (4 - size) << 2,
 * abort 0x80. */
endless_status_t endless_canopen_encode_sdo(uint8_t node, uint8_t to_drive, const endless_sdo_t *v,
                                            endless_can_frame_t *frame)
{
    if (v == NULL || frame == NULL || !node_ok(node)) {
        return ENDLESS_E_ARG;
    }
    uint8_t cmd = 0;
    uint32_t value = 0;
    switch (v->cmd) {
    case ENDLESS_SDO_DOWNLOAD_REQ:
    case ENDLESS_SDO_UPLOAD_RSP:
        if ((v->cmd == ENDLESS_SDO_DOWNLOAD_REQ) != (to_drive != 0u)) {
            return ENDLESS_E_ARG;
        }
        if (v->size < 1u || v->size > 4u) {
            return ENDLESS_E_ARG;
        }
        if (v->size < 4u && (v->value >> (8u * v->size)) != 0u) {
            return ENDLESS_E_ARG;
        }
        cmd = (uint8_t)((v->cmd == ENDLESS_SDO_DOWNLOAD_REQ ? 0x23u : 0x43u) |
                        (uint8_t)((4u - v->size) << 2));
        value = v->value;
        break;
    case ENDLESS_SDO_DOWNLOAD_RSP:
        if (to_drive) {
            return ENDLESS_E_ARG;
        }
        cmd = 0x60u;
        break;
    case ENDLESS_SDO_UPLOAD_REQ:
        if (!to_drive) {
            return ENDLESS_E_ARG;
        }
        cmd = 0x40u;
        break;
    case ENDLESS_SDO_ABORT:
        cmd = 0x80u;
        value = v->value;
        break;
    default: return ENDLESS_E_ARG;
    }
    frame_clear(frame, (to_drive ? ENDLESS_CANOPEN_ID_SDO_RX : ENDLESS_CANOPEN_ID_SDO_TX) + node, 8,
                0);
    frame->data[0] = cmd;
    put_u16(frame->data + 1, v->index);
    frame->data[3] = v->subindex;
    put_u32(frame->data + 4, value);
    return ENDLESS_OK;
}

endless_status_t endless_canopen_decode_sdo(const endless_can_frame_t *frame, uint8_t *node,
                                            uint8_t *to_drive, endless_sdo_t *v)
{
    if (frame == NULL || node == NULL || v == NULL) {
        return ENDLESS_E_ARG;
    }
    uint8_t n = 0;
    uint8_t dir = 0;
    if (data_frame(frame, ENDLESS_CANOPEN_ID_SDO_RX, 8, &n)) {
        dir = 1;
    } else if (!data_frame(frame, ENDLESS_CANOPEN_ID_SDO_TX, 8, &n)) {
        return ENDLESS_E_RANGE;
    }
    const uint8_t c = frame->data[0];
    endless_sdo_t r;
    memset(&r, 0, sizeof r);
    r.index = get_u16(frame->data + 1);
    r.subindex = frame->data[3];
    const uint32_t raw = get_u32(frame->data + 4);
    if (c == 0x80u) {
        r.cmd = ENDLESS_SDO_ABORT;
        r.value = raw;
    } else if (dir && (c & 0xF3u) == 0x23u) {
        r.cmd = ENDLESS_SDO_DOWNLOAD_REQ;
    } else if (!dir && (c & 0xF3u) == 0x43u) {
        r.cmd = ENDLESS_SDO_UPLOAD_RSP;
    } else if (!dir && c == 0x60u) {
        r.cmd = ENDLESS_SDO_DOWNLOAD_RSP;
    } else if (dir && c == 0x40u) {
        r.cmd = ENDLESS_SDO_UPLOAD_REQ;
    } else {
        return ENDLESS_E_RANGE;
    }
    if (r.cmd == ENDLESS_SDO_DOWNLOAD_REQ || r.cmd == ENDLESS_SDO_UPLOAD_RSP) {
        r.size = (uint8_t)(4u - ((c >> 2) & 3u));
        r.value = (r.size == 4u) ? raw : (raw & ((1u << (8u * r.size)) - 1u));
    }
    *node = n;
    if (to_drive != NULL) {
        *to_drive = dir;
    }
    *v = r;
    return ENDLESS_OK;
}

endless_cia402_state_t endless_cia402_decode_statusword(uint16_t sw)
{
    const uint16_t m4f = (uint16_t)(sw & 0x4Fu);
    const uint16_t m6f = (uint16_t)(sw & 0x6Fu);
    if (m4f == 0x00u) {
        return ENDLESS_CIA402_NOT_READY;
    }
    if (m4f == 0x40u) {
        return ENDLESS_CIA402_SWITCH_ON_DISABLED;
    }
    if (m6f == 0x21u) {
        return ENDLESS_CIA402_READY_TO_SWITCH_ON;
    }
    if (m6f == 0x23u) {
        return ENDLESS_CIA402_SWITCHED_ON;
    }
    if (m6f == 0x27u) {
        return ENDLESS_CIA402_OPERATION_ENABLED;
    }
    if (m6f == 0x07u) {
        return ENDLESS_CIA402_QUICK_STOP_ACTIVE;
    }
    if (m4f == 0x0Fu) {
        return ENDLESS_CIA402_FAULT_REACTION_ACTIVE;
    }
    if (m4f == 0x08u) {
        return ENDLESS_CIA402_FAULT;
    }
    return ENDLESS_CIA402_UNKNOWN;
}

uint16_t endless_cia402_statusword_of(endless_cia402_state_t state)
{
    switch (state) {
    case ENDLESS_CIA402_NOT_READY: return 0x0000u;
    case ENDLESS_CIA402_SWITCH_ON_DISABLED: return 0x0040u;
    case ENDLESS_CIA402_READY_TO_SWITCH_ON: return 0x0031u;
    case ENDLESS_CIA402_SWITCHED_ON: return 0x0033u;
    case ENDLESS_CIA402_OPERATION_ENABLED: return 0x0037u;
    case ENDLESS_CIA402_QUICK_STOP_ACTIVE: return 0x0017u;
    case ENDLESS_CIA402_FAULT_REACTION_ACTIVE: return 0x001Fu;
    case ENDLESS_CIA402_FAULT: return 0x0018u;
    case ENDLESS_CIA402_UNKNOWN: break;
    }
    return 0u;
}

/* Controlword command patterns (CiA 402 table "device control commands"), bit 7 aside. */
static int cw_is(uint16_t cw, uint16_t mask, uint16_t val)
{
    return (cw & mask) == val;
}

endless_cia402_state_t endless_cia402_next(endless_cia402_state_t state, uint16_t prev_cw,
                                           uint16_t cw)
{
    const int disable_voltage = cw_is(cw, 0x0082u, 0x0000u); /* xxxx xx0x, bit7 0 */
    const int quick_stop = cw_is(cw, 0x0086u, 0x0002u);      /* x01x */
    const int shutdown = cw_is(cw, 0x0087u, 0x0006u);        /* x110 */
    const int switch_on = cw_is(cw, 0x008Fu, 0x0007u);       /* 0111 */
    const int enable_op = cw_is(cw, 0x008Fu, 0x000Fu);       /* 1111 */
    const int reset_edge = (cw & 0x0080u) != 0u && (prev_cw & 0x0080u) == 0u;
    switch (state) {
    case ENDLESS_CIA402_SWITCH_ON_DISABLED:
        return shutdown ? ENDLESS_CIA402_READY_TO_SWITCH_ON : state;
    case ENDLESS_CIA402_READY_TO_SWITCH_ON:
        if (disable_voltage || quick_stop) {
            return ENDLESS_CIA402_SWITCH_ON_DISABLED;
        }
        if (switch_on) {
            return ENDLESS_CIA402_SWITCHED_ON;
        }
        if (enable_op) { /* 3 then 4 in one go, as drives allow */
            return ENDLESS_CIA402_OPERATION_ENABLED;
        }
        return state;
    case ENDLESS_CIA402_SWITCHED_ON:
        if (disable_voltage || quick_stop) {
            return ENDLESS_CIA402_SWITCH_ON_DISABLED;
        }
        if (shutdown) {
            return ENDLESS_CIA402_READY_TO_SWITCH_ON;
        }
        if (enable_op) {
            return ENDLESS_CIA402_OPERATION_ENABLED;
        }
        return state;
    case ENDLESS_CIA402_OPERATION_ENABLED:
        if (disable_voltage) {
            return ENDLESS_CIA402_SWITCH_ON_DISABLED;
        }
        if (quick_stop) {
            return ENDLESS_CIA402_QUICK_STOP_ACTIVE;
        }
        if (shutdown) {
            return ENDLESS_CIA402_READY_TO_SWITCH_ON;
        }
        if (switch_on) {
            return ENDLESS_CIA402_SWITCHED_ON;
        }
        return state;
    case ENDLESS_CIA402_QUICK_STOP_ACTIVE:
        if (disable_voltage) {
            return ENDLESS_CIA402_SWITCH_ON_DISABLED;
        }
        if (enable_op) {
            return ENDLESS_CIA402_OPERATION_ENABLED;
        }
        return state;
    case ENDLESS_CIA402_FAULT: return reset_edge ? ENDLESS_CIA402_SWITCH_ON_DISABLED : state;
    case ENDLESS_CIA402_NOT_READY:
    case ENDLESS_CIA402_FAULT_REACTION_ACTIVE:
    case ENDLESS_CIA402_UNKNOWN: break;
    }
    return state;
}

const char *endless_cia402_state_str(endless_cia402_state_t state)
{
    switch (state) {
    case ENDLESS_CIA402_NOT_READY: return "not ready to switch on";
    case ENDLESS_CIA402_SWITCH_ON_DISABLED: return "switch on disabled";
    case ENDLESS_CIA402_READY_TO_SWITCH_ON: return "ready to switch on";
    case ENDLESS_CIA402_SWITCHED_ON: return "switched on";
    case ENDLESS_CIA402_OPERATION_ENABLED: return "operation enabled";
    case ENDLESS_CIA402_QUICK_STOP_ACTIVE: return "quick stop active";
    case ENDLESS_CIA402_FAULT_REACTION_ACTIVE: return "fault reaction active";
    case ENDLESS_CIA402_FAULT: return "fault";
    case ENDLESS_CIA402_UNKNOWN: break;
    }
    return "unknown";
}

uint32_t endless_canopen_frame_bits(uint8_t len)
{
    if (len > 8u) {
        return 0;
    }
    const uint32_t n = len;
    return 44u + 8u * n + (34u + 8u * n - 1u) / 4u + 3u;
}

/* FD frame, 11-bit id. Nominal phase: SOF, 11 id bits, RRS, IDE, FDF, res, BRS = 17 bits,
 * worst-case stuffing floor((17 - 1) / 4) = 4; after the CRC: CRC delimiter, ACK slot, ACK
 * delimiter, EOF (7) and intermission (3) = 13 bits unstuffed. Data phase: ESI and DLC
 * (5 bits) plus the data, dynamically stuffed (worst case floor((5 + 8 len - 1) / 4)), then
 * the stuff count (4 bits) and the CRC (17 bits up to 16 bytes, 21 above) with a fixed stuff
 * bit before every 4 bits: ceil((4 + crc) / 4). */
static int fd_len_ok(uint8_t len)
{
    return len <= 8u || len == 12u || len == 16u || len == 20u || len == 24u || len == 32u ||
           len == 48u || len == 64u;
}

uint64_t endless_canopen_fd_frame_ns(uint8_t len, uint32_t nominal_bps, uint32_t data_bps)
{
    if (!fd_len_ok(len) || nominal_bps == 0u || data_bps == 0u) {
        return 0;
    }
    const uint64_t nominal_bits = 17u + 4u + 13u;
    const uint64_t crc = (len <= 16u) ? 17u : 21u;
    const uint64_t dyn = 5u + 8u * (uint64_t)len;
    const uint64_t data_bits = dyn + (dyn - 1u) / 4u + 4u + crc + (4u + crc + 3u) / 4u;
    /* ceil each phase to whole nanoseconds, so the result is an upper bound */
    const uint64_t t_nom = (nominal_bits * 1000000000u + nominal_bps - 1u) / nominal_bps;
    const uint64_t t_dat = (data_bits * 1000000000u + data_bps - 1u) / data_bps;
    return t_nom + t_dat;
}

endless_status_t endless_canopen_pdo1_config(uint8_t node, int tpdo, uint8_t type, uint8_t k,
                                             endless_sdo_t *s)
{
    if (s == NULL || node < ENDLESS_CANOPEN_NODE_MIN || node > ENDLESS_CANOPEN_NODE_MAX ||
        k >= ENDLESS_CANOPEN_PDO1_CONFIG_STEPS) {
        return ENDLESS_E_ARG;
    }
    static const uint32_t rmap[ENDLESS_CANOPEN_PDO1_ENTRIES] = {
        ENDLESS_CANOPEN_RPDO1_MAP_0, ENDLESS_CANOPEN_RPDO1_MAP_1, ENDLESS_CANOPEN_RPDO1_MAP_2};
    static const uint32_t tmap[ENDLESS_CANOPEN_PDO1_ENTRIES] = {
        ENDLESS_CANOPEN_TPDO1_MAP_0, ENDLESS_CANOPEN_TPDO1_MAP_1, ENDLESS_CANOPEN_TPDO1_MAP_2};
    const uint16_t comm = tpdo ? ENDLESS_CANOPEN_OD_TPDO1_COMM : ENDLESS_CANOPEN_OD_RPDO1_COMM;
    const uint16_t map = tpdo ? ENDLESS_CANOPEN_OD_TPDO1_MAP : ENDLESS_CANOPEN_OD_RPDO1_MAP;
    const uint32_t cob = (tpdo ? 0x180u : 0x200u) + node;
    const uint32_t *e = tpdo ? tmap : rmap;
    memset(s, 0, sizeof *s);
    s->cmd = ENDLESS_SDO_DOWNLOAD_REQ;
    s->size = 4;
    switch (k) {
    case 0:
        s->index = comm;
        s->subindex = 1;
        s->value = cob | ENDLESS_CANOPEN_PDO_NOT_VALID;
        break;
    case 1:
        s->index = map;
        s->size = 1;
        break;
    case 2:
    case 3:
    case 4:
        s->index = map;
        s->subindex = (uint8_t)(k - 1u);
        s->value = e[k - 2u];
        break;
    case 5:
        s->index = map;
        s->size = 1;
        s->value = ENDLESS_CANOPEN_PDO1_ENTRIES;
        break;
    case 6:
        s->index = comm;
        s->subindex = 2;
        s->size = 1;
        s->value = type == 0u ? 1u : type;
        break;
    default:
        s->index = comm;
        s->subindex = 1;
        s->value = cob;
        break;
    }
    return ENDLESS_OK;
}
