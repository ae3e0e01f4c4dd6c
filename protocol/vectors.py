"""The test-vector file (protocol/vectors.json): generation and checking (format in SPEC.md)."""

from __future__ import annotations

import json
from binascii import crc_hqx
from pathlib import Path
from typing import Any

from cobs import cobs

from protocol import messages as m
from protocol.constants import CRC_INIT, MAX_ENCODED, MAX_PAYLOAD, PROTOCOL_MAJOR, PROTOCOL_MINOR
from protocol.errors import FrameError, ProtocolError
from protocol.framing import Frame, StreamDecoder, encode_frame, encode_raw_frame
from protocol.hashing import schema_hash
from protocol.samples import extreme, realistic
from protocol.schema import REGISTRY, Message

VECTORS_PATH = Path(__file__).with_name("vectors.json")
FORMAT = "gyrobot-protocol-vectors"
FORMAT_VERSION = 1


def _outcome(item: Frame | FrameError) -> dict[str, Any]:
    if isinstance(item, Frame):
        return {"message": item.msg.DEF.name, "seq": item.seq, "flags": item.flags,
                "fields": item.msg.as_dict()}
    return {"error": item.kind}


def _msg_outcome(msg: Message, seq: int, flags: int) -> dict[str, Any]:
    return {"message": msg.DEF.name, "seq": seq, "flags": flags | (1 if msg.DEF.sim_only else 0),
            "fields": msg.as_dict()}


def _encode_vector(name: str, msg: Message, seq: int, flags: int = 0) -> dict[str, Any]:
    wire = encode_frame(msg, seq, flags)
    return {"name": name, "kind": "encode", "message": msg.DEF.name, "msg_id": msg.MSG_ID,
            "seq": seq, "flags": flags, "fields": msg.as_dict(), "wire": wire.hex(),
            "expect": [_msg_outcome(msg, seq, flags)]}


def _decode_vector(name: str, wire: bytes, expect: list[dict[str, Any]], note: str,
                   stats: dict[str, int] | None = None) -> dict[str, Any]:
    vec: dict[str, Any] = {"name": name, "kind": "decode", "note": note, "wire": wire.hex(),
                           "expect": expect}
    if stats is not None:
        vec["stats"] = stats
    return vec


