"""The C firmware (firmware/core) in the emulator: ``EmulatorConfig(firmware="native")``.

:class:`NativeFirmware` has the interface that :class:`~firmware_emulator.device.Device` and
the runtime use on the Python model's :class:`~firmware_emulator.firmware.Firmware` (period,
rx_bytes, note_uart_overruns, take_tx, tx_pending, host_echo_time_ms, state, flags, params),
and runs the real C code of the board, built for the host as a shared library
(firmware/build/host/libgyrobot.so, from firmware/core, firmware/protocol and
firmware/board/host) and loaded with ctypes. The library is built on first use when it is
missing or older than its sources; the toolchain is the ``ziglang`` package's clang.

The board operations (wheel commands, emergency cut, epochs, pose resets, SIM_TRUTH) come back
as ctypes callbacks, synchronously and in the order the C core makes them, exactly where the
model calls its hooks. The C firmware speaks bytes: with transport='messages' (in-process use)
the messages are framed on the way in and decoded on the way out, so the firmware code is the
same; only the link counters in DEVICE_STATUS then count those bytes (the model's in-process
transport counts none).
"""

from __future__ import annotations

import ctypes
import fcntl
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from protocol import (
    PARAMS,
    PARAMS_BY_NAME,
    PROTOCOL_MINOR,
    FrameEncoder,
    Message,
    MoveKind,
    MoveState,
    ParamDef,
    StatusFlags,
    StreamDecoder,
)
from protocol.framing import Frame
from protocol.messages import SimTruth

from .device import BUSY_STATES
from .errors import ConfigError, FirmwareError
from .firmware.core import DEFAULT_CAPABILITIES, MotorPort, SensorBlock
from .firmware.fixedpoint import sat16, wrap32
from .firmware.parameters import ParamStore

ROOT = Path(__file__).resolve().parents[1]
FIRMWARE = ROOT / "firmware"
LIBRARY = FIRMWARE / "build" / "host" / "libgyrobot.so"
SOURCE_DIRS = ("core", "protocol", "protocol/generated", "board/host")
BOARD_NAME = b"LPC2294-emu"
CFLAGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC",
          "-fno-strict-aliasing", "-shared")


class NativeUnavailable(ConfigError):
    """The C firmware cannot be built or loaded here (no toolchain, a compile error)."""


class _SimTruthC(ctypes.Structure):
    _fields_ = [("x_um", ctypes.c_int32), ("y_um", ctypes.c_int32),
                ("theta_mdeg", ctypes.c_int32), ("yaw_rate_mdeg_s", ctypes.c_int32),
                ("gyro_bias_mdeg_s", ctypes.c_int32), ("left_mm_s", ctypes.c_int16),
                ("right_mm_s", ctypes.c_int16)]


_MOTOR_FN = ctypes.CFUNCTYPE(None, ctypes.c_int16, ctypes.c_int16)
_EVENT_FN = ctypes.CFUNCTYPE(None)
_EPOCH_FN = ctypes.CFUNCTYPE(None, ctypes.c_uint8)
_TRUTH_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_uint32, ctypes.POINTER(_SimTruthC))

# ---- building and loading ---------------------------------------------------------------------


def _sources() -> list[Path]:
    out: list[Path] = []
    for d in SOURCE_DIRS:
        out.extend(sorted((FIRMWARE / d).glob("*.c")))
    return out


def _direct_build(lib: Path) -> None:
    """Without make: the same sources and flags as firmware/Makefile's host library."""
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=lib.parent)
    os.close(fd)
    includes = [f"-I{FIRMWARE / d}" for d in ("include", "protocol", "core", ".")]
    cmd = [sys.executable, "-m", "ziglang", "cc", *CFLAGS, *includes, "-o", tmp,
           *map(str, _sources())]
    try:
        _check(subprocess.run(cmd, capture_output=True, text=True, check=False))
        os.replace(tmp, lib)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _check(proc: subprocess.CompletedProcess[str]) -> None:
    if proc.returncode != 0:
        raise NativeUnavailable("building the native firmware failed:\n"
                                + (proc.stderr or proc.stdout)[-4000:])


