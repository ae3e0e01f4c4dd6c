/* Fuzz harness of the C protocol library (host only; built under UBSan and ASan).
 *
 *   fuzz_harness check       stdin: inputs, each a u32 LE length and its bytes. For each, the
 *                            checks below, then a result record on stdout for the Python
 *                            cross-check (protocol/cfuzz.py reads it).
 *   fuzz_harness gen SEED N [DUMP]
 *                            stdin: the corpus (protocol.fuzz.seed_frames(), same framing).
 *                            Generates N inputs with protocol/fuzz.py's mutate(), ported bit
 *                            for bit (Python's MT19937 and its random() / randrange() /
 *                            randbytes() included), checks each, prints a JSON summary. With
 *                            DUMP, the first DUMP inputs go to stdout as records first (the
 *                            test that the port generates exactly Python's inputs).
 *
 * The checks of every input (any failure aborts, after the input is saved): the decoder fed at
 * once, at a data-derived cut and byte by byte gives the same outcomes and counters; it never
 * holds more than 255 bytes; every decoded frame re-encodes to a frame that decodes to the same
 * message; validation runs on it; COBS round-trips the raw input. A sanitizer error, a crash or
 * a failed check saves the input to $GP_FUZZ_CRASH_FILE when that is set.
 * $GP_FUZZ_SELFTEST_CRASH_AT=K makes `gen` raise SIGSEGV on input K: the test of that path.
 */
#define _POSIX_C_SOURCE 200809L

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../protocol/gp_cobs.h"
#include "../protocol/gp_crc.h"
#include "../protocol/gp_frame.h"

#define MAX_INPUT 65536u
#define MAX_OUTCOMES MAX_INPUT

/* ---- the input being checked, saved when the process dies ------------------------------- */

static uint8_t current[MAX_INPUT];
static size_t current_len;
static const char *crash_file;

static void save_current(void)
{
    if (crash_file == NULL) {
        return;
    }
    int fd = open(crash_file, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
        size_t done = 0;
        while (done < current_len) {
            ssize_t w = write(fd, current + done, current_len - done);
            if (w <= 0) {
                break;
            }
            done += (size_t)w;
        }
        close(fd);
    }
}

static void on_signal(int sig)
{
    save_current(); /* open/write/close are async-signal-safe */
    signal(sig, SIG_DFL);
    raise(sig);
}

static void fail(const char *what)
{
    fprintf(stderr, "fuzz_harness: check failed: %s (input of %zu bytes)\n", what, current_len);
    save_current();
    abort();
}

/* ---- decoding an input ------------------------------------------------------------------ */

typedef struct outcome {
    uint8_t kind;
    uint8_t msg_id;
    uint8_t seq;
    uint8_t flags;
    uint8_t canon[GP_MAX_MSG_SIZE]; /* the frame's message, decoded and re-encoded */
} outcome_t;

typedef struct result {
    size_t count;
    outcome_t items[MAX_OUTCOMES];
    gp_decoder_stats_t stats;
} result_t;

static result_t whole, split, bytewise;

static void record(result_t *r, gp_outcome_t o, const gp_frame_t *f)
{
    if (r->count >= MAX_OUTCOMES) {
        fail("more outcomes than input bytes");
    }
    outcome_t *it = &r->items[r->count++];
    memset(it, 0, sizeof *it);
    it->kind = (uint8_t)o;
    if (o != GP_FRAME) {
        return;
    }
    it->msg_id = f->msg_id;
    it->seq = f->seq;
    it->flags = f->flags;
    gp_message_t msg;
    memset(&msg, 0x5A, sizeof msg);
    if (!gp_decode_payload(f->msg_id, f->payload, f->length, &msg)) {
        fail("a frame of an id the table does not know");
    }
    int64_t limit = 0;
    (void)gp_validate(f->msg_id, &msg, &limit);
    if (gp_encode_payload(f->msg_id, &msg, it->canon) != gp_msg_size(f->msg_id)) {
        fail("encode_payload size");
    }
}

