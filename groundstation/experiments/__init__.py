"""The paper's experiments, reproduced through the whole stack (``groundstation reproduce``).

One module per experiment, each with ``NAME``, ``TITLE``, ``plan(options) -> [Job]`` and
``summarise(records, options) -> Summary``:

- :mod:`.straight` - 10 m straight runs at three speeds (Fig. 7, Fig. 8)
- :mod:`.caltime` - the 0.48 m/s run against the calibration time
- :mod:`.thermal` - long runs on a warming board with and without gyro_tc
- :mod:`.turnlead` - the turn feed-forward lead against the motor time constant
- :mod:`.turns` - fixed-angle turns 30 .. 360 deg
- :mod:`.polygons` - triangle and square with and without eq. 17 closure
- :mod:`.sweep` - dead zone and gain sweeps (chatter against deviation)
- :mod:`.umbmark` - Borenstein & Feng's bidirectional square

:mod:`.plan` holds the data model, :mod:`.session` drives one job on the embedded emulator,
:mod:`.control` computes the heading-loop statistics from TELEMETRY, :mod:`.runner` runs every
job (two emulators at once by default) and summarises.
"""

from __future__ import annotations

from groundstation.experiments import (
    caltime,
    polygons,
    straight,
    sweep,
    thermal,
    turnlead,
    turns,
    umbmark,
)

EXPERIMENTS = (straight, caltime, thermal, turns, turnlead, polygons, sweep, umbmark)
"""In report order."""

__all__ = ["EXPERIMENTS"]
