"""The Braille plotting core: min/max bucketing, rasterising, equal axes."""

from __future__ import annotations

import numpy as np

from groundstation.ui.braille import GLYPHS, Canvas, Part, equal_aspect
from groundstation.ui.downsample import min_max_buckets


def test_buckets_keep_a_single_sample_spike() -> None:
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 10.0, 10_001)
    y = rng.normal(0.0, 0.01, len(t))
    y[5_123] = 7.0  # one sample in ten thousand
    b = min_max_buckets(t, y, 0.0, 10.0, 50)
    assert len(b) == 50
    assert b.high.max() == 7.0  # decimation would likely drop it; min/max cannot
    assert np.all(np.diff(b.column) > 0)


def test_buckets_drop_nan_and_out_of_range() -> None:
    t = np.array([-1.0, 0.0, 1.0, 2.0, 3.0])
    y = np.array([5.0, 1.0, np.nan, 2.0, 9.0])
    b = min_max_buckets(t, y, 0.0, 2.0, 4)
    assert list(b.first) == [1.0, 2.0]
    assert b.column[-1] == 3


def _rows(canvas: Canvas) -> list[str]:
    r = canvas.raster()
    return ["".join(text for _, text in runs) for runs in r.runs()]


def test_a_horizontal_line_fills_one_dot_row_across() -> None:
    c = Canvas(10, 2, (0.0, 1.0), (0.0, 1.0))
    c.time_series(np.linspace(0, 1, 500), np.full(500, 1.0))  # the top dot row
    rows = _rows(c)
    assert rows[0] == GLYPHS[0x01 | 0x08] * 10  # both top dots of every cell
    assert rows[1] == " " * 10


def test_a_square_path_is_closed() -> None:
    c = Canvas(8, 4, (0.0, 1.0), (0.0, 1.0))
    c.polyline(np.array([0, 1, 1, 0, 0.0]), np.array([0, 0, 1, 1, 0.0]))
    rows = _rows(c)
    assert rows[0][0] == "⡏" and rows[0][-1] == "⢹"
    assert rows[-1][0] == "⣇" and rows[-1][-1] == "⣸"
    assert all(row[0] != " " and row[-1] != " " for row in rows)


def test_a_gap_longer_than_max_gap_is_not_joined() -> None:
    t = np.concatenate((np.linspace(0, 4, 400), np.linspace(6, 10, 400)))
    y = np.concatenate((np.zeros(400), np.ones(400)))
    joined = Canvas(20, 4, (0.0, 10.0), (-0.1, 1.1))
    joined.time_series(t, y)
    apart = Canvas(20, 4, (0.0, 10.0), (-0.1, 1.1))
    apart.time_series(t, y, max_gap=0.5)
    middle = slice(9, 11)  # cells between t=4 and t=6
    assert any(row[middle].strip() for row in _rows(joined))
    assert not any(row[middle].strip() for row in _rows(apart))


def test_layers_colour_cells_topmost_wins() -> None:
    c = Canvas(4, 1, (0.0, 1.0), (0.0, 1.0))
    c.time_series(np.linspace(0, 1, 50), np.full(50, 0.9))
    top = c.time_series(np.linspace(0, 0.5, 50), np.full(50, 0.1))
    r = c.raster()
    assert r.layer[0, 0] == top and r.layer[0, 3] == 0


def test_points_far_outside_are_clipped_not_exploded() -> None:
    c = Canvas(10, 3, (0.0, 1.0), (0.0, 1.0))
    c.polyline(np.array([0.5, 1e9]), np.array([0.5, -1e9]))
    assert (c.raster().codes != 0).sum() > 0


def test_equal_aspect_gives_both_axes_the_same_units_per_dot() -> None:
    (x0, x1), (y0, y1) = equal_aspect((0.0, 4.0), (0.0, 1.0), 20, 10)
    assert (x1 - x0) / (2 * 20 - 1) == np.float64((y1 - y0) / (4 * 10 - 1))
    assert x0 <= 0.0 and x1 >= 4.0 and y0 <= 0.0 and y1 >= 1.0


def _four_point_reference(canvas: Canvas, t: np.ndarray, y: np.ndarray,
                          max_gap: float | None) -> None:
    """A time series drawn as the four-point polyline per column it stands for."""
    b = min_max_buckets(t, y, *canvas.xlim, canvas.dot_w)
    cols = np.repeat(b.column.astype(np.float64), 4)
    ys = np.stack([b.first, b.low, b.high, b.last], axis=1).reshape(-1)
    brk = None
    if max_gap is not None and len(b) > 1:
        brk = np.zeros(len(cols) - 1, dtype=bool)
        brk[3::4] = (b.t_first[1:] - b.t_last[:-1]) > max_gap
    canvas.draw([Part(cols, canvas.dot_y(ys), brk)])


