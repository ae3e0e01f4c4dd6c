"""Shared figures for tests that run the handshake over a fault-injecting link.

At a 2 % byte-drop rate the 60-byte DEVICE_INFO frame survives only ~30 % of the time, so ten
HELLOs still failed about 3 % of runs (seen once in CI). Since issue 13.15 the ground station's
own default (HELLO every 250 ms for a 10 s budget: 40 sends) is what these tests use: about
1e-5 per run at 2 %, while a clean answer still takes one HELLO. No cap on the count.
"""

LOSSY_HELLO_ATTEMPTS: int | None = None
