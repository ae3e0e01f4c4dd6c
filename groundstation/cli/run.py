"""``groundstation run straight|turn|polygon``: drive one move and print how it went."""

from __future__ import annotations

import argparse
from typing import Any

from groundstation.cli.common import (
    Progress,
    add_connection_options,
    add_force_option,
    add_output_options,
    emit,
    opt,
    recording_outcome,
    recording_path,
    refuse_existing,
    session,
)
from groundstation.cli.linkreport import render_link
from groundstation.moves import MoveSpec, run_move
from protocol import CmdCalibrate, CmdPolygon, CmdStraight, CmdTurn, argtypes
from protocol.procedures import DEFAULT_CALIBRATION_S
from protocol.schema import Message

_MM = 1e-3  # metres per wire LSB of the *_mm fields (and seconds per ms, degrees per mdeg)


def register(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="drive a move (straight, turn, polygon) and report it",
                         description="Drive one move, calibrating first if needed, and print "
                         "the odometry result and (on the emulator) the true deviations.")
    moves = run.add_subparsers(dest="move", metavar="MOVE", required=True)

    def common(p: argparse.ArgumentParser, msg: type[Message]) -> None:
        p.add_argument("--speed", type=argtypes.field_number(msg, "speed_mm_s", "m/s", _MM,
                                                             what="a speed"),
                       required=True, metavar="M/S", help="speed in m/s")
        p.add_argument("--no-gyro", action="store_true",
                       help="encoders only: set gyro_enabled 0 for the move, restore after")
        p.add_argument("--record", nargs="?", const="", default=None, metavar="FILE",
                       help="record the session to FILE (default logs/<time>_<move>.mcap)")
        add_force_option(p)
        p.add_argument("--calibrate-duration", default=DEFAULT_CALIBRATION_S, metavar="S",
                       type=argtypes.field_number(CmdCalibrate, "duration_ms", "s", _MM,
                                                  what="a duration"),
                       help="calibration time when one is needed (default "
                       f"{DEFAULT_CALIBRATION_S:g} s, the same as firmware-emulator simulate)")
        add_connection_options(p, suppress=True)
        add_output_options(p, suppress=True)
        p.set_defaults(func=cmd_run)

    p = moves.add_parser("straight", help="drive a straight line",
                         description="Drive straight along the current heading.")
    p.add_argument("--distance", type=argtypes.field_number(CmdStraight, "distance_mm", "m", _MM,
                                                            what="a distance"),
                   required=True, metavar="M", help="distance in metres (negative: backwards)")
    common(p, CmdStraight)
    p = moves.add_parser("turn", help="turn on the spot",
                         description="Turn on the spot; positive angles turn left (CCW).")
    p.add_argument("--angle", type=argtypes.field_number(CmdTurn, "angle_mdeg", "degrees", _MM,
                                                         what="an angle"),
                   required=True, metavar="DEG", help="angle in degrees, CCW positive")
    common(p, CmdTurn)
    p = moves.add_parser("polygon", help="drive a regular polygon",
                         description="Drive a regular polygon, closing it with eq. 17 unless "
                         "--no-closure.")
    p.add_argument("--sides", type=argtypes.field_integer(CmdPolygon, "sides"), required=True,
                   metavar="N", help="number of sides")
    p.add_argument("--side", type=argtypes.field_number(CmdPolygon, "side_mm", "m", _MM,
                                                        what="a side length"),
                   required=True, metavar="M", help="side length in metres")
    p.add_argument("--no-closure", action="store_true",
                   help="plain turns: do not carry heading errors into the turns")
    p.add_argument("--clockwise", action="store_true", help="turn right at the corners")
    common(p, CmdPolygon)


def _spec(args: argparse.Namespace) -> MoveSpec:
    if args.move == "straight":
        return MoveSpec("straight", distance_m=args.distance, speed_m_s=args.speed)
    if args.move == "turn":
        return MoveSpec("turn", angle_deg=args.angle, speed_m_s=args.speed)
    return MoveSpec("polygon", sides=args.sides, side_m=args.side, speed_m_s=args.speed,
                    closure=not args.no_closure, clockwise=args.clockwise)


