/* The reference CiA 402 drive (drive.h). */
#include "endless/protocol/drive.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

static int is_operational(const endless_drive_t *d)
{
    return d->nmt == ENDLESS_CANOPEN_HB_OPERATIONAL;
}

static int is_ideal(const endless_drive_t *d)
{
    return d->cfg.lag_s == 0.0;
}

static void emit(endless_drive_t *d, endless_drive_tx_t *tx, const endless_can_frame_t *f)
{
    if (d->fault.silent) {
        return;
    }
    if (tx->n >= tx->cap || tx->frame == NULL) {
        ++d->stats.tx_dropped;
        return;
    }
    tx->frame[tx->n] = *f;
    ++tx->n;
}

static void od_comm_reset(endless_drive_t *d);
static void od_app_reset(endless_drive_t *d);
static void pdo_event(endless_drive_t *d, endless_drive_tx_t *tx);
static void consumer_poll(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx);
static void consumer_heard(endless_drive_t *d, const endless_can_frame_t *f, uint64_t t_us);
static int tpdo_build(const endless_drive_t *d, endless_can_frame_t *f);
static endless_status_t rpdo_apply(endless_drive_t *d, const endless_can_frame_t *frame,
                                   endless_drive_tx_t *tx);

endless_status_t endless_drive_config_default(endless_drive_config_t *cfg, uint8_t node)
{
    if (cfg == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(cfg, 0, sizeof *cfg);
    cfg->node = node;
    cfg->quick_stop_option = 2u;
    cfg->heartbeat_ms = 50u;
    cfg->rated_torque_mnm = 2000u;
    cfg->counts_per_m = 130379.7;
    cfg->lag_s = 0.01;
    cfg->max_speed_mps = 1.0;
    cfg->max_accel_mps2 = 5.0;
    cfg->torque_permille_per_m = 1.0e4;
    return ENDLESS_OK;
}

static int positive(double v)
{
    return isfinite(v) && v > 0.0;
}

endless_status_t endless_drive_init(endless_drive_t *d, const endless_drive_config_t *cfg,
                                    double pos_cnt)
{
    if (d == NULL || cfg == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(d, 0, sizeof *d);
    const int ideal = cfg->lag_s == 0.0;
    if (cfg->node < ENDLESS_CANOPEN_NODE_MIN || cfg->node > ENDLESS_CANOPEN_NODE_MAX ||
        (cfg->quick_stop_option != 2u && cfg->quick_stop_option != 6u) ||
        !positive(cfg->counts_per_m) || !isfinite(cfg->lag_s) || cfg->lag_s < 0.0 ||
        cfg->lag_s > 10.0 || (!ideal && !positive(cfg->max_speed_mps)) ||
        (!ideal && !positive(cfg->max_accel_mps2)) || !isfinite(cfg->torque_permille_per_m) ||
        cfg->torque_permille_per_m < 0.0 || cfg->brake_mode > ENDLESS_DRIVE_BRAKE_OUTPUT ||
        !isfinite(pos_cnt) || pos_cnt < -2147483648.0 || pos_cnt > 2147483647.0) {
        return ENDLESS_E_RANGE;
    }
    d->cfg = *cfg;
    d->nmt = ENDLESS_CANOPEN_HB_BOOTUP;
    d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED; /* NOT READY -> here is drive-internal */
    d->interp_exp = -3;
    d->heartbeat_ms = cfg->heartbeat_ms;
    d->pos_cnt = pos_cnt;
    d->target_cnt = (int32_t)lround(pos_cnt);
    d->od.qs_option_boot = cfg->quick_stop_option;
    od_comm_reset(d);
    od_app_reset(d);
    d->prev_target = d->target_cnt;
    d->brake_applied = 1u; /* powered up with the power stage off: the brake holds */
    d->brake_closed = 1u;
    return ENDLESS_OK;
}

int32_t endless_drive_position_cnt(const endless_drive_t *d)
{
    const double p = d->pos_cnt;
    if (p >= 2147483647.0) {
        return INT32_MAX;
    }
    if (p <= -2147483648.0) {
        return INT32_MIN;
    }
    return (int32_t)lround(p);
}

uint16_t endless_drive_statusword(const endless_drive_t *d)
{
    uint16_t sw = (uint16_t)(endless_cia402_statusword_of(d->cia) | ENDLESS_DRIVE_SW_REMOTE);
    if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED) {
        const double cpm = d->cfg.counts_per_m;
        if (fabs((double)d->target_cnt - d->pos_cnt) < 0.5 * cpm * 1e-3 &&
            fabs(d->vel_cnt_s) < 1e-3 * cpm) {
            sw |= ENDLESS_DRIVE_SW_TARGET_REACHED;
        }
        if (d->mode == ENDLESS_CANOPEN_MODE_CSP) {
            sw |= ENDLESS_DRIVE_SW_FOLLOWING;
        }
    }
    return sw;
}

int16_t endless_drive_torque_permille(const endless_drive_t *d)
{
    double t = 0.0;
    if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED || d->cia == ENDLESS_CIA402_QUICK_STOP_ACTIVE) {
        t = (double)d->torque_offset_permille + d->cfg.torque_permille_per_m *
                                                    ((double)d->target_cnt - d->pos_cnt) /
                                                    d->cfg.counts_per_m;
    }
    const double max = (double)ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX;
    t = t < -max ? -max : (t > max ? max : t);
    return (int16_t)lround(t);
}

static void heartbeat(endless_drive_t *d, uint8_t state, endless_drive_tx_t *tx)
{
    endless_can_frame_t f;
    if (endless_canopen_encode_heartbeat(d->cfg.node, state, &f) == ENDLESS_OK) {
        emit(d, tx, &f);
    }
}

