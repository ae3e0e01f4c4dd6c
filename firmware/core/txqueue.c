/* TX buffer (see txqueue.h); mirrors firmware_emulator/firmware/txqueue.py.
 *
 * Bytes: buf[start .. start + used) in frame order. Descriptors: frames[first .. first + count),
 * a linear array compacted to index 0 when its end is reached (so eviction can compact in
 * place, writing only below what it reads).
 */
#include "txqueue.h"

#include "fw_string.h"

#define MAX_WIRE 256 /* the longest frame on the wire (SPEC section 3) */

void txq_init(txqueue_t *q, uint16_t capacity)
{
    if (capacity > FW_TX_BUFFER_MAX)
        capacity = FW_TX_BUFFER_MAX;
    q->capacity = capacity;
    q->reserve = (uint16_t)(capacity / 4 < MAX_WIRE ? capacity / 4 : MAX_WIRE);
    q->start = q->used = q->head_offset = 0;
    q->first = q->count = 0;
    q->dropped = 0;
}

static uint32_t evictable(const txqueue_t *q)
{
    uint32_t total = 0;
    for (uint32_t i = 0; i < q->count; i++) {
        const txq_frame_t *f = &q->frames[q->first + i];
        if (f->bulk && !(i == 0 && q->head_offset))
            total += f->len;
    }
    return total;
}

bool txq_fits(const txqueue_t *q, uint32_t size, bool bulk)
{
    int32_t free_bytes = (int32_t)q->capacity - (int32_t)q->used;
    if (bulk)
        return (int32_t)size <= free_bytes - (int32_t)q->reserve;
    if ((int32_t)size <= free_bytes)
        return true;
    return (int32_t)size <= free_bytes + (int32_t)evictable(q);
}

/* Drop bulk frames that have not started, oldest first, while `size` does not fit. */
static uint32_t evict(txqueue_t *q, uint32_t size)
{
    uint32_t evicted = 0, kept = 0;
    uint32_t src = q->start, dst = 0;
    for (uint32_t i = 0; i < q->count; i++) {
        txq_frame_t f = q->frames[q->first + i];
        bool started = i == 0 && q->head_offset;
        uint32_t bytes = started ? (uint32_t)f.len - q->head_offset : f.len; /* bytes in buf */
        if (size > (uint32_t)(q->capacity - q->used) && f.bulk && !started) {
            q->used = (uint16_t)(q->used - f.len);
            evicted++;
        } else {
            fw_move_down(&q->buf[dst], &q->buf[src], bytes);
            dst += bytes;
            q->frames[kept++] = f;
        }
        src += bytes;
    }
    q->first = 0;
    q->count = (uint16_t)kept;
    q->start = 0;
    return evicted;
}

uint32_t txq_push(txqueue_t *q, const uint8_t *data, uint32_t size, bool bulk)
{
    uint32_t evicted = 0;
    if (!bulk && size > (uint32_t)(q->capacity - q->used))
        evicted = evict(q, size);
    if ((uint32_t)q->start + q->used + size > FW_TX_BUFFER_MAX) {
        fw_move_down(&q->buf[0], &q->buf[q->start], q->used);
        q->start = 0;
    }
    if ((uint32_t)q->first + q->count >= FW_TX_FRAMES_MAX) {
        fw_move_down(&q->frames[0], &q->frames[q->first], sizeof q->frames[0] * q->count);
        q->first = 0;
    }
    memcpy(&q->buf[q->start + q->used], data, size);
    txq_frame_t *f = &q->frames[q->first + q->count];
    f->len = (uint16_t)size;
    f->bulk = bulk;
    q->count++;
    q->used = (uint16_t)(q->used + size);
    q->dropped += evicted;
    return evicted;
}

uint32_t txq_take(txqueue_t *q, uint8_t *out, uint32_t max)
{
    uint32_t n = max < q->used ? max : q->used;
    memcpy(out, &q->buf[q->start], n);
    q->start = (uint16_t)(q->start + n);
    q->used = (uint16_t)(q->used - n);
    uint32_t left = n; /* advance the descriptors over the bytes taken */
    while (left > 0 && q->count > 0) {
        txq_frame_t *f = &q->frames[q->first];
        uint32_t rest = (uint32_t)f->len - q->head_offset;
        if (left >= rest) {
            left -= rest;
            q->head_offset = 0;
            q->first++;
            q->count--;
        } else {
            q->head_offset = (uint16_t)(q->head_offset + left);
            left = 0;
        }
    }
    if (q->count == 0) {
        q->first = 0;
        q->start = 0;
    }
    return n;
}
