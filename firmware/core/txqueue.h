/* The software transmit buffer in front of the host UART (model: txqueue.py).
 *
 * A byte budget, counted in wire bytes, shared by whole frames. Control frames (everything but
 * TELEMETRY and SIM_TRUTH) go ahead of queued bulk frames that have not started on the wire;
 * each kind keeps its own order (SPEC section 10). Bulk frames must leave `reserve` bytes free;
 * a control frame that does not fit evicts queued bulk frames, oldest first. A frame takes its
 * sequence number, and is encoded (CRC, COBS), only when it starts on the wire, so the host
 * sees consecutive numbers (SPEC section 3) and an evicted frame never had one.
 *
 * Waiting frames are (msg_id, flags, n, payload[n]) records, contiguous in buf from `start`:
 * the control records first (`ctrl_bytes` of them), then the bulk ones. The frame on the wire
 * is encoded in `wire`.
 */
#ifndef GYROBOT_TXQUEUE_H
#define GYROBOT_TXQUEUE_H

#include <stdbool.h>
#include <stdint.h>

#include "generated/gp_messages.h"

#ifndef FW_TX_BUFFER_MAX
#define FW_TX_BUFFER_MAX 2048
#endif
/* a frame on the wire is its payload plus header, CRC, COBS code and delimiter */
#define TXQ_WIRE_OVERHEAD (GP_HEADER_SIZE + 4u)
/* a record is its payload plus msg_id, flags and n */
#define TXQ_RECORD_OVERHEAD 3u

typedef struct txqueue {
    uint16_t capacity;
    uint16_t reserve;
    uint16_t used;       /* wire bytes waiting, the rest of the frame on the wire included */
    uint16_t start;      /* offset in buf of the first record */
    uint16_t stored;     /* record bytes in buf */
    uint16_t ctrl_bytes; /* of which control records */
    uint16_t count;      /* records waiting */
    uint16_t controls;   /* of which control records */
    uint16_t wire_len;   /* the frame on the wire: wire[wire_at .. wire_len) not taken yet */
    uint16_t wire_at;
    uint8_t seq;         /* the next frame's sequence number */
    uint32_t started;    /* frames that took a sequence number */
    uint32_t dropped;
    uint8_t buf[FW_TX_BUFFER_MAX];
    uint8_t wire[GP_MAX_WIRE];
} txqueue_t;

void txq_init(txqueue_t *q, uint16_t capacity);
/* Whether a frame of `size` wire bytes can be queued now (possibly after evictions). */
bool txq_fits(const txqueue_t *q, uint32_t size, bool bulk);
/* Queue a frame that fits; returns the number of bulk frames evicted. */
uint32_t txq_push(txqueue_t *q, uint8_t msg_id, uint8_t flags, const uint8_t *payload,
                  uint32_t n, bool bulk);
/* Up to `max` bytes for the UART; frames start (take a sequence number) as they are reached. */
uint32_t txq_take(txqueue_t *q, uint8_t *out, uint32_t max);

#endif /* GYROBOT_TXQUEUE_H */
