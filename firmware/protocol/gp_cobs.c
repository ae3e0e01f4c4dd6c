#include "gp_cobs.h"

void gp_cobs_enc_init(gp_cobs_enc_t *e, uint8_t *out)
{
    e->out = out;
    e->code_at = 0;
    e->len = 1; /* room for the first block's code byte */
    e->code = 1;
    e->open = 1;
}

void gp_cobs_enc_put(gp_cobs_enc_t *e, uint8_t byte)
{
    if (!e->open) { /* the previous block was a full 0xFF one */
        e->code_at = e->len++;
        e->code = 1;
        e->open = 1;
    }
    if (byte == 0u) {
        e->out[e->code_at] = e->code;
        e->code_at = e->len++;
        e->code = 1;
        return;
    }
    e->out[e->len++] = byte;
    e->code++;
    if (e->code == 0xFFu) {
        e->out[e->code_at] = 0xFFu;
        e->open = 0;
    }
}

size_t gp_cobs_enc_finish(gp_cobs_enc_t *e)
{
    if (e->open) {
        e->out[e->code_at] = e->code;
    }
    return e->len;
}

size_t gp_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    gp_cobs_enc_t e;
    gp_cobs_enc_init(&e, out);
    for (size_t i = 0; i < n; i++) {
        gp_cobs_enc_put(&e, in[i]);
    }
    return gp_cobs_enc_finish(&e);
}

int32_t gp_cobs_decode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t r = 0, w = 0;
    while (r < n) {
        uint8_t code = in[r++];
        if (code == 0u) {
            return -1;
        }
        size_t end = r + (size_t)code - 1u;
        if (end > n) {
            return -1; /* the code points past the end of the run */
        }
        while (r < end) {
            uint8_t b = in[r++];
            if (b == 0u) {
                return -1;
            }
            out[w++] = b;
        }
        if (r < n && code != 0xFFu) {
            out[w++] = 0u;
        }
    }
    return (int32_t)w;
}