static void check_pending(const gp_decoder_t *d)
{
    if (gp_decoder_pending(d) > GP_MAX_ENCODED || d->len > GP_MAX_ENCODED) {
        fail("decoder holds more than 255 bytes");
    }
}

/* Feed data[0..n) in two pieces cut at `cut` (n: at once) through gp_decoder_feed_some(). */
static void decode_pieces(result_t *r, const uint8_t *data, size_t n, size_t cut)
{
    gp_decoder_t d;
    gp_decoder_init(&d);
    r->count = 0;
    size_t bounds[2] = {cut, n};
    size_t at = 0;
    for (int k = 0; k < 2; k++) {
        while (at < bounds[k]) {
            gp_outcome_t o;
            gp_frame_t f;
            at += gp_decoder_feed_some(&d, data + at, bounds[k] - at, &o, &f);
            check_pending(&d);
            if (o != GP_NONE) {
                record(r, o, &f);
            }
        }
    }
    r->stats = d.stats;
}

static void decode_bytewise(result_t *r, const uint8_t *data, size_t n)
{
    gp_decoder_t d;
    gp_decoder_init(&d);
    r->count = 0;
    for (size_t i = 0; i < n; i++) {
        gp_frame_t f;
        gp_outcome_t o = gp_decoder_feed(&d, data[i], &f);
        check_pending(&d);
        if (o != GP_NONE) {
            record(r, o, &f);
        }
    }
    r->stats = d.stats;
}

static int same(const result_t *a, const result_t *b)
{
    if (a->count != b->count || memcmp(&a->stats, &b->stats, sizeof a->stats) != 0) {
        return 0;
    }
    for (size_t i = 0; i < a->count; i++) {
        if (memcmp(&a->items[i], &b->items[i], sizeof a->items[i]) != 0) {
            return 0;
        }
    }
    return 1;
}

/* Every decoded frame, re-encoded, decodes to the same message. */
static void check_reencode(const result_t *r)
{
    for (size_t i = 0; i < r->count; i++) {
        const outcome_t *it = &r->items[i];
        if (it->kind != GP_FRAME) {
            continue;
        }
        int32_t size = gp_msg_size(it->msg_id);
        uint8_t wire[GP_MAX_WIRE + 1];
        wire[GP_MAX_WIRE] = 0xEEu;
        size_t n = gp_frame_encode(it->msg_id, it->seq, it->flags, it->canon, (size_t)size, wire);
        if (n == 0u || n > GP_MAX_WIRE || wire[GP_MAX_WIRE] != 0xEEu) {
            fail("re-encoded frame size");
        }
        gp_decoder_t d;
        gp_decoder_init(&d);
        size_t got = 0;
        for (size_t k = 0; k < n; k++) {
            gp_frame_t f;
            gp_outcome_t o = gp_decoder_feed(&d, wire[k], &f);
            if (o == GP_NONE) {
                continue;
            }
            uint8_t canon[GP_MAX_MSG_SIZE];
            gp_message_t msg;
            if (o != GP_FRAME || !gp_decode_payload(f.msg_id, f.payload, f.length, &msg) ||
                f.msg_id != it->msg_id) {
                fail("re-encoded frame does not decode");
            }
            (void)gp_encode_payload(f.msg_id, &msg, canon);
            if (memcmp(canon, it->canon, (size_t)size) != 0) {
                fail("re-encoded frame decodes to another message");
            }
            got++;
        }
        if (got != 1u) {
            fail("re-encoded frame is not one frame");
        }
    }
}

static uint8_t cobs_buf[GP_COBS_MAX_ENCODED(MAX_INPUT)];
static uint8_t cobs_back[GP_COBS_MAX_ENCODED(MAX_INPUT)];

