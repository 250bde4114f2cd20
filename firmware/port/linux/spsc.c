/* SPSC ring (spsc.h). head and tail count up without wrapping back to 0; the slot is the count
 * modulo cap, so full is head - tail == cap and no slot is wasted. */
#include "spsc.h"

#include <string.h>

endless_status_t endless_spsc_init(endless_spsc_t *r, void *buf, size_t cap, size_t elem_size)
{
    if (r == NULL || buf == NULL || cap < 2 || (cap & (cap - 1)) != 0 || elem_size == 0) {
        return ENDLESS_E_ARG;
    }
    atomic_init(&r->head, 0);
    atomic_init(&r->tail, 0);
    atomic_init(&r->dropped, 0);
    atomic_init(&r->high_water, 0);
    r->cap = cap;
    r->elem_size = elem_size;
    r->buf = buf;
    return ENDLESS_OK;
}

int endless_spsc_push(endless_spsc_t *r, const void *elem)
{
    size_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
    size_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    size_t used = head - tail;
    if (used >= r->cap) {
        atomic_fetch_add_explicit(&r->dropped, 1, memory_order_relaxed);
        return 0;
    }
    memcpy(r->buf + (head & (r->cap - 1)) * r->elem_size, elem, r->elem_size);
    atomic_store_explicit(&r->head, head + 1, memory_order_release);
    if (used + 1 > atomic_load_explicit(&r->high_water, memory_order_relaxed)) {
        atomic_store_explicit(&r->high_water, used + 1, memory_order_relaxed);
    }
    return 1;
}

int endless_spsc_pop(endless_spsc_t *r, void *elem)
{
    size_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
    size_t head = atomic_load_explicit(&r->head, memory_order_acquire);
    if (head == tail) {
        return 0;
    }
    memcpy(elem, r->buf + (tail & (r->cap - 1)) * r->elem_size, r->elem_size);
    atomic_store_explicit(&r->tail, tail + 1, memory_order_release);
    return 1;
}

size_t endless_spsc_count(endless_spsc_t *r)
{
    size_t head = atomic_load_explicit(&r->head, memory_order_acquire);
    size_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    return head - tail;
}
