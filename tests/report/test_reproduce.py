"""`groundstation reproduce --quick`: every experiment through the real stack (pty emulator).

One reduced reproduction (one seed, short distances, two angles, small sweeps) runs once per
module; the tests check the files and their structure, not the physics (the emulator's own
tests do that), plus the pure pieces (UMBmark geometry, TELEMETRY statistics, parameter sources).
"""

from __future__ import annotations

import csv
import importlib.util
import math
import re
from pathlib import Path

import numpy as np
import pytest

from groundstation.cli.main import main
from groundstation.experiments import EXPERIMENTS, umbmark
from groundstation.experiments.control import control_stats
from groundstation.experiments.plan import Options
from groundstation.experiments.runner import plan_all
from groundstation.report.sources import hardware_sources
from groundstation.store import Ring
from protocol import StatusFlags, Telemetry

HAS_MPL = importlib.util.find_spec("matplotlib") is not None
# The one reduced reproduction is the suite's longest setup; on a shared 2-core machine it can
# pass the suite-wide 300 s safety net. One xdist group: the tests that read it run on one
# worker, so the module fixture runs once, not once per worker (`--dist loadgroup`).
pytestmark = [pytest.mark.timeout(600), pytest.mark.xdist_group("reproduce")]
SECTIONS = ("## Results at a glance", "## 1. How the runs were made",
            "## 2. The emulator's error model", "## 3. What issue 15 changed",
            "## 4. Straight runs", "## 4a. The deviation against the calibration time",
            "## 5. Fixed-angle turns", "## 5a. A warming board", "## 5b. The turn feed-forward",
            "## 6. Polygons",
            "## 7. What the dead zone buys", "## 8. UMBmark", "## 8a. The gyro's noise",
            "## 8b. The heading loop",
            "## 9. Reproducibility")
FIGURES = ("fig7_straight_encoders.png", "fig8_straight_gyro.png", "fig_calibration_time.png",
           "fig_turns.png", "fig_polygon_tracks.png", "fig_polygon_gaps.png", "fig_sweep.png",
           "fig_umbmark.png", "fig_allan.png", "fig_loop.png")


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("reports")
    # three sessions at a time on two cores: a session is a host and an emulator in lockstep,
    # which leave each other idle at every hand-over (same CPU time, ~25 % less wall time)
    assert main(["reproduce", "--out", str(d), "--quick", "--jobs", "3", "--quiet"]) == 0
    return d


@pytest.fixture(scope="module")
def rows(out: Path) -> list[dict[str, str]]:
    with (out / "runs.csv").open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_the_csv_has_one_completed_row_per_planned_run(rows: list[dict[str, str]]) -> None:
    planned = sum(len(job.tasks) for job in plan_all(Options(quick=True)))
    assert len(rows) == planned
    assert {r["experiment"] for r in rows} == {e.NAME for e in EXPERIMENTS}
    assert all(r["result"] == "COMPLETED" for r in rows)
    assert {r["gyro"] for r in rows} == {"0", "1"}
    for r in rows:
        assert r["seed"] == "0" and r["job"] and r["label"]
        assert float(r["device_s"]) > 0


@pytest.mark.slow
def test_each_experiment_measured_what_it_is_about(rows: list[dict[str, str]]) -> None:
    by = {e.NAME: [r for r in rows if r["experiment"] == e.NAME] for e in EXPERIMENTS}
    for r in by["straight"]:  # quick: 2 m, a mark at every metre, incl. the last
        assert r["lat_1m_mm"] != "" and r["lat_2m_mm"] != ""
    scale = [r for r in rows if r.get("gyro_scale_ppm")]
    # the turns' gyro job calibrates the unit's scale (2 turns, truth answering); in the full
    # version every gyro job that turns does (the quick one leaves it to turns)
    assert {r["experiment"] for r in scale} == {"turns"}
    assert all(800_000 <= int(r["gyro_scale_ppm"]) <= 1_250_000 for r in scale)
    turns_ = [r for r in by["turns"] if not r.get("gyro_scale_ppm")]
    assert {r["angle_deg"] for r in turns_} == {"90", "360"}
    assert {r["tag_phase"] for r in turns_} == {"uncalibrated", "calibrated", "encoders"}
    assert {r.get("tag_wheelbase_ratio") for r in turns_} == {"", "1.0"}
    assert all(r["turn_error_deg"] != "" for r in turns_)
    assert {r["tag_calibrate_s"] for r in by["caltime"]} == {"1.0", "2.0"}
    assert {r["param_gyro_tc"] for r in by["thermal"]} == {"0", "10000"}
    lead = [r for r in by["turnlead"] if not r.get("gyro_scale_ppm")]
    assert {(r["tag_motor_tau_ms"], r["param_turn_lead"]) for r in lead} == {
        ("30", "34"), ("30", "64"), ("90", "64"), ("90", "94")}
    assert all(r["turn_error_deg"] != "" for r in lead)
    assert all(r["closure_gap_mm"] != "" for r in by["polygons"] if not r.get("gyro_scale_ppm"))
    assert {(r["sides"], r["closure"]) for r in by["polygons"]
            if not r.get("gyro_scale_ppm")} == {
        ("3", "1"), ("3", "0"), ("4", "1"), ("4", "0")}
    sweep = by["sweep"]
    assert {r["param_dead_zone"] for r in sweep} >= {"0", "50", "500"}
    for r in sweep:  # the chatter statistics come from every TELEMETRY frame of the run
        assert float(r["ctl_telemetry_rows"]) == float(r["ctl_telemetry_expected"]) > 0
        assert float(r["ctl_du_reversals_per_m"]) >= 0
    no_dz, big_dz = (next(r for r in sweep if r["param_dead_zone"] == v and r["param_kp"]
                          == "18000" and r["param_ti"] == "2000") for v in ("0", "500"))
    assert float(big_dz["ctl_dead_zone_fraction"]) > float(no_dz["ctl_dead_zone_fraction"])
    assert {r["clockwise"] for r in by["umbmark"] if not r.get("gyro_scale_ppm")} == {"0", "1"}
    assert all(r["umb_eps_x_mm"] != "" for r in by["umbmark"] if not r.get("gyro_scale_ppm"))


