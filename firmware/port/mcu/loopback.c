/* In-memory loop-back of CiA 402 drives (loopback.h). */
#include "loopback.h"

#include <stddef.h>
#include <string.h>

endless_status_t endless_mcu_loopback_init(endless_mcu_loopback_t *lb, const endless_fw_t *fw,
                                           const int32_t *pos_cnt)
{
    if (lb == NULL || fw == NULL || pos_cnt == NULL)
        return ENDLESS_E_ARG;
    memset(lb, 0, sizeof *lb);
    lb->n = fw->m;
    for (uint8_t i = 0; i < lb->n; ++i) {
        endless_mcu_drive_t *d = &lb->drive[i];
        d->bus = fw->drives.drive[i].bus;
        d->node = fw->drives.drive[i].node;
        d->fd = fw->drives.drive[i].fd;
        d->nmt = ENDLESS_CANOPEN_HB_PREOP;
        d->boot_due = 1;
        d->cia = ENDLESS_CIA402_SWITCH_ON_DISABLED; /* NOT READY -> here is drive-internal */
        d->pos_cnt = pos_cnt[i];
    }
    return ENDLESS_OK;
}

typedef struct {
    endless_mcu_loopback_t *lb;
    endless_fw_frame_t *rx;
    uint32_t cap;
    uint32_t n;
} sink_t;

static void put(sink_t *s, uint8_t bus, const endless_can_frame_t *f)
{
    if (s->n >= s->cap) {
        ++s->lb->dropped;
        return;
    }
    s->rx[s->n].bus = bus;
    s->rx[s->n].frame = *f;
    ++s->n;
}

static void heartbeat(sink_t *s, endless_mcu_drive_t *d, uint8_t state, uint64_t now_us)
{
    endless_can_frame_t f;
    if (endless_canopen_encode_heartbeat(d->node, state, &f) == ENDLESS_OK)
        put(s, d->bus, &f);
    d->hb_last_us = now_us;
}

static void on_nmt(sink_t *s, const endless_fw_frame_t *in, uint64_t now_us)
{
    uint8_t cmd = 0, node = 0;
    if (endless_canopen_decode_nmt(&in->frame, &cmd, &node) != ENDLESS_OK)
        return;
    for (uint8_t i = 0; i < s->lb->n; ++i) {
        endless_mcu_drive_t *d = &s->lb->drive[i];
        if (d->bus != in->bus || (node != 0 && node != d->node))
            continue;
        switch (cmd) {
        case ENDLESS_CANOPEN_NMT_START: d->nmt = ENDLESS_CANOPEN_HB_OPERATIONAL; break;
        case ENDLESS_CANOPEN_NMT_STOP: d->nmt = ENDLESS_CANOPEN_HB_STOPPED; break;
        case ENDLESS_CANOPEN_NMT_PREOP: d->nmt = ENDLESS_CANOPEN_HB_PREOP; break;
        default: /* reset node / reset communication: boot-up, then pre-operational */
            d->nmt = ENDLESS_CANOPEN_HB_PREOP;
            d->hb_ms = 0;
            heartbeat(s, d, ENDLESS_CANOPEN_HB_BOOTUP, now_us);
            break;
        }
    }
}

static endless_mcu_drive_t *find(endless_mcu_loopback_t *lb, uint8_t bus, uint8_t node)
{
    for (uint8_t i = 0; i < lb->n; ++i) {
        if (lb->drive[i].bus == bus && lb->drive[i].node == node)
            return &lb->drive[i];
    }
    return NULL;
}

