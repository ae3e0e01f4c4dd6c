"""The heading loop as a control engineer checks it: frequency response and margins, identified
from the emulated loop (not from a model of it).

In-process (like :mod:`.allan`): a calibrated device drives a long straight run at 0.32 m/s;
a sinusoidal yaw-rate disturbance d = A sin(w t) is added to the body (``Robot.extra_yaw_rad_s``,
held per 10 ms period), whose heading alone would be psi_d = integral d dt. With the loop
closed the body's true heading is psi = S(jw) psi_d, S = 1 / (1 + L), so correlating psi and
psi_d with sin and cos over whole periods (after two periods of settling) gives S, hence the
loop gain L = 1/S - 1 at each w; the crossover is where |L| = 1 (interpolated on log w) and the
phase margin 180 deg + arg L there. The amplitude keeps psi_d at 1 deg, twenty times the dead
zone, so the loop is in its linear range. Plus a step: a 1 deg heading kick (one period of
yaw rate) and the heading's recovery.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the emulator loads only when an identification runs
    from firmware_emulator.device import Device
    from firmware_emulator.simulate import InProcessHost

OMEGAS_RAD_S = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0)
QUICK_OMEGAS_RAD_S = (3.0, 8.0)
AMPLITUDE_DEG = 1.0
PERIOD_S = 0.01


@dataclass(frozen=True)
class LoopResult:
    omegas: list[float]
    gain: list[float]        # |L(jw)|
    phase_deg: list[float]   # arg L(jw), degrees
    crossover_rad_s: float
    phase_margin_deg: float
    step_t_s: list[float]
    step_heading_deg: list[float]


def _boot(seed: int) -> tuple[Device, InProcessHost]:
    from firmware_emulator.config import EmulatorConfig
    from firmware_emulator.simulate import _boot, _prepare
    from protocol import CmdStraight

    cfg = _prepare(EmulatorConfig(), seed, True)
    dev, host = _boot(cfg, True, 10_000)
    host.command(CmdStraight, distance_mm=100_000, speed_mm_s=320)  # 312 s: long enough
    host.run(300)  # up to speed
    return dev, host


def identify(seed: int = 0, omegas: tuple[float, ...] = OMEGAS_RAD_S) -> LoopResult:
    dev, host = _boot(seed)
    robot = dev.plant.robot
    amp = math.radians(AMPLITUDE_DEG)
    gains, phases = [], []
    for w in omegas:
        per = max(1, round(2 * math.pi / w / PERIOD_S))
        w_q = 2 * math.pi / (per * PERIOD_S)  # a whole number of periods per cycle
        psi0 = robot.pose[2]
        psi_d = 0.0
        xs, ds = [], []
        for k in range(5 * per):
            d = amp * w_q * math.sin(w_q * k * PERIOD_S)
            robot.extra_yaw_rad_s = d
            host.step()
            psi_d += d * PERIOD_S
            if k >= 2 * per:
                xs.append(robot.pose[2] - psi0)
                ds.append(psi_d)
        robot.extra_yaw_rad_s = 0.0
        t = (np.arange(2 * per, 5 * per) + 1) * PERIOD_S
        basis = np.exp(-1j * w_q * t)
        x = np.asarray(xs) - np.mean(xs)
        dd = np.asarray(ds) - np.mean(ds)
        s = complex(np.sum(x * basis) / np.sum(dd * basis))
        loop = 1.0 / s - 1.0
        gains.append(abs(loop))
        phases.append(math.degrees(math.atan2(loop.imag, loop.real)))
        host.run(200)
    wc, pm = _crossover(list(omegas), gains, phases)
    # step: a 1 deg heading kick in one period, then the recovery over 6 s
    psi0 = robot.pose[2]
    robot.extra_yaw_rad_s = amp / PERIOD_S
    host.step()
    robot.extra_yaw_rad_s = 0.0
    ts, hs = [0.0], [math.degrees(robot.pose[2] - psi0)]
    for k in range(600):
        host.step()
        ts.append((k + 1) * PERIOD_S)
        hs.append(math.degrees(robot.pose[2] - psi0))
    return LoopResult(list(omegas), gains, phases, wc, pm, ts, hs)


def _crossover(omegas: list[float], gains: list[float], phases: list[float]
               ) -> tuple[float, float]:
    for i in range(len(omegas) - 1):
        g0, g1 = gains[i], gains[i + 1]
        if g0 >= 1.0 > g1:
            f = math.log(g0) / (math.log(g0) - math.log(g1))
            wc = math.exp(math.log(omegas[i]) + f * (math.log(omegas[i + 1]) - math.log(omegas[i])))
            ph = phases[i] + f * (phases[i + 1] - phases[i])
            return wc, 180.0 + ph
    return float("nan"), float("nan")
