/* The emulator's boot block and sim port (see emu.h), and the CRC-32 the build id also uses. */
#include "emu.h"

__attribute__((section(".noinit"))) emu_boot_t board_emu_boot;
__attribute__((section(".noinit"))) volatile emu_truth_t board_emu_truth;

/* CRC-32 (IEEE 802.3, reflected), a nibble table: 64 bytes of flash, no division. */
uint32_t crc32_update(uint32_t crc, const volatile uint8_t *p, uint32_t n)
{
    static const uint32_t tab[16] = {
        0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
        0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
        0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
    };
    for (uint32_t i = 0; i < n; ++i) {
        uint8_t b = p[i];
        crc = (crc >> 4) ^ tab[(crc ^ b) & 0x0Fu];
        crc = (crc >> 4) ^ tab[(crc ^ (uint32_t)(b >> 4)) & 0x0Fu];
    }
    return crc;
}

bool emu_present(void)
{
    if (board_emu_boot.magic != EMU_MAGIC || board_emu_boot.n_params > EMU_MAX_PARAMS) {
        return false;
    }
    uint32_t crc = ~crc32_update(0xFFFFFFFFu, (const volatile uint8_t *)&board_emu_boot,
                                 (uint32_t)((const uint8_t *)&board_emu_boot.crc
                                            - (const uint8_t *)&board_emu_boot));
    return crc == board_emu_boot.crc;
}
