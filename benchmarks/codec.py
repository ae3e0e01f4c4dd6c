"""Codec: our frame encoder and streaming decoder against pymavlink (MAVLink 2) in the same run.

Like for like: a TELEMETRY frame (42-byte payload, 51 bytes on the wire) against MAVLink 2
ATTITUDE (28-byte payload, 40 bytes on the wire), both encoded from ready message objects and
decoded into typed message objects. Ours: ``FrameEncoder.encode(msg)`` (sequence number and
counters included) and ``StreamDecoder.feed(chunk)``; pymavlink: ``msg.pack(mav)`` (what
``MAVLink.send`` does, without the file write and its own sequence bookkeeping, so if anything
the peer is favoured) and ``MAVLink.parse_buffer(chunk)`` / ``parse_char(byte)``. Each side
cycles through 1000 distinct messages so no value is cached. Both decoders' outputs are
checked against what was encoded before anything is timed.
"""

from __future__ import annotations

import os
import random
from time import perf_counter
from typing import Any

from benchmarks.report import Section
from benchmarks.timing import (
    best_ratio,
    calibrate,
    interleave,
    paired_ratio,
    progress,
    rate_summary,
)
from protocol import (
    Ack,
    DeviceStatus,
    Event,
    Frame,
    FrameEncoder,
    Heartbeat,
    MoveProgress,
    ResultCode,
    SimTruth,
    StreamDecoder,
    Telemetry,
)
from protocol.framing import C_FRAME_PATH, PyFrameEncoder, PyStreamDecoder
from protocol.samples import realistic

TARGET_RATIO = 5.0  # encode
TARGET_DECODE_RATIO = 6.0  # issue 17: decode keeps a clear margin over encode's target
CHUNK = 4096
DISTINCT = 1000


