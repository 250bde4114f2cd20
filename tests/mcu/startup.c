/* Minimal Cortex-M start-up of the link programs: vector table, .data copy, .bss clear,
 * main. Identical for ARMv6-M and ARMv7E-M; the linker script (mcu.ld) places the table at
 * address 0 and provides the section symbols. No clock or FPU set-up: the programs are
 * linked and measured, not run (enabling the M4F's FPU would be CPACR |= 0xF << 20). */
#include <stddef.h>
#include <stdint.h>

extern uint32_t _sidata[];
extern uint32_t _sdata[];
extern uint32_t _edata[];
extern uint32_t _sbss[];
extern uint32_t _ebss[];
extern uint32_t _estack[];

int main(void);
void Reset_Handler(void);

static void default_handler(void)
{
    for (;;) {
    }
}

void Reset_Handler(void)
{
    const uint32_t *src = _sidata;
    for (uint32_t *dst = _sdata; dst < _edata; dst++) {
        *dst = *src;
        src++;
    }
    for (uint32_t *dst = _sbss; dst < _ebss; dst++) {
        *dst = 0u;
    }
    (void)main();
    default_handler();
}

/* The hardware reads the initial stack pointer, then the exception handlers. Entries 4-6
 * (MemManage, BusFault, UsageFault) are reserved on ARMv6-M and ignored there. */
typedef struct {
    uint32_t *initial_sp;
    void (*handler[15])(void);
} vector_table_t;

__attribute__((section(".isr_vector"), used)) static const vector_table_t k_vectors = {
    _estack,
    {
        Reset_Handler,   /* 1 reset */
        default_handler, /* 2 NMI */
        default_handler, /* 3 HardFault */
        default_handler, /* 4 MemManage */
        default_handler, /* 5 BusFault */
        default_handler, /* 6 UsageFault */
        NULL, NULL, NULL, NULL,
        default_handler, /* 11 SVCall */
        default_handler, /* 12 DebugMonitor */
        NULL,
        default_handler, /* 14 PendSV */
        default_handler, /* 15 SysTick */
    },
};
