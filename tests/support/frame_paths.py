"""Run protocol tests on both frame paths: the C one (protocol._cframe) and the pure-Python
fallback that runs wherever the C module is not built."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest

from protocol import framing

PATHS = ["c", "python"]


def require_c_path() -> None:
    """Fail (not skip) where the C path should be there: `make test` builds it first."""
    if os.environ.get("GYROBOT_PURE_PYTHON"):
        pytest.skip("GYROBOT_PURE_PYTHON is set: the C frame path is disabled")
    if not framing.C_FRAME_PATH:
        pytest.fail("protocol._cframe is not built: run `python -m protocol.cbuild` "
                    "(make test does)")


def use_path(path: str, namespace: dict[str, Any]) -> Iterator[None]:
    """Rebind FrameEncoder, StreamDecoder and encode_frame in a test module's namespace."""
    if path == "c":
        require_c_path()
        yield
        return
    with pytest.MonkeyPatch.context() as mp:
        for name, value in (("FrameEncoder", framing.PyFrameEncoder),
                            ("StreamDecoder", framing.PyStreamDecoder)):
            if name in namespace:
                mp.setitem(namespace, name, value)
        mp.setattr(framing, "_cframe", None)  # encode_frame's C call
        yield


@pytest.fixture(autouse=True, scope="module", params=PATHS)
def each_path(request: pytest.FixtureRequest) -> Iterator[None]:
    """Run every test of the module that holds this fixture on the C frame path and on the
    pure-Python fallback (the module's own FrameEncoder and StreamDecoder are rebound)."""
    yield from use_path(request.param, vars(request.module))
