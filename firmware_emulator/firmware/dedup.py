"""Duplicate suppression (SPEC section 8): the last 16 (request_id, command_id) pairs executed
and the latest ACK sent for each (and, for a finished move, its MOVE_RESULT). A command matching
one is answered from here, not re-run."""

from __future__ import annotations

from collections import OrderedDict

from protocol import Ack, MoveResult
from protocol.timing import DUPLICATE_MEMORY

DEDUP_DEPTH = DUPLICATE_MEMORY


class DuplicateTable:
    """Insertion-ordered memory of executed commands; updating an ACK keeps the position."""

    __slots__ = ("_entries", "_results", "depth")

    def __init__(self, depth: int = DEDUP_DEPTH) -> None:
        self.depth = depth
        self._entries: OrderedDict[tuple[int, int], Ack | None] = OrderedDict()
        self._results: dict[tuple[int, int], MoveResult] = {}

    def __contains__(self, key: tuple[int, int]) -> bool:
        return key in self._entries

    def latest(self, key: tuple[int, int]) -> Ack | None:
        """The latest ACK for ``key`` (None while none has been sent yet)."""
        return self._entries.get(key)

    def remember(self, key: tuple[int, int], ack: Ack | None = None) -> None:
        """Record a newly executed command (with its first ACK, if already sent)."""
        entries = self._entries
        if key in entries:
            entries[key] = ack
            return
        entries[key] = ack
        while len(entries) > self.depth:
            old, _ = entries.popitem(last=False)
            self._results.pop(old, None)

    def update(self, key: tuple[int, int], ack: Ack) -> None:
        """A later ACK for a remembered command; ignored once the pair has been forgotten."""
        if key in self._entries:
            self._entries[key] = ack

    def attach(self, key: tuple[int, int], result: MoveResult) -> None:
        """The MOVE_RESULT of a remembered move, re-sent before its final ACK."""
        if key in self._entries:
            self._results[key] = result

    def result(self, key: tuple[int, int]) -> MoveResult | None:
        return self._results.get(key)

    def clear(self) -> None:
        self._entries.clear()
        self._results.clear()
