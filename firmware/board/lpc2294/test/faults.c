/* Purpose-built images for the emulator's fault tests: each does one wrong thing, chosen by
 * -DFAULT_<KIND> (build.py). FAULT_IRQ is not a fault: it proves IRQ entry, the banked
 * registers and the return (results in irq_result, read by the test). */
#include <stdint.h>

#include "lpc2294.h"

void fw_period(void);
int main(void);

volatile uint32_t sink;
volatile uint32_t periods;

__attribute__((noinline)) void fw_period(void)
{
    periods++;
}

__attribute__((unused)) static void timer_start(void (*isr)(void))
{
    T0TCR = TCR_RESET;
    T0PR = 0u;
    T0MR0 = 12000000u / 4u / 10000u - 1u; /* PLL off: PCLK = 12 MHz / 4 */
    T0MCR = MCR_MR0I | MCR_MR0R;
    VICVectAddrN(0) = (uint32_t)(uintptr_t)isr;
    VICVectCntlN(0) = VICVECTCNTL_EN | VIC_CH_TIMER0;
    VICIntEnable = 1u << VIC_CH_TIMER0;
    T0TCR = TCR_EN;
}

#if defined(FAULT_STACK)
__attribute__((noinline)) static uint32_t deep(uint32_t n)
{
    volatile uint32_t frame[16];
    frame[n % 16u] = n;
    return n == 0u ? frame[0] : deep(n - 1u) + frame[n % 16u];
}
#endif

#if defined(FAULT_IRQ)
/* What the ISR saw, and what the interrupted code found afterwards. */
struct irq_result {
    uint32_t count;
    uint32_t isr_cpsr;   /* CPSR inside the handler: IRQ mode, I set */
    uint32_t isr_spsr;   /* the interrupted CPSR: SVC mode, I clear */
    uint32_t isr_sp;     /* the banked IRQ stack pointer */
    uint32_t isr_lr;     /* the return address + 4 */
    uint32_t main_ok;    /* r4-r11, SP and LR of SVC mode intact across the interrupts */
    uint32_t main_sp;
    uint32_t done;
};
volatile struct irq_result irq_result;

__attribute__((interrupt("IRQ"))) static void isr(void)
{
    uint32_t cpsr, spsr, sp, lr;
    __asm__ volatile("mrs %0, cpsr" : "=r"(cpsr));
    __asm__ volatile("mrs %0, spsr" : "=r"(spsr));
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    __asm__ volatile("mov %0, lr" : "=r"(lr));
    T0IR = TIR_MR0;
    irq_result.isr_cpsr = cpsr;
    irq_result.isr_spsr = spsr;
    irq_result.isr_sp = sp;
    irq_result.isr_lr = lr;
    irq_result.count++;
    VICVectAddr = 0u;
}

static uint32_t spin_with_registers(void)
{
    /* Fill r4-r11 and LR with patterns, spin (with IRQs enabled) until ten interrupts have
     * come, then check every one of them; the interrupts must leave them alone. */
    uint32_t ok;
    __asm__ volatile(
        "push {r4-r11, lr}\n"
        "ldr r4, =0x44444444\n ldr r5, =0x55555555\n ldr r6, =0x66666666\n"
        "ldr r7, =0x77777777\n ldr r8, =0x88888888\n ldr r9, =0x99999999\n"
        "ldr r10, =0xAAAAAAAA\n ldr r11, =0xBBBBBBBB\n ldr lr, =0x1E1E1E1E\n"
        "1: ldr r0, [%1]\n cmp r0, #10\n blo 1b\n"
        "mov %0, #1\n"
        "ldr r0, =0x44444444\n cmp r4, r0\n movne %0, #0\n"
        "ldr r0, =0x55555555\n cmp r5, r0\n movne %0, #0\n"
        "ldr r0, =0x66666666\n cmp r6, r0\n movne %0, #0\n"
        "ldr r0, =0x77777777\n cmp r7, r0\n movne %0, #0\n"
        "ldr r0, =0x88888888\n cmp r8, r0\n movne %0, #0\n"
        "ldr r0, =0x99999999\n cmp r9, r0\n movne %0, #0\n"
        "ldr r0, =0xAAAAAAAA\n cmp r10, r0\n movne %0, #0\n"
        "ldr r0, =0xBBBBBBBB\n cmp r11, r0\n movne %0, #0\n"
        "ldr r0, =0x1E1E1E1E\n cmp lr, r0\n movne %0, #0\n"
        "pop {r4-r11, lr}\n"
        "b 2f\n .ltorg\n 2:\n"
        : "=&r"(ok)
        : "r"(&irq_result.count)
        : "r0", "memory", "cc");
    return ok;
}
#endif

int main(void)
{
#if defined(FAULT_UNMAPPED)
    sink = *(volatile uint32_t *)0x80000000u; /* external memory bank 0: nothing fitted */
#elif defined(FAULT_UNDEFINED)
    __asm__ volatile(".word 0xE7F000F0"); /* permanently undefined (UDF) */
#elif defined(FAULT_DABORT)
    *(volatile uint32_t *)0x00000100u = 1u; /* a store to flash */
#elif defined(FAULT_PABORT)
    void (*nowhere)(void) = (void (*)(void))0x30000000u;
    nowhere();
#elif defined(FAULT_STACK)
    sink = deep(10000u);
#elif defined(FAULT_HANG)
    timer_start(fw_period);
    for (uint32_t i = 0; i < 3u; ++i) {
        fw_period();
    }
    for (;;) {
        sink++; /* never sleeps, never runs another servo period */
    }
#elif defined(FAULT_IRQ)
    timer_start(isr);
    __asm__ volatile("mov %0, sp" : "=r"(irq_result.main_sp));
    __asm__ volatile("msr cpsr_c, #0x53" ::: "memory"); /* SVC, IRQ on */
    irq_result.main_ok = spin_with_registers();
    irq_result.done = 1u;
    for (;;) {
        fw_period();
        PCON = PCON_IDL;
    }
#endif
    for (;;) {
    }
}