def build(lib: Path = LIBRARY) -> Path:
    """Bring the host library up to date: firmware/Makefile's rule (make tracks what changed),
    or a direct compile where there is no make. Serialised across processes by a lock file."""
    try:
        import ziglang  # noqa: F401
    except ImportError:
        raise NativeUnavailable(
            "the native firmware needs a C toolchain: pip install ziglang "
            "(it provides python -m ziglang cc)") from None
    lib.parent.mkdir(parents=True, exist_ok=True)
    with open(lib.parent / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        make = shutil.which("make")
        if make is not None and (FIRMWARE / "Makefile").exists():
            target = lib.relative_to(FIRMWARE)
            _check(subprocess.run([make, "-s", "-C", str(FIRMWARE), f"PY={sys.executable}",
                                   str(target)], capture_output=True, text=True, check=False))
        else:
            _direct_build(lib)
    return lib


_LOCK = threading.Lock()
_LIB: ctypes.CDLL | None = None


def library() -> ctypes.CDLL:
    """The loaded host library, built first if it is missing or stale."""
    global _LIB
    with _LOCK:
        if _LIB is None:
            build(LIBRARY)
            _LIB = _declare(ctypes.CDLL(str(LIBRARY)))
        return _LIB


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    p, u8, u16, u32, i16, i32 = (ctypes.c_void_p, ctypes.c_uint8, ctypes.c_uint16,
                                 ctypes.c_uint32, ctypes.c_int16, ctypes.c_int32)
    sig: dict[str, tuple[Any, list[Any]]] = {
        "host_sizeof": (u32, []),
        "host_tx_buffer_max": (u32, []),
        "host_init": (ctypes.c_int, [p, u32, u32, ctypes.c_char_p, u32, _MOTOR_FN, _EVENT_FN,
                                     _EPOCH_FN, _EVENT_FN, _TRUTH_FN]),
        "host_boot_param": (ctypes.c_int, [p, u8, i32]),
        "host_set_protocol_minor": (ctypes.c_int, [p, u8]),
        "host_period": (None, [p, ctypes.c_int, i32, i32, i32, i16, i16, i32]),
        "host_rx": (None, [p, ctypes.c_char_p, u32]),
        "host_note_uart_overruns": (None, [p, u32]),
        "host_take_tx": (u32, [p, ctypes.c_char_p, u32]),
        "host_tx_pending": (u32, [p]),
        "host_echo": (ctypes.c_int, [p, ctypes.POINTER(u32)]),
        "host_time_ms": (u32, [p]),
        "host_state": (u32, [p]),
        "host_flags": (u32, [p]),
        "host_param_read": (i32, [p, u32]),
        "host_failsafe_events": (u32, [p]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    del u16
    return lib


# ---- the firmware -------------------------------------------------------------------------------


class NativeParams:
    """The C firmware's parameter values, read-only, in the model's ParamStore interface."""

    def __init__(self, fw: NativeFirmware) -> None:
        self._fw = fw
        self._index = {p.name: i for i, p in enumerate(PARAMS)}

    def read(self, pdef: ParamDef) -> int:
        return int(self._fw._lib.host_param_read(self._fw._h, self._index[pdef.name]))

    def __getitem__(self, name: str) -> int:
        return self.read(PARAMS_BY_NAME[name])


class NativeFirmware:
    """The C firmware behind the model's Firmware interface (see the module docstring)."""

    def __init__(self, params: ParamStore, motor: MotorPort, *, transport: str = "wire",
                 tx_buffer_bytes: int = 1024, serial_number: int = 0,
                 capabilities: int = DEFAULT_CAPABILITIES, protocol_minor: int = PROTOCOL_MINOR,
                 on_epoch: Callable[[MoveKind], None] | None = None,
                 on_pose_reset: Callable[[], None] | None = None,
                 truth: Callable[[int], SimTruth | None] | None = None) -> None:
        if transport not in ("wire", "messages"):
            raise ConfigError(f"unknown transport {transport!r}")
        lib = library()
        if tx_buffer_bytes > lib.host_tx_buffer_max():
            raise ConfigError(f"tx_buffer_bytes {tx_buffer_bytes} is more than the native "
                              f"firmware's buffer ({lib.host_tx_buffer_max()} bytes)")
        self._lib = lib
        self.transport = transport
        self.motor = motor
        self._on_epoch = on_epoch
        self._on_pose_reset = on_pose_reset
        self._truth = truth
        self._error: BaseException | None = None
        size = lib.host_sizeof()
        self._state = (ctypes.c_uint64 * ((size + 7) // 8))()  # 8-byte aligned, owned here
        self._h = ctypes.cast(self._state, ctypes.c_void_p)
        self._out = ctypes.create_string_buffer(lib.host_tx_buffer_max())
        self._echo = ctypes.c_uint32()
        # the callbacks must live as long as the C state that points at them
        self._cbs = (_MOTOR_FN(self._cb_motor), _EVENT_FN(self._cb_cut),
                     _EPOCH_FN(self._cb_epoch), _EVENT_FN(self._cb_pose_reset),
                     _TRUTH_FN(self._cb_truth))
        if not lib.host_init(self._h, serial_number, capabilities, BOARD_NAME, tx_buffer_bytes,
                             *self._cbs):
            raise ConfigError("the native firmware refused its configuration")
        if not lib.host_set_protocol_minor(self._h, protocol_minor):
            raise ConfigError(f"protocol minor version {protocol_minor} is not one the native "
                              "firmware speaks")
        self.protocol_minor = protocol_minor
        for pdef in PARAMS:
            if pdef.read_only:
                continue
            raw = params.values[pdef.name]
            if raw != pdef.default and not lib.host_boot_param(self._h, pdef.param_id, raw):
                raise ConfigError(f"parameter {pdef.name}={raw} refused by the native firmware")
        self.params = NativeParams(self)
        self._host_encoder = FrameEncoder()  # transport='messages': frames in, frames out
        self._decoder = StreamDecoder()
        self._period = lib.host_period
        self._rx = lib.host_rx
        self._take = lib.host_take_tx
        self._pending = lib.host_tx_pending

    # ---- callbacks (errors are carried out of the C call and re-raised) ---------------------

    def _guard(self, fn: Callable[[], None]) -> None:
        if self._error is not None:
            return
        try:
            fn()
        except BaseException as exc:  # noqa: BLE001 - re-raised after the C call returns
            self._error = exc

    def _cb_motor(self, left: int, right: int) -> None:
        self._guard(lambda: self.motor.command(left, right))

    def _cb_cut(self) -> None:
        self._guard(self.motor.cut)

    def _cb_epoch(self, kind: int) -> None:
        if self._on_epoch is not None:
            cb = self._on_epoch
            self._guard(lambda: cb(MoveKind(kind)))

    def _cb_pose_reset(self) -> None:
        if self._on_pose_reset is not None:
            self._guard(self._on_pose_reset)

    def _cb_truth(self, time_ms: int, out: Any) -> int:
        if self._truth is None or self._error is not None:
            return 0
        try:
            t = self._truth(time_ms)
        except BaseException as exc:  # noqa: BLE001 - re-raised after the C call returns
            self._error = exc
            return 0
        if t is None:
            return 0
        o = out.contents
        o.x_um, o.y_um, o.theta_mdeg = t.x_um, t.y_um, t.theta_mdeg
        o.yaw_rate_mdeg_s, o.gyro_bias_mdeg_s = t.yaw_rate_mdeg_s, t.gyro_bias_mdeg_s
        o.left_mm_s, o.right_mm_s = t.left_mm_s, t.right_mm_s
        return 1

    def _raise_pending(self) -> None:
        err = self._error
        if err is not None:
            self._error = None
            raise FirmwareError(f"a board callback of the native firmware failed: {err!r}") \
                from err

    # ---- the model's interface ---------------------------------------------------------------

    def period(self, tick: int, block: SensorBlock | None) -> None:
        """Run one servo period; ``block`` is the period that just ended (``tick`` is implied:
        the C core counts its own periods, as a board's timer does)."""
        if block is None:
            self._period(self._h, 0, 0, 0, 0, 0, 0, 0)
        else:
            left, right = block.encoder_counts
            ml, mr = block.measured_speed_mm_s
            # the cumulative counters as the board's 32-bit registers read them (the core takes
            # differences modulo 2**32), the wheel speeds saturated as the motor link sends them
            self._period(self._h, 1, int(block.adc_counts.sum()), wrap32(int(left)),
                         wrap32(int(right)), sat16(int(ml)), sat16(int(mr)),
                         wrap32(int(block.temp_counts)))
        if self._error is not None:
            self._raise_pending()

    def rx_bytes(self, data: bytes) -> None:
        if data:
            b = bytes(data)
            self._rx(self._h, b, len(b))

    def rx_message(self, msg: Message) -> None:
        """In-process use (transport='messages'): the C firmware takes bytes, so the message is
        framed (by a host-side encoder of our own) and received as the UART would deliver it."""
        self.rx_bytes(self._host_encoder.encode(msg))

    def note_uart_overruns(self, n: int) -> None:
        if n > 0:
            self._lib.host_note_uart_overruns(self._h, n)

    def take_tx(self, max_bytes: int) -> bytes:
        if max_bytes <= 0:
            return b""
        n = self._take(self._h, self._out, min(max_bytes, len(self._out)))
        return ctypes.string_at(self._out, n)

    @property
    def tx_pending(self) -> int:
        return int(self._pending(self._h))

    def drain_messages(self) -> list[Message]:
        """In-process use (transport='messages'): everything queued, decoded."""
        data = self.take_tx(self.tx_pending)
        return [f.msg for f in self._decoder.feed(data) if isinstance(f, Frame)]

    @property
    def host_echo_time_ms(self) -> int | None:
        if self._lib.host_echo(self._h, ctypes.byref(self._echo)):
            return int(self._echo.value)
        return None

    @property
    def state(self) -> MoveState:
        return MoveState(self._lib.host_state(self._h))

    @property
    def flags(self) -> int:
        return int(self._lib.host_flags(self._h))

    @property
    def moving(self) -> bool:
        """A move or a calibration runs (the model's Firmware.moving)."""
        return self.state in BUSY_STATES

    @property
    def failsafe(self) -> bool:
        return bool(self.flags & StatusFlags.FAILSAFE)

    @property
    def failsafe_events(self) -> int:
        return int(self._lib.host_failsafe_events(self._h))
