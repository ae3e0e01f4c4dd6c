/* Duplicate suppression (SPEC section 8; model: dedup.py): the last 16 (request_id,
 * command_id) pairs executed, each with the latest ACK sent for it, in insertion order. */
#ifndef GYROBOT_DEDUP_H
#define GYROBOT_DEDUP_H

#include <stdbool.h>
#include <stdint.h>

#define DEDUP_DEPTH 16

typedef struct dedup_ack {
    uint16_t request_id;
    uint8_t command_id;
    uint8_t result;
    uint8_t progress;
    uint8_t field;
    int32_t detail;
} dedup_ack_t;

typedef struct dedup_entry {
    uint16_t request_id;
    uint8_t command_id;
    bool has_ack;     /* false while a PARAM_LIST is still sending its values */
    dedup_ack_t ack;
} dedup_entry_t;

typedef struct dedup {
    uint8_t count;
    dedup_entry_t entries[DEDUP_DEPTH]; /* oldest first */
} dedup_t;

void dedup_clear(dedup_t *d);
/* The entry of a pair, or NULL. */
const dedup_entry_t *dedup_find(const dedup_t *d, uint16_t request_id, uint8_t command_id);
/* Remember a newly executed pair (no ACK yet), forgetting the oldest beyond the depth. */
void dedup_remember(dedup_t *d, uint16_t request_id, uint8_t command_id);
/* A later ACK for a remembered pair; ignored once the pair has been forgotten. */
void dedup_update(dedup_t *d, const dedup_ack_t *ack);

#endif /* GYROBOT_DEDUP_H */
