"""Older minor versions of this major version, derived from the one message table (SPEC §5).

Each field records the version that appended it (``since``), so the layout a peer of an older
minor version uses is a prefix of ours. This module encodes frames as such a peer sends them
and reads frames as such a peer sees them, so one code base can play a 1.0 host or device in
compatibility tests, and a host can tell an older but compatible table from a foreign one.
"""

from __future__ import annotations

from functools import cache

from protocol.codec import encode_payload
from protocol.constants import PROTOCOL_MAJOR, PROTOCOL_MINOR
from protocol.enums import FrameFlags
from protocol.framing import encode_frame, encode_raw_frame
from protocol.hashing import schema_hash
from protocol.schema import REGISTRY, Message

#: The minor versions this table can speak: 0 .. PROTOCOL_MINOR.
MINORS: tuple[int, ...] = tuple(range(PROTOCOL_MINOR + 1))


def check_minor(minor: int) -> int:
    """``minor`` if this table can speak it, else ValueError naming the ones it can."""
    if minor not in MINORS:
        raise ValueError(f"protocol minor version {minor}: this table speaks "
                         f"{PROTOCOL_MAJOR}.0 to {PROTOCOL_MAJOR}.{PROTOCOL_MINOR}")
    return minor


@cache
def schema_hash_at(minor: int) -> int:
    """The schema hash a peer of ``minor`` announces (1.0's subset of our table hashes to the
    hash 1.0 peers send)."""
    return schema_hash(REGISTRY, check_minor(minor))


def known_at(msg_id: int, minor: int) -> bool:
    """Whether a peer of ``minor`` knows message ``msg_id``."""
    mdef = REGISTRY.get(msg_id)
    return mdef is not None and mdef.since[1] <= minor


def encode_frame_at(msg: Message, seq: int, flags: int, minor: int) -> bytes:
    """The frame a sender of minor version ``minor`` puts on the wire: only the fields it knows
    (the layout's prefix), with the frame's length saying so."""
    mdef = msg.DEF
    size = mdef.size_at(minor)
    if minor >= PROTOCOL_MINOR or size == mdef.size:
        return encode_frame(msg, seq, flags)
    if mdef.sim_only:
        flags |= int(FrameFlags.SIM)
    return encode_raw_frame(PROTOCOL_MAJOR, msg.MSG_ID, seq, flags, encode_payload(msg)[:size])


def seen_at(msg: Message, minor: int) -> Message:
    """``msg`` as a receiver of minor version ``minor`` decodes it: the trailing fields it does
    not know are ignored, i.e. read as their absent value 0 (SPEC §4 step 9)."""
    mdef = msg.DEF
    if minor >= PROTOCOL_MINOR or len(mdef.fields_at(minor)) == len(mdef.fields):
        return msg
    blank = {f.name: ("" if f.is_text else 0) for f in mdef.fields if f.since[1] > minor}
    return msg._replace(**blank)
