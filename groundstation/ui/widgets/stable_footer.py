"""Textual's Footer, rebuilt only when the bindings it shows have changed.

The stock Footer recomposes, creating and styling a widget per key, on every bindings update:
each screen switch and each focus change, even when the keys shown are the same. Profiled on a
screen switch at 160x48 with 100 Hz telemetry, that rebuild was the largest single cost.
"""

from __future__ import annotations

from textual.screen import Screen
from textual.widgets import Footer


def shown_bindings(screen: Screen) -> tuple[tuple[object, ...], ...]:
    """What a footer on ``screen`` would show: each key's binding, state and tooltip."""
    return tuple(
        (key, binding.action, binding.description, binding.key_display, binding.group,
         enabled, tooltip)
        for key, (_, binding, enabled, tooltip) in screen.active_bindings.items()
        if binding.show or key == screen.app.COMMAND_PALETTE_BINDING
    )


class StableFooter(Footer):
    """A Footer that skips recomposing when nothing it shows has changed."""

    _shown: tuple[tuple[object, ...], ...] | None = None

    def bindings_changed(self, screen: Screen) -> None:
        # Leaving a screen (another mode's) updates its bindings too, to a set without the
        # screen's own keys, and coming back restores them: two rebuilds per switch for
        # nothing. A screen out of sight keeps its footer; on its return the bindings are
        # compared again. (Under a modal it is still in sight and updates as usual.)
        if screen not in screen.app.screen_stack:
            return
        # recompose exactly when the stock footer would, and only if what it shows changed;
        # _shown is set only just before the stock footer's first build, so a match means
        # that build happened (no need for Footer's private _bindings_ready)
        if screen.app.app_focus and self.is_attached and screen is self.screen:
            shown = shown_bindings(screen)
            if shown == self._shown:
                return
            self._shown = shown
        super().bindings_changed(screen)
