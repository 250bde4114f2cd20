/* Cortex-M start-up shared by the bare-metal programs: vector table, .data copy, .bss clear,
 * main. The same for ARMv6-M and ARMv7E-M (entries 4-6, MemManage, BusFault and UsageFault,
 * are reserved on ARMv6-M and ignored there); the linker script places the table at address
 * 0 and provides the section symbols. Options, as compile definitions of the program:
 *   ENDLESS_STARTUP_FPU          FPU on before anything else (CPACR CP10/CP11 full access:
 *                                the hard-float ABI passes doubles in FPU registers)
 *   ENDLESS_STARTUP_PAINT_STACK  paint the stack below the current frame with 0xDEADBEEF,
 *                                from _sstack, for a high-water mark (main_mps2.c)
 * Used by the emulated board run (mps2-an386.ld, both options) and the link programs of
 * tests/firmware/port/mcu/link (mcu.ld, neither: they are linked and measured, not run). */
#include <stddef.h>
#include <stdint.h>

extern uint32_t _sidata[];
extern uint32_t _sdata[];
extern uint32_t _edata[];
extern uint32_t _sbss[];
extern uint32_t _ebss[];
#ifdef ENDLESS_STARTUP_PAINT_STACK
extern uint32_t _sstack[];
#endif
extern uint32_t _estack[];

int main(void);
void Reset_Handler(void);

#ifdef ENDLESS_STARTUP_FPU
#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#endif

static void default_handler(void)
{
    for (;;) {
    }
}

void Reset_Handler(void)
{
#ifdef ENDLESS_STARTUP_FPU
    SCB_CPACR |= 0xFu << 20; /* CP10 and CP11: full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    const uint32_t *src = _sidata;
    for (uint32_t *dst = _sdata; dst < _edata; dst++) {
        *dst = *src;
        src++;
    }
    for (uint32_t *dst = _sbss; dst < _ebss; dst++) {
        *dst = 0u;
    }
#ifdef ENDLESS_STARTUP_PAINT_STACK
    /* paint the stack below the current frame: main_mps2.c measures the high-water mark */
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *p = _sstack; p < sp - 16; p++) {
        *p = 0xDEADBEEFu;
    }
#endif
    (void)main();
    default_handler();
}

typedef struct {
    uint32_t *initial_sp;
    void (*handler[15])(void);
} vector_table_t;

__attribute__((section(".isr_vector"), used)) static const vector_table_t k_vectors = {
    _estack,
    {
        Reset_Handler,                           /* 1 reset */
        default_handler,                         /* 2 NMI */
        default_handler,                         /* 3 HardFault */
        default_handler,                         /* 4 MemManage */
        default_handler,                         /* 5 BusFault */
        default_handler,                         /* 6 UsageFault */
        NULL, NULL, NULL, NULL, default_handler, /* 11 SVCall */
        default_handler,                         /* 12 DebugMonitor */
        NULL, default_handler,                   /* 14 PendSV */
        default_handler,                         /* 15 SysTick */
    },
};