/* boot-up heartbeat, then pre-operational with the heartbeat period of the boot */
static void boot(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx)
{
    d->booted = 1u;
    d->heartbeat_ms = d->cfg.heartbeat_ms;
    od_comm_reset(d);
    heartbeat(d, ENDLESS_CANOPEN_HB_BOOTUP, tx);
    d->nmt = ENDLESS_CANOPEN_HB_PREOP;
    d->next_heartbeat_us = t_us + (uint64_t)d->heartbeat_ms * 1000u;
}

static void application_reset(endless_drive_t *d)
{
    d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED;
    d->cw = 0;
    d->mode = 0;
    d->interp_period = 0;
    d->interp_exp = -3;
    d->vel_cnt_s = 0.0;
    d->target_cnt = endless_drive_position_cnt(d);
    d->torque_offset_permille = 0;
    d->error_register = 0;
    d->emcy_code = 0;
    od_app_reset(d);
    d->digital_out = 0;
}

endless_status_t endless_drive_reset(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx)
{
    if (d == NULL || tx == NULL) {
        return ENDLESS_E_ARG;
    }
    application_reset(d);
    boot(d, t_us, tx);
    return ENDLESS_OK;
}

static void send_emcy(endless_drive_t *d, uint16_t code, endless_drive_tx_t *tx)
{
    endless_canopen_emcy_t e;
    memset(&e, 0, sizeof e);
    e.error_code = code;
    e.error_register = d->error_register;
    endless_can_frame_t f;
    if (endless_canopen_encode_emcy(d->cfg.node, &e, &f) == ENDLESS_OK) {
        emit(d, tx, &f);
    }
}

endless_status_t endless_drive_emcy(endless_drive_t *d, uint16_t code, endless_drive_tx_t *tx)
{
    if (d == NULL || tx == NULL || code == 0u) {
        return ENDLESS_E_ARG;
    }
    d->emcy_code = code;
    d->error_register = (uint8_t)(d->error_register | 0x01u);
    d->cia = fabs(d->vel_cnt_s) > 0.0 ? ENDLESS_CIA402_FAULT_REACTION_ACTIVE : ENDLESS_CIA402_FAULT;
    send_emcy(d, code, tx);
    return ENDLESS_OK;
}

static void brake_update(endless_drive_t *d, uint64_t t_us);

endless_status_t endless_drive_poll(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx)
{
    if (d == NULL || tx == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!d->booted) {
        boot(d, t_us, tx);
    }
    /* a brake engages and opens in time, also between SYNCs and after the last one */
    brake_update(d, t_us);
    /* held-back TPDOs leave even if the drive fell silent since: they were on their way */
    for (uint32_t k = 0; k < ENDLESS_DRIVE_LATE_MAX && d->late_n > 0u; ++k) {
        const endless_drive_late_t *l = &d->late[d->late_head];
        if (l->due_us > t_us) {
            break;
        }
        if (tx->n < tx->cap && tx->frame != NULL) {
            tx->frame[tx->n++] = l->frame;
        } else {
            ++d->stats.tx_dropped;
        }
        d->late_head = (d->late_head + 1u) % ENDLESS_DRIVE_LATE_MAX;
        --d->late_n;
    }
    consumer_poll(d, t_us, tx);
    if (d->heartbeat_ms != 0u && t_us >= d->next_heartbeat_us) {
        const uint64_t next = d->next_heartbeat_us + (uint64_t)d->heartbeat_ms * 1000u;
        d->next_heartbeat_us = next > t_us ? next : t_us;
        if (!d->fault.heartbeat_stop) {
            heartbeat(d, d->nmt, tx);
        }
    }
    return ENDLESS_OK;
}

uint64_t endless_drive_next_due_us(const endless_drive_t *d)
{
    if (d == NULL) {
        return UINT64_MAX;
    }
    if (!d->booted) {
        return 0;
    }
    uint64_t t = UINT64_MAX;
    if (d->heartbeat_ms != 0u) {
        t = d->next_heartbeat_us;
    }
    if (d->late_n > 0u && d->late[d->late_head].due_us < t) {
        t = d->late[d->late_head].due_us;
    }
    return t;
}

static void on_nmt(endless_drive_t *d, uint8_t cmd, uint64_t t_us, endless_drive_tx_t *tx)
{
    switch (cmd) {
    case ENDLESS_CANOPEN_NMT_START: d->nmt = ENDLESS_CANOPEN_HB_OPERATIONAL; break;
    case ENDLESS_CANOPEN_NMT_STOP: d->nmt = ENDLESS_CANOPEN_HB_STOPPED; break;
    case ENDLESS_CANOPEN_NMT_PREOP: d->nmt = ENDLESS_CANOPEN_HB_PREOP; break;
    case ENDLESS_CANOPEN_NMT_RESET:
        application_reset(d);
        boot(d, t_us, tx);
        break;
    case ENDLESS_CANOPEN_NMT_RESET_COMM: boot(d, t_us, tx); break;
    default: break;
    }
}

/* ---- SDO server ----------------------------------------------------------------------- */

typedef struct {
    uint16_t index;
    uint8_t sub_lo, sub_hi; /* the subindices of the entry */
    uint8_t size;
    uint8_t writable;
} od_entry_t;

#define OD_RPDO_COMM 0x1400u
#define OD_RPDO_MAP 0x1600u
#define OD_TPDO_COMM 0x1800u
#define OD_TPDO_MAP 0x1A00u

