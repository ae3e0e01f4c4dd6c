"""What the UI and its tests take from Textual beyond its documented API, each checked here
on a minimal app so that a Textual release that changes it fails here, by name, first."""

from __future__ import annotations

import inspect
import random
import re
from importlib.metadata import version

import pytest
from textual._compositor import Compositor
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.geometry import Region
from textual.scroll_view import ScrollView
from textual.widgets import Static
from ui_support import screen_text, wait_until

from groundstation.ui.compositor import UpdateCompositor
from groundstation.ui.widgets.event_log import EventLogView
from groundstation.ui.widgets.stable_footer import StableFooter


class _Probe(App[None]):
    BINDINGS = [Binding("f9", "probe", "Probe")]  # noqa: RUF012 - Textual's own convention

    def compose(self) -> ComposeResult:
        yield Static("screen-text probe")
        yield StableFooter()

    def action_probe(self) -> None:
        """A key for the footer to show."""


def test_textual_is_the_major_version_pyproject_pins() -> None:
    assert version("textual").split(".")[0] == "8"


def test_the_event_logs_size_hook_overrides_textuals_own() -> None:
    # EventLogView overrides ScrollView._size_updated (private): same name, same parameters
    ours = inspect.signature(EventLogView._size_updated).parameters
    theirs = inspect.signature(ScrollView._size_updated).parameters
    assert list(ours) == list(theirs)


async def test_screen_text_reads_what_is_on_screen() -> None:
    # screen_text (tests/support/ui_support.py) reads Screen._compositor.render_strips()
    app = _Probe()
    async with app.run_test(size=(60, 8)) as pilot:
        await pilot.pause()
        lines = screen_text(app).splitlines()
        assert len(lines) == 8 and lines[0].startswith("screen-text probe")


async def test_the_stable_footer_shows_its_keys_as_footer_key_widgets() -> None:
    # the tests find the footer's keys by the type name "FooterKey" (its module is private)
    app = _Probe()
    async with app.run_test(size=(60, 8)) as pilot:
        await pilot.pause()
        footer = app.query_one(StableFooter)
        keys = list(footer.query("FooterKey"))
        assert [k.description for k in keys if k.key == "f9"] == ["Probe"]
        assert "Probe" in screen_text(app).splitlines()[-1]


# A cursor move with nothing written after it (before the next move, a newline or the end):
# Textual's own compositor sends one for a chop that starts where a refreshed span ends, when
# a widget there was rendered; the update compositor does not render a widget hidden behind
# others, so it may leave such a move out. It has no effect on any terminal.
_IDLE_MOVE = re.compile(r"\x1b\[\d+;\d+H(?=\x1b\[\d+;\d+H|\n|$)")


def _effect(sequence: str | None) -> str | None:
    """What a terminal is sent, less the cursor moves that do nothing."""
    return None if sequence is None else _IDLE_MOVE.sub("", sequence)


@pytest.mark.parametrize("size", [(160, 48), (80, 24)])
async def test_the_update_compositor_sends_what_textuals_own_sends(make_fake_app, size) -> None:
    # UpdateCompositor overrides Compositor.render_partial_update and _get_renders (private):
    # for any set of refreshed regions it must write the terminal exactly the same bytes
    # (but for cursor moves that do nothing)
    app = make_fake_app()
    rng = random.Random(17)
    async with app.run_test(size=size) as pilot:
        await wait_until(pilot, lambda: app.connected and app.params, what="connected")
        app.notify("a toast over the plots", timeout=60)
        await pilot.pause()
        screen = app.screen
        compositor = screen._compositor
        assert isinstance(compositor, UpdateCompositor)
        widgets = list(compositor.visible_widgets.items())
        width, height = size
        for _ in range(200):
            regions = set()
            for _ in range(rng.randint(1, 6)):
                if rng.random() < 0.6:  # rows of a widget, as a widget's refresh() makes
                    _, (region, clip) = rng.choice(widgets)
                    area = region.intersection(clip)
                    if not area:
                        continue
                    y = area.y + rng.randrange(area.height)
                    area = Region(area.x, y, area.width, rng.randint(1, area.bottom - y))
                else:  # anywhere
                    x, y = rng.randrange(width), rng.randrange(height)
                    area = Region(x, y, rng.randint(1, width - x), rng.randint(1, height - y))
                regions.add(area)
            sent = []
            for render in (Compositor.render_partial_update,
                           UpdateCompositor.render_partial_update):
                compositor._dirty_regions.update(regions)
                update = render(compositor)
                sent.append(_effect(None if update is None
                                    else update.render_segments(app.console)))
            assert sent[0] == sent[1], sorted(regions)
        # a full update (a screen switch): the same screen, every line
        full = [render(compositor).render_segments(app.console)
                for render in (Compositor.render_full_update, UpdateCompositor.render_full_update)]
        assert full[0] == full[1]
