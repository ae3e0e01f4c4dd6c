/* The software-in-the-loop board (see host_board.h). */
#include "host_board.h"

#include "fw_internal.h"

static void op_motor(void *ctx, int16_t left, int16_t right)
{
    host_board_t *h = (host_board_t *)ctx;
    if (h->motor != NULL)
        h->motor(left, right);
}

static void op_cut(void *ctx)
{
    host_board_t *h = (host_board_t *)ctx;
    if (h->cut != NULL)
        h->cut();
}

static void op_epoch(void *ctx, uint8_t kind)
{
    host_board_t *h = (host_board_t *)ctx;
    if (h->epoch != NULL)
        h->epoch(kind);
}

static void op_pose_reset(void *ctx)
{
    host_board_t *h = (host_board_t *)ctx;
    if (h->pose_reset != NULL)
        h->pose_reset();
}

static bool op_truth(void *ctx, uint32_t time_ms, board_sim_truth_t *out)
{
    host_board_t *h = (host_board_t *)ctx;
    return h->truth != NULL && h->truth(time_ms, out) != 0;
}

uint32_t host_sizeof(void)
{
    return (uint32_t)sizeof(host_board_t);
}

uint32_t host_tx_buffer_max(void)
{
    return FW_TX_BUFFER_MAX;
}

int host_init(host_board_t *h, uint32_t serial_number, uint32_t capabilities,
              const char *board_name, uint32_t tx_buffer_bytes, host_motor_fn motor,
              host_event_fn cut, host_epoch_fn epoch, host_event_fn pose_reset,
              host_truth_fn truth)
{
    if (tx_buffer_bytes > FW_TX_BUFFER_MAX)
        return 0;
    h->motor = motor;
    h->cut = cut;
    h->epoch = epoch;
    h->pose_reset = pose_reset;
    h->truth = truth;
    board_ops_t ops = {h, op_motor, op_cut, op_epoch, op_pose_reset, op_truth};
    fw_config_t cfg = {serial_number, capabilities, board_name, (uint16_t)tx_buffer_bytes};
    fw_init(&h->fw, &cfg, &ops);
    return 1;
}

int host_boot_param(host_board_t *h, uint8_t param_id, int32_t raw)
{
    return fw_boot_param(&h->fw, param_id, raw) ? 1 : 0;
}

int host_set_protocol_minor(host_board_t *h, uint8_t minor)
{
    return fw_set_protocol_minor(&h->fw, minor) ? 1 : 0;
}

void host_period(host_board_t *h, int has_sense, int32_t adc_sum, int32_t enc_left,
                 int32_t enc_right, int16_t meas_left, int16_t meas_right, int32_t temp_code)
{
    if (!has_sense) {
        fw_period(&h->fw, NULL);
        return;
    }
    fw_sense_t s = {adc_sum, enc_left, enc_right, meas_left, meas_right, temp_code};
    fw_period(&h->fw, &s);
}

void host_rx(host_board_t *h, const uint8_t *data, uint32_t n)
{
    fw_rx(&h->fw, data, n);
}

void host_note_uart_overruns(host_board_t *h, uint32_t n)
{
    fw_note_uart_overruns(&h->fw, n);
}

uint32_t host_take_tx(host_board_t *h, uint8_t *out, uint32_t max)
{
    return fw_take_tx(&h->fw, out, max);
}

uint32_t host_tx_pending(const host_board_t *h)
{
    return fw_tx_pending(&h->fw);
}

int host_echo(const host_board_t *h, uint32_t *echo_ms)
{
    return fw_host_echo(&h->fw, echo_ms) ? 1 : 0;
}

uint32_t host_time_ms(const host_board_t *h)
{
    return fw_time_ms(&h->fw);
}

uint32_t host_state(const host_board_t *h)
{
    return fw_state(&h->fw);
}

uint32_t host_flags(const host_board_t *h)
{
    return fw_flags(&h->fw);
}

int32_t host_param_read(const host_board_t *h, uint32_t index)
{
    return index < GP_PARAM_COUNT ? fw_param_read(&h->fw, (int)index) : 0;
}

uint32_t host_failsafe_events(const host_board_t *h)
{
    return h->fw.failsafe_events;
}
