"""The ground station's command line does not load the emulator's physics (issue 16).

Each check runs in a fresh interpreter: this process has long since imported everything.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from gs_helpers import REPO, subprocess_env

_PROBE = """
import json, sys
{code}
print(json.dumps(sorted(m for m in sys.modules if m.startswith({prefixes!r}))))
"""


def _loaded(code: str, *prefixes: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", _PROBE.format(code=code, prefixes=prefixes)],
                         capture_output=True, text=True, timeout=60, check=True, cwd=REPO,
                         env=subprocess_env())
    return json.loads(out.stdout)


def test_cli_import_and_parser_load_no_physics_and_no_report() -> None:
    code = ("from groundstation.cli.main import build_parser\n"
            "build_parser().parse_args(['info', 'x.mcap'])")
    assert _loaded(code, "firmware_emulator.hardware", "groundstation.report",
                   "groundstation.experiments") == []


@pytest.mark.slow
def test_report_import_loads_no_physics_until_it_renders() -> None:
    assert _loaded("import groundstation.report", "firmware_emulator.hardware") == []
    after = _loaded("from groundstation.report.sources import hardware_sources\n"
                    "hardware_sources()", "firmware_emulator.hardware")
    assert "firmware_emulator.hardware.robot" in after


def test_the_probe_sees_an_import() -> None:
    """Guards the two tests above against a probe that could never see anything."""
    assert "firmware_emulator.hardware" in _loaded("import firmware_emulator.hardware",
                                                   "firmware_emulator.hardware")
