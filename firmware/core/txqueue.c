/* TX buffer (see txqueue.h); mirrors firmware_emulator/firmware/txqueue.py.
 *
 * Records: buf[start .. start + stored), controls then bulk. Putting a control record ahead of
 * the bulk ones moves the bulk records up by its size (at most FW_TX_BUFFER_MAX bytes, and only
 * while bulk frames wait); a bulk record is appended; the tail is compacted to offset 0 when it
 * would run past the end.
 */
#include "txqueue.h"

#include "fw_string.h"
#include "gp_frame.h"

#define MAX_WIRE GP_MAX_WIRE /* the longest frame on the wire (SPEC section 3) */

void txq_init(txqueue_t *q, uint16_t capacity)
{
    if (capacity > FW_TX_BUFFER_MAX)
        capacity = FW_TX_BUFFER_MAX;
    q->capacity = capacity;
    q->reserve = (uint16_t)(capacity / 4 < MAX_WIRE ? capacity / 4 : MAX_WIRE);
    q->used = q->start = q->stored = q->ctrl_bytes = 0;
    q->count = q->controls = 0;
    q->wire_len = q->wire_at = 0;
    q->seq = 0;
    q->started = q->dropped = 0;
}

/* Wire bytes of the queued bulk frames: none has started (the one on the wire is in `wire`). */
static uint32_t evictable(const txqueue_t *q)
{
    uint32_t frames = (uint32_t)(q->count - q->controls);
    uint32_t record_bytes = (uint32_t)(q->stored - q->ctrl_bytes);
    return record_bytes + frames * (TXQ_WIRE_OVERHEAD - TXQ_RECORD_OVERHEAD);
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

/* Drop the oldest bulk records while `size` wire bytes do not fit. */
static uint32_t evict(txqueue_t *q, uint32_t size)
{
    uint32_t evicted = 0, gone = 0;
    uint32_t at = (uint32_t)q->start + q->ctrl_bytes, end = (uint32_t)q->start + q->stored;
    while (size > (uint32_t)(q->capacity - q->used) && at + gone < end) {
        uint32_t rec = TXQ_RECORD_OVERHEAD + q->buf[at + gone + 2u];
        q->used = (uint16_t)(q->used - (rec - TXQ_RECORD_OVERHEAD + TXQ_WIRE_OVERHEAD));
        gone += rec;
        evicted++;
    }
    fw_move_down(&q->buf[at], &q->buf[at + gone], end - at - gone);
    q->stored = (uint16_t)(q->stored - gone);
    q->count = (uint16_t)(q->count - evicted);
    return evicted;
}

uint32_t txq_push(txqueue_t *q, uint8_t msg_id, uint8_t flags, const uint8_t *payload,
                  uint32_t n, bool bulk)
{
    uint32_t evicted = 0, rec = TXQ_RECORD_OVERHEAD + n;
    if (!bulk && n + TXQ_WIRE_OVERHEAD > (uint32_t)(q->capacity - q->used))
        evicted = evict(q, n + TXQ_WIRE_OVERHEAD);
    if ((uint32_t)q->start + q->stored + rec > FW_TX_BUFFER_MAX) {
        fw_move_down(&q->buf[0], &q->buf[q->start], q->stored);
        q->start = 0;
    }
    uint32_t at = (uint32_t)q->start + q->stored;
    if (!bulk) { /* ahead of the bulk records */
        at = (uint32_t)q->start + q->ctrl_bytes;
        fw_move_up(&q->buf[at + rec], &q->buf[at], (uint32_t)(q->stored - q->ctrl_bytes));
        q->ctrl_bytes = (uint16_t)(q->ctrl_bytes + rec);
        q->controls++;
    }
    q->buf[at] = msg_id;
    q->buf[at + 1u] = flags;
    q->buf[at + 2u] = (uint8_t)n;
    memcpy(&q->buf[at + 3u], payload, n);
    q->stored = (uint16_t)(q->stored + rec);
    q->count++;
    q->used = (uint16_t)(q->used + n + TXQ_WIRE_OVERHEAD);
    q->dropped += evicted;
    return evicted;
}

/* The next record goes on the wire: it takes its sequence number and is encoded. */
static void start_next(txqueue_t *q)
{
    const uint8_t *r = &q->buf[q->start];
    uint32_t rec = TXQ_RECORD_OVERHEAD + r[2];
    q->wire_len = (uint16_t)gp_frame_encode(r[0], q->seq, r[1], &r[3], r[2], q->wire);
    q->wire_at = 0;
    q->seq = (uint8_t)(q->seq + 1u);
    q->started++;
    if (q->controls > 0) {
        q->controls--;
        q->ctrl_bytes = (uint16_t)(q->ctrl_bytes - rec);
    }
    q->start = (uint16_t)(q->start + rec);
    q->stored = (uint16_t)(q->stored - rec);
    q->count--;
    if (q->count == 0)
        q->start = 0;
}

uint32_t txq_take(txqueue_t *q, uint8_t *out, uint32_t max)
{
    uint32_t n = 0;
    while (n < max) {
        if (q->wire_at == q->wire_len) {
            if (q->count == 0)
                break;
            start_next(q);
        }
        uint32_t chunk = (uint32_t)(q->wire_len - q->wire_at);
        if (chunk > max - n)
            chunk = max - n;
        memcpy(&out[n], &q->wire[q->wire_at], chunk);
        q->wire_at = (uint16_t)(q->wire_at + chunk);
        n += chunk;
    }
    q->used = (uint16_t)(q->used - n);
    return n;
}
