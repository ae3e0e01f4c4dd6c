/* The C vector test: every entry of protocol/vectors.json (compiled in as
 * tests/generated/gp_vectors.c) against the C protocol library. Encode vectors must give exactly
 * `wire`; every vector must decode to exactly `expect` and show the listed `stats`, whether the
 * bytes arrive at once, one at a time or in pieces. Prints one line per failure, named by
 * vector, and exits 1 if there was any. */
#include <stdio.h>
#include <string.h>

#include "../protocol/gp_crc.h"
#include "../protocol/gp_frame.h"
#include "vectors.h"

static int failures;

static void fail(const gp_vector_t *v, const char *how, const char *what)
{
    printf("FAIL %s [%s]: %s\n", v->name, how, what);
    failures++;
}

static int64_t field_value(const gp_field_desc_t *f, const void *msg)
{
    const uint8_t *p = (const uint8_t *)msg + f->offset;
    switch (f->kind) {
    case GP_FIELD_U8: { uint8_t x; memcpy(&x, p, sizeof x); return x; }
    case GP_FIELD_I8: { int8_t x; memcpy(&x, p, sizeof x); return x; }
    case GP_FIELD_U16: { uint16_t x; memcpy(&x, p, sizeof x); return x; }
    case GP_FIELD_I16: { int16_t x; memcpy(&x, p, sizeof x); return x; }
    case GP_FIELD_U32: { uint32_t x; memcpy(&x, p, sizeof x); return x; }
    case GP_FIELD_I32: { int32_t x; memcpy(&x, p, sizeof x); return x; }
    default: return 0;
    }
}

/* Field by field, so that a difference names the field (and padding bytes never matter). */
static void compare_fields(const gp_vector_t *v, const char *how, uint8_t msg_id,
                           const void *got, const void *want)
{
    const gp_msg_desc_t *d = gp_msg_desc(msg_id);
    char line[160];
    for (uint8_t i = 0; i < d->field_count; i++) {
        const gp_field_desc_t *f = &d->fields[i];
        if (f->kind == GP_FIELD_TEXT) {
            if (memcmp((const uint8_t *)got + f->offset, (const uint8_t *)want + f->offset,
                       f->size) != 0) {
                snprintf(line, sizeof line, "%s.%s: text differs", d->name, f->name);
                fail(v, how, line);
            }
            continue;
        }
        int64_t a = field_value(f, got), b = field_value(f, want);
        if (a != b) {
            snprintf(line, sizeof line, "%s.%s = %lld, expected %lld", d->name, f->name,
                     (long long)a, (long long)b);
            fail(v, how, line);
        }
    }
}

static uint32_t stat_value(const gp_decoder_stats_t *s, const char *name, int *found)
{
    static const struct { const char *name; size_t offset; } keys[] = {
        {"bytes", offsetof(gp_decoder_stats_t, bytes)},
        {"frames", offsetof(gp_decoder_stats_t, frames)},
        {"crc_errors", offsetof(gp_decoder_stats_t, crc_errors)},
        {"framing_errors", offsetof(gp_decoder_stats_t, framing_errors)},
        {"length_errors", offsetof(gp_decoder_stats_t, length_errors)},
        {"unknown_ids", offsetof(gp_decoder_stats_t, unknown_ids)},
        {"version_errors", offsetof(gp_decoder_stats_t, version_errors)},
        {"seq_gaps", offsetof(gp_decoder_stats_t, seq_gaps)},
        {"seq_repeats", offsetof(gp_decoder_stats_t, seq_repeats)},
    };
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        if (strcmp(keys[i].name, name) == 0) {
            uint32_t x;
            memcpy(&x, (const uint8_t *)s + keys[i].offset, sizeof x);
            *found = 1;
            return x;
        }
    }
    *found = 0;
    return 0;
}

