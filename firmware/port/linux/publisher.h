/* LCM publisher of endless-fw: telemetry and events leave the control loop through two
 * lock-free SPSC rings (spsc.h) and are published by a separate thread, so the loop never
 * waits for LCM (a UDP send, a full socket buffer, a slow subscriber).
 *
 * Channels: PREFIX_TELEMETRY (endless_telemetry_t, decimated by the caller) and PREFIX_EVENT
 * (endless_event_t, every event), default prefix "ENDLESS". A full ring drops the new message
 * and counts it: telemetry gaps show as jumps of `cycle` at the subscriber; the event ring is
 * larger (256) so that a burst of events survives a stalled publisher.
 * The thread polls the rings every poll_us (default ENDLESS_PUB_POLL_US, 1 ms) instead of being
 * woken: the loop
 * side is then a copy and two atomic operations, no system call (a semaphore post costs a
 * futex wake-up per message, about 7 us here: docs/benchmarks.md). Messages wait at most one
 * poll period; the rings must hold what arrives within one (64 telemetry slots). Loop side:
 * endless_pub_telemetry, endless_pub_event (no lock, no allocation, no system call).
 * Start-up/shutdown: start, stop. */
#ifndef ENDLESS_PORT_PUBLISHER_H
#define ENDLESS_PORT_PUBLISHER_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "endless/status.h"
#include "endless_event_t.h"
#include "endless_telemetry_t.h"
#include "spsc.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_PUB_TELEMETRY_SLOTS 64
#define ENDLESS_PUB_EVENT_SLOTS 256
#define ENDLESS_PUB_TEXT_LEN 128
#define ENDLESS_PUB_CHANNEL_LEN 64
#define ENDLESS_PUB_DEFAULT_PREFIX "ENDLESS"
#define ENDLESS_PUB_POLL_US 1000

/* An event as the loop hands it over: the fields of endless_event_t with the text inline. */
typedef struct {
    int64_t utime; /* [us] CLOCK_REALTIME */
    int64_t cycle;
    int16_t code;
    int8_t severity; /* 0 info, 1 warning, 2 fault */
    int8_t state;
    int16_t cable; /* or -1 */
    int8_t bus;    /* or -1 */
    int8_t node;   /* or -1 */
    double value;
    double limit;
    char text[ENDLESS_PUB_TEXT_LEN]; /* NUL-terminated (truncated to fit) */
} endless_pub_event_t;

typedef struct {
    uint64_t telemetry_published;
    uint64_t telemetry_dropped; /* ring full */
    uint64_t events_published;
    uint64_t events_dropped;
    uint64_t publish_errors; /* lcm publish returned non-zero */
    int64_t publish_max_ns;  /* longest single lcm publish call */
    uint64_t telemetry_high_water;
    uint64_t events_high_water;
} endless_pub_stats_t;

typedef struct {
    lcm_t *lcm;
    char ch_telemetry[ENDLESS_PUB_CHANNEL_LEN];
    char ch_event[ENDLESS_PUB_CHANNEL_LEN];
    endless_spsc_t tel;
    endless_spsc_t ev;
    endless_telemetry_t tel_buf[ENDLESS_PUB_TELEMETRY_SLOTS];
    endless_pub_event_t ev_buf[ENDLESS_PUB_EVENT_SLOTS];
    pthread_t thread;
    _Atomic int stop;
    int running;
    uint32_t poll_us;
    _Atomic uint64_t tel_published, ev_published, errors;
    _Atomic int64_t publish_max_ns;
} endless_pub_t;

/* Start the publisher thread on lcm (owned by the caller, must outlive the publisher) with
 * channel prefix (NULL = "ENDLESS"; letters, digits, '_', '-', '.', '/' only, at most 48
 * characters), polling every poll_us (0 = ENDLESS_PUB_POLL_US; at most 1 s). Start-up.
 * ENDLESS_E_ARG (NULL p or lcm, bad prefix), ENDLESS_E_STATE (the thread could not be created;
 * nothing is left running). */
endless_status_t endless_pub_start(endless_pub_t *p, lcm_t *lcm, const char *prefix,
                                   uint32_t poll_us);

/* Queue one telemetry message (copied). Returns 1 when queued, 0 when dropped (ring full or
 * not running). Control loop; never blocks. */
int endless_pub_telemetry(endless_pub_t *p, const endless_telemetry_t *msg);

/* Queue one event (copied). Returns 1 when queued, 0 when dropped. Control loop. */
int endless_pub_event(endless_pub_t *p, const endless_pub_event_t *ev);

/* Publish what is queued, stop and join the thread (idempotent). Shutdown. */
void endless_pub_stop(endless_pub_t *p);

/* Counters (a snapshot; any thread). */
void endless_pub_stats(endless_pub_t *p, endless_pub_stats_t *out);

#ifdef __cplusplus
}
#endif

#endif
