"""Run the conformance checks against a transport and collect a result per check."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass

from groundstation.conformance.checks import (
    CHECKS,
    Check,
    CheckFailed,
    CheckSkipped,
    Context,
    settle,
)
from groundstation.conformance.dut import DeviceUnderTest
from groundstation.link.transport import Transport

#: Checks that need the earlier ones' findings (device info, parameters) run regardless of -k.
PREREQUISITES = ("handshake", "param-list")


@dataclass(frozen=True)
class CheckResult:
    name: str
    spec: str
    status: str  # "pass", "fail", "skip"
    detail: str
    seconds: float

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def run_suite(transport: Transport, *, only: Iterable[str] | None = None,
              timeout: float = 1.0, move_timeout: float = 20.0,
              on_result: Callable[[CheckResult], None] | None = None) -> list[CheckResult]:
    """Run the checks (all, or ``only`` those named) in order; never raises for a device fault."""
    wanted = set(only) if only else None
    if wanted is not None and any(c.moves for c in CHECKS if c.name in wanted):
        wanted.add("calibrate")  # a gyro move is refused NOT_CALIBRATED before it
    results: list[CheckResult] = []
    with DeviceUnderTest(transport) as dut:
        ctx = Context(dut, timeout, move_timeout)
        for chk in CHECKS:
            if wanted is not None and chk.name not in wanted and chk.name not in PREREQUISITES:
                continue
            result = _run_one(chk, ctx)
            results.append(result)
            if on_result is not None:
                on_result(result)
            if chk.name == "handshake" and result.status != "pass":
                break  # nothing else can be judged without a session
    return results


def _run_one(chk: Check, ctx: Context) -> CheckResult:
    t0 = time.monotonic()
    try:
        if chk.name not in PREREQUISITES and not chk.fresh:
            settle(ctx)
        detail = chk.run(ctx) or ""
        status = "pass"
    except CheckFailed as exc:
        status, detail = "fail", str(exc)
    except CheckSkipped as exc:
        status, detail = "skip", str(exc)
    except Exception as exc:  # any error of one check is its failure; the next checks still run
        status, detail = "fail", f"{type(exc).__name__}: {exc}"
    return CheckResult(chk.name, chk.spec, status, detail, time.monotonic() - t0)


def render_table(results: list[CheckResult]) -> str:
    """The pass/fail table the CLI prints."""
    width = max((len(r.name) for r in results), default=5)
    lines = [f"{'check':<{width}}  result  spec       detail", "-" * (width + 40)]
    for r in results:
        lines.append(f"{r.name:<{width}}  {r.status.upper():<6}  {r.spec:<9}  {r.detail}")
    passed = sum(r.status == "pass" for r in results)
    failed = sum(r.status == "fail" for r in results)
    skipped = sum(r.status == "skip" for r in results)
    lines.append(f"{passed} passed, {failed} failed, {skipped} skipped")
    return "\n".join(lines)
