"""The report's figures (matplotlib, Agg backend), one function per figure.

matplotlib is optional (the ``report`` extra): :func:`available` says whether figures can be
drawn; every function takes a summary from :mod:`groundstation.experiments` and a path.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from typing import Any

from groundstation.experiments import caltime, polygons, straight, sweep, turns, umbmark

DPI = 110
_GYRO_COLOURS = {True: "tab:blue", False: "tab:red"}
_LABEL = {True: "gyro", False: "encoders only"}


def available() -> bool:
    return importlib.util.find_spec("matplotlib") is not None


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    _plt().close(fig)
    return path


def straight_deviation(summary: straight.Summary, gyro: bool, path: Path) -> Path:
    """Fig. 7 (encoders only) / Fig. 8 (gyro) analogue: mean |lateral| at each mark."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for c in summary.curves:
        if c.gyro != gyro or not c.marks_m:
            continue
        ax.errorbar([0.0, *c.marks_m], [0.0, *(s.mean for s in c.abs_mm)],
                    yerr=[0.0, *(s.std for s in c.abs_mm)], marker="o", ms=4, capsize=3,
                    label=f"{c.speed_m_s:g} m/s")
    ax.set_xlabel("distance along the line (m)")
    ax.set_ylabel("|lateral deviation| (mm)")
    n = max((c.abs_mm[-1].n for c in summary.curves if c.abs_mm), default=0)
    which = "with the gyro (Fig. 8 analogue)" if gyro else "encoders only (Fig. 7 analogue)"
    ax.set_title(f"Straight runs, {which}, mean ± std of {n} runs")
    ax.grid(alpha=0.3)
    ax.legend(title="speed")
    return _save(fig, path)


def turn_errors(summary: turns.Summary, path: Path, predicted: dict[bool, float]) -> Path:
    """Actual minus commanded turn angle against the commanded angle: the gyro as it comes
    (uncalibrated scale), after the scale calibration, and the encoders; ``predicted`` maps
    True (calibrated gyro) / False (encoders) to a relative error drawn as a line."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    colours = {"uncalibrated": "tab:gray", "calibrated": "tab:blue", "encoders": "tab:red"}
    labels = {"uncalibrated": "gyro, scale uncalibrated", "calibrated": "gyro, scale calibrated",
              "encoders": "encoders only"}
    for phase in turns.PHASES:
        rows = sorted((r for (a, p), r in summary.phases.items() if p == phase and r.error_deg.n),
                      key=lambda r: r.angle_deg)
        xs = [r.angle_deg for r in rows]
        ax.errorbar(xs, [r.error_deg.mean for r in rows], yerr=[r.error_deg.std for r in rows],
                    marker="o", ms=4, capsize=3, color=colours[phase], label=labels[phase])
        key = {"calibrated": True, "encoders": False}.get(phase)
        if xs and key in predicted:
            ax.plot([0, max(xs)], [0, predicted[key] * max(xs)], ls=":", color=colours[phase],
                    label=f"{labels[phase]}: model {predicted[key]:+.2%}")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("commanded turn (deg)")
    ax.set_ylabel("actual - commanded (deg)")
    ax.set_title("Fixed-angle turns at 0.32 m/s (true angle from SIM_TRUTH), mean ± std")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def calibration_time(summary: caltime.Summary, path: Path, model_mm: dict[float, float],
                     paper_mm: float, default_s: float) -> Path:
    """|deviation| at the end against the calibration time, mean and 95 % CI, the model's
    expectation and the paper's figure."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    pts = [p for p in summary.points if p.final_abs_mm.n]
    xs = [p.calibrate_s for p in pts]
    ys = [p.final_abs_mm.mean for p in pts]
    hw = [p.final_abs_mm.half_width if p.final_abs_mm.n > 1 else 0.0 for p in pts]
    ax.errorbar(xs, ys, yerr=hw, marker="o", capsize=3, label="measured, mean and 95 % CI")
    if model_mm:
        ts = sorted(model_mm)
        ax.plot(ts, [model_mm[t] for t in ts], ls=":", label="model E|y|")
    ax.axhline(paper_mm, color="tab:green", lw=1, label=f"paper ({paper_mm:g} mm)")
    ax.axvline(default_s, color="0.5", lw=0.8, ls="--", label=f"default ({default_s:g} s)")
    ax.set_xscale("log")
    ax.set_xlabel("calibration time at rest (s)")
    ax.set_ylabel(f"|lateral deviation| at {summary.distance_m:g} m (mm)")
    ax.set_title("Straight run at 0.48 m/s against the calibration time")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