static void check_input(const uint8_t *data, size_t n)
{
    size_t cut = n != 0u ? data[0] % (n + 1u) : 0u; /* as protocol/fuzz.py cuts */
    decode_pieces(&whole, data, n, n);
    decode_pieces(&split, data, n, cut);
    decode_bytewise(&bytewise, data, n);
    if (!same(&whole, &split) || !same(&whole, &bytewise)) {
        fail("chunked decode differs from whole decode");
    }
    if (whole.stats.bytes != (uint32_t)n) {
        fail("stats.bytes");
    }
    check_reencode(&whole);
    size_t e = gp_cobs_encode(data, n, cobs_buf);
    if (e > GP_COBS_MAX_ENCODED(n) || memchr(cobs_buf, 0, e) != NULL) {
        fail("COBS encoding holds a zero or is too long");
    }
    int32_t back = gp_cobs_decode(cobs_buf, e, cobs_back);
    if (back != (int32_t)n || memcmp(cobs_back, data, n) != 0) {
        fail("COBS does not round-trip");
    }
}

/* ---- I/O -------------------------------------------------------------------------------- */

static int read_record(FILE *in, uint8_t *buf, size_t *n)
{
    uint8_t h[4];
    if (fread(h, 1, 4, in) != 4u) {
        return 0;
    }
    uint32_t len = (uint32_t)h[0] | ((uint32_t)h[1] << 8) | ((uint32_t)h[2] << 16) |
                   ((uint32_t)h[3] << 24);
    if (len > MAX_INPUT) {
        fprintf(stderr, "fuzz_harness: input of %lu bytes > %u\n", (unsigned long)len,
                MAX_INPUT);
        exit(2);
    }
    if (fread(buf, 1, len, in) != len) {
        fprintf(stderr, "fuzz_harness: truncated input record\n");
        exit(2);
    }
    *n = len;
    return 1;
}

static void put_u32(FILE *out, uint32_t v)
{
    uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    fwrite(b, 1, 4, out);
}

/* The result of one input, for protocol/cfuzz.py: u32 outcome count; per outcome u8 kind
 * (gp_outcome_t) and for frames u8 msg_id, seq, flags and the table-size canonical payload;
 * the nine counters as u32; the COBS encoding of the input (u32 length, bytes); the COBS
 * decoding of the input as if it were one run (i32 length or -1, bytes). */
static void write_result(FILE *out, const uint8_t *data, size_t n)
{
    put_u32(out, (uint32_t)whole.count);
    for (size_t i = 0; i < whole.count; i++) {
        const outcome_t *it = &whole.items[i];
        fputc(it->kind, out);
        if (it->kind == GP_FRAME) {
            uint8_t h[3] = {it->msg_id, it->seq, it->flags};
            fwrite(h, 1, 3, out);
            fwrite(it->canon, 1, (size_t)gp_msg_size(it->msg_id), out);
        }
    }
    const gp_decoder_stats_t *s = &whole.stats;
    const uint32_t counters[9] = {s->bytes, s->frames, s->crc_errors, s->framing_errors,
                                  s->length_errors, s->unknown_ids, s->version_errors,
                                  s->seq_gaps, s->seq_repeats};
    for (int i = 0; i < 9; i++) {
        put_u32(out, counters[i]);
    }
    size_t e = gp_cobs_encode(data, n, cobs_buf);
    put_u32(out, (uint32_t)e);
    fwrite(cobs_buf, 1, e, out);
    int32_t d = gp_cobs_decode(data, n, cobs_back);
    put_u32(out, (uint32_t)d);
    if (d > 0) {
        fwrite(cobs_back, 1, (size_t)d, out);
    }
}

/* ---- Python's random.Random (CPython 3.x, Modules/_randommodule.c), bit for bit --------- */

#define MT_N 624
#define MT_M 397

typedef struct pyrandom {
    uint32_t mt[MT_N];
    int index;
} pyrandom_t;

static void mt_init(pyrandom_t *r, uint32_t s)
{
    r->mt[0] = s;
    for (uint32_t i = 1; i < MT_N; i++) {
        r->mt[i] = 1812433253u * (r->mt[i - 1] ^ (r->mt[i - 1] >> 30)) + i;
    }
    r->index = MT_N;
}

