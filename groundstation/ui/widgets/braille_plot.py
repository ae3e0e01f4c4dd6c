"""A plot widget that draws Braille cells from numpy arrays through Textual's line API.

Why not textual-plotext: plotext builds an ANSI string that Textual must parse back into
segments on every redraw (BRIEF §5: three plots at 20 Hz took 55 % of a core). Here the series go
through :mod:`groundstation.ui.braille` (vectorised, min/max-bucketed to the dot columns) and
straight into :class:`~textual.strip.Strip` objects, which are cached until the data or the size
changes: ``render_line`` is then a list lookup.

Layout: row 0 holds the title and a legend, the left gutter the y labels (top, middle, bottom),
and the last row, unless hidden, the x labels (left, middle, right).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.geometry import Region
from textual.strip import Strip
from textual.widget import Widget

from groundstation.ui.braille import Canvas, equal_aspect
from groundstation.ui.formatting import fmt_number

GUTTER = 7  # y labels (6) + axis line


@dataclass(frozen=True)
class PlotSeries:
    """One series: ``kind`` "time" (min/max per column), "path" (polyline), "points"."""

    label: str
    color: str
    x: np.ndarray
    y: np.ndarray
    kind: str = "time"
    max_gap: float | None = None  # time series: do not join samples further apart than this
    legend: bool = True


def _limits(values: Sequence[np.ndarray], min_span: float,
            pad: float = 0.08) -> tuple[float, float] | None:
    finite = [v[np.isfinite(v)] for v in values if len(v)]
    finite = [v for v in finite if len(v)]
    if not finite:
        return None
    lo = min(float(v.min()) for v in finite)
    hi = max(float(v.max()) for v in finite)
    span = hi - lo
    if span < min_span:
        mid = (hi + lo) / 2
        lo, hi = mid - min_span / 2, mid + min_span / 2
        span = min_span
    return lo - pad * span, hi + pad * span


def _changed_rows(old: Sequence[Strip], new: Sequence[Strip], width: int) -> list[Region]:
    """One region per run of consecutive rows whose strips differ."""
    regions: list[Region] = []
    start = -1
    for y, (a, b) in enumerate(zip(old, new, strict=True)):
        if a != b:
            if start < 0:
                start = y
        elif start >= 0:
            regions.append(Region(0, start, width, y - start))
            start = -1
    if start >= 0:
        regions.append(Region(0, start, width, len(new) - start))
    return regions


class BraillePlot(Widget):
    """Title, legend, y and x labels around a Braille canvas of one or more series."""

    DEFAULT_CSS = """
    BraillePlot {
        height: 1fr;
        min-height: 4;
        background: $surface;
    }
    BraillePlot > .braille-plot--axis { color: $text-muted; }
    BraillePlot > .braille-plot--title { color: $text; text-style: bold; }
    BraillePlot > .braille-plot--empty { color: $text-muted; text-style: italic; }
    """
    COMPONENT_CLASSES: ClassVar[set[str]] = {
        "braille-plot--axis", "braille-plot--title", "braille-plot--empty",
    }

    def __init__(self, title: str, unit: str = "", *, x_unit: str = "s",
                 equal_axes: bool = False, show_x_axis: bool = True, min_span: float = 1.0,
                 empty_text: str = "no data", name: str | None = None,
                 id: str | None = None,  # noqa: A002
                 classes: str | None = None) -> None:
        super().__init__(name=name, id=id, classes=classes)
        self.title = title
        self.unit = unit
        self.x_unit = x_unit
        self.equal_axes = equal_axes
        self.show_x_axis = show_x_axis
        self.min_span = min_span
        self.empty_text = empty_text
        self._x_origin: float | None = None
        self._series: tuple[PlotSeries, ...] = ()
        self._xlim: tuple[float, float] | None = None
        self._ylim: tuple[float, float] | None = None
        self._strips: list[Strip] | None = None
        self._signature: object = None
        self._styles: tuple[Style, Style, Style, Style] | None = None
        self._series_styles: dict[str, Style] = {}
        self._cache_key: tuple[int, int] | None = None
        self._rows: list[tuple[str, list[tuple[int, str]], Strip]] = []  # as last built
        self._rows_look: object = None  # (width, styles) the rows were built with
        self.renders = 0  # how many times the canvas was rebuilt (tests check "only on change")

    # --- data -------------------------------------------------------------------------------

    def set_series(self, series: Sequence[PlotSeries], xlim: tuple[float, float] | None = None,
                   ylim: tuple[float, float] | None = None, *,
                   x_origin: float | None = None) -> bool:
        """Replace the data. Returns True if the picture changed (and was repainted).

        ``x_origin``: label the x axis relative to it (live plots: "now", so "-20s … 0s").

        The canvas is built at once and compared with the one on screen: a plot whose cells,
        colours and labels come out the same (a robot at rest) is not repainted at all, so
        Textual does not composite it again.
        """
        self._series = tuple(series)
        self._xlim = xlim
        self._ylim = ylim
        self._x_origin = x_origin
        width, height = self.size
        if width <= 0 or height <= 0:  # not laid out yet: build on the first paint
            self._strips = None
            self.refresh()
            return True
        strips, signature = self._build(width, height)
        if signature == self._signature and self._cache_key == (width, height):
            return False
        old = self._strips if self._cache_key == (width, height) else None
        self._strips, self._signature, self._cache_key = strips, signature, (width, height)
        if old is None or len(old) != len(strips):
            self.refresh()
        else:
            # Repaint only the rows that changed (a flat trace, the labels, the legend keep
            # theirs): Textual then re-renders and sends those lines alone.
            changed = _changed_rows(old, strips, width)
            if changed:  # (no region at all would mean the whole widget)
                self.refresh(*changed)
        return True

    @property
    def series(self) -> tuple[PlotSeries, ...]:
        return self._series

    def on_resize(self) -> None:
        self._strips = None

    def notify_style_update(self) -> None:
        super().notify_style_update()
        self._strips = None
        self._styles = None

    def _style_set(self) -> tuple[Style, Style, Style, Style]:
        """(base, axis, title, empty) Rich styles, cached: resolving CSS walks the DOM."""
        if self._styles is None:
            base = self.rich_style
            self._styles = (
                base,
                base + self.get_component_rich_style("braille-plot--axis", partial=True),
                base + self.get_component_rich_style("braille-plot--title", partial=True),
                base + self.get_component_rich_style("braille-plot--empty", partial=True),
            )
            self._series_styles = {}
        return self._styles

    def _series_style(self, color: str) -> Style:
        style = self._series_styles.get(color)
        if style is None:
            style = self._series_styles[color] = self._style_set()[0] + Style(color=color)
        return style

    # --- rendering --------------------------------------------------------------------------

    def render_line(self, y: int) -> Strip:
        width, height = self.size
        if self._strips is None or self._cache_key != (width, height):
            self._strips, self._signature = self._build(width, height)
            self._cache_key = (width, height)
        if 0 <= y < len(self._strips):
            return self._strips[y]
        return Strip.blank(width, self.rich_style)

    def _data_limits(self, cols: int, rows: int
                     ) -> tuple[tuple[float, float], tuple[float, float]] | None:
        series = self._series
        xlim = self._xlim or _limits([s.x for s in series], 1e-9, pad=0.0)
        ylim = self._ylim or _limits([s.y for s in series], self.min_span)
        if xlim is None or ylim is None:
            return None
        if self.equal_axes:
            xlim = _limits([np.array(xlim)], self.min_span, pad=0.05) or xlim
            xlim, ylim = equal_aspect(xlim, ylim, cols, rows)
        return xlim, ylim

    def _build(self, width: int, height: int) -> tuple[list[Strip], object]:
        self.renders += 1
        base, axis, title, empty = self._style_set()
        strips = [self._legend_strip(width, base, title)]
        rows = height - 1 - (1 if self.show_x_axis else 0)
        cols = width - GUTTER
        if rows <= 0 or cols <= 0:
            strips.extend(Strip.blank(width, base) for _ in range(height - 1))
            return strips[:height], None
        limits = self._data_limits(cols, rows)
        if limits is None:
            for r in range(rows):
                text = self.empty_text.center(cols) if r == rows // 2 else ""
                strips.append(Strip([Segment(" " * (GUTTER - 1) + "│", axis),
                                     Segment(text.ljust(cols)[:cols], empty)], width))
            if self.show_x_axis:
                strips.append(Strip([Segment(" " * (GUTTER - 1) + "└" + "─" * cols, axis)],
                                    width))
            return strips, ("empty", self.empty_text, self._legend_key())
        xlim, ylim = limits
        canvas = Canvas(cols, rows, xlim, ylim)
        canvas.draw([canvas.time_series_part(s.x, s.y, s.max_gap) if s.kind == "time"
                     else canvas.polyline_part(s.x, s.y) if s.kind == "path"
                     else canvas.points_part(s.x, s.y) for s in self._series])
        styles = [self._series_style(s.color) for s in self._series]
        raster = canvas.raster()
        labels = self._y_labels(ylim, rows)
        # a row drawn as before (a flat trace, blank space, a path that moved elsewhere) keeps
        # its strip: no segments or strip built again, and the change check is an identity
        look = (width, base, axis, tuple(styles))
        before = self._rows if self._rows_look == look else []
        kept: list[tuple[str, list[tuple[int, str]], Strip]] = []
        for r, runs in enumerate(raster.runs()):
            label = labels[r]
            if r < len(before) and before[r][0] == label and before[r][1] == runs:
                strip = before[r][2]
            else:
                segments = [Segment(label.rjust(GUTTER - 1)[: GUTTER - 1], axis),
                            Segment("┤" if label else "│", axis)]
                segments.extend(Segment(text, styles[layer] if layer >= 0 else base)
                                for layer, text in runs)
                strip = Strip(segments, width)
            kept.append((label, runs, strip))
            strips.append(strip)
        self._rows, self._rows_look = kept, look
        x_labels = self._x_labels(cols, xlim) if self.show_x_axis else ""
        if self.show_x_axis:
            strips.append(Strip([Segment(" " * (GUTTER - 1) + "└", axis),
                                 Segment(x_labels, axis)], width))
        signature = (raster.codes.tobytes(), raster.layer.tobytes(), tuple(labels), x_labels,
                     self._legend_key())
        return strips[:height], signature

    def _legend_key(self) -> tuple[object, ...]:
        return (self.title, self.unit, tuple((s.label, s.color, s.legend) for s in self._series))

    def _legend_strip(self, width: int, base: Style, title: Style) -> Strip:
        unit = f" [{self.unit}]" if self.unit else ""
        segments = [Segment(f" {self.title}{unit}", title)]
        used = len(self.title) + len(unit) + 1
        for s in self._series:
            if not s.legend:
                continue
            piece = f"  ━ {s.label}"
            if used + len(piece) > width:
                break
            segments.append(Segment("  ━ ", self._series_style(s.color)))
            segments.append(Segment(s.label, base))
            used += len(piece)
        return Strip(segments).adjust_cell_length(width, base)

    @staticmethod
    def _y_labels(ylim: tuple[float, float], rows: int) -> list[str]:
        lo, hi = ylim
        labels = [""] * rows
        # a label names the value at the centre of its row's dots
        def at(r: int) -> float:
            return hi - (hi - lo) * ((r * 4 + 1.5) / max(rows * 4 - 1, 1))
        labels[0] = fmt_number(at(0))
        if rows >= 2:
            labels[-1] = fmt_number(at(rows - 1))
        if rows >= 5:
            labels[rows // 2] = fmt_number(at(rows // 2))
        return labels

    def _x_labels(self, cols: int, xlim: tuple[float, float]) -> str:
        x0, x1 = xlim
        if self._x_origin is not None:  # "seconds ago": stable while the data does not move
            x0, x1 = x0 - self._x_origin, x1 - self._x_origin
        unit = self.x_unit
        left = fmt_number(x0) + unit
        right = fmt_number(x1) + unit
        line = [" "] * cols

        def put(pos: int, text: str) -> None:
            pos = max(0, min(cols - len(text), pos))
            line[pos:pos + len(text)] = list(text)

        put(0, left)
        if cols >= len(left) + len(right) + 12 and math.isfinite(x0 + x1):
            mid = fmt_number((x0 + x1) / 2) + unit
            put(cols // 2 - len(mid) // 2, mid)
        put(cols - len(right), right)
        return "".join(line)[:cols]
