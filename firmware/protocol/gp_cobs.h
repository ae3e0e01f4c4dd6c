/* COBS (Cheshire & Baker 1999), byte for byte as the Python `cobs` package (the reference):
 * a block of 254 non-zero bytes ends with code 0xFF and no implied zero, and an input that
 * ends exactly after such a block gets no final code byte. */
#ifndef GP_COBS_H
#define GP_COBS_H

#include <stddef.h>
#include <stdint.h>

/* The most bytes gp_cobs_encode() writes for n input bytes. */
#define GP_COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)

/* An encoder fed one byte at a time into a caller's buffer (no copy of the input needed). */
typedef struct gp_cobs_enc {
    uint8_t *out;
    size_t len;       /* bytes written to out so far, the open block's code byte included */
    size_t code_at;   /* index in out of the open block's code byte */
    uint8_t code;     /* the open block's code: 1 + its data bytes */
    uint8_t open;     /* 0 right after a 0xFF block: the next block is opened lazily */
} gp_cobs_enc_t;

void gp_cobs_enc_init(gp_cobs_enc_t *e, uint8_t *out);
void gp_cobs_enc_put(gp_cobs_enc_t *e, uint8_t byte);
/* Close the encoding; returns its length (no delimiter). */
size_t gp_cobs_enc_finish(gp_cobs_enc_t *e);

/* Encode n bytes into out (room for GP_COBS_MAX_ENCODED(n)); returns the length written. */
size_t gp_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);

/* Decode n bytes (no delimiter, no zero byte) into out (room for n bytes; out may equal in).
 * Returns the decoded length, or -1 if the input is not valid COBS (a code byte pointing past
 * the end, or a zero byte). */
int32_t gp_cobs_decode(const uint8_t *in, size_t n, uint8_t *out);

#endif /* GP_COBS_H */
