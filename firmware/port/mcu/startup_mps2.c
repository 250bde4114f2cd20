/* Start-up of the emulated board run on the Cortex-M4F: vector table, FPU on (the
 * hard-float ABI passes doubles in FPU registers), .data copy, .bss clear, stack painted
 * (0xDEADBEEF, for the high-water mark), main. The linker
 * script (mps2-an386.ld) provides the section symbols. */
#include <stddef.h>
#include <stdint.h>

extern uint32_t _sidata[];
extern uint32_t _sdata[];
extern uint32_t _edata[];
extern uint32_t _sbss[];
extern uint32_t _ebss[];
extern uint32_t _sstack[];
extern uint32_t _estack[];

int main(void);
void Reset_Handler(void);

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)

static void default_handler(void)
{
    for (;;) {
    }
}

void Reset_Handler(void)
{
    SCB_CPACR |= 0xFu << 20; /* CP10 and CP11: full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    const uint32_t *src = _sidata;
    for (uint32_t *dst = _sdata; dst < _edata; dst++) {
        *dst = *src;
        src++;
    }
    for (uint32_t *dst = _sbss; dst < _ebss; dst++) {
        *dst = 0u;
    }
    /* paint the stack below the current frame: main_mps2.c measures the high-water mark */
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *p = _sstack; p < sp - 16; p++) {
        *p = 0xDEADBEEFu;
    }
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
