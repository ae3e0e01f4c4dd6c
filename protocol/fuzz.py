"""Fuzz the frame decoder: ``python -m protocol fuzz --runs N``.

Inputs are random bytes and, half the time, mutated frames whose CRC has been recomputed, so the
fuzzer reaches the code behind the CRC check (the lesson of MAVLink's fuzzing). The contract under
test: the decoder returns only :class:`Frame` objects and :mod:`protocol.errors` types, holds at
most one frame's worth of bytes, and whatever it decodes re-encodes to a frame that decodes to the
same message. Anything else is a crash; crashes are counted and their inputs saved, and the run
goes on. Engines: ``atheris`` (coverage-guided libFuzzer, if installed) or ``random`` (a seeded
mutation fuzzer needing nothing else).
"""

from __future__ import annotations

import gc
import json
import random
import resource
import sys
import time
import types
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from cobs import cobs

from protocol.constants import MAX_ENCODED
from protocol.errors import EncodeError, FrameError
from protocol.framing import Frame, StreamDecoder, encode_frame, seal
from protocol.samples import extreme, realistic


@dataclass
class FuzzReport:
    engine: str
    inputs: int = 0
    frames_decoded: int = 0
    errors_by_kind: dict[str, int] = field(default_factory=dict)
    crashes: int = 0
    crash_files: list[str] = field(default_factory=list)
    peak_rss_kib: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def seed_frames() -> list[bytes]:
    """Valid frames of every message type: the corpus mutations start from."""
    msgs = realistic() + extreme("min") + extreme("max")
    return [encode_frame(m, i & 0xFF) for i, m in enumerate(msgs)]


def refit(raw: bytes) -> bytes:
    """Treat ``raw`` as header + payload, give it a correct CRC, stuff it and end it."""
    return seal(raw[:252])


class Target:
    """The property checked on every input."""

    def __init__(self, report: FuzzReport, crash_dir: Path | None) -> None:
        self.report = report
        self.crash_dir = crash_dir

    def __call__(self, data: bytes) -> None:
        self.report.inputs += 1
        try:
            self._check(data)
        except Exception as exc:  # noqa: BLE001 - an escaping exception is what we hunt
            self._crash(data, exc)

    def _check(self, data: bytes) -> None:
        # Two decoders: the whole input at once, and in chunks cut at a data-derived place;
        # they must agree (chunking invariance) and stay bounded.
        whole = StreamDecoder()
        items = whole.feed(data)
        cut = data[0] % (len(data) + 1) if data else 0
        split = StreamDecoder()
        items2 = split.feed(data[:cut]) + split.feed(data[cut:])
        if _shape(items) != _shape(items2):
            raise AssertionError("chunked decode differs from whole decode")
        if whole.pending > MAX_ENCODED or split.pending > MAX_ENCODED:
            raise AssertionError("decoder buffer exceeded one frame")
        for item in items:
            if isinstance(item, Frame):
                self.report.frames_decoded += 1
                try:
                    wire = encode_frame(item.msg, item.seq, item.flags)
                except EncodeError:
                    # Invalid UTF-8 text decodes with U+FFFD (3 bytes each), which may no longer
                    # fit the field: a typed refusal, and the only accepted one.
                    if any("\ufffd" in v for v in item.msg if isinstance(v, str)):
                        continue
                    raise
                again = StreamDecoder().feed(wire)
                if len(again) != 1 or not isinstance(again[0], Frame) or again[0].msg != item.msg:
                    raise AssertionError(f"re-encoding {item.msg!r} does not round-trip")
                item.msg.to_si()
            elif isinstance(item, FrameError):
                kinds = self.report.errors_by_kind
                kinds[item.kind] = kinds.get(item.kind, 0) + 1
            else:
                raise AssertionError(f"decoder returned {type(item).__name__}")

    def _crash(self, data: bytes, exc: BaseException) -> None:
        self.report.crashes += 1
        if self.crash_dir is not None and len(self.report.crash_files) < 20:
            self.crash_dir.mkdir(parents=True, exist_ok=True)
            path = self.crash_dir / f"crash-{self.report.crashes:04d}.bin"
            path.write_bytes(data)
            self.report.crash_files.append(f"{path}: {type(exc).__name__}: {exc}")


def _shape(items: list[Frame | FrameError]) -> list[object]:
    return [i.msg if isinstance(i, Frame) else i.kind for i in items]


