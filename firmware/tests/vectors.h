/* protocol/vectors.json as C data: the types of firmware/tests/generated/gp_vectors.c. */
#ifndef GP_TEST_VECTORS_H
#define GP_TEST_VECTORS_H

#include <stddef.h>
#include <stdint.h>

#include "../protocol/gp_frame.h"

/* One outcome a fresh receiver must produce (SPEC section 15). */
typedef struct gp_vec_outcome {
    gp_outcome_t kind;   /* GP_FRAME, or the error */
    uint8_t msg_id;
    uint8_t seq;
    uint8_t flags;
    gp_message_t msg;    /* the decoded fields, for GP_FRAME */
} gp_vec_outcome_t;

/* A counter the receiver must show afterwards (gp_decoder_stats_t's field of that name). */
typedef struct gp_vec_stat {
    const char *name;
    uint32_t value;
} gp_vec_stat_t;

typedef struct gp_vector {
    const char *name;
    const uint8_t *wire;
    size_t wire_len;
    const gp_vec_outcome_t *expect;
    size_t expect_count;
    const gp_vec_stat_t *stats;
    size_t stat_count;
    int is_encode;       /* kind "encode": the fields below must encode to exactly wire */
    uint8_t msg_id;
    uint8_t seq;
    uint8_t flags;
    gp_message_t fields;
} gp_vector_t;

extern const gp_vector_t gp_vectors[];
extern const size_t gp_vector_count;
extern const uint32_t gp_vectors_schema_hash;

#endif /* GP_TEST_VECTORS_H */
