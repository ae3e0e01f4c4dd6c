/* Duplicate memory (see dedup.h); 16 entries, so a linear search is the fastest. */
#include "dedup.h"

#include "fw_string.h"

void dedup_clear(dedup_t *d)
{
    d->count = 0;
}

static int find(const dedup_t *d, uint16_t request_id, uint8_t command_id)
{
    for (int i = 0; i < d->count; i++)
        if (d->entries[i].request_id == request_id && d->entries[i].command_id == command_id)
            return i;
    return -1;
}

const dedup_entry_t *dedup_find(const dedup_t *d, uint16_t request_id, uint8_t command_id)
{
    int i = find(d, request_id, command_id);
    return i < 0 ? NULL : &d->entries[i];
}

void dedup_remember(dedup_t *d, uint16_t request_id, uint8_t command_id)
{
    int i = find(d, request_id, command_id);
    if (i >= 0) {
        d->entries[i].has_ack = false;
        return;
    }
    if (d->count == DEDUP_DEPTH) {
        fw_move_down(&d->entries[0], &d->entries[1], sizeof d->entries[0] * (DEDUP_DEPTH - 1));
        d->count--;
    }
    dedup_entry_t *e = &d->entries[d->count++];
    e->request_id = request_id;
    e->command_id = command_id;
    e->has_ack = false;
}

void dedup_update(dedup_t *d, const dedup_ack_t *ack)
{
    int i = find(d, ack->request_id, ack->command_id);
    if (i >= 0) {
        d->entries[i].has_ack = true;
        d->entries[i].ack = *ack;
    }
}