def build_vectors() -> dict[str, Any]:
    """The whole vectors document, deterministically."""
    vectors: list[dict[str, Any]] = []
    for i, msg in enumerate(realistic()):
        vectors.append(_encode_vector(f"{msg.DEF.name}/realistic", msg, (i * 37) & 0xFF))
    for which in ("min", "max", "zero"):
        for msg in extreme(which):
            vectors.append(_encode_vector(f"{msg.DEF.name}/{which}", msg,
                                          {"min": 0, "max": 255, "zero": 0}[which]))
    hb = m.Heartbeat(1000, 990, 0, 0)
    retry = m.CmdStop(300)
    vectors.append(_encode_vector("CMD_STOP/retransmit-flag", retry, 9, 0x02))

    good = encode_frame(hb, 1)
    bad_crc = encode_raw_frame(1, 0x03, 1, 0, m.Heartbeat(1000, 990, 0, 0).DEF.layout.pack(
        1000, 990, 0, 0), crc_xor=0x0001)
    vectors.append(_decode_vector("invalid/bad-crc", bad_crc, [{"error": "crc"}],
                                  "HEARTBEAT with the CRC's low bit flipped"))
    flipped = bytearray(good)
    flipped[3] ^= 0x10
    vectors.append(_decode_vector("invalid/bit-flip-in-payload", bytes(flipped),
                                  [{"error": "crc"}], "one payload bit flipped after COBS"))
    payload = m.CmdStraight(5, 1000, 200).DEF.layout.pack(5, 1000, 200)
    vectors.append(_decode_vector(
        "invalid/truncated", encode_raw_frame(1, 0x10, 2, 0, payload[:5], length=len(payload)),
        [{"error": "length"}], "length field says 8, only 5 payload bytes (valid CRC)"))
    vectors.append(_decode_vector("invalid/runt", cobs.encode(b"\x01\x03\x00") + b"\x00",
                                  [{"error": "length"}], "3 bytes: shorter than header + CRC"))
    vectors.append(_decode_vector("invalid/oversized", b"\x55" * (MAX_ENCODED + 45) + b"\x00",
                                  [{"error": "length"}],
                                  f"{MAX_ENCODED + 45} bytes without a delimiter"))
    vectors.append(_decode_vector(
        "invalid/wrong-version", encode_raw_frame(2, 0x03, 4, 0, payload), [{"error": "version"}],
        "major version 2 with a valid CRC: a version mismatch, not noise"))
    vectors.append(_decode_vector(
        "invalid/unknown-id", encode_raw_frame(1, 0x7E, 5, 0, b"\x01\x02\x03"),
        [{"error": "unknown_id"}], "message id 0x7E is not in the table (valid CRC)"))
    vectors.append(_decode_vector("invalid/bad-cobs", b"\x05\x11\x22\x00",
                                  [{"error": "framing"}],
                                  "COBS code 5 promises 4 bytes, only 2 follow"))
    garbage = b"\x13\x37\xfe\xed\xfa\xce"
    vectors.append(_decode_vector(
        "stream/garbage-between-frames", good + garbage + b"\x00" + encode_frame(hb, 2),
        [_msg_outcome(hb, 1, 0), {"error": "framing"}, _msg_outcome(hb, 2, 0)],
        "garbage then a delimiter between two frames: resync at the delimiter",
        {"frames": 2, "framing_errors": 1, "seq_gaps": 0}))
    vectors.append(_decode_vector(
        "stream/leading-delimiters", b"\x00\x00" + good, [_msg_outcome(hb, 1, 0)],
        "empty frames (back-to-back delimiters) are ignored, not errors"))
    short = m.CmdStraight(6, 2500, 0)
    vectors.append(_decode_vector(
        "append-only/zero-fill",
        encode_raw_frame(1, 0x10, 3, 0, short.DEF.layout.pack(6, 2500, 0)[:6]),
        [_msg_outcome(short, 3, 0)],
        "an older sender without speed_mm_s: the missing trailing field reads as 0"))
    vectors.append(_decode_vector(
        "append-only/extra-trailing", encode_raw_frame(1, 0x03, 6, 0, hb.DEF.layout.pack(
            1000, 990, 0, 0) + b"\xaa\xbb\xcc"), [_msg_outcome(hb, 6, 0)],
        "a newer sender's 3 extra trailing bytes are ignored"))
    wrap = b"".join(encode_frame(hb, s) for s in (254, 255, 0, 1))
    vectors.append(_decode_vector(
        "stream/sequence-wrap", wrap, [_msg_outcome(hb, s, 0) for s in (254, 255, 0, 1)],
        "sequence numbers wrap from 255 to 0 without a gap", {"seq_gaps": 0}))
    gap = b"".join(encode_frame(hb, s) for s in (10, 11, 14))
    vectors.append(_decode_vector(
        "stream/sequence-gap", gap, [_msg_outcome(hb, s, 0) for s in (10, 11, 14)],
        "two frames (12, 13) missing", {"seq_gaps": 2}))
    big = m.Event(1, 3, 11, -1, "Z" * 40)
    vectors.append(_decode_vector(
        "stream/oversized-then-valid", b"\x42" * 300 + b"\x00" + encode_frame(big, 7),
        [{"error": "length"}, _msg_outcome(big, 7, 0)],
        "an oversized run is dropped whole, the next frame decodes",
        {"frames": 1, "length_errors": 1}))
    vectors += _boundary_vectors(hb)
    vectors.append(_decode_vector(
        "append-only/ack-from-1.0",
        encode_raw_frame(1, 0x30, 12, 0, m.Ack(7, 0x10, 2, 100, 255, 0).DEF.layout.pack(
            7, 0x10, 2, 100, 255, 0, 0)[:10]),
        [_msg_outcome(m.Ack(7, 0x10, 2, 100, 255, 0, 0), 12, 0)],
        "a 1.0 device's 10-byte ACK: time_ms (added in 1.1) reads as 0"))
    vectors.append(_decode_vector(
        "stream/unknown-id-between-frames",
        encode_frame(hb, 1) + encode_raw_frame(1, 0x7E, 2, 0, b"\x01\x02") + encode_frame(hb, 3),
        [_msg_outcome(hb, 1, 0), {"error": "unknown_id"}, _msg_outcome(hb, 3, 0)],
        "1.1: the unknown id's sequence number (2) counts as seen, so no frame is missing",
        {"frames": 2, "unknown_ids": 1, "seq_gaps": 0}))
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "protocol_major": PROTOCOL_MAJOR,
        "protocol_minor": PROTOCOL_MINOR,
        "schema_hash": f"0x{schema_hash():08X}",
        "crc_check": {"input_ascii": "123456789", "crc16": "0x29B1"},
        "message_ids": {mdef.name: mdef.msg_id for mdef in REGISTRY.values()},
        "vectors": vectors,
    }