/* random.Random(seed) for a non-negative int seed: init_by_array with its 32-bit words. */
static void py_seed(pyrandom_t *r, uint64_t seed)
{
    uint32_t key[2] = {(uint32_t)seed, (uint32_t)(seed >> 32)};
    uint32_t klen = key[1] != 0u ? 2u : 1u;
    mt_init(r, 19650218u);
    uint32_t i = 1, j = 0;
    for (uint32_t k = MT_N > klen ? MT_N : klen; k != 0u; k--) {
        r->mt[i] = (r->mt[i] ^ ((r->mt[i - 1] ^ (r->mt[i - 1] >> 30)) * 1664525u)) + key[j] + j;
        i++;
        j++;
        if (i >= MT_N) {
            r->mt[0] = r->mt[MT_N - 1];
            i = 1;
        }
        if (j >= klen) {
            j = 0;
        }
    }
    for (uint32_t k = MT_N - 1; k != 0u; k--) {
        r->mt[i] = (r->mt[i] ^ ((r->mt[i - 1] ^ (r->mt[i - 1] >> 30)) * 1566083941u)) - i;
        i++;
        if (i >= MT_N) {
            r->mt[0] = r->mt[MT_N - 1];
            i = 1;
        }
    }
    r->mt[0] = 0x80000000u;
    r->index = MT_N;
}

static uint32_t mt_next(pyrandom_t *r)
{
    static const uint32_t mag01[2] = {0x0u, 0x9908b0dfu};
    if (r->index >= MT_N) {
        int kk;
        uint32_t y;
        for (kk = 0; kk < MT_N - MT_M; kk++) {
            y = (r->mt[kk] & 0x80000000u) | (r->mt[kk + 1] & 0x7fffffffu);
            r->mt[kk] = r->mt[kk + MT_M] ^ (y >> 1) ^ mag01[y & 1u];
        }
        for (; kk < MT_N - 1; kk++) {
            y = (r->mt[kk] & 0x80000000u) | (r->mt[kk + 1] & 0x7fffffffu);
            r->mt[kk] = r->mt[kk + (MT_M - MT_N)] ^ (y >> 1) ^ mag01[y & 1u];
        }
        y = (r->mt[MT_N - 1] & 0x80000000u) | (r->mt[0] & 0x7fffffffu);
        r->mt[MT_N - 1] = r->mt[MT_M - 1] ^ (y >> 1) ^ mag01[y & 1u];
        r->index = 0;
    }
    uint32_t y = r->mt[r->index++];
    y ^= (y >> 11);
    y ^= (y << 7) & 0x9d2c5680u;
    y ^= (y << 15) & 0xefc60000u;
    y ^= (y >> 18);
    return y;
}

/* random.random(): 53 bits. (Floats in this host-only harness are fine.) */
static double py_random(pyrandom_t *r)
{
    uint32_t a = mt_next(r) >> 5, b = mt_next(r) >> 6;
    return ((double)a * 67108864.0 + (double)b) * (1.0 / 9007199254740992.0);
}

/* getrandbits(k) for 0 < k <= 32. */
static uint32_t py_getrandbits(pyrandom_t *r, unsigned k)
{
    return mt_next(r) >> (32u - k);
}

/* _randbelow_with_getrandbits(n), n > 0: randrange(n), choice(), randint() are built on it. */
static uint32_t py_randbelow(pyrandom_t *r, uint32_t n)
{
    unsigned k = 0;
    while (k < 32u && (n >> k) != 0u) {
        k++;
    }
    uint32_t v = py_getrandbits(r, k);
    while (v >= n) {
        v = py_getrandbits(r, k);
    }
    return v;
}

static uint32_t py_randint(pyrandom_t *r, uint32_t a, uint32_t b)
{
    return a + py_randbelow(r, b - a + 1u);
}