def test_time_series_runs_draw_the_dots_of_the_four_point_polyline() -> None:
    rng = np.random.default_rng(7)
    for trial in range(60):
        n = int(rng.integers(1, 3000))
        t = np.sort(rng.uniform(0.0, 20.0, n))
        y = np.cumsum(rng.normal(0.0, rng.choice([0.01, 0.3, 3.0]), n))
        if trial % 3 == 0:  # dropouts, for the gap breaks
            keep = (t < 5) | (t > 7) | (rng.uniform(size=n) < 0.05)
            t, y = t[keep], y[keep]
        cols, rows = int(rng.integers(3, 120)), int(rng.integers(1, 20))
        ylim = (float(y.min()) - 0.1, float(y.max()) + 0.1)
        gap = 0.5 if trial % 2 else None
        fast, ref = Canvas(cols, rows, (0.0, 20.0), ylim), Canvas(cols, rows, (0.0, 20.0), ylim)
        fast.time_series(t, y, max_gap=gap)
        _four_point_reference(ref, t, y, gap)
        a, b = fast.raster(), ref.raster()
        assert np.array_equal(a.codes, b.codes) and np.array_equal(a.layer, b.layer), trial


def test_layers_drawn_in_one_pass_match_layers_drawn_one_by_one() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 10.0, 1000)
    series = [np.cumsum(rng.normal(0.0, 0.2, len(t))) for _ in range(4)]
    px, py = np.cumsum(rng.normal(0, 0.1, 300)), np.cumsum(rng.normal(0, 0.1, 300))
    ylim = (min(float(s.min()) for s in series), max(float(s.max()) for s in series))
    one, many = Canvas(40, 8, (0.0, 10.0), ylim), Canvas(40, 8, (0.0, 10.0), ylim)
    one.draw([*(one.time_series_part(t, s, 0.5) for s in series),
              one.polyline_part(px, py), one.points_part(px[-1:], py[-1:])])
    for s in series:
        many.time_series(t, s, max_gap=0.5)
    many.polyline(px, py)
    many.points(px[-1:], py[-1:])
    a, b = one.raster(), many.raster()
    assert np.array_equal(a.codes, b.codes) and np.array_equal(a.layer, b.layer)


def test_the_live_window_moves_whole_cells_on_a_grid_from_the_first_time_shown() -> None:
    from groundstation.ui.screens.dashboard import DashboardScreen

    dash = DashboardScreen()
    dash.span = 20.0
    step = 20.0 / 100
    assert dash._scroll_edge(12.345, 100) == 12.345  # a still picture stays where it was
    edges = [dash._scroll_edge(12.345 + k * 0.01, 100) for k in range(100)]  # 100 Hz, 1 s
    assert all(e <= 12.345 + k * 0.01 + 1e-9 for k, e in enumerate(edges))  # whole cells only
    moves = np.diff(edges)
    assert np.allclose(moves[moves > 0], step) and (moves > 0).sum() == 4  # 1 s: 5 cells
    dash.span = 10.0  # a new span starts a new grid at the time then
    assert dash._scroll_edge(14.0, 100) == 14.0


def test_series_on_one_time_axis_bucket_as_each_alone() -> None:
    # min_max_buckets shares the column layout of an x array between series: each series must
    # still come out as if bucketed on its own (NaNs, samples outside the window, none inside)
    rng = np.random.default_rng(8)
    t = np.sort(rng.uniform(0.0, 10.0, 400))
    for x0, x1, n in ((2.0, 7.5, 30), (0.0, 10.0, 7), (11.0, 12.0, 5), (-3.0, 4.0, 64)):
        for _ in range(4):
            y = rng.normal(0.0, 1.0, len(t))
            y[rng.random(len(t)) < 0.05] = np.nan
            for series in (y, np.nan_to_num(y)):
                shared = min_max_buckets(t, series, x0, x1, n)
                alone = min_max_buckets(t.copy(), series, x0, x1, n)  # another array object
                for field in ("column", "first", "low", "high", "last", "t_first", "t_last"):
                    assert np.array_equal(getattr(shared, field), getattr(alone, field))
