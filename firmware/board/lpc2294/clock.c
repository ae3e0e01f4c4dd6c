/* Clock and pin set-up (UM10114 chapters "System control block" and "Pin connect block"). */
#include "board_config.h"
#include "drivers.h"
#include "lpc2294.h"

static void pll_feed(void)
{
    /* A PLLCON/PLLCFG change takes effect only after this exact sequence. */
    PLLFEED = 0xAAu;
    PLLFEED = 0x55u;
}

void clock_init(void)
{
    PLLCFG = PLL_MSEL | (PLL_PSEL << 5);
    PLLCON = PLLCON_PLLE;
    pll_feed();
    while ((PLLSTAT & PLLSTAT_PLOCK) == 0u) {
        /* lock takes about 100 us on the chip */
    }
    PLLCON = PLLCON_PLLE | PLLCON_PLLC;
    pll_feed();

    /* Flash at 60 MHz: MAM fully enabled, 3 CCLK fetch cycles (UM10114 MAM chapter). */
    MAMCR = 0u;
    MAMTIM = 3u;
    MAMCR = 2u;

    VPBDIV = 1u; /* PCLK = CCLK */
}

void pins_init(void)
{
    /* PINSEL0: two bits per pin, P0.0..P0.15. 01 selects the first alternate function. */
    uint32_t sel0 = PINSEL0;
    sel0 &= ~((3u << 0) | (3u << 2) | (3u << 8) | (3u << 10) | (3u << 12) | (3u << 14)
              | (3u << 16) | (3u << 18) | (3u << 20));
    sel0 |= (1u << 0) | (1u << 2)       /* P0.0 TxD0, P0.1 RxD0 */
          | (1u << 8) | (1u << 10) | (1u << 12) /* P0.4 SCK0, P0.5 MISO0, P0.6 MOSI0 */
          | (1u << 16) | (1u << 18);    /* P0.8 TxD1, P0.9 RxD1; P0.7, P0.10 stay GPIO */
    PINSEL0 = sel0;
    PINSEL1 &= ~(3u << 0);              /* P0.16 GPIO: /DRDY */

    IO0SET = 1u << PIN_ADS_CS;          /* /CS high (deselected) until the ADC is set up */
    IO0CLR = 1u << PIN_MOTOR_CUT;
    IO0DIR = (IO0DIR | (1u << PIN_ADS_CS) | (1u << PIN_MOTOR_CUT)) & ~(1u << PIN_ADS_DRDY);
}

void cpu_idle(void)
{
    PCON = PCON_IDL;
}

void irq_enable(void)
{
    /* SVC mode, IRQ unmasked, FIQ masked (no FIQ source). */
    __asm__ volatile("msr cpsr_c, #0x53" ::: "memory");
}
