/* Bare-metal main of the emulated Cortex-M4F board run (docs/mcu.md): QEMU's MPS2-AN386
 * (Cortex-M4 with FPU), output over Arm semihosting. Runs endless_mcu_run (run.h) on the
 * robot image linked in as the C array of `endless pack --c-array --c-symbol
 * endless_mcu_image` and prints its lines and the stack's high-water mark ("S stack bytes
 * used N", from the paint of startup_cortexm.c) and the heap newlib's printf took ("S heap
 * bytes used N"); then ends the emulation: semihosting exit
 * "application exit" when the run succeeded, "run-time error" (QEMU exits with 1)
 * otherwise. Needs a debugger or QEMU with -semihosting-config enable=on: on a board
 * without one the BKPT instruction stops the core. */
#include <stddef.h>
#include <stdint.h>

#include "run.h"

void *sbrk(ptrdiff_t incr); /* newlib (<unistd.h> hides it under -std=c11) */

extern char _sheap[];
extern const uint32_t _sstack[];
extern const uint32_t _estack[];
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

/* SysTick (Armv7-M): a 24-bit down counter on the processor clock. Under QEMU with
 * -icount shift=0 the processor clock is virtual time, one nanosecond per instruction, so
 * ticks count instructions (calibrate() measures how many per tick). */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static uint32_t g_tick_last;
static uint32_t g_tick_total;

/* free-running: called at least once per 2^24 ticks (every step calls it twice) */
uint32_t endless_mcu_ticks(void)
{
    const uint32_t now = SYST_CVR & 0xFFFFFFu;
    g_tick_total += (g_tick_last - now) & 0xFFFFFFu;
    g_tick_last = now;
    return g_tick_total;
}

static void systick_start(void)
{
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 0x5u; /* enable, processor clock, no interrupt */
    g_tick_last = SYST_CVR & 0xFFFFFFu;
    g_tick_total = 0u;
}

#define CALIBRATION_LOOPS 1000000u

/* ticks of a loop of exactly 2 instructions per iteration (subs, bne) */
static uint32_t calibrate(void)
{
    uint32_t n = CALIBRATION_LOOPS;
    const uint32_t t0 = endless_mcu_ticks();
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    return endless_mcu_ticks() - t0;
}

static void emit(void *ctx, const char *line)
{
    (void)ctx;
    (void)semihosting(SEMIHOSTING_SYS_WRITE0, line);
    (void)semihosting(SEMIHOSTING_SYS_WRITE0, "\n");
}

/* bytes of the stack ever written: from the bottom, the first word that lost the paint */
static uint32_t stack_used(void)
{
    const uint32_t *p = _sstack;
    while (p < _estack && *p == 0xDEADBEEFu) {
        ++p;
    }
    return (uint32_t)((uintptr_t)_estack - (uintptr_t)p);
}

static void emit_u32(const char *label, uint32_t v)
{
    char buf[72];
    size_t n = 0;
    while (label[n] != '\0' && n < 56) {
        buf[n] = label[n];
        ++n;
    }
    char digits[12];
    int k = 0;
    do {
        digits[k++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v > 0u && k < 11);
    while (k > 0) {
        buf[n++] = digits[--k];
    }
    buf[n] = '\0';
    emit(NULL, buf);
}

int main(void)
{
    systick_start();
    const uint32_t cal_ticks = calibrate();
    uint32_t lines = 0;
    const endless_status_t st =
        endless_mcu_run(endless_mcu_image, endless_mcu_image_size, emit, NULL, &lines);
    emit_u32("S calibration instructions 2000000 ticks ", cal_ticks);
    emit_u32("S stack bytes used ", stack_used());
    emit_u32("S heap bytes used ", (uint32_t)((char *)sbrk(0) - _sheap));
    const uint32_t reason =
        (st == ENDLESS_OK && lines > 0) ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUNTIME_ERROR;
    for (;;) {
        (void)semihosting(SEMIHOSTING_SYS_EXIT, (const void *)(uintptr_t)reason);
    }
}
