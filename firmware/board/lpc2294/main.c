/* The LPC2294 board: start-up, the 100 us sampler, and the main loop around the portable core.
 *
 * Time: Timer0's interrupt every 100 us reads one ADS1256 conversion into the period's sum;
 * after 100 samples the period is complete. Once a period, after its sample 90, the ADC reads
 * the gyro's TEMP pin instead (see on_tick). The main loop sleeps in PCON idle mode between
 * interrupts; each time it wakes it moves host bytes from UART0 into the core, parses the
 * motor controller's status from UART1, runs fw_period() when a period is complete, and
 * refills UART0's TX FIFO from the core's TX queue. The core's first period runs at tick 0
 * without sensor data, like the reference model's. */
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "board_config.h"
#include "drivers.h"
#include "emu.h"
#include "fw.h"
#include "lpc2294.h"

#define STACK_GUARD_WORD 0xDEADC0DEu

extern uint32_t __stack_guard_start[];
extern uint32_t __stack_guard_end[];
extern const uint8_t __flash_end[];

static fw_t fw;
static motor_status_t motor;

/* Written by the ISR, read by the main loop. */
static volatile int32_t sample_acc;
static volatile uint32_t sample_n;
static volatile int32_t period_sum;
static volatile uint32_t periods_ready;
static volatile uint32_t adc_misses;
static volatile int32_t period_temp;

/* The TEMP reading (ads1256.c): the multiplexer's settling, 0.21 ms each way, leaves no rate
 * conversion for the five ticks after the switch, which repeat the last rate code (a
 * zero-order hold of RATEOUT, whose 40 Hz bandwidth hardly moves in 0.5 ms); the TEMP
 * conversion is ready at the third of them, the rate's again at the sixth. Once a servo
 * period: the temperature changes slowly (a warm-up over minutes), so a slower schedule
 * would save rate samples, but once a period every period of a move has the same sampling,
 * whenever the move started (the emulator's plant reads the same schedule,
 * firmware_emulator/hardware/temperature.py TemperatureSensorParams). At sample 90, late in
 * the period: the ISR's longer ticks do not delay the period's work at its start. */
#define TEMP_START_SAMPLE 90u
#define ADC_SETTLE_TICKS_MAX 8u /* t18 is 2.1 ticks: a longer wait means the ADC is gone */
enum { ADC_RATE, ADC_TO_TEMP, ADC_TO_RATE };
static uint32_t adc_phase = ADC_RATE;
static uint32_t adc_wait;
static int32_t rate_code;
static int32_t temp_code;

static int32_t sample_rate(void)
{
    bool fresh = true;
    if (adc_phase == ADC_RATE) {
        rate_code = ads1256_read(&fresh);
        if (sample_n == TEMP_START_SAMPLE) {
            ads1256_temp_start();
            adc_phase = ADC_TO_TEMP;
            adc_wait = 0;
        }
    } else if (adc_phase == ADC_TO_TEMP) {
        bool ready = ads1256_ready();
        if (ready || ++adc_wait > ADC_SETTLE_TICKS_MAX) {
            int32_t t = ads1256_temp_finish(ready);
            if (ready) {
                temp_code = t;
            } else {
                adc_misses++; /* the previous TEMP code stays */
            }
            adc_phase = ADC_TO_RATE;
            adc_wait = 0;
        }
    } else if (ads1256_ready() || ++adc_wait > ADC_SETTLE_TICKS_MAX) {
        rate_code = ads1256_resume(&fresh);
        adc_phase = ADC_RATE;
    }
    if (!fresh) {
        adc_misses++;
    }
    return rate_code;
}

static void on_tick(void)
{
    sample_acc += sample_rate(); /* 100 codes of at most 2^23: int32-safe */
    if (++sample_n == SAMPLES_PER_PERIOD) {
        period_sum = sample_acc;
        period_temp = temp_code;
        sample_acc = 0;
        sample_n = 0;
        periods_ready++;
    }
}

/* board_ops for the core: the motor link, and the emulator's hooks when it is there. */
static void op_motor_command(void *ctx, int16_t left_mm_s, int16_t right_mm_s)
{
    (void)ctx;
    motor_set(left_mm_s, right_mm_s);
}

static void op_motor_cut(void *ctx)
{
    (void)ctx;
    motor_cut();
}

static void op_on_epoch(void *ctx, uint8_t move_kind)
{
    (void)ctx;
    REG32(EMU_PORT_BASE + EMU_PORT_EPOCH) = move_kind;
}

static void op_on_pose_reset(void *ctx)
{
    (void)ctx;
    REG32(EMU_PORT_BASE + EMU_PORT_POSE) = 1u;
}

