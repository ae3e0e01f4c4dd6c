"""ArmDevice: the firmware's ARM image on the emulated LPC2294, with the plant behind its pins.

The same API as :class:`firmware_emulator.device.Device` (what the runtime drives: receive,
note_uart_overruns, advance, take_tx, tx_pending, host_echo_time_ms, tick, time_ms, truth),
so the pty/TCP server, lockstep and the ground station work unchanged.

Time. Device time runs in 60 MHz units from reset (:mod:`.clock`). The board's time origin is
one tick before Timer0's first match: plant tick t covers ``origin + [6000 t, 6000 (t + 1))``.
The boot code before it (clock set-up, ADC set-up, the build id's CRC) runs in
:meth:`ArmDevice.__init__`, before the plant's time starts; the device is then at tick 0.
Servo period k is ``[origin + 600000 k, origin + 600000 (k + 1))``: at its start the motor
controller's status frame is delivered (:mod:`.motorlink`) and Timer0's match fires, whose
ISR reads the period's last sample, and the main loop runs the core's fw_period().

Between events the core runs in slices of the instructions that fit until the next event
(CPI 1.5), or, once it has written PCON.IDL, the clock jumps to the next event: the timer's
next match or the period's end. :meth:`ArmDevice.advance` stops the chip ``RX_LEAD`` (1 ms)
before the period's end and runs that last millisecond at the next call, after
:meth:`ArmDevice.receive`: host bytes the runtime put on the line during a period reach UART0
then, and the main loop decodes them in its idle ticks before the boundary, as a board decodes
bytes while they arrive; the model parses them at the next period, and so does the chip. Bytes
UART0 has finished sending go to the runtime's TX line through :meth:`take_tx`.

The plant is stepped one 100-tick block at a time, when the ADS1256 is first asked for a
conversion of the block or at the period's end. The firmware sends its wheel command inside
the period's first tick (firmware/README.md, "Actuation inside the first tick"), before the
block is needed; but its reporting often outlasts that tick, and a period whose commands take
longer would send the command later: a block stepped while the period's work (fw_period
entered, fw_report not yet) is still running is therefore speculative, and a wheel command,
cut or epoch that comes later in the same period rewinds the plant to the block's start and
steps it again with the event at its true tick (``stats()["rewinds"]``). Commands cannot
affect the samples already read (the motor link takes 42 ticks); an epoch's restarted noise
can, for the one or two samples read before it, which is what the chip's timing means then.

The plant, its ground truth and the epoch rule (the slow states' rest between activities) are
Device's (:class:`~firmware_emulator.device.PlantSide`): the board's sim port reports the
epochs, pose resets and, after each fw_period, the core's state, where an activity ends.
"""

from __future__ import annotations

import pickle
import struct
from collections.abc import Callable
from pathlib import Path
from types import FunctionType
from typing import IO, Any

from unicorn import UC_HOOK_CODE

from protocol import Frame as ProtoFrame
from protocol import Heartbeat, Message, StreamDecoder

from ..config import EmulatorConfig
from ..device import BUSY_STATES, PlantSide
from ..errors import DeviceError
from ..hardware import Plant, PlantBlock, PlantTruth
from .ads1256 import Ads1256
from .bus import (
    FAST_CLEAR,
    FAST_COUNT,
    FAST_IDLE,
    FAST_SPI_DATA,
    FAST_SPI_STATUS,
    FAST_SPI_WRITE,
)
from .clock import CPI_DEN, CPI_NUM, UNITS_PER_S, UNITS_PER_TICK, units_per_instruction
from .cpu import Cpu
from .errors import ArmFault, ImageError
from .faults import FaultReport
from .image import Image, load_image
from .line import Frame, compatible, receive
from .memmap import (
    GPIO_BASE,
    PINSEL_BASE,
    SPI0_BASE,
    SYSCON_BASE,
    TIMER0_BASE,
    UART0_BASE,
    UART1_BASE,
    VIC_BASE,
)
from .motorlink import CONTROLLER_FRAME, MotorLink, status_frame
from .pins import Gpio, PinSel
from .simport import SIM_PORT_BASE, SimPort, boot_block
from .spi import FLAG as SPI_FLAG
from .spi import QUEUE as SPI_QUEUE
from .spi import Spi
from .syscon import FLAG as SYSCON_FLAG
from .syscon import PCON, SysCon
from .timer import Timer
from .uart import Uart
from .vic import CH_SPI0, CH_TIMER0, CH_UART0, CH_UART1, EOI_FLAG, Vic

