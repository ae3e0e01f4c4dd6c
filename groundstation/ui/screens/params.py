"""The parameters screen: the device's parameters with their values, units and ranges
(PARAM_VALUE), and an editor that checks the range before sending and shows refusals."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widgets import Button, DataTable, Input, Label, Static
from textual.widgets.data_table import CellDoesNotExist

from groundstation.ui.backend import ParamInfo
from groundstation.ui.screens.base import GsScreen
from groundstation.ui.widgets.command_panel import FieldInput
from groundstation.ui.widgets.stable_footer import StableFooter
from groundstation.ui.widgets.status_bar import StatusBar
from protocol import ParamType


@dataclass(frozen=True)
class ParamEdit:
    """A checked edit: the raw value to send, or why not."""

    raw: int | None
    reason: str = ""


def check_edit(param: ParamInfo, text: str) -> ParamEdit:
    """Parse ``text`` (in the parameter's unit) and check it against the device's range."""
    if param.read_only:
        return ParamEdit(None, f"{param.name} is read-only")
    text = text.strip()
    if param.type == ParamType.BOOL and text.lower() in ("on", "off", "true", "false"):
        text = "1" if text.lower() in ("on", "true") else "0"
    try:
        value = float(text)
    except ValueError:
        return ParamEdit(None, f"{text!r} is not a number")
    if not math.isfinite(value):
        return ParamEdit(None, "the value must be finite")
    raw = param.from_unit(value)
    if not param.min <= raw <= param.max:
        unit = f" {param.unit}" if param.unit else ""
        return ParamEdit(None, f"{param.name} {text}{unit} is outside "
                               f"{param.format(param.min)} … {param.format(param.max)}{unit}")
    return ParamEdit(raw)


class ParamsScreen(GsScreen):
    DEFAULT_CSS = """
    ParamsScreen DataTable { height: 1fr; }
    ParamsScreen #edit { height: 1; padding: 0 1; }
    ParamsScreen #edit Label { width: auto; padding-right: 1; }
    ParamsScreen #edit FieldInput { width: 16; }
    ParamsScreen #edit #edit-unit { width: 10; color: $text-muted; }
    ParamsScreen #edit Button { width: auto; min-width: 8; }
    ParamsScreen #param-status { height: auto; padding: 0 1; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("e", "edit", "Edit"),
        Binding("ctrl+g", "app.load_params", "Reload"),
        Binding("escape", "table", "Table", show=False),
    ]

    def __init__(self) -> None:
        super().__init__(name="params")
        self._params: list[ParamInfo] = []

    def compose(self) -> ComposeResult:
        yield StatusBar()
        table: DataTable[str | Text] = DataTable(id="param-table", cursor_type="row",
                                                 zebra_stripes=True)
        yield table
        with Horizontal(id="edit"):
            yield Label("Set", id="edit-label")
            yield FieldInput("", id="edit-value")
            yield Label("", id="edit-unit")
            yield Button("Apply ⏎", id="apply", compact=True, variant="primary")
        yield Static(id="param-status")
        yield StableFooter()

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for key, label in (("id", "id"), ("name", "name"), ("value", "value"),
                           ("unit", "unit"), ("range", "range"), ("access", "access"),
                           ("doc", "meaning")):
            table.add_column(label, key=key)
        if self.gs.params:
            self.show_params(self.gs.params)
        else:
            self.query_one("#param-status", Static).update(
                Text("parameters not read yet (ctrl+g reads them)", style="dim"))
            self.gs.action_load_params()

    # --- table ------------------------------------------------------------------------------

    def show_params(self, params: list[ParamInfo]) -> None:
        self._params = list(params)
        table = self.query_one(DataTable)
        row = table.cursor_row
        table.clear()
        for p in params:
            unit = p.unit or ""
            access = Text("read-only", style="dim") if p.read_only else Text("rw")
            table.add_row(str(p.param_id), p.name, Text(p.shown, style="bold"), unit,
                          f"{p.format(p.min)} … {p.format(p.max)}", access, p.doc,
                          key=str(p.param_id))
        if params:
            table.move_cursor(row=min(max(row, 0), len(params) - 1))
            self._select(self._params[table.cursor_row])
        self.query_one("#param-status", Static).update(
            Text(f"{len(params)} parameters read from the device", style="dim"))

    def update_param(self, param: ParamInfo) -> None:
        for i, p in enumerate(self._params):
            if p.param_id == param.param_id:
                self._params[i] = param
        table = self.query_one(DataTable)
        try:
            table.update_cell(str(param.param_id), "value", Text(param.shown, style="bold"))
        except CellDoesNotExist:  # the row is gone (table reloaded meanwhile): reload shows it
            return
        self.query_one("#param-status", Static).update(
            Text.assemble(("✔ ", "bold green"), f"{param.name} = {param.shown} {param.unit}"))
        if self.current is not None and self.current.param_id == param.param_id:
            self._select(param)

    def show_refusal(self, reason: str) -> None:
        self.query_one("#edit-value", Input).add_class("-refused")
        self.query_one("#param-status", Static).update(
            Text.assemble(("✖ ", "bold red"), (reason, "red")))

    @property
    def current(self) -> ParamInfo | None:
        table = self.query_one(DataTable)
        if not self._params or table.cursor_row < 0:
            return None
        return self._params[min(table.cursor_row, len(self._params) - 1)]

    def _select(self, p: ParamInfo) -> None:
        self.query_one("#edit-label", Label).update(f"Set {p.name}")
        value = self.query_one("#edit-value", Input)
        value.value = p.shown if p.type != ParamType.BOOL else str(p.value)
        value.disabled = p.read_only
        value.remove_class("-refused")
        self.query_one("#edit-unit", Label).update(
            (p.unit or "") + (" (read-only)" if p.read_only else ""))

    @on(DataTable.RowHighlighted)
    def _highlighted(self, event: DataTable.RowHighlighted) -> None:
        if 0 <= event.cursor_row < len(self._params):
            self._select(self._params[event.cursor_row])

    @on(DataTable.RowSelected)
    def _selected(self, event: DataTable.RowSelected) -> None:
        self.action_edit()

    # --- editing ----------------------------------------------------------------------------

    def action_edit(self) -> None:
        field = self.query_one("#edit-value", Input)
        if not field.disabled:
            field.focus()

    def action_table(self) -> None:
        self.query_one(DataTable).focus()

    @on(Input.Submitted, "#edit-value")
    def _submit(self, event: Input.Submitted) -> None:
        event.stop()
        self.apply()

    @on(Button.Pressed, "#apply")
    def _apply(self, event: Button.Pressed) -> None:
        event.stop()
        self.apply()

    def apply(self) -> None:
        p = self.current
        if p is None:
            return
        text = self.query_one("#edit-value", Input).value
        edit = check_edit(p, text)
        if edit.raw is None:
            self.show_refusal(f"not sent: {edit.reason}")
            return
        self.query_one("#edit-value", Input).remove_class("-refused")
        self.query_one("#param-status", Static).update(
            Text.assemble(("→ ", "bold cyan"), f"setting {p.name} to {text} {p.unit}"))
        self.gs.set_param(p.param_id, edit.raw, p.name)
