/* LPC2294 registers used by this board, from NXP UM10114 (LPC2119/2129/2194/2292/2294 user
 * manual). Only what the drivers touch; all are 32-bit accesses. */
#ifndef LPC2294_H
#define LPC2294_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* System control block (0xE01FC000): MAM, PLL, power control, VPB divider. */
#define MAMCR     REG32(0xE01FC000u)
#define MAMTIM    REG32(0xE01FC004u)
#define PLLCON    REG32(0xE01FC080u)
#define PLLCFG    REG32(0xE01FC084u)
#define PLLSTAT   REG32(0xE01FC088u)
#define PLLFEED   REG32(0xE01FC08Cu)
#define PCON      REG32(0xE01FC0C0u)
#define PCONP     REG32(0xE01FC0C4u)
#define VPBDIV    REG32(0xE01FC100u)

#define PLLCON_PLLE   (1u << 0)
#define PLLCON_PLLC   (1u << 1)
#define PLLSTAT_PLOCK (1u << 10)
#define PCON_IDL      (1u << 0)

/* Pin connect block (0xE002C000). */
#define PINSEL0   REG32(0xE002C000u)
#define PINSEL1   REG32(0xE002C004u)

/* GPIO port 0 (0xE0028000). */
#define IO0PIN    REG32(0xE0028000u)
#define IO0SET    REG32(0xE0028004u)
#define IO0DIR    REG32(0xE0028008u)
#define IO0CLR    REG32(0xE002800Cu)

/* Timer0 (0xE0004000). */
#define T0IR      REG32(0xE0004000u)
#define T0TCR     REG32(0xE0004004u)
#define T0TC      REG32(0xE0004008u)
#define T0PR      REG32(0xE000400Cu)
#define T0MCR     REG32(0xE0004014u)
#define T0MR0     REG32(0xE0004018u)

#define TIR_MR0   (1u << 0)
#define TCR_EN    (1u << 0)
#define TCR_RESET (1u << 1)
#define MCR_MR0I  (1u << 0)
#define MCR_MR0R  (1u << 1)

/* UART0 (0xE000C000) and UART1 (0xE0010000): 16550-style, registers at a 4-byte stride. */
#define UART0_BASE 0xE000C000u
#define UART1_BASE 0xE0010000u
#define UxRBR(b)  REG32((b) + 0x00u)  /* DLAB = 0, read */
#define UxTHR(b)  REG32((b) + 0x00u)  /* DLAB = 0, write */
#define UxDLL(b)  REG32((b) + 0x00u)  /* DLAB = 1 */
#define UxDLM(b)  REG32((b) + 0x04u)  /* DLAB = 1 */
#define UxIER(b)  REG32((b) + 0x04u)  /* DLAB = 0 */
#define UxIIR(b)  REG32((b) + 0x08u)  /* read */
#define UxFCR(b)  REG32((b) + 0x08u)  /* write */
#define UxLCR(b)  REG32((b) + 0x0Cu)
#define UxLSR(b)  REG32((b) + 0x14u)

#define LCR_8N1   0x03u
#define LCR_DLAB  0x80u
#define FCR_EN    0x01u
#define FCR_RXRST 0x02u
#define FCR_TXRST 0x04u
#define LSR_RDR   0x01u
#define LSR_OE    0x02u
#define LSR_THRE  0x20u

/* SPI0 (0xE0020000). */
#define S0SPCR    REG32(0xE0020000u)
#define S0SPSR    REG32(0xE0020004u)
#define S0SPDR    REG32(0xE0020008u)
#define S0SPCCR   REG32(0xE002000Cu)

#define SPCR_CPHA (1u << 3)
#define SPCR_CPOL (1u << 4)
#define SPCR_MSTR (1u << 5)
#define SPSR_SPIF (1u << 7)

/* Vectored interrupt controller (ARM PL190, 0xFFFFF000). */
#define VICIntSelect  REG32(0xFFFFF00Cu)
#define VICIntEnable  REG32(0xFFFFF010u)
#define VICIntEnClr   REG32(0xFFFFF014u)
#define VICVectAddr   REG32(0xFFFFF030u)
#define VICDefVectAddr REG32(0xFFFFF034u)
#define VICVectAddrN(n) REG32(0xFFFFF100u + 4u * (n))
#define VICVectCntlN(n) REG32(0xFFFFF200u + 4u * (n))

#define VIC_CH_TIMER0 4u
#define VICVECTCNTL_EN (1u << 5)

#endif /* LPC2294_H */
