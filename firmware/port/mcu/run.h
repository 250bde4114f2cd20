/* The emulated board run of the control step (docs/mcu.md): the same code on the Cortex-M4F
 * (main_mps2.c, output over semihosting) and on the host (ref_main.c, the reference the
 * test compares with).
 *
 * endless_mcu_run parses the robot image, initialises the step (default parameters), sets
 * a yaw turn of ENDLESS_MCU_TURNS turns in ENDLESS_MCU_DURATION_S at the pose
 * ENDLESS_MCU_POSE, puts the loop-back drives (loopback.h) at the cable lengths of that
 * pose, and runs endless_fw_step cycle after cycle on a simulated clock (cycle * period):
 * START on entering READY, QUIT when the trajectory is done or refused or on a fault, until
 * the step reports STOPPED or ENDLESS_MCU_MAX_CYCLES. It emits text lines:
 *   T cycle state t x y z yaw f0 .. f(m-1)   every ENDLESS_MCU_EVERY-th RUNNING cycle:
 *                                             trajectory time [s], commanded pose [m, rad],
 *                                             ICF forces [N]; every number as the 16 hex
 *                                             digits of its IEEE 754 double (exact)
 *   E cycle code severity cable text          every event of the step
 *   D cycles state lines dropped              at the end
 * No heap, no OS calls, no floating-point printf: one static state of about
 * sizeof(endless_fw_t) + sizeof(endless_fw_output_t). Not reentrant. */
#ifndef ENDLESS_MCU_RUN_H
#define ENDLESS_MCU_RUN_H

#include <stddef.h>
#include <stdint.h>

#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_MCU_POSE                                                                           \
    {                                                                                              \
        0.0, 0.0, 1.5, 0.0, 0.0, 0.0                                                               \
    }
#define ENDLESS_MCU_TURNS 0.1
#define ENDLESS_MCU_DURATION_S 2.0
#define ENDLESS_MCU_EVERY 10u
#define ENDLESS_MCU_MAX_CYCLES 20000u
#define ENDLESS_MCU_LINE_LEN 512

/* A free-running tick count of the board (the MPS2's SysTick; 0 where there is none, as on
 * the host). run.c reads it around every RUNNING step and prints the counts in an S line. */
uint32_t endless_mcu_ticks(void);

/* Receives one NUL-terminated line (without newline). */
typedef void (*endless_mcu_emit_fn)(void *ctx, const char *line);

/* Run as described above on the image of len bytes. *force_lines (may be NULL) = T lines
 * emitted. Returns ENDLESS_OK (the trajectory ran to its end and the step stopped),
 * ENDLESS_E_ARG (NULL), the image parser's or endless_fw_init's status (image refused),
 * ENDLESS_E_STATE (a fault, a refused trajectory, no STOPPED within the cycle limit, or
 * loop-back answers dropped: the E and D lines say why). Start-up code, O(cycles). */
endless_status_t endless_mcu_run(const uint8_t *image, size_t len, endless_mcu_emit_fn emit,
                                 void *ctx, uint32_t *force_lines);

#ifdef __cplusplus
}
#endif

#endif
