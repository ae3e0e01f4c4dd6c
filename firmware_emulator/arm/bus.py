"""Peripheral registers mapped into unicorn, one Python callback per access (counted).

The ``--trace-mmio`` log has one line per access: device time since reset in microseconds
(the time of the instruction slice the access happened in: the emulator does not count
instructions inside a slice), R or W, the peripheral, the register offset, the value.

Every peripheral object answers ``read(offset) -> int`` (-1: no such register) and
``write(offset, value) -> bool`` (False: no such register). The bus counts the callbacks,
writes the ``--trace-mmio`` log, records what each read returned so that a faulting slice can
be replayed exactly for its instruction trace (:mod:`.cpu`), and turns an access to a register
the model does not have into a fault instead of an invented value.
"""

from __future__ import annotations

import ctypes
import struct
import sys
from collections.abc import Callable
from operator import itemgetter
from typing import IO, Any, Protocol

from unicorn import UC_HOOK_MEM_READ, UC_HOOK_MEM_WRITE, UC_PROT_READ, UC_PROT_WRITE, Uc, UcError
from unicorn.unicorn_py3.unicorn import (
    HOOK_MEM_ACCESS_CFUNC,
    MMIO_READ_CFUNC,
    MMIO_WRITE_CFUNC,
    uc_hook_h,
    uclib,
)

from . import cbuild
from .memmap import PERIPH_PAGE


class Peripheral(Protocol):
    NAME: str

    def read(self, off: int) -> int: ...
    def write(self, off: int, value: int) -> bool: ...


_MASKS = {1: 0xFF, 2: 0xFFFF, 4: 0xFFFF_FFFF}


def _words(buf: Any) -> Any:
    """``buf`` as little-endian 32-bit words, assignable by index (the chip's byte order)."""
    if sys.byteorder == "little":
        return memoryview(buf).cast("B").cast("I")
    return _BigEndianWords(buf)


class _BigEndianWords:
    def __init__(self, buf: Any) -> None:
        self._buf = buf

    def __setitem__(self, index: int, value: int) -> None:
        struct.pack_into("<I", self._buf, 4 * index, value)


def _getter(index: tuple[int, ...]) -> Callable[[Any], tuple[int, ...]]:
    """The values at ``index`` of a sequence, as a tuple, in one call (itemgetter's)."""
    if len(index) == 1:
        only = index[0]
        return lambda seq: (seq[only],)
    return itemgetter(*index) if index else lambda seq: ()


def _check(status: int) -> None:
    if status != 0:
        raise UcError(status)


FAST_SPI_STATUS, FAST_SPI_DATA = 2, 3
"""Read kinds answered by the C library (``_fastmmio.c``): S0SPSR (notes the status read),
S0SPDR (clears SPIF after a status read); the values are the model's, in the page's words."""
FAST_IDLE, FAST_CLEAR, FAST_COUNT, FAST_SPI_WRITE = 1, 2, 3, 4
"""Write kinds: PCON with IDL alone (the flag word set, the slice ended); write one to clear
(the register's word); a count in the flag word (VICVectAddr's end of interrupt); S0SPDR
while the model has queued what it receives (see spi.py)."""
_MIRROR = 1