static void on_sdo(sink_t *s, const endless_fw_frame_t *in)
{
    uint8_t node = 0, to_drive = 0;
    endless_sdo_t req;
    if (endless_canopen_decode_sdo(&in->frame, &node, &to_drive, &req) != ENDLESS_OK || !to_drive)
        return;
    endless_mcu_drive_t *d = find(s->lb, in->bus, node);
    if (d == NULL)
        return;
    endless_sdo_t rsp;
    memset(&rsp, 0, sizeof rsp);
    rsp.index = req.index;
    rsp.subindex = req.subindex;
    if (req.cmd == ENDLESS_SDO_DOWNLOAD_REQ) {
        rsp.cmd = ENDLESS_SDO_DOWNLOAD_RSP;
        if (req.index == ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER && req.subindex == 0)
            d->hb_ms = (uint16_t)req.value;
    } else {
        rsp.cmd = ENDLESS_SDO_ABORT;
        rsp.value = ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT;
    }
    endless_can_frame_t f;
    if (endless_canopen_encode_sdo(node, 0, &rsp, &f) == ENDLESS_OK)
        put(s, d->bus, &f);
}

static void on_rpdo(sink_t *s, const endless_fw_frame_t *in)
{
    uint8_t node = 0;
    endless_canopen_rpdo1_t v;
    if (endless_canopen_decode_rpdo1(&in->frame, &node, &v) != ENDLESS_OK)
        return;
    endless_mcu_drive_t *d = find(s->lb, in->bus, node);
    if (d == NULL || d->nmt != ENDLESS_CANOPEN_HB_OPERATIONAL)
        return;
    d->cia = endless_cia402_next(d->cia, d->prev_cw, v.controlword);
    d->prev_cw = v.controlword;
    if (d->cia == ENDLESS_CIA402_OPERATION_ENABLED) {
        d->pos_cnt = v.target_pos_cnt;
        d->torque_permille = v.torque_offset_permille;
    }
}

static void on_sync(sink_t *s, const endless_fw_frame_t *in)
{
    for (uint8_t i = 0; i < s->lb->n; ++i) {
        endless_mcu_drive_t *d = &s->lb->drive[i];
        if (d->bus != in->bus || d->nmt != ENDLESS_CANOPEN_HB_OPERATIONAL)
            continue;
        endless_canopen_tpdo1_t t = {endless_cia402_statusword_of(d->cia), d->pos_cnt,
                                     d->torque_permille};
        endless_can_frame_t f;
        if (endless_canopen_encode_tpdo1(d->node, &t, d->fd, &f) == ENDLESS_OK)
            put(s, d->bus, &f);
    }
}

endless_status_t endless_mcu_loopback_step(endless_mcu_loopback_t *lb, uint64_t now_us,
                                           const endless_fw_frame_t *tx, uint32_t n_tx,
                                           endless_fw_frame_t *rx, uint32_t cap, uint32_t *n_rx)
{
    if (lb == NULL || n_rx == NULL || (tx == NULL && n_tx > 0) || (rx == NULL && cap > 0))
        return ENDLESS_E_ARG;
    sink_t s = {lb, rx, cap, 0};
    for (uint8_t i = 0; i < lb->n; ++i) {
        if (lb->drive[i].boot_due) {
            lb->drive[i].boot_due = 0;
            heartbeat(&s, &lb->drive[i], ENDLESS_CANOPEN_HB_BOOTUP, now_us);
        }
    }
    for (uint32_t k = 0; k < n_tx; ++k) {
        endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
        uint8_t node = 0;
        if (endless_canopen_classify(&tx[k].frame, &kind, &node) != ENDLESS_OK)
            continue;
        switch (kind) {
        case ENDLESS_CANOPEN_KIND_NMT: on_nmt(&s, &tx[k], now_us); break;
        case ENDLESS_CANOPEN_KIND_SDO_RX: on_sdo(&s, &tx[k]); break;
        case ENDLESS_CANOPEN_KIND_RPDO1: on_rpdo(&s, &tx[k]); break;
        case ENDLESS_CANOPEN_KIND_SYNC: on_sync(&s, &tx[k]); break;
        default: break;
        }
    }
    for (uint8_t i = 0; i < lb->n; ++i) {
        endless_mcu_drive_t *d = &lb->drive[i];
        if (d->hb_ms > 0 && now_us - d->hb_last_us >= (uint64_t)d->hb_ms * 1000u)
            heartbeat(&s, d, d->nmt, now_us);
    }
    *n_rx = s.n;
    return ENDLESS_OK;
}
