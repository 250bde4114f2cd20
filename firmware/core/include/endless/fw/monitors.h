/* The monitors of the control step: pure functions that return verdicts.
 *
 * A monitor looks at facts (the drives' state, the measured and commanded values, the
 * port's counters) and returns 1 with a verdict when something is wrong, else 0. It never
 * acts: the supervisor (supervisor.h) turns a verdict into the FAULT state and the fault
 * reaction. A verdict is an event (endless/protocol/events.h) without cycle and state, which
 * the supervisor fills in. The windowed monitors (error frames, overruns) keep their window
 * in endless_fw_monitors_t, which only they change. Portable C, no heap, O(1) or O(m). */
#ifndef ENDLESS_FW_MONITORS_H
#define ENDLESS_FW_MONITORS_H

#include <stdint.h>

#include "endless/fw/drives.h"
#include "endless/image.h"
#include "endless/protocol/events.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_FW_OVERRUN_RING 32u

typedef struct {
    uint64_t err_window_start_us[ENDLESS_IMAGE_MAX_BUSES];
    uint32_t err_window_count[ENDLESS_IMAGE_MAX_BUSES];
    uint64_t overruns_last;
    uint8_t overruns_seen;
    int64_t overrun_cycle[ENDLESS_FW_OVERRUN_RING]; /* ring of the cycles with new overruns */
    uint32_t overrun_head;
    uint32_t overrun_count;
    uint64_t overruns; /* the port's count, as last passed in */
    /* the measured-force monitor: each cable's force from torque actual, low-pass filtered */
    double force_filt_n[ENDLESS_MAX_CABLES];
    uint32_t force_samples; /* samples since the filter started (verdicts after the settling) */
} endless_fw_monitors_t;

/* A fresh verdict of code for cable (-1: none); bus and node from the drive. */
void endless_fw_verdict(endless_fw_event_t *v, int code, const endless_fw_drives_t *d, int cable);

/* An error frame of class bits err_class on bus at now_us: bus-off is a verdict at once;
 * protocol, bus, acknowledge, transceiver, controller (warning/passive) and transmit-timeout
 * errors count in the bus's window (more than max within window_ms: a verdict). Lost
 * arbitration and a controller restart alone do not count: losing arbitration is how CAN
 * shares a bus, not an error. */
int endless_fw_mon_error_frame(endless_fw_monitors_t *m, uint8_t bus, uint32_t err_class,
                               uint64_t now_us, uint32_t max, uint32_t window_ms,
                               endless_fw_event_t *v);

/* EMCY of drive i with error code and register (0x1001). 0 with v an information event for
 * code 0 (error reset); 0 with v a warning event (ENDLESS_FW_EV_EMCY_WARNING) when the error
 * register is empty, i.e. the drive reports an event but is not in error (CiA 301: bit 0,
 * generic error, is set whenever an error is present), and for 0x8140 (recovered from
 * bus-off); 1 (a fault verdict) otherwise. */
int endless_fw_mon_emcy(const endless_fw_drives_t *d, int i, uint16_t code, uint8_t reg,
                        endless_fw_event_t *v);

/* Heartbeat consumer: the first armed drive silent for longer than timeout_ms. */
int endless_fw_mon_heartbeats(const endless_fw_drives_t *d, uint64_t now_us, double timeout_ms,
                              endless_fw_event_t *v);

/* Repeated overruns: the port's cumulative count at this cycle; max overruns within
 * window_cycles is a verdict. */
int endless_fw_mon_overruns(endless_fw_monitors_t *m, int64_t cycle, uint64_t overruns,
                            uint32_t max, uint32_t window_cycles, endless_fw_event_t *v);

/* Every drive in operation enabled (while the platform is held): the first that reports
 * FAULT / fault reaction or left operation enabled. */
int endless_fw_mon_drives_enabled(const endless_fw_drives_t *d, endless_fw_event_t *v);

/* Feedback age: the first drive with a TPDO1 whose last one is more than max_age cycles
 * old at this cycle (1, a verdict). Called while the drives are enabled and held. */
int endless_fw_mon_feedback(const endless_fw_drives_t *d, int64_t cycle, uint32_t max_age,
                            endless_fw_event_t *v);

/* The measured-force monitor, one sample per cycle while the platform is held: each cable's
 * force from its torque actual (0x6077, f = -torque / permille_per_n, the CiA 402 sign of
 * winch.h), low-pass filtered with the cable's filter time; after 5 filter times plus
 * `delay` cycles (the torque of the first commands reaching the drives), a filtered force
 * below f_min - slack margin or above f_max + overload margin is a verdict (detail 1:
 * overload). Limits and filter from img->force_monitor (defaults when not given). */
int endless_fw_mon_forces(endless_fw_monitors_t *m, const endless_fw_drives_t *d,
                          const endless_image_t *img, double dt_s, uint32_t delay,
                          endless_fw_event_t *v);
/* Start the measured-force filter again (entering READY from ENABLING). */
void endless_fw_mon_forces_restart(endless_fw_monitors_t *m);
/* Forget the windows (fault reset). */
void endless_fw_mon_reset(endless_fw_monitors_t *m);

#ifdef __cplusplus
}
#endif

#endif
