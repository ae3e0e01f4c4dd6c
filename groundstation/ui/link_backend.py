"""The real :class:`~groundstation.ui.backend.Backend`: an adapter over the link layer.

It owns one :class:`groundstation.link.Link` (a serial port, or the embedded emulator when no port
is given) and turns the link's objects into the UI's plain data: the store's rings into a
:class:`~groundstation.ui.live_source.LiveSource`, :class:`~groundstation.link.LinkStats` into
:class:`~groundstation.ui.backend.LinkStatsView`, command handles and their exceptions into a
:class:`~groundstation.ui.backend.CommandOutcome`, the store's log into UI log entries. The
MCAP recorder is attached as a link listener while recording.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from groundstation import moves
from groundstation.errors import (
    CommandRefused,
    CommandTimeout,
    GroundStationError,
    InvalidCommand,
    LinkClosed,
    ParamError,
)
from groundstation.link import DEFAULT_BAUD, Link, LinkState, Transport, make_transport
from groundstation.recording import Recorder, default_path
from groundstation.store import LogEntry, Store
from groundstation.ui.backend import (
    CommandOutcome,
    DeviceIdentity,
    Health,
    LinkSnapshot,
    LinkStatsView,
    MoveView,
    ParamInfo,
    ProgressCallback,
    RecordingStatus,
    StepProgress,
)
from groundstation.ui.live_source import LiveSource
from protocol import (
    PARAMS_BY_ID,
    Capability,
    DeviceInfo,
    Message,
    MoveKind,
    MoveState,
    ParamList,
    ParamSet,
    ParamType,
    ParamValue,
    ResultCode,
    Severity,
    StatusFlags,
)
from protocol.framing import ERROR_COUNTERS

DEGRADED_WINDOW_S = 2.0  # frames lost or damaged within this window make the link "degraded"
COMMAND_WAIT_S = 600.0  # a polygon of 24 x 100 m at a crawl still ends well within this
PARAM_WAIT_S = 10.0
REOPEN_S = 2.0
"""A real port that failed is reopened this often (MAVProxy and QGroundControl reopen a
vanished serial link the same way); the embedded emulator is not: its child has gone."""
_MOVING = (MoveState.CALIBRATING, MoveState.STRAIGHT, MoveState.TURN, MoveState.POLYGON,
           MoveState.STOPPING)


def identity_of(info: DeviceInfo, port: str, warnings: list[str]) -> DeviceIdentity:
    return DeviceIdentity(
        port=port, firmware=info.firmware_name or "device",
        version=f"{info.fw_major}.{info.fw_minor}.{info.fw_patch}", board=info.board,
        serial_number=info.serial_number, proto=f"{info.proto_major}.{info.proto_minor}",
        schema_hash=info.schema_hash, capabilities=Capability(info.capabilities),
        warning="; ".join(warnings))


def stats_view(snap: dict[str, Any], device: Any) -> LinkStatsView:
    rx, tx = snap["rx"], snap["tx"]
    hb, cmd = snap["heartbeat_rtt"], snap["command_rtt"]
    return LinkStatsView(
        rx_frames=rx["frames"], rx_bytes=rx["bytes"], tx_frames=tx["frames"],
        tx_bytes=tx["bytes"], rx_frames_per_s=rx["frames_per_s"],
        rx_bytes_per_s=rx["bytes_per_s"], tx_frames_per_s=tx["frames_per_s"],
        tx_bytes_per_s=tx["bytes_per_s"], **{name: rx[name] for name in ERROR_COUNTERS},
        seq_gaps=rx["seq_gaps"], seq_repeats=rx["seq_repeats"],
        loss_percent=rx["loss_percent"], retransmits=tx["retransmits"],
        command_timeouts=snap["command_timeouts"], link_lost_events=snap["link_lost_events"],
        rtt_last_ms=hb["last_ms"], rtt_mean_ms=hb["mean_ms"], rtt_p99_ms=hb["p99_ms"],
        command_rtt_mean_ms=cmd["mean_ms"], uptime_s=snap["uptime_s"], device=device)


def param_info(pv: ParamValue) -> ParamInfo:
    pdef = PARAMS_BY_ID.get(pv.param_id)
    try:
        ptype = ParamType(pv.type)
    except ValueError:
        ptype = ParamType.INT
    return ParamInfo(pv.param_id, pv.name, ptype, pv.unit, pv.scale_exp, pv.min, pv.max,
                     pv.value, bool(pv.read_only), pdef.doc if pdef is not None else "")


def outcome_of(msg: Message, wait: Callable[[], Any]) -> CommandOutcome:
    """Run ``wait()`` (a handle's wait) and describe how the command ended."""
    name = msg.DEF.name
    try:
        result = wait()
    except CommandRefused as exc:
        return CommandOutcome(name, False, str(exc), exc.result, exc.request_id, exc.field,
                              exc.detail if exc.field is not None else None)
    except InvalidCommand as exc:
        return CommandOutcome(name, False, str(exc), ResultCode.INVALID_ARGUMENT, None,
                              exc.field)
    except CommandTimeout as exc:  # includes CommandLost
        return CommandOutcome(name, False, str(exc), None, exc.request_id)
    except (LinkClosed, GroundStationError) as exc:
        return CommandOutcome(name, False, f"{name}: {exc}")
    except TimeoutError as exc:
        return CommandOutcome(name, False, f"{name}: {exc}")
    code = result.result
    text = f"{name}: {code.name}"
    if result.move_result is not None:
        mr = result.move_result
        text += (f" in {mr.duration_ms / 1000:.1f} s, {mr.distance_mm / 1000:.3f} m, "
                 f"heading error {mr.heading_error_mdeg / 1000:+.2f}°")
    return CommandOutcome(name, result.ok, text, code, result.request_id,
                          move_result=result.move_result)


class LinkBackend:
    """The link layer behind the :class:`~groundstation.ui.backend.Backend` interface."""

    def __init__(self, port: str | None = None, baud: int = DEFAULT_BAUD, *,
                 speedup: float | str = 1, seed: int = 0, emulator_args: Sequence[str] = (),
                 transport_factory: Callable[[], Transport] | None = None,
                 link_options: dict[str, Any] | None = None,
                 reopen_s: float | None = REOPEN_S) -> None:
        self.port = port
        self._reopen_s = reopen_s if port is not None else None
        self.baud = baud
        self.speedup = speedup
        self.seed = seed
        self._transport_factory = transport_factory or (
            lambda: make_transport(port, baud, speedup=speedup, seed=seed,
                                   emulator_args=tuple(emulator_args)))
        self._link_options = link_options or {}
        self.link: Link | None = None
        self._source: LiveSource | None = None
        self._identity: DeviceIdentity | None = None
        self._connect_error = ""
        self._connecting = False
        self._recorder: Recorder | None = None
        self._rec_lock = threading.Lock()
        self._log_seen = 0
        self._pending_log: deque[LogEntry] = deque()  # appended by workers, drained by the UI
        self._health_window: deque[tuple[float, int, int]] = deque()
        self._closed = False

    @property
    def description(self) -> str:
        if self.port is None:
            return f"embedded emulator (speed-up {self.speedup}, seed {self.seed})"
        return f"{self.port} @ {self.baud}"

    @property
    def reopen_s(self) -> float | None:
        return self._reopen_s

    # --- lifecycle ------------------------------------------------------------------------

    def connect(self) -> DeviceIdentity:
        self._connecting = True
        try:
            if self.link is not None:
                self.link.close()
            link = Link(self._transport_factory(), **self._link_options)
            with self._rec_lock:
                if self._recorder is not None:  # a recording survives a reconnect
                    link.add_listener(self._recorder)
            self.link = link
            self._source = LiveSource(link.store)
            self._log_seen = 0
            info = link.open()
            assert info is not None
            self._identity = identity_of(info, link.port, link.warnings)
            self._connect_error = ""
            return self._identity
        except GroundStationError as exc:
            self._connect_error = str(exc)
            raise
        finally:
            self._connecting = False

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.stop_recording()
        finally:
            if self.link is not None:
                self.link.close()

    # --- reading --------------------------------------------------------------------------

    def _health(self, link: Link, view: LinkStatsView) -> tuple[Health, str]:
        state = link.state
        if state == LinkState.CONNECTING or self._connecting:
            return Health.CONNECTING, f"connecting to {link.port}"
        if state == LinkState.LOST:
            return Health.LOST, "nothing valid for 500 ms"
        if state == LinkState.FAILED:
            return Health.FAILED, str(link.error or "port failed")
        if state == LinkState.CLOSED:
            return (Health.FAILED, self._connect_error) if self._connect_error else (
                Health.CLOSED, "closed")
        now = time.monotonic()
        window = self._health_window
        window.append((now, view.seq_gaps, view.rx_errors))
        while len(window) > 2 and now - window[1][0] > DEGRADED_WINDOW_S:
            window.popleft()
        _, gaps0, errors0 = window[0]
        lost, bad = view.seq_gaps - gaps0, view.rx_errors - errors0
        if lost > 0 or bad > 0:
            parts = [f"{lost} lost" if lost else "", f"{bad} bad" if bad else ""]
            return Health.DEGRADED, " / ".join(p for p in parts if p) + " frames in 2 s"
        return Health.OK, ""

    def snapshot(self) -> LinkSnapshot:
        link = self.link
        if link is None:
            if self._connect_error:
                return LinkSnapshot(health=Health.FAILED, reason=self._connect_error)
            return LinkSnapshot(health=Health.CONNECTING if self._connecting else Health.IDLE,
                                reason=self.description)
        store = link.store
        view = stats_view(link.stats.snapshot(), store.status)
        health, reason = self._health(link, view)
        state_raw = store.state
        try:
            state = MoveState(state_raw) if state_raw is not None else None
        except ValueError:
            state = None
        return LinkSnapshot(
            health=health, reason=reason, identity=self._identity, stats=view, state=state,
            flags=StatusFlags(store.flags & 0xFF),
            device_time_s=self._source_time(store), recording=self._recording_status(),
            move=self._move(store, state))

    def _source_time(self, store: Store) -> float | None:
        # the newest plotted sample, else the store's axis (a device that sends no TELEMETRY)
        source = self._source
        latest = source.latest_time() if source is not None else None
        return latest if latest is not None else store.clock.now

    def _move(self, store: Any, state: MoveState | None) -> MoveView | None:
        if state not in _MOVING:
            return None
        row = store.progress.last()
        if row is None:
            return None
        try:
            kind = MoveKind(int(row["kind"])).name
        except ValueError:
            kind = "MOVE"
        return MoveView(int(row["request_id"]), kind, int(row["segment"]),
                        int(row["segments"]), int(row["progress_permille"]) / 1000.0,
                        int(row["distance_mm"]) / 1000.0, int(row["angle_mdeg"]) / 1000.0)

    def telemetry(self) -> LiveSource:
        if self._source is None:
            raise LinkClosed("not connected")
        return self._source

    def drain_log(self) -> list[LogEntry]:
        out: list[LogEntry] = []
        while self._pending_log:
            out.append(self._pending_log.popleft())
        link = self.link
        if link is None:
            return out
        store = link.store
        total = store.events_total
        new = total - self._log_seen
        if new <= 0:
            return out
        entries = list(store.events)[-new:] if new <= len(store.events) else list(store.events)
        self._log_seen = total
        # the store's entries are the UI's (one LogEntry, device time on the store's one
        # DeviceClock axis, the axis the plots use); its host notes are the link's
        out.extend(e if e.source == "device" else replace(e, source="link") for e in entries)
        return out

    # --- commands ---------------------------------------------------------------------------

    def _require_link(self) -> Link:
        link = self.link
        if link is None or link.state in (LinkState.CLOSED, LinkState.FAILED):
            raise LinkClosed("not connected")
        return link

    def execute(self, command: Message, on_progress: ProgressCallback | None = None
                ) -> CommandOutcome:
        name = command.DEF.name
        try:
            link = self._require_link()
            handle = link.command(command)
        except InvalidCommand as exc:  # outside the message table: never sent
            return CommandOutcome(name, False, str(exc), ResultCode.INVALID_ARGUMENT, None,
                                  exc.field)
        except GroundStationError as exc:
            return CommandOutcome(name, False, f"{name}: {exc}")
        if on_progress is not None:
            last: list[tuple[int, int]] = []

            def changed(h: Any) -> None:
                acks = h.acks
                if not acks:
                    return
                key = (acks[-1].result, h.progress)
                if last and last[-1] == key:
                    return
                last.append(key)
                code = ResultCode(acks[-1].result)
                if not code.final:
                    on_progress(code, h.progress)

            handle.add_callback(changed)
        return outcome_of(command, lambda: handle.wait(COMMAND_WAIT_S))

    def list_params(self) -> list[ParamInfo]:
        link = self._require_link()
        result = link.command(ParamList(request_id=0)).wait(PARAM_WAIT_S)
        values = {pv.param_id: pv for pv in result.param_values}
        if not values:  # answers came unsolicited or were matched late: use the store
            values = {s.msg.param_id: s.msg for s in link.store.params_by_id.values()}
        return [param_info(pv) for pv in sorted(values.values(), key=lambda p: p.index)]

    def set_param(self, param_id: int, raw: int) -> ParamInfo:
        link = self._require_link()
        result = link.command(ParamSet(request_id=0, param_id=param_id, value=raw)
                              ).wait(PARAM_WAIT_S)
        if result.param_values:
            return param_info(result.param_values[-1])
        state = link.store.params_by_id.get(param_id)
        if state is None:
            raise ParamError(f"parameter {param_id}: no PARAM_VALUE came back")
        return param_info(state.msg)

    def scale_turns(self, turns: int, speed_m_s: float, calibrate_s: float,
                    on_progress: StepProgress | None = None) -> moves.ScaleTurns:
        return moves.scale_turns(self._require_link(), turns, speed_m_s,
                                 calibrate_s=calibrate_s, progress=on_progress)

    # --- recording --------------------------------------------------------------------------

    def _recording_status(self) -> RecordingStatus | None:
        rec = self._recorder
        if rec is None:
            return None
        try:
            size = rec.path.stat().st_size
        except OSError:
            size = 0
        return RecordingStatus(rec.path, size, rec.messages, True, rec.write_error)

    def start_recording(self, directory: Path) -> RecordingStatus:
        link = self._require_link()
        with self._rec_lock:
            if self._recorder is not None:
                status = self._recording_status()
                assert status is not None
                return status
            meta: dict[str, dict[str, Any]] = {"groundstation_ui": {
                "port": self.port or "embedded emulator", "baud": self.baud,
                "speedup": str(self.speedup), "seed": self.seed}}
            emulator = getattr(link.transport, "emulator", None)
            if emulator is not None and hasattr(emulator, "metadata"):
                meta["emulator"] = emulator.metadata()
            label = "emulator" if self.port is None else "session"
            rec = Recorder(default_path(label, directory), command_line="groundstation (UI)",
                           metadata=meta, on_write_error=self._recording_failed)
            if link.device_info is not None:
                rec.add_metadata("device_info", link.device_info.as_dict())
            link.add_listener(rec)
            self._recorder = rec
        status = self._recording_status()
        assert status is not None
        return status

    def _recording_failed(self, text: str) -> None:
        """From the recorder's thread, once: the UI toasts it (source "recording")."""
        self._pending_log.append(LogEntry(time.time(), Severity.WARNING, "recording",
                                          f"recording incomplete: {text}"))

    def stop_recording(self) -> RecordingStatus | None:
        with self._rec_lock:
            rec, self._recorder = self._recorder, None
        if rec is None:
            return None
        if self.link is not None:
            self.link.remove_listener(rec)
        rec.close()
        try:
            size = rec.path.stat().st_size
        except OSError:
            size = 0
        self._pending_log.append(LogEntry(time.time(), Severity.INFO, "ui",
                                          f"recording saved: {rec.path} ({rec.messages} "
                                          "messages)"))
        return RecordingStatus(rec.path, size, rec.messages, False, rec.write_error)
