"""The building blocks of the declarative message table: wire types, fields and messages.

A message is an immutable named tuple whose fields are declared with :func:`wire`; the
:func:`message` decorator records its id, direction and doc, and compiles a ``struct`` layout
from the field types. Being a tuple of its wire values in wire order lets the codec pack and
unpack a message with one C call (``struct.pack(*msg)``, ``tuple.__new__(cls, values)``).
Everything else (codec, SPEC.md tables, vectors, schema hash) reads the resulting
:class:`MessageDef` records, so the table in ``messages.py`` is the single source.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

#: Wire types: name -> (struct code, size, min, max). Little-endian throughout (the LPC2294 is).
INT_TYPES: dict[str, tuple[str, int, int, int]] = {
    "u8": ("B", 1, 0, 0xFF),
    "i8": ("b", 1, -0x80, 0x7F),
    "u16": ("H", 2, 0, 0xFFFF),
    "i16": ("h", 2, -0x8000, 0x7FFF),
    "u32": ("I", 4, 0, 0xFFFFFFFF),
    "i32": ("i", 4, -0x80000000, 0x7FFFFFFF),
}


class Direction(enum.Enum):
    """Who sends a message."""

    TO_DEVICE = "host→device"
    TO_HOST = "device→host"
    BOTH = "both"


@dataclass(frozen=True)
class WireField:
    """One field of a message as it travels on the wire.

    ``scale`` converts one LSB to ``si_unit`` (``None`` for counts, enums, flags and text).
    ``min``/``max`` are the *meaningful* range, narrower than or equal to the type's range.
    """

    name: str
    type: str  # a key of INT_TYPES, or "char[N]"
    unit: str
    doc: str
    scale: float | None = None
    si_unit: str = ""
    min: int | None = None
    max: int | None = None
    enum: type[enum.IntEnum] | None = None
    since: tuple[int, int] = (1, 0)  # (major, minor) that appended the field (SPEC §5)

    @property
    def is_text(self) -> bool:
        return self.type.startswith("char[")

    @property
    def size(self) -> int:
        if self.is_text:
            return int(self.type[5:-1])
        return INT_TYPES[self.type][1]

    @property
    def struct_code(self) -> str:
        return f"{self.size}s" if self.is_text else INT_TYPES[self.type][0]

    @property
    def type_range(self) -> tuple[int, int]:
        if self.is_text:
            raise TypeError(f"{self.name} is text")
        _, _, lo, hi = INT_TYPES[self.type]
        return lo, hi

    @property
    def range(self) -> tuple[int, int]:
        """The meaningful range: the declared one, else the whole type."""
        lo, hi = self.type_range
        return (lo if self.min is None else self.min, hi if self.max is None else self.max)

    @property
    def si_name(self) -> str:
        """The field's name without its unit suffix (``distance_mm`` -> ``distance``)."""
        suffix = "_" + self.unit.replace("/", "_").replace("^", "") if self.unit else ""
        if suffix and self.name.endswith(suffix):
            return self.name[: -len(suffix)]
        return self.name


class _FieldSpec:
    """What :func:`wire` leaves in a class body until :func:`message` collects it."""

    __slots__ = ("default", "meta")

    def __init__(self, meta: WireField, default: object) -> None:
        self.meta = meta
        self.default = default


def wire(type_: str, unit: str = "", doc: str = "", *, scale: float | None = None,
         si_unit: str = "", min: int | None = None, max: int | None = None,  # noqa: A002
         enum: type[enum.IntEnum] | None = None, since: tuple[int, int] = (1, 0)) -> Any:
    """Declare a message field: its wire type, unit, meaning, SI scale and range.

    Every field defaults to zero (or empty text): the append-only rule's "absent" value.
    ``since`` is the protocol version that appended the field: the layout of an older minor
    version is the prefix of fields whose ``since`` is not newer (a generator reads it as data).
    """
    meta = WireField("", type_, unit, doc, scale, si_unit, min, max, enum, since)
    return _FieldSpec(meta, "" if type_.startswith("char[") else 0)


@dataclass(frozen=True)
class MessageDef:
    """A message type: id, name, direction, fields and the compiled struct layout."""

    msg_id: int
    name: str
    cls: type[Message]
    direction: Direction
    doc: str
    fields: tuple[WireField, ...]
    command: bool = False  # carries a request_id and is answered by ACK
    retry_safe: bool = False  # the host may retransmit it (the device suppresses duplicates)
    sim_only: bool = False  # only an emulator sends it; frames carry FLAG_SIM
    frozen: bool = False  # layout never changes across major versions (handshake)
    since: tuple[int, int] = (1, 0)  # (major, minor) that added the message id

    @property
    def layout(self) -> struct.Struct:
        return self.cls._struct

    @property
    def size(self) -> int:
        return self.cls._struct.size

    def fields_at(self, minor: int) -> tuple[WireField, ...]:
        """The fields a peer of minor version ``minor`` (same major) knows: a prefix."""
        return tuple(f for f in self.fields if f.since[1] <= minor)

    def size_at(self, minor: int) -> int:
        """Payload size of this message for a peer of minor version ``minor``."""
        return sum(f.size for f in self.fields_at(minor))


