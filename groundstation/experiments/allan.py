"""The gyro's noise as an engineer checks it: an Allan deviation from a long run at rest.

Not a ground-station experiment (an hour of device time at rest would only exercise the
link): the emulated gyro and ADC (:mod:`firmware_emulator.hardware`) are stepped in-process
for ``duration_s`` of device time at rest, each servo period's 100 ADC samples are summed and
turned into a rate exactly as the firmware does (the null taken as the run's mean), and the
overlapping Allan deviation of those 10 ms rates is compared with the datasheet's noise
density: for white rate noise of one-sided density N, sigma(tau) = N / sqrt(2 tau).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PERIOD_S = 0.01
DURATION_S = 3600.0
QUICK_DURATION_S = 120.0


@dataclass(frozen=True)
class AllanResult:
    duration_s: float
    taus_s: NDArray[np.float64]
    adev_dps: NDArray[np.float64]
    white_dps: NDArray[np.float64]
    """N / sqrt(2 tau) from the datasheet density the model uses."""
    density_dps_rt_hz: float
    measured_at_1s_dps: float
    """Allan deviation at tau = 1 s (interpolated on the log grid)."""
    arw_deg_rt_h: float
    """Angle random walk read from the measurement: sigma(1 s) x 60, in deg/sqrt(h) (IEEE 952:
    sigma(tau) = ARW / sqrt(tau) on the white-noise slope)."""
    min_adev_dps: float
    min_tau_s: float


def rest_rates(duration_s: float, seed: int = 0) -> NDArray[np.float64]:
    """The firmware's per-period rate (deg/s) at rest for ``duration_s`` of device time.

    At rest the body contributes nothing (zero yaw rate, no acceleration), so the plant's
    gyro, ADC and board temperature are stepped alone, in blocks of 10 s (the models give the
    same samples for any blocking), from the same seeded unit a device with ``seed`` has."""
    from firmware_emulator.hardware import Plant, PlantParams

    plant = Plant(PlantParams(seed=seed))
    gyro, adc, temp = plant.gyro, plant.adc, plant.temperature
    per = 100
    block = 100_000
    n_ticks = round(duration_s / PERIOD_S) * per
    sums = np.empty(n_ticks // per)
    tick = 0
    while tick < n_ticks:
        k = min(block, n_ticks - tick)
        codes = adc.convert(gyro.step(np.zeros(k), temp.block(tick, k)))
        sums[tick // per:(tick + k) // per] = codes.reshape(-1, per).sum(axis=1)
        tick += k
    counts_per_dps = adc.counts_per_dps(gyro.params.sensitivity_v_per_dps)
    return (sums - sums.mean()) / (per * counts_per_dps)


def allan_deviation(rates: NDArray[np.float64], dt: float,
                    points_per_decade: int = 8) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Overlapping Allan deviation of a rate series sampled every ``dt`` (IEEE Std 952)."""
    theta = np.concatenate(([0.0], np.cumsum(rates) * dt))
    n = len(rates)
    ms = np.unique(np.logspace(0, math.log10(max(1, n // 4)),
                               points_per_decade * max(1, int(math.log10(max(2, n // 4))) + 1))
                   .astype(int))
    taus, devs = [], []
    for m in ms:
        d = theta[2 * m:] - 2 * theta[m:-m] + theta[:-2 * m]
        tau = m * dt
        taus.append(tau)
        devs.append(math.sqrt(float(np.mean(d * d)) / (2 * tau * tau)))
    return np.array(taus), np.array(devs)


def run(duration_s: float = DURATION_S, seed: int = 0) -> AllanResult:
    from firmware_emulator.model_sources import gyro_defaults

    density = gyro_defaults().noise_density_dps_rt_hz
    taus, adev = allan_deviation(rest_rates(duration_s, seed), PERIOD_S)
    white = density / np.sqrt(2.0 * taus)
    at1 = float(np.exp(np.interp(0.0, np.log(taus), np.log(adev))))
    i = int(np.argmin(adev))
    return AllanResult(duration_s, taus, adev, white, density, at1, at1 * 60.0,
                       float(adev[i]), float(taus[i]))