def _nonzero_frame(payload_size: int, *, flags: int) -> tuple[bytes, Message]:
    """A SIM_TRUTH frame padded with trailing extra bytes to ``payload_size``, every byte of
    it non-zero when ``flags`` is (so COBS has no zero to encode before the end)."""
    truth = m.SimTruth(0x01020304, 0x05060708, 0x090A0B0C, 0x0D0E0F10, 0x11121314, 0x15161718,
                       0x191A, 0x1B1C)
    payload = truth.DEF.layout.pack(*truth) + b"\x5a" * (payload_size - truth.DEF.size)
    for seq in range(1, 256):  # a sequence number whose CRC has no zero byte
        wire = encode_raw_frame(1, truth.MSG_ID, seq, flags, payload)
        if flags == 0 or len(wire) == len(payload) + 7 + 2:  # (no zero inside: +1 code +1 delim)
            return wire, truth
    raise AssertionError("no sequence number gives a CRC without a zero byte")


def _boundary_vectors(hb: Message) -> list[dict[str, Any]]:
    """Vectors at and around every length limit of SPEC §3-4 (COBS block of 254 bytes,
    255-byte encoded frames, oversized runs with and without a delimiter)."""
    out: list[dict[str, Any]] = []
    sim = 0x01
    for size, note in ((MAX_PAYLOAD, "254 non-zero bytes before COBS: one block, code 0xFF, "
                        "255 encoded bytes: the largest frame"),
                       (MAX_PAYLOAD - 1, "253 non-zero bytes: code 0xFE, 254 encoded bytes")):
        wire, truth = _nonzero_frame(size, flags=sim)
        assert wire[0] == (0xFF if size == MAX_PAYLOAD else 0xFE)
        seq = cobs.decode(wire[:-1])[2]
        out.append(_decode_vector(f"boundary/{size + 7}-nonzero-bytes", wire,
                                  [_msg_outcome(truth, seq, 0)],
                                  note + f"; payload {size} bytes, the extra trailing ones "
                                  "ignored (§4 step 9)"))
    wire = encode_raw_frame(1, hb.MSG_ID, 8, 0, hb.DEF.layout.pack(*hb)
                            + b"\x5a" * (MAX_PAYLOAD - hb.DEF.size))
    assert len(wire) == MAX_ENCODED + 1
    out.append(_decode_vector(
        "boundary/254-bytes-with-zeros", wire, [_msg_outcome(hb, 8, 0)],
        "the largest frame, with zero bytes (flags 0, zero fields): several COBS blocks, "
        "255 encoded bytes"))
    payload = b"\x5a" * (MAX_PAYLOAD + 1)
    out.append(_decode_vector(
        "boundary/payload-248", encode_raw_frame(1, 0x03, 1, 0, payload),
        [{"error": "length"}],
        "248 payload bytes: 255 bytes before COBS, 257 encoded: oversized (§4 step 2)",
        {"frames": 0, "length_errors": 1}))
    out.append(_decode_vector(
        "boundary/run-of-255-without-delimiter", b"\x42" * MAX_ENCODED, [],
        "255 bytes and no delimiter yet: held, nothing reported"))
    out.append(_decode_vector(
        "boundary/run-of-256-without-delimiter", b"\x42" * (MAX_ENCODED + 1),
        [{"error": "length"}],
        "the 256th byte without a delimiter is reported at once (§4 step 2), not at the "
        "delimiter", {"length_errors": 1}))
    out.append(_decode_vector(
        "boundary/run-of-255-is-decoded", b"\x42" * MAX_ENCODED + b"\x00",
        [{"error": "framing"}],
        "a 255-byte run is not oversized: it goes to COBS (which fails here)",
        {"length_errors": 0, "framing_errors": 1}))
    out.append(_decode_vector(
        "boundary/run-of-256-then-frame", b"\x42" * (MAX_ENCODED + 1) + b"\x00"
        + encode_frame(hb, 5), [{"error": "length"}, _msg_outcome(hb, 5, 0)],
        "an oversized run by one byte, its delimiter, then a frame that decodes",
        {"frames": 1, "length_errors": 1}))
    out.append(_decode_vector(
        "boundary/long-run-one-error", b"\x42" * 1000 + b"\x00" + encode_frame(hb, 6),
        [{"error": "length"}, _msg_outcome(hb, 6, 0)],
        "one length error per oversized run, however long", {"length_errors": 1}))
    return out


