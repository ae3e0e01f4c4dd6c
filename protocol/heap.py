"""Garbage-collector pauses on the threads that serve a link, at either end of it.

CPython's full (generation 2) collection scans every object it tracks while holding the GIL,
so every thread of the process stops for it. A ground station's imports, Textual's widgets and
numpy are some 90,000 objects: 65-110 ms a scan on an idle core of the 2-core machine this was
measured on, and seconds on a loaded one, where the scan shares the core with other processes
(UI tests on the 10x emulator saw the link's reader stalled 2-6 s by it, and the link counted
lost). Objects built at start live as long as the process: they are set aside once, so later
scans see only what came after.
"""

from __future__ import annotations

import gc


def freeze_long_lived() -> None:
    """Collect what is garbage now, then exempt every object still alive from later
    collections (``gc.freeze``). Call it once the long-lived state is built and before the
    link's threads start: objects frozen are still freed by reference counting, but a cycle
    among them is never collected."""
    gc.collect()
    gc.freeze()
