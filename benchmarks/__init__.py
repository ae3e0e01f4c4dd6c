"""``make bench``: the project's performance figures, each compared with a peer in the same run.

Run ``python -m benchmarks`` (``--quick`` for a smoke run, ``--only NAME`` for one area). Every
area runs in a child process of its own and returns a :class:`benchmarks.report.Section`; the
runner writes ``benchmarks/results.json`` and ``benchmarks/RESULTS.md``. On a shared machine
absolute rates drift from run to run, so every comparison is a ratio of figures measured in the
same run, with the two sides interleaved (see :mod:`benchmarks.timing`).
"""

AREAS: tuple[str, ...] = ("codec", "link", "emulator", "recording", "ui", "soak")