def render() -> str:
    return json.dumps(build_vectors(), indent=1, ensure_ascii=False) + "\n"


def check_document(doc: dict[str, Any]) -> list[str]:
    """Every way the codecs disagree with ``doc``; empty when all vectors hold."""
    problems: list[str] = []
    if doc.get("format") != FORMAT:
        problems.append(f"format is {doc.get('format')!r}, expected {FORMAT!r}")
    if crc_hqx(b"123456789", CRC_INIT) != int(doc["crc_check"]["crc16"], 16):
        problems.append("CRC check value")
    if int(doc["schema_hash"], 16) != schema_hash():
        problems.append(f"schema hash {doc['schema_hash']} != 0x{schema_hash():08X}")
    by_name = {mdef.name: mdef for mdef in REGISTRY.values()}
    for vec in doc["vectors"]:
        name = vec["name"]
        wire = bytes.fromhex(vec["wire"])
        if vec["kind"] == "encode":
            mdef = by_name.get(vec["message"])
            if mdef is None:
                problems.append(f"{name}: unknown message {vec['message']}")
                continue
            try:
                got = encode_frame(mdef.cls(**vec["fields"]), vec["seq"], vec["flags"])
            except (ProtocolError, TypeError) as exc:  # TypeError: a field the message lacks
                problems.append(f"{name}: encode failed: {exc}")
                continue
            if got != wire:
                problems.append(f"{name}: encoded {got.hex()} != {vec['wire']}")
        decoder = StreamDecoder()
        outcomes = [_outcome(item) for item in decoder.feed(wire)]
        if outcomes != vec["expect"]:
            problems.append(f"{name}: decoded {outcomes} != expected {vec['expect']}")
        # The same bytes fed one at a time must give the same outcomes (chunking invariance).
        bytewise = StreamDecoder()
        outcomes_1 = [_outcome(i) for b in wire for i in bytewise.feed(bytes((b,)))]
        if outcomes_1 != vec["expect"]:
            problems.append(f"{name}: byte-by-byte decode differs: {outcomes_1}")
        for key, want in vec.get("stats", {}).items():
            if getattr(decoder.stats, key) != want:
                problems.append(f"{name}: stats.{key}={getattr(decoder.stats, key)} != {want}")
    return problems


def check_file(path: Path = VECTORS_PATH) -> tuple[int, list[str]]:
    """(number of vectors, problems) for the vectors file at ``path``."""
    doc = json.loads(path.read_text(encoding="utf-8"))
    return len(doc["vectors"]), check_document(doc)
