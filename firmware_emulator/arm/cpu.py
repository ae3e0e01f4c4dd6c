"""The ARM7TDMI-S core: unicorn's ARM926 model running the image, with the exception entry
unicorn does not do for us, and fault capture.

Memory: flash at 0 (read/execute: a store is a data abort), SRAM at 0x40000000 (read, write,
execute), the peripherals as MMIO callbacks (:mod:`.bus`). The core starts at the reset
vector, as the chip does.

Running: :meth:`Cpu.run` executes at most ``n`` instructions (one ``emu_start`` slice) and
returns early when the firmware writes PCON.IDL (the bus calls :meth:`request_idle`). Unicorn
stops a slice from inside an MMIO callback by rolling the current instruction back, so the
idle store is skipped explicitly afterwards (its effect, the idle request, was taken).

Interrupts: unicorn has no interrupt controller. :meth:`enter_irq` does what the ARM7 does on
IRQ: SPSR_irq = CPSR, CPSR = IRQ mode with I set in ARM state, LR_irq = the next instruction
+ 4, PC = 0x18. A ``reg_write`` of CPSR switches unicorn's banked SP and LR; the handler's
``SUBS PC, LR, #4`` restores CPSR from SPSR_irq (proved by tests/arm/test_irq.py).

Faults: unmapped accesses and stores to flash (memory hooks), undefined instructions and
prefetch aborts (unicorn errors), writes into the stack guard (a write hook on the guard's
few bytes only), software interrupts, and model faults from the peripherals. For the report's
instruction trace each slice starts from a snapshot (registers and SRAM); a faulting slice is
replayed from it with a per-instruction hook, the peripherals answering from the log of what
they returned the first time, so the replay is exact and costs nothing until a fault.
"""

from __future__ import annotations

import ctypes
from collections import deque
from collections.abc import Callable
from typing import Any

from unicorn import (
    UC_ARCH_ARM,
    UC_ERR_FETCH_PROT,
    UC_ERR_FETCH_UNMAPPED,
    UC_ERR_INSN_INVALID,
    UC_ERR_READ_PROT,
    UC_ERR_READ_UNMAPPED,
    UC_ERR_WRITE_PROT,
    UC_ERR_WRITE_UNMAPPED,
    UC_HOOK_CODE,
    UC_HOOK_INTR,
    UC_HOOK_MEM_INVALID,
    UC_HOOK_MEM_WRITE,
    UC_MEM_FETCH_PROT,
    UC_MEM_FETCH_UNMAPPED,
    UC_MEM_READ_PROT,
    UC_MEM_READ_UNMAPPED,
    UC_MEM_WRITE_PROT,
    UC_MEM_WRITE_UNMAPPED,
    UC_MODE_ARM,
    UC_PROT_ALL,
    UC_PROT_EXEC,
    UC_PROT_READ,
    Uc,
    UcError,
)
from unicorn.arm_const import (
    UC_ARM_REG_CPSR,
    UC_ARM_REG_LR,
    UC_ARM_REG_PC,
    UC_ARM_REG_R0,
    UC_ARM_REG_SP,
    UC_ARM_REG_SPSR,
    UC_CPU_ARM_926,
)
from unicorn.unicorn_py3.unicorn import UcContext, uclib

from . import cbuild
from .bus import Bus
from .faults import FaultReport, TraceLine, disassemble
from .image import Image
from .memmap import FLASH_BASE, FLASH_SIZE, SRAM_BASE, SRAM_SIZE, region_name

