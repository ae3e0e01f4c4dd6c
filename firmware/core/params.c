/* The parameter store on the generated parameter table (model: parameters.py). Raw values
 * by table index; pid_a, pid_b, pid_c are derived on read from kp, ti and td (eq. 10). */
#include "fw_internal.h"

#define SERVO_RATE_HZ 100

int fw_param_index_of_id(uint8_t param_id)
{
    for (int i = 0; i < (int)GP_PARAM_COUNT; i++)
        if (gp_params[i].id == param_id)
            return i;
    return -1;
}

uint32_t fw_telemetry_divisor(int32_t rate_hz)
{
    if (rate_hz <= 0)
        return 0;
    int32_t k = (2 * SERVO_RATE_HZ + rate_hz) / (2 * rate_hz);
    return k < 1 ? 1u : (uint32_t)k;
}

/* the rate actually produced for a requested rate, rounded to whole Hz (0: off) */
static int32_t rate_in_force(int32_t rate_hz)
{
    uint32_t k = fw_telemetry_divisor(rate_hz);
    return k == 0 ? 0 : (int32_t)((2u * SERVO_RATE_HZ + k) / (2u * k));
}

void fw_params_defaults(fw_t *fw)
{
    for (int i = 0; i < (int)GP_PARAM_COUNT; i++)
        fw->params[i] = gp_params[i].read_only ? 0 : gp_params[i].default_value;
}

int32_t fw_param_store(fw_t *fw, int index, int32_t raw)
{
    int32_t v = index == (int)GP_PARAM_IDX_TELEMETRY_RATE ? rate_in_force(raw) : raw;
    fw->params[index] = v;
    return v;
}

int32_t fw_param_read(const fw_t *fw, int index)
{
    if (!gp_params[index].read_only)
        return fw->params[index];
    int64_t g[3];
    pid_gains_q16(fw_param(fw, GP_PARAM_IDX_KP), fw_param(fw, GP_PARAM_IDX_TI),
                  fw_param(fw, GP_PARAM_IDX_TD), g);
    int which = index == (int)GP_PARAM_IDX_PID_A ? 0 : index == (int)GP_PARAM_IDX_PID_B ? 1 : 2;
    return pid_gain_q16_to_raw(g[which]);
}

bool fw_param_live_tunable(int index)
{
    return fw_param_feeds_pid(index) || index == (int)GP_PARAM_IDX_TELEMETRY_RATE;
}
