/* Per-bus transmit queue of endless-fw: the frames of one cycle, plus what a full socket
 * queue (ENOBUFS) refused last cycle.
 *
 * Retry rule: a refused frame is kept and sent first next cycle, except a cyclic frame
 * (SYNC 0x080, RPDO1 0x200+node) that the new cycle's frames supersede (same COB-ID): a
 * stale target position is never sent after a newer one, and each cycle keeps its order
 * RPDOs before SYNC. NMT and SDO frames are never dropped by the rule (only by overflow).
 * The send operation is a function pointer (the socket, or a mock in tests).
 * No allocation; O(capacity^2) worst case per merge (capacity 64). Control loop. */
#ifndef ENDLESS_PORT_TXQ_H
#define ENDLESS_PORT_TXQ_H

#include <stddef.h>
#include <stdint.h>

#include <linux/can.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_TXQ_CAP 64

typedef struct {
    struct canfd_frame frame;
    uint8_t fd; /* 1: send as a CAN FD frame */
} endless_txq_item_t;

typedef struct {
    endless_txq_item_t item[ENDLESS_TXQ_CAP];
    size_t n;
    uint64_t retried;    /* frames kept from a refused send and sent in a later cycle */
    uint64_t superseded; /* refused cyclic frames replaced by the next cycle's */
    uint64_t overflow;   /* frames dropped because the queue was full */
    uint64_t failed;     /* frames dropped after a send error other than a full queue */
} endless_txq_t;

/* Send one frame: ENDLESS_OK, or ENDLESS_E_BUS with *again = 1 (queue full, keep it) or 0
 * (failed, drop it). */
typedef endless_status_t (*endless_txq_send_fn)(void *ctx, const struct canfd_frame *frame, int fd,
                                                int *again);

/* Empty queue, counters zero. ENDLESS_E_ARG (NULL). */
endless_status_t endless_txq_init(endless_txq_t *q);

/* Is this COB-ID cyclic (SYNC or RPDO1)? Pure. */
int endless_txq_is_cyclic(canid_t id);

/* Add this cycle's frames (in their order) behind what is left from the last cycle, after
 * dropping the left-over cyclic frames that frames[] supersede. Frames beyond the capacity are
 * dropped from the end of frames[] and counted in overflow. ENDLESS_E_ARG (NULL q, or frames
 * NULL with n > 0); ENDLESS_E_RANGE when something was dropped for overflow (the queue is
 * still usable). */
endless_status_t endless_txq_push(endless_txq_t *q, const endless_txq_item_t *frames, size_t n);

/* Send from the front until the queue is empty or a send reports a full queue (the rest stays
 * for next cycle). *sent (may be NULL) = frames sent. ENDLESS_OK when the queue emptied,
 * ENDLESS_E_BUS when frames remain or one failed. ENDLESS_E_ARG (NULL q or send). */
endless_status_t endless_txq_flush(endless_txq_t *q, endless_txq_send_fn send, void *ctx,
                                   size_t *sent);

#ifdef __cplusplus
}
#endif

#endif