static const od_entry_t k_od[ENDLESS_DRIVE_OD_SIZE] = {
    {ENDLESS_DRIVE_OD_DEVICE_TYPE, 0, 0, 4, 0},
    {ENDLESS_DRIVE_OD_ERROR_REGISTER, 0, 0, 1, 0},
    {ENDLESS_CANOPEN_OD_CYCLE_PERIOD, 0, 0, 4, 1},
    {ENDLESS_CANOPEN_OD_CONSUMER_HEARTBEAT, 0, 0, 1, 0},
    {ENDLESS_CANOPEN_OD_CONSUMER_HEARTBEAT, 1, 1, 4, 1},
    {ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER, 0, 0, 2, 1},
    {ENDLESS_CANOPEN_OD_IDENTITY, 0, 0, 1, 0},
    {ENDLESS_CANOPEN_OD_IDENTITY, 1, 4, 4, 0},
    {OD_RPDO_COMM, 0, 0, 1, 0},
    {OD_RPDO_COMM, 1, 1, 4, 1},
    {OD_RPDO_COMM, 2, 2, 1, 1},
    {OD_RPDO_MAP, 0, 0, 1, 1},
    {OD_RPDO_MAP, 1, ENDLESS_DRIVE_PDO_MAP_MAX, 4, 1},
    {OD_TPDO_COMM, 0, 0, 1, 0},
    {OD_TPDO_COMM, 1, 1, 4, 1},
    {OD_TPDO_COMM, 2, 2, 1, 1},
    {OD_TPDO_MAP, 0, 0, 1, 1},
    {OD_TPDO_MAP, 1, ENDLESS_DRIVE_PDO_MAP_MAX, 4, 1},
    {ENDLESS_CANOPEN_OD_ABORT_CONNECTION, 0, 0, 2, 1},
    {ENDLESS_CANOPEN_OD_CONTROLWORD, 0, 0, 2, 1},
    {ENDLESS_CANOPEN_OD_STATUSWORD, 0, 0, 2, 0},
    {ENDLESS_CANOPEN_OD_QUICK_STOP_OPTION, 0, 0, 2, 1},
    {ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 0, 1, 1},
    {ENDLESS_DRIVE_OD_MODE_DISPLAY, 0, 0, 1, 0},
    {ENDLESS_CANOPEN_OD_POSITION_ACTUAL, 0, 0, 4, 0},
    {ENDLESS_CANOPEN_OD_MAX_TORQUE, 0, 0, 2, 1},
    {ENDLESS_CANOPEN_OD_RATED_TORQUE, 0, 0, 4, 0},
    {ENDLESS_CANOPEN_OD_TORQUE_ACTUAL, 0, 0, 2, 0},
    {ENDLESS_CANOPEN_OD_TARGET_POSITION, 0, 0, 4, 1},
    {ENDLESS_CANOPEN_OD_SW_POSITION_LIMIT, 0, 0, 1, 0},
    {ENDLESS_CANOPEN_OD_SW_POSITION_LIMIT, 1, 2, 4, 1},
    {ENDLESS_CANOPEN_OD_QUICK_STOP_DECEL, 0, 0, 4, 1},
    {ENDLESS_CANOPEN_OD_TORQUE_OFFSET, 0, 0, 2, 1},
    {ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 1, 2, 1, 1},
    {ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS, 1, 1, 4, 1},
    {ENDLESS_CANOPEN_OD_SUPPORTED_MODES, 0, 0, 4, 0},
};

static void controlword(endless_drive_t *d, uint16_t cw, endless_drive_tx_t *tx)
{
    if (d->fault.no_enable) {
        return;
    }
    const endless_cia402_state_t before = d->cia;
    d->cia = endless_cia402_next(d->cia, d->cw, cw);
    if (before == ENDLESS_CIA402_FAULT && (d->cw & ENDLESS_CIA402_CW_FAULT_RESET) == 0u &&
        (cw & ENDLESS_CIA402_CW_FAULT_RESET) != 0u) {
        d->error_register = 0;
        d->emcy_code = 0;
        ++d->stats.fault_resets;
        send_emcy(d, 0u, tx); /* "error reset / no error" */
    }
    d->cw = cw;
}

/* ---- object dictionary side: PDOs, identity, heartbeat consumer, limits ------------------ */

/* factory communication objects (reset communication): not endless's PDO layout */
static void od_comm_reset(endless_drive_t *d)
{
    endless_drive_od_t *o = &d->od;
    memset(&o->rpdo, 0, sizeof o->rpdo);
    memset(&o->tpdo, 0, sizeof o->tpdo);
    o->rpdo.cob_id = 0x200u + d->cfg.node;
    o->rpdo.type = 255u;
    o->rpdo.n = 1u;
    o->rpdo.map[0] = ENDLESS_CANOPEN_RPDO1_MAP_0; /* controlword only */
    o->tpdo.cob_id = 0x180u + d->cfg.node;
    o->tpdo.type = 255u;
    o->tpdo.n = 1u;
    o->tpdo.map[0] = ENDLESS_CANOPEN_TPDO1_MAP_0; /* statusword only */
    o->cycle_period_us = 0u;
    o->consumer_hb = 0u;
    o->sync_count = 0u;
    o->tpdo_last_len = 0u;
    o->master_seen = 0u;
    o->master_lost = 0u;
}

/* factory drive objects (reset node) */
static void od_app_reset(endless_drive_t *d)
{
    endless_drive_od_t *o = &d->od;
    o->abort_connection = 1;
    d->cfg.quick_stop_option = o->qs_option_boot;
    o->quick_stop_decel = 0u;
    o->max_torque_permille = 3000u;
    o->sw_limit_cnt[0] = 0;
    o->sw_limit_cnt[1] = 0;
}

static uint32_t identity(const endless_drive_t *d, uint8_t sub)
{
    const uint32_t serial =
        d->cfg.serial != 0u ? d->cfg.serial : ENDLESS_DRIVE_SERIAL_BASE + d->cfg.node;
    const uint32_t wrong = d->fault.wrong_identity ? 1u : 0u;
    switch (sub) {
    case 1: return ENDLESS_DRIVE_VENDOR_ID;
    case 2: return ENDLESS_DRIVE_PRODUCT_CODE + wrong;
    case 3: return ENDLESS_DRIVE_REVISION;
    default: return serial + 0x100u * wrong;
    }
}

