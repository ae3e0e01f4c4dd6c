/* Duplicate suppression (SPEC section 8; model: dedup.py): the last 16 (request_id,
 * command_id) pairs executed, each with the latest ACK sent for it (and, 1.1, a finished
 * move's MOVE_RESULT), in insertion order. */
#ifndef GYROBOT_DEDUP_H
#define GYROBOT_DEDUP_H

#include <stdbool.h>
#include <stdint.h>

#include "generated/gp_messages.h"

#define DEDUP_DEPTH 16

typedef struct dedup_ack {
    uint16_t request_id;
    uint8_t command_id;
    uint8_t result;
    uint8_t progress;
    uint8_t field;
    int32_t detail;
    uint32_t time_ms; /* 1.1: the period that queued it */
} dedup_ack_t;

typedef struct dedup_entry {
    uint16_t request_id;
    uint8_t command_id;
    bool has_ack;     /* false while a (1.0) PARAM_LIST is still sending its values */
    bool has_result;  /* 1.1: a finished move's MOVE_RESULT, re-sent before its final ACK */
    dedup_ack_t ack;
    gp_move_result_t result;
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
/* The MOVE_RESULT of a remembered move; ignored once the pair has been forgotten. */
void dedup_attach(dedup_t *d, const gp_move_result_t *result, uint8_t command_id);

#endif /* GYROBOT_DEDUP_H */
