"""The schema hash: a 32-bit fingerprint of the message table (SPEC.md §5 Versioning)."""

from __future__ import annotations

import hashlib

from protocol.schema import REGISTRY, MessageDef


def canonical_schema(defs: dict[int, MessageDef] | None = None, minor: int | None = None) -> str:
    """One line per message in increasing id order: ``<id>:<NAME>(<field>:<type>:<unit>,...)``.

    With ``minor``, the table as a peer of that minor version has it: the messages and fields
    whose ``since`` is not newer (so the 1.0 subset of a 1.1 table hashes to 1.0's hash).
    """
    table = REGISTRY if defs is None else defs
    lines = []
    for msg_id in sorted(table):
        mdef = table[msg_id]
        if minor is not None and mdef.since[1] > minor:
            continue
        known = mdef.fields if minor is None else mdef.fields_at(minor)
        fields = ",".join(f"{f.name}:{f.type}:{f.unit}" for f in known)
        lines.append(f"{msg_id}:{mdef.name}({fields})")
    return "\n".join(lines) + "\n"


def schema_hash(defs: dict[int, MessageDef] | None = None, minor: int | None = None) -> int:
    """First four bytes of SHA-256 of the canonical schema (UTF-8), read as a little-endian u32."""
    digest = hashlib.sha256(canonical_schema(defs, minor).encode("utf-8")).digest()
    return int.from_bytes(digest[:4], "little")