/* bits of a mappable object, or 0; rx: into an RPDO */
static uint32_t mappable_bits(uint32_t entry, int rx)
{
    switch (entry >> 16) {
    case ENDLESS_CANOPEN_OD_CONTROLWORD: return rx ? 16u : 0u;
    case ENDLESS_CANOPEN_OD_TARGET_POSITION: return rx ? 32u : 0u;
    case ENDLESS_CANOPEN_OD_TORQUE_OFFSET: return rx ? 16u : 0u;
    case ENDLESS_CANOPEN_OD_STATUSWORD: return rx ? 0u : 16u;
    case ENDLESS_CANOPEN_OD_POSITION_ACTUAL: return rx ? 0u : 32u;
    case ENDLESS_CANOPEN_OD_TORQUE_ACTUAL: return rx ? 0u : 16u;
    case ENDLESS_DRIVE_OD_MODE_DISPLAY: return rx ? 0u : 8u;
    default: return 0u;
    }
}

/* the mapping count n of p is acceptable: every entry mappable, at most 64 bits */
static uint32_t check_mapping(const endless_drive_pdo_t *p, uint32_t n, int rx)
{
    if (n > ENDLESS_DRIVE_PDO_MAP_MAX) {
        return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
    }
    uint32_t bits = 0;
    for (uint32_t k = 0; k < n; k++) {
        const uint32_t b = mappable_bits(p->map[k], rx);
        if (b == 0u || (p->map[k] & 0xFFu) != b || ((p->map[k] >> 8) & 0xFFu) != 0u) {
            return ENDLESS_CANOPEN_SDO_ABORT_NOT_MAPPABLE;
        }
        bits += b;
    }
    return bits > 64u ? ENDLESS_CANOPEN_SDO_ABORT_PDO_LENGTH : 0u;
}

static uint32_t pdo_read(const endless_drive_t *d, uint16_t index, uint8_t sub)
{
    const int rx = index == OD_RPDO_COMM || index == OD_RPDO_MAP;
    const endless_drive_pdo_t *p = rx ? &d->od.rpdo : &d->od.tpdo;
    if (index == OD_RPDO_COMM || index == OD_TPDO_COMM) {
        return sub == 0u ? 2u : (sub == 1u ? p->cob_id : p->type);
    }
    if (sub == 0u) {
        return p->n;
    }
    const uint32_t e = p->map[sub - 1u];
    return d->fault.bad_readback ? e + 0x100u : e;
}

static uint32_t pdo_write(endless_drive_t *d, uint16_t index, uint8_t sub, uint32_t v)
{
    const int rx = index == OD_RPDO_COMM || index == OD_RPDO_MAP;
    endless_drive_pdo_t *p = rx ? &d->od.rpdo : &d->od.tpdo;
    const int valid = (p->cob_id & ENDLESS_CANOPEN_PDO_NOT_VALID) == 0u;
    if (index == OD_RPDO_COMM || index == OD_TPDO_COMM) {
        if (sub == 1u) {
            /* CiA 301: only the valid bit may change while valid; the id is this node's */
            const uint32_t id = (rx ? 0x200u : 0x180u) + d->cfg.node;
            if ((v & 0x7FFu) != id || (v & 0x7FFFF800u) != 0u) {
                return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
            }
            p->cob_id = v;
            d->od.sync_count = 0u;
            d->od.tpdo_last_len = 0u;
            return 0u;
        }
        if (v > 240u && v != 254u && v != 255u) {
            return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
        }
        p->type = (uint8_t)v;
        return 0u;
    }
    if (valid) {
        return ENDLESS_CANOPEN_SDO_ABORT_STATE;
    }
    if (sub == 0u) {
        const uint32_t why = check_mapping(p, v, rx);
        if (why != 0u) {
            return why;
        }
        p->n = (uint8_t)v;
        return 0u;
    }
    if (p->n != 0u) {
        return ENDLESS_CANOPEN_SDO_ABORT_STATE;
    }
    p->map[sub - 1u] = v;
    return 0u;
}

/* the value of a readable object (index and sub checked by the caller) */
static uint32_t od_read(const endless_drive_t *d, uint16_t index, uint8_t sub)
{
    switch (index) {
    case ENDLESS_DRIVE_OD_DEVICE_TYPE: return ENDLESS_DRIVE_DEVICE_TYPE;
    case ENDLESS_DRIVE_OD_ERROR_REGISTER: return d->error_register;
    case ENDLESS_CANOPEN_OD_CYCLE_PERIOD: return d->od.cycle_period_us;
    case ENDLESS_CANOPEN_OD_CONSUMER_HEARTBEAT: return sub == 0u ? 1u : d->od.consumer_hb;
    case ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER: return d->heartbeat_ms;
    case ENDLESS_CANOPEN_OD_IDENTITY: return sub == 0u ? 4u : identity(d, sub);
    case OD_RPDO_COMM:
    case OD_RPDO_MAP:
    case OD_TPDO_COMM:
    case OD_TPDO_MAP: return pdo_read(d, index, sub);
    case ENDLESS_CANOPEN_OD_ABORT_CONNECTION: return (uint16_t)d->od.abort_connection;
    case ENDLESS_CANOPEN_OD_QUICK_STOP_OPTION: return d->cfg.quick_stop_option;
    case ENDLESS_CANOPEN_OD_MAX_TORQUE: return d->od.max_torque_permille;
    case ENDLESS_CANOPEN_OD_SW_POSITION_LIMIT:
        return sub == 0u ? 2u : (uint32_t)d->od.sw_limit_cnt[sub - 1u];
    case ENDLESS_CANOPEN_OD_QUICK_STOP_DECEL: return d->od.quick_stop_decel;
    case ENDLESS_CANOPEN_OD_SUPPORTED_MODES: return ENDLESS_DRIVE_SUPPORTED_MODES;
    case ENDLESS_CANOPEN_OD_CONTROLWORD: return d->cw;
    case ENDLESS_CANOPEN_OD_STATUSWORD: return endless_drive_statusword(d);
    case ENDLESS_CANOPEN_OD_MODE_OF_OPERATION:
    case ENDLESS_DRIVE_OD_MODE_DISPLAY: return (uint8_t)d->mode;
    case ENDLESS_CANOPEN_OD_POSITION_ACTUAL: return (uint32_t)endless_drive_position_cnt(d);
    case ENDLESS_CANOPEN_OD_RATED_TORQUE: return d->cfg.rated_torque_mnm;
    case ENDLESS_CANOPEN_OD_TORQUE_ACTUAL: return (uint16_t)endless_drive_torque_permille(d);
    case ENDLESS_CANOPEN_OD_TARGET_POSITION: return (uint32_t)d->target_cnt;
    case ENDLESS_CANOPEN_OD_TORQUE_OFFSET: return (uint16_t)d->torque_offset_permille;
    case ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS: return d->digital_out;
    default: return sub == 1u ? d->interp_period : (uint8_t)d->interp_exp; /* 0x60C2 */
    }
}

