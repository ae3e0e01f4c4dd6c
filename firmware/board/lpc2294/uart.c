/* UART0 and UART1: 8N1, FIFOs on, polled (UM10114 UART chapters). */
#include "board_config.h"
#include "drivers.h"
#include "lpc2294.h"

void uart_init(uint32_t base, uint32_t baud)
{
    uint32_t div = UART_DIVISOR(baud);
    UxLCR(base) = LCR_8N1 | LCR_DLAB;
    UxDLL(base) = div & 0xFFu;
    UxDLM(base) = (div >> 8) & 0xFFu;
    UxLCR(base) = LCR_8N1;
    UxFCR(base) = FCR_EN | FCR_RXRST | FCR_TXRST;
    UxIER(base) = 0u; /* polled */
}

size_t uart_read(uint32_t base, uint8_t *buf, size_t max, uint32_t *overruns)
{
    size_t n = 0;
    while (n < max) {
        uint32_t lsr = UxLSR(base); /* reading LSR clears OE: count it now */
        if ((lsr & LSR_OE) != 0u) {
            ++*overruns;
        }
        if ((lsr & LSR_RDR) == 0u) {
            break;
        }
        buf[n++] = (uint8_t)UxRBR(base);
    }
    return n;
}

size_t uart_tx_room(uint32_t base)
{
    return (UxLSR(base) & LSR_THRE) != 0u ? 16u : 0u;
}

void uart_write(uint32_t base, const uint8_t *buf, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        UxTHR(base) = buf[i];
    }
}
