/* The supervisor of the control step: the state machine.
 *
 * Every mode is a state (endless_fw_state_t, endless/protocol/events.h); what each does:
 *   INIT      the probe: every drive's statusword by SDO before anything is reset; NMT reset
 *             communication per node only for a drive whose power stage is off, then its
 *             boot-up -> PREOP (boot timeout: FAULT)
 *   PREOP     the start-up SDO transfers of every drive (drives.c), NMT start -> ENABLING
 *   ENABLING  controlword shutdown -> switch on -> enable operation per drive, targets = the
 *             actual positions -> READY (never a motion by itself, also after a fault reset)
 *   READY     holding the pose estimated from the measured lengths; START -> CHECKING of the
 *             trajectory, or of its rest when a fault interrupted it (resumed where it
 *             stopped, after a checked approach from the measured pose)
 *   CHECKING  holding, the pre-check of the plan runs (params.check_samples_per_cycle per
 *             cycle): accepted -> RUNNING, refused or STOP -> READY
 *   RUNNING   the plan: sample -> IK -> forces -> lengths; its end -> READY; STOP -> STOPPING
 *   STOPPING  the plan's time rate falls to zero in params.stop_time_s, then READY
 *   QUITTING  (QUIT while moving or holding) the same slow-down, then SHUTDOWN
 *   SHUTDOWN  controlword shutdown to every drive until all are ready to switch on (or the
 *             enable timeout) -> STOPPED
 *   STOPPED   on entry NMT pre-operational on every bus; then nothing; out->done = 1
 *   FAULT     entered through endless_fw_sup_fault only (one event names the cause): the
 *             fault reaction every cycle; FAULT_RESET -> PREOP (a drive lost its
 *             configuration) or ENABLING
 * Operator commands act in the state they arrive in and are ignored (an event) elsewhere. */
#ifndef ENDLESS_FW_SUPERVISOR_H
#define ENDLESS_FW_SUPERVISOR_H

#include <stdint.h>

#include "endless/config.h"

#include "endless/protocol/events.h"

#ifdef __cplusplus
extern "C" {
#endif

/* How FAULT stops the robot (docs/safety.md): a coordinated stop in platform space while the
 * drives can still be commanded, a drive-level quick stop where there is no choice. */
typedef enum {
    ENDLESS_FW_REACTION_QUICK_STOP = 0, /* quick stop on every drive, last target, no force */
    ENDLESS_FW_REACTION_COORDINATED = 1 /* the platform decelerates along its path and holds */
} endless_fw_reaction_t;

/* SHUTDOWN: cycles every winch must stand still (at most 1 count per cycle) before braking */
#define ENDLESS_FW_STANDSTILL_CYCLES 5u

typedef struct {
    endless_fw_state_t state;
    endless_fw_reaction_t reaction; /* FAULT's reaction (valid in FAULT) */
    /* the brakes (image section 9) and the end of a run (SHUTDOWN: hold until every winch
     * stands still, apply the brakes, wait their engage time, then switch off) */
    uint8_t brake_applied;   /* the brake command of every braked cable now */
    uint64_t brake_since_us; /* when it last changed */
    uint8_t end_from_fault;  /* SHUTDOWN came from FAULT: its reaction goes on while holding */
    uint8_t end_phase;       /* 0 hold to standstill, 1 braking, 2 switching off */
    uint32_t still_cycles;   /* cycles every winch moved at most 1 count */
    int32_t last_actual[ENDLESS_MAX_CABLES];
    uint8_t start_pending;   /* START came in READY while the platform still settled: it
                              * starts once settled, unless READY is left first or STOP */
    uint64_t state_since_us; /* when the state was entered */
    int64_t state_cycle;     /* the cycle in which it was entered */
} endless_fw_supervisor_t;

#ifdef __cplusplus
}
#endif

#endif
