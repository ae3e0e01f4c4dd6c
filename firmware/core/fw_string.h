/* The few string operations the core needs, for hosted and freestanding builds alike:
 * memcpy/memset from gp_string.h (the toolchain's run-time library has them), the rest here. */
#ifndef GYROBOT_FW_STRING_H
#define GYROBOT_FW_STRING_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gp_string.h"

static inline size_t fw_strlen(const char *s)
{
    size_t n = 0;
    while (s[n] != '\0')
        n++;
    return n;
}

static inline bool fw_streq(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        a++;
        b++;
    }
    return *a == *b;
}

/* Move n bytes down (dst <= src), overlapping allowed: compaction. */
static inline void fw_move_down(void *dst, const void *src, size_t n)
{
    uint8_t *d = (uint8_t *)dst;
    const uint8_t *s = (const uint8_t *)src;
    for (size_t i = 0; i < n; i++)
        d[i] = s[i];
}

/* Move n bytes up (dst >= src), overlapping allowed: the TX buffer opens a gap for a control
 * frame ahead of the queued bulk frames. */
static inline void fw_move_up(void *dst, const void *src, size_t n)
{
    uint8_t *d = (uint8_t *)dst;
    const uint8_t *s = (const uint8_t *)src;
    while (n-- > 0)
        d[n] = s[n];
}

#endif /* GYROBOT_FW_STRING_H */
