"""Deterministic recordings for the replay tests: a synthetic session written by the Recorder,
with a reboot in the middle, events and a command, and the frames as the link delivered them."""

from __future__ import annotations

import random
from pathlib import Path

import protocol as p
from groundstation.recording import Recorder

T0_NS = 1_765_000_000_000_000_000  # a fixed host clock origin, ns
REBOOT_AT = 300  # telemetry samples before the reboot


def session_frames(seed: int = 3, samples: int = 600) -> list[tuple[str, p.Frame, bytes, int]]:
    """(direction, frame, wire, host t_ns) in arrival order. The device runs 10 ms a sample
    from 5 s on its clock, reboots after ``REBOOT_AT`` samples (its clock restarts at 40 ms,
    a BOOT event first) and goes on; a straight command is sent and acknowledged before."""
    rng = random.Random(seed)
    dev, host = p.FrameEncoder(), p.FrameEncoder()
    wires: list[tuple[str, bytes, int]] = []
    dev_ms, host_ms = 5_000, 0
    for k in range(samples):
        if k == REBOOT_AT:
            dev_ms = 40
            host_ms += 1_500  # the reboot took 1.5 s of host time
            wires.append(("rx", dev.encode(p.Event(dev_ms, p.Severity.INFO, p.EventCode.BOOT, 0,
                                                   "boot")), host_ms))
        if k == 50:
            wires.append(("tx", host.encode(p.CmdStraight(7, 1000, 300)), host_ms))
            wires.append(("rx", dev.encode(p.Ack(7, p.CmdStraight.MSG_ID, p.ResultCode.ACCEPTED,
                                                 0, 0, 0, dev_ms)), host_ms + 1))
        tel = p.Telemetry(dev_ms, rng.randrange(-90_000, 90_000), rng.randrange(-500, 500),
                          300, 300, rng.randrange(250, 350), rng.randrange(250, 350), 0, 0,
                          3 * k, -k, rng.randrange(-1000, 1000), 2, 0)
        wires.append(("rx", dev.encode(tel), host_ms))
        if k % 2 == 0:
            wires.append(("rx", dev.encode(p.SimTruth(dev_ms, 3_000 * k, -1_000 * k, 0, 0, 0,
                                                      300, 300)), host_ms + 1))
        dev_ms += 10
        host_ms += 10
    out: list[tuple[str, p.Frame, bytes, int]] = []
    decoders = {"rx": p.StreamDecoder(), "tx": p.StreamDecoder()}
    for direction, wire, t_ms in wires:
        for item in decoders[direction].feed(wire):
            assert isinstance(item, p.Frame)
            out.append((direction, item, wire, T0_NS + t_ms * 1_000_000))
    return out


def write_session(path: Path, seed: int = 3, samples: int = 600) -> list[
        tuple[str, p.Frame, bytes, int]]:
    """Record :func:`session_frames` with the Recorder's defaults; returns the frames."""
    frames = session_frames(seed, samples)
    rec = Recorder(path)
    for direction, frame, wire, t_ns in frames:
        if direction == "rx":
            rec.on_frame(frame, t_ns)
        else:
            rec.on_tx(frame.msg, wire, frame.flags, t_ns)
    rec.close()
    return frames
