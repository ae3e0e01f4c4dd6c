"""Move sequencing: a move is a plan of segments (SPEC section 9), run one after another.

- straight: one :class:`StraightSegment` holding the start heading;
- turn: one :class:`TurnSegment` to start + angle;
- polygon of n sides: side 0, turn 0, side 1, turn 1, ... (2n segments). With closure (eq. 17)
  side i holds the ideal heading i * 360/n and turn i aims at (i + 1) * 360/n, i.e. it turns
  360/n - dtheta_i where dtheta_i is side i's final heading error, so the last turn brings the
  heading back by -sum(dtheta_i). Without closure each side holds the heading it starts with and
  each turn is a plain 360/n from wherever the side ended, so errors accumulate.

All headings here are relative to the move's start (psi = 0 at the start).
"""

from __future__ import annotations

from protocol import MoveKind, MoveState, ResultCode

from .odometry import Geometry
from .pid import IncrementalPid
from .segments import Segment, StraightSegment, TurnSegment

FULL_TURN_MDEG = 360_000


class MoveSettings:
    """Parameters a move captures at its start (they cannot change while it runs)."""

    __slots__ = ("geometry", "max_accel_mm_s2", "turn_lead_ms", "turn_tolerance_mdeg")

    def __init__(self, geometry: Geometry, max_accel_mm_s2: int, turn_tolerance_mdeg: int,
                 turn_lead_ms: int = 64) -> None:
        self.geometry = geometry
        self.max_accel_mm_s2 = max_accel_mm_s2
        self.turn_tolerance_mdeg = turn_tolerance_mdeg
        self.turn_lead_ms = turn_lead_ms


class Move:
    """A running move: its identity, its plan, the current segment and how it ended."""

    __slots__ = ("_pid", "_settings", "closure", "command_id", "corner_mdeg", "current", "index",
                 "intended_final_mdeg", "kind", "request_id", "result", "segments",
                 "segments_done", "side_errors", "side_mm", "sides", "speed_um_s", "start_ms",
                 "start_period", "state", "stop_requested", "target_mm", "turn_mdeg",
                 "turn_sign")

    def __init__(self, kind: MoveKind, request_id: int, command_id: int, start_ms: int,
                 start_period: int, pid: IncrementalPid, settings: MoveSettings, *,
                 speed_mm_s: int, distance_mm: int = 0, angle_mdeg: int = 0, sides: int = 0,
                 side_mm: int = 0, closure: bool = False, clockwise: bool = False) -> None:
        self.kind = kind
        self.request_id = request_id
        self.command_id = command_id
        self.start_ms = start_ms
        self.start_period = start_period
        self._pid = pid
        self._settings = settings
        self.speed_um_s = speed_mm_s * 1000
        self.target_mm = distance_mm
        self.turn_mdeg = angle_mdeg
        self.side_mm = side_mm
        self.closure = closure
        self.side_errors: list[int] = []
        self.stop_requested = False
        self.result: ResultCode | None = None
        self.index = 0
        self.segments_done = 0
        if kind == MoveKind.POLYGON:
            self.state = MoveState.POLYGON
            self.segments = 2 * sides
            self.sides = sides
            self.turn_sign = -1 if clockwise else 1
            self.corner_mdeg = self._ideal_heading(1)
            self.intended_final_mdeg = self._ideal_heading(sides)
        elif kind == MoveKind.TURN:
            self.state = MoveState.TURN
            self.segments = 1
            self.sides = 0
            self.turn_sign = 1
            self.corner_mdeg = 0
            self.intended_final_mdeg = angle_mdeg
        else:
            self.state = MoveState.STRAIGHT
            self.segments = 1
            self.sides = 0
            self.turn_sign = 1
            self.corner_mdeg = 0
            self.intended_final_mdeg = 0
        self.current: Segment = self._make_segment(0, 0, 0)

    # ---- plan --------------------------------------------------------------------------

    def _ideal_heading(self, i: int) -> int:
        """Heading after i corners of the polygon, i * 360/n, rounded once (no accumulation)."""
        return self.turn_sign * ((2 * i * FULL_TURN_MDEG + self.sides) // (2 * self.sides))

    def _straight(self, distance_mm: int, ref_mdeg: int, s_um: int) -> StraightSegment:
        st = self._settings
        return StraightSegment(self._pid, st.max_accel_mm_s2, distance_mm * 1000,
                               self.speed_um_s, ref_mdeg, s_um)

    def _turn(self, start_mdeg: int, target_mdeg: int) -> TurnSegment:
        st = self._settings
        return TurnSegment(self._pid, st.max_accel_mm_s2, st.geometry, start_mdeg, target_mdeg,
                           self.speed_um_s, st.turn_tolerance_mdeg, st.turn_lead_ms)

    def _make_segment(self, index: int, psi_mdeg: int, s_um: int) -> Segment:
        if self.kind == MoveKind.STRAIGHT:
            return self._straight(self.target_mm, 0, s_um)
        if self.kind == MoveKind.TURN:
            return self._turn(psi_mdeg, self.turn_mdeg)
        side, is_turn = divmod(index, 2)
        if not is_turn:
            ref = self._ideal_heading(side) if self.closure else psi_mdeg
            return self._straight(self.side_mm, ref, s_um)
        # closure: aim at the ideal heading, i.e. turn 360/n - dtheta_i from here (eq. 17);
        # plain: 360/n from wherever the side ended
        target = self._ideal_heading(side + 1) if self.closure else psi_mdeg + self.corner_mdeg
        return self._turn(psi_mdeg, target)

    # ---- running -----------------------------------------------------------------------

    @property
    def stopping(self) -> bool:
        return self.stop_requested

    def request_stop(self) -> None:
        self.stop_requested = True
        self.current.request_stop()

    def step(self, psi_mdeg: int, s_um: int, at_rest: bool) -> tuple[int, int]:
        """One servo period; returns wheel commands (um/s). Sets :attr:`result` when it ends."""
        seg = self.current
        cmd = seg.step(psi_mdeg, s_um, at_rest)
        if not seg.done:
            return cmd
        if seg.failed:
            self.result = ResultCode.FAILED
            return cmd
        if self.stop_requested:
            self.result = ResultCode.ABORTED_STOP
            return cmd
        self.segments_done += 1
        if isinstance(seg, StraightSegment) and self.kind == MoveKind.POLYGON:
            self.side_errors.append(psi_mdeg - seg.ref_mdeg)  # dtheta_i of eq. 17
        self.index += 1
        if self.index >= self.segments:
            self.result = ResultCode.COMPLETED
            return cmd
        self.current = self._make_segment(self.index, psi_mdeg, s_um)
        return self.current.step(psi_mdeg, s_um, at_rest)

    def progress_permille(self, psi_mdeg: int, s_um: int) -> int:
        seg = self.current.progress_permille(psi_mdeg, s_um)
        return min(1000, (self.index * 1000 + seg) // self.segments)

    @property
    def error_mdeg(self) -> int:
        return self.current.error_mdeg