static bool op_sim_truth(void *ctx, uint32_t time_ms, board_sim_truth_t *out)
{
    (void)ctx;
    REG32(EMU_PORT_BASE + EMU_PORT_TRUTH) = time_ms; /* the emulator fills the mailbox */
    if (board_emu_truth.valid == 0u) {
        return false;
    }
    out->x_um = board_emu_truth.x_um;
    out->y_um = board_emu_truth.y_um;
    out->theta_mdeg = board_emu_truth.theta_mdeg;
    out->yaw_rate_mdeg_s = board_emu_truth.yaw_rate_mdeg_s;
    out->gyro_bias_mdeg_s = board_emu_truth.gyro_bias_mdeg_s;
    out->left_mm_s = (int16_t)board_emu_truth.left_mm_s;
    out->right_mm_s = (int16_t)board_emu_truth.right_mm_s;
    return true;
}

/* CRC-32 of the flash image from 0 to the end of .data's load image, with the boot loader's
 * checksum word at 0x14 read as 0 (the ISP tool rewrites it): the build id DEVICE_INFO
 * carries as its serial number, computed at boot so that it is the image's own. */
static uint32_t image_crc32(void)
{
    static const uint8_t zero[4] = {0, 0, 0, 0};
    uint32_t len = (uint32_t)(uintptr_t)__flash_end;
    uint32_t crc = crc32_update(0xFFFFFFFFu, (const volatile uint8_t *)0, 0x14u);
    crc = crc32_update(crc, zero, 4u);
    crc = crc32_update(crc, (const volatile uint8_t *)0x18, len - 0x18u);
    return ~crc;
}

bool board_stack_ok(void)
{
    for (uint32_t *w = __stack_guard_start; w < __stack_guard_end; ++w) {
        if (*w != STACK_GUARD_WORD) {
            return false;
        }
    }
    return true;
}

static void host_rx(void)
{
    uint8_t buf[16];
    uint32_t overruns = 0;
    size_t n;
    do {
        n = uart_read(UART0_BASE, buf, sizeof buf, &overruns);
        if (n != 0u) {
            fw_rx(&fw, buf, (uint32_t)n);
        }
    } while (n == sizeof buf);
    if (overruns != 0u) {
        fw_note_uart_overruns(&fw, overruns);
    }
}

static void host_tx(void)
{
    uint8_t buf[16];
    size_t room = uart_tx_room(UART0_BASE);
    if (room == 0u || fw_tx_pending(&fw) == 0u) {
        return;
    }
    uint32_t n = fw_take_tx(&fw, buf, (uint32_t)room);
    uart_write(UART0_BASE, buf, n);
}

int main(void)
{
    clock_init();
    pins_init();
    uart_init(UART0_BASE, HOST_BAUD);
    motor_init();
    ads1256_init();

    static board_ops_t ops = {
        .ctx = NULL,
        .motor_command = op_motor_command,
        .motor_cut = op_motor_cut,
        .on_epoch = NULL,
        .on_pose_reset = NULL,
        .sim_truth = NULL,
    };
    fw_config_t cfg = {
        .serial_number = image_crc32(),
        .capabilities = BOARD_CAPABILITIES,
        .board_name = "LPC2294",
        .tx_buffer_bytes = BOARD_TX_BUFFER_BYTES,
    };
    bool emulated = emu_present();
    if (emulated) {
        ops.on_epoch = op_on_epoch;
        ops.on_pose_reset = op_on_pose_reset;
        ops.sim_truth = op_sim_truth;
        cfg.capabilities = board_emu_boot.capabilities;
        cfg.tx_buffer_bytes = (uint16_t)board_emu_boot.tx_buffer_bytes;
    }
    fw_init(&fw, &cfg, &ops);
    if (emulated) {
        for (uint32_t i = 0; i < board_emu_boot.n_params; ++i) {
            (void)fw_boot_param(&fw, (uint8_t)board_emu_boot.param_id[i],
                                board_emu_boot.param_raw[i]);
        }
        (void)fw_set_protocol_minor(&fw, (uint8_t)board_emu_boot.protocol_minor);
    }

    tick_start(on_tick);
    irq_enable();
    host_rx();
    fw_period(&fw, NULL); /* period 0, at tick 0: nothing sensed yet */
    host_tx();

    uint32_t periods_done = 0;
    for (;;) {
        cpu_idle();
        host_rx();
        motor_poll(&motor);
        if (periods_ready != periods_done) {
            /* One period at a time, even if the previous one overran: the sum is the latest. */
            periods_done = periods_ready;
            fw_sense_t sense = {
                .adc_sum = period_sum,
                .enc_left = motor.enc_left,
                .enc_right = motor.enc_right,
                .meas_left_mm_s = motor.speed_left_mm_s,
                .meas_right_mm_s = motor.speed_right_mm_s,
                .temp_code = period_temp,
            };
            fw_period(&fw, &sense);
            if (emulated) {
                REG32(EMU_PORT_BASE + EMU_PORT_STATE) = fw_state(&fw);
            }
        }
        host_tx();
    }
}