TICKS_PER_PERIOD = 100
UNITS_PER_PERIOD = UNITS_PER_TICK * TICKS_PER_PERIOD
PIN_ADS_CS, PIN_MOTOR_CUT, PIN_ADS_DRDY = 7, 10, 16
BOOT_LIMIT_S = 2.0
"""Reset to Timer0 start: longer is reported as a hang."""
DEFAULT_HANG_MS = 500
RX_LEAD = UNITS_PER_TICK * 10
"""How long before a period's boundary the chip stops in :meth:`ArmDevice.advance`: host
bytes the runtime puts on the line during a period (:meth:`ArmDevice.receive`, between two
advances) reach UART0 1 ms before its end, and the main loop, which wakes every tick,
decodes them then, as a board decodes them while they arrive; the boundary's work is then
the board's (the wheel command inside the period's first tick), not a whole period's
decoding at once. 1 ms decodes the 115 bytes 10 ms carry at 115200 baud several times."""
REPO = Path(__file__).resolve().parents[2]
DEFAULT_ELF = REPO / "firmware" / "build" / "lpc2294" / "gyrobot.elf"


class ArmDevice(PlantSide):
    """The LPC2294 running ``elf`` (default: what ``make firmware`` built). The plant, its
    truth and the epoch rule are :class:`~firmware_emulator.device.PlantSide`'s, as Device's."""

    def __init__(self, config: EmulatorConfig | None = None, *, elf: str | Path | None = None,
                 host_baud: int = 115200, trace_mmio: IO[str] | None = None,
                 hang_ms: int = DEFAULT_HANG_MS) -> None:
        cfg = config if config is not None else EmulatorConfig()
        if cfg.transport != "wire":
            raise DeviceError("the ARM firmware speaks bytes: config.transport must be 'wire'")
        self.config = cfg
        path = Path(elf) if elf is not None else DEFAULT_ELF
        if elf is None and not path.exists():
            raise ImageError(f"no firmware image at {path}: run `make firmware` first, or "
                             f"give --elf PATH")
        self.image: Image = load_image(path)
        self._init_plant_side(cfg)
        self._blocks: dict[int, PlantBlock] = {}
        self._codes_of: PlantBlock | None = None  # the block _codes are of
        self._codes: list[int] = []
        self._boundary_truth: PlantTruth | None = None
        self._boundary_slow = (self.plant.gyro.drift_dps, self.plant.thermal_tick)
        self._period_busy = False  # in the servo period's work (fw_period entered, no idle)
        # the plant's state before a speculative block: pickled, and its function-valued
        # attributes (instance-level wrappers) as they are, as deepcopy would keep them
        self._spec: tuple[bytes, dict[str, Any]] | None = None
        self._spec_events: list[tuple[Any, ...]] = []
        self.rewinds = 0
        self.tick = 0
        self.now = 0
        self.origin: int | None = None
        self._host_frame = Frame(host_baud)
        self._host_out = bytearray()
        self._host_raw = bytearray()
        self._host_compat: tuple[Frame | None, bool] = (None, False)
        self._echo_decoder = StreamDecoder()
        self._echo_next: int | None = None
        self._host_echo: int | None = None
        self._wire_decoder: StreamDecoder | None = None
        self._hang_units = hang_ms * UNITS_PER_S // 1000
        self._last_period_at: int | None = None
        self.periods_entered = 0
        self.late_commands = 0
        self._build(trace_mmio)
        self._boot()

    # ---- the chip -----------------------------------------------------------------------

    def _build(self, trace: IO[str] | None) -> None:
        now: Callable[[], int] = lambda: self.now  # noqa: E731
        self.cpu = cpu = Cpu(self.image, self._time_s, lambda: self.now / UNITS_PER_S)
        cpu.bus.trace = trace
        fault = cpu.fault

        def model_fault(msg: str) -> None:
            fault("model", msg)

        self.syscon = SysCon(now, cpu.request_idle, model_fault)
        pclk = lambda: self.syscon.pclk_hz  # noqa: E731
        self.pinsel = PinSel()
        self.gpio = Gpio(self.pinsel)
        self.timer = Timer(now, pclk, model_fault)
        self.syscon.on_clock_change = self._clock_changed
        self.timer.on_start = cpu.stop_early  # the next match must bound the running slice
        self.uart0 = Uart("UART0", now, pclk, lambda: self.pinsel.connected("UART0"),
                          self._host_byte)
        self.uart1 = Uart("UART1", now, pclk, lambda: self.pinsel.connected("UART1"),
                          self._motor_byte)
        self.uart1.early_sink = True
        self.motor_link = MotorLink(lambda: self.uart1.frame, self._motor_command)
        self.ads = Ads1256(self._since_origin, self._sample, self._temp_sample)
        self.spi = Spi(self.ads, pclk, lambda: self.pinsel.connected("SPI0"),
                       lambda: not (self.gpio.out >> PIN_ADS_CS) & 1
                       and (self.gpio.dir >> PIN_ADS_CS) & 1 == 1, model_fault)
        self.gpio.inputs[PIN_ADS_DRDY] = self.ads.drdy_level
        self.gpio.on_edge[PIN_MOTOR_CUT] = self._cut_edge
        self.vic = Vic(model_fault)
        self.vic.sources = {CH_TIMER0: self.timer.irq_requested, CH_UART0: self.uart0.irq,
                            CH_UART1: self.uart1.irq, CH_SPI0: self.spi.irq}
        bus = cpu.bus
        # the status registers the drivers spin on are mirrored: read without a callback
        bus.map(PINSEL_BASE, self.pinsel)
        # the C fast path (where it is built) answers the ISR's clear of T0IR and its end of
        # interrupt, the PCON idle request, SPI0's polls and the mirrored status registers
        bus.map(TIMER0_BASE, self.timer, fast_writes={0x00: FAST_CLEAR})
        # PCON's idle request (every tick) is the C fast path's where it is built: a flag
        # the core looks at after the slice
        bus.map(SYSCON_BASE, self.syscon, fast_writes={PCON: FAST_IDLE}, flag=SYSCON_FLAG)
        cpu.idle_flag = bus.flag(SYSCON_BASE)
        # VICVectAddr is mirrored too: the IRQ vector's load of it is answered at IRQ entry
        bus.map(VIC_BASE, self.vic, mirrors=(0x030,), fast_writes={0x030: FAST_COUNT},
                flag=EOI_FLAG)
        for dev, base in ((self.timer, TIMER0_BASE), (self.vic, VIC_BASE)):
            shared = bus.shared(base)
            if shared is not None:
                dev.bind(shared)
        self._vect = bus.mirror(VIC_BASE + 0x030)
        bus.map(UART0_BASE, self.uart0, mirrors=(0x14,))
        bus.map(UART1_BASE, self.uart1, mirrors=(0x14,))
        # SPI0 as MMIO: each byte is an S0SPDR write (the model's), an S0SPSR poll and an
        # S0SPDR read (the C fast path's, from the model's words, where it is built)
        # S0SPDR writes too, for the rest of a conversion once the first byte queued it
        bus.map(SPI0_BASE, self.spi, fast_reads={0x04: FAST_SPI_STATUS, 0x08: FAST_SPI_DATA},
                fast_writes={0x08: FAST_SPI_WRITE}, flag=SPI_FLAG, shared=SPI_QUEUE)
        shared = bus.shared(SPI0_BASE)
        if shared is not None:
            self.spi.bind(shared)
            spi_sync = self.spi.sync

            def settle() -> None:  # the queue ends at the model's next callback
                if spi_sync():
                    bus.log_live(SPI0_BASE)

            bus.settle = settle
            cpu.after_slice = spi_sync
        bus.map(GPIO_BASE, self.gpio, mirrors=(0x00,))
        self.uart0.mirror = bus.mirror(UART0_BASE + 0x14)
        self.uart1.mirror = bus.mirror(UART1_BASE + 0x14)
        self.gpio.mirror = bus.mirror(GPIO_BASE + 0x00)
        self.ads.on_read = self.gpio.refresh  # a conversion read raises /DRDY
        for dev in (self.uart0, self.uart1, self.gpio):
            dev.refresh()
        boot = self.image.symbol("board_emu_boot")
        self._mailbox = self.image.symbol("board_emu_truth")
        if boot is not None:
            cpu.uc.mem_write(boot, boot_block(self.config.capabilities,
                                              self.config.tx_buffer_bytes,
                                              dict(self.config.params),
                                              getattr(self.config, "protocol_minor", 0)))
            bus.map(SIM_PORT_BASE, SimPort(self._on_epoch, self._anchor_odom_frame,
                                           self._truth_words, self._write_mailbox,
                                           self._on_state))
        period = self.image.symbol("fw_period")
        if period is not None:
            cpu.uc.hook_add(UC_HOOK_CODE, self._on_period, begin=period, end=period)
        # the core's reporting starts after its wheel command, cut and epoch: the period
        # can no longer change the plant, so a block stepped from then on is not speculative
        # (no snapshot of the plant to rewind to: it costs a deep copy)
        report = self.image.symbol("fw_report")
        if report is not None:
            cpu.uc.hook_add(UC_HOOK_CODE, self._on_report, begin=report, end=report)

    def _clock_changed(self) -> None:
        self.timer.rebase_clock()
        self.uart0.clock_changed()
        self.uart1.clock_changed()

    def _time_s(self) -> float:
        return (self.now - (self.origin or 0)) / UNITS_PER_S

    def _since_origin(self) -> int | None:
        return None if self.origin is None else self.now - self.origin

    def _on_period(self, uc: object, addr: int, size: int, _ud: object) -> None:
        if not self.cpu.bus.replaying:
            self._last_period_at = self.now
            self.periods_entered += 1
            self._period_busy = True

    def _on_report(self, uc: object, addr: int, size: int, _ud: object) -> None:
        if not self.cpu.bus.replaying:
            self._period_busy = False

    # ---- running ------------------------------------------------------------------------

    def _boot(self) -> None:
        limit = self.now + int(BOOT_LIMIT_S * UNITS_PER_S)
        step = UNITS_PER_TICK * 10
        while self.timer.started_at is None:
            if self.now >= limit:
                self._raise("hang", f"Timer0 was not started within {BOOT_LIMIT_S:g} s of "
                                    f"reset: the board's time never began")
            self._run_until(min(limit, self.now + step), boot=True)
        # the board's time origin: one tick before Timer0's first match (the plant's tick
        # grid then lines up with the firmware's sampling whatever its timer set-up)
        first = self.timer.next_match()
        self.origin = (first - UNITS_PER_TICK) if first is not None else self.timer.started_at
        if self._last_period_at is None:
            self._last_period_at = self.now

    def advance(self, periods: int = 1) -> None:
        """Run ``periods`` servo periods of the chip (10 ms of device time each)."""
        for _ in range(periods):
            assert self.origin is not None
            start = self.origin + self.tick * UNITS_PER_TICK
            if self.now < start:  # the last RX_LEAD of the period before, host bytes in
                self._run_until(start)
            self._host_echo = self._echo_next if self._echo_next is not None else \
                self._host_echo
            if self.tick > 0:  # the controller's status of the period that just ended
                self._ensure_plant(self.tick)
                enc = self.plant.motor.encoder_counts()
                spd = self.plant.motor.measured_speed_mm_s()
                self.uart1.deliver(status_frame(enc[0], enc[1], spd[0], spd[1]),
                                   CONTROLLER_FRAME)
            self._ensure_plant(self.tick)
            self._spec = None
            self._period_busy = False
            self._mark_boundary()
            if self.now < start:
                self.now = start
            self._run_until(start + UNITS_PER_PERIOD - RX_LEAD)
            self.tick += TICKS_PER_PERIOD
            self._ensure_plant(self.tick)
            self._trim_blocks()

    def _run_until(self, end: int, boot: bool = False) -> None:
        # the scheduler's loop runs twice a tick: what it asks of the models is bound once
        cpu = self.cpu
        timer = self.timer
        vic = self.vic
        syscon = self.syscon
        uart0, uart1, gpio = self.uart0, self.uart1, self.gpio
        next_match, fire_match = timer.next_match, timer.fire_match
        hang_units = self._hang_units
        while True:
            now = self.now
            m = next_match()
            while m is not None and m <= now:
                fire_match()
                m = next_match()
            if now >= end or (boot and timer.started_at is not None):
                break
            begin = None
            if vic.irq_pending():
                cpu.wake()
                pc, cpsr = cpu.pc_cpsr()
                if not cpsr & 0x80:
                    self._vect(vic.take())  # what the vector's load will find
                    cpu.enter_irq(pc, cpsr, deferred=True)  # the slice below writes it
                    begin = 0x18
            stop = end if m is None or m > end else m
            if cpu.idle:
                self._period_busy = False
                self.now = now = stop
            else:
                cclk = syscon.cclk_hz
                # instructions_in(stop - now, cclk), inline: once a slice
                n = (stop - now) * CPI_DEN * cclk // (CPI_NUM * UNITS_PER_S)
                if n < 1:
                    n = 1
                uart0.refresh()
                uart1.refresh()
                gpio.refresh()
                done = cpu.run(n, begin)
                if cpu.pending is not None:
                    report = cpu.pending
                    cpu.pending = None
                    raise ArmFault(report)
                if done == n:
                    self.now = max(stop, self.now + int(n * units_per_instruction(cclk)))
                now = self.now
            uart0.flush_tx(now)
            if self._host_raw:
                self._host_flush()
            uart1.flush_tx(now)
            last_at = self._last_period_at
            if not boot and last_at is not None and now - last_at > hang_units:
                last = (last_at - (self.origin or 0)) / UNITS_PER_S * 1e3
                self._raise("hang", f"no servo period (fw_period) for "
                                    f"{hang_units * 1000 // UNITS_PER_S} ms of device "
                                    f"time; the last began at {last:.1f} ms")

    def _raise(self, kind: str, message: str) -> None:
        cpu = self.cpu
        cpu._pending_kind = (kind, message)  # noqa: SLF001 - the report builder's input
        report: FaultReport = cpu._report(None, cpu.last_n)  # noqa: SLF001
        raise ArmFault(report)

    # ---- plant --------------------------------------------------------------------------

    def _ensure_plant(self, tick: int) -> None:
        """Step the plant (whole blocks) until it has simulated the ticks before ``tick``.

        A block stepped while the firmware is still in its servo period's work is
        speculative: the plant's state before it is kept, so that a wheel command, cut or
        epoch the firmware sends later in the same period can be put in at its true tick
        (:meth:`_late`) instead of a block late."""
        plant = self.plant
        while plant.tick < tick:
            start = plant.tick
            if self._period_busy and start == self.tick and self._spec is None:
                # pickled, not deep-copied: the same objects back, in a third of the time
                # (it is taken in most periods, used only by a rewind)
                state = plant.__dict__
                kept = {k: v for k, v in state.items() if isinstance(v, FunctionType)}
                self._spec = (pickle.dumps({k: v for k, v in state.items() if k not in kept},
                                           pickle.HIGHEST_PROTOCOL), kept)
                self._spec_events = []
            self._blocks[start] = plant.step(TICKS_PER_PERIOD)

    def _late(self, event: tuple[Any, ...]) -> bool:
        """Put ``event`` into the current period's already stepped block at its true time:
        rewind the plant to the block's start, replay the period's earlier late events, add
        this one and step the block again. False when there is nothing to rewind."""
        if self._spec is None or self.plant.tick != self.tick + TICKS_PER_PERIOD:
            return False
        plant = self.plant
        plant.__dict__.clear()
        plant.__dict__.update(pickle.loads(self._spec[0]))
        plant.__dict__.update(self._spec[1])
        for old in self._spec_events:
            self._apply(old, replay=True)
        self._spec_events.append(event)
        self._apply(event, replay=False)
        self._blocks[self.tick] = plant.step(TICKS_PER_PERIOD)
        self.rewinds += 1
        return True

    def _apply(self, event: tuple[Any, ...], replay: bool) -> None:
        # a replay bypasses instance-level wrappers (tests record each event once)
        plant = self.plant
        if event[0] == "command":
            _, left, right, tick = event
            if replay:
                Plant.command_wheels(plant, left, right, tick)
            else:
                plant.command_wheels(left, right, tick)
        elif event[0] == "cut":
            if replay:
                Plant.emergency_cut(plant)
            else:
                plant.emergency_cut()
        elif event[0] == "epoch":
            self._epoch_now(event[2], self.tick)

    def _trim_blocks(self) -> None:
        for start in [s for s in self._blocks if s < self.tick - 2 * TICKS_PER_PERIOD]:
            del self._blocks[start]

    def _block_at(self, tick: int) -> PlantBlock | None:
        self._ensure_plant(tick + 1)
        return self._blocks.get(tick - tick % TICKS_PER_PERIOD)

    def _sample(self, tick: int) -> int:
        # three conversions a tick: the block's codes as ints once, the plant stepped only
        # when the tick is beyond it (what _block_at does)
        if self.plant.tick <= tick:
            self._ensure_plant(tick + 1)
        block = self._blocks.get(tick - tick % TICKS_PER_PERIOD)
        if block is None:
            return 0
        if block is not self._codes_of:
            self._codes_of = block
            self._codes = [int(c) for c in block.adc_counts]
        return self._codes[tick - block.start_tick]

    def _temp_sample(self, tick: int) -> int:
        """The TEMP pin's conversion at ``tick``: its block's, as the other firmware paths
        sense it (the plant converts it at the board's read schedule)."""
        block = self._block_at(tick)
        return 0 if block is None else int(block.temp_counts)

    def _tick_of(self, t: int) -> int:
        return 0 if self.origin is None else max(0, (t - self.origin) // UNITS_PER_TICK)

    def _motor_byte(self, start: int, byte: int) -> None:
        self.motor_link.byte(start, byte)

    def _motor_command(self, left: int, right: int, start: int) -> None:
        tick = self._tick_of(start)
        if tick < self.plant.tick:
            if tick >= self.tick and self._late(("command", left, right, tick)):
                return
            self.late_commands += 1  # cannot rewind: it takes effect a block late
            tick = self.plant.tick
        self.plant.command_wheels(left, right, tick)

    def _cut_edge(self, level: int) -> None:
        if not level:
            return
        if self.plant.tick > self.tick and self._late(("cut",)):
            return
        self.plant.emergency_cut()

    # ---- host UART ----------------------------------------------------------------------

    def _host_byte(self, start: int, byte: int) -> None:
        self._host_raw.append(byte)

    def _host_flush(self) -> None:
        """What the host's receiver (at the line's baud) makes of what UART0 sent."""
        raw = self._host_raw
        if raw:
            frame = self.uart0.frame
            if frame is not self._host_compat[0]:  # asked every tick: once a frame
                self._host_compat = (frame, compatible(frame, self._host_frame))
            if self._host_compat[1]:  # the bytes as sent (what receive() gives then)
                self._host_out += raw
            else:
                self._host_out += receive(bytes(raw), frame, self._host_frame)
            raw.clear()

    def receive(self, data: bytes) -> None:
        """Host bytes (paced by the runtime's line model) into UART0's receiver."""
        if not data:
            return
        self.uart0.deliver(bytes(data), self._host_frame)
        for item in self._echo_decoder.feed(bytes(data)):
            if isinstance(item, ProtoFrame) and isinstance(item.msg, Heartbeat):
                self._echo_next = item.msg.echo_time_ms

    def note_uart_overruns(self, n: int) -> None:
        self.uart0.note_overruns(n)

    def take_tx(self, max_bytes: int) -> bytes:
        out = bytes(self._host_out[:max_bytes])
        del self._host_out[:max_bytes]
        return out

    @property
    def tx_pending(self) -> int:
        return len(self._host_out)

    @property
    def host_echo_time_ms(self) -> int | None:
        return self._host_echo

    @property
    def time_ms(self) -> int:
        return self.tick // 10

    def drain_messages(self) -> list[Message]:
        """Decode everything UART0 has sent so far (tests)."""
        if self._wire_decoder is None:
            self._wire_decoder = StreamDecoder()
        data = self.take_tx(len(self._host_out))
        return [i.msg for i in self._wire_decoder.feed(data) if isinstance(i, ProtoFrame)]

    # ---- emulator hooks (sim port) ------------------------------------------------------

    def _write_mailbox(self, data: bytes) -> None:
        if self._mailbox is not None:
            self.cpu.uc.mem_write(self._mailbox, data)

    def _truth_words(self, time_ms: int) -> bytes | None:
        # the truth after the period that just ended, as Device's: the plant may already be
        # a block further if the period's work outlasted its first tick
        t = self._boundary_truth if self._boundary_truth is not None else self.plant.truth
        return struct.pack("<Iiiiiiii", 1, *self._sim_truth_fields(t))

    def _on_epoch(self, kind: int) -> None:
        """As Device._new_epoch, at the start of the period in which the firmware accepted
        the move (rewinding the period's block if it was already stepped)."""
        self.epoch += 1
        if self.plant.tick > self.tick and self._late(("epoch", kind, self.epoch)):
            return
        self._epoch_now(self.epoch, self.tick)

    def _epoch_now(self, epoch: int, tick: int) -> None:
        super()._epoch_now(epoch, tick)
        if self.plant.tick == self.tick:  # the state at the boundary, with the new drift
            self._mark_boundary()

    def _mark_boundary(self) -> None:
        plant = self.plant
        self._boundary_truth = plant.truth
        self._boundary_slow = (plant.gyro.drift_dps, plant.thermal_tick)

    def _on_state(self, state: int) -> None:
        """The board reports the core's MoveState after each fw_period: as Device after
        each period, an activity that ended starts the rest (with the period start's slow
        states: the plant may already be a block further)."""
        drift, thermal = self._boundary_slow
        self._note_activity(self.tick, state in BUSY_STATES, drift, thermal)

    # ---- figures ------------------------------------------------------------------------

    def stats(self) -> dict[str, Any]:
        """What the chip model did: MMIO callbacks per peripheral (Python), the accesses the C
        fast path answered, slices, instructions."""
        return {
            "mmio_callbacks": dict(self.cpu.bus.counts),
            "mmio_total": self.cpu.bus.total,
            "mmio_fast": self.cpu.bus.fast_accesses,
            "slices": self.cpu.slices,
            "instructions": self.cpu.instructions,
            "late_commands": self.late_commands,
            "rewinds": self.rewinds,
            "periods_entered": self.periods_entered,
            "uart0": dict(self.uart0.stats),
            "uart1": dict(self.uart1.stats),
            "motor_link": dict(self.motor_link.stats),
            "ads1256": dict(self.ads.stats),
            "spi": dict(self.spi.stats),
            "cclk_hz": self.syscon.cclk_hz,
            "pclk_hz": self.syscon.pclk_hz,
            "uart0_baud": self.uart0.baud,
            "uart1_baud": self.uart1.baud,
        }
