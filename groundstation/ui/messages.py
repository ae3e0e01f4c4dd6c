"""Textual messages shared by the app and its screens (posted from worker threads too:
``post_message`` is thread-safe)."""

from __future__ import annotations

import threading
from dataclasses import dataclass

from textual.message import Message

from groundstation.ui.backend import CommandOutcome, DeviceIdentity, ParamInfo, RecordingStatus
from groundstation.ui.replay_data import ReplayData
from protocol import Message as ProtocolMessage
from protocol import ResultCode


@dataclass
class Connected(Message):
    identity: DeviceIdentity


@dataclass
class ConnectFailed(Message):
    reason: str


@dataclass
class CommandProgress(Message):
    label: str
    code: ResultCode
    percent: int


@dataclass
class CommandFinished(Message):
    command: ProtocolMessage
    label: str
    outcome: CommandOutcome


@dataclass
class ParamsLoaded(Message):
    params: list[ParamInfo]


@dataclass
class ParamUpdated(Message):
    param: ParamInfo


@dataclass
class ParamRefused(Message):
    param_id: int
    reason: str


@dataclass
class RecordingChanged(Message):
    status: RecordingStatus | None
    error: str = ""


@dataclass
class ReplayLoaded(Message):
    data: ReplayData  # its ``loaded`` false: the first part, the whole follows
    #: Set once the first part is on screen: the loading thread waits for it, so that it does
    #: not take the interpreter from the screen being opened.
    shown: threading.Event | None = None

@dataclass
class ReplayFailed(Message):
    reason: str
