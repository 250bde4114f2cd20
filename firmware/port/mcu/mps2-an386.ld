/* Linker script of the emulated board run: QEMU's MPS2-AN386 (Cortex-M4F), code in SSRAM1
 * (4 MiB at 0, where the vector table is read at reset: the "flash" here) and data in
 * SSRAM2/3 (4 MiB at 0x20000000). The regions are the board's; what the program needs
 * (docs/mcu.md) is what `arm-none-eabi-size` reports: text + data in flash, data + bss
 * (STACK_SIZE included) in RAM, plus the heap newlib takes above it (main_mps2.c prints
 * it). */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)
STACK_SIZE = 16K;

SECTIONS
{
    .isr_vector : { . = ALIGN(4); KEEP(*(.isr_vector)) } > FLASH
    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH
    .data :
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    _sidata = LOADADDR(.data);
    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
    /* the stack right above .bss */
    .stack (NOLOAD) : { . = ALIGN(8); _sstack = .; . = . + STACK_SIZE; . = ALIGN(8); } > RAM
    _estack = ADDR(.stack) + SIZEOF(.stack);
    /* newlib's heap (nosys _sbrk grows it from `end`) above the stack: the step itself never
     * allocates, but newlib's printf of a double (_dtoa_r, the %g of the event texts) does */
    _sheap = _estack;
    end = _sheap;
    _end = _sheap;
}