STACK_GUARD_WORD = 0xDEADC0DE
"""What the start-up code fills the guard with (firmware/board/lpc2294/startup.S)."""
TRACE_DEPTH = 16
"""Instructions shown in a fault report."""
_NEVER = 0xFFFF_FFFF  # an odd, unreachable stop address: slices end by count
_REGS = [UC_ARM_REG_R0 + i for i in range(13)]
_PC_CPSR = (UC_ARM_REG_PC, UC_ARM_REG_CPSR)
MODE_IRQ = 0x12
I_BIT, T_BIT = 0x80, 0x20
_ACCESS = {
    UC_MEM_READ_UNMAPPED: ("unmapped access", "read of"),
    UC_MEM_WRITE_UNMAPPED: ("unmapped access", "write to"),
    UC_MEM_FETCH_UNMAPPED: ("prefetch abort", "instruction fetch from"),
    UC_MEM_READ_PROT: ("data abort", "read of"),
    UC_MEM_WRITE_PROT: ("data abort", "write to"),
    UC_MEM_FETCH_PROT: ("prefetch abort", "instruction fetch from"),
}


# The C API called per slice and per IRQ without the binding's wrappers (each adds Python
# frames and argument checks) or its prototypes (converting arrays to the declared pointer
# types is half a call's cost): the same library, other function objects.
_C = ctypes.CDLL(uclib._name)  # noqa: SLF001 - the binding's loaded library
_c_emu_start = _C.uc_emu_start
_c_emu_start.argtypes = (ctypes.c_void_p, ctypes.c_uint64, ctypes.c_uint64, ctypes.c_uint64,
                         ctypes.c_size_t)
_c_emu_stop = _C.uc_emu_stop
_c_reg_read_batch = _C.uc_reg_read_batch
_c_reg_write_batch = _C.uc_reg_write_batch
_c_context_save = _C.uc_context_save


class _Run(ctypes.Structure):
    """fm_run_t of _fastmmio.c (the same layout): one slice in one C call."""

    _fields_ = (("uc", ctypes.c_void_p), ("ctx", ctypes.c_void_p),
                ("context_save", ctypes.c_void_p), ("emu_start", ctypes.c_void_p),
                ("sram", ctypes.c_void_p), ("snap0", ctypes.c_void_p), ("snap1", ctypes.c_void_p),
                ("sram_size", ctypes.c_size_t), ("guard_off", ctypes.c_size_t),
                ("guard_words", ctypes.c_size_t), ("fill", ctypes.c_uint32),
                ("cur", ctypes.c_uint32), ("next_ready", ctypes.c_uint32),
                ("guard_hit", ctypes.c_uint32), ("reg_write_batch", ctypes.c_void_p),
                ("reg_read_batch", ctypes.c_void_p), ("irq_regs", ctypes.c_void_p),
                ("irq_vals", ctypes.c_void_p), ("pc_regs", ctypes.c_void_p),
                ("pc_vals", ctypes.c_void_p), ("idle_flag", ctypes.c_void_p),
                ("irq", ctypes.c_uint32), ("pc_read", ctypes.c_uint32))


class _RegBatch:
    """uc_reg_read_batch / uc_reg_write_batch on fixed registers with arrays made once: the
    binding's batch calls build them (and look up each register's class) per call, which is
    most of what an IRQ entry costs."""

    def __init__(self, uc: Uc, regs: tuple[int, ...]) -> None:
        n = len(regs)
        self._uch = ctypes.c_void_p(uc._uch.value)  # noqa: SLF001 - the C API's handle
        self._ids = (ctypes.c_int * n)(*regs)
        self._vals = self.vals = (ctypes.c_uint32 * n)()
        self._ptrs = (ctypes.c_void_p * n)(*(ctypes.addressof(self._vals) + 4 * i
                                             for i in range(n)))
        self._n = n

    def read(self) -> list[int]:
        status = _c_reg_read_batch(self._uch, self._ids, self._ptrs, self._n)
        if status:
            raise UcError(status)
        return self._vals[:]

    def write(self, *values: int) -> None:
        self._vals[:] = [v & 0xFFFF_FFFF for v in values]
        self.commit()

    def arrays(self) -> tuple[int, int]:
        """The addresses of the register ids and of the value pointers (for fm_run)."""
        return ctypes.addressof(self._ids), ctypes.addressof(self._ptrs)

    def commit(self) -> None:
        """Write the values already in :attr:`vals` (the IRQ entry sets them one by one)."""
        status = _c_reg_write_batch(self._uch, self._ids, self._ptrs, self._n)
        if status:
            raise UcError(status)