class _FastPage(ctypes.Structure):
    """fm_page_t of _fastmmio.c (the same layout)."""

    _fields_ = (("words", ctypes.c_uint32 * (PERIPH_PAGE // 4)),
                ("read_kind", ctypes.c_uint8 * (PERIPH_PAGE // 4)),
                ("write_kind", ctypes.c_uint8 * (PERIPH_PAGE // 4)),
                ("slow_read", ctypes.c_void_p),
                ("slow_write", ctypes.c_void_p),
                ("stop", ctypes.c_void_p),
                ("flag_w", ctypes.c_uint32),
                ("pad", ctypes.c_uint32),
                ("fast_accesses", ctypes.c_uint64))


class Bus:
    def __init__(self, uc: Uc, time_s: Callable[[], float],
                 on_fault: Callable[[str, str], None]) -> None:
        self._uc = uc
        self._fast = cbuild.load()
        self.settle: Callable[[], None] | None = None
        """Called before each model callback (C path): model state the C side ran ahead of
        (SPI0's queued transfers) catches up first."""
        self.fast = self._fast is not None
        """True when the mirrored pages are MMIO read by the C library: no memory hook then
        (the CPU checks its stack guard after each slice instead of hooking it)."""
        self._time_s = time_s
        self._on_fault = on_fault
        self.trace: IO[str] | None = None
        self.counts: dict[str, int] = {}
        self.reads_log: list[int] = []
        self.replaying = False
        self._replay_pos = 0
        self.slice_accesses = 0
        self.fault_access: int | None = None  # slice access index of an MMIO fault
        self._replay_stop: int | None = None
        self.error: BaseException | None = None
        self._keep: list[Any] = []  # callbacks must outlive the mapping
        self._pages: list[tuple[int, Any]] = []  # RAM-backed pages (base, buffer)
        self._bufs: dict[int, Any] = {}
        self._words: dict[int, Any] = {}  # the RAM-backed pages as 32-bit words
        # (access index, address, value) of a mirror, or (access index, page, the values of
        # its live words) after a fast page's callback
        self._pokes: list[tuple[int, int, Any]] = []
        self._stale: set[int] = set()  # mirrors a store of the firmware overwrote
        self._poke_pos = 0
        self._mirror_now: dict[int, int] = {}  # every mirror's value, for replays
        self._mirror_snap: dict[int, int] = {}
        self._mirror_after: dict[int, int] = {}
        self._fast_pages: dict[int, _FastPage] = {}
        # the fast pages' words the C side may change: (words, their indexes, a getter of
        # their values as a tuple), and the values at the slice's start and after it
        self._live: list[tuple[Any, tuple[int, ...], Callable[[Any], tuple[int, ...]]]] = []
        self._live_snap: list[tuple[int, ...]] = []
        self._live_after: list[tuple[int, ...]] = []
        self._live_index: dict[int, tuple[int, ...]] = {}  # fast page -> its live words
        self._live_get: dict[int, Callable[[Any], tuple[int, ...]]] = {}  # ... and their getter

    def map(self, base: int, dev: Peripheral, size: int = PERIPH_PAGE,
            mirrors: tuple[int, ...] = (), fast_reads: dict[int, int] | None = None,
            fast_writes: dict[int, int] | None = None, flag: int = 0,
            shared: tuple[int, ...] = ()) -> None:
        """Map ``dev`` at ``base``. Without ``mirrors`` every access is a callback (unicorn
        MMIO). With them the registers at the ``mirrors`` offsets are read with no callback,
        from words the model keeps current through :meth:`mirror` or :meth:`poke` (the status
        registers a driver spins on); reads of the other registers and all writes call the
        model. With the C library the page is MMIO whose reads are C (:meth:`_map_fast`);
        without it (the pure-Python path) the page is RAM, the mirrors its words, and the
        other accesses memory hooks.

        ``fast_reads`` / ``fast_writes`` (offset: kind) are the registers the C library
        answers from the page's words, which the model then keeps (:meth:`shared`), with
        word ``flag`` as the C side's note (FAST_SPI_STATUS, FAST_IDLE) and the ``shared``
        offsets as more words both sides change; without the library, or with
        ``--trace-mmio`` (every access logged), they are the model's callbacks."""
        name = dev.NAME
        self.counts.setdefault(name, 0)
        read = self._reader(base, dev)
        write = self._writer(base, dev)
        counts = self.counts
        log = self.reads_log
        dev_read, dev_write = dev.read, dev.write
        if self._fast is not None and self.trace is not None:
            fast_reads = fast_writes = None
        if self._fast is not None and (mirrors or fast_reads or fast_writes):
            self._map_fast(base, dev, size, mirrors, fast_reads or {}, fast_writes or {}, flag,
                           shared, read, write)
            return
        if not mirrors:
            rd, wr = self._callbacks(base, dev, read, write, aligned=False)
            rd_c, wr_c = MMIO_READ_CFUNC(rd), MMIO_WRITE_CFUNC(wr)
            self._keep += [rd_c, wr_c]
            _check(uclib.uc_mmio_map(self._uc._uch, base, size, rd_c, None, wr_c, None))  # noqa: SLF001
            return
        buf = ctypes.create_string_buffer(size)
        self._pages.append((base, buf))
        self._uc.mem_map_ptr(base, size, UC_PROT_READ | UC_PROT_WRITE, ctypes.addressof(buf))
        words = _words(buf)
        self._words[base] = words
        mirrored = frozenset(base + m for m in mirrors)
        stale = self._stale

        # The common case inline (no replay, no trace, no fault): these hooks run several
        # times a tick; the rest goes through read()/write().
        def hrd(_h: object, access: int, addr: int, sz: int, value: int, _ud: object) -> None:
            off = (addr - base) & ~3
            if self.replaying or self.trace is not None:
                words[off >> 2] = read(off, 4) & 0xFFFF_FFFF
                return
            self.slice_accesses += 1
            counts[name] += 1
            try:
                v = dev_read(off)
            except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                self._fail(exc)
                words[off >> 2] = 0
                return
            if v < 0:
                self._unmodelled(name, base, off)
                v = 0
            log.append(v)
            words[off >> 2] = v & 0xFFFF_FFFF

        def hwr(_h: object, access: int, addr: int, sz: int, value: int, _ud: object) -> None:
            value &= _MASKS[sz]
            if self.replaying or self.trace is not None:
                write(addr - base, value)
            else:
                self.slice_accesses += 1
                counts[name] += 1
                try:
                    ok = dev_write(addr - base, value)
                except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                    self._fail(exc)
                    ok = True
                if not ok:
                    self._unmodelled(name, base, addr - base, value)
            if addr & ~3 in mirrored:  # the store will overwrite the mirror: poke it again
                stale.add(addr & ~3)

        self._keep.append(buf)
        lo = 0
        for m in sorted(mirrors):
            if m > lo:
                self._hook(UC_HOOK_MEM_READ, hrd, base + lo, base + m - 1)
            lo = m + 4
        self._hook(UC_HOOK_MEM_READ, hrd, base + lo, base + size - 1)
        self._hook(UC_HOOK_MEM_WRITE, hwr, base, base + size - 1)
        self._bufs[base] = buf

    def _callbacks(self, base: int, dev: Peripheral, read: Callable[[int, int], int],
                   write: Callable[[int, int], None], aligned: bool,
                   live: Callable[[Any], tuple[int, ...]] | None = None,
                   words: Any = None) -> tuple[Callable[..., int], Callable[..., None]]:
        """The MMIO read and write callbacks of ``dev``'s page, as read()/write() with the
        common case inline (no replay, no trace: they run several times a tick). ``aligned``:
        a read asks the model for the word and answers the bytes the load wants (RAM's
        answer), else the offset goes to the model as it is. ``live``: the getter of the words
        of ``words`` logged after each callback (a fast page's state for a replay)."""
        name = dev.NAME
        counts = self.counts
        log = self.reads_log
        pokes = self._pokes
        dev_read, dev_write = dev.read, dev.write

        def rd(_h: object, off: int, sz: int, _ud: object) -> int:
            shift = 0
            if aligned:
                shift = 8 * (off & 3)
                off &= ~3
            if self.replaying or self.trace is not None:
                v = read(off, 4 if aligned else sz)
            else:
                self.slice_accesses += 1
                if self.settle is not None:
                    self.settle()
                counts[name] += 1
                try:
                    v = dev_read(off)
                except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                    self._fail(exc)
                    return 0
                if v < 0:
                    self._unmodelled(name, base, off)
                    v = 0
                if not aligned and sz < 4:
                    v &= _MASKS[sz]
                log.append(v)
                if live is not None:
                    pokes.append((self.slice_accesses, base, live(words)))
            return (v >> shift) & _MASKS[sz]

        def wr(_h: object, off: int, sz: int, value: int, _ud: object) -> None:
            value &= _MASKS[sz] if aligned else 0xFFFF_FFFF
            if self.replaying or self.trace is not None:
                write(off, value)
                return
            self.slice_accesses += 1
            if self.settle is not None:
                self.settle()
            counts[name] += 1
            try:
                ok = dev_write(off, value)
            except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                self._fail(exc)
                return
            if not ok:
                self._unmodelled(name, base, off, value)
            if live is not None:
                pokes.append((self.slice_accesses, base, live(words)))

        return rd, wr

    def _map_fast(self, base: int, dev: Peripheral, size: int, mirrors: tuple[int, ...],
                  fast_reads: dict[int, int], fast_writes: dict[int, int], flag: int,
                  shared: tuple[int, ...], read: Callable[[int, int], int],
                  write: Callable[[int, int], None]) -> None:
        """The page as MMIO with the C library's callbacks: the mirrored and fast registers
        answered from the page's words, the others by the model (a read as the RAM page's
        hooks give it: the word's bytes a narrower load asks for). No memory hook: unicorn
        keeps its fast path for every other access."""
        page = _FastPage()
        for m in mirrors:
            page.read_kind[m >> 2] = _MIRROR
        for off, kind in fast_reads.items():
            page.read_kind[off >> 2] = kind
        for off, kind in fast_writes.items():
            page.write_kind[off >> 2] = kind
        page.flag_w = flag >> 2
        words = self._words[base] = _words(page.words)
        # the words the C side changes (and the model, in its callbacks): the page's live
        # state, logged after each callback for a replay and restored with the mirrors
        live = tuple(sorted({off >> 2 for off in (*fast_reads, *fast_writes, *shared, flag)})) \
            if fast_reads or fast_writes else ()

        # a page the pure-Python path keeps in RAM answers a narrower load with the word's
        # bytes, as RAM does; an MMIO page hands the model the offset as it is
        get = self._live_get[base] = _getter(live)
        rd, wr = self._callbacks(base, dev, read, write, aligned=bool(mirrors),
                                 live=get if live else None, words=words)

        rd_c, wr_c = MMIO_READ_CFUNC(rd), MMIO_WRITE_CFUNC(wr)
        page.slow_read = ctypes.cast(rd_c, ctypes.c_void_p).value
        page.slow_write = ctypes.cast(wr_c, ctypes.c_void_p).value
        page.stop = ctypes.cast(uclib.uc_emu_stop, ctypes.c_void_p).value
        self._keep += [rd_c, wr_c, page]
        ud = ctypes.c_void_p(ctypes.addressof(page))
        lib = self._fast
        _check(uclib.uc_mmio_map(self._uc._uch, base, size,  # noqa: SLF001
                                 ctypes.cast(lib.fm_read, ctypes.c_void_p), ud,
                                 ctypes.cast(lib.fm_write, ctypes.c_void_p), ud))
        self._bufs[base] = page.words
        self._fast_pages[base] = page
        if live:
            self._live.append((words, live, get))
        self._live_index[base] = live

    def shared(self, base: int) -> Any:
        """The fast page's words (what the C side answers from, the model keeps), None
        without the C path (the model keeps its own words)."""
        return self._words[base] if base in self._fast_pages else None

    def log_live(self, base: int) -> None:
        """The fast page's live words changed at this access (a replay sets them there)."""
        self._pokes.append((self.slice_accesses, base, self._live_get[base](self._words[base])))

    def flag(self, base: int) -> tuple[Any, int, int] | None:
        """The fast page's flag word (words, index, address), None without the C path."""
        page = self._fast_pages.get(base)
        if page is None:
            return None
        return self._words[base], page.flag_w, ctypes.addressof(page) + 4 * page.flag_w

    @property
    def fast_accesses(self) -> int:
        """Accesses the C library answered (no Python callback)."""
        return sum(p.fast_accesses for p in self._fast_pages.values())

    def _hook(self, kind: int, fn: Callable[..., None], begin: int, end: int) -> None:
        """A memory hook straight on the C API: the binding's own hook_add wraps each call in
        two more Python frames (an exception guard and an argument shim), a third of a
        callback's cost here. The bus's callbacks catch their exceptions themselves."""
        c_fn = HOOK_MEM_ACCESS_CFUNC(fn)
        handle = uc_hook_h()
        _check(uclib.uc_hook_add(self._uc._uch, ctypes.byref(handle), kind,  # noqa: SLF001
                                 ctypes.cast(c_fn, ctypes.c_void_p), None,
                                 ctypes.c_uint64(begin), ctypes.c_uint64(end)))
        self._keep.append(c_fn)

    def mirror(self, addr: int) -> Callable[[int], None]:
        """A setter for the mirrored register at ``addr`` that pokes only on a change (what
        :meth:`poke` does, inline: the models call it several times a tick)."""
        base = addr & ~0xFFF
        words = self._words[base]
        index = (addr - base) >> 2
        stale = self._stale
        pokes = self._pokes
        now = self._mirror_now
        last: int | None = None

        def set_value(value: int) -> None:
            nonlocal last
            if value == last and not self.replaying and addr not in stale:
                return
            last = value
            if stale:
                stale.discard(addr)
            words[index] = value & 0xFFFF_FFFF
            if not self.replaying:
                pokes.append((self.slice_accesses, addr, value))
                now[addr] = value

        return set_value

    def poke(self, addr: int, value: int) -> None:
        """Set a mirrored register (what the firmware reads there from now on)."""
        base = addr & ~0xFFF
        self._words[base][(addr - base) >> 2] = value & 0xFFFF_FFFF
        if not self.replaying:
            self._pokes.append((self.slice_accesses, addr, value))
            self._mirror_now[addr] = value

    def _reader(self, base: int, dev: Peripheral) -> Callable[[int, int], int]:
        name = dev.NAME
        counts = self.counts
        log = self.reads_log

        def read(off: int, sz: int) -> int:
            self.slice_accesses += 1
            if self.replaying:
                self._replay_step()
                v = log[self._replay_pos] if self._replay_pos < len(log) else 0
                self._replay_pos += 1
                return v
            counts[name] += 1
            try:
                v = dev.read(off)
            except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                self._fail(exc)
                return 0
            if v < 0:
                self._unmodelled(name, base, off)
                v = 0
            if sz < 4:
                v &= (1 << (8 * sz)) - 1
            log.append(v)
            if self.trace is not None:
                self.trace.write(f"{self._time_s() * 1e6:14.3f} us  R  {name:8s} +0x{off:03x}"
                                 f"  0x{v:08x}\n")
            return v

        return read

    def _writer(self, base: int, dev: Peripheral) -> Callable[[int, int], None]:
        name = dev.NAME
        counts = self.counts

        def write(off: int, value: int) -> None:
            self.slice_accesses += 1
            if self.replaying:
                self._replay_step()
                return
            counts[name] += 1
            if self.trace is not None:
                self.trace.write(f"{self._time_s() * 1e6:14.3f} us  W  {name:8s} +0x{off:03x}"
                                 f"  0x{value & 0xFFFFFFFF:08x}\n")
            try:
                ok = dev.write(off, value & 0xFFFF_FFFF)
            except BaseException as exc:  # noqa: BLE001 - surfaced after emu_start
                self._fail(exc)
                return
            if not ok:
                self._unmodelled(name, base, off, value)

        return write

    def _unmodelled(self, name: str, base: int, off: int, value: int | None = None) -> None:
        """A fault for a register the model does not know (a read when ``value`` is None)."""
        reg = f"{name} register 0x{off:03x} (0x{base + off:08x})"
        what = f"read of {reg}" if value is None else f"write of 0x{value & 0xFFFFFFFF:x} to {reg}"
        self._on_fault("model", f"{what}: not modelled")

    def _fail(self, exc: BaseException) -> None:
        if self.error is None:
            self.error = exc
        self._uc.emu_stop()

    # ---- replay -------------------------------------------------------------------------

    def start_slice(self) -> None:
        self.reads_log.clear()
        self.slice_accesses = 0
        self.fault_access = None
        self._pokes.clear()
        self._mirror_snap = dict(self._mirror_now)
        if self._live:
            self._live_snap = [get(w) for w, _, get in self._live]

    def note_fault_access(self) -> None:
        """An MMIO access of this slice raised a fault: the replay stops there too."""
        if self.fault_access is None and not self.replaying:
            self.fault_access = self.slice_accesses

    def _replay_step(self) -> None:
        """In a replay, at access number ``slice_accesses``: the mirror updates the first run
        made while handling it, and the stop at the faulting access."""
        n = self.slice_accesses
        # the first run's pokes made while handling this access (e.g. SPIF after an S0SPDR
        # write): the firmware's next look at a mirror, which is no access, must see them
        while self._poke_pos < len(self._pokes) and self._pokes[self._poke_pos][0] <= n:
            _, addr, value = self._pokes[self._poke_pos]
            base = addr & ~0xFFF
            if isinstance(value, tuple):  # a fast page's live words
                words = self._words[base]
                for i, v in zip(self._live_index[base], value, strict=True):
                    words[i] = v
            else:
                struct.pack_into("<I", self._bufs[base], addr - base, value & 0xFFFF_FFFF)
            self._poke_pos += 1
        if self._replay_stop is not None and n >= self._replay_stop:
            self._uc.emu_stop()

    def start_replay(self) -> None:
        self.replaying = True
        self._replay_pos = 0
        self.slice_accesses = 0
        self._replay_stop = self.fault_access
        self._poke_pos = 0
        self._mirror_after = dict(self._mirror_now)
        self._write_mirrors(self._mirror_snap)
        self._live_after = [get(w) for w, _, get in self._live]
        self._write_live(self._live_snap)

    def stop_replay(self) -> None:
        self.replaying = False
        self._write_mirrors(self._mirror_after)
        self._write_live(self._live_after)

    def _write_live(self, values: list[tuple[int, ...]]) -> None:
        for (w, idx, _), vals in zip(self._live, values, strict=False):
            for i, v in zip(idx, vals, strict=True):
                w[i] = v

    def _write_mirrors(self, values: dict[int, int]) -> None:
        for addr, value in values.items():
            base = addr & ~0xFFF
            struct.pack_into("<I", self._bufs[base], addr - base, value & 0xFFFF_FFFF)

    @property
    def total(self) -> int:
        return sum(self.counts.values())
