"""The motor controller's serial side (UART1): command frames in, status frames out.

The frame formats are the board's (firmware/board/lpc2294/motor.c), an ASSUMPTION since the
paper names no controller: the plant model's link is 8-byte frames at 19200 baud 8N1.

- board -> controller, 8 bytes: 0xA5 0x01 left(i16 LE, mm/s) right(i16 LE) seq sum;
- controller -> board, 15 bytes every 10 ms: 0x5A 0x81 enc_left(i32 LE) enc_right(i32 LE)
  speed_left(i16 LE, mm/s) speed_right(i16 LE) sum; ``sum`` makes the frame's bytes add up to
  0 modulo 256.

A command frame reaches the plant's motor model with the time its first byte started on the
wire; the model adds the frame's transfer time and queues frames behind each other itself
(hardware/motor.py). The status frame carries the encoder counts and measured speeds at the
servo-period boundary and is put into UART1's RX FIFO whole at that boundary: its 7.8 ms of
transfer are not modelled, so that the firmware senses at the boundary exactly what the model
and native firmwares sense (on a board the values would be up to one period older).
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from .line import Frame, receive

CONTROLLER_FRAME = Frame(19200)
CMD_SYNC, CMD_SET = 0xA5, 0x01
ST_SYNC, ST_STATUS = 0x5A, 0x81


def _seal(body: bytes) -> bytes:
    return body + bytes([(-sum(body)) & 0xFF])


def status_frame(enc_left: int, enc_right: int, speed_left: int, speed_right: int) -> bytes:
    return _seal(struct.pack("<BBiihh", ST_SYNC, ST_STATUS, _i32(enc_left), _i32(enc_right),
                             _i16(speed_left), _i16(speed_right)))


def _i32(v: int) -> int:
    return ((int(v) + (1 << 31)) % (1 << 32)) - (1 << 31)


def _i16(v: int) -> int:
    return max(-(1 << 15), min((1 << 15) - 1, int(v)))


class MotorLink:
    """Decodes the board's command frames; ``command(left, right, start_time)`` gets each."""

    def __init__(self, board_frame: Callable[[], Frame],
                 command: Callable[[int, int, int], None]) -> None:
        self._board_frame = board_frame
        self._command = command
        self._buf = bytearray()
        self._start = 0
        self.stats = {"frames": 0, "bad_frames": 0, "bytes": 0}

    def byte(self, start: int, b: int) -> None:
        """One byte from the board's UART1, as the controller's 19200 8N1 receiver sees it."""
        got = receive(bytes([b]), self._board_frame(), CONTROLLER_FRAME)
        for c in got:
            self.stats["bytes"] += 1
            if not self._buf:
                if c != CMD_SYNC:
                    self.stats["bad_frames"] += 1
                    continue
                self._start = start
            self._buf.append(c)
            if len(self._buf) == 8:
                frame = bytes(self._buf)
                self._buf.clear()
                if sum(frame) & 0xFF or frame[1] != CMD_SET:
                    self.stats["bad_frames"] += 1
                    continue
                left, right = struct.unpack_from("<hh", frame, 2)
                self.stats["frames"] += 1
                self._command(left, right, self._start)