def _pymavlink() -> Any:
    """pymavlink's MAVLink 2 common dialect (the variable must be set before the import)."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink.dialects.v20 import common

    return common


class _NullFile:
    def write(self, data: bytes) -> None:
        pass


# --- the messages ---------------------------------------------------------------------------

def telemetry_messages(n: int = DISTINCT, seed: int = 1) -> list[Telemetry]:
    """Distinct, plausible TELEMETRY messages (a robot driving straight at 0.48 m/s)."""
    rng = random.Random(seed)
    base = next(m for m in realistic() if isinstance(m, Telemetry))
    out = []
    for i in range(n):
        out.append(base._replace(time_ms=81_250 + 10 * i, yaw_mdeg=rng.randint(-3000, 3000),
                                 yaw_rate_mdeg_s=rng.randint(-2000, 2000),
                                 meas_left_mm_s=rng.randint(460, 500),
                                 meas_right_mm_s=rng.randint(460, 500),
                                 pid_error_mdeg=rng.randint(-3000, 3000),
                                 pid_output_um_s=rng.randint(-20000, 20000),
                                 x_mm=4_210 + 5 * i, y_mm=rng.randint(-60, 60),
                                 theta_mdeg=rng.randint(-3000, 3000)))
    return out


def attitude_messages(mav: Any, n: int = DISTINCT, seed: int = 1) -> list[Any]:
    rng = random.Random(seed)
    return [mav.MAVLink_attitude_message(81_250 + 10 * i, rng.uniform(-0.1, 0.1),
                                         rng.uniform(-0.1, 0.1), rng.uniform(-3, 3),
                                         rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5),
                                         rng.uniform(-0.5, 0.5)) for i in range(n)]


def mixed_stream(seconds: float, seed: int = 2) -> tuple[bytes, int]:
    """A device's stream: TELEMETRY 100 Hz, SIM_TRUTH 50 Hz, HEARTBEAT 10 Hz, MOVE_PROGRESS
    10 Hz, IN_PROGRESS ACKs and DEVICE_STATUS 1 Hz, an EVENT every 10 s (text: the decoder's
    general path). Returns the bytes and the number of frames."""
    rng = random.Random(seed)
    tel = telemetry_messages(200, seed)
    samples = {type(m): m for m in realistic()}
    enc = FrameEncoder()
    parts: list[bytes] = []
    for k in range(int(seconds * 100)):
        t = 81_000 + 10 * k
        parts.append(enc.encode(tel[k % len(tel)]._replace(time_ms=t)))
        if k % 2 == 0:
            parts.append(enc.encode(samples[SimTruth]._replace(
                time_ms=t, x_um=4_000_000 + 4_800 * k, yaw_rate_mdeg_s=rng.randint(-900, 900))))
        if k % 10 == 0:
            parts.append(enc.encode(Heartbeat(t, t - 60, 2, 0x23)))
            parts.append(enc.encode(samples[MoveProgress]._replace(progress_permille=k % 1000,
                                                                   distance_mm=48 * k // 10)))
        if k % 100 == 0:
            parts.append(enc.encode(Ack(17, 0x10, int(ResultCode.IN_PROGRESS), k // 100 % 100,
                                        255, 0)))
            parts.append(enc.encode(samples[DeviceStatus]._replace(time_ms=t, frames_rx=k)))
        if k % 1000 == 0:
            parts.append(enc.encode(Event(t, 0, 2, k, "calibration done")))
    return b"".join(parts), len(parts)


def _chunks(data: bytes, size: int) -> list[bytes]:
    return [data[i:i + size] for i in range(0, len(data), size)]


# --- correctness first ----------------------------------------------------------------------

def _check(mav: Any, tel: list[Telemetry], att: list[Any]) -> None:
    enc = FrameEncoder()
    wire = b"".join(enc.encode(m) for m in tel)
    got = [i.msg for i in StreamDecoder().feed(wire) if isinstance(i, Frame)]
    if got != tel:
        raise AssertionError("our decoder did not return the TELEMETRY messages encoded")
    parser = mav.MAVLink(_NullFile())
    buf = b"".join(m.pack(parser) for m in att)
    back = parser.parse_buffer(buf) or []
    if len(back) != len(att) or back[7].time_boot_ms != att[7].time_boot_ms:
        raise AssertionError("pymavlink did not return the ATTITUDE messages encoded")


def _pymavlink_wire(mav: Any, att: list[Any], repeat: int) -> bytes:
    """ATTITUDE frames with sequence numbers counting up (as a real sender's)."""
    sender = mav.MAVLink(_NullFile(), srcSystem=1, srcComponent=1)
    out = []
    for _ in range(repeat):
        for m in att:
            out.append(m.pack(sender))
            sender.seq = (sender.seq + 1) % 256
    return b"".join(out)


# --- floors: the C calls alone ---------------------------------------------------------------

def encode_floor(msgs: list[Telemetry], loops: int) -> float:
    """Our encoder's C calls alone (struct pack, CRC, COBS, the concatenations), no Python
    bookkeeping: the fastest any pure-Python encoder of this format built on them can be."""
    from binascii import crc_hqx
    from struct import Struct

    from cobs import cobs

    header = bytes((1, Telemetry.MSG_ID, 0, 0, Telemetry._struct.size))
    pack, pack_crc, cobs_encode = Telemetry._struct.pack, Struct("<H").pack, cobs.encode
    t0 = perf_counter()
    for _ in range(loops):
        for m in msgs:
            body = header + pack(*m[:])
            cobs_encode(body + pack_crc(crc_hqx(body, 0xFFFF))) + b"\x00"
    return loops * len(msgs) / (perf_counter() - t0)


def decode_floor(chunks: list[bytes], expect: int) -> float:
    """Our decoder's C calls alone (split, COBS, CRC, unpack, the two tuples), no checks."""
    from binascii import crc_hqx

    from cobs import cobs

    cobs_decode, new, unpack = cobs.decode, tuple.__new__, Telemetry._struct.unpack_from
    got = 0
    t0 = perf_counter()
    tail = b""
    for c in chunks:
        parts = (tail + c).split(b"\x00")
        tail = parts.pop()
        for part in parts:
            raw = cobs_decode(part)
            _ = crc_hqx(raw[:-2], 0xFFFF) == raw[-2] | (raw[-1] << 8)
            new(Frame, (new(Telemetry, unpack(raw, 5)), raw[2], raw[3], part))
            got += 1
    dt = perf_counter() - t0
    if got != expect:
        raise AssertionError(f"floor decoded {got} of {expect}")
    return got / dt


# --- the cases ------------------------------------------------------------------------------

def run(quick: bool) -> Section:
    mav = _pymavlink()
    sec = Section("codec", "Codec: ours against pymavlink (MAVLink 2)")
    tel = telemetry_messages()
    att = attitude_messages(mav)
    _check(mav, tel, att)
    rounds = 6 if quick else 30
    batch_s = 0.03 if quick else 0.05
    wire_tel = FrameEncoder().encode(tel[0])
    wire_att = att[0].pack(mav.MAVLink(_NullFile()))

    # encode ------------------------------------------------------------------------------
    def ours_encode(n: int, cls: type = FrameEncoder) -> float:
        enc = cls()
        f = enc.encode
        msgs = tel
        loops = max(1, n // len(msgs))
        t0 = perf_counter()
        for _ in range(loops):
            for m in msgs:
                f(m)
        return loops * len(msgs) / (perf_counter() - t0)

    def peer_encode(n: int) -> float:
        sender = mav.MAVLink(_NullFile(), srcSystem=1, srcComponent=1)
        msgs = att
        loops = max(1, n // len(msgs))
        t0 = perf_counter()
        for _ in range(loops):
            for m in msgs:
                m.pack(sender)
        return loops * len(msgs) / (perf_counter() - t0)

    progress("codec: encode")
    n_ours = calibrate(ours_encode, batch_s, start=DISTINCT)
    n_peer = calibrate(peer_encode, batch_s, start=DISTINCT)
    floor_loops = max(1, n_ours // DISTINCT)
    enc_rates = interleave({"ours": lambda: ours_encode(n_ours),
                            "pymavlink": lambda: peer_encode(n_peer),
                            "floor": lambda: encode_floor(tel, floor_loops),
                            "pure": lambda: ours_encode(n_ours, PyFrameEncoder)}, rounds)
    enc_ratio = best_ratio(enc_rates["ours"], enc_rates["pymavlink"])

    # decode, 4 KiB chunks ----------------------------------------------------------------
    reps = 8 if quick else 20
    our_stream = b"".join(FrameEncoder().encode(m) for m in tel * reps)
    peer_stream = _pymavlink_wire(mav, att, reps)
    our_chunks, peer_chunks = _chunks(our_stream, CHUNK), _chunks(peer_stream, CHUNK)
    n_frames = len(tel) * reps

    def ours_decode(chunks: list[bytes], expect: int, cls: type = StreamDecoder) -> float:
        dec = cls()
        feed = dec.feed
        got = 0
        t0 = perf_counter()
        for c in chunks:
            got += len(feed(c))
        dt = perf_counter() - t0
        if got != expect or dec.stats.errors or dec.stats.seq_gaps:
            raise AssertionError(f"decoded {got} of {expect} frames")
        return got / dt

    def peer_decode(chunks: list[bytes], expect: int) -> float:
        parser = mav.MAVLink(_NullFile())
        parse = parser.parse_buffer
        got = 0
        t0 = perf_counter()
        for c in chunks:
            msgs = parse(c)
            if msgs:
                got += len(msgs)
        dt = perf_counter() - t0
        if got != expect:
            raise AssertionError(f"pymavlink decoded {got} of {expect} frames")
        return got / dt

    progress("codec: decode (4 KiB chunks)")
    dec_rates = interleave({"ours": lambda: ours_decode(our_chunks, n_frames),
                            "pymavlink": lambda: peer_decode(peer_chunks, n_frames),
                            "floor": lambda: decode_floor(our_chunks, n_frames),
                            "pure": lambda: ours_decode(our_chunks, n_frames, PyStreamDecoder)},
                           rounds)
    dec_ratio = best_ratio(dec_rates["ours"], dec_rates["pymavlink"])

    # decode, 1-byte chunks ---------------------------------------------------------------
    n_bytes = 200 if quick else 2000  # frames fed byte by byte
    our_bytes = [our_stream[i:i + 1] for i in range(n_bytes * len(wire_tel))]
    peer_bytes = [peer_stream[i:i + 1] for i in range(n_bytes * len(wire_att))]

    def peer_decode_bytes() -> float:
        parser = mav.MAVLink(_NullFile())
        parse = parser.parse_char
        got = 0
        t0 = perf_counter()
        for c in peer_bytes:
            if parse(c) is not None:
                got += 1
        dt = perf_counter() - t0
        if got != n_bytes:
            raise AssertionError(f"pymavlink decoded {got} of {n_bytes} frames byte by byte")
        return got / dt

    progress("codec: decode (1-byte chunks)")
    byte_rates = interleave({"ours": lambda: ours_decode(our_bytes, n_bytes),
                             "pymavlink": peer_decode_bytes}, max(3, rounds // 3))

    # the realistic mixed stream ----------------------------------------------------------
    progress("codec: mixed stream")
    stream, n_mixed = mixed_stream(10 if quick else 30)
    mixed_chunks = _chunks(stream, CHUNK)
    mixed_rates = interleave({"mixed": lambda: ours_decode(mixed_chunks, n_mixed),
                              "telemetry": lambda: ours_decode(our_chunks, n_frames)},
                             max(3, rounds // 3))
    mixed_best = max(mixed_rates["mixed"])
    mean_frame = len(stream) / n_mixed

    # figures -----------------------------------------------------------------------------
    path = ("C frame path (protocol._cframe)" if C_FRAME_PATH else
            "WARNING: protocol._cframe is not built, so this is the pure-Python path")
    sec.add("encode_ratio_vs_pymavlink", "encode rate, ours / pymavlink", enc_ratio, "x",
            f"FrameEncoder.encode(TELEMETRY) vs ATTITUDE.pack(mav), ready messages, {path}; "
            f"best of {rounds} interleaved rounds each (median of per-round ratios "
            f"{paired_ratio(enc_rates['ours'], enc_rates['pymavlink']):.2f}x)",
            (">=", TARGET_RATIO))
    sec.add("decode_ratio_vs_pymavlink", "decode rate (4 KiB chunks), ours / pymavlink",
            dec_ratio, "x",
            "StreamDecoder.feed vs MAVLink.parse_buffer on 4 KiB chunks of the same number of "
            f"frames, into typed messages, {path}; best of {rounds} interleaved rounds each "
            "(median of per-round ratios "
            f"{paired_ratio(dec_rates['ours'], dec_rates['pymavlink']):.2f}x)",
            (">=", TARGET_DECODE_RATIO))
    sec.add("encode_pure_ratio_vs_pymavlink", "encode rate, pure-Python fallback / pymavlink",
            best_ratio(enc_rates["pure"], enc_rates["pymavlink"]), "x",
            "PyFrameEncoder (the path without protocol._cframe), same rounds; the C path is "
            f"{best_ratio(enc_rates['ours'], enc_rates['pure']):.2f}x it")
    sec.add("decode_pure_ratio_vs_pymavlink",
            "decode rate (4 KiB chunks), pure-Python fallback / pymavlink",
            best_ratio(dec_rates["pure"], dec_rates["pymavlink"]), "x",
            "PyStreamDecoder (the path without protocol._cframe), same rounds; the C path is "
            f"{best_ratio(dec_rates['ours'], dec_rates['pure']):.2f}x it")
    sec.add("encode_floor_ratio_vs_pymavlink", "encode: C calls alone / pymavlink",
            best_ratio(enc_rates["floor"], enc_rates["pymavlink"]), "x",
            "struct pack + crc_hqx + COBS + concatenations with no Python bookkeeping: the "
            "ceiling of a pure-Python encoder on these primitives; the pure-Python fallback "
            f"reaches {best_ratio(enc_rates['pure'], enc_rates['floor']):.2f} of it")
    sec.add("decode_floor_ratio_vs_pymavlink", "decode: C calls alone / pymavlink",
            best_ratio(dec_rates["floor"], dec_rates["pymavlink"]), "x",
            "split + COBS + crc_hqx + unpack + the two tuples, no checks or counting; the "
            "pure-Python fallback reaches "
            f"{best_ratio(dec_rates['pure'], dec_rates['floor']):.2f} of it")
    sec.add("encode_rate", "encode rate, ours (best round)", max(enc_rates["ours"]), "msg/s",
            f"pymavlink best {max(enc_rates['pymavlink']):,.0f} msg/s")
    sec.add("decode_rate", "decode rate 4 KiB chunks, ours (best round)",
            max(dec_rates["ours"]), "msg/s",
            f"pymavlink best {max(dec_rates['pymavlink']):,.0f} msg/s")
    sec.add("decode_1byte_rate", "decode rate fed 1 byte per call, ours (best)",
            max(byte_rates["ours"]), "msg/s",
            f"pymavlink parse_char per byte: best {max(byte_rates['pymavlink']):,.0f} msg/s")
    sec.add("decode_1byte_ratio_vs_pymavlink", "decode 1 byte per call, ours / pymavlink",
            best_ratio(byte_rates["ours"], byte_rates["pymavlink"]), "x",
            "feed(1 byte) vs parse_char(1 byte), best of interleaved rounds")
    sec.add("decode_1byte_vs_4k", "ours: 1-byte chunks / 4 KiB chunks",
            max(byte_rates["ours"]) / max(dec_rates["ours"]), "x",
            "best rates; pymavlink's parse_char/parse_buffer: "
            f"{max(byte_rates['pymavlink']) / max(dec_rates['pymavlink']):.2f}x")
    sec.add("mixed_stream_rate", "decode a realistic mixed stream, 4 KiB chunks",
            mixed_best, "frames/s",
            f"TELEMETRY 100 Hz + SIM_TRUTH 50 Hz + HEARTBEAT/MOVE_PROGRESS 10 Hz + ACK/"
            f"DEVICE_STATUS 1 Hz + EVENT; {n_mixed} frames, mean {mean_frame:.1f} B/frame = "
            f"{mixed_best * mean_frame / 1e6:.1f} MB/s; "
            f"{best_ratio(mixed_rates['mixed'], mixed_rates['telemetry']):.2f}x the "
            "telemetry-only rate (smaller frames on average)")
    sec.details = {
        "encode_rates": {k: rate_summary(v) for k, v in enc_rates.items()},
        "decode_4k_rates": {k: rate_summary(v) for k, v in dec_rates.items()},
        "decode_1byte_rates": {k: rate_summary(v) for k, v in byte_rates.items()},
        "mixed_rates": {k: rate_summary(v) for k, v in mixed_rates.items()},
        "wire_bytes": {"telemetry": len(wire_tel), "attitude": len(wire_att)},
        "pymavlink_crc": type(mav.x25crc(b"")).__name__,
        "mixed_stream": {"frames": n_mixed, "bytes": len(stream)},
    }
    for what, rates, ratio, target in (("Encode", enc_rates, enc_ratio, TARGET_RATIO),
                                       ("Decode", dec_rates, dec_ratio, TARGET_DECODE_RATIO)):
        if ratio >= target or C_FRAME_PATH:
            continue
        ours_ns, floor_ns = 1e9 / max(rates["ours"]), 1e9 / max(rates["floor"])
        sec.notes.append(
            f"{what} misses {target:g}x by {100 * (1 - ratio / target):.0f} %. Its C "
            f"calls alone take {floor_ns:.0f} ns of our {ours_ns:.0f} ns per frame "
            f"({100 * floor_ns / ours_ns:.0f} %) and would reach only "
            f"{best_ratio(rates['floor'], rates['pymavlink']):.2f}x of pymavlink with no Python "
            f"at all; the Python around them costs {ours_ns - floor_ns:.0f} ns. Closing the gap "
            "needs fewer or cheaper C steps (a C extension for the frame), not more Python "
            "tuning.")
    crc_note = ("pymavlink computes its CRC with its `fastcrc` dependency (Rust)"
                if "fast" in sec.details["pymavlink_crc"] else "pymavlink's CRC is pure Python")
    sec.notes.append(
        f"Peer: pymavlink {_version('pymavlink')}, MAVLink 2 (`MAVLINK20=1`), "
        f"`pymavlink.dialects.v20.common`; {crc_note}. Wire sizes: TELEMETRY "
        f"{len(wire_tel)} B, ATTITUDE {len(wire_att)} B. Rates per message, not per byte.")
    return sec


def _version(name: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "?"


__all__ = ["mixed_stream", "run", "telemetry_messages"]
