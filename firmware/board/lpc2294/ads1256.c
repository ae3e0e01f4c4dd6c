/* The ADS1256 on SPI0 (TI SBAS288). The ADC converts continuously at 30 kSPS; each 100 us
 * tick reads the latest conversion (10 kSPS is not one of its rates, BRIEF section 2).
 *
 * SPI mode 1 (CPOL = 0, CPHA = 1): the ADS1256 latches DIN on SCLK's falling edge and shifts
 * DOUT on the rising edge. SCLK = PCLK / 32 = 1.875 MHz, below its limit of fCLKIN / 4 =
 * 1.92 MHz with the usual 7.68 MHz crystal.
 *
 * Read data continuous (RDATAC): after the command, each falling /DRDY means 24 new bits can
 * be clocked out without a command, so a sample costs three SPI transfers. /DRDY is polled
 * on P0.16 (an EINT would add an interrupt per conversion, 30,000 a second, for nothing: the
 * tick only wants the latest one). */
#include "board_config.h"
#include "drivers.h"
#include "lpc2294.h"

#define ADS_CMD_RDATAC  0x03u
#define ADS_CMD_SDATAC  0x0Fu
#define ADS_CMD_WREG    0x50u
#define ADS_CMD_SELFCAL 0xF0u

#define ADS_REG_STATUS  0x00u
#define ADS_STATUS      0x06u /* auto-calibration on, input buffer on, MSB first */
#define ADS_MUX         0x08u /* AIN0 (the gyro's RATEOUT) against AINCOM */
#define ADS_ADCON       0x00u /* clock out off, sensor detect off, PGA 1 */
#define ADS_DRATE       0xF0u /* 30,000 SPS */

/* t6 (command to data) is 50 tCLKIN = 6.5 us; t11 after a command 4 tCLKIN. At 60 MHz a
 * loop iteration is at least 3 cycles: 150 iterations >= 7.5 us. */
#define T6_LOOPS        150u
/* /DRDY falls every 33 us at 30 kSPS: 2000 polls (far more than 33 us) mean the ADC is
 * gone; the caller gets the previous code again and a flag. */
#define DRDY_POLLS      2000u

static int32_t last_code;

static void delay_loops(uint32_t n)
{
    for (volatile uint32_t i = 0; i < n; ++i) {
    }
}

static uint8_t spi_xfer(uint8_t out)
{
    S0SPDR = out;
    while ((S0SPSR & SPSR_SPIF) == 0u) {
    }
    return (uint8_t)S0SPDR; /* SPSR read then SPDR access clears SPIF */
}

static bool drdy_wait(void)
{
    for (uint32_t i = 0; i < DRDY_POLLS; ++i) {
        if ((IO0PIN & (1u << PIN_ADS_DRDY)) == 0u) {
            return true;
        }
    }
    return false;
}

void ads1256_init(void)
{
    S0SPCCR = 32u;
    S0SPCR = SPCR_MSTR | SPCR_CPHA;
    IO0CLR = 1u << PIN_ADS_CS;

    (void)drdy_wait(); /* the ADC is ready after its power-on reset */
    (void)spi_xfer(ADS_CMD_SDATAC);
    delay_loops(T6_LOOPS);
    (void)spi_xfer(ADS_CMD_WREG | ADS_REG_STATUS);
    (void)spi_xfer(4u - 1u); /* four registers: STATUS, MUX, ADCON, DRATE */
    (void)spi_xfer(ADS_STATUS);
    (void)spi_xfer(ADS_MUX);
    (void)spi_xfer(ADS_ADCON);
    (void)spi_xfer(ADS_DRATE);
    delay_loops(T6_LOOPS);
    (void)spi_xfer(ADS_CMD_SELFCAL);
    (void)drdy_wait(); /* /DRDY falls when the calibration is done */
    (void)spi_xfer(ADS_CMD_RDATAC);
    delay_loops(T6_LOOPS);
}

int32_t ads1256_read(bool *fresh)
{
    if (!drdy_wait()) {
        *fresh = false;
        return last_code;
    }
    uint32_t raw = (uint32_t)spi_xfer(0u) << 16;
    raw |= (uint32_t)spi_xfer(0u) << 8;
    raw |= (uint32_t)spi_xfer(0u);
    /* 24-bit two's complement to int32: shift the sign bit to bit 31 and back (arithmetic
     * right shift of a negative int32 is what clang and gcc do on ARM). */
    last_code = (int32_t)(raw << 8) >> 8;
    *fresh = true;
    return last_code;
}