/* a write of a writable object of the right size; returns the abort code or 0 */
static uint32_t od_write(endless_drive_t *d, const endless_sdo_t *req, uint64_t t_us,
                         endless_drive_tx_t *tx)
{
    const uint32_t v = req->value;
    switch (req->index) {
    case ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER:
        d->heartbeat_ms = (uint16_t)v;
        d->next_heartbeat_us = t_us + (uint64_t)d->heartbeat_ms * 1000u;
        return 0;
    case ENDLESS_CANOPEN_OD_CYCLE_PERIOD: d->od.cycle_period_us = v; return 0;
    case ENDLESS_CANOPEN_OD_CONSUMER_HEARTBEAT:
        if ((v >> 24) != 0u || ((v >> 16) & 0xFFu) > 127u) {
            return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
        }
        d->od.consumer_hb = v;
        d->od.master_seen = 0u;
        d->od.master_lost = 0u;
        return 0;
    case OD_RPDO_COMM:
    case OD_RPDO_MAP:
    case OD_TPDO_COMM:
    case OD_TPDO_MAP: return pdo_write(d, req->index, req->subindex, v);
    case ENDLESS_CANOPEN_OD_ABORT_CONNECTION: {
        const int16_t a = (int16_t)(uint16_t)v;
        if (a < 0 || a > 3) {
            return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
        }
        d->od.abort_connection = a;
        return 0;
    }
    case ENDLESS_CANOPEN_OD_QUICK_STOP_OPTION:
        /* the two options this drive implements: to SWITCH ON DISABLED, or stay */
        if (v != 2u && v != 6u) {
            return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
        }
        d->cfg.quick_stop_option = (uint8_t)v;
        return 0;
    case ENDLESS_CANOPEN_OD_MAX_TORQUE: d->od.max_torque_permille = (uint16_t)v; return 0;
    case ENDLESS_CANOPEN_OD_SW_POSITION_LIMIT:
        d->od.sw_limit_cnt[req->subindex - 1u] = (int32_t)v;
        return 0;
    case ENDLESS_CANOPEN_OD_QUICK_STOP_DECEL: d->od.quick_stop_decel = v; return 0;
    case ENDLESS_CANOPEN_OD_CONTROLWORD: controlword(d, (uint16_t)v, tx); return 0;
    case ENDLESS_CANOPEN_OD_MODE_OF_OPERATION: d->mode = (int8_t)(uint8_t)v; return 0;
    case ENDLESS_CANOPEN_OD_TARGET_POSITION: d->target_cnt = (int32_t)v; return 0;
    case ENDLESS_CANOPEN_OD_TORQUE_OFFSET: {
        const int16_t t = (int16_t)(uint16_t)v;
        if (t < -ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX || t > ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX) {
            return ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
        }
        d->torque_offset_permille = t;
        return 0;
    }
    case ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS:
        d->digital_out = v;
        brake_update(d, t_us); /* the brake's time runs from the write, not from a SYNC */
        return 0;
    default: /* 0x60C2 */
        if (req->subindex == 1u) {
            d->interp_period = (uint8_t)v;
        } else {
            d->interp_exp = (int8_t)(uint8_t)v;
        }
        return 0;
    }
}

/* the value of a mapped object, as its bits */
static uint32_t mapped_value(const endless_drive_t *d, uint32_t entry)
{
    return od_read(d, (uint16_t)(entry >> 16), 0u);
}

/* TPDO1 with the mapping of 0x1A00; 0 when the TPDO is not valid */
static int tpdo_build(const endless_drive_t *d, endless_can_frame_t *f)
{
    const endless_drive_pdo_t *p = &d->od.tpdo;
    if ((p->cob_id & ENDLESS_CANOPEN_PDO_NOT_VALID) != 0u) {
        return 0;
    }
    memset(f, 0, sizeof *f);
    f->id = p->cob_id & 0x7FFu;
    f->flags = d->cfg.fd ? ENDLESS_CAN_FLAG_FD : 0u;
    uint32_t at = 0;
    for (uint32_t k = 0; k < p->n && k < ENDLESS_DRIVE_PDO_MAP_MAX; k++) {
        const uint32_t bytes = (p->map[k] & 0xFFu) / 8u;
        const uint32_t v = mapped_value(d, p->map[k]);
        for (uint32_t b = 0; b < bytes && at < 8u; b++) {
            f->data[at++] = (uint8_t)(v >> (8u * b));
        }
    }
    f->len = (uint8_t)at;
    return 1;
}

