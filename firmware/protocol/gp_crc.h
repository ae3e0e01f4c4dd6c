/* CRC-16/CCITT-FALSE (SPEC section 3): poly 0x1021, init 0xFFFF, not reflected, no final XOR.
 * Check value of "123456789": 0x29B1. */
#ifndef GP_CRC_H
#define GP_CRC_H

#include <stddef.h>
#include <stdint.h>

#define GP_CRC_INIT 0xFFFFu

/* Continue a CRC over n more bytes: gp_crc16_update(GP_CRC_INIT, ...) starts one. */
uint16_t gp_crc16_update(uint16_t crc, const uint8_t *data, size_t n);
uint16_t gp_crc16(const uint8_t *data, size_t n);

#endif /* GP_CRC_H */
