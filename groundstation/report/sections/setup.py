"""Section: how the runs were made, and how time works under the speed-up."""

from __future__ import annotations

from groundstation.experiments.plan import CALIBRATE_S
from groundstation.experiments.session import SETTLE_MS, SPEEDUP
from groundstation.link.heartbeat import LOCKSTEP_STEP_MS
from groundstation.report.markdown import num
from groundstation.report.sections.base import Context, Section
from groundstation.report.sections.model import REST_QUANTUM_S


def render(ctx: Context) -> Section:
    rep = ctx.rep
    o = rep.options
    factor = rep.device_s / rep.wall_s if rep.wall_s > 0 else float("nan")
    seeds = o.seeds
    text = f"""## 1. How the runs were made

Every run went through the whole stack, as an operator's would: `groundstation` opened the
embedded emulator (`firmware-emulator --speedup {SPEEDUP}` as a child process on a virtual serial
pair, a pty, at 115200 baud), did the handshake (HELLO / DEVICE_INFO), set parameters with
PARAM_SET, calibrated the gyro at rest with CMD_CALIBRATE ({CALIBRATE_S:g} s, before every gyro
run), sent CMD_STRAIGHT, CMD_TURN or CMD_POLYGON, and followed the ACK, MOVE_PROGRESS and
MOVE_RESULT frames. The results come from frames received through the link: the true pose
from SIM_TRUTH (50 Hz, simulation only, never visible to the firmware), the heading loop's
output and dead-zone flag from TELEMETRY (100 Hz), the robot's own estimate from MOVE_RESULT.

- **Runs**: {len(seeds)} seeded repetition(s) of every setting (seeds {seeds[0]} to {seeds[-1]}),
  mean ± sample standard deviation, as the paper averaged repeated runs. A seed is one
  emulated unit (its gyro turn-on bias) and the noise of its runs; the systematic errors
  (wheel diameters, wheelbase, gyro scale factor) are the model's defaults (section 2). The
  straight runs, polygons and sweeps boot a fresh emulator for every run, so seed s meets the
  same random conditions (the same calibration noise) in every setting it is compared across:
  common random numbers, which turn the comparisons between settings into paired ones. The
  turns (all angles) and the UMBmark squares (both directions) of a seed share one boot.
- **Jobs**: {rep.jobs} emulator sessions, {o.jobs} at a time (each is two processes: the ground
  station and its emulator), {len(rep.records)} runs; {num(rep.wall_s, 1)} s of wall time for
  {num(rep.device_s, 0)} s of simulated motion ({num(factor, 0)} times real time overall).

**Time under the speed-up.** There is one clock: the emulated device's, in ticks of 100 µs (one
gyro sample); a servo period is 100 ticks (10 ms). The firmware, the plant (motor controller,
body, gyro, ADC) and both directions of the UART are stepped by it and by nothing else. With
`--speedup {SPEEDUP}` periods run as fast as the CPU allows, under SPEC §7's lockstep rule: the
device never starts a servo period more than 100 ms of device time after the latest
`HEARTBEAT.echo_time_ms` it has received, and the ground station sends a HEARTBEAT each time the
device clock it has seen advances {LOCKSTEP_STEP_MS} ms (and every 100 ms of its own clock), so
the emulator waits for a busy host instead of running away from it; while the host is alive it
also waits for the host to read rather than dropping bytes. Every timeout (failsafe 500 ms,
command retries 250 ms, a turn's 3 s limit, a move's 3 s rest wait) is in device time, so it
holds at any speed-up. Host bytes enter the emulated line at the simulation's frontier, so their
effect depends on the order of bytes and periods, never on the wall clock. Finally, per-move
random epochs: at each accepted move or calibration the plant's process noise restarts from
`SeedSequence([seed, epoch])` (epoch = accepted moves and calibrations since boot), move
references are taken relative to the move's start, and the gyro drift evolves over the rest
between moves in whole {REST_QUANTUM_S} s steps of device time (section 3), so how long the host
took to send the next command cannot change it. The ground station adds one rule of its own:
after each move it lets {SETTLE_MS} ms of device time pass before the next command, so that
every command meets a
plant at exact rest (the motors' speed decays for some 0.8 s after a stop, and a command sent
inside that tail would depend on how fast the host reacted). So a run depends on its seed and
its command sequence only: not on the wall clock, the speed-up, or how two jobs share the CPU
(checked in section 9).
"""
    if o.quick:
        text += ("\n> **Quick mode** (`--quick`): one seed, shorter distances, fewer angles and "
                 "sweep points. The numbers below are a smoke test, not the reproduction.\n")
    return Section(text)
