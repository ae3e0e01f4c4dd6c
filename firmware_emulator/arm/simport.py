"""The emulator-only "sim port" (0xE01F0000, a VPB slot reserved on the chip) and the boot
block: how the board learns it is emulated and reaches the hooks only an emulator has
(firmware/board/lpc2294/emu.h). A real board never touches the port: it finds no valid boot
block in RAM."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Mapping

from protocol import PARAMS_BY_NAME

from .errors import ImageError

SIM_PORT_BASE = 0xE01F_0000
EMU_MAGIC = 0x3155_4D45
MAX_PARAMS = 24


def boot_block(capabilities: int, tx_buffer_bytes: int, params: Mapping[str, int],
               protocol_minor: int) -> bytes:
    """The emu_boot_t the board's emu_present() accepts."""
    if len(params) > MAX_PARAMS:
        raise ImageError(f"{len(params)} parameter overrides: the boot block holds "
                         f"{MAX_PARAMS}")
    ids = [PARAMS_BY_NAME[name].param_id for name in params]
    raws = [int(v) for v in params.values()]
    ids += [0] * (MAX_PARAMS - len(ids))
    raws += [0] * (MAX_PARAMS - len(raws))
    body = struct.pack(f"<IIII{MAX_PARAMS}I{MAX_PARAMS}iI", EMU_MAGIC, capabilities,
                       tx_buffer_bytes, len(params), *ids, *raws, protocol_minor)
    return body + struct.pack("<I", zlib.crc32(body))


class SimPort:
    NAME = "SIMPORT"

    def __init__(self, on_epoch: Callable[[int], None], on_pose_reset: Callable[[], None],
                 truth: Callable[[int], bytes | None],
                 write_mailbox: Callable[[bytes], None],
                 on_state: Callable[[int], None] | None = None) -> None:
        self._on_epoch = on_epoch
        self._on_pose_reset = on_pose_reset
        self._truth = truth
        self._write_mailbox = write_mailbox
        self._on_state = on_state

    def read(self, off: int) -> int:
        return -1

    def write(self, off: int, value: int) -> bool:
        if off == 0x00:
            self._on_epoch(value & 0xFF)
        elif off == 0x04:
            self._on_pose_reset()
        elif off == 0x08:
            t = self._truth(value)
            self._write_mailbox(struct.pack("<I", 0) if t is None else t)
        elif off == 0x0C:
            if self._on_state is not None:
                self._on_state(value & 0xFF)
        else:
            return False
        return True
