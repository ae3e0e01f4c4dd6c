"""The C generator is driven by the table alone: a table with new messages (an empty one, one
of every wire type, a sim-only one) regenerates into C that compiles warning-free for the host
and the LPC2294, and whose encoder agrees with Python's for the new messages."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from protocol import cgen, schema
from protocol.schema import Direction, Message, message, wire

FIRMWARE = Path(cgen.__file__).resolve().parent.parent / "firmware"
WARN = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-Wshadow",
        "-Wstrict-prototypes", "-Wmissing-prototypes", "-Wcast-qual", "-Wundef"]


@pytest.fixture
def grown_table(monkeypatch: pytest.MonkeyPatch) -> dict[int, schema.MessageDef]:
    table = dict(schema.REGISTRY)
    monkeypatch.setattr(schema, "REGISTRY", table)  # where @message registers
    monkeypatch.setattr(cgen, "REGISTRY", table)

    @message(0x7C, Direction.TO_HOST)
    class Nothing(Message):
        """A message without fields."""

    @message(0x7D, Direction.BOTH, sim_only=True)
    class Everything(Message):
        """One field of every wire type."""

        a: int = wire("u8", "", "a", max=9)
        b: int = wire("i8", "", "b", min=-5)
        c: int = wire("u16", "mm", "c", min=3, max=70)
        d: int = wire("i16", "", "d")
        e: int = wire("u32", "", "e", min=1, max=4_000_000_000)
        f: int = wire("i32", "", "f", min=-2**31 + 1)
        g: str = wire("char[5]", "", "g")

    return table


def _write(tmp_path: Path) -> Path:
    gen = tmp_path / "protocol" / "generated"
    gen.mkdir(parents=True)
    (gen / "gp_messages.h").write_text(cgen.messages_h())
    (gen / "gp_messages.c").write_text(cgen.messages_c())
    (gen / "gp_params.h").write_text(cgen.params_h())
    (gen / "gp_params.c").write_text(cgen.params_c())
    for name in ("gp_wire.h", "gp_string.h"):
        shutil.copy(FIRMWARE / "protocol" / name, tmp_path / "protocol" / name)
    return gen


@pytest.mark.slow
def test_a_grown_table_generates_c_that_compiles_and_agrees(
        grown_table: dict[int, schema.MessageDef], tmp_path: Path) -> None:
    gen = _write(tmp_path)
    header = (gen / "gp_messages.h").read_text()
    assert "#define GP_MSG_NOTHING 0x7Cu" in header and "#define GP_EVERYTHING_SIZE 19u" in header
    sources = [str(gen / "gp_messages.c"), str(gen / "gp_params.c")]
    cc = [sys.executable, "-m", "ziglang", "cc", *WARN]
    for c in sources:  # the LPC2294: freestanding, no <string.h>
        subprocess.run([*cc, "-target", "arm-freestanding-eabi", "-mcpu=arm7tdmi",
                        "-ffreestanding", "-Os", "-c", "-o", str(tmp_path / "arm.o"), c],
                       check=True, capture_output=True)
    so = tmp_path / "libgen.so"
    proc = subprocess.run([*cc, "-O1", "-shared", "-fPIC", "-o", str(so), *sources],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    lib = ctypes.CDLL(str(so))
    lib.gp_encode_payload.restype = ctypes.c_int32
    lib.gp_validate.restype = ctypes.c_int
    everything = grown_table[0x7D].cls
    # the C struct, laid out as the generated header says (natural alignment)

    class Struct(ctypes.Structure):
        _fields_ = [("a", ctypes.c_uint8), ("b", ctypes.c_int8), ("c", ctypes.c_uint16),
                    ("d", ctypes.c_int16), ("e", ctypes.c_uint32), ("f", ctypes.c_int32),
                    ("g", ctypes.c_char * 5)]

    c_msg = Struct(9, -5, 70, -300, 4_000_000_000, -7, b"abc")
    out = ctypes.create_string_buffer(64)
    n = lib.gp_encode_payload(0x7D, ctypes.byref(c_msg), out)
    # the table's own layout (codec.py compiled its packers before these messages existed)
    assert out.raw[:n] == everything.DEF.layout.pack(9, -5, 70, -300, 4_000_000_000, -7, b"abc")
    limit = ctypes.c_int64()
    c_msg.c = 71
    assert lib.gp_validate(0x7D, ctypes.byref(c_msg), ctypes.byref(limit)) == 2
    assert limit.value == 70
    empty = ctypes.c_uint8(0)
    assert lib.gp_encode_payload(0x7C, ctypes.byref(empty), out) == 0


def test_the_real_table_is_what_is_committed() -> None:
    assert cgen.stale() == []
