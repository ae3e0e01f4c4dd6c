/* The software transmit buffer in front of the host UART (model: txqueue.py).
 *
 * A byte budget shared by whole frames in FIFO order. Bulk frames (TELEMETRY, SIM_TRUTH) must
 * leave `reserve` bytes free; a control frame that does not fit evicts queued bulk frames that
 * have not started on the wire, oldest first. Frames are kept contiguous in buf from `start`
 * (compacted when the tail would run past the end), described by an array of (length, bulk)
 * entries.
 */
#ifndef GYROBOT_TXQUEUE_H
#define GYROBOT_TXQUEUE_H

#include <stdbool.h>
#include <stdint.h>

#ifndef FW_TX_BUFFER_MAX
#define FW_TX_BUFFER_MAX 2048
#endif
/* the smallest frame on the wire is 9 bytes (empty payload) */
#define FW_TX_FRAMES_MAX (FW_TX_BUFFER_MAX / 8 + 1)

typedef struct txq_frame {
    uint16_t len;
    bool bulk;
} txq_frame_t;

typedef struct txqueue {
    uint16_t capacity;
    uint16_t reserve;
    uint16_t start;       /* offset in buf of the first byte not yet taken */
    uint16_t used;        /* bytes waiting */
    uint16_t head_offset; /* bytes of the head frame already handed to the UART */
    uint16_t first;       /* ring index of the head frame */
    uint16_t count;       /* frames queued */
    uint32_t dropped;
    txq_frame_t frames[FW_TX_FRAMES_MAX];
    uint8_t buf[FW_TX_BUFFER_MAX];
} txqueue_t;

void txq_init(txqueue_t *q, uint16_t capacity);
bool txq_fits(const txqueue_t *q, uint32_t size, bool bulk);
/* Queue a frame that fits; returns the number of bulk frames evicted. */
uint32_t txq_push(txqueue_t *q, const uint8_t *data, uint32_t size, bool bulk);
uint32_t txq_take(txqueue_t *q, uint8_t *out, uint32_t max);

#endif /* GYROBOT_TXQUEUE_H */
