"""The key map, in one place: the app's bindings, the footer, the help screen and the command
palette all read it, so they cannot disagree.

Emergency stop is ``space`` (also ``!``): the largest key, reachable blind. It is handled before
any widget sees the key, on every screen, including while typing in a field (no field of this UI
needs a space) and inside the command palette and dialogs.
"""

from __future__ import annotations

ESTOP_KEYS: tuple[str, ...] = ("space", "exclamation_mark")
ESTOP_LABEL = "SPACE"

HELP = "f1"
SCREENS: dict[str, tuple[str, str]] = {  # mode -> (key, title)
    "dashboard": ("f2", "Dashboard"),
    "link": ("f3", "Link"),
    "params": ("f4", "Params"),
    "log": ("f5", "Events"),
    "replay": ("f6", "Replay"),
}
RECORD = "ctrl+r"
OPEN_REPLAY = "ctrl+o"
QUIT = "ctrl+q"
SCALE_CAL = "k"  # the gyro scale calibration dialog (dashboard); c is the null
