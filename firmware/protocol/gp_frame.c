#include "gp_frame.h"

#include "gp_string.h"

#include "gp_cobs.h"
#include "gp_crc.h"

/* ---- sending ----------------------------------------------------------------------------- */

size_t gp_frame_encode(uint8_t msg_id, uint8_t seq, uint8_t flags, const uint8_t *payload,
                       size_t n, uint8_t *out)
{
    if (n > GP_MAX_PAYLOAD) {
        return 0;
    }
    const uint8_t header[GP_HEADER_SIZE] = {GP_PROTOCOL_MAJOR, msg_id, seq, flags, (uint8_t)n};
    gp_cobs_enc_t e;
    gp_cobs_enc_init(&e, out);
    for (size_t i = 0; i < GP_HEADER_SIZE; i++) {
        gp_cobs_enc_put(&e, header[i]);
    }
    for (size_t i = 0; i < n; i++) {
        gp_cobs_enc_put(&e, payload[i]);
    }
    uint16_t crc = gp_crc16_update(gp_crc16(header, GP_HEADER_SIZE), payload, n);
    gp_cobs_enc_put(&e, (uint8_t)crc);
    gp_cobs_enc_put(&e, (uint8_t)(crc >> 8));
    size_t len = gp_cobs_enc_finish(&e);
    out[len] = 0u; /* the delimiter */
    return len + 1u;
}

size_t gp_frame_encode_msg(uint8_t msg_id, uint8_t seq, uint8_t flags, const void *msg,
                           uint8_t *out)
{
    uint8_t payload[GP_MAX_MSG_SIZE];
    int32_t n = gp_encode_payload(msg_id, msg, payload);
    if (n < 0) {
        return 0;
    }
    if (gp_msg_sim_only(msg_id)) {
        flags = (uint8_t)(flags | GP_FLAG_SIM);
    }
    return gp_frame_encode(msg_id, seq, flags, payload, (size_t)n, out);
}

void gp_encoder_init(gp_encoder_t *e, uint8_t first_seq)
{
    e->seq = first_seq;
    e->frames = 0;
    e->bytes = 0;
}

size_t gp_encoder_encode(gp_encoder_t *e, uint8_t msg_id, uint8_t flags, const void *msg,
                         uint8_t *out)
{
    size_t n = gp_frame_encode_msg(msg_id, e->seq, flags, msg, out);
    if (n != 0u) {
        e->seq = (uint8_t)(e->seq + 1u);
        e->frames++;
        e->bytes += (uint32_t)n;
    }
    return n;
}

/* ---- receiving --------------------------------------------------------------------------- */

const char *gp_outcome_kind(gp_outcome_t o)
{
    switch (o) {
    case GP_FRAME: return "frame";
    case GP_ERR_CRC: return "crc";
    case GP_ERR_FRAMING: return "framing";
    case GP_ERR_LENGTH: return "length";
    case GP_ERR_VERSION: return "version";
    case GP_ERR_UNKNOWN_ID: return "unknown_id";
    case GP_NONE: break;
    }
    return "none";
}

static void start_run(gp_decoder_t *d)
{
    d->run = 0;
    d->len = 0;
    d->block_left = 0;
    d->block_code = 0;
}

void gp_decoder_init(gp_decoder_t *d)
{
    memset(d, 0, sizeof *d);
}

void gp_decoder_reset_sequence(gp_decoder_t *d)
{
    d->has_last_seq = 0;
}

static void fill_header(const gp_decoder_t *d, gp_frame_t *f)
{
    f->version = d->buf[0];
    f->msg_id = d->buf[1];
    f->seq = d->buf[2];
    f->flags = d->buf[3];
    f->length = (uint8_t)(d->len - GP_MIN_RAW);
    f->payload = &d->buf[GP_HEADER_SIZE];
}

/* SPEC section 4 steps 3 to 9 for the run just ended by a delimiter. */
static gp_outcome_t end_run(gp_decoder_t *d, gp_frame_t *frame)
{
    gp_decoder_stats_t *s = &d->stats;
    uint16_t n = d->len;
    if (d->block_left != 0u) { /* step 3: a code byte pointed past the end of the run */
        s->framing_errors++;
        return GP_ERR_FRAMING;
    }
    if (n < GP_MIN_RAW) { /* step 4: runt */
        s->length_errors++;
        return GP_ERR_LENGTH;
    }
    uint16_t crc = (uint16_t)(d->buf[n - 2u] | (uint16_t)(d->buf[n - 1u] << 8));
    if (gp_crc16(d->buf, (size_t)n - 2u) != crc) { /* step 5, before the header is believed */
        s->crc_errors++;
        return GP_ERR_CRC;
    }
    fill_header(d, frame);
    if (d->buf[0] != GP_PROTOCOL_MAJOR) { /* step 6 */
        s->version_errors++;
        return GP_ERR_VERSION;
    }
    if (d->buf[4] != n - GP_MIN_RAW) { /* step 7: truncated or padded */
        s->length_errors++;
        return GP_ERR_LENGTH;
    }
    if (gp_msg_size(d->buf[1]) < 0) { /* step 8 */
        s->unknown_ids++;
        return GP_ERR_UNKNOWN_ID;
    }
    /* Step 9 (zero-fill, truncation) is the generated gp_decode_*()'s. Sequence accounting as
     * SPEC section 3: (b - a - 1) mod 256 missing, 255 meaning a repeat. */
    s->frames++;
    uint8_t seq = d->buf[2];
    if (d->has_last_seq) {
        uint8_t step = (uint8_t)(seq - d->last_seq);
        if (step == 0u) {
            s->seq_repeats++;
        } else {
            s->seq_gaps += (uint32_t)step - 1u;
        }
    }
    d->has_last_seq = 1;
    d->last_seq = seq;
    return GP_FRAME;
}

gp_outcome_t gp_decoder_feed(gp_decoder_t *d, uint8_t byte, gp_frame_t *frame)
{
    d->stats.bytes++;
    if (byte == 0u) {
        gp_outcome_t o = GP_NONE;
        if (d->discarding) {
            d->discarding = 0; /* the end of an oversized run, already reported */
        } else if (d->run != 0u) { /* step 1: an empty run is skipped */
            o = end_run(d, frame);
        }
        start_run(d);
        return o;
    }
    if (d->discarding) {
        return GP_NONE;
    }
    if (d->run == GP_MAX_ENCODED) { /* step 2: the 256th byte without a delimiter */
        d->stats.length_errors++;
        d->discarding = 1;
        start_run(d);
        return GP_ERR_LENGTH;
    }
    d->run++;
    if (d->block_left == 0u) { /* a COBS code byte */
        if (d->run > 1u && d->block_code != 0xFFu) {
            d->buf[d->len++] = 0u; /* the zero the previous block stood for */
        }
        d->block_code = byte;
        d->block_left = (uint8_t)(byte - 1u);
    } else {
        d->buf[d->len++] = byte;
        d->block_left--;
    }
    return GP_NONE;
}

size_t gp_decoder_feed_some(gp_decoder_t *d, const uint8_t *data, size_t n,
                            gp_outcome_t *outcome, gp_frame_t *frame)
{
    for (size_t i = 0; i < n; i++) {
        gp_outcome_t o = gp_decoder_feed(d, data[i], frame);
        if (o != GP_NONE) {
            *outcome = o;
            return i + 1u;
        }
    }
    *outcome = GP_NONE;
    return n;
}

size_t gp_decoder_pending(const gp_decoder_t *d)
{
    return d->discarding ? 0u : d->run;
}
