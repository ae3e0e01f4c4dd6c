"""Fuzz the firmware's C decoder: ``python -m protocol cfuzz --runs N --cross-check M``.

The C harness (firmware/fuzz/fuzz_harness.c, built by ``make firmware`` under
UndefinedBehaviorSanitizer with ziglang's cc, and under AddressSanitizer with a system gcc or
clang where there is one) carries a bit-for-bit port of :func:`protocol.fuzz.mutate` and of
Python's Mersenne Twister, so ``gen SEED N`` checks the very inputs that ``mutate`` draws from
``random.Random(SEED)`` at C speed; :func:`engine_matches` proves the port against Python. The
cross-check streams inputs (length-prefixed, on stdin) to the harness's ``check`` mode and
compares, input by input, its outcomes and counters with :class:`protocol.StreamDecoder`'s:
the same frames (message, seq, flags), the same error kinds in the same order, the same stats,
and the same COBS encoding and decoding as the ``cobs`` package.

Inputs that crash a harness are saved (by default to firmware/fuzz/regressions/, which the test
suite replays through both harnesses and the cross-check).
"""

from __future__ import annotations

import json
import os
import random
import struct
import subprocess
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from cobs import cobs

from protocol.codec import decode_payload
from protocol.errors import FrameError
from protocol.framing import Frame, StreamDecoder
from protocol.fuzz import mutate, seed_frames
from protocol.schema import REGISTRY

ROOT = Path(__file__).resolve().parent.parent
HOST_BUILD = ROOT / "firmware" / "build" / "host"
HARNESSES = {"ubsan": HOST_BUILD / "fuzz_ubsan", "asan": HOST_BUILD / "fuzz_asan"}
REGRESSIONS = ROOT / "firmware" / "fuzz" / "regressions"

#: gp_outcome_t values (firmware/protocol/gp_frame.h) -> protocol.errors kinds
_KINDS = {1: "frame", 2: "crc", 3: "framing", 4: "length", 5: "version", 6: "unknown_id"}
_STATS = ("bytes", "frames", "crc_errors", "framing_errors", "length_errors", "unknown_ids",
          "version_errors", "seq_gaps", "seq_repeats")
_U32 = struct.Struct("<I")
_I32 = struct.Struct("<i")
_TEXT = {d.msg_id: [(sum(g.size for g in d.fields[:i]), f.size)
                    for i, f in enumerate(d.fields) if f.is_text] for d in REGISTRY.values()}


class CFuzzError(Exception):
    """The harness is missing, or answered with something that is not a result."""


@dataclass
class CFuzzReport:
    harness: str
    seed: int = 0
    inputs: int = 0
    frames_decoded: int = 0
    errors_by_kind: dict[str, int] = field(default_factory=dict)
    crashed: bool = False
    crash_file: str = ""
    detail: str = ""
    cross_checked: int = 0
    mismatches: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def ok(self) -> bool:
        return not self.crashed and not self.mismatches


def available() -> dict[str, Path]:
    """The harnesses that have been built (ASan needs a system compiler)."""
    return {name: path for name, path in HARNESSES.items() if path.exists()}


def records(inputs: Iterable[bytes]) -> bytes:
    """Inputs in the harness's framing: each a u32 little-endian length and its bytes."""
    return b"".join(_U32.pack(len(d)) + d for d in inputs)