/* randbytes(n) = getrandbits(8n).to_bytes(n, "little"): 32-bit words, least significant
 * first, the last one shifted right to the bits that remain. */
static void py_randbytes(pyrandom_t *r, uint8_t *out, size_t n)
{
    size_t bits = n * 8u;
    while (bits > 0u) {
        uint32_t w = mt_next(r);
        size_t take = bits < 32u ? bits : 32u;
        if (take < 32u) {
            w >>= 32u - take;
        }
        for (size_t i = 0; i < take / 8u; i++) {
            *out++ = (uint8_t)(w >> (8u * i));
        }
        bits -= take;
    }
}

/* ---- protocol/fuzz.py's mutate(), statement for statement ------------------------------- */

#define MAX_CORPUS 1024u

typedef struct corpus {
    size_t count;
    uint8_t *frames[MAX_CORPUS];
    size_t lens[MAX_CORPUS];
} corpus_t;

/* seal(body[:252]): CRC appended, COBS-stuffed, delimiter added (protocol/fuzz.py refit()). */
static size_t refit(const uint8_t *body, size_t n, uint8_t *out)
{
    if (n > 252u) {
        n = 252u;
    }
    uint8_t raw[254];
    memcpy(raw, body, n);
    uint16_t crc = gp_crc16(raw, n);
    raw[n] = (uint8_t)crc;
    raw[n + 1u] = (uint8_t)(crc >> 8);
    size_t e = gp_cobs_encode(raw, n + 2u, out);
    out[e] = 0u;
    return e + 1u;
}

static size_t mutate(pyrandom_t *r, const corpus_t *c, uint8_t *out)
{
    double choice = py_random(r);
    if (choice < 0.2) {
        size_t n = py_randint(r, 0, 600);
        py_randbytes(r, out, n);
        return n;
    }
    uint32_t pick = py_randbelow(r, (uint32_t)c->count);
    uint8_t frame[1024];
    int32_t dn = gp_cobs_decode(c->frames[pick], c->lens[pick] - 1u, frame);
    if (dn < 0) {
        fail("corpus frame is not COBS");
    }
    size_t len = (size_t)dn;
    uint32_t ops = py_randint(r, 1, 6);
    for (uint32_t k = 0; k < ops; k++) {
        double op = py_random(r);
        if (op < 0.4 && len != 0u) {
            uint32_t at = py_randbelow(r, (uint32_t)len); /* target before value (^=) */
            uint32_t bit = py_randbelow(r, 8);
            frame[at] ^= (uint8_t)(1u << bit);
        } else if (op < 0.6) {
            uint32_t extra = py_randint(r, 0, 8); /* right-hand side first */
            uint8_t tail[8];
            py_randbytes(r, tail, extra);
            uint32_t at = py_randbelow(r, (uint32_t)len + 1u);
            memcpy(frame + at, tail, extra);
            len = at + extra;
        } else if (op < 0.8) {
            uint32_t at = py_randbelow(r, (uint32_t)len + 1u);
            uint8_t v = (uint8_t)py_randbelow(r, 256);
            memmove(frame + at + 1, frame + at, len - at);
            frame[at] = v;
            len++;
        } else if (len != 0u) {
            uint8_t v = (uint8_t)py_randbelow(r, 256); /* right-hand side first */
            uint32_t at = py_randbelow(r, (uint32_t)(len < 5u ? len : 5u));
            frame[at] = v;
        }
    }
    size_t body = len > 2u ? len - 2u : len;
    uint8_t mid[2048];
    size_t m;
    if (choice < 0.8) {
        m = refit(frame, body, mid);
    } else {
        m = gp_cobs_encode(frame, len, mid);
        mid[m++] = 0u;
    }
    if (py_random(r) < 0.3) { /* garbage around it, and a second valid frame after */
        size_t g = py_randint(r, 0, 20);
        py_randbytes(r, out, g);
        memcpy(out + g, mid, m);
        uint32_t second = py_randbelow(r, (uint32_t)c->count);
        memcpy(out + g + m, c->frames[second], c->lens[second]);
        return g + m + c->lens[second];
    }
    memcpy(out, mid, m);
    return m;
}

