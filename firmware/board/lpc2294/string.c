/* memcpy and memset for the ARM7, word at a time when the pointers allow it.
 *
 * The toolchain's run-time library copies a byte per loop pass (six instructions a byte on
 * the ARM7TDMI); the core copies and clears payloads and frames on the way to the wheel
 * command (decoded host frames, answers held for encoding, message structs), so these are
 * on the servo period's critical path (firmware/README.md, "Interrupts"). These strong
 * definitions take the place of the library's weak ones. */
#include <stddef.h>
#include <stdint.h>

void *memcpy(void *restrict dst, const void *restrict src, size_t n);
void *memset(void *dst, int c, size_t n);

void *memcpy(void *restrict dst, const void *restrict src, size_t n)
{
    uint8_t *d = dst;
    const uint8_t *s = src;
    if ((((uintptr_t)d | (uintptr_t)s) & 3u) == 0u) {
        uint32_t *dw = (uint32_t *)(void *)d;
        const uint32_t *sw = (const uint32_t *)(const void *)s;
        for (; n >= 16u; n -= 16u) {
            dw[0] = sw[0];
            dw[1] = sw[1];
            dw[2] = sw[2];
            dw[3] = sw[3];
            dw += 4;
            sw += 4;
        }
        for (; n >= 4u; n -= 4u) {
            *dw++ = *sw++;
        }
        d = (uint8_t *)dw;
        s = (const uint8_t *)sw;
    }
    while (n-- != 0u) {
        *d++ = *s++;
    }
    return dst;
}

void *memset(void *dst, int c, size_t n)
{
    uint8_t *d = dst;
    uint8_t b = (uint8_t)c;
    while (n != 0u && ((uintptr_t)d & 3u) != 0u) {
        *d++ = b;
        n--;
    }
    uint32_t w = 0x01010101u * b;
    uint32_t *dw = (uint32_t *)(void *)d;
    for (; n >= 16u; n -= 16u) {
        dw[0] = w;
        dw[1] = w;
        dw[2] = w;
        dw[3] = w;
        dw += 4;
    }
    for (; n >= 4u; n -= 4u) {
        *dw++ = w;
    }
    d = (uint8_t *)dw;
    while (n-- != 0u) {
        *d++ = b;
    }
    return dst;
}
