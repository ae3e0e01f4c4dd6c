"""What the UI and its tests take from Textual beyond its documented API, each checked here
on a minimal app so that a Textual release that changes it fails here, by name, first."""

from __future__ import annotations

from importlib.metadata import version

from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.widgets import Static
from ui_support import screen_text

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
