"""Protocol 1.0 and 1.1 peers interoperate (SPEC §5, issue 14), over real ptys.

The 1.0 side is the real 1.0 code: the tree of the last commit before 1.1, taken from git
history into a temporary directory and run in child processes (its ground station CLI, its
emulator). A 1.0 device derived from today's table (EmulatorConfig(protocol_minor=0)) is
exercised in-process as well, so the rules hold without git history too.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
import tarfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.runtime import EmulatorServer
from groundstation.link import Link, SerialTransport
from groundstation.moves import get_param
from protocol import PARAMS, Ack, MoveResult

ROOT = Path(__file__).resolve().parents[2]
PROTOCOL_1_0_COMMIT = "8dbce7c5945038693e1d157e152155678c651150"
HASH_1_0 = 0xC9AF5884
MOVE = ["run", "straight", "--distance", "0.3", "--speed", "0.3"]


@pytest.fixture(scope="module")
def tree_1_0(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The protocol 1.0 code base, as committed."""
    try:
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", PROTOCOL_1_0_COMMIT, "protocol",
                              "groundstation", "firmware_emulator"], capture_output=True,
                             check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"protocol 1.0 is not in this clone's git history: {exc}")
    out = tmp_path_factory.mktemp("protocol-1.0")
    with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
        tf.extractall(out, filter="data")
    return out


def _env_1_0(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)  # ahead of the editable install of today's code (and the
    # children run in ``tree``: ``python -c`` puts the working directory first on sys.path)
    return env


def _old(tree: Path, *code: str) -> list[str]:
    return [sys.executable, "-c", "; ".join(code)]


def test_the_1_0_tree_really_is_1_0(tree_1_0: Path) -> None:
    out = subprocess.run(_old(tree_1_0, "import protocol", "print(protocol.PROTOCOL_MINOR, "
                              "hex(protocol.SCHEMA_HASH), protocol.__file__)"),
                         env=_env_1_0(tree_1_0), cwd=tree_1_0, capture_output=True,
                         text=True, timeout=60, check=True).stdout.split()
    assert out[:2] == ["0", hex(HASH_1_0)] and out[2].startswith(str(tree_1_0))


def _old_cli(tree: Path, port: str, args: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        _old(tree, "import sys", "from groundstation.cli.main import main",
             f"sys.exit(main(['--port', {port!r}, *{args!r}]))"),
        env=_env_1_0(tree), cwd=tree, capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.slow
def test_a_1_0_ground_station_drives_a_1_1_device(tree_1_0: Path) -> None:
    with EmulatorServer(speedup="max") as server:
        assert server.address is not None
        listed = _old_cli(tree_1_0, server.address, ["params", "list"])
        proc = _old_cli(tree_1_0, server.address, MOVE)
    # PARAM_LIST's new ACCEPTED and the longer ACK are nothing a 1.0 host trips over
    assert listed.returncode == 0, listed.stderr[-2000:]
    assert "dead_zone" in listed.stdout and "turn_tolerance" in listed.stdout
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert ": COMPLETED" in proc.stdout and "odometry:" in proc.stdout


@pytest.fixture
def device_1_0(tree_1_0: Path) -> Iterator[str]:
    """The real 1.0 emulator in a child process; yields its pty."""
    proc = subprocess.Popen(_old(tree_1_0, "import sys", "from firmware_emulator.cli import main",
                                 "sys.exit(main(['--speedup', 'max', '-q']))"),
                            env=_env_1_0(tree_1_0), cwd=tree_1_0, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        yield proc.stdout.readline().strip()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.slow
def test_a_1_1_ground_station_drives_a_1_0_device(device_1_0: str) -> None:
    cli = [sys.executable, "-m", "groundstation.cli.main", "--port", device_1_0]
    listed = subprocess.run([*cli, "params", "list"], capture_output=True, text=True,
                            timeout=120, check=False)
    assert listed.returncode == 0, listed.stderr[-2000:]
    assert "dead_zone" in listed.stdout and "turn_tolerance" in listed.stdout
    proc = subprocess.run([*cli, *MOVE], capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert ": COMPLETED" in proc.stdout and "odometry:" in proc.stdout


def test_a_1_1_link_reads_a_1_0_device_and_says_which_table() -> None:
    """Against a 1.0 device derived from today's table: warned, not refused; the 1.0 ACK
    sequence (no ACCEPTED for PARAM_LIST, ACK.time_ms 0) handled."""
    config = EmulatorConfig(protocol_minor=0, params={"gyro_enabled": 0})
    with EmulatorServer(config, speedup="max") as server:
        assert server.address is not None
        with Link(SerialTransport(server.address)) as link:
            assert link.device_info is not None and link.device_info.proto_minor == 0
            assert link.device_info.schema_hash == HASH_1_0
            assert any("protocol 1.0" in w and "part of ours" in w for w in link.warnings)
            listed = link.param_list().wait(10)
            assert listed.ok and len(listed.param_values) == len(PARAMS)
            assert not link.commands.has_pending
            assert get_param(link, "dead_zone").value == 50
            handle = link.straight(0.2, 0.3)
            result = handle.wait(30)
            assert result.ok and isinstance(result.move_result, MoveResult)
            assert all(isinstance(a, Ack) and a.time_ms == 0 for a in handle.acks)
            assert link.stats.reboots == 0  # ACK.time_ms 0 is no device clock
