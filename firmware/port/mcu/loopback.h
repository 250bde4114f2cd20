/* In-memory loop-back of CiA 402 drives for the bare-metal run of the control step.
 *
 * A board without CAN hardware (QEMU's MPS2) still has to answer the control step the way
 * drives do, or the step never leaves INIT. Each drive of the image is the reference drive
 * of the protocol library (endless/protocol/drive.h) in its ideal configuration: no lag and
 * no limits (the position actual is the target at each SYNC), quick stop option 6, no
 * heartbeat until 0x1017 is written, no torque term beyond the torque offset, no hooks. This
 * file only routes: every frame of one step goes to the drives of its bus in order, and
 * their answers are returned as the frames the next step receives (one cycle of latency, as
 * on a bus). No heap, no OS.
 */
#ifndef ENDLESS_MCU_LOOPBACK_H
#define ENDLESS_MCU_LOOPBACK_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/protocol/canopen.h"
#include "endless/protocol/drive.h"
#include "endless/fw/step.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint8_t bus;
    endless_drive_t drv;
} endless_mcu_drive_t;

typedef struct {
    uint8_t n;
    endless_mcu_drive_t drive[ENDLESS_MAX_CABLES];
    uint32_t dropped; /* answers that did not fit the caller's buffer, all steps */
} endless_mcu_loopback_t;

/* One loop-back drive per drive of fw (its bus, node, FD flag and counts per metre, after
 * endless_fw_init), at position pos_cnt[i] [counts], NMT boot-up pending (sent at the first
 * step), CiA 402 SWITCH ON DISABLED. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL),
 * ENDLESS_E_RANGE (a node id out of 1..127). Start-up. */
endless_status_t endless_mcu_loopback_init(endless_mcu_loopback_t *lb, const endless_fw_t *fw,
                                           const int32_t *pos_cnt);

/* The drives' answers to the n_tx frames one step sent (tx, in order) at time now_us [us],
 * and the heartbeats due then: at most cap frames into rx, *n_rx of them; more are counted
 * in lb->dropped.
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL with a count > 0). O(n_tx * drives). */
endless_status_t endless_mcu_loopback_step(endless_mcu_loopback_t *lb, uint64_t now_us,
                                           const endless_fw_frame_t *tx, uint32_t n_tx,
                                           endless_fw_frame_t *rx, uint32_t cap, uint32_t *n_rx);

#ifdef __cplusplus
}
#endif

#endif
