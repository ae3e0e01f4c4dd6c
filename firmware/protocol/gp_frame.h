/* Frames (SPEC sections 3 and 4): the encoder, and the streaming receiver that follows SPEC
 * section 4 step by step, with the error kinds and counters of protocol.StreamDecoder. */
#ifndef GP_FRAME_H
#define GP_FRAME_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "generated/gp_messages.h"

/* ---- sending ----------------------------------------------------------------------------- */

/* Header + payload + CRC, COBS-stuffed, delimiter appended, into out (room for GP_MAX_WIRE
 * bytes). flags are sent as given. Returns the bytes written, or 0 if n > GP_MAX_PAYLOAD. */
size_t gp_frame_encode(uint8_t msg_id, uint8_t seq, uint8_t flags, const uint8_t *payload,
                       size_t n, uint8_t *out);

/* The whole frame of one message struct (*msg of the type of msg_id), with GP_FLAG_SIM added
 * for simulation-only messages, as protocol.encode_frame() does. 0 for an unknown msg_id. */
size_t gp_frame_encode_msg(uint8_t msg_id, uint8_t seq, uint8_t flags, const void *msg,
                           uint8_t *out);

/* protocol.FrameEncoder: numbers frames +1 each, wrapping at 256, and counts them. */
typedef struct gp_encoder {
    uint8_t seq;    /* the sequence number of the next frame */
    uint32_t frames;
    uint32_t bytes;
} gp_encoder_t;

void gp_encoder_init(gp_encoder_t *e, uint8_t first_seq);
size_t gp_encoder_encode(gp_encoder_t *e, uint8_t msg_id, uint8_t flags, const void *msg,
                         uint8_t *out);

/* ---- receiving --------------------------------------------------------------------------- */

/* What one received byte completed. The error kinds are protocol.errors' `kind`s. */
typedef enum gp_outcome {
    GP_NONE = 0,        /* nothing yet (inside a run, or an empty run) */
    GP_FRAME,           /* a valid frame of a known message: see gp_frame_t */
    GP_ERR_CRC,         /* "crc" */
    GP_ERR_FRAMING,     /* "framing": bad COBS */
    GP_ERR_LENGTH,      /* "length": oversized, runt or length field mismatch */
    GP_ERR_VERSION,     /* "version": CRC-valid, another major version (gp_frame_t filled) */
    GP_ERR_UNKNOWN_ID   /* "unknown_id": CRC-valid, our version, id not in the table */
} gp_outcome_t;

/* The kind string of an outcome ("crc", ...), "frame" or "none". */
const char *gp_outcome_kind(gp_outcome_t o);

/* A received frame. payload points into the decoder and is valid until the next feed. For
 * GP_ERR_VERSION and GP_ERR_UNKNOWN_ID the header fields are filled too (a host sees which
 * version the peer speaks; a HELLO of another version can still be read, SPEC section 5). */
typedef struct gp_frame {
    uint8_t version;
    uint8_t msg_id;
    uint8_t seq;
    uint8_t flags;
    uint8_t length;          /* payload bytes received (may differ from the table's size) */
    const uint8_t *payload;
} gp_frame_t;

/* protocol.DecoderStats. Counters wrap at 2^32 (DEVICE_STATUS counters do). */
typedef struct gp_decoder_stats {
    uint32_t bytes;
    uint32_t frames;
    uint32_t crc_errors;
    uint32_t framing_errors;
    uint32_t length_errors;
    uint32_t unknown_ids;
    uint32_t version_errors;
    uint32_t seq_gaps;       /* frames missing by sequence number (SPEC section 3) */
    uint32_t seq_repeats;    /* frames that repeated the previous sequence number */
} gp_decoder_stats_t;

/* The receiver. COBS is decoded as the bytes arrive, so buf holds decoded bytes only: at most
 * 254 for a run of at most 255 (SPEC section 4 step 2: never more than 255 bytes held). */
typedef struct gp_decoder {
    uint8_t buf[GP_MAX_ENCODED];
    uint16_t run;          /* encoded bytes of the current run so far */
    uint16_t len;          /* decoded bytes in buf */
    uint8_t block_left;    /* data bytes still due in the current COBS block */
    uint8_t block_code;    /* the current block's code byte */
    uint8_t discarding;    /* an oversized run was reported: skip to the next delimiter */
    uint8_t has_last_seq;
    uint8_t last_seq;
    gp_decoder_stats_t stats;
} gp_decoder_t;

void gp_decoder_init(gp_decoder_t *d);
/* Forget the last sequence number (a new session, or a peer that rebooted). */
void gp_decoder_reset_sequence(gp_decoder_t *d);
/* Feed one byte; *frame is filled for GP_FRAME, GP_ERR_VERSION and GP_ERR_UNKNOWN_ID. */
gp_outcome_t gp_decoder_feed(gp_decoder_t *d, uint8_t byte, gp_frame_t *frame);
/* Feed bytes until one gives an outcome other than GP_NONE or all n are used; returns the
 * bytes consumed and sets *outcome (GP_NONE if the bytes ran out first). */
size_t gp_decoder_feed_some(gp_decoder_t *d, const uint8_t *data, size_t n,
                            gp_outcome_t *outcome, gp_frame_t *frame);
/* Bytes of the current run held while waiting for a delimiter (encoded count, <= 255). */
size_t gp_decoder_pending(const gp_decoder_t *d);

#endif /* GP_FRAME_H */
