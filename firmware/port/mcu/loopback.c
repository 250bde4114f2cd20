/* In-memory loop-back of CiA 402 drives (loopback.h): routing only, the drives are the
 * reference drive of the protocol library. */
#include "loopback.h"

#include <stddef.h>
#include <string.h>

endless_status_t endless_mcu_loopback_init(endless_mcu_loopback_t *lb, const endless_fw_t *fw,
                                           const int32_t *pos_cnt)
{
    if (lb == NULL || fw == NULL || pos_cnt == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(lb, 0, sizeof *lb);
    lb->n = fw->m;
    for (uint8_t i = 0; i < lb->n; ++i) {
        endless_mcu_drive_t *d = &lb->drive[i];
        endless_drive_config_t c;
        (void)endless_drive_config_default(&c, fw->drives.drive[i].node);
        c.fd = fw->drives.drive[i].fd;
        if (fw->drives.drive[i].winch.counts_per_m > 0.0) {
            c.counts_per_m = fw->drives.drive[i].winch.counts_per_m;
        }
        c.lag_s = 0.0; /* ideal */
        c.quick_stop_option = 6u;
        c.heartbeat_ms = 0u;
        c.torque_permille_per_m = 0.0;
        d->bus = fw->drives.drive[i].bus;
        const endless_status_t st = endless_drive_init(&d->drv, &c, (double)pos_cnt[i]);
        if (st != ENDLESS_OK) {
            return st;
        }
    }
    return ENDLESS_OK;
}

typedef struct {
    endless_fw_frame_t *rx;
    uint32_t cap;
    uint32_t n;
    uint32_t dropped;
} sink_t;

/* a drive's answers into the caller's buffer (the drive's own buffer of 4 never fills: it
 * sends at most one frame per call plus a boot-up or heartbeat) */
static void put(sink_t *s, const endless_mcu_drive_t *d, const endless_drive_tx_t *dt)
{
    for (uint32_t j = 0; j < dt->n; ++j) {
        if (s->n >= s->cap) {
            ++s->dropped;
            continue;
        }
        s->rx[s->n].bus = d->bus;
        s->rx[s->n].frame = dt->frame[j];
        ++s->n;
    }
}

endless_status_t endless_mcu_loopback_step(endless_mcu_loopback_t *lb, uint64_t now_us,
                                           const endless_fw_frame_t *tx, uint32_t n_tx,
                                           endless_fw_frame_t *rx, uint32_t cap, uint32_t *n_rx)
{
    if (lb == NULL || n_rx == NULL || (tx == NULL && n_tx > 0) || (rx == NULL && cap > 0)) {
        return ENDLESS_E_ARG;
    }
    sink_t s = {rx, cap, 0u, 0u};
    /* time first (boot-up at the first step, heartbeats due), then the frames in order */
    for (uint8_t i = 0; i < lb->n; ++i) {
        endless_mcu_drive_t *d = &lb->drive[i];
        endless_can_frame_t out[4];
        endless_drive_tx_t dt = {out, 4u, 0u};
        (void)endless_drive_poll(&d->drv, now_us, &dt);
        put(&s, d, &dt);
    }
    for (uint32_t k = 0; k < n_tx; ++k) {
        for (uint8_t i = 0; i < lb->n; ++i) {
            endless_mcu_drive_t *d = &lb->drive[i];
            if (tx[k].bus != d->bus) {
                continue;
            }
            endless_can_frame_t out[4];
            endless_drive_tx_t dt = {out, 4u, 0u};
            (void)endless_drive_receive(&d->drv, &tx[k].frame, now_us, &dt);
            put(&s, d, &dt);
        }
    }
    const uint32_t n = s.n, dropped = s.dropped;
    lb->dropped += dropped;
    *n_rx = n;
    return ENDLESS_OK;
}
