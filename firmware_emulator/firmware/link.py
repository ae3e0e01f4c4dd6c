"""Link bookkeeping of the firmware: the host's sequence numbers and the DEVICE_STATUS counters.

Decoder error counts come from the :class:`protocol.StreamDecoder` the firmware feeds; the
host's sequence gaps are counted here (not by the decoder) because HELLO must reset the record
*before* its own sequence number is compared (SPEC section 6).
"""

from __future__ import annotations


class LinkCounters:
    """Counters reported in DEVICE_STATUS that the decoder does not keep."""

    __slots__ = ("_last_seq", "bytes_tx", "duplicates", "frames_rx", "frames_tx", "seq_gaps",
                 "tx_overflows", "uart_overruns")

    def __init__(self) -> None:
        self.frames_rx = 0
        self.frames_tx = 0
        self.bytes_tx = 0
        self.seq_gaps = 0
        self.uart_overruns = 0
        self.tx_overflows = 0
        self.duplicates = 0
        self._last_seq: int | None = None

    def host_frame(self, seq: int | None, *, new_session: bool) -> None:
        """A valid host frame; ``seq`` None for in-process messages (no wire header)."""
        self.frames_rx += 1
        if seq is not None:
            self.host_seq(seq, new_session=new_session)

    def host_seq(self, seq: int, *, new_session: bool = False) -> None:
        """A host sequence number seen on a CRC-valid frame: a valid one, or one of an id this
        device does not know (sent by a newer minor version: sent, so not missing)."""
        last = self._last_seq
        self._last_seq = seq
        if last is None or new_session:
            return
        gap = (seq - last - 1) & 0xFF
        if gap != 0xFF:  # 255 means the frame repeated the last one: a repeat, not a gap
            self.seq_gaps += gap