/* ---- main ------------------------------------------------------------------------------- */

static unsigned long long parse_ull(const char *s)
{
    char *end;
    unsigned long long v = strtoull(s, &end, 10);
    if (*s == '\0' || *end != '\0') {
        fprintf(stderr, "fuzz_harness: not a number: %s\n", s);
        exit(2);
    }
    return v;
}

static int usage(void)
{
    fprintf(stderr, "usage: fuzz_harness check < inputs\n"
                    "       fuzz_harness gen SEED COUNT [DUMP] < corpus\n");
    return 2;
}

int main(int argc, char **argv)
{
    static const int sigs[] = {SIGABRT, SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGTRAP};
    for (size_t i = 0; i < sizeof sigs / sizeof sigs[0]; i++) {
        signal(sigs[i], on_signal);
    }
    crash_file = getenv("GP_FUZZ_CRASH_FILE");
    static char outbuf[1 << 16];
    setvbuf(stdout, outbuf, _IOFBF, sizeof outbuf);
    if (argc == 2 && strcmp(argv[1], "check") == 0) {
        while (read_record(stdin, current, &current_len)) {
            check_input(current, current_len);
            write_result(stdout, current, current_len);
        }
        return fflush(stdout) == 0 ? 0 : 1;
    }
    if ((argc == 4 || argc == 5) && strcmp(argv[1], "gen") == 0) {
        unsigned long long seed = parse_ull(argv[2]), count = parse_ull(argv[3]);
        unsigned long long dump = argc == 5 ? parse_ull(argv[4]) : 0u;
        static corpus_t corpus;
        static uint8_t corpus_bytes[MAX_CORPUS * GP_MAX_WIRE];
        size_t used = 0, n;
        while (corpus.count < MAX_CORPUS && read_record(stdin, current, &n)) {
            if (n < 2u || n > GP_MAX_WIRE || current[n - 1u] != 0u) {
                fprintf(stderr, "fuzz_harness: corpus entry %zu is not a frame\n", corpus.count);
                return 2;
            }
            memcpy(corpus_bytes + used, current, n);
            corpus.frames[corpus.count] = corpus_bytes + used;
            corpus.lens[corpus.count++] = n;
            used += n;
        }
        if (corpus.count == 0u) {
            fprintf(stderr, "fuzz_harness: empty corpus\n");
            return 2;
        }
        const char *selftest = getenv("GP_FUZZ_SELFTEST_CRASH_AT");
        unsigned long long crash_at = selftest != NULL ? parse_ull(selftest) : count;
        pyrandom_t rng;
        py_seed(&rng, seed);
        unsigned long long frames = 0, errors[7] = {0};
        for (unsigned long long i = 0; i < count; i++) {
            current_len = mutate(&rng, &corpus, current);
            if (i < dump) {
                put_u32(stdout, (uint32_t)current_len);
                fwrite(current, 1, current_len, stdout);
            }
            if (i == crash_at) {
                raise(SIGSEGV);
            }
            check_input(current, current_len);
            for (size_t k = 0; k < whole.count; k++) {
                if (whole.items[k].kind == GP_FRAME) {
                    frames++;
                } else {
                    errors[whole.items[k].kind]++;
                }
            }
        }
        printf("{\"inputs\": %llu, \"frames_decoded\": %llu, \"errors_by_kind\": {\"crc\": %llu, "
               "\"framing\": %llu, \"length\": %llu, \"version\": %llu, \"unknown_id\": %llu}}\n",
               count, frames, errors[GP_ERR_CRC], errors[GP_ERR_FRAMING], errors[GP_ERR_LENGTH],
               errors[GP_ERR_VERSION], errors[GP_ERR_UNKNOWN_ID]);
        return fflush(stdout) == 0 ? 0 : 1;
    }
    return usage();
}
