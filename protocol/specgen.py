"""Render the generated parts of SPEC.md from the message and parameter tables.

SPEC.md holds hand-written prose around blocks delimited by
``<!-- BEGIN GENERATED: key -->`` and ``<!-- END GENERATED: key -->``; only the blocks are
rewritten, so the prose and the tables cannot drift apart.
"""

from __future__ import annotations

import enum
import re
from pathlib import Path

from protocol import enums
from protocol.constants import (
    HEADER_SIZE,
    MAX_ENCODED,
    MAX_PAYLOAD,
    MAX_RAW,
    MAX_WIRE,
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
)
from protocol.hashing import canonical_schema, schema_hash
from protocol.params import PARAMS
from protocol.schema import REGISTRY, MessageDef, WireField

SPEC_PATH = Path(__file__).with_name("SPEC.md")
_BLOCK = re.compile(r"(<!-- BEGIN GENERATED: (?P<key>[\w-]+) -->\n)(?P<body>.*?)"
                    r"(<!-- END GENERATED: (?P=key) -->)", re.S)


def _esc(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _range(f: WireField) -> str:
    if f.is_text:
        return f"≤ {f.size} bytes"
    lo, hi = f.range
    return f"{lo} … {hi}"


def _scale(f: WireField) -> str:
    if f.scale is None:
        return "—"
    return f"{f.scale:.6g} {f.si_unit}"


def _meaning(f: WireField) -> str:
    doc = f.doc
    if f.enum is not None:
        doc += f" ({f.enum.__name__})"
    if f.since != (1, 0):
        doc += f" **Since {f.since[0]}.{f.since[1]}** (§5)."
    return _esc(doc)


def message_summary() -> str:
    rows = ["| id | message | direction | payload bytes | kind | retry-safe |",
            "|---|---|---|---|---|---|"]
    for mdef in sorted(REGISTRY.values(), key=lambda d: d.msg_id):
        kind = ("command" if mdef.command else "simulation only" if mdef.sim_only else
                "handshake (frozen)" if mdef.frozen else "data")
        rows.append(f"| 0x{mdef.msg_id:02X} | [{mdef.name}](#{mdef.name.lower()}) | "
                    f"{mdef.direction.value} | {mdef.size} | {kind} | "
                    f"{'yes' if mdef.retry_safe else '—'} |")
    return "\n".join(rows) + "\n"


def message_detail(mdef: MessageDef) -> str:
    lines = [f"### {mdef.name}", "",
             f"Id 0x{mdef.msg_id:02X}, {mdef.direction.value}, payload {mdef.size} bytes"
             + (", **simulation only**: frames carry flag SIM" if mdef.sim_only else "")
             + (", layout frozen across major versions" if mdef.frozen else "")
             + (", a command (answered by ACK)" if mdef.command else "") + ".", "",
             _esc(" ".join(mdef.doc.split())), ""]
    if not mdef.fields:
        return "\n".join([*lines, "No fields.", ""])
    lines += ["| offset | field | type | unit | range | 1 LSB = | meaning |",
              "|---|---|---|---|---|---|---|"]
    offset = 0
    for f in mdef.fields:
        lines.append(f"| {offset} | `{f.name}` | {f.type} | {f.unit or '—'} | {_range(f)} | "
                     f"{_scale(f)} | {_meaning(f)} |")
        offset += f.size
    return "\n".join(lines) + "\n"


def message_details() -> str:
    return "\n".join(message_detail(d) for d in sorted(REGISTRY.values(),
                                                        key=lambda d: d.msg_id))


def _enum_table(cls: type[enum.Enum]) -> str:
    rows = [f"#### {cls.__name__}", "", "| value | name | meaning |", "|---|---|---|"]
    comments = _enum_comments(cls)
    for member in cls:
        value = member.value
        shown = f"0x{value:02X}" if issubclass(cls, enum.IntFlag) else str(value)
        rows.append(f"| {shown} | {member.name} | {_esc(comments.get(member.name, ''))} |")
    return "\n".join(rows) + "\n"


def _enum_comments(cls: type[enum.Enum]) -> dict[str, str]:
    """The trailing ``# comment`` of each member in enums.py, as its meaning."""
    import inspect

    out: dict[str, str] = {}
    for line in inspect.getsource(cls).splitlines():
        m = re.match(r"\s+([A-Z_]+)\s*=\s*[^#]+#\s*(.*)", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


def enum_tables() -> str:
    classes = [enums.ResultCode, enums.MoveState, enums.MoveKind, enums.StatusFlags,
               enums.FrameFlags, enums.Capability, enums.Severity, enums.EventCode,
               enums.ParamType]
    return "\n".join(_enum_table(c) for c in classes)


def param_table() -> str:
    rows = ["| id | name | type | raw → unit | unit | min | max | default | access | meaning |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for p in PARAMS:
        rows.append(f"| {p.param_id} | `{p.name}` | {p.type.name} | ×10^{p.scale_exp} | "
                    f"{p.unit or '—'} | {p.min} | {p.max} | "
                    f"{'derived (§13)' if p.derived else p.default} | "
                    f"{'read-only' if p.read_only else 'read/write'} | {_esc(p.doc)} |")
    return "\n".join(rows) + "\n"


def constants_table() -> str:
    rows = ["| constant | value |", "|---|---|",
            f"| protocol major version | {PROTOCOL_MAJOR} |",
            f"| protocol minor version | {PROTOCOL_MINOR} |",
            f"| schema hash | 0x{schema_hash():08X} |",
            f"| header size | {HEADER_SIZE} bytes |",
            f"| maximum payload | {MAX_PAYLOAD} bytes |",
            f"| maximum frame before COBS (header + payload + CRC) | {MAX_RAW} bytes |",
            f"| maximum COBS-encoded frame (without delimiter) | {MAX_ENCODED} bytes |",
            f"| maximum frame on the wire (with delimiter) | {MAX_WIRE} bytes |"]
    return "\n".join(rows) + "\n"


def canonical_block() -> str:
    return "```text\n" + canonical_schema() + "```\n"


GENERATORS = {
    "constants": constants_table,
    "message-summary": message_summary,
    "message-details": message_details,
    "enums": enum_tables,
    "params": param_table,
    "canonical-schema": canonical_block,
}


def render(text: str) -> str:
    """``text`` with every generated block replaced by its current content."""
    seen: set[str] = set()

    def sub(match: re.Match[str]) -> str:
        key = match.group("key")
        seen.add(key)
        return match.group(1) + GENERATORS[key]() + match.group(4)

    out = _BLOCK.sub(sub, text)
    missing = set(GENERATORS) - seen
    if missing:
        raise ValueError(f"SPEC.md lacks generated blocks: {sorted(missing)}")
    return out
