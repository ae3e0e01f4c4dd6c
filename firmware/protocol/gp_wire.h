/* Little-endian field access (SPEC section 1: the wire is little-endian, as the LPC2294 is).
 * Byte by byte, so it is alignment-safe on the ARM7 and endian-independent on any host; the
 * signed conversions are written so that no implementation-defined cast is involved. */
#ifndef GP_WIRE_H
#define GP_WIRE_H

#include <stdint.h>

static inline void gp_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void gp_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline uint16_t gp_get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (uint16_t)(p[1] << 8));
}

static inline uint32_t gp_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

/* Two's-complement reinterpretation, defined for every input (compiles to nothing). */
static inline int8_t gp_s8(uint8_t v)
{
    return v < 0x80u ? (int8_t)v : (int8_t)(-(int8_t)(0xFFu - v) - 1);
}

static inline int16_t gp_s16(uint16_t v)
{
    return v < 0x8000u ? (int16_t)v : (int16_t)(-(int16_t)(0xFFFFu - v) - 1);
}

static inline int32_t gp_s32(uint32_t v)
{
    return v < 0x80000000u ? (int32_t)v : -(int32_t)(0xFFFFFFFFu - v) - 1;
}

#endif /* GP_WIRE_H */