def mutate(rng: random.Random, corpus: list[bytes]) -> bytes:
    """One input: random bytes, a mutated valid frame with a fixed-up CRC, or a spliced stream."""
    choice = rng.random()
    if choice < 0.2:
        return rng.randbytes(rng.randint(0, 600))
    frame = bytearray(cobs.decode(rng.choice(corpus)[:-1]))
    for _ in range(rng.randint(1, 6)):
        op = rng.random()
        if op < 0.4 and frame:
            frame[rng.randrange(len(frame))] ^= 1 << rng.randrange(8)
        elif op < 0.6:
            frame[rng.randrange(len(frame) + 1):] = rng.randbytes(rng.randint(0, 8))
        elif op < 0.8:
            frame.insert(rng.randrange(len(frame) + 1), rng.randrange(256))
        elif frame:
            frame[rng.randrange(min(5, len(frame)))] = rng.randrange(256)  # header byte
    body = bytes(frame[:-2] if len(frame) > 2 else frame)
    out = refit(body) if choice < 0.8 else cobs.encode(bytes(frame)) + b"\x00"
    if rng.random() < 0.3:  # garbage around it, and a second valid frame after
        out = rng.randbytes(rng.randint(0, 20)) + out + rng.choice(corpus)
    return out


def run_random(runs: int, seed: int, crash_dir: Path | None) -> FuzzReport:
    report = FuzzReport("random")
    target = Target(report, crash_dir)
    rng = random.Random(seed)
    corpus = seed_frames()
    t0 = time.monotonic()
    for _ in range(runs):
        target(mutate(rng, corpus))
    report.seconds = time.monotonic() - t0
    report.peak_rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return report


def _instrument_protocol(atheris: Any) -> None:
    """Coverage for the code under test only: every Python function of the ``protocol``
    package, the codec's generated ones included (found among the live objects, as
    atheris.instrument_all finds all). Instrumenting the whole process (3,300 functions)
    took 24 s and slowed every input down, the fuzzer's own mutator included."""
    for obj in gc.get_objects():
        if (isinstance(obj, types.FunctionType)
                and (obj.__module__ or "").partition(".")[0] == "protocol"):
            atheris.instrument_func(obj)


def run_atheris(runs: int, seed: int, crash_dir: Path | None, as_json: bool) -> FuzzReport:
    """Coverage-guided; libFuzzer ends the process itself, so the report is printed on the last
    input rather than returned."""
    import atheris  # noqa: PLC0415 - optional dependency

    report = FuzzReport("atheris")
    target = Target(report, crash_dir)
    corpus = seed_frames()
    rng = random.Random(seed)
    t0 = time.monotonic()

    def one_input(data: bytes) -> None:
        target(data)
        if report.inputs >= runs:
            report.seconds = time.monotonic() - t0
            report.peak_rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            _print(report, as_json)
            sys.stdout.flush()
            import os  # noqa: PLC0415

            os._exit(1 if report.crashes else 0)

    def custom_mutator(data: bytes, max_size: int, fuzz_seed: int) -> bytes:
        if rng.random() < 0.5:
            return mutate(rng, corpus)[:max_size]
        mutated = atheris.Mutate(data, max_size)
        return refit(mutated)[:max_size] if rng.random() < 0.5 else mutated

    _instrument_protocol(atheris)
    atheris.Setup([sys.argv[0], f"-runs={runs + 10}", f"-seed={seed or 1}",
                   "-max_len=1024"], one_input, custom_mutator=custom_mutator)
    atheris.Fuzz()
    return report  # pragma: no cover - Fuzz() does not return


def _print(report: FuzzReport, as_json: bool) -> None:
    if as_json:
        print(json.dumps(report.as_dict()))
        return
    print(f"engine {report.engine}: {report.inputs} inputs in {report.seconds:.1f} s, "
          f"{report.frames_decoded} frames decoded, errors {report.errors_by_kind}, "
          f"crashes {report.crashes}, peak RSS {report.peak_rss_kib / 1024:.1f} MiB")
    for line in report.crash_files:
        print(f"  {line}")


def main(runs: int, engine: str, seed: int, crash_dir: Path | None, as_json: bool) -> int:
    if engine == "atheris":
        try:
            import atheris  # noqa: F401, PLC0415
        except ImportError:
            print("atheris is not installed (pip install '.[fuzz]'); use --engine random",
                  file=sys.stderr)
            return 2
        run_atheris(runs, seed, crash_dir, as_json)
    report = run_random(runs, seed, crash_dir)
    _print(report, as_json)
    return 1 if report.crashes else 0