/* an event-driven TPDO (type 254/255) leaves when its data changed */
static void pdo_event(endless_drive_t *d, endless_drive_tx_t *tx)
{
    endless_drive_od_t *o = &d->od;
    if (!is_operational(d) || o->tpdo.type < 254u) {
        return;
    }
    endless_can_frame_t f;
    if (!tpdo_build(d, &f)) {
        return;
    }
    if (o->tpdo_last_len == f.len && memcmp(o->tpdo_last, f.data, f.len) == 0) {
        return;
    }
    o->tpdo_last_len = f.len;
    memcpy(o->tpdo_last, f.data, f.len);
    emit(d, tx, &f);
}

/* RPDO1 through the mapping of 0x1600: controlword first, then the other objects */
static endless_status_t rpdo_apply(endless_drive_t *d, const endless_can_frame_t *frame,
                                   endless_drive_tx_t *tx)
{
    const endless_drive_pdo_t *p = &d->od.rpdo;
    if ((p->cob_id & ENDLESS_CANOPEN_PDO_NOT_VALID) != 0u) {
        return ENDLESS_OK;
    }
    uint32_t bytes = 0;
    for (uint32_t k = 0; k < p->n; k++) {
        bytes += (p->map[k] & 0xFFu) / 8u;
    }
    if (frame->len != bytes || frame->len > 8u) {
        ++d->stats.rpdo_bad;
        send_emcy(d, ENDLESS_DRIVE_EMCY_PDO_LENGTH, tx);
        return ENDLESS_E_RANGE;
    }
    uint32_t val[ENDLESS_DRIVE_PDO_MAP_MAX];
    uint32_t at = 0;
    int have_target = 0, have_torque = 0, have_cw = 0;
    int32_t target = 0;
    int16_t torque = 0;
    uint16_t cw = 0;
    for (uint32_t k = 0; k < p->n; k++) {
        const uint32_t n = (p->map[k] & 0xFFu) / 8u;
        val[k] = 0;
        for (uint32_t b = 0; b < n; b++) {
            val[k] |= (uint32_t)frame->data[at++] << (8u * b);
        }
        switch (p->map[k] >> 16) {
        case ENDLESS_CANOPEN_OD_CONTROLWORD:
            cw = (uint16_t)val[k];
            have_cw = 1;
            break;
        case ENDLESS_CANOPEN_OD_TARGET_POSITION:
            target = (int32_t)val[k];
            have_target = 1;
            break;
        default:
            torque = (int16_t)(uint16_t)val[k];
            have_torque = 1;
            break;
        }
    }
    if (have_torque && (torque < -ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX ||
                        torque > ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX)) {
        ++d->stats.rpdo_bad;
        return ENDLESS_E_RANGE;
    }
    ++d->stats.rpdos;
    if (have_cw) {
        controlword(d, cw, tx);
    }
    if (have_target) {
        if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED && d->mode == ENDLESS_CANOPEN_MODE_CSP &&
            !is_ideal(d)) {
            const double step_limit = d->cfg.max_speed_mps * d->cfg.counts_per_m * 0.1;
            if (fabs((double)target - d->pos_cnt) > step_limit) {
                ++d->stats.target_jumps;
            }
        }
        d->target_cnt = target;
    }
    if (have_torque) {
        d->torque_offset_permille = torque;
    }
    pdo_event(d, tx);
    return ENDLESS_OK;
}

/* a heartbeat on the bus: the consumed node's resets the consumer's clock */
static void consumer_heard(endless_drive_t *d, const endless_can_frame_t *f, uint64_t t_us)
{
    uint8_t node = 0, state = 0;
    if (d->od.consumer_hb == 0u ||
        endless_canopen_decode_heartbeat(f, &node, &state) != ENDLESS_OK ||
        node != ((d->od.consumer_hb >> 16) & 0x7Fu)) {
        return;
    }
    d->od.master_seen = 1u;
    d->od.master_lost = 0u;
    d->od.master_last_us = t_us;
}

/* the heartbeat event: once per loss, EMCY, then the 0x6007 reaction when enabled */
static void consumer_poll(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx)
{
    endless_drive_od_t *o = &d->od;
    const uint32_t ms = o->consumer_hb & 0xFFFFu;
    if (o->consumer_hb == 0u || ms == 0u || !o->master_seen || o->master_lost ||
        t_us - o->master_last_us <= (uint64_t)ms * 1000u) {
        return;
    }
    o->master_lost = 1u;
    d->error_register = (uint8_t)(d->error_register | 0x10u);
    if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED) {
        switch (o->abort_connection) {
        case 1: (void)endless_drive_emcy(d, ENDLESS_DRIVE_EMCY_HEARTBEAT, tx); return;
        case 2: d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED; break;
        case 3: d->cia = ENDLESS_CIA402_QUICK_STOP_ACTIVE; break;
        default: break;
        }
    }
    send_emcy(d, ENDLESS_DRIVE_EMCY_HEARTBEAT, tx);
}

