"""A Braille dot canvas drawn straight from numpy arrays.

Each terminal cell holds a 2 x 4 grid of Braille dots (U+2800 + an 8-bit mask), so a plot of
W x H cells has 2W x 4H dots. Series are drawn as polylines onto boolean dot grids, packed into
one code per cell, and each cell takes the colour of the topmost series that touched it. All of
it is vectorised: the cost depends on the canvas size and on the number of *distinct* dots a
series covers, not on how many samples it has (the time series are min/max-bucketed first).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from groundstation.ui.downsample import min_max_buckets

#: Dot (row within cell, column within cell) -> bit of the Braille code (Unicode order).
_WEIGHTS = np.array([[0x01, 0x08], [0x02, 0x10], [0x04, 0x20], [0x40, 0x80]], dtype=np.uint8)

#: Code -> character; an empty cell is a plain space so blank areas copy and compare cleanly.
GLYPHS: tuple[str, ...] = (" ", *(chr(0x2800 + code) for code in range(1, 256)))

#: Upper bound on the dots one polyline may interpolate (a pathological path cannot stall the UI).
MAX_DOTS = 200_000


@dataclass(frozen=True)
class Part:
    """One layer to draw, in fractional dot coordinates: a polyline (``breaks``: segments not
    drawn) or, with ``joined`` False, isolated dots."""

    cx: np.ndarray
    cy: np.ndarray
    breaks: np.ndarray | None = None
    joined: bool = True
    #: vertical runs of dots (dot column, top row, bottom row; inclusive) drawn as well
    runs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


@dataclass(frozen=True)
class Raster:
    """The packed result: a Braille code and a layer index (-1: empty) per cell."""

    codes: np.ndarray  # (rows, cols) uint8
    layer: np.ndarray  # (rows, cols) int16

    def runs(self) -> list[list[tuple[int, str]]]:
        """Each row as runs of ``(layer, text)``; layer -1 is empty space.

        One pass over the whole raster (a few numpy calls in all, not per row: a redraw's
        cost is per-call overhead, not cells).
        """
        rows, cols = self.codes.shape
        if cols == 0:
            return [[] for _ in range(rows)]
        text = "".join(map(GLYPHS.__getitem__, self.codes.ravel().tolist()))
        layers = self.layer.tolist()
        cuts: list[list[int]] = [[] for _ in range(rows)]
        if cols > 1:
            change = np.flatnonzero(self.layer[:, 1:] != self.layer[:, :-1])
            for r, c in zip((change // (cols - 1)).tolist(), (change % (cols - 1) + 1).tolist(),
                            strict=True):
                cuts[r].append(c)
        out = []
        for r in range(rows):
            row_cuts, layer, base = cuts[r], layers[r], r * cols
            starts, ends = [0, *row_cuts], [*row_cuts, cols]
            out.append([(layer[a], text[base + a:base + b])
                        for a, b in zip(starts, ends, strict=True)])
        return out


class Canvas:
    """A dot canvas of ``cols`` x ``rows`` cells with data limits ``xlim`` and ``ylim``."""

    def __init__(self, cols: int, rows: int, xlim: tuple[float, float],
                 ylim: tuple[float, float]) -> None:
        self.cols = max(0, cols)
        self.rows = max(0, rows)
        self.dot_w = 2 * self.cols
        self.dot_h = 4 * self.rows
        self.xlim = xlim
        self.ylim = ylim
        self._codes = np.zeros((self.rows, self.cols), dtype=np.uint8)
        self._layer = np.full((self.rows, self.cols), -1, dtype=np.int16)
        self._n_layers = 0

    # --- coordinate mapping -----------------------------------------------------------------

    def dot_x(self, x: np.ndarray) -> np.ndarray:
        """Data x -> fractional dot column (0 at the left edge's centre)."""
        x0, x1 = self.xlim
        span = (x1 - x0) or 1.0
        return (np.asarray(x, dtype=np.float64) - x0) * ((self.dot_w - 1) / span)

    def dot_y(self, y: np.ndarray) -> np.ndarray:
        """Data y -> fractional dot row (0 at the top: the largest y)."""
        y0, y1 = self.ylim
        span = (y1 - y0) or 1.0
        return (y1 - np.asarray(y, dtype=np.float64)) * ((self.dot_h - 1) / span)

    # --- drawing ------------------------------------------------------------------------------

    def polyline(self, x: np.ndarray, y: np.ndarray, breaks: np.ndarray | None = None) -> int:
        """Draw a polyline through the points as a new layer; returns the layer index.

        ``breaks`` (bool, one per segment, ``len(x) - 1``) marks segments not to draw (a data
        gap). Points may lie outside the limits: they are drawn clipped to the canvas.
        """
        return self.draw([self.polyline_part(x, y, breaks)])

    def time_series(self, t: np.ndarray, y: np.ndarray, max_gap: float | None = None) -> int:
        """Draw a time series min/max-bucketed per dot column; returns the layer index.

        Consecutive buckets further apart than ``max_gap`` (in x units) are not joined, so a
        dropout shows as a gap instead of a misleading straight line.
        """
        return self.draw([self.time_series_part(t, y, max_gap)])

    def points(self, x: np.ndarray, y: np.ndarray) -> int:
        """Draw isolated points as a new layer; returns the layer index."""
        return self.draw([self.points_part(x, y)])

    # --- parts: what a layer draws, in dot coordinates, drawn together by draw() ----------------

    def polyline_part(self, x: np.ndarray, y: np.ndarray,
                      breaks: np.ndarray | None = None) -> Part:
        return Part(self.dot_x(x), self.dot_y(y), breaks)

    def time_series_part(self, t: np.ndarray, y: np.ndarray,
                         max_gap: float | None = None) -> Part | None:
        x0, x1 = self.xlim
        if self.dot_w == 0 or self.dot_h == 0:
            return None
        b = min_max_buckets(t, y, x0, x1, self.dot_w)
        if len(b) == 0:
            return None
        # Four points per column: first -> low -> high -> last stays inside the column and
        # covers [low, high]; last(i) -> first(i+1) joins neighbouring columns.
        col = b.column.astype(np.float64)
        dots = self.dot_y(np.stack([b.first, b.low, b.high, b.last]))
        gap = None
        if max_gap is not None and len(b) > 1:
            gap = (b.t_first[1:] - b.t_last[:-1]) > max_gap
        if not np.isfinite(dots).all():  # (inf): the general polyline copes with it
            brk = None
            if gap is not None:
                brk = np.zeros(4 * len(b) - 1, dtype=bool)
                brk[3::4] = gap
            return Part(np.repeat(col, 4), dots.T.reshape(-1), brk)
        return self._time_series_runs(col, dots, gap)

    def _time_series_runs(self, col: np.ndarray, dots: np.ndarray,
                          gap: np.ndarray | None) -> Part:
        """The four-point path of each column as what it draws: one vertical run of dots from
        low to high, and the joins to the next column as a polyline of their own.

        The same dots as the four-point polyline, far fewer to interpolate (a noisy trace's
        columns each cover their range three times over). The polyline drops a point on the
        same dot as the one before it, so a join starts at the earliest of the column's
        trailing points that share the last point's dot.
        """
        first, low, high, last = dots  # dot rows: low is the larger row (y grows downwards)
        r_first, r_low, r_high, r_last = np.rint(dots)
        start = last.copy()
        same = r_high == r_last
        if gap is not None:  # the polyline keeps both points of a break
            same[:-1] &= ~gap
        start[same] = high[same]
        same &= r_low == r_high
        start[same] = low[same]
        same &= r_first == r_low
        start[same] = first[same]
        top = np.clip(r_high, 0, self.dot_h - 1).astype(np.int64)
        bottom = np.clip(r_low, 0, self.dot_h - 1).astype(np.int64)
        inside = (r_high < self.dot_h) & (r_low >= 0)
        runs = (col[inside].astype(np.int64), top[inside], bottom[inside])
        n = len(col)
        if n < 2:
            return Part(col[:0], col[:0], None, runs=runs)
        cx = np.stack([col[:-1], col[1:]], axis=1).reshape(-1)
        cy = np.stack([start[:-1], first[1:]], axis=1).reshape(-1)
        brk = np.ones(2 * (n - 1) - 1, dtype=bool)  # first(i+1) -> start(i+1): not a segment
        brk[0::2] = False if gap is None else gap
        return Part(cx, cy, brk, runs=runs)

    def points_part(self, x: np.ndarray, y: np.ndarray) -> Part:
        return Part(self.dot_x(x), self.dot_y(y), None, joined=False)

    def draw(self, parts: Sequence[Part | None]) -> int:
        """Draw each part as a new layer, in order (a later layer colours the cells it shares).

        All the parts' polylines go through one vectorised pass, one layer apart by a break
        between them: per-call numpy overhead, not the samples, is what a plot's redraw costs
        (about 1 ms per series, 8 series on the dashboard, 10 times a second), and the dots
        come out exactly as drawing the layers one by one would make them.
        """
        first = self._n_layers
        self._n_layers += len(parts)
        if self.dot_w == 0 or self.dot_h == 0:
            return self._n_layers - 1
        xs: list[np.ndarray] = []
        ys: list[np.ndarray] = []
        brks: list[np.ndarray] = []
        ids: list[np.ndarray] = []
        dot_r: list[np.ndarray] = []
        dot_c: list[np.ndarray] = []
        dot_ids: list[np.ndarray] = []
        runs: list[tuple[int, tuple[np.ndarray, np.ndarray, np.ndarray]]] = []
        for i, part in enumerate(parts):
            if part is not None and part.runs is not None:
                runs.append((first + i, part.runs))
            if part is None or len(part.cx) == 0:
                continue
            if not part.joined:
                dot_r.append(part.cy)
                dot_c.append(part.cx)
                dot_ids.append(np.full(len(part.cx), first + i, dtype=np.int16))
                continue
            n = len(part.cx)
            if xs:  # a break from the previous part's last point to this part's first
                brks.append(np.ones(1, dtype=bool))
            xs.append(part.cx)
            ys.append(part.cy)
            brks.append(np.zeros(n - 1, dtype=bool) if part.breaks is None
                        else np.asarray(part.breaks, dtype=bool))
            ids.append(np.full(n, first + i, dtype=np.int16))
        if xs:
            dots = self._polyline_dots(np.concatenate(xs), np.concatenate(ys),
                                       np.concatenate(brks), np.concatenate(ids), len(xs))
            if dots is not None:
                dot_r.append(dots[0])
                dot_c.append(dots[1])
                dot_ids.append(dots[2])
        if runs:  # a run of rows top..bottom in one column: every dot in it
            for lid, (col, top, bottom) in runs:
                length = bottom - top + 1
                cells = np.repeat(np.arange(len(col)), length)
                dot_r.append((top[cells] + np.arange(len(cells))
                              - np.repeat(np.cumsum(length) - length, length)).astype(np.float64))
                dot_c.append(col[cells].astype(np.float64))
                dot_ids.append(np.full(len(cells), lid, dtype=np.int16))
        if dot_r:
            self._pack(np.concatenate(dot_r), np.concatenate(dot_c), np.concatenate(dot_ids))
        return self._n_layers - 1

    def _polyline_dots(self, cx: np.ndarray, cy: np.ndarray, breaks: np.ndarray,
                       ids: np.ndarray, parts: int
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Fractional (row, col) dots of the polyline and the layer of each."""
        n = len(cx)
        finite = np.isfinite(cx) & np.isfinite(cy)
        if n == 1:
            return (cy[finite], cx[finite], ids[finite])
        # drop points repeating the previous dot: a resting robot sends thousands of them
        rx, ry = np.rint(cx), np.rint(cy)
        moved = np.ones(n, dtype=bool)
        moved[1:] = (rx[1:] != rx[:-1]) | (ry[1:] != ry[:-1])
        # keep the points on both sides of a break so the break survives the thinning
        moved[1:] |= breaks
        moved[:-1] |= breaks
        idx = np.flatnonzero(moved & finite)
        if len(idx) == 0:
            return None
        px, py, pid = cx[idx], cy[idx], ids[idx]
        if len(idx) == 1:
            return (py, px, pid)
        dx, dy = np.diff(px), np.diff(py)
        steps = np.maximum(np.abs(dx), np.abs(dy))
        # a segment whose ends are far outside the canvas must not explode the dot count
        steps = np.minimum(np.ceil(steps), 2 * (self.dot_w + self.dot_h)).astype(np.int64) + 1
        skip = ~np.isfinite(dx) | ~np.isfinite(dy)
        # a segment of the thinned path spans original segments idx[i] .. idx[i+1]-1
        csum = np.concatenate(([0], np.cumsum(breaks)))
        skip |= (csum[idx[1:]] - csum[idx[:-1]]) > 0
        steps[skip] = 1  # draw the start point only
        total = int(steps.sum())
        if total > MAX_DOTS * parts:
            steps = np.maximum(1, (steps * (MAX_DOTS * parts / total)).astype(np.int64))
        seg = np.repeat(np.arange(len(steps)), steps)
        offsets = np.arange(len(seg)) - np.repeat(np.cumsum(steps) - steps, steps)
        denom = np.maximum(steps - 1, 1)[seg]
        frac = offsets / denom
        frac[skip[seg]] = 0.0
        xs = px[:-1][seg] + dx[seg] * frac
        ys = py[:-1][seg] + dy[seg] * frac
        return (np.concatenate((ys, py[-1:])), np.concatenate((xs, px[-1:])),
                np.concatenate((pid[:-1][seg], pid[-1:])))

    def _pack(self, ry: np.ndarray, rx: np.ndarray, ids: np.ndarray) -> None:
        """OR the dots into the cells; a cell's layer is the last layer that touched it."""
        r = np.rint(ry).astype(np.int64)
        c = np.rint(rx).astype(np.int64)
        ok = (r >= 0) & (r < self.dot_h) & (c >= 0) & (c < self.dot_w)
        if not ok.all():
            r, c, ids = r[ok], c[ok], ids[ok]
        if len(r) == 0:
            return
        grid = np.zeros((self.dot_h, self.dot_w), dtype=np.uint8)
        grid[r, c] = 1
        # (rows, 4, cols, 2) dot blocks times their bit weights: one code per cell
        codes = np.einsum("aibj,ij->ab", grid.reshape(self.rows, 4, self.cols, 2), _WEIGHTS,
                          dtype=np.int64).astype(np.uint8)
        self._codes |= codes
        # a cell's layer: the last drawn that touched it, i.e. the highest (layers ascend)
        np.maximum.at(self._layer.reshape(-1), (r >> 2) * self.cols + (c >> 1), ids)

    def raster(self) -> Raster:
        """The packed cells drawn so far."""
        return Raster(self._codes.copy(), self._layer.copy())


def equal_aspect(xlim: tuple[float, float], ylim: tuple[float, float], cols: int,
                 rows: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """Widen one of the limits so one data unit spans as many dots across as down.

    A Braille dot is about square (a cell is 2 dots wide, 4 high, and about twice as high as it
    is wide), so equal units per dot on both axes keep a square a square.
    """
    dot_w, dot_h = max(2 * cols - 1, 1), max(4 * rows - 1, 1)
    (x0, x1), (y0, y1) = xlim, ylim
    xs, ys = (x1 - x0) / dot_w, (y1 - y0) / dot_h
    scale = max(xs, ys) or 1.0
    xc, yc = (x0 + x1) / 2, (y0 + y1) / 2
    return ((xc - scale * dot_w / 2, xc + scale * dot_w / 2),
            (yc - scale * dot_h / 2, yc + scale * dot_h / 2))
