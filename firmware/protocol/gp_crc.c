#include "gp_crc.h"

/* Nibble-wise table: 32 bytes of flash instead of 512, and no divide or multiply, which the
 * ARM7TDMI lacks in hardware anyway. Two look-ups per byte. */
static const uint16_t crc_nibble[16] = {
    0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
    0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
};

uint16_t gp_crc16_update(uint16_t crc, const uint8_t *data, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint8_t b = data[i];
        crc = (uint16_t)((uint16_t)(crc << 4) ^ crc_nibble[(uint8_t)((crc >> 12) ^ (b >> 4))]);
        crc = (uint16_t)((uint16_t)(crc << 4) ^ crc_nibble[(uint8_t)((crc >> 12) ^ (b & 0x0Fu))]);
    }
    return crc;
}

uint16_t gp_crc16(const uint8_t *data, size_t n)
{
    return gp_crc16_update((uint16_t)GP_CRC_INIT, data, n);
}
