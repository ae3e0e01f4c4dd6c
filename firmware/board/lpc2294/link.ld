/* LPC2294: 256 KiB on-chip flash at 0x00000000, 16 KiB SRAM at 0x40000000 (UM10114 memory map).
 *
 * RAM layout, low to high:  .data | .bss | guard (64 B) | stacks (IRQ, SVC, ABT/UND/FIQ)
 * The stacks grow down towards the guard words, which the start-up code fills with
 * STACK_GUARD_WORD and the main loop checks (board_stack_ok): a stack that overflowed into
 * the data is seen as a damaged guard before it silently corrupts a variable. The emulator
 * knows the guard's address from the symbols and reports the overflow at the first write. */
ENTRY(_reset)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
    SRAM  (rwx) : ORIGIN = 0x40000000, LENGTH = 16K
}

/* Stack sizes in bytes (multiples of 8, AAPCS). The IRQ handler only samples the ADC; the
 * servo period runs on the SVC stack from the main loop. */
__irq_stack_size = 512;
__und_stack_size = 64;   /* undefined, abort and FIQ share one small stack: they only hang */
__svc_stack_size = 3072;

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx*) } > FLASH

    __data_load = LOADADDR(.data);
    .data : {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > SRAM AT> FLASH

    .bss (NOLOAD) : {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > SRAM

    /* Left alone by the start-up code: the emulator's boot block (emu.h). */
    .noinit (NOLOAD) : {
        . = ALIGN(4);
        *(.noinit .noinit.*)
        . = ALIGN(4);
    } > SRAM

    .stack_guard (NOLOAD) : {
        . = ALIGN(8);
        __stack_guard_start = .;
        . += 64;
        __stack_guard_end = .;
    } > SRAM

    __stack_limit = __stack_guard_end;
    __stack_top = ORIGIN(SRAM) + LENGTH(SRAM);
    __irq_stack_top = __stack_top;
    __und_stack_top = __irq_stack_top - __irq_stack_size;
    __svc_stack_top = __und_stack_top - __und_stack_size;
    __svc_stack_bottom = __svc_stack_top - __svc_stack_size;

    ASSERT(__svc_stack_bottom >= __stack_limit, "RAM overflow: .data + .bss + stacks exceed 16 KiB")
    __flash_end = __data_load + SIZEOF(.data);
    ASSERT(__flash_end <= ORIGIN(FLASH) + LENGTH(FLASH), "flash overflow: image exceeds 256 KiB")

    /DISCARD/ : { *(.ARM.attributes) *(.comment) }
}
