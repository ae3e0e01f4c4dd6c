"""Issue 13.15 in the suite: the lossy-link soak, small (the 200-run one is `python -m
benchmarks --only soak`, which reports the completion rate in benchmarks/RESULTS.md)."""

from __future__ import annotations

import pytest

from benchmarks.soak import SEEDS_QUICK, soak

# 8 of the benchmark's 200 seeds, two runs at a time. Seeds 1-2 are the quick benchmark's
# (tests/bench/test_bench_smoke.py runs them and asserts they all completed), so the suite
# runs each of the eight once.
SEEDS = [s for s in range(1, 9) if s not in SEEDS_QUICK]


@pytest.mark.slow
@pytest.mark.timeout(400)
def test_every_run_completes_through_a_line_losing_1_percent_of_its_bytes() -> None:
    runs = soak(SEEDS)
    failed = [(r.seed, r.exit_code, r.why) for r in runs if not r.completed]
    assert not failed, failed
