/* LPC2294 start-up: vector table at 0, stacks per mode, .data copied from flash, .bss zeroed,
 * stack guard filled, then main() in SVC mode with IRQ and FIQ still masked.
 *
 * Word 0x14 is the LPC2000 boot loader's checksum slot (the two's complement of the sum of
 * the other seven vector words): lpc21isp and Flash Magic fill it in while flashing. */
    .syntax unified
    .arm

    .equ MODE_FIQ, 0x11
    .equ MODE_IRQ, 0x12
    .equ MODE_SVC, 0x13
    .equ MODE_ABT, 0x17
    .equ MODE_UND, 0x1B
    .equ I_BIT, 0x80
    .equ F_BIT, 0x40
    .equ STACK_GUARD_WORD, 0xDEADC0DE

    .section .vectors, "ax"
    .global _vectors
_vectors:
    ldr pc, =_reset
    ldr pc, =_undef_handler
    ldr pc, =_swi_handler
    ldr pc, =_pabort_handler
    ldr pc, =_dabort_handler
    .word 0                       /* boot loader checksum, filled in by the ISP tool */
    ldr pc, [pc, #-0xFF0]         /* IRQ: jump to VICVectAddr (0xFFFFF030) */
    ldr pc, =_fiq_handler
    .ltorg

    .text
    .global _reset, _start
    .type _reset, %function
_reset:
_start:
    msr cpsr_c, #(MODE_IRQ | I_BIT | F_BIT)
    ldr sp, =__irq_stack_top
    msr cpsr_c, #(MODE_FIQ | I_BIT | F_BIT)
    ldr sp, =__und_stack_top
    msr cpsr_c, #(MODE_ABT | I_BIT | F_BIT)
    ldr sp, =__und_stack_top
    msr cpsr_c, #(MODE_UND | I_BIT | F_BIT)
    ldr sp, =__und_stack_top
    msr cpsr_c, #(MODE_SVC | I_BIT | F_BIT)
    ldr sp, =__svc_stack_top

    /* .data: from its load address in flash to RAM */
    ldr r0, =__data_load
    ldr r1, =__data_start
    ldr r2, =__data_end
1:  cmp r1, r2
    ldrlo r3, [r0], #4
    strlo r3, [r1], #4
    blo 1b

    /* .bss: zero */
    ldr r1, =__bss_start
    ldr r2, =__bss_end
    mov r3, #0
2:  cmp r1, r2
    strlo r3, [r1], #4
    blo 2b

    /* stack guard: a known pattern that a stack overflowing into the data damages first */
    ldr r1, =__stack_guard_start
    ldr r2, =__stack_guard_end
    ldr r3, =STACK_GUARD_WORD
3:  cmp r1, r2
    strlo r3, [r1], #4
    blo 3b

    bl main
4:  b 4b                          /* main never returns */

    /* Faults stop here: the board has nothing better to do than hang (the emulator reports
     * the fault at the exception itself, with the registers). */
    .weak _undef_handler, _swi_handler, _pabort_handler, _dabort_handler, _fiq_handler
_undef_handler:
_swi_handler:
_pabort_handler:
_dabort_handler:
_fiq_handler:
5:  b 5b
    .ltorg
