/* In-memory loop-back of CiA 402 drives for the bare-metal run of the control step.
 *
 * A board without CAN hardware (QEMU's MPS2) still has to answer the control step the way
 * drives do, or the step never leaves INIT. This is the smallest honest stand-in: per
 * drive of the image it keeps the NMT state, the CiA 402 state (endless_cia402_next of
 * canopen.h), the last controlword, position and torque, and answers the frames of one
 * step in order:
 *   start           boot-up heartbeat (0x00) of every drive
 *   NMT             start -> operational, stop -> stopped, pre-operational, reset (comm)
 *                   -> boot-up heartbeat, then pre-operational
 *   SDO write       confirmed (scs 3, same index and subindex); 0x1017 sets the heartbeat
 *                   period; an SDO read is aborted (endless reads nothing)
 *   RPDO1           (operational only) controlword -> next CiA 402 state; in OPERATION
 *                   ENABLED the position actual becomes the target at once and the torque
 *                   actual the torque offset: an ideal drive, no dynamics, no faults
 *   SYNC            TPDO1 of every operational drive on that bus (statusword, position,
 *                   torque)
 *   heartbeat       every 0x1017 ms with the NMT state
 * The answers are returned as the frames the next step receives (one cycle of latency, as
 * on a bus). It is not a drive simulator: `endless winchsim` (host) models winches, limits
 * and faults; this one exists so that the step runs unchanged on the MCU. No heap, no OS.
 */
#ifndef ENDLESS_MCU_LOOPBACK_H
#define ENDLESS_MCU_LOOPBACK_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/protocol/canopen.h"
#include "endless/fw/step.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint8_t bus;
    uint8_t node;
    uint8_t fd;                 /* TPDO1 as CAN FD frames */
    uint8_t nmt;                /* ENDLESS_CANOPEN_HB_* */
    uint8_t boot_due;           /* a boot-up heartbeat is to be sent */
    endless_cia402_state_t cia;
    uint16_t prev_cw;
    int32_t pos_cnt;
    int16_t torque_permille;
    uint16_t hb_ms;             /* heartbeat producer time (0x1017), 0: none */
    uint64_t hb_last_us;
} endless_mcu_drive_t;

typedef struct {
    uint8_t n;
    endless_mcu_drive_t drive[ENDLESS_MAX_CABLES];
    uint32_t dropped;           /* answers that did not fit the caller's buffer */
} endless_mcu_loopback_t;

/* One loop-back drive per drive of fw (its bus, node and FD flag, after endless_fw_init),
 * at position pos_cnt[i] [counts], NMT boot-up pending, CiA 402 SWITCH ON DISABLED.
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL). Start-up. */
endless_status_t endless_mcu_loopback_init(endless_mcu_loopback_t *lb, const endless_fw_t *fw,
                                           const int32_t *pos_cnt);

/* The drives' answers to the n_tx frames one step sent (tx, in order) at time now_us [us]:
 * at most cap frames into rx, *n_rx of them; more are counted in lb->dropped.
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL with a count > 0). O(n_tx * drives). */
endless_status_t endless_mcu_loopback_step(endless_mcu_loopback_t *lb, uint64_t now_us,
                                           const endless_fw_frame_t *tx, uint32_t n_tx,
                                           endless_fw_frame_t *rx, uint32_t cap, uint32_t *n_rx);

#ifdef __cplusplus
}
#endif

#endif
