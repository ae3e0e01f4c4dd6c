"""protocol.heap: the long-lived heap is set aside from the collector, garbage is not."""

from __future__ import annotations

import gc
import weakref

from protocol.heap import freeze_long_lived


class _Node:
    def __init__(self) -> None:
        self.me = self  # a cycle: only the collector frees it


def test_live_objects_are_frozen_and_garbage_is_collected_first() -> None:
    gc.unfreeze()
    try:
        garbage = _Node()
        gone = weakref.ref(garbage)
        del garbage
        kept = [_Node() for _ in range(1000)]
        freeze_long_lived()
        assert gone() is None  # collected before the freeze, not set aside for ever
        assert gc.get_freeze_count() >= len(kept)
        assert not any(gc.is_tracked(n) and n in gc.get_objects(generation=2) for n in kept[:3])
    finally:
        gc.unfreeze()
