"""Small Markdown helpers: tables, numbers, verdicts."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]], align: str | None = None
          ) -> str:
    """A GitHub-flavoured Markdown table; ``align`` is one of l/r/c per column."""
    def cell(v: Any) -> str:
        return str(v).replace("|", "\\|").replace("\n", " ")
    spec = align or "l" + "r" * (len(headers) - 1)
    rule = {"l": "---", "r": "---:", "c": ":---:"}
    lines = ["| " + " | ".join(cell(h) for h in headers) + " |",
             "|" + "|".join(rule[a] for a in spec) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def num(v: float, digits: int = 1, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{v:.{digits}f}" + (f" {unit}" if unit else "")


def image(path: str | None, alt: str) -> str:
    return f"![{alt}]({path})" if path else f"*(figure not drawn: {alt}; matplotlib missing)*"


@dataclass(frozen=True)
class Claim:
    """One of the paper's statements next to what this reproduction measured."""

    topic: str
    paper: str
    ours: str
    holds: bool | str | None
    """True/"reproduced", False; "better"/"worse" (than the paper, the CI excludes its figure);
    "partly" (the text says which part); None: not comparable (e.g. one run, no CI)."""

    @property
    def verdict(self) -> str:
        named = {"partly": "partly", "reproduced": "reproduced",
                 "better": "better than the paper", "worse": "**worse than the paper**"}
        if isinstance(self.holds, str):
            return named[self.holds]
        return {True: "reproduced", False: "**not reproduced**", None: "n/a"}[self.holds]
