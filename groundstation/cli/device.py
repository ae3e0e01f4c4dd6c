"""Device sub-commands: params, calibrate, stop, estop, clear-estop, status."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from groundstation.cli.common import (
    add_connection_options,
    add_output_options,
    emit,
    session,
)
from groundstation.errors import CommandRefused, ParamError
from groundstation.link import EmbeddedTransport, Link
from groundstation.moves import (
    SCALE_SPEED_M_S,
    SCALE_TURNS,
    calibrate,
    calibrate_scale,
    get_param,
    truth_end_error,
    wait_status,
)
from protocol import (
    PARAMS_BY_ID,
    PARAMS_BY_NAME,
    CmdCalibrate,
    MoveState,
    ParamDef,
    ParamValue,
    ResultCode,
    argtypes,
    u32_after,
)
from protocol.procedures import DEFAULT_CALIBRATION_S
from protocol.scalecal import MAX_TURNS, ScaleCalibrationError


def param_def(name: str) -> ParamDef | None:
    """The protocol table's entry for a parameter name or id (``None`` if not in the table)."""
    if name.isdigit():
        return PARAMS_BY_ID.get(int(name))
    return PARAMS_BY_NAME.get(name)


def check_param_value(name: str, text: str) -> float:
    """``text`` as a value of parameter ``name``, in its unit; ArgumentTypeError names the
    parameter and its range (the protocol table's, which the firmware is generated from)."""
    pdef = param_def(name)
    if pdef is None:
        return argtypes.number(what="a value")(text)
    unit = pdef.unit if pdef.unit else ""
    if pdef.read_only:
        raise argparse.ArgumentTypeError(f"{pdef.name} is read-only ({pdef.doc.rstrip('.')})")
    lo, hi = pdef.to_unit(pdef.min), pdef.to_unit(pdef.max)
    value = argtypes.parse_finite(text)
    if value is None or not pdef.min <= pdef.from_unit(value) <= pdef.max:
        raise argparse.ArgumentTypeError(
            f"expected {pdef.name} {argtypes.range_text(lo, hi, unit)}, got {text!r}")
    return value


class _ParamValueAction(argparse.Action):
    """The value of ``params set NAME VALUE``, checked against NAME (parsed just before)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        try:
            value = check_param_value(str(namespace.name), str(values))
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        setattr(namespace, self.dest, value)


def _common(p: argparse.ArgumentParser) -> None:
    add_connection_options(p, suppress=True)
    add_output_options(p, suppress=True)


def register(sub: argparse._SubParsersAction) -> None:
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
    p.add_argument("value", action=_ParamValueAction,
                   help="new value in the parameter's unit")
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
    p.add_argument("--duration", default=DEFAULT_CALIBRATION_S, metavar="S",
                   type=argtypes.field_number(CmdCalibrate, "duration_ms", "s", 1e-3,
                                              what="a duration"),
                   help=f"null averaging time in seconds (default {DEFAULT_CALIBRATION_S:g})")
    p.add_argument("--turns", type=_full_turns, default=SCALE_TURNS, metavar="N",
                   help=f"scale: full turns, negative clockwise (default {SCALE_TURNS}, at most "
                        f"{MAX_TURNS})")
    p.add_argument("--speed", type=argtypes.number(0.0, 2.0, "m/s", lo_open=True,
                                                   what="a speed"), default=SCALE_SPEED_M_S,
                   metavar="M/S",
                   help=f"scale: wheel speed of the turns (default {SCALE_SPEED_M_S:g})")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--error", type=argtypes.number(-180.0, 180.0, "deg", lo_open=True,
                                                     what="an end heading error"), default=None,
                     metavar="DEG",
                     help="scale: end heading error in degrees, counter-clockwise positive")
    how.add_argument("--truth", action="store_true",
                     help="scale: take the end heading error from SIM_TRUTH (emulators)")
    p.add_argument("--dry-run", action="store_true",
                   help="scale: compute the new gyro_scale but do not write it")
    _common(p)
    p.set_defaults(func=cmd_calibrate, usage_text=p.format_usage)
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


def known_param(name: str) -> str:
    """``name`` if the protocol table has it (by name or id), else a ParamError saying which
    exist, before anything is sent (the device would only say INVALID_ARGUMENT)."""
    if param_def(name) is not None:
        return name
    ids = sorted(PARAMS_BY_ID)
    if name.isdigit():
        raise ParamError(f"no parameter has id {name} (ids {ids[0]} to {ids[-1]}; "
                         "'params list' shows them)")
    raise ParamError(f"unknown parameter {name!r} (one of {', '.join(PARAMS_BY_NAME)})")


EMBEDDED_NOTE = ("set on the embedded emulator started for this command alone, which exits with "
                 "it: the next command starts a fresh one with the defaults (to keep a value, "
                 "run firmware-emulator and pass its port with --port)")


def _get(link: Link, name: str | int) -> ParamValue:
    try:
        return get_param(link, name)
    except CommandRefused as exc:
        raise ParamError(f"{name}: {exc.result.name}") from None


def cmd_params_get(args: argparse.Namespace) -> int:
    known_param(args.name)
    with session(args) as s:
        d = _param_dict(_get(s.link, args.name))
    emit(args, d, _param_line(d))
    return 0


def cmd_params_set(args: argparse.Namespace) -> int:
    known_param(args.name)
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
        embedded = isinstance(link.transport, EmbeddedTransport)
    text = _param_line(d)
    if embedded:  # each CLI call starts its own emulator: the value ends with this one
        d["note"] = EMBEDDED_NOTE
        text += f"\nnote: {EMBEDDED_NOTE}"
    emit(args, d, text)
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


def _full_turns(text: str) -> int:
    """--turns: 1..MAX_TURNS full turns either way (0 turns measure nothing)."""
    turns = argtypes.integer(-MAX_TURNS, MAX_TURNS, what="full turns")(text)
    if turns == 0:
        raise argparse.ArgumentTypeError(f"expected full turns -{MAX_TURNS}..-1 or "
                                         f"1..{MAX_TURNS} (negative: clockwise), got {text!r}")
    return turns


def _calibrate_scale(args: argparse.Namespace) -> int:
    if args.error is None and not args.truth and not sys.stdin.isatty():
        sys.stderr.write(args.usage_text())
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


def _status_after(link: Link, time_ms: int | None) -> bool:
    st = link.store.status
    if st is None or time_ms is None:
        return st is not None
    return st.time_ms != time_ms and u32_after(st.time_ms, time_ms)


def cmd_status(args: argparse.Namespace) -> int:
    with session(args) as s:
        link = s.link
        wait_status(link)
        # The DEVICE_STATUS sent at boot (state FAILSAFE, nothing received) may be all the
        # store holds: wait for one stamped after the handshake, which the device sends within
        # 100 ms of leaving failsafe and at least every second (SPEC §7).
        since = link.device_time_ms
        link.wait_for(lambda: _status_after(link, since), 2.5)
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
