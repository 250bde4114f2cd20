/* Transmit queue with the retry rule of txq.h. */
#include "txq.h"

#include <string.h>

endless_status_t endless_txq_init(endless_txq_t *q)
{
    if (q == NULL) {
        return ENDLESS_E_ARG;
    }
    memset(q, 0, sizeof *q);
    return ENDLESS_OK;
}

int endless_txq_is_cyclic(canid_t id)
{
    if (id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) {
        return 0;
    }
    id &= CAN_SFF_MASK;
    return id == 0x080u || (id > 0x200u && id <= 0x27Fu);
}

static int superseded(const endless_txq_item_t *old, const endless_txq_item_t *frames, size_t n)
{
    if (!endless_txq_is_cyclic(old->frame.can_id)) {
        return 0;
    }
    for (size_t i = 0; i < n; ++i) {
        if (frames[i].frame.can_id == old->frame.can_id) {
            return 1;
        }
    }
    return 0;
}

endless_status_t endless_txq_push(endless_txq_t *q, const endless_txq_item_t *frames, size_t n)
{
    if (q == NULL || (frames == NULL && n > 0)) {
        return ENDLESS_E_ARG;
    }
    size_t keep = 0;
    for (size_t i = 0; i < q->n; ++i) {
        if (superseded(&q->item[i], frames, n)) {
            ++q->superseded;
        } else {
            if (keep != i) {
                q->item[keep] = q->item[i];
            }
            ++keep;
            ++q->retried;
        }
    }
    q->n = keep;
    endless_status_t st = ENDLESS_OK;
    for (size_t i = 0; i < n; ++i) {
        if (q->n == ENDLESS_TXQ_CAP) {
            q->overflow += n - i;
            st = ENDLESS_E_RANGE;
            break;
        }
        q->item[q->n++] = frames[i];
    }
    return st;
}

endless_status_t endless_txq_flush(endless_txq_t *q, endless_txq_send_fn send, void *ctx,
                                   size_t *sent)
{
    if (sent != NULL) {
        *sent = 0;
    }
    if (q == NULL || send == NULL) {
        return ENDLESS_E_ARG;
    }
    size_t i = 0;
    size_t ok = 0;
    int dropped = 0;
    while (i < q->n) {
        int again = 0;
        endless_status_t st = send(ctx, &q->item[i].frame, q->item[i].fd, &again);
        if (st == ENDLESS_OK) {
            ++ok;
        } else if (again) {
            break;
        } else {
            ++q->failed;
            dropped = 1;
        }
        ++i;
    }
    /* the unsent tail moves to the front for next cycle */
    size_t rest = q->n - i;
    if (rest > 0 && i > 0) {
        memmove(&q->item[0], &q->item[i], rest * sizeof q->item[0]);
    }
    q->n = rest;
    if (sent != NULL) {
        *sent = ok;
    }
    return (rest == 0 && !dropped) ? ENDLESS_OK : ENDLESS_E_BUS;
}