def allan(taus_s: Any, adev_dps: Any, white_dps: Any, path: Path, title: str) -> Path:
    """Allan deviation of the firmware's rate at rest against the white-noise line."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.loglog(taus_s, adev_dps, marker=".", label="emulated gyro (firmware's 10 ms rates)")
    ax.loglog(taus_s, white_dps, ls=":", label="datasheet density N / sqrt(2 tau)")
    ax.set_xlabel("averaging time tau (s)")
    ax.set_ylabel("Allan deviation (deg/s)")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _ideal(sides: int, side_m: float) -> tuple[list[float], list[float]]:
    xs, ys, x, y, th = [0.0], [0.0], 0.0, 0.0, 0.0
    for _ in range(sides):
        x += side_m * math.cos(th)
        y += side_m * math.sin(th)
        xs.append(x)
        ys.append(y)
        th += 2 * math.pi / sides
    return xs, ys


def polygon_tracks(summary: polygons.Summary, path: Path) -> Path:
    """True tracks of every run (ccw above the start line, cw below) for the gyro and the
    encoders, and a third panel per shape with every run's end point near the start."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(12.0, 8.6),
                             gridspec_kw={"width_ratios": (1.0, 1.0, 1.1)})
    for i, (n, shape) in enumerate(polygons.SHAPES.items()):
        ix, iy = _ideal(n, summary.side_m)
        zoom = axes[i][2]
        for j, gyro in enumerate((True, False)):
            ax = axes[i][j]
            ax.plot(ix, iy, color="0.6", ls=":", lw=1)
            ax.plot(ix, [-y for y in iy], color="0.6", ls=":", lw=1)
            for closure, style in ((True, "-"), (False, "--")):
                v = summary.variant(n, gyro, closure)
                colour = "tab:green" if closure else "tab:orange"
                for k, track in enumerate(v.tracks):
                    ax.plot([p[0] for p in track], [p[1] for p in track], ls=style, lw=0.8,
                            color=colour, label=(("eq. 17 closure" if closure else "plain")
                                                 if k == 0 else None))
                    ex, ey = track[-1]
                    zoom.plot([ex * 1e3], [ey * 1e3], "o" if closure else "s", ms=5,
                              color=_GYRO_COLOURS[gyro], mfc=_GYRO_COLOURS[gyro] if closure
                              else "none", alpha=0.8,
                              label=(f"{_LABEL[gyro]}, {'closure' if closure else 'plain'}"
                                     if k == 0 else None))
            ax.plot([0], [0], "k+", ms=8)
            ax.set_aspect("equal")
            ax.set_title(f"{shape}, {_LABEL[gyro]}")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="center")
        zoom.plot([0], [0], "k+", ms=12)
        zoom.set_aspect("equal", adjustable="datalim")
        zoom.set_title(f"{shape}: end points (mm from the start)")
        zoom.set_xlabel("x (mm)")
        zoom.set_ylabel("y (mm)")
        zoom.grid(alpha=0.3)
        zoom.legend(fontsize=7)
    fig.suptitle(f"Polygons of {summary.side_m:g} m sides at 0.32 m/s, both ways round "
                 "(ccw above the start line, cw below): true tracks of all runs")
    return _save(fig, path)


