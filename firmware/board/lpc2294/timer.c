/* Timer0: a match every 100 us raises an IRQ through the VIC (vectored slot 0).
 *
 * Why an interrupt rather than polling Timer0 from the main loop: the servo period's work
 * (fw_period: decode, control, encode the reports) can take longer than one 100 us tick, and
 * a polled sampler would then skip gyro samples. The ISR samples the ADC whatever the main
 * loop is doing; the main loop sleeps (PCON idle) between ticks. */
#include "board_config.h"
#include "drivers.h"
#include "lpc2294.h"

static tick_handler_t tick_handler;

__attribute__((interrupt("IRQ"))) static void timer0_isr(void)
{
    T0IR = TIR_MR0;
    tick_handler();
    VICVectAddr = 0u; /* end of interrupt for the VIC */
}

void tick_start(tick_handler_t handler)
{
    tick_handler = handler;
    T0TCR = TCR_RESET;
    T0PR = 0u;
    T0MR0 = BOARD_PCLK_HZ / TICK_HZ - 1u; /* the counter runs 0..MR0: MR0 + 1 PCLK cycles */
    T0MCR = MCR_MR0I | MCR_MR0R;
    T0IR = TIR_MR0;

    VICIntSelect &= ~(1u << VIC_CH_TIMER0); /* IRQ, not FIQ */
    VICVectAddrN(0) = (uint32_t)(uintptr_t)timer0_isr;
    VICVectCntlN(0) = VICVECTCNTL_EN | VIC_CH_TIMER0;
    VICIntEnable = 1u << VIC_CH_TIMER0;

    T0TCR = TCR_EN;
}
