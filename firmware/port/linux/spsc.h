/* Lock-free single-producer single-consumer ring of fixed-size elements, caller storage.
 *
 * The control loop pushes (never blocks: a full ring drops the new element and counts it), the
 * publisher thread pops. C11 atomics with acquire/release ordering; one producer thread and one
 * consumer thread at most. push/pop are O(element size). */
#ifndef ENDLESS_PORT_SPSC_H
#define ENDLESS_PORT_SPSC_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    _Atomic size_t head;       /* next slot to write (producer) */
    _Atomic size_t tail;       /* next slot to read (consumer) */
    _Atomic uint64_t dropped;  /* pushes refused because the ring was full */
    _Atomic size_t high_water; /* most elements ever waiting */
    size_t cap;                /* slots, a power of two */
    size_t elem_size;          /* bytes per element */
    unsigned char *buf;        /* cap * elem_size bytes */
} endless_spsc_t;

/* Use buf (cap * elem_size bytes, cap a power of two >= 2, elem_size > 0) as an empty ring.
 * ENDLESS_E_ARG (NULL, zero size, cap not a power of two). Start-up. */
endless_status_t endless_spsc_init(endless_spsc_t *r, void *buf, size_t cap, size_t elem_size);

/* Producer: copy elem_size bytes from elem into the ring. Returns 1 when stored, 0 when the
 * ring was full (the element is dropped and counted). Never blocks. */
int endless_spsc_push(endless_spsc_t *r, const void *elem);

/* Consumer: copy the oldest element into elem and remove it. Returns 1, or 0 when empty. */
int endless_spsc_pop(endless_spsc_t *r, void *elem);

/* Elements waiting (a snapshot; either thread). */
size_t endless_spsc_count(endless_spsc_t *r);

#ifdef __cplusplus
}
#endif

#endif