class Cpu:
    def __init__(self, image: Image, time_s: Callable[[], float],
                 reset_time_s: Callable[[], float] | None = None) -> None:
        self.image = image
        self._time_s = time_s
        uc = Uc(UC_ARCH_ARM, UC_MODE_ARM)
        uc.ctl_set_cpu_model(UC_CPU_ARM_926)
        uc.mem_map(FLASH_BASE, FLASH_SIZE, UC_PROT_READ | UC_PROT_EXEC)
        uc.mem_write(FLASH_BASE, bytes(image.flash))
        # SRAM lives in a buffer of ours: a slice's snapshot is one memcpy, not a mem_read
        self._sram = ctypes.create_string_buffer(SRAM_SIZE)
        uc.mem_map_ptr(SRAM_BASE, SRAM_SIZE, UC_PROT_ALL, ctypes.addressof(self._sram))
        # the slice's starting SRAM, and on the C path the next slice's (taken when a slice
        # ends, with the guard's check): the current one is _snaps[_run.cur]
        self._snaps = (ctypes.create_string_buffer(SRAM_SIZE),
                       ctypes.create_string_buffer(SRAM_SIZE))
        self.uc = uc
        self.bus = Bus(uc, reset_time_s or time_s, self.fault)
        self.pending: FaultReport | None = None
        self._pending_kind: tuple[str, str] | None = None
        self._idle = False
        self._stopped = False
        self._idle_ok: dict[int, bool] = {}
        self._ctx: UcContext | None = None
        self._tracing: deque[int] | None = None
        self.instructions = 0
        self.slices = 0
        self.last_n = 0
        self._pc_cpsr = _RegBatch(uc, _PC_CPSR)
        # the IRQ entry in one batch: CPSR first (the mode switch banks SP and LR), then the
        # IRQ mode's SPSR and LR, then PC
        self._irq_entry = _RegBatch(uc, (UC_ARM_REG_CPSR, UC_ARM_REG_SPSR, UC_ARM_REG_LR,
                                         UC_ARM_REG_PC))
        self._resume: tuple[int, int] | None = None  # (PC, CPSR) after an idle slice
        self.after_slice: Callable[[], object] | None = None
        """Called after each slice (the models catch up with what the C fast path did)."""
        self._idle_flag: tuple[Any, int, int] | None = None
        self._h = ctypes.c_void_p(uc._uch.value)  # noqa: SLF001 - the C API's handle
        self._begin = 0  # the running slice's start address (a replay starts there)
        self._ctx_ptr: object | None = None
        uc.hook_add(UC_HOOK_MEM_INVALID, self._on_invalid)
        uc.hook_add(UC_HOOK_INTR, self._on_intr)
        guard = (image.symbol("__stack_guard_start"), image.symbol("__stack_guard_end"))
        self.guard = guard if None not in guard else None
        self._guard_check = False  # the guard compared after each slice (no hook)
        self._run: _Run | None = None  # the C fast path's slice (fm_run), with the guard
        self._guard_searching = False
        if self.guard is not None:
            lo, hi = self.guard
            lib = cbuild.load() if self.bus.fast else None
            if lib is not None and SRAM_BASE <= lo < hi <= SRAM_BASE + SRAM_SIZE:
                # no memory hook (unicorn's fast path stays on): the guard is compared with
                # the slice's snapshot after each slice, and a slice that changed it is run
                # again with the hook to find the write (_find_guard_write)
                self._guard_check = True
                self._ctx = uc.context_save()
                self._ctx_ptr = self._ctx.context
                run = self._run = _Run()
                run.uc = uc._uch.value  # noqa: SLF001 - the C API's handle
                run.ctx = ctypes.cast(self._ctx_ptr, ctypes.c_void_p).value
                run.context_save = ctypes.cast(_C.uc_context_save, ctypes.c_void_p).value
                run.emu_start = ctypes.cast(_C.uc_emu_start, ctypes.c_void_p).value
                run.sram = ctypes.addressof(self._sram)
                run.snap0, run.snap1 = (ctypes.addressof(b) for b in self._snaps)
                run.sram_size = SRAM_SIZE
                run.guard_off = lo - SRAM_BASE
                run.guard_words = (hi - lo) // 4
                run.fill = STACK_GUARD_WORD
                run.reg_write_batch = ctypes.cast(_c_reg_write_batch, ctypes.c_void_p).value
                run.reg_read_batch = ctypes.cast(_c_reg_read_batch, ctypes.c_void_p).value
                run.irq_regs, run.irq_vals = self._irq_entry.arrays()
                run.pc_regs, run.pc_vals = self._pc_cpsr.arrays()
                self._fm_run = lib.fm_run
                self._fm_run.argtypes = (ctypes.c_void_p, ctypes.c_uint64, ctypes.c_uint64)
                self._run_ptr = ctypes.addressof(run)
            else:
                uc.hook_add(UC_HOOK_MEM_WRITE, self._on_guard, begin=lo, end=hi - 1)
        self._invalid: tuple[int, int, int] | None = None
        uc.reg_write(UC_ARM_REG_CPSR, 0xD3)  # reset: SVC mode, IRQ and FIQ masked, ARM
        uc.reg_write(UC_ARM_REG_PC, 0)

    @property
    def idle_flag(self) -> tuple[Any, int, int] | None:
        """(words, index, address) of the word the C fast path sets on PCON's idle request;
        None: the model calls :meth:`request_idle` instead."""
        return self._idle_flag

    @idle_flag.setter
    def idle_flag(self, flag: tuple[Any, int, int] | None) -> None:
        self._idle_flag = flag
        if self._run is not None:
            self._run.idle_flag = flag[2] if flag is not None else None

    @property
    def _sram_snap(self) -> ctypes.Array[ctypes.c_char]:
        """SRAM as the running (or last) slice began."""
        return self._snaps[self._run.cur if self._run is not None else 0]

    # ---- registers ----------------------------------------------------------------------

    @property
    def pc(self) -> int:
        if self._resume is not None:  # idle: unicorn's PC is still the PCON store's
            return self._resume[0]
        return int(self.uc.reg_read(UC_ARM_REG_PC))

    @property
    def cpsr(self) -> int:
        return int(self.uc.reg_read(UC_ARM_REG_CPSR))

    def irq_enabled(self) -> bool:
        return not self.cpsr & I_BIT

    def pc_cpsr(self) -> tuple[int, int]:
        if self._resume is not None:  # known since the idle slice ended: no register read
            return self._resume
        pc, cpsr = self._pc_cpsr.read()
        return pc, cpsr

    def enter_irq(self, pc: int | None = None, cpsr: int | None = None,
                  deferred: bool = False) -> None:
        """Take the IRQ exception (the caller checked that CPSR.I is clear). ``deferred``:
        the registers are written by the next :meth:`run` (on the C path, in its call)."""
        if pc is None or cpsr is None:
            pc, cpsr = self.pc_cpsr()
        self._resume = None
        entry = self._irq_entry
        vals = entry.vals  # c_uint32 items: CPSR, SPSR, LR, PC
        vals[0] = (cpsr & ~0x3F & ~T_BIT) | MODE_IRQ | I_BIT
        vals[1] = cpsr
        vals[2] = pc + 4
        vals[3] = 0x18
        if deferred and self._run is not None:
            self._run.irq = 1
        else:
            entry.commit()

    # ---- hooks --------------------------------------------------------------------------

    def request_idle(self) -> None:
        """PCON.IDL written: end the slice; the core sleeps until an interrupt."""
        if not self.bus.replaying:
            self._idle = True
        _c_emu_stop(self._h)

    def stop_early(self) -> None:
        """End the slice now (a peripheral's schedule changed): the current instruction is
        rolled back by unicorn and runs again at the next slice, so it must be idempotent."""
        if not self.bus.replaying:
            self._stopped = True
        _c_emu_stop(self._h)

    def fault(self, kind: str, message: str) -> None:
        """A model or board fault found in a callback: stop and report after the slice."""
        if self._pending_kind is None and not self.bus.replaying:
            self._pending_kind = (kind, message)
            self.bus.note_fault_access()
        _c_emu_stop(self._h)

    def _on_invalid(self, uc: Uc, access: int, addr: int, size: int, value: int,
                    _ud: object) -> bool:
        self._invalid = (access, addr, value)
        return False

    def _on_guard(self, uc: Uc, access: int, addr: int, size: int, value: int,
                  _ud: object) -> None:
        if size == 4 and value & 0xFFFF_FFFF == STACK_GUARD_WORD:
            return  # the start-up code filling the guard
        if self._pending_kind is None and (self._guard_searching or not self.bus.replaying):
            sp = int(uc.reg_read(UC_ARM_REG_SP))
            self._pending_kind = (
                "stack overflow",
                f"write to 0x{addr:08x} in the stack guard (0x{self.guard[0]:08x}.."
                f"0x{self.guard[1] - 1:08x}, between .bss and the stacks) with SP=0x{sp:08x}: "
                f"the stack has grown into the data")
        _c_emu_stop(self._h)

    def _on_intr(self, uc: Uc, intno: int, _ud: object) -> None:
        names = {1: "undefined instruction", 2: "software interrupt (SWI)",
                 3: "prefetch abort", 4: "data abort", 7: "breakpoint (BKPT)"}
        kind = names.get(intno, f"exception {intno}")
        if self._pending_kind is None and not self.bus.replaying:
            self._pending_kind = (kind if intno in (1, 3, 4) else "model",
                                  f"{kind}: the board has no handler for it")
        _c_emu_stop(self._h)

    def _on_code(self, uc: Uc, addr: int, size: int, _ud: object) -> None:
        if self._tracing is not None:
            self._tracing.append(addr)

    # ---- running ------------------------------------------------------------------------

    @property
    def idle(self) -> bool:
        return self._idle

    def wake(self) -> None:
        self._idle = False

    def run(self, n: int, begin: int | None = None) -> int:
        """Execute at most ``n`` instructions. Returns the number counted as executed (``n``
        unless the core went idle, then 0: unicorn does not say how far it got, and the
        clock jumps to the next event anyway). Raises nothing: a fault is left in
        :attr:`pending`."""
        uc = self.uc
        if begin is None:  # else the caller knows it (0x18 after an IRQ entry, ARM state)
            pc, cpsr = self.pc_cpsr()
            begin = pc | (1 if cpsr & T_BIT else 0)
        self._resume = None
        self._begin = begin
        run = self._run
        if run is None:
            # the slice's starting state, for an exact replay if it faults: the registers
            # into a context reused from slice to slice, SRAM into a buffer (one memcpy);
            # on the C path fm_run does it, with the guard's check after the slice
            if self._ctx is None:
                self._ctx = uc.context_save()
                self._ctx_ptr = self._ctx.context
            elif _c_context_save(self._h, self._ctx_ptr):
                uc.context_update(self._ctx)  # raises the error
            ctypes.memmove(self._snaps[0], self._sram, SRAM_SIZE)
        self.bus.start_slice()
        self._invalid = None
        err: UcError | None = None
        self.slices += 1
        self.last_n = n
        # uc.emu_start's body on the C API: the binding's hooks (fw_period, faults) leave
        # their exceptions in _hook_exception
        uc._hook_exception = None  # noqa: SLF001
        if run is None:
            status = _c_emu_start(self._h, begin, _NEVER, 0, n)
        else:
            status = self._fm_run(self._run_ptr, begin, n)
            if status < 0:
                uc.context_update(self._ctx)  # the context save's error, raised
        if self.after_slice is not None:
            self.after_slice()
        flag = self._idle_flag
        if flag is not None and flag[0][flag[1]]:  # PCON.IDL, answered by the C fast path
            flag[0][flag[1]] = 0
            self._idle = True
        if status:
            err = UcError(status)
        elif uc._hook_exception is not None:  # noqa: SLF001
            raise uc._hook_exception  # noqa: SLF001
        if self.bus.error is not None:
            exc2 = self.bus.error
            self.bus.error = None
            raise exc2
        if run is not None and run.guard_hit:
            # the guard's write came first, whatever stopped the slice (an overflow runs on
            # into unmapped memory): the hook would have stopped there
            saved = (err, self._pending_kind)
            self._pending_kind = None
            self._find_guard_write(n)
            if self._pending_kind is not None:
                err = None
            else:
                err, self._pending_kind = saved
        if err is not None or self._pending_kind is not None:
            self.pending = self._report(err, n)
            return 0
        if self._idle:
            self._skip_idle_store()
            return 0
        if self._stopped:
            self._stopped = False
            return 0
        self.instructions += n
        return n

    def _find_guard_write(self, n: int) -> None:
        """The slice changed the stack guard: run it again from its snapshot (the peripherals
        answering from the log) with the guard's write hook, which stops at the write and
        names it, as the hook does on the pure-Python path; the core is left there. No
        write found (cannot happen: the change was a write) leaves _pending_kind None."""
        uc = self.uc
        lo, hi = self.guard or (0, 0)
        uc.context_restore(self._ctx)
        ctypes.memmove(self._sram, self._sram_snap, SRAM_SIZE)
        if self._run is not None:
            self._run.next_ready = 0
        hook = uc.hook_add(UC_HOOK_MEM_WRITE, self._on_guard, begin=lo, end=hi - 1)
        self._guard_searching = True
        self.bus.start_replay()
        try:
            uc.emu_start(self._begin, _NEVER, 0, n)
        except UcError:
            pass
        finally:
            self.bus.stop_replay()
            self._guard_searching = False
            uc.hook_del(hook)
            self._clear_idle_flag()

    def _clear_idle_flag(self) -> None:
        """A replay's idle request is not the core's (as request_idle ignores it then)."""
        if self._idle_flag is not None:
            self._idle_flag[0][self._idle_flag[1]] = 0

    def _skip_idle_store(self) -> None:
        if self._run is not None and self._run.pc_read:  # read by fm_run
            vals = self._pc_cpsr.vals
            pc, cpsr = vals[0], vals[1]
        else:
            pc, cpsr = self._pc_cpsr.read()
        ok = self._idle_ok.get(pc)
        if ok is None:
            code = bytes(self.uc.mem_read(pc, 4))
            text = disassemble(code, pc)
            ok = text.startswith("str") and "!" not in text and "], #" not in text
            self._idle_ok[pc] = ok
        if not ok:
            self._pending_kind = ("model", f"PCON written by an instruction the idle model "
                                           f"cannot skip at 0x{pc:08x}")
            self.pending = self._report(None, 0)
            return
        # PC is not written back: the next slice starts at the resume address (emu_start
        # sets PC), or the IRQ entry writes it
        self._resume = (pc + 4, cpsr)

    # ---- reports ------------------------------------------------------------------------

    def _report(self, err: UcError | None, n: int) -> FaultReport:
        uc = self.uc
        pc = self.pc
        kind, message = self._pending_kind or ("fault", "")
        if err is not None:
            if self._invalid is not None:
                access, addr, _value = self._invalid
                kind, verb = _ACCESS.get(access, ("data abort", "access to"))
                what = region_name(addr)
                if access == UC_MEM_WRITE_PROT and addr < FLASH_SIZE:
                    what = "on-chip flash (read-only: it is written through IAP, not stores)"
                message = f"{verb} 0x{addr:08x}: {what}"
                if access in (UC_MEM_FETCH_UNMAPPED, UC_MEM_FETCH_PROT):
                    pc = addr
            elif err.errno == UC_ERR_INSN_INVALID:
                kind = "undefined instruction"
                # unicorn leaves PC at the instruction or past it, depending on the block
                step = 2 if self.cpsr & T_BIT else 4
                for cand in (pc, (pc - step) & 0xFFFF_FFFF):
                    text = disassemble(bytes(uc.mem_read(cand, 4)), cand,
                                       bool(self.cpsr & T_BIT))
                    if text.startswith(("udf", ".word")):
                        pc = cand
                        break
                code = bytes(uc.mem_read(pc, 4))
                message = f"0x{int.from_bytes(code, 'little'):08x} at 0x{pc:08x} is not an " \
                          f"ARM7TDMI instruction"
            elif err.errno in (UC_ERR_READ_UNMAPPED, UC_ERR_WRITE_UNMAPPED,
                               UC_ERR_FETCH_UNMAPPED, UC_ERR_READ_PROT, UC_ERR_WRITE_PROT,
                               UC_ERR_FETCH_PROT):
                kind, message = "data abort", str(err)
            else:
                kind, message = "fault", f"unicorn: {err}"
        trace = self._replay_trace(n, pc)
        regs = [int(uc.reg_read(r)) for r in _REGS]
        report = FaultReport(kind, message, pc, int(uc.reg_read(UC_ARM_REG_LR)),
                             int(uc.reg_read(UC_ARM_REG_SP)), self.cpsr, regs,
                             self._time_s(), self.image.function_at(pc), trace)
        self._pending_kind = None
        return report

    def _replay_trace(self, n: int, fault_pc: int) -> list[TraceLine]:
        """Rerun the slice from its snapshot with an instruction hook (peripherals answer from
        the log): the last TRACE_DEPTH instructions before the fault."""
        if self._ctx is None or n <= 0:
            return self._static_trace(fault_pc)
        uc = self.uc
        now_ctx = uc.context_save()
        now_ram = bytes(uc.mem_read(SRAM_BASE, SRAM_SIZE))
        uc.context_restore(self._ctx)
        uc.mem_write(SRAM_BASE, self._sram_snap.raw)
        begin = self._begin  # the slice's start (unicorn's PC after an idle slice is not it)
        self._tracing = deque(maxlen=TRACE_DEPTH)
        hooks = [uc.hook_add(UC_HOOK_CODE, self._on_code)]
        if self._guard_check and self.guard is not None:  # stop where the run did
            hooks.append(uc.hook_add(UC_HOOK_MEM_WRITE, self._on_guard, begin=self.guard[0],
                                     end=self.guard[1] - 1))
        self.bus.start_replay()
        try:
            uc.emu_start(begin, _NEVER, 0, n)
        except UcError:
            pass
        finally:
            self.bus.stop_replay()
            for hook in hooks:
                uc.hook_del(hook)
            self._clear_idle_flag()
        addrs = list(self._tracing)
        self._tracing = None
        uc.context_restore(now_ctx)
        uc.mem_write(SRAM_BASE, now_ram)
        if not addrs:
            return self._static_trace(fault_pc)
        if addrs[-1] != fault_pc and fault_pc < FLASH_SIZE:
            addrs.append(fault_pc)
        return [self._line(a) for a in addrs]

    def _static_trace(self, pc: int) -> list[TraceLine]:
        if not (FLASH_BASE <= pc < FLASH_SIZE - 4 or SRAM_BASE <= pc < SRAM_BASE + SRAM_SIZE):
            return []
        return [self._line(a) for a in range(max(0, pc - 4 * (TRACE_DEPTH - 1)), pc + 4, 4)]

    def _line(self, addr: int) -> TraceLine:
        thumb = bool(self.cpsr & T_BIT)
        try:
            code = bytes(self.uc.mem_read(addr, 4))
        except UcError:
            return TraceLine(addr, b"", "(not readable)")
        return TraceLine(addr, code, disassemble(code, addr, thumb),
                         self.image.function_at(addr))