def _env(crash_file: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = "abort_on_error=1:detect_leaks=0"
    env["UBSAN_OPTIONS"] = "halt_on_error=1:print_stacktrace=1"
    if crash_file is not None:
        crash_file.parent.mkdir(parents=True, exist_ok=True)
        env["GP_FUZZ_CRASH_FILE"] = str(crash_file)
    return env


def _crash(report: CFuzzReport, proc: subprocess.CompletedProcess[bytes],
           crash_file: Path | None) -> None:
    report.crashed = True
    tail = proc.stderr.decode("utf-8", "replace").strip().splitlines()[-12:]
    report.detail = f"exit status {proc.returncode}: " + "\n".join(tail)
    if crash_file is not None and crash_file.exists():
        report.crash_file = str(crash_file)


def run_generated(harness: Path, runs: int, seed: int,
                  crash_dir: Path | None = None) -> CFuzzReport:
    """``runs`` inputs of ``mutate(random.Random(seed), seed_frames())`` through the harness."""
    report = CFuzzReport(harness.name, seed=seed)
    crash_file = None if crash_dir is None else crash_dir / f"crash-{harness.name}-{seed}.bin"
    t0 = time.monotonic()
    proc = subprocess.run([str(harness), "gen", str(seed), str(runs)],
                          input=records(seed_frames()), capture_output=True,
                          env=_env(crash_file), check=False)
    report.seconds = time.monotonic() - t0
    if proc.returncode != 0:
        _crash(report, proc, crash_file)
        return report
    summary = json.loads(proc.stdout)
    report.inputs = summary["inputs"]
    report.frames_decoded = summary["frames_decoded"]
    report.errors_by_kind = summary["errors_by_kind"]
    return report


def generated_inputs(harness: Path, runs: int, seed: int) -> list[bytes]:
    """The first ``runs`` inputs the harness's port of mutate() draws for ``seed``."""
    proc = subprocess.run([str(harness), "gen", str(seed), str(runs), str(runs)],
                          input=records(seed_frames()), capture_output=True, env=_env(None),
                          check=False)
    if proc.returncode != 0:
        raise CFuzzError(f"{harness.name} gen failed: {proc.stderr[-500:]!r}")
    out, pos, inputs = proc.stdout, 0, []
    for _ in range(runs):
        (n,) = _U32.unpack_from(out, pos)
        inputs.append(out[pos + 4:pos + 4 + n])
        pos += 4 + n
    return inputs


def engine_matches(harness: Path, runs: int, seed: int) -> int | None:
    """The index of the first input where the C port of mutate() differs from Python's, or
    ``None`` when all ``runs`` are identical."""
    rng = random.Random(seed)
    corpus = seed_frames()
    for i, got in enumerate(generated_inputs(harness, runs, seed)):
        if got != mutate(rng, corpus):
            return i
    return None


# --- the cross-check ----------------------------------------------------------------------------


def _canonical(msg_id: int, payload: bytes) -> bytes:
    """A payload as a receiver holds it: cut or zero-filled to the table's size, text cut at
    its first NUL (what the C decoder keeps, and what Python's str fields mean)."""
    size = REGISTRY[msg_id].size
    out = bytearray(payload[:size].ljust(size, b"\x00"))
    for offset, n in _TEXT[msg_id]:
        text = out[offset:offset + n]
        cut = text.find(0)
        if cut >= 0:
            out[offset + cut:offset + n] = bytes(n - cut)
    return bytes(out)


def python_result(data: bytes) -> tuple[list[tuple[Any, ...]], tuple[int, ...], bytes,
                                        bytes | None]:
    """What the reference does with ``data``: outcomes, counters, COBS encode and decode."""
    dec = StreamDecoder()
    outcomes: list[tuple[Any, ...]] = []
    for item in dec.feed(data):
        if isinstance(item, Frame):
            raw = cobs.decode(item.encoded)
            outcomes.append(("frame", raw[1], item.seq, item.flags,
                             _canonical(raw[1], raw[5:-2]), item.msg))
        else:
            assert isinstance(item, FrameError)
            outcomes.append((item.kind,))
    stats = dec.stats.as_dict()
    try:
        decoded: bytes | None = cobs.decode(data)
    except cobs.DecodeError:
        decoded = None
    return outcomes, tuple(stats[k] for k in _STATS), cobs.encode(data), decoded


def _parse(out: bytes, pos: int) -> tuple[list[tuple[Any, ...]], tuple[int, ...], bytes,
                                          bytes | None, int]:
    (count,) = _U32.unpack_from(out, pos)
    pos += 4
    outcomes: list[tuple[Any, ...]] = []
    for _ in range(count):
        kind = _KINDS.get(out[pos])
        if kind is None:
            raise CFuzzError(f"outcome kind {out[pos]} at byte {pos}")
        pos += 1
        if kind == "frame":
            msg_id, seq, flags = out[pos], out[pos + 1], out[pos + 2]
            pos += 3
            size = REGISTRY[msg_id].size
            outcomes.append(("frame", msg_id, seq, flags, out[pos:pos + size]))
            pos += size
        else:
            outcomes.append((kind,))
    stats = struct.unpack_from("<9I", out, pos)
    pos += 36
    (n,) = _U32.unpack_from(out, pos)
    encoded = out[pos + 4:pos + 4 + n]
    pos += 4 + n
    (d,) = _I32.unpack_from(out, pos)
    pos += 4
    decoded = None if d < 0 else out[pos:pos + d]
    pos += max(d, 0)
    return outcomes, stats, encoded, decoded, pos


def _compare(data: bytes, c: tuple[Any, ...]) -> str | None:
    """How the C result ``c`` differs from the reference's on ``data``, or None."""
    c_out, c_stats, c_enc, c_dec = c
    p_out, p_stats, p_enc, p_dec = python_result(data)
    if len(c_out) != len(p_out):
        return (f"{len(c_out)} outcomes, Python {len(p_out)}: C {[o[0] for o in c_out]}, "
                f"Python {[o[0] for o in p_out]}")
    for i, (co, po) in enumerate(zip(c_out, p_out, strict=True)):
        if co[0] != po[0]:
            return f"outcome {i}: C {co[0]}, Python {po[0]}"
        if co[0] == "frame":
            if co[1:4] != po[1:4]:
                return f"outcome {i}: C id/seq/flags {co[1:4]}, Python {po[1:4]}"
            if co[4] != po[4]:
                return f"outcome {i}: payload C {co[4].hex()}, Python {po[4].hex()}"
            if decode_payload(co[1], co[4]) != po[5]:
                return f"outcome {i}: C's payload decodes to another message than {po[5]!r}"
    if c_stats != p_stats:
        return f"stats C {dict(zip(_STATS, c_stats, strict=True))}, Python " \
               f"{dict(zip(_STATS, p_stats, strict=True))}"
    if c_enc != p_enc:
        return f"COBS encode C {c_enc.hex()}, cobs package {p_enc.hex()}"
    if c_dec != p_dec:
        return f"COBS decode C {None if c_dec is None else c_dec.hex()}, cobs package " \
               f"{None if p_dec is None else p_dec.hex()}"
    return None


def cross_check(harness: Path, inputs: Sequence[bytes], crash_dir: Path | None = None,
                batch: int = 20_000) -> CFuzzReport:
    """Every input through the harness's ``check`` mode and through StreamDecoder."""
    report = CFuzzReport(harness.name)
    crash_file = None if crash_dir is None else crash_dir / f"crash-{harness.name}-check.bin"
    t0 = time.monotonic()
    for start in range(0, len(inputs), batch):
        chunk = inputs[start:start + batch]
        proc = subprocess.run([str(harness), "check"], input=records(chunk),
                              capture_output=True, env=_env(crash_file), check=False)
        if proc.returncode != 0:
            _crash(report, proc, crash_file)
            break
        pos = 0
        for i, data in enumerate(chunk):
            *c, pos = _parse(proc.stdout, pos)
            report.inputs += 1
            why = _compare(data, tuple(c))
            if why is None:
                continue
            report.mismatches.append(f"input {start + i} ({data[:64].hex()}"
                                     f"{'...' if len(data) > 64 else ''}): {why}")
            if crash_dir is not None and len(report.mismatches) <= 20:
                crash_dir.mkdir(parents=True, exist_ok=True)
                (crash_dir / f"mismatch-{start + i:08d}.bin").write_bytes(data)
        if pos != len(proc.stdout):
            raise CFuzzError(f"{len(proc.stdout) - pos} bytes of harness output left over")
    report.cross_checked = report.inputs
    report.seconds = time.monotonic() - t0
    return report


def regression_inputs(directory: Path = REGRESSIONS) -> list[tuple[str, bytes]]:
    """The kept inputs (every file of the directory but its README), by name."""
    if not directory.is_dir():
        return []
    return [(p.name, p.read_bytes()) for p in sorted(directory.iterdir())
            if p.is_file() and not p.name.startswith("README")]


def main(runs: int, cross: int, seed: int, crash_dir: Path | None, as_json: bool) -> int:
    found = available()
    if "ubsan" not in found:
        print("no fuzz harness: run `make firmware` first", file=sys.stderr)
        return 2
    if "asan" not in found:
        print("AddressSanitizer: skipped (no system gcc or clang built fuzz_asan; ziglang's cc "
              "does not link the ASan run-time)", file=sys.stderr)
    crash_dir = REGRESSIONS if crash_dir is None else crash_dir
    reports = []
    rng = random.Random(seed)
    corpus = seed_frames()
    cross_inputs = [mutate(rng, corpus) for _ in range(cross)]
    kept = [data for _, data in regression_inputs()]
    for path in found.values():
        reports.append(run_generated(path, runs, seed, crash_dir))
        reports.append(cross_check(path, kept + cross_inputs, crash_dir))
    ok = all(r.ok for r in reports)
    for r in reports:
        if as_json:
            print(json.dumps(r.as_dict()))
            continue
        what = (f"cross-checked {r.cross_checked} inputs against StreamDecoder"
                if r.cross_checked else f"{r.inputs} inputs (seed {r.seed}), "
                f"{r.frames_decoded} frames decoded, errors {r.errors_by_kind}")
        status = "CRASH" if r.crashed else f"{len(r.mismatches)} MISMATCHES" if r.mismatches \
            else "ok"
        print(f"{r.harness}: {what} in {r.seconds:.1f} s: {status}")
        if r.crashed:
            print(f"  {r.detail}\n  input saved to {r.crash_file or '(not saved)'}")
        for line in r.mismatches[:10]:
            print(f"  {line}")
    return 0 if ok else 1