/* Feed the vector's wire in pieces of `piece` bytes (0: all at once) and check the outcomes. */
static void check_decode(const gp_vector_t *v, size_t piece, const char *how)
{
    gp_decoder_t dec;
    gp_decoder_init(&dec);
    size_t seen = 0, at = 0;
    char line[160];
    while (at < v->wire_len) {
        size_t chunk = piece == 0u ? v->wire_len - at : piece;
        if (chunk > v->wire_len - at) {
            chunk = v->wire_len - at;
        }
        const uint8_t *p = v->wire + at;
        size_t left = chunk;
        while (left > 0u) {
            gp_outcome_t o;
            gp_frame_t fr;
            size_t used = gp_decoder_feed_some(&dec, p, left, &o, &fr);
            p += used;
            left -= used;
            if (o == GP_NONE) {
                continue;
            }
            if (seen >= v->expect_count) {
                snprintf(line, sizeof line, "unexpected outcome %s after the expected %zu",
                         gp_outcome_kind(o), v->expect_count);
                fail(v, how, line);
                seen++;
                continue;
            }
            const gp_vec_outcome_t *want = &v->expect[seen++];
            if (o != want->kind) {
                snprintf(line, sizeof line, "outcome %zu is %s, expected %s", seen - 1u,
                         gp_outcome_kind(o), gp_outcome_kind(want->kind));
                fail(v, how, line);
                continue;
            }
            if (o != GP_FRAME) {
                continue;
            }
            if (fr.msg_id != want->msg_id || fr.seq != want->seq || fr.flags != want->flags) {
                snprintf(line, sizeof line, "header id 0x%02X seq %u flags %u, expected 0x%02X "
                         "seq %u flags %u", fr.msg_id, fr.seq, fr.flags, want->msg_id,
                         want->seq, want->flags);
                fail(v, how, line);
                continue;
            }
            gp_message_t msg;
            memset(&msg, 0xA5, sizeof msg); /* decode must set every field */
            if (!gp_decode_payload(fr.msg_id, fr.payload, fr.length, &msg)) {
                fail(v, how, "decode_payload refused a known id");
                continue;
            }
            compare_fields(v, how, fr.msg_id, &msg, &want->msg);
        }
        at += chunk;
    }
    if (seen < v->expect_count) {
        snprintf(line, sizeof line, "%zu outcomes, expected %zu", seen, v->expect_count);
        fail(v, how, line);
    }
    for (size_t i = 0; i < v->stat_count; i++) {
        int found;
        uint32_t got = stat_value(&dec.stats, v->stats[i].name, &found);
        if (!found) {
            snprintf(line, sizeof line, "no counter %s", v->stats[i].name);
            fail(v, how, line);
        } else if (got != v->stats[i].value) {
            snprintf(line, sizeof line, "stats.%s = %lu, expected %lu", v->stats[i].name,
                     (unsigned long)got, (unsigned long)v->stats[i].value);
            fail(v, how, line);
        }
    }
    if (dec.stats.bytes != v->wire_len) {
        fail(v, how, "stats.bytes is not the number of bytes fed");
    }
    if (gp_decoder_pending(&dec) > GP_MAX_ENCODED) {
        fail(v, how, "more than 255 bytes held");
    }
}

static void check_encode(const gp_vector_t *v)
{
    uint8_t out[GP_MAX_WIRE + 1];
    memset(out, 0xEE, sizeof out);
    size_t n = gp_frame_encode_msg(v->msg_id, v->seq, v->flags, &v->fields, out);
    if (n != v->wire_len || memcmp(out, v->wire, n) != 0) {
        char line[160];
        size_t at = 0;
        while (at < n && at < v->wire_len && out[at] == v->wire[at]) {
            at++;
        }
        snprintf(line, sizeof line, "encoded %zu bytes, expected %zu; first difference at "
                 "byte %zu", n, v->wire_len, at);
        fail(v, "encode", line);
    }
    if (out[GP_MAX_WIRE] != 0xEEu) {
        fail(v, "encode", "wrote past GP_MAX_WIRE bytes");
    }
    int64_t limit;
    (void)gp_validate(v->msg_id, &v->fields, &limit); /* must not trip a sanitizer */
}

int main(void)
{
    static const uint8_t check[] = "123456789";
    if (gp_crc16(check, 9) != 0x29B1u) {
        printf("FAIL crc_check: CRC of \"123456789\" is 0x%04X, expected 0x29B1\n",
               gp_crc16(check, 9));
        failures++;
    }
    if (gp_vectors_schema_hash != GP_SCHEMA_HASH) {
        printf("FAIL schema_hash: vectors 0x%08lX, library 0x%08lX (regenerate)\n",
               (unsigned long)gp_vectors_schema_hash, (unsigned long)GP_SCHEMA_HASH);
        failures++;
    }
    static const size_t pieces[] = {1, 2, 3, 7, 64};
    for (size_t i = 0; i < gp_vector_count; i++) {
        const gp_vector_t *v = &gp_vectors[i];
        if (v->is_encode) {
            check_encode(v);
        }
        check_decode(v, 0, "at once");
        for (size_t k = 0; k < sizeof pieces / sizeof pieces[0]; k++) {
            char how[32];
            snprintf(how, sizeof how, pieces[k] == 1u ? "byte by byte" : "pieces of %zu",
                     pieces[k]);
            check_decode(v, pieces[k], how);
        }
    }
    printf("%zu vectors, %d failures\n", gp_vector_count, failures);
    return failures == 0 ? 0 : 1;
}
