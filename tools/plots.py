"""Figures of campaigns and of single runs (matplotlib, Agg backend, PNG).

::

    iauv plot LOG.mcap --out DIR           # the per-run figures of a recorded run (iauv run --log)
    iauv plot --static-test --out DIR      # the static test of Fig. 7 (seeded with --seed)

Campaign figures (:func:`campaign_figures`, drawn by ``iauv campaign``): ``homing_errors.png``, histograms
of the homing error in x, y, z and yaw with the campaign's and the paper's one-sigma bands marked,
``docking_time.png``, the docking-time distribution with the paper's mean (Palomeras et al., IROS 2014,
sec. VIII), and ``starts.png``, the runs' start positions in the panel frame by outcome.

Per-run figures, from a :class:`Trajectory` (read from a recorded MCAP log with :func:`trajectory_from_log`,
or collected during a run by a :class:`TrajectoryObserver` added to the runner):

- ``vehicle_pose.png`` (the paper's Fig. 8): true x, y, z and yaw against time, with the mission's phases
  shaded, and the navigation estimate when the log has it;
- ``end_effector.png`` (Fig. 9), when the run moved the arm: the tool point in the arm base frame, true and
  estimated, with the points where the arm came to rest marked. The log does not record the waypoints the
  arm was sent to, so "arm at rest" points (the estimated tool point still for ``rest_s``) stand in for
  the reached waypoints;
- ``static_test.png`` (Fig. 7, :func:`static_test_figure`): the valve and ARMarker position estimates in
  the camera's x-y plane during a static test (``vehicles.stub.stereo_camera.static_test``).

matplotlib is an optional extra (``pip install matplotlib``); this module imports it only when drawing.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from iauv.errors import CommandLineError
from iauv.tools.logcheck import log_content
from iauv.tools.recorder import read_log
from iauv.tools.start_pose import panel_in_view
from iauv.vehicles.stub.stereo_camera import repeatability_mm, static_test

PAPER_SIGMA = {"x": 0.0207, "y": 0.0376, "z": 0.019, "yaw": math.radians(0.76)}   # sec. VIII
PAPER_MEAN_DOCKING_S = 115.0
PHASE_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3", "#8c8c8c",
                 "#ccb974", "#64b5cd")


def plotting_available() -> bool:
    """Whether matplotlib (the ``plots`` extra) is installed."""
    return importlib.util.find_spec("matplotlib") is not None


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise CommandLineError("plots need matplotlib: pip install matplotlib") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ---------------------------------------------------------------------------------------------------------
# Campaign figures


def campaign_figures(rows: Sequence[Mapping[str, Any]], out_dir: str | Path, *,
                     docking: bool = True) -> list[Path]:
    """``homing_errors.png``, ``docking_time.png`` (both beside the paper's numbers, only when the mission
    docks) and ``starts.png`` of a campaign's ``runs.csv`` rows."""
    out = Path(out_dir)
    figures = [homing_error_figure(rows, out / "homing_errors.png"),
               docking_time_figure(rows, out / "docking_time.png")] if docking else []
    return [*figures, start_figure(rows, out / "starts.png")]