@pytest.mark.slow
def test_the_report_has_every_section_and_its_figures(out: Path) -> None:
    text = (out / "paper.md").read_text(encoding="utf-8")
    # the loop identified on the emulator: a finite crossover and phase margin (the reduced
    # version measures at 3 and 8 rad/s, on either side of it)
    ident = re.search(r"identified here: crossover ([0-9.]+) rad/s,\s+phase margin ([0-9-]+) deg",
                      text)
    assert ident is not None, "8b names no crossover"
    assert 3.0 < float(ident.group(1)) < 8.0 and 30 < float(ident.group(2)) < 120
    for heading in SECTIONS:
        assert heading in text, heading
    assert "55 mm at 10 m (0.6 %)" in text  # the paper's claim, quoted next to the result
    assert "| determinism |" in text and "| identical | reproduced |" in text
    assert "`wheelbase_ratio`" in text and "Borenstein" in text  # generated parameter table
    assert "Quick mode" in text
    if HAS_MPL:
        for name in FIGURES:
            assert f"]({name})" in text
            assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    else:  # pragma: no cover - the test extra installs matplotlib
        assert "figure not drawn" in text


def test_umbmark_fit_recovers_the_corner_and_side_errors() -> None:
    alpha, beta, side = 0.9, 0.6, 4.0
    cw = tuple(v * 1e3 for v in umbmark.square_end(alpha, beta, side, True))
    ccw = tuple(v * 1e3 for v in umbmark.square_end(alpha, beta, side, False))
    a, b = umbmark.fit_alpha_beta(cw, ccw, side)
    assert a == pytest.approx(alpha, abs=1e-6) and b == pytest.approx(beta, abs=1e-6)
    e_b, e_d = umbmark.implied_errors(a, b, side, 0.4)
    assert e_b == pytest.approx(90 / 89.1)
    assert e_d > 1.0  # a left-curving side: the right wheel is the larger
    assert umbmark.square_end(0.0, 0.0, side, True) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_control_stats_count_changes_and_reversals() -> None:
    ring = Ring.for_message(Telemetry.DEF, 16)
    du = [0, 10, 10, 20, 15, 15, 25, 25]  # steps +10 0 +10 -5 0 +10 0: 4 changes, 2 reversals
    for k, v in enumerate(du):
        flags = int(StatusFlags.IN_DEAD_ZONE) if v == du[k - 1] else 0
        ring.append((0.0, k / 100, k * 10, 0, 0, 0, 0, 0, 0, 100 * k, v, 0, 0, 0, 2, flags))
    stats = control_stats(ring.latest(), 2.0)
    assert stats["du_changes"] == 4 and stats["du_reversals"] == 2
    assert stats["du_reversals_per_m"] == 1.0
    assert stats["telemetry_rows"] == stats["telemetry_expected"] == 8
    assert stats["dead_zone_fraction"] == pytest.approx(3 / 8)
    rms = math.sqrt(np.mean(np.square([10, 0, 10, -5, 0, 10, 0]))) / 1e3
    assert stats["du_step_rms_mm_s"] == pytest.approx(rms)


def test_every_hardware_default_has_a_documented_source() -> None:
    sources = hardware_sources()
    assert sources and all(s.source != "—" for s in sources)
    wb = next(s for s in sources if s.field == "wheelbase_ratio")
    assert wb.value == 1.01 and "Borenstein" in wb.source and "effective" in wb.source
