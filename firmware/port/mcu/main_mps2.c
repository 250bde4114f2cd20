/* Bare-metal main of the emulated Cortex-M4F board run (docs/mcu.md): QEMU's MPS2-AN386
 * (Cortex-M4 with FPU), output over Arm semihosting. Runs endless_mcu_run (run.h) on the
 * robot image linked in as the C array of `endless pack --c-array --c-symbol
 * endless_mcu_image` and prints its lines; then ends the emulation: semihosting exit
 * "application exit" when the run succeeded, "run-time error" (QEMU exits with 1)
 * otherwise. Needs a debugger or QEMU with -semihosting-config enable=on: on a board
 * without one the BKPT instruction stops the core. */
#include <stddef.h>
#include <stdint.h>

#include "run.h"

extern const uint8_t endless_mcu_image[];
extern const size_t endless_mcu_image_size;

#define SEMIHOSTING_SYS_WRITE0 0x04u
#define SEMIHOSTING_SYS_EXIT 0x18u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUNTIME_ERROR 0x20023u

static uint32_t semihosting(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void emit(void *ctx, const char *line)
{
    (void)ctx;
    (void)semihosting(SEMIHOSTING_SYS_WRITE0, line);
    (void)semihosting(SEMIHOSTING_SYS_WRITE0, "\n");
}

int main(void)
{
    uint32_t lines = 0;
    const endless_status_t st =
        endless_mcu_run(endless_mcu_image, endless_mcu_image_size, emit, NULL, &lines);
    const uint32_t reason = (st == ENDLESS_OK && lines > 0) ? ADP_STOPPED_APPLICATION_EXIT
                                                            : ADP_STOPPED_RUNTIME_ERROR;
    for (;;)
        (void)semihosting(SEMIHOSTING_SYS_EXIT, (const void *)(uintptr_t)reason);
}