static endless_status_t on_sdo(endless_drive_t *d, const endless_can_frame_t *frame, uint64_t t_us,
                               endless_drive_tx_t *tx)
{
    if (d->nmt != ENDLESS_CANOPEN_HB_PREOP && d->nmt != ENDLESS_CANOPEN_HB_OPERATIONAL) {
        return ENDLESS_OK; /* stopped: SDO is off */
    }
    uint8_t node = 0, to_drive = 0;
    endless_sdo_t req;
    if (endless_canopen_decode_sdo(frame, &node, &to_drive, &req) != ENDLESS_OK || !to_drive) {
        ++d->stats.bad_frames;
        return ENDLESS_E_RANGE;
    }
    const int write = req.cmd == ENDLESS_SDO_DOWNLOAD_REQ;
    if (write) {
        ++d->stats.sdo_writes;
    }
    if (req.cmd == ENDLESS_SDO_ABORT || d->fault.ignore_sdo) {
        return ENDLESS_OK; /* the client gave up, or the hook: nothing to answer */
    }
    endless_sdo_t rsp;
    memset(&rsp, 0, sizeof rsp);
    rsp.index = req.index;
    rsp.subindex = req.subindex;
    uint32_t abort_code = 0;
    const od_entry_t *obj = NULL;
    int index_known = 0;
    for (uint32_t k = 0; k < ENDLESS_DRIVE_OD_SIZE; ++k) {
        if (k_od[k].index == req.index) {
            index_known = 1;
            if (req.subindex >= k_od[k].sub_lo && req.subindex <= k_od[k].sub_hi) {
                obj = &k_od[k];
            }
        }
    }
    const uint32_t hook_code =
        d->fault.abort_code != 0u ? d->fault.abort_code : ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE;
    if (!write && req.cmd != ENDLESS_SDO_UPLOAD_REQ) {
        abort_code = ENDLESS_CANOPEN_SDO_ABORT_COMMAND;
    } else if (write && d->fault.abort_index != 0u && req.index == d->fault.abort_index) {
        abort_code = hook_code;
    } else if (!write && d->fault.abort_upload_index != 0u &&
               req.index == d->fault.abort_upload_index) {
        abort_code = hook_code;
    } else if (obj == NULL) {
        abort_code = index_known ? ENDLESS_CANOPEN_SDO_ABORT_NO_SUBINDEX
                                 : ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT;
    } else if (write && !obj->writable) {
        abort_code = ENDLESS_DRIVE_SDO_ABORT_READ_ONLY;
    } else if (write && req.size != obj->size) {
        abort_code = ENDLESS_CANOPEN_SDO_ABORT_LENGTH;
    } else if (write) {
        abort_code = od_write(d, &req, t_us, tx);
        rsp.cmd = ENDLESS_SDO_DOWNLOAD_RSP;
    } else {
        const uint32_t v = od_read(d, req.index, req.subindex);
        rsp.cmd = ENDLESS_SDO_UPLOAD_RSP;
        rsp.size = obj->size;
        rsp.value = obj->size == 4u ? v : (v & ((1u << (8u * obj->size)) - 1u));
    }
    if (abort_code != 0u) {
        rsp.cmd = ENDLESS_SDO_ABORT;
        rsp.size = 0;
        rsp.value = abort_code;
    }
    endless_can_frame_t f;
    if (endless_canopen_encode_sdo(d->cfg.node, 0, &rsp, &f) == ENDLESS_OK) {
        emit(d, tx, &f);
    }
    return ENDLESS_OK;
}

/* ---- process data --------------------------------------------------------------------- */

static endless_status_t on_rpdo(endless_drive_t *d, const endless_can_frame_t *frame,
                                endless_drive_tx_t *tx)
{
    if (!is_operational(d)) {
        return ENDLESS_OK;
    }
    return rpdo_apply(d, frame, tx);
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static int powered(const endless_drive_t *d)
{
    return d->cia == ENDLESS_CIA402_OPERATION_ENABLED ||
           d->cia == ENDLESS_CIA402_QUICK_STOP_ACTIVE ||
           d->cia == ENDLESS_CIA402_FAULT_REACTION_ACTIVE;
}

int endless_drive_brake_closed(const endless_drive_t *d)
{
    return d != NULL && d->brake_closed != 0u;
}

/* the brake command of brake_mode and the brake's own engage / release time */
static void brake_update(endless_drive_t *d, uint64_t t_us)
{
    uint8_t applied = 0;
    switch (d->cfg.brake_mode) {
    case ENDLESS_DRIVE_BRAKE_CONTROLWORD: applied = (d->cw & ENDLESS_DRIVE_CW_BRAKE) != 0u; break;
    case ENDLESS_DRIVE_BRAKE_OUTPUT:
        applied = (d->digital_out & ENDLESS_DRIVE_DO_BRAKE) != 0u;
        break;
    default: applied = !powered(d); break;
    }
    if (applied != d->brake_applied) {
        d->brake_applied = applied;
        d->brake_cmd_us = t_us;
    }
    const uint64_t wait_us =
        (uint64_t)(applied ? d->cfg.brake_engage_ms : d->cfg.brake_release_ms) * 1000u;
    if (t_us - d->brake_cmd_us >= wait_us) {
        d->brake_closed = applied;
    }
}

/* the position the loop settles at: the target, moved by the torque the feed-forward leaves
 * unbalanced against the cable's load, over the loop's stiffness */
static double settle_target(const endless_drive_t *d)
{
    const double k = d->cfg.torque_permille_per_m / d->cfg.counts_per_m; /* per mille / count */
    const double unbalanced = (double)d->torque_offset_permille + d->load_permille;
    return (double)d->target_cnt + (k > 0.0 ? unbalanced / k : 0.0);
}

/* one CSP step of dt_s */
static void step_motion(endless_drive_t *d, double dt_s)
{
    const int follow = d->cia == ENDLESS_CIA402_OPERATION_ENABLED &&
                       d->mode == ENDLESS_CANOPEN_MODE_CSP && !d->fault.frozen;
    if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED && d->target_cnt != d->prev_target &&
        (d->brake_applied || d->brake_closed)) {
        ++d->stats.moved_braked;
    }
    /* CSP interpolation: the target's own speed since the last SYNC, when it was followed */
    const double v_target =
        (follow && d->followed) ? (double)(d->target_cnt - d->prev_target) / dt_s : 0.0;
    d->prev_target = d->target_cnt;
    d->followed = (uint8_t)follow;
    if (d->brake_closed) {
        d->vel_cnt_s = 0.0; /* the brake holds the drum */
    } else if (is_ideal(d)) {
        if (follow) {
            d->pos_cnt = (double)d->target_cnt;
        }
        d->vel_cnt_s = 0.0;
    } else {
        const double vmax = d->cfg.max_speed_mps * d->cfg.counts_per_m;
        const double amax = d->cfg.max_accel_mps2 * d->cfg.counts_per_m;
        const double target = settle_target(d);
        double v_want = 0.0;
        if (follow) {
            /* the reference runs from the last target to this one over the interval (CSP
             * interpolation, velocity feed-forward) and the first-order lag takes out the
             * error it started with: exact over the interval */
            const double from = target - v_target * dt_s;
            const double next = target - (from - d->pos_cnt) * exp(-dt_s / d->cfg.lag_s);
            v_want = (next - d->pos_cnt) / dt_s;
            if (v_target == 0.0) {
                /* a target at rest: never faster than what can still stop there with amax */
                const double dist = fabs(target - d->pos_cnt);
                const double h = 0.5 * amax * dt_s;
                const double v_brake = -h + sqrt(h * h + 2.0 * amax * dist);
                v_want = copysign(fmin(fabs(v_want), v_brake), v_want);
            }
        } else if (!powered(d) && d->load_permille > 0.0 &&
                   d->cfg.brake_mode != ENDLESS_DRIVE_BRAKE_AUTO) {
            /* no torque and an open brake: the load pulls the cable out (a drive that
             * manages its brake keeps the torque until the brake holds) */
            v_want = vmax;
            ++d->stats.unbraked_off;
        }
        /* everything else brakes: quick stop, fault reaction, frozen */
        const double dv = clampd(v_want - d->vel_cnt_s, -amax * dt_s, amax * dt_s);
        d->vel_cnt_s = clampd(d->vel_cnt_s + dv, -vmax, vmax);
        d->pos_cnt += d->vel_cnt_s * dt_s;
    }
    const int stopped = fabs(d->vel_cnt_s) < 1e-9;
    if (d->cia == ENDLESS_CIA402_QUICK_STOP_ACTIVE && stopped && d->cfg.quick_stop_option == 2u) {
        d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED;
    } else if (d->cia == ENDLESS_CIA402_FAULT_REACTION_ACTIVE && stopped) {
        d->cia = ENDLESS_CIA402_FAULT;
    }
    if (!powered(d) && stopped) {
        d->vel_cnt_s = 0.0;
    }
}