def _fmt(v: float | None, unit: str, digits: int = 3) -> str:
    return "—" if v is None else f"{v:+.{digits}f} {unit}"


def render(report: dict[str, Any]) -> str:
    lines = []
    move = report["move"]
    desc = ", ".join(f"{k}={v}" for k, v in move.items() if k != "kind")
    cal = report.get("calibrated_s")
    note = f" (calibrated {cal:g} s first)" if cal else ""
    lines.append(f"{move['kind']} ({desc}), gyro {'on' if report['gyro'] else 'off'}{note}: "
                 f"{report['result']} in {report['wall_time_s']:.1f} s wall")
    if "error" in report:
        lines.append(f"  {report['error']}")
    odo = report.get("odometry")
    if odo:
        end = odo["end"]
        lines.append(f"  odometry: distance {odo['distance_m']:.3f} m in "
                     f"{odo['duration_s']:.2f} s, end x {end['x_m']:+.3f} m y {end['y_m']:+.3f} m "
                     f"theta {end['theta_deg']:+.2f} deg, heading error "
                     f"{odo['heading_error_deg']:+.3f} deg")
    if "odometry_turn_deg" in report:
        lines.append(f"  turn: commanded {report['commanded_deg']:+.1f} deg, odometry "
                     f"{report['odometry_turn_deg']:+.2f} deg")
    if "odometry_closure_gap_m" in report:
        lines.append(f"  closure gap (odometry): {report['odometry_closure_gap_m'] * 1e3:.1f} mm")
    truth = report.get("truth")
    if truth:
        end = truth["end_in_start_frame"]
        lines.append(f"  truth: end {end['x_m']:+.3f} m along, {end['y_m']:+.3f} m left, "
                     f"heading change {truth['heading_change_deg']:+.2f} deg")
        marks = truth.get("lateral_deviation")
        if marks:
            lines.append("  true lateral deviation (left +):")
            for mk in marks:
                lines.append(f"    {mk['mark_m']:5.1f} m: {mk['lateral_m'] * 1e3:+8.1f} mm")
        if "actual_turn_deg" in truth:
            lines.append(f"  true turn {truth['actual_turn_deg']:+.2f} deg "
                         f"(error {truth['turn_error_deg']:+.2f} deg)")
        if "closure_gap_m" in truth:
            lines.append(f"  true closure gap {truth['closure_gap_m'] * 1e3:.1f} mm, heading "
                         f"{truth['closure_heading_error_deg']:+.2f} deg")
    if odo is None:  # said, not left out: the MOVE_RESULT was lost on the link
        lines.append("  odometry: no MOVE_RESULT received (lost on the link?)")
    return "\n".join(lines)


def cmd_run(args: argparse.Namespace) -> int:
    spec = _spec(args)
    record = recording_path(opt(args, "record"), args.move)
    json_out = opt(args, "json", False)
    if record is not None:
        refuse_existing(record, args.force)
    progress = Progress(enabled=not json_out)
    with session(args, record=record, label=args.move) as s:
        try:
            report = run_move(s.link, spec, gyro=not args.no_gyro,
                              calibrate_s=args.calibrate_duration, progress=progress.update)
        finally:
            progress.done()
        recorder = s.recorder
        if recorder is not None:
            report["recording"] = str(recorder.path)
        report["link"] = s.watch.summary(s.link)
    status, line = recording_outcome(recorder, 0 if report["result"] == "COMPLETED" else 1)
    if recorder is not None:
        report["recording_complete"] = recorder.write_error is None
        if recorder.write_error is not None:
            report["recording_error"] = recorder.write_error
    text = render(report) + "\n" + render_link(report["link"]) + (f"\n{line}" if line else "")
    emit(args, report, text)
    return status
