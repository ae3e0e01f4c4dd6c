"""A Textual compositor that renders, for a partial update, only what the update needs.

Textual's compositor turns the regions refreshed since the last frame into one crop, their
bounding box, and renders every widget whose clip overlaps it over the widget's whole visible
height: a docked widget's clip is the screen, so the footer, the event log and the containers
are rendered on every frame. On the dashboard each tick refreshes the status bar (row 0) and
some rows of the plots, so the box spans most of the screen and every widget in it, about 20 a
frame, each split at every cut of every line (issue 17: the compositor was 40 % of the UI's
event loop while driving). This one renders a widget only over the rows where it meets a
refreshed region, and not at all when it meets none. Nor does it render a widget over rows
where the widgets in front of it already cover all that was refreshed: the screen and the
containers behind the plots, the forms and the bars (most of a full update, a screen switch).

The output is the same: a frame writes only the refreshed spans, and every cell in them comes
from the front-most widget there, as a compositor painting front to back keeps the first
strip for each cut of a line. It relies on Textual 8's ``Compositor`` internals
(``render_partial_update``, ``render_full_update``, ``_get_renders``, ``visible_widgets``);
tests/ui/test_ui_textual.py compares its frames with the stock ones.
"""

from __future__ import annotations

from collections.abc import Iterable

from textual._compositor import ChopsUpdate, Compositor, LayoutUpdate
from textual.geometry import Region
from textual.strip import Strip


def _minus(area: Region, cover: Region) -> list[Region]:
    """``area`` less ``cover``: up to four rectangles (above, below, left, right of it)."""
    hit = area.intersection(cover)
    if not hit:
        return [area]
    x, y, width, height = area
    x1, y1 = x + width, y + height
    hx, hy, hx1, hy1 = hit.x, hit.y, hit.right, hit.bottom
    parts = []
    if hy > y:
        parts.append(Region(x, y, width, hy - y))
    if hy1 < y1:
        parts.append(Region(x, hy1, width, y1 - hy1))
    if hx > x:
        parts.append(Region(x, hy, hx - x, hy1 - hy))
    if hx1 < x1:
        parts.append(Region(hx1, hy, x1 - hx1, hy1 - hy))
    return parts


def _row_runs(visible: Region, dirty: Iterable[Region]) -> list[tuple[int, int]]:
    """Rows (start, end exclusive) of ``visible`` that some region of ``dirty`` meets."""
    rows: list[tuple[int, int]] = []
    for region in dirty:
        hit = visible.intersection(region)
        if hit:
            rows.append((hit.y, hit.y + hit.height))
    if len(rows) <= 1:
        return rows
    rows.sort()
    merged = [rows[0]]
    for start, end in rows[1:]:
        last_start, last_end = merged[-1]
        if start <= last_end:
            merged[-1] = (last_start, max(last_end, end))
        else:
            merged.append((start, end))
    return merged


class UpdateCompositor(Compositor):
    """:class:`~textual._compositor.Compositor` whose partial updates render only the rows
    of each widget that a refreshed region meets, and whose updates (a full one too: a
    screen switch) skip the widgets hidden behind others."""

    _updating: list[Region] | None = None

    def render_full_update(self, simplify: bool = False) -> LayoutUpdate:
        # the whole screen refreshed: every widget but those wholly behind others
        self._updating = [self.size.region]
        try:
            return super().render_full_update(simplify)
        finally:
            self._updating = None

    def render_partial_update(self) -> ChopsUpdate | None:
        # Textual 8's own method, keeping the refreshed regions for _get_renders
        update_regions = self._dirty_regions.copy()
        self._dirty_regions.clear()
        if not update_regions:
            return None
        crop = Region.from_union(list(update_regions)).intersection(self.size.region)
        spans = list(self._regions_to_spans(update_regions))
        is_rendered_line = {y for y, _, _ in spans}.__contains__
        self._updating = list(update_regions)
        try:
            chops = self._render_chops(crop, is_rendered_line)
        finally:
            self._updating = None
        chop_ends = [cut_set[1:] for cut_set in self.cuts]
        return ChopsUpdate(chops, spans, chop_ends)

    def _get_renders(self, crop: Region | None = None
                     ) -> Iterable[tuple[Region, Region, list[Strip]]]:
        dirty = self._updating
        if dirty is None or crop is None:  # a full update, a screenshot: Textual's own
            yield from super()._get_renders(crop)
            return
        # What is still to be painted: the refreshed regions less the widgets in front so far.
        # A widget (a container, the screen) wholly behind others there is not rendered: its
        # lines would all lose to theirs, as a compositor paints front to back and keeps the
        # first strip for each cut of a line.
        uncovered = list(dirty)
        for widget, (region, clip) in self.visible_widgets.items():  # front to back
            if not uncovered:
                return  # everything refreshed is painted: the rest is hidden
            visible = region.intersection(clip)
            if not visible:
                continue
            runs = _row_runs(visible, uncovered)
            if not runs:
                continue
            uncovered = [part for area in uncovered for part in _minus(area, visible)]
            for start, end in runs:
                band = Region(visible.x, start, visible.width, end - start)
                yield (region, band, widget.render_lines(
                    Region(band.x - region.x, start - region.y, band.width, band.height)))