static void on_sync(endless_drive_t *d, uint64_t t_us, endless_drive_tx_t *tx)
{
    if (!is_operational(d)) {
        return;
    }
    /* the step is the SYNC interval, bounded so that a stall does not teleport the winch */
    double dt_s = 1e-3;
    if (d->synced) {
        dt_s = clampd((double)(t_us - d->last_sync_us) * 1e-6, 1e-4, 0.05);
    }
    d->synced = 1u;
    d->last_sync_us = t_us;
    brake_update(d, t_us);
    step_motion(d, dt_s);
    endless_drive_od_t *o = &d->od;
    if (o->tpdo.type >= 254u) {
        pdo_event(d, tx);
        return;
    }
    /* synchronous: after every n-th SYNC (type 0, acyclic, as type 1) */
    const uint8_t every = o->tpdo.type == 0u ? 1u : o->tpdo.type;
    if (++o->sync_count < every) {
        return;
    }
    o->sync_count = 0u;
    endless_can_frame_t f;
    if (!tpdo_build(d, &f)) {
        return;
    }
    if (d->fault.late_tpdo_us != 0u && !d->fault.silent) {
        if (d->late_n >= ENDLESS_DRIVE_LATE_MAX) {
            ++d->stats.late_dropped;
            return;
        }
        endless_drive_late_t *l = &d->late[(d->late_head + d->late_n) % ENDLESS_DRIVE_LATE_MAX];
        l->due_us = t_us + d->fault.late_tpdo_us;
        l->frame = f;
        ++d->late_n;
        return;
    }
    emit(d, tx, &f);
}

endless_status_t endless_drive_receive(endless_drive_t *d, const endless_can_frame_t *frame,
                                       uint64_t t_us, endless_drive_tx_t *tx)
{
    if (d == NULL || frame == NULL || tx == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!d->booted) {
        return ENDLESS_OK; /* not powered up yet */
    }
    endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
    uint8_t node = 0;
    if (endless_canopen_classify(frame, &kind, &node) != ENDLESS_OK) {
        return ENDLESS_E_ARG;
    }
    if (d->fault.silent && kind != ENDLESS_CANOPEN_KIND_SYNC) {
        return ENDLESS_OK; /* the hook hears nothing; the winch still moves at SYNC */
    }
    switch (kind) {
    case ENDLESS_CANOPEN_KIND_NMT: {
        uint8_t cmd = 0, target = 0;
        if (endless_canopen_decode_nmt(frame, &cmd, &target) != ENDLESS_OK) {
            ++d->stats.bad_frames;
            return ENDLESS_E_RANGE;
        }
        if (target == 0u || target == d->cfg.node) {
            on_nmt(d, cmd, t_us, tx);
        }
        return ENDLESS_OK;
    }
    case ENDLESS_CANOPEN_KIND_SYNC: on_sync(d, t_us, tx); return ENDLESS_OK;
    case ENDLESS_CANOPEN_KIND_RPDO1:
        return node == d->cfg.node ? on_rpdo(d, frame, tx) : ENDLESS_OK;
    case ENDLESS_CANOPEN_KIND_SDO_RX:
        return node == d->cfg.node ? on_sdo(d, frame, t_us, tx) : ENDLESS_OK;
    case ENDLESS_CANOPEN_KIND_HEARTBEAT: consumer_heard(d, frame, t_us); return ENDLESS_OK;
    default: return ENDLESS_OK; /* other drives' traffic, our own echo, error frames */
    }
}
