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
 * tick only wants the latest one).
 *
 * The gyro's TEMP pin is on AIN2. Reading it is the datasheet's multiplexer cycle (SBAS288,
 * "Settling Time Using the Input Multiplexer"): WREG MUX, SYNC, WAKEUP; after the settling
 * time t18 (0.21 ms at 30 kSPS, table 13) /DRDY falls with the new input's first, settled
 * conversion; switching back the same way and then RDATA returns that conversion, and the
 * rate's first conversion comes another t18 later, when RDATAC resumes. A TEMP reading thus
 * costs the rate channel about five 100 us ticks whatever the schedule; main.c does it once
 * a servo period (see there) and repeats the last rate code meanwhile. */
#include "board_config.h"
#include "drivers.h"
#include "lpc2294.h"

#define ADS_CMD_WAKEUP  0x00u
#define ADS_CMD_RDATA   0x01u
#define ADS_CMD_RDATAC  0x03u
#define ADS_CMD_SDATAC  0x0Fu
#define ADS_CMD_WREG    0x50u
#define ADS_CMD_SELFCAL 0xF0u
#define ADS_CMD_SYNC    0xFCu

#define ADS_REG_STATUS  0x00u
#define ADS_REG_MUX     0x01u
#define ADS_STATUS      0x06u /* auto-calibration on, input buffer on, MSB first */
#define ADS_MUX         0x08u /* AIN0 (the gyro's RATEOUT) against AINCOM */
#define ADS_MUX_TEMP    0x28u /* AIN2 (the gyro's TEMP pin) against AINCOM */
#define ADS_ADCON       0x00u /* clock out off, sensor detect off, PGA 1 */
#define ADS_DRATE       0xF0u /* 30,000 SPS */

/* t6 (command to data) is 50 tCLKIN = 6.5 us; t11 after a command 4 tCLKIN. At 60 MHz a
 * loop iteration is at least 3 cycles: 150 iterations >= 7.5 us. */
#define T6_LOOPS        150u
/* t11 after SDATAC, SYNC and RDATAC: 24 tCLKIN = 3.1 us (64 iterations >= 3.2 us); after
 * WREG and WAKEUP: 4 tCLKIN = 0.52 us (12 iterations >= 0.6 us). */
#define T11_LOOPS       64u
#define T11_SHORT_LOOPS 12u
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

static int32_t read24(void)
{
    uint32_t raw = (uint32_t)spi_xfer(0u) << 16;
    raw |= (uint32_t)spi_xfer(0u) << 8;
    raw |= (uint32_t)spi_xfer(0u);
    /* 24-bit two's complement to int32: shift the sign bit to bit 31 and back (arithmetic
     * right shift of a negative int32 is what clang and gcc do on ARM). */
    return (int32_t)(raw << 8) >> 8;
}

/* WREG MUX, SYNC, WAKEUP: the conversions restart on the new input. */
static void select_input(uint8_t mux)
{
    (void)spi_xfer(ADS_CMD_WREG | ADS_REG_MUX);
    (void)spi_xfer(0u); /* one register */
    (void)spi_xfer(mux);
    delay_loops(T11_SHORT_LOOPS);
    (void)spi_xfer(ADS_CMD_SYNC);
    delay_loops(T11_LOOPS);
    (void)spi_xfer(ADS_CMD_WAKEUP);
    delay_loops(T11_SHORT_LOOPS);
}

int32_t ads1256_read(bool *fresh)
{
    if (!drdy_wait()) {
        *fresh = false;
        return last_code;
    }
    last_code = read24();
    *fresh = true;
    return last_code;
}

bool ads1256_ready(void)
{
    return (IO0PIN & (1u << PIN_ADS_DRDY)) == 0u;
}

void ads1256_temp_start(void)
{
    (void)spi_xfer(ADS_CMD_SDATAC);
    delay_loops(T11_LOOPS);
    select_input(ADS_MUX_TEMP);
}

int32_t ads1256_temp_finish(bool read)
{
    select_input(ADS_MUX);
    if (!read) {
        return 0;
    }
    (void)spi_xfer(ADS_CMD_RDATA); /* the conversion before the switch: TEMP's */
    delay_loops(T6_LOOPS);
    return read24();
}

int32_t ads1256_resume(bool *fresh)
{
    bool ready = drdy_wait();
    (void)spi_xfer(ADS_CMD_RDATAC); /* the data follow the command */
    delay_loops(T6_LOOPS);
    int32_t code = read24();
    if (ready) {
        last_code = code;
    }
    *fresh = ready;
    return last_code;
}
