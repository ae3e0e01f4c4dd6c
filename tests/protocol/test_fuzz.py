"""The fuzz command runs, reports its figures, and finds nothing escaping the typed errors."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys

import pytest

from protocol.fuzz import FuzzReport, Target, mutate, refit, run_random, seed_frames


def test_random_engine_reports_and_finds_no_crash() -> None:
    res = subprocess.run([sys.executable, "-m", "protocol", "fuzz", "--runs", "5000", "--seed",
                          "11", "--json"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    report = json.loads(res.stdout)
    assert report["inputs"] == 5000 and report["crashes"] == 0
    assert report["peak_rss_kib"] > 0
    # Mutated frames with fixed-up CRCs get past the CRC check into every later stage.
    assert {"version", "length", "unknown_id"} <= set(report["errors_by_kind"])
    assert report["frames_decoded"] > 500


def test_same_seed_same_report() -> None:
    a, b = run_random(2000, 5, None), run_random(2000, 5, None)
    assert (a.frames_decoded, a.errors_by_kind) == (b.frames_decoded, b.errors_by_kind)


def test_the_target_catches_an_escaping_exception(monkeypatch: pytest.MonkeyPatch) -> None:
    report = FuzzReport("test")
    target = Target(report, None)

    def boom(self: object, data: bytes) -> list:
        raise RuntimeError("decoder bug")

    monkeypatch.setattr("protocol.framing.StreamDecoder.feed", boom)
    target(b"\x01\x00")
    assert report.crashes == 1


def test_refit_produces_crc_valid_frames() -> None:
    import random

    from protocol import CrcError, StreamDecoder

    rng = random.Random(0)
    corpus = seed_frames()
    for _ in range(200):
        items = StreamDecoder().feed(refit(rng.randbytes(rng.randint(5, 60))))
        assert not any(isinstance(i, CrcError) for i in items)
    assert all(isinstance(mutate(rng, corpus), bytes) for _ in range(100))


@pytest.mark.skipif(importlib.util.find_spec("atheris") is None, reason="atheris not installed")
def test_atheris_engine_runs() -> None:
    res = subprocess.run([sys.executable, "-m", "protocol", "fuzz", "--engine", "atheris",
                          "--runs", "300", "--json"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    report = json.loads(res.stdout.strip().splitlines()[-1])
    assert report["engine"] == "atheris" and report["inputs"] >= 300
    assert report["crashes"] == 0
    # the protocol package is instrumented: libFuzzer sees its edges and finds new ones
    cov = [int(n) for n in re.findall(r"\bcov: (\d+)", res.stderr)]
    assert cov and cov[-1] > 50 and cov[-1] > cov[0], res.stderr[-2000:]