def start_figure(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """The runs' true start positions in the panel frame P (top and side views), by outcome."""
    plt = _pyplot()
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 4.8))
    placed = [r for r in rows if r.get("start_x_m") is not None]
    groups = (("SUCCESS", "o", "#55a868", 10), ("FAILURE", "x", "#c44e52", 40), ("ERROR", "s", "black", 30))
    for status, marker, colour, size in groups:
        sel = [r for r in placed if (r["status"] == status)]
        if not sel:
            continue
        x = np.array([r["start_x_m"] for r in sel])
        label = f"{status.lower()} ({len(sel)})"
        top.scatter(x, [r["start_y_m"] for r in sel], marker=marker, s=size, color=colour, label=label)
        side.scatter(x, [r["start_z_m"] for r in sel], marker=marker, s=size, color=colour, label=label)
    hidden = [r for r in placed if panel_in_view(r) is False]
    for ax, column in ((top, "start_y_m"), (side, "start_z_m")):
        if hidden:
            ax.scatter([r["start_x_m"] for r in hidden], [r[column] for r in hidden], s=60,
                       facecolors="none", edgecolors="grey", lw=0.8,
                       label=f"panel not wholly in view at start ({len(hidden)})")
    for ax, (lo, hi) in ((top, (-0.4, 0.4)), (side, (-0.3, 0.3))):
        ax.plot([0, 0], [lo, hi], color="#4c72b0", lw=4, solid_capstyle="butt", label="textured panel")
        ax.set_xlabel("x in P (m, towards the panel)")
        ax.grid(alpha=0.3)
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=8, loc="best")
    top.set_ylabel("y in P (m, right)")
    top.set_title("top view")
    side.set_ylabel("z in P (m, down)")
    side.invert_yaxis()
    side.set_title("side view")
    fig.suptitle(f"Start positions of {len(placed)} runs in the panel frame, by outcome")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def homing_error_figure(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    plt = _pyplot()
    homed = [r for r in rows if r["homing_x_m"] is not None]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    panels = (("x", "homing_x_m", 100.0, "cm"), ("y", "homing_y_m", 100.0, "cm"),
              ("z", "homing_z_m", 100.0, "cm"), ("yaw", "homing_yaw_rad", math.degrees(1.0), "deg"))
    for ax, (axis, column, scale, unit) in zip(axes.flat, panels, strict=True):
        values = np.array([r[column] for r in homed], dtype=float) * scale
        paper = PAPER_SIGMA[axis] * scale
        if values.size:
            sigma = float(values.std(ddof=1)) if values.size > 1 else 0.0
            low, high = float(values.min()), float(values.max())
            if high - low < 1e-9:
                low, high = low - 0.5 * paper, high + 0.5 * paper
            bins = np.linspace(low, high, int(np.clip(values.size // 8, 10, 50)) + 1)
            ax.hist(values, bins=bins, color="#4c72b0", alpha=0.8, label=f"campaign (n={values.size})")
            reach = max(1.6 * paper, abs(low), abs(high))
            grid = np.linspace(-reach, reach, 200)
            width = bins[1] - bins[0]
            gauss = np.exp(-0.5 * (grid / paper) ** 2) / (paper * math.sqrt(2 * math.pi))
            density = values.size * width * gauss
            ax.plot(grid, density, color="#c44e52", lw=1.2, label="paper: N(0, σ²), same run count")
            for sign in (-1, 1):
                ax.axvline(sign * paper, color="#c44e52", ls="--", lw=1.5,
                           label=f"paper ±σ = {paper:.2f} {unit}" if sign > 0 else None)
                ax.axvline(values.mean() + sign * sigma, color="black", ls=":", lw=1.5,
                           label=f"campaign mean ±σ, σ = {sigma:.2f} {unit}" if sign > 0 else None)
            ax.set_xlim(-reach, reach)
        else:
            ax.text(0.5, 0.5, "no homing errors", transform=ax.transAxes, ha="center")
        ax.set_xlabel(f"homing error {axis} ({unit})")
        ax.set_ylabel("runs")
        ax.set_title(f"{axis}" + (" (into the panel)" if axis == "x" else ""))
        if values.size:
            ax.legend(fontsize=8, loc="upper left")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Homing error at the docking waypoint ({len(homed)} of {len(rows)} runs homed)\n"
                 "in the docking waypoint's frame, against the simulator's truth")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def docking_time_figure(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    plt = _pyplot()
    times = np.array([r["docking_time_s"] for r in rows if r["docking_time_s"] is not None], dtype=float)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    if times.size:
        high = max(float(times.max()), PAPER_MEAN_DOCKING_S) * 1.08
        ax.hist(times, bins=np.linspace(0.0, high, 41), color="#55a868", alpha=0.85,
                label=f"campaign (n={times.size})")
        ax.axvline(times.mean(), color="black", ls=":", lw=1.8, label=f"campaign mean {times.mean():.1f} s")
        p95 = float(np.percentile(times, 95))
        ax.axvline(p95, color="grey", ls="-.", lw=1.2, label=f"campaign 95th percentile {p95:.1f} s")
    else:
        ax.text(0.5, 0.5, "no successful docking", transform=ax.transAxes, ha="center")
    ax.axvline(PAPER_MEAN_DOCKING_S, color="#c44e52", ls="--", lw=1.8,
               label=f"paper mean {PAPER_MEAN_DOCKING_S:.0f} s (12 tank trials)")
    ax.set_xlabel("docking time, start of docking to seated (s)")
    ax.set_ylabel("runs")
    ax.set_title(f"Docking time ({times.size} successful dockings of {len(rows)} runs)")
    ax.legend(fontsize=9, loc="best", framealpha=0.9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


# ---------------------------------------------------------------------------------------------------------
# One run's trajectory


@dataclass
class Trajectory:
    """A run's samples, one per tick: time, phase, true pose (NED, m and rad), the navigation estimate
    (NaN where not known) and the arm's tool point in the arm base frame (true and estimated; NaN rows
    when the run has no arm)."""

    t_s: np.ndarray
    phase: list[str | None]
    position_m: np.ndarray
    rpy_rad: np.ndarray
    nav_position_m: np.ndarray
    nav_yaw_rad: np.ndarray
    tool_m: np.ndarray
    tool_estimated_m: np.ndarray
    arm_initialised: np.ndarray | None = None   # per sample: the arm's joint estimate initialised (sec. VI)
    title: str = ""
    phases_table: list[tuple[str, float, float]] = field(default_factory=list)   # the run's phases

    def top_phase_spans(self) -> list[tuple[str, float, float]]:
        """The outermost phases of the run (those not inside another), from the run's phase table, or the
        contiguous spans of the per-tick phase when there is no table."""
        table = [(n, a, b) for n, a, b in self.phases_table if b is not None]
        if not table:
            return self.phase_spans()
        return [(n, a, b) for i, (n, a, b) in enumerate(table)
                if not any(j != i and a2 <= a + 1e-9 and b <= b2 + 1e-9 and (b2 - a2) > (b - a) + 1e-9
                           for j, (_, a2, b2) in enumerate(table))]

    @property
    def has_arm(self) -> bool:
        """Whether the arm moved during the run (the true tool point changed by more than 1 cm)."""
        tool = self.tool_m[np.all(np.isfinite(self.tool_m), axis=1)]
        return tool.shape[0] > 1 and float(np.max(np.ptp(tool, axis=0))) > 0.01

    def phase_spans(self) -> list[tuple[str, float, float]]:
        """Contiguous spans of the same phase: (name, start_s, end_s)."""
        spans: list[tuple[str, float, float]] = []
        for k, name in enumerate(self.phase):
            if name is None:
                continue
            t0 = float(self.t_s[k])
            t1 = float(self.t_s[k + 1]) if k + 1 < len(self.t_s) else t0
            if spans and spans[-1][0] == name and abs(spans[-1][2] - t0) < 1e-6:
                spans[-1] = (name, spans[-1][1], t1)
            else:
                spans.append((name, t0, t1))
        return spans


def _vec(value: Any, n: int = 3) -> list[float]:
    if value is None:
        return [math.nan] * n
    return [math.nan if v is None else float(v) for v in value]


Sample = tuple[list[float], list[float], list[float], list[float], bool]


def _truth_sample(truth: Mapping[str, Any] | None) -> Sample:
    vehicle = (truth or {}).get("vehicle") or {}
    arm = (truth or {}).get("arm") or {}
    return (_vec(vehicle.get("position_m")), _vec(vehicle.get("rpy_rad")), _vec(arm.get("tool_position_m")),
            _vec(arm.get("tool_estimated_m")), bool(arm.get("initialised", False)))


def _phase_table(phases: Sequence[Mapping[str, Any]] | None) -> list[tuple[str, float, float]]:
    return [(str(p["name"]), float(p["start_s"]), float(p["end_s"])) for p in phases or ()
            if p.get("end_s") is not None]


def _build(t: list[float], phases: list[str | None], truths: list[Any], navs: list[Any],
           title: str, table: list[tuple[str, float, float]] | None = None) -> Trajectory:
    pos, rpy, tool, tool_est, init = [], [], [], [], []
    for truth in truths:
        p, a, q, e, ready = _truth_sample(truth)
        pos.append(p)
        rpy.append(a)
        tool.append(q)
        tool_est.append(e)
        init.append(ready)
    nav_p = [_vec((n or {}).get("position_m")) for n in navs]
    nav_yaw = []
    for n in navs:
        rpy_n = (n or {}).get("rpy_rad")
        nav_yaw.append(math.nan if rpy_n is None else float(rpy_n[2]))
    return Trajectory(t_s=np.array(t, dtype=float), phase=phases, position_m=np.array(pos).reshape(-1, 3),
                      rpy_rad=np.array(rpy).reshape(-1, 3), nav_position_m=np.array(nav_p).reshape(-1, 3),
                      nav_yaw_rad=np.array(nav_yaw, dtype=float), tool_m=np.array(tool).reshape(-1, 3),
                      tool_estimated_m=np.array(tool_est).reshape(-1, 3),
                      arm_initialised=np.array(init, dtype=bool), title=title, phases_table=list(table or []))


def trajectory_from_log(path: str | Path) -> Trajectory:
    """The trajectory of a run recorded by ``executive/recorder.py`` (MCAP), one sample per tick. The
    recorder writes the simulator's truth every ``truth_period_s``, not every tick: the true pose and tool
    point are NaN at the other ticks (the navigation estimate the tree read is there at every tick)."""
    log = read_log(path)
    t, phases, truths, navs = [], [], [], []
    nav = None
    for inputs, truth, tick in zip(log.inputs, log.truths, log.ticks, strict=True):
        reads = (inputs.get("reads") or {}).get("nav") or []
        if reads:
            nav = reads[-1][1]   # the last navigation estimate the tree read
        if tick.get("kind") != "tick" or tick.get("t_s") is None:
            continue
        t.append(float(tick["t_s"]))
        phases.append(tick.get("phase"))
        truths.append(truth)
        navs.append(nav)
    if not t:
        raise CommandLineError(f"{path}: the log has no recorded ticks")
    meta = log.metadata
    title = f"mission {meta.get('mission_name', '?')}, seed {meta.get('seed', '?')}"
    if meta.get("scenario_name"):
        title += f", scenario {meta['scenario_name']}"
    end = log.ticks[-1] if log.complete else {}
    table = _phase_table(((end.get("result") or {}).get("summary") or {}).get("phases"))
    return _build(t, phases, truths, navs, title, table)


class TrajectoryObserver:
    """A runner observer (``runner.add_observer(obs)``) that samples the vehicle's truth and navigation
    estimate after every tick, for runs that are not recorded to a log."""

    def __init__(self, vehicle: Any, title: str = "") -> None:
        self.vehicle = vehicle
        self.title = title
        self.t: list[float] = []
        self.phases: list[str | None] = []
        self.truths: list[Any] = []
        self.navs: list[Any] = []
        self.report: Any = None

    def __call__(self, info: Any) -> None:
        self.report = getattr(info.context, "report", None)
        self.t.append(float(info.t_s))
        self.phases.append(info.phase)
        truth = getattr(self.vehicle, "truth", None)
        self.truths.append(truth() if callable(truth) else None)
        est = self.vehicle.navigation.estimate()
        self.navs.append({"position_m": np.asarray(est.position_m).tolist(),
                          "rpy_rad": np.asarray(est.rpy_rad).tolist()})

    def trajectory(self) -> Trajectory:
        phases = [{"name": p.name, "start_s": p.start_s, "end_s": p.end_s}
                  for p in getattr(self.report, "phases", ())]
        return _build(self.t, self.phases, self.truths, self.navs, self.title, _phase_table(phases))


# ---------------------------------------------------------------------------------------------------------
# Per-run figures


def _unwrap(angles_rad: np.ndarray) -> np.ndarray:
    """``np.unwrap`` over the finite samples, NaN kept where they are."""
    out = np.array(angles_rad, dtype=float)
    known = np.isfinite(out)
    out[known] = np.unwrap(out[known])
    return out


def vehicle_pose_figure(traj: Trajectory, path: str | Path) -> Path:
    """Fig. 8: x, y, z (m, NED) and yaw (deg) against time, phases shaded."""
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    spans = traj.top_phase_spans()
    colours = [PHASE_COLOURS[i % len(PHASE_COLOURS)] for i in range(len(spans))]
    series = ((traj.position_m[:, 0], traj.nav_position_m[:, 0], "x north (m)"),
              (traj.position_m[:, 1], traj.nav_position_m[:, 1], "y east (m)"),
              (traj.position_m[:, 2], traj.nav_position_m[:, 2], "z depth (m)"),
              (np.degrees(_unwrap(traj.rpy_rad[:, 2])), np.degrees(_unwrap(traj.nav_yaw_rad)), "yaw (deg)"))
    for ax, (truth, nav, label) in zip(axes, series, strict=True):
        for (_, t0, t1), colour in zip(spans, colours, strict=True):
            ax.axvspan(t0, t1, color=colour, alpha=0.18, lw=0)
        known = np.isfinite(truth)
        ax.plot(traj.t_s[known], truth[known], color="black", lw=1.4, label="true")
        if np.any(np.isfinite(nav)):
            ax.plot(traj.t_s, nav, color="#1f77b4", lw=1.0, ls="--", label="navigation estimate (EKF-SLAM)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[2].invert_yaxis()   # depth grows downwards
    axes[-1].set_xlabel("mission time (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    from matplotlib.patches import Patch

    handles += [Patch(color=c, alpha=0.35) for c in colours]
    labels += [f"{name} ({t0:.0f}-{t1:.0f} s)" for name, t0, t1 in spans]
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=8, frameon=False)
    fig.suptitle(f"Vehicle pose during the run (cf. paper Fig. 8)\n{traj.title}")
    fig.tight_layout(rect=(0, 0.03 + 0.02 * (len(labels) // 4), 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def rest_points(traj: Trajectory, rest_s: float = 1.0, still_m: float = 0.002,
                only: np.ndarray | None = None) -> np.ndarray:
    """Where the estimated tool point stayed within ``still_m`` for ``rest_s`` after moving (N x 3), among
    the samples ``only`` (default all)."""
    est = traj.tool_estimated_m
    ok = np.all(np.isfinite(est), axis=1) & (True if only is None else np.asarray(only, bool))
    points: list[np.ndarray] = []
    anchor = None
    anchor_t = 0.0
    marked = True
    for k in np.flatnonzero(ok):
        p, t = est[k], float(traj.t_s[k])
        if anchor is None or np.linalg.norm(p - anchor) > still_m:
            anchor, anchor_t, marked = p, t, False
            continue
        if not marked and t - anchor_t >= rest_s:
            if not points or np.linalg.norm(points[-1] - anchor) > 0.005:
                points.append(anchor.copy())
            marked = True
    return np.array(points).reshape(-1, 3)


def end_effector_figure(traj: Trajectory, path: str | Path) -> Path:
    """Fig. 9: the tool point in the arm base frame (3-D view and x-z projection)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(11, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    ready = traj.arm_initialised if traj.arm_initialised is not None else np.ones(len(traj.t_s), bool)
    if not ready.any():
        ready = np.ones(len(traj.t_s), bool)
    true_cm = 100.0 * traj.tool_m[ready & np.all(np.isfinite(traj.tool_m), axis=1)]
    est_cm = 100.0 * traj.tool_estimated_m[ready & np.all(np.isfinite(traj.tool_estimated_m), axis=1)]
    rest = 100.0 * rest_points(traj, only=ready)
    ax3.plot(true_cm[:, 0], true_cm[:, 1], true_cm[:, 2], color="black", lw=1.2, label="true")
    ax3.plot(est_cm[:, 0], est_cm[:, 1], est_cm[:, 2], color="#1f77b4", lw=1.0, ls="--", label="estimated")
    if rest.size:
        ax3.scatter(rest[:, 0], rest[:, 1], rest[:, 2], color="#c44e52", s=30, label="arm at rest")
    ax3.set_xlabel("x (cm)")
    ax3.set_ylabel("y (cm)")
    ax3.set_zlabel("z (cm)")
    ax3.invert_zaxis()
    ax3.legend(fontsize=8)
    ax2.plot(true_cm[:, 0], true_cm[:, 2], color="black", lw=1.2, label="true")
    ax2.plot(est_cm[:, 0], est_cm[:, 2], color="#1f77b4", lw=1.0, ls="--",
             label="estimated (hall + servoing)")
    if rest.size:
        ax2.scatter(rest[:, 0], rest[:, 2], color="#c44e52", s=30, zorder=3,
                    label="arm at rest (reached waypoints)")
    ax2.set_xlabel("x (cm, arm base frame)")
    ax2.set_ylabel("z (cm, down)")
    ax2.invert_yaxis()
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle("End-effector trajectory in the arm base frame once the arm is initialised "
                 f"(cf. paper Fig. 9)\n{traj.title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def run_figures(traj: Trajectory, out_dir: str | Path) -> list[Path]:
    """``vehicle_pose.png``, and ``end_effector.png`` when the arm moved."""
    out = Path(out_dir)
    figures = [vehicle_pose_figure(traj, out / "vehicle_pose.png")]
    if traj.has_arm:
        figures.append(end_effector_figure(traj, out / "end_effector.png"))
    return figures


def static_test_figure(result: Mapping[str, Any], path: str | Path, duration_s: float = 30.0) -> Path:
    """Fig. 7: valve (top) and ARMarker (bottom) position estimates in the camera's x-y plane (mm, about
    their mean), with the paper's repeatability beside this test's."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(6, 9))
    paper = {"valve": (0.57, 0.53), "marker": (0.9, 0.79)}
    for ax, key, label, colour in ((axes[0], "valve", "valve (HSV marks, stereo)", "#dd8452"),
                                   (axes[1], "marker", "ARMarker (left camera)", "#4c72b0")):
        P = np.asarray(result[key], dtype=float).reshape(-1, 3)
        if P.shape[0]:
            mean = P.mean(axis=0)
            d = 1000.0 * (P - mean)
            rep, rep_std = repeatability_mm(P)
            ax.scatter(d[:, 0], d[:, 1], s=10, color=colour,
                       label=f"{P.shape[0]} estimates; repeatability {rep:.2f} ± {rep_std:.2f} mm")
            ax.scatter([0], [0], marker="+", s=120, color="black", label="mean estimate")
            ax.set_title(f"{label}: mean at ({1000 * mean[0]:.1f}, {1000 * mean[1]:.1f}) mm\n"
                         f"paper: {paper[key][0]} ± {paper[key][1]} mm")
        else:
            ax.text(0.5, 0.5, "no detections", transform=ax.transAxes, ha="center")
            ax.set_title(label)
        ax.set_xlabel("x − mean (mm, camera frame, right)")
        ax.set_ylabel("y − mean (mm, camera frame, down)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.invert_yaxis()
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Static test, {duration_s:g} s docked and still (cf. paper Fig. 7), "
                 f"{int(result['frames'])} stereo frames")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


# ---------------------------------------------------------------------------------------------------------
# Command line (registered by executive/cli.py)


def add_arguments(parser: Any) -> None:
    parser.add_argument("log", nargs="?", help="a run log recorded with iauv run --log (MCAP)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output directory for the PNG files (created with its parents)")
    parser.add_argument("--static-test", action="store_true",
                        help="also (or, without LOG, only) draw the static test of Fig. 7")
    parser.add_argument("--seed", type=int, default=0, help="seed of the static test (default 0)")
    parser.add_argument("--duration-s", type=float, default=30.0, help="static test duration (s, default 30)")


def main(args: Any) -> int:
    if args.log is None and not args.static_test:
        raise CommandLineError("iauv plot: give a LOG, --static-test, or both")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CommandLineError(f"--out: '{out}' is not a directory")
    if args.log is not None and not Path(args.log).is_file():
        raise CommandLineError(f"no such log file '{args.log}'")
    if not 0 <= args.seed < 2**63 or not 0 < args.duration_s <= 3600:
        raise CommandLineError("--seed must be in [0, 2^63) and --duration-s in (0, 3600]")
    _pyplot()
    try:
        out.mkdir(parents=True, exist_ok=True)   # plots/run1 with no plots/ yet: both are made
    except OSError as exc:
        raise CommandLineError(f"--out: cannot create '{out}': {exc.strerror}") from None
    figures: list[Path] = []
    if args.log is not None:
        with log_content(args.log, "plot"):
            trajectory = trajectory_from_log(args.log)
        figures += run_figures(trajectory, out)
    if args.static_test:
        result = static_test(np.random.default_rng(args.seed), args.duration_s)
        figures.append(static_test_figure(result, out / "static_test.png", args.duration_s))
    for figure in figures:
        print(f"figure: {figure}", file=sys.stdout)
    return 0
