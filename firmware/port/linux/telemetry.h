/* The telemetry and event messages of endless-fw: the core's snapshot (step.h) plus the port's
 * own figures (clock, loop timing, socket counters) copied into the LCM types
 * (common/lcmtypes/, docs/telemetry.md). Pure functions; control loop. */
#ifndef ENDLESS_PORT_TELEMETRY_H
#define ENDLESS_PORT_TELEMETRY_H

#include <stdint.h>

#include "endless/fw/step.h"
#include "endless/status.h"
#include "endless_telemetry_t.h"
#include "publisher.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What the port measures itself (all buses summed). */
typedef struct {
    int64_t utime_us;        /* CLOCK_REALTIME at the cycle's wake-up [us] */
    int32_t decimation;      /* cycles per published message */
    int32_t wake_latency_us; /* this cycle: wake-up - deadline */
    int32_t wake_latency_max_us;
    int32_t compute_us; /* this cycle: endless_fw_step */
    int32_t compute_max_us;
    int64_t overruns;         /* cycles whose work ended after the next deadline */
    int64_t can_tx_frames;    /* frames the kernel accepted */
    int64_t can_rx_frames;    /* data frames received */
    int64_t can_error_frames; /* error frames received */
    int64_t can_tx_enobufs;   /* sends refused with ENOBUFS/EAGAIN */
} endless_port_timing_t;

/* Fill *out from the core's snapshot and the port's figures: every field of
 * endless_telemetry_t (arrays beyond n_cables zero; statusword as its bit pattern in int16).
 * The port's figures replace the core's counters
 * (the wire is the truth: the core counts frames emitted, the port counts frames sent).
 * ENDLESS_E_ARG (NULL; *out untouched), ENDLESS_E_RANGE (n_cables outside 0..16: *out zeroed). */
endless_status_t endless_port_telemetry_copy(const endless_fw_telemetry_t *in,
                                             const endless_port_timing_t *t,
                                             endless_telemetry_t *out);

/* A core event with the port's clock into the publisher's event slot, its text made from the
 * protocol library's table (endless_fw_event_text; bus_names, may be NULL, names the image's
 * n_buses buses), truncated to fit and always NUL-terminated. ENDLESS_E_ARG (NULL). */
endless_status_t endless_port_event_copy(const endless_fw_event_t *in, const char *const *bus_names,
                                         uint8_t n_buses, int64_t utime_us,
                                         endless_pub_event_t *out);

#ifdef __cplusplus
}
#endif

#endif
