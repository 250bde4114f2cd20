/* Linker script of the bare-metal link programs (tests/firmware/port/mcu/link): a generic small Cortex-M part
 * with 128 KiB of flash at 0 and 16 KiB of RAM at 0x20000000 (both M0 and M4F boot from a
 * vector table at address 0). The regions only have to be big enough for the link to
 * succeed; the link fails if the program does not fit them with STACK_SIZE of stack. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 128K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}

ENTRY(Reset_Handler)
STACK_SIZE = 4K;

SECTIONS
{
    .isr_vector :
    {
        . = ALIGN(4);
        KEEP(*(.isr_vector))
    } > FLASH

    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH

    /* unwind tables that libgcc's helpers may carry */
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH

    /* initialised data: stored in flash, copied to RAM by Reset_Handler */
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
    /* newlib's _sbrk (never called here) needs these to exist */
    end = _ebss;
    _end = _ebss;

    _estack = ORIGIN(RAM) + LENGTH(RAM);
    ASSERT(_ebss + STACK_SIZE <= _estack, "RAM overflow: .data + .bss + stack do not fit")
}
