"""The board code (start-up, clock, UARTs, SPI/ADS1256, Timer0, motor link) on the emulated
chip, around the small test core of firmware/board/lpc2294/test/fw_stub.c."""

from __future__ import annotations

import io
import struct
from pathlib import Path

import pytest

from firmware_emulator.arm import ArmDevice
from firmware_emulator.config import EmulatorConfig

REC = struct.Struct("<cIiiihhIi")  # the stub's 'P' record


def _records(data: bytes) -> list[tuple[int, int, int, int, int, int, int, int]]:
    out = []
    i = 0
    while i + REC.size <= len(data):
        if data[i:i + 1] != b"P":
            i += 1
            continue
        _, *rest = REC.unpack_from(data, i)
        out.append(tuple(rest))
        i += REC.size
    return out


class Recorder:
    """Wraps the plant: the ADC sum of every block and the sensors at each block's end."""

    def __init__(self, dev: ArmDevice) -> None:
        self.sums: dict[int, int] = {}
        self.temps: dict[int, int] = {}
        self.sensors: dict[int, tuple[int, int, int, int]] = {}
        plant = dev.plant
        step = plant.step

        def recording(n: int = 100):
            block = step(n)
            self.sums[block.start_tick] = int(block.adc_counts.sum())
            self.temps[block.start_tick] = int(block.temp_counts)
            enc, spd = block.encoder_counts, block.measured_speed_mm_s
            self.sensors[block.end_tick] = (enc[0], enc[1], spd[0], spd[1])
            return block

        plant.step = recording


@pytest.fixture
def stub(arm_images: dict[str, Path]) -> ArmDevice:
    return ArmDevice(EmulatorConfig(seed=3), elf=arm_images["stub"])


def test_clock_and_uart_set_up_as_the_board_expects(stub: ArmDevice) -> None:
    s = stub.stats()
    assert s["cclk_hz"] == 60_000_000 and s["pclk_hz"] == 60_000_000  # PLL M=5 P=2, VPBDIV=1
    assert round(s["uart0_baud"]) == 113636  # 60 MHz / (16 x 33): -1.4 % of 115200
    assert round(s["uart1_baud"]) == 19231
    assert stub.pinsel.connected("UART0") and stub.pinsel.connected("UART1")
    assert stub.pinsel.connected("SPI0")


def test_period_sums_and_sensors_reach_the_core(stub: ArmDevice) -> None:
    rec = Recorder(stub)
    stub.receive(b"M" + struct.pack("<hh", 300, 250))  # parsed at the next period
    stub.advance(60)
    recs = _records(stub.take_tx(1 << 20))
    assert len(recs) >= 55
    checked = 0
    for period, adc_sum, enc_l, enc_r, spd_l, spd_r, _ov, temp in recs:
        tick = period * 100
        if period == 0 or tick - 100 not in rec.sums:
            continue
        # the plant's block holds the rate codes over the board's TEMP read, as the board does
        assert adc_sum == rec.sums[tick - 100], f"period {period}: the 100-sample sum"
        assert temp == rec.temps[tick - 100], f"period {period}: the TEMP pin on AIN2"
        assert (enc_l, enc_r, spd_l, spd_r) == rec.sensors[tick], f"period {period}: sensors"
        checked += 1
    assert checked >= 50
    assert recs[-1][2] > 0 and recs[-1][4] > 0  # the wheels turned: the command arrived
    assert stub.motor_link.stats["frames"] == 1 and stub.late_commands == 0
    assert stub.plant.motor.setpoint_mm_s == (300.0, 250.0)


def test_motor_frame_starts_at_its_period(stub: ArmDevice) -> None:
    seen: list[tuple[int, int, int]] = []
    cmd = stub.plant.command_wheels

    def spy(left: int, right: int, tick: int | None = None) -> int:
        seen.append((left, right, int(tick or 0)))
        return cmd(left, right, tick)

    stub.plant.command_wheels = spy
    stub.advance(3)
    stub.receive(b"M" + struct.pack("<hh", -120, 80))
    stub.advance(2)
    assert seen == [(-120, 80, 300)]  # received before period 3, handled at its tick 300


def test_emergency_cut_pin(stub: ArmDevice) -> None:
    stub.receive(b"M" + struct.pack("<hh", 400, 400))
    stub.advance(30)
    assert stub.plant.motor.setpoint_mm_s == (400.0, 400.0)
    stub.receive(b"C")
    stub.advance(2)
    assert stub.plant.motor.setpoint_mm_s == (0.0, 0.0)


def _answer(dev: ArmDevice, command: bytes, periods: int) -> bytes:
    """What the stub sends after its echo of a one-letter ``command``, ``periods`` later."""
    dev.take_tx(1 << 20)
    dev.receive(command)
    dev.advance(periods)
    out = dev.take_tx(1 << 20)
    return out[out.index(command) + 1:]


def test_build_id_board_name_and_boot_block(arm_images: dict[str, Path]) -> None:
    cfg = EmulatorConfig(seed=1, params={"telemetry_rate": 20, "gyro_enabled": 0},
                         capabilities=0x2B)
    dev = ArmDevice(cfg, elf=arm_images["stub"])
    dev.advance(1)
    answer = _answer(dev, b"I", 2)
    serial, caps, nparams = struct.unpack_from("<III", answer)
    name = answer[12:20].rstrip(b"\0")
    assert serial == dev.image.build_id != 0
    assert name == b"LPC2294"
    assert caps == 0x2B and nparams == 2


@pytest.mark.slow
def test_sim_truth_mailbox(stub: ArmDevice) -> None:
    stub.receive(b"M" + struct.pack("<hh", 300, 300))
    stub.advance(100)
    x_um, _y_um, _theta, _rate, _bias, left, right = struct.unpack_from(
        "<iiiiihh", _answer(stub, b"T", 1))
    t = stub.truth
    assert x_um > 100_000 and abs(x_um - t.odom_x_m * 1e6) < 5_000
    assert 250 < left < 350 and 250 < right < 350


def test_wrong_divisor_garbles_the_host_line(arm_images: dict[str, Path]) -> None:
    dev = ArmDevice(EmulatorConfig(seed=3), elf=arm_images["stub_57600"])
    assert round(dev.uart0.baud) == 57692  # 60 MHz / (16 x 65)
    dev.advance(20)
    out = dev.take_tx(1 << 20)
    assert len(out) > 100
    # the right baud gives a record per period with the gyro's sum (about 4.2e8): here none
    assert not any(3e8 < r[1] < 5e8 for r in _records(out))
    dev.receive(b"E!" * 20)  # the firmware cannot read the host either
    dev.advance(3)
    assert b"!" * 5 not in dev.take_tx(1 << 20)


def test_trace_mmio_and_callback_budget(arm_images: dict[str, Path]) -> None:
    buf = io.StringIO()
    dev = ArmDevice(EmulatorConfig(seed=3), elf=arm_images["stub"], trace_mmio=buf)
    before = dev.stats()["mmio_total"]
    dev.advance(10)
    lines = buf.getvalue().splitlines()
    assert any("W  SYSCON   +0x08c  0x000000aa" in ln for ln in lines)  # the PLL feed
    assert any("SPI0" in ln and " R " in ln for ln in lines)
    times = [float(ln.split()[0]) for ln in lines if ln.split()[0][0].isdigit()]
    assert times == sorted(times)
    per_tick = (dev.stats()["mmio_total"] - before) / 1000
    assert per_tick < 25, f"{per_tick:.1f} MMIO callbacks per 100 us tick"
