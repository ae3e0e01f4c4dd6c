"""The C protocol library against every entry of protocol/vectors.json (the C vector test)."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from protocol import cgen, vectors


def test_c_library_passes_every_vector(host_build: Path) -> None:
    proc = subprocess.run([str(host_build / "vector_test")], capture_output=True, text=True,
                          timeout=60, check=False)
    failures = [line for line in proc.stdout.splitlines() if line.startswith("FAIL")]
    assert failures == [], "\n".join(failures)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    count = len(json.loads(vectors.VECTORS_PATH.read_text(encoding="utf-8"))["vectors"])
    assert re.search(rf"^{count} vectors, 0 failures$", proc.stdout, re.M), proc.stdout


def test_generated_c_is_not_stale() -> None:
    assert cgen.stale() == [], "run `make generate`"


def test_stale_c_is_reported(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A hand edit of a generated file is caught by `python -m protocol check`."""
    files = cgen.render_all()
    fake = {tmp_path / p.name: text for p, text in files.items()}
    for path, text in fake.items():
        path.write_text(text, encoding="utf-8")
    edited = tmp_path / "gp_messages.h"
    edited.write_text(edited.read_text(encoding="utf-8").replace("0x30u", "0x31u"),
                      encoding="utf-8")
    monkeypatch.setattr(cgen, "render_all", lambda: fake)
    monkeypatch.setattr(cgen, "ROOT", tmp_path)
    assert cgen.stale() == ["gp_messages.h is stale: run `make generate`"]
