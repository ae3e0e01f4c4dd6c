"""The command manager (SPEC §8) is the protocol's host session's
(:mod:`protocol.host.commands`); here it raises the ground station's errors."""

from __future__ import annotations

from typing import Any

from groundstation.errors import HOST_ERRORS
from protocol.host import commands as _host
from protocol.host.commands import (
    LONG_COMMANDS,
    RETRY_HORIZON,
    CommandHandle,
    CommandResult,
    CommandState,
    SendFn,
)
from protocol.host.stats import LinkStats


class CommandManager(_host.CommandManager):
    """:class:`protocol.host.CommandManager` with :mod:`groundstation.errors`' classes."""

    def __init__(self, send: SendFn, stats: LinkStats | None = None, **options: Any) -> None:
        options.setdefault("errors", HOST_ERRORS)
        super().__init__(send, stats, **options)


__all__ = ["LONG_COMMANDS", "RETRY_HORIZON", "CommandHandle", "CommandManager",
           "CommandResult", "CommandState"]
