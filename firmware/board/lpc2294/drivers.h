/* The LPC2294 board's drivers (each in its own .c file). */
#ifndef LPC2294_DRIVERS_H
#define LPC2294_DRIVERS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* clock.c: PLL to 60 MHz from the 12 MHz crystal, MAM, VPB divider, pin functions. */
void clock_init(void);
void pins_init(void);
/* Sleep until the next interrupt (PCON idle mode: the core stops, peripherals run). */
void cpu_idle(void);
void irq_enable(void);

/* uart.c: 16550-style UARTs, polled (FIFOs of 16 bytes are drained every 100 us tick, and
 * fill in 1.39 ms at 115200 baud: polling cannot overrun them). */
void uart_init(uint32_t base, uint32_t baud);
/* Move up to max bytes from the RX FIFO into buf; returns the count. Counts overruns seen in
 * the line status into *overruns. */
size_t uart_read(uint32_t base, uint8_t *buf, size_t max, uint32_t *overruns);
/* Bytes the TX FIFO can take now: 16 when it is empty (LSR.THRE), else 0 (the 16550 shows
 * no fill level). */
size_t uart_tx_room(uint32_t base);
void uart_write(uint32_t base, const uint8_t *buf, size_t n);

/* ads1256.c: the ADC on SPI0 in continuous-read mode. */
void ads1256_init(void);
/* One conversion: wait for /DRDY (bounded), clock 24 bits. Returns the sign-extended code;
 * *fresh false if /DRDY never fell (the previous code is returned again). */
int32_t ads1256_read(bool *fresh);
/* /DRDY low now (no waiting). */
bool ads1256_ready(void);
/* The TEMP reading in three steps, each in its own tick: right after a rate read, stop the
 * continuous read and switch to AIN2 (TEMP); when /DRDY falls, switch back to AIN0 and,
 * with read true, return the TEMP conversion; when /DRDY falls again, resume the continuous
 * read with the rate's first conversion (*fresh false, and the previous code, if /DRDY did
 * not fall within the bounded wait). */
void ads1256_temp_start(void);
int32_t ads1256_temp_finish(bool read);
int32_t ads1256_resume(bool *fresh);

/* timer.c: Timer0 match every 100 us, interrupt through the VIC. */
typedef void (*tick_handler_t)(void);
void tick_start(tick_handler_t handler);

/* motor.c: the motor controller on UART1 (frame formats in motor.c). */
typedef struct motor_status {
    int32_t enc_left;
    int32_t enc_right;
    int16_t speed_left_mm_s;
    int16_t speed_right_mm_s;
    uint32_t frames;      /* status frames received */
    uint32_t bad_frames;  /* checksum or format errors */
} motor_status_t;

void motor_init(void);
void motor_set(int16_t left_mm_s, int16_t right_mm_s);
void motor_cut(void);
/* Parse what UART1 received; the latest status is in *st. */
void motor_poll(motor_status_t *st);

/* main.c: the stack guard between .bss and the stacks is intact (link.ld, startup.S). */
bool board_stack_ok(void);

#endif /* LPC2294_DRIVERS_H */