class Message:
    """Mixin of every message class. Field values are integers in the units their names say.

    Messages are immutable tuples: build a changed copy with ``msg._replace(field=value)``.
    Two messages are equal only if they are of the same type and hold the same values.
    """

    __slots__ = ()
    DEF: ClassVar[MessageDef]
    MSG_ID: ClassVar[int]
    _struct: ClassVar[struct.Struct]
    _has_text: ClassVar[bool]

    def to_si(self) -> dict[str, float | int | str]:
        """The message's values in SI units, keyed by field names without unit suffix."""
        out: dict[str, float | int | str] = {}
        for f in self.DEF.fields:
            value = getattr(self, f.name)
            out[f.si_name if f.scale is not None else f.name] = (
                value * f.scale if f.scale is not None else value
            )
        return out

    @classmethod
    def from_si(cls: type[M], **values: float | int | str) -> M:
        """Build a message from SI values (``distance=10.0`` for ``distance_mm``), rounding."""
        kwargs: dict[str, object] = {}
        by_si = {f.si_name if f.scale is not None else f.name: f for f in cls.DEF.fields}
        for key, value in values.items():
            f = by_si.get(key)
            if f is None:
                raise TypeError(f"{cls.__name__} has no field {key!r}")
            if f.scale is not None:
                kwargs[f.name] = round(float(value) / f.scale)
            else:
                kwargs[f.name] = value
        return cls(**kwargs)  # type: ignore[call-arg]

    def as_dict(self) -> dict[str, int | str]:
        """The raw wire values keyed by field name (what vectors.json and MCAP hold)."""
        return dict(zip(self._fields, self, strict=True))  # type: ignore[attr-defined]

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and tuple.__eq__(self, other)  # type: ignore[arg-type]

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    def __hash__(self) -> int:
        return hash((type(self).__name__, tuple(self)))  # type: ignore[arg-type]


M = TypeVar("M", bound=Message)

#: msg_id -> MessageDef, filled by @message in table order.
REGISTRY: dict[int, MessageDef] = {}


def message(msg_id: int, direction: Direction, *, command: bool = False, retry_safe: bool = False,
            sim_only: bool = False, frozen: bool = False,
            since: tuple[int, int] = (1, 0)) -> Callable[[type[M]], type[M]]:
    """Class decorator registering a message type in the table."""

    def wrap(cls: type[M]) -> type[M]:
        if msg_id in REGISTRY:
            raise ValueError(f"message id 0x{msg_id:02X} used twice")
        specs = [(name, value) for name, value in vars(cls).items()
                 if isinstance(value, _FieldSpec)]
        fields = tuple(dataclasses.replace(spec.meta, name=name) for name, spec in specs)
        base = collections.namedtuple(cls.__name__, [f.name for f in fields],  # type: ignore[misc]
                                      defaults=[spec.default for _, spec in specs])
        body = {k: v for k, v in vars(cls).items()
                if not isinstance(v, _FieldSpec) and k not in ("__dict__", "__weakref__")}
        body["__slots__"] = ()
        dc = type(cls.__name__, (base, *cls.__bases__), body)
        # namedtuple's own __eq__/__hash__ would make CmdStop(5) == CmdEstop(5).
        dc.__eq__ = Message.__eq__  # type: ignore[method-assign]
        dc.__ne__ = Message.__ne__  # type: ignore[method-assign]
        dc.__hash__ = Message.__hash__  # type: ignore[method-assign]
        if command and (not fields or fields[0].name != "request_id"):
            raise ValueError(f"command {cls.__name__} must start with request_id")
        versions = [f.since for f in fields]
        if versions != sorted(versions) or any(v < since for v in versions):
            raise ValueError(f"{cls.__name__}: fields are only appended (since in order)")
        if frozen and any(v != since for v in versions):
            raise ValueError(f"{cls.__name__} is frozen: no field may be appended")
        dc._struct = struct.Struct("<" + "".join(f.struct_code for f in fields))
        dc._has_text = any(f.is_text for f in fields)
        name = _upper_snake(cls.__name__)
        mdef = MessageDef(msg_id, name, dc, direction, (cls.__doc__ or "").strip(), fields,
                          command, retry_safe, sim_only, frozen, since)
        dc.DEF = mdef
        dc.MSG_ID = msg_id
        REGISTRY[msg_id] = mdef
        return dc

    return wrap


def _upper_snake(name: str) -> str:
    out = []
    for i, ch in enumerate(name):
        if ch.isupper() and i and not name[i - 1].isupper():
            out.append("_")
        out.append(ch.upper())
    return "".join(out)
