"""Against the real emulator (in-process, on a real pty, through real pyserial)."""

from __future__ import annotations

import pytest
from lossy import LOSSY_HELLO_ATTEMPTS

import firmware_emulator.server as server_mod
from groundstation.link import Link, LinkState, SerialTransport, open_link
from groundstation.moves import MoveSpec, run_move
from protocol import Capability, MoveState, ResultCode, StatusFlags


def test_handshake_stats_and_params_on_the_emulator() -> None:
    # the emulator as a child process (no GIL shared with the reader): a clean link
    with open_link(None, speedup="max") as link:
        _check_stats_and_params(link)


def _check_stats_and_params(link: Link) -> None:
    info = link.device_info
    assert info is not None and info.capabilities & Capability.LOCKSTEP
    assert link.wait_for(lambda: link.store.telemetry.total > 50, 10.0)
    result = link.param_list().wait(10)
    names = {pv.name for pv in result.param_values}
    assert {"kp", "gyro_enabled", "max_speed"} <= names
    assert link.store.params["kp"].unit == "mm/s/deg"
    assert link.param_set("kp", 6.5).wait(30).param_values[-1].value == 6500
    snap = link.stats.snapshot()
    assert snap["rx"]["crc_errors"] == 0 and snap["rx"]["seq_gaps"] == 0
    assert link.stats.heartbeat_rtt.summary().count > 0
    assert link.stats.command_rtt.summary().count >= 2


def test_straight_move_with_truth_report(emulator_link: Link) -> None:
    report = run_move(emulator_link, MoveSpec("straight", distance_m=2.0, speed_m_s=0.48),
                      calibrate_s=0.5)
    assert report["result"] == "COMPLETED" and report["calibrated_first"]
    assert report["odometry"]["distance_m"] == pytest.approx(2.0, abs=0.02)
    truth = report["truth"]
    assert [m["mark_m"] for m in truth["lateral_deviation"]] == [1.0, 2.0]
    assert abs(truth["final_lateral_m"]) < 0.1
    assert truth["final_along_m"] == pytest.approx(2.0, abs=0.05)


def test_no_gyro_move_restores_the_parameter(emulator_link: Link) -> None:
    link = emulator_link
    report = run_move(link, MoveSpec("turn", angle_deg=90, speed_m_s=0.32), gyro=False)
    assert report["result"] == "COMPLETED" and not report["calibrated_first"]
    assert report["truth"]["actual_turn_deg"] == pytest.approx(90, abs=5)
    assert link.param_get("gyro_enabled").wait(30).param_values[-1].value == 1


@pytest.mark.slow
def test_lossy_emulator_link_never_runs_a_move_twice() -> None:
    # 1 % byte drops both ways (--fault-drop 0.01): about a third of the frames are lost, so
    # commands, ACKs and progress vanish; a turn run twice would show as extra rotation in the
    # ground truth
    faults = server_mod.FaultConfig(drop=0.01, seed=7)
    with server_mod.EmulatorServer(speedup="max", faults=faults) as srv:
        # 11 sends a command: with 4, one of the five commands timed out in about 1 run in 300
        link = Link(SerialTransport(srv.address), handshake_attempts=LOSSY_HELLO_ATTEMPTS,
                    command_options={"max_retries": 10})
        try:
            link.open()
            link.calibrate(0.5).wait(60, check=True)
            assert link.wait_for(lambda: link.store.truth.total > 0, 10.0)
            start = int(link.store.truth.last()["theta_mdeg"])
            for _ in range(4):
                result = link.turn(30.0, 0.32).wait(60)
                assert result.result == ResultCode.COMPLETED
            # a SIM_TRUTH from after the last turn (at rest)
            t_end = link.device_time_ms
            assert link.wait_for(lambda: int(link.store.truth.last()["time_ms"]) > t_end + 100,
                                 10.0)
            turned = (int(link.store.truth.last()["theta_mdeg"]) - start) / 1e3
            assert turned == pytest.approx(120.0, abs=4.0)
            assert link.stats.rx.crc_errors > 0 and link.stats.loss_percent > 10
        finally:
            link.close()


def test_cut_link_is_lost_then_recovers_and_device_failsafes() -> None:
    with server_mod.EmulatorServer(speedup=1) as srv:
        link = Link(SerialTransport(srv.address))
        try:
            link.open()
            # the handshake's DEVICE_INFO carries no clock: the device time is known from the
            # next frame that does, which a loaded machine may deliver after open() returns
            assert link.wait_for(lambda: link.device_time_ms is not None, 5.0)
            assert link.wait_device_time(link.device_time_ms + 200, 5.0)
            srv.link.cut(True)
            assert link.wait_for(lambda: link.state == LinkState.LOST, 3.0)
            # the host's 500 ms and the device's 500 ms start at different frames: keep the link
            # cut until the device has entered failsafe, which it can only report afterwards
            assert srv.wait_for(lambda: srv.device.firmware.failsafe_events >= 1, 3.0)
            srv.link.cut(False)
            assert link.wait_for(lambda: link.state == LinkState.CONNECTED, 3.0)
            # the device saw no host frame for > 500 ms: it entered failsafe, then cleared it
            assert link.wait_for(lambda: link.store.status is not None
                                 and link.store.status.failsafe_events >= 1, 3.0)
            assert link.wait_for(lambda: link.store.state == MoveState.IDLE
                                 and not link.store.flags & StatusFlags.FAILSAFE, 3.0)
            assert link.stop().wait(30).ok
        finally:
            link.close()
