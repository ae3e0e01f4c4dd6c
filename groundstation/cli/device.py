"""Device sub-commands: params, calibrate, stop, estop, clear-estop, status."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from groundstation.cli.common import (
    add_connection_options,
    add_output_options,
    emit,
    positive_float,
    session,
)
from groundstation.errors import CommandRefused, ParamError
from groundstation.link import Link
from groundstation.moves import (
    calibrate,
    calibrate_scale,
    get_param,
    truth_end_error,
    wait_status,
)
from protocol import MoveState, ParamValue, ResultCode
from protocol.procedures import DEFAULT_CALIBRATION_S
from protocol.scalecal import MAX_TURNS, ScaleCalibrationError


def _common(p: argparse.ArgumentParser) -> None:
    add_connection_options(p, suppress=True)
    add_output_options(p, suppress=True)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    params = sub.add_parser("params", help="list, read or set device parameters",
                            description="Parameters in their unit (raw * 10^scale_exp).")
    psub = params.add_subparsers(dest="params_cmd", metavar="ACTION", required=True)
    p = psub.add_parser("list", help="list every parameter")
    _common(p)
    p.set_defaults(func=cmd_params_list)
    p = psub.add_parser("get", help="read one parameter")
    p.add_argument("name", help="parameter name (or id)")
    _common(p)
    p.set_defaults(func=cmd_params_get)
    p = psub.add_parser("set", help="set one parameter (value in its unit)")
    p.add_argument("name", help="parameter name (or id)")
    p.add_argument("value", type=float, help="new value in the parameter's unit")
    _common(p)
    p.set_defaults(func=cmd_params_set)

    p = sub.add_parser(
        "calibrate", help="measure the gyro null at rest, or its scale over full turns",
        description="calibrate [null]: run CMD_CALIBRATE at rest (the robot must not move). "
        "calibrate scale: null, then TURNS full turns on the spot by the gyro; you say how far "
        "the robot's heading ended from its start heading (--error, or asked after the turn; "
        "--truth takes it from an emulator's SIM_TRUTH) and the station writes gyro_scale "
        "= old x true turn / the gyro's estimate.")
    p.add_argument("what", nargs="?", choices=("null", "scale"), default="null",
                   help="null (default) or scale")
    p.add_argument("--duration", type=positive_float, default=DEFAULT_CALIBRATION_S,
                   metavar="S", help="null averaging time in seconds "
                   f"(default {DEFAULT_CALIBRATION_S:g})")
    p.add_argument("--turns", type=int, default=2, metavar="N",
                   help="scale: full turns, negative clockwise (default 2, at most 4)")
    p.add_argument("--speed", type=positive_float, default=0.32, metavar="M/S",
                   help="scale: wheel speed of the turns (default 0.32)")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--error", type=float, default=None, metavar="DEG",
                     help="scale: end heading error in degrees, counter-clockwise positive")
    how.add_argument("--truth", action="store_true",
                     help="scale: take the end heading error from SIM_TRUTH (emulators)")
    p.add_argument("--dry-run", action="store_true",
                   help="scale: compute the new gyro_scale but do not write it")
    _common(p)
    p.set_defaults(func=cmd_calibrate)
    for name, helptext in (("stop", "stop the running move (decelerate to rest)"),
                           ("estop", "emergency stop (latched until clear-estop)"),
                           ("clear-estop", "release a latched emergency stop")):
        p = sub.add_parser(name, help=helptext, description=helptext.capitalize() + ".")
        _common(p)
        p.set_defaults(func=cmd_simple, simple=name)
    p = sub.add_parser("status", help="handshake and show device info, state and link stats")
    _common(p)
    p.set_defaults(func=cmd_status)


# --- params -------------------------------------------------------------------------------------


def _param_dict(pv: ParamValue) -> dict[str, Any]:
    scale = 10.0 ** pv.scale_exp
    return {"id": pv.param_id, "name": pv.name, "value": pv.value * scale, "unit": pv.unit,
            "raw": pv.value, "scale_exp": pv.scale_exp, "min": pv.min * scale,
            "max": pv.max * scale, "read_only": bool(pv.read_only)}


def _fmt_num(v: float) -> str:
    return f"{v:.6g}"


def _param_line(d: dict[str, Any]) -> str:
    ro = "  (read-only)" if d["read_only"] else ""
    return (f"{d['name']:<16} {_fmt_num(d['value']):>12} {d['unit']:<9} "
            f"[{_fmt_num(d['min'])} .. {_fmt_num(d['max'])}]{ro}")


def fetch_all(link: Link) -> list[ParamValue]:
    """Every parameter: PARAM_LIST, then PARAM_GET for any the list lost on the way."""
    result = link.param_list().wait(10)
    got = {pv.param_id: pv for pv in result.param_values}
    count = max((pv.count for pv in result.param_values), default=0)
    if len(got) < count:
        for pid in sorted(set(link.store.params_by_id) | set(range(1, count + 1))):
            if pid not in got:
                try:
                    got[pid] = get_param(link, pid)
                except CommandRefused:
                    continue
    return sorted(got.values(), key=lambda pv: (pv.index, pv.param_id))


def cmd_params_list(args: argparse.Namespace) -> int:
    with session(args) as s:
        values = [_param_dict(pv) for pv in fetch_all(s.link)]
    emit(args, values, "\n".join(_param_line(d) for d in values))
    return 0


def _get(link: Link, name: str | int) -> ParamValue:
    try:
        return get_param(link, name)
    except CommandRefused as exc:
        raise ParamError(f"{name}: {exc.result.name}") from None


def cmd_params_get(args: argparse.Namespace) -> int:
    with session(args) as s:
        d = _param_dict(_get(s.link, args.name))
    emit(args, d, _param_line(d))
    return 0


def cmd_params_set(args: argparse.Namespace) -> int:
    with session(args) as s:
        link = s.link
        current = _get(link, args.name)  # the device's own scale and unit
        try:
            result = link.param_set(current.param_id, args.value).wait(5)
        except CommandRefused as exc:
            scale = 10.0 ** current.scale_exp
            why = exc.result.name
            if exc.result == ResultCode.INVALID_ARGUMENT:
                why += f": limit {_fmt_num(exc.detail * scale)} {current.unit}".rstrip()
            raise ParamError(f"{current.name} = {_fmt_num(args.value)} {current.unit} refused "
                             f"({why})") from None
        now = result.param_values[-1] if result.param_values else _get(link, current.param_id)
        d = _param_dict(now)
    emit(args, d, _param_line(d))
    return 0


# --- calibrate, stop, estop, status -------------------------------------------------------------


def cmd_calibrate(args: argparse.Namespace) -> int:
    if args.what == "scale":
        return _calibrate_scale(args)
    with session(args) as s:
        link = s.link
        wait_status(link)
        calibrate(link, args.duration)
        # DEVICE_STATUS follows every flag change: it carries the new null
        link.wait_for(lambda: link.store.status is not None
                      and link.store.status.gyro_null_counts != 0, 2.0)
        status = link.store.status
        data = {"result": "COMPLETED", "duration_s": args.duration,
                "gyro_null_counts": status.gyro_null_counts if status else None}
    emit(args, data, f"calibrated over {args.duration:g} s, gyro null "
         f"{data['gyro_null_counts']} counts")
    return 0


def _calibrate_scale(args: argparse.Namespace) -> int:
    if not 1 <= abs(args.turns) <= MAX_TURNS:
        print(f"groundstation calibrate scale: --turns must be 1..{MAX_TURNS} full turns "
              f"(negative: clockwise), got {args.turns}", file=sys.stderr)
        return 2
    if args.error is None and not args.truth and not sys.stdin.isatty():
        print("groundstation calibrate scale: give --error DEG (or --truth on an emulator); "
              "stdin is not a terminal to ask on", file=sys.stderr)
        return 2

    def end_error(report: dict[str, Any]) -> float:
        if args.truth:
            return truth_end_error(report)
        if args.error is not None:
            return float(args.error)
        text = input(f"the gyro says {report.get('odometry_turn_deg', 0.0):.2f} deg; how far "
                     "did the heading end from the start heading (deg, CCW positive)? ")
        try:
            return float(text)
        except ValueError:
            raise ScaleCalibrationError(f"{text!r} is not a number of degrees") from None

    try:
        with session(args) as s:
            data = calibrate_scale(s.link, args.turns, args.speed, end_error,
                                   calibrate_s=args.duration, write=not args.dry_run)
    except ScaleCalibrationError as exc:
        print(f"groundstation calibrate scale: {exc}; gyro_scale not changed", file=sys.stderr)
        return 1
    verb = "would set" if args.dry_run else "set"
    emit(args, data, f"{args.turns} turn(s): the gyro said {data['estimated_turn_deg']:.2f} "
         f"deg, the heading ended {data['end_error_deg']:+.2f} deg off; {verb} gyro_scale "
         f"{data['old_gyro_scale_ppm'] / 1e6:.6f} -> {data['gyro_scale_ppm'] / 1e6:.6f}")
    return 0


def cmd_simple(args: argparse.Namespace) -> int:
    with session(args) as s:
        link = s.link
        handle = {"stop": link.stop, "estop": link.estop,
                  "clear-estop": link.clear_estop}[args.simple]()
        result = handle.wait(5)
        data = {"command": result.name, "result": result.result.name,
                "rtt_ms": result.rtt_ms}
    emit(args, data, f"{result.name}: {result.result.name}")
    return 0


def cmd_status(args: argparse.Namespace) -> int:
    with session(args) as s:
        link = s.link
        wait_status(link)
        link.wait_for(lambda: link.store.status is not None, 1.5)
        info = link.device_info
        st = link.store.status
        state = link.store.state
        data = {"port": link.port, "device_info": info.as_dict() if info else None,
                "state": MoveState(state).name if state is not None else None,
                "flags": link.store.flags, "device_status": st.as_dict() if st else None,
                "link": link.stats.snapshot()}
    lines = [f"port {data['port']}"]
    if info is not None:
        lines.append(f"device {info.firmware_name} {info.fw_major}.{info.fw_minor}."
                     f"{info.fw_patch} on {info.board}, protocol {info.proto_major}."
                     f"{info.proto_minor}, schema 0x{info.schema_hash:08X}")
    lines.append(f"state {data['state']}, flags 0x{data['flags']:02X}")
    if st is not None:
        lines.append(f"device counters: rx {st.frames_rx} frames, crc errors {st.crc_errors}, "
                     f"seq gaps {st.seq_gaps}, duplicates {st.duplicates}, failsafes "
                     f"{st.failsafe_events}")
    emit(args, data, "\n".join(lines))
    return 0