def polygon_gaps(summary: polygons.Summary, path: Path) -> Path:
    """Closure gaps (position and |heading|), mean ± std, for the eight variants."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 3.8))
    labels, pos, head, pos_e, head_e, colours = [], [], [], [], [], []
    for v in summary.variants:
        labels.append(f"{v.shape[:3]} {'gyro' if v.gyro else 'enc'}\n"
                      f"{'closure' if v.closure else 'plain'}")
        pos.append(v.gap_mm.mean)
        pos_e.append(v.gap_mm.std)
        head.append(v.abs_heading_deg.mean)
        head_e.append(v.abs_heading_deg.std)
        colours.append("tab:green" if v.closure else "tab:orange")
    xs = range(len(labels))
    a1.bar(xs, pos, yerr=pos_e, color=colours, capsize=3)
    a2.bar(xs, head, yerr=head_e, color=colours, capsize=3)
    a1.set_ylabel("closure gap (mm)")
    a2.set_ylabel("|heading error| after 360 deg (deg)")
    for ax in (a1, a2):
        ax.set_xticks(list(xs))
        ax.set_xticklabels(labels, fontsize=7)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Polygon closure, both directions (green: eq. 17 closure, orange: plain turns)")
    return _save(fig, path)


def sweep_tradeoff(summary: sweep.Summary, path: Path) -> Path:
    """Chatter (correction reversals per metre) and sluggishness (the loop's RMS heading error)
    against each swept parameter."""
    plt = _plt()
    names = [n for n in sweep.VARIABLES if summary.series(n)]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.9), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        pts = summary.series(name)
        xs = [p.value for p in pts]
        rev = [p.metrics["du_reversals_per_m"] for p in pts]
        ax.errorbar(xs, [s.mean for s in rev], yerr=[s.std for s in rev], marker="o",
                    color="tab:purple", capsize=3, label="reversals of du per m")
        chg = [p.metrics["du_changes_per_m"] for p in pts]
        ax.errorbar(xs, [s.mean for s in chg], yerr=[s.std for s in chg], marker="s", ms=3,
                    color="tab:purple", ls=":", capsize=2, alpha=0.6, label="changes of du per m")
        ax.set_ylabel("chatter (per m)", color="tab:purple")
        twin = ax.twinx()
        err = [p.metrics["heading_error_rms_deg"] for p in pts]
        twin.errorbar(xs, [s.mean for s in err], yerr=[s.std for s in err], marker="^",
                      color="tab:brown", capsize=3, label="RMS heading error e(k)")
        twin.set_ylabel("RMS heading error e(k) (deg)", color="tab:brown")
        unit = sweep.UNITS[name][0]
        ax.set_xlabel(f"{name} ({unit})")
        ax.set_xscale("symlog", linthresh=max(min((x for x in xs if x > 0), default=1.0), 1e-9))
        default = sweep.defaults()[name] * sweep.UNITS[name][1]
        ax.axvline(default, color="0.6", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = twin.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper center")
    fig.suptitle("What the dead zone (and the gains) buy: chatter against a sluggish heading "
                 "(dashed line: default)")
    return _save(fig, path)


def umbmark_errors(summary: umbmark.Summary, path: Path) -> Path:
    """End-position errors of every run (true - odometry), cw and ccw, with the centres of
    gravity; one panel per gyro setting (their scales differ)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 4.4))
    for ax, gyro in zip(axes, (True, False), strict=True):
        res = summary.result(gyro)
        for cl, colour in ((res.cw, "tab:blue"), (res.ccw, "tab:red")):
            if not cl.points_mm:
                continue
            ax.scatter([p[0] for p in cl.points_mm], [p[1] for p in cl.points_mm], s=18,
                       color=colour, alpha=0.7, label=f"{cl.direction} runs")
            ax.scatter([cl.x_cg_mm], [cl.y_cg_mm], marker="X", s=90, color=colour,
                       edgecolor="k", label=f"c.g. {cl.direction}: r = {cl.r_cg_mm:.0f} mm")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.axvline(0, color="0.6", lw=0.8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("eps_x = x_true - x_odometry (mm)")
        ax.set_ylabel("eps_y (mm)")
        ax.set_title(f"{_LABEL[gyro]}: E_max,syst = {res.e_max_syst_mm:.0f} mm")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"UMBmark, {summary.side_m:g} m x {summary.side_m:g} m square, "
                 "cw and ccw (Borenstein & Feng)")
    return _save(fig, path)


def bode(omegas: Any, gain: Any, phase_deg: Any, wc: float, pm: float, step_t: Any,
         step_deg: Any, path: Path) -> Path:
    """Identified loop gain L(jw) (magnitude and phase) and the heading's recovery from a
    1 deg kick."""
    plt = _plt()
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(6.4, 7.0))
    a1.loglog(omegas, gain, marker="o")
    a1.axhline(1.0, color="0.5", lw=0.8)
    a1.set_ylabel("|L(jw)|")
    a1.set_title(f"Heading loop identified on the emulator: crossover {wc:.2f} rad/s, "
                 f"phase margin {pm:.0f} deg", fontsize=9)
    a2.semilogx(omegas, phase_deg, marker="o")
    a2.axhline(-180.0, color="0.5", lw=0.8)
    a2.set_ylabel("arg L (deg)")
    a2.set_xlabel("w (rad/s)")
    a3.plot(step_t, step_deg)
    a3.axhline(0.0, color="0.5", lw=0.8)
    a3.set_xlabel("time after a 1 deg heading kick (s)")
    a3.set_ylabel("true heading (deg)")
    for a in (a1, a2, a3):
        a.grid(alpha=0.3, which="both")
    return _save(fig, path)
