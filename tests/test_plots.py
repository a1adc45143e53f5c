"""Figures (executive/plots.py): campaign histograms, the per-run pose and end-effector figures from a run's
observer and from a recorded log, the static test, and the ``iauv plot`` command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="matplotlib (optional extra) not installed")

from iauv.executive.loader import load_mission  # noqa: E402
from iauv.executive.runner import MissionRunner  # noqa: E402
from iauv.tools import cli  # noqa: E402
from iauv.tools.campaign import COLUMNS  # noqa: E402
from iauv.tools.plots import (  # noqa: E402
    Trajectory,
    TrajectoryObserver,
    campaign_figures,
    end_effector_figure,
    rest_points,
    run_figures,
    static_test_figure,
    trajectory_from_log,
)
from iauv.tools.simulated import make_stub_vehicle  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "dock.yaml"
SCENARIO = ROOT / "vehicles/stub/scenarios/tank_current.yaml"
PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG and path.stat().st_size > 10_000


def _rows(n: int, rng: np.random.Generator) -> list[dict]:
    rows = []
    for seed in range(n):
        ok = seed % 10 != 0
        rows.append({c: None for c in COLUMNS} | {
            "seed": seed, "scenario": "s", "status": "SUCCESS" if ok else "FAILURE", "sim_time_s": 40.0,
            "dockings": 1, "docking_attempts": 1,
            "docking_time_s": float(rng.uniform(20, 60)) if ok else None,
            "homing_x_m": float(rng.normal(0, 0.01)), "homing_y_m": float(rng.normal(0, 0.01)),
            "homing_z_m": float(rng.normal(0, 0.002)), "homing_yaw_rad": float(rng.normal(0, 0.002)),
            "failure_reasons": "" if ok else "PANEL_LOST", "wall_time_s": 1.0,
            "start_x_m": float(rng.uniform(-5, -3)), "start_y_m": float(rng.uniform(-1, 1)),
            "start_z_m": float(rng.uniform(-0.9, 0.5)), "start_yaw_rad": 0.0})
    return rows


def test_campaign_figures_are_pngs_with_homing_and_docking_time(tmp_path: Path) -> None:
    figures = campaign_figures(_rows(60, np.random.default_rng(0)), tmp_path)
    assert [f.name for f in figures] == ["homing_errors.png", "docking_time.png", "starts.png"]
    assert all(_is_png(f) for f in figures)


def test_campaign_figures_survive_runs_without_homing_or_docking(tmp_path: Path) -> None:
    rows = [{c: None for c in COLUMNS} | {"seed": 0, "scenario": "s", "status": "FAILURE", "dockings": 0,
                                          "docking_attempts": 0, "failure_reasons": "PANEL_NOT_FOUND"}]
    figures = campaign_figures(rows, tmp_path)
    assert all(f.is_file() for f in figures)


@pytest.fixture(scope="module")
def observed_run() -> Trajectory:
    seed = 3
    vehicle = make_stub_vehicle(seed, str(SCENARIO), perception="model")
    runner = MissionRunner(load_mission(MISSION), vehicle, np.random.default_rng([seed, 1]), seed=seed,
                           simulation=vehicle)
    observer = TrajectoryObserver(vehicle, title="dock, seed 3")
    runner.add_observer(observer)
    result = runner.run()
    assert result.succeeded
    return observer.trajectory()


def test_observer_trajectory_follows_the_phases_and_ends_docked(observed_run: Trajectory) -> None:
    traj = observed_run
    assert traj.position_m.shape == (len(traj.t_s), 3) and np.all(np.diff(traj.t_s) > 0)
    names = [name for name, _, _ in traj.phase_spans()]
    assert names[0] == "Mapping" and "Homing" in names and names[-1] == "Push"
    spans = traj.phase_spans()
    assert all(t0 <= t1 for _, t0, t1 in spans)
    # The vehicle ends docked: 0.7 m in front of the panel at x = 6 m (panel.yaml, layout.yaml).
    assert traj.position_m[-1, 0] == pytest.approx(5.3, abs=0.05)
    assert np.all(np.isfinite(traj.nav_position_m))
    assert not traj.has_arm   # the dock mission never moves the arm


def test_run_figures_draw_the_vehicle_pose_only_without_arm_motion(observed_run, tmp_path) -> None:
    figures = run_figures(observed_run, tmp_path)
    assert [f.name for f in figures] == ["vehicle_pose.png"] and _is_png(figures[0])


def _arm_trajectory() -> Trajectory:
    # The tool goes to two waypoints and rests 2 s at each.
    legs = [np.array([0.3, 0.0, 0.5]), np.array([0.4, 0.1, 0.6]), np.array([0.35, -0.1, 0.55])]
    t, points = [], []
    for k in range(2):
        for s in np.linspace(0.0, 1.0, 20):
            points.append((1 - s) * legs[k] + s * legs[k + 1])
        points += [legs[k + 1]] * 20
    t = list(np.arange(len(points)) * 0.1)
    P = np.array(points)
    n = len(t)
    return Trajectory(t_s=np.array(t), phase=["Valve"] * n, position_m=np.zeros((n, 3)),
                      rpy_rad=np.zeros((n, 3)), nav_position_m=np.zeros((n, 3)), nav_yaw_rad=np.zeros(n),
                      tool_m=P + 0.002, tool_estimated_m=P, title="synthetic")


def test_rest_points_are_the_places_the_tool_stopped_at() -> None:
    rest = rest_points(_arm_trajectory(), rest_s=1.0)
    np.testing.assert_allclose(rest, [[0.4, 0.1, 0.6], [0.35, -0.1, 0.55]], atol=1e-9)


def test_end_effector_figure_is_drawn_when_the_arm_moved(tmp_path: Path) -> None:
    traj = _arm_trajectory()
    assert traj.has_arm
    names = [f.name for f in run_figures(traj, tmp_path)]
    assert names == ["vehicle_pose.png", "end_effector.png"]
    assert _is_png(end_effector_figure(traj, tmp_path / "ee.png"))


def test_static_test_figure_from_the_stereo_static_test(tmp_path: Path) -> None:
    from iauv.vehicles.stub.stereo_camera import static_test

    result = static_test(np.random.default_rng(0), duration_s=1.0)
    assert result["valve"].shape[0] > 0 and result["marker"].shape[0] > 0
    assert _is_png(static_test_figure(result, tmp_path / "static.png", 1.0))


def test_log_trajectory_equals_the_observer_trajectory_of_the_same_run(observed_run, tmp_path) -> None:
    recorder = pytest.importorskip("iauv.tools.recorder", reason="the run recorder is not installed")
    seed = 3
    log = tmp_path / "dock.mcap"
    run = recorder.RecordedRun(load_mission(MISSION), make_stub_vehicle(seed, str(SCENARIO)),
                               np.random.default_rng([seed, 1]), seed=seed, log_path=log,
                               scenario_path=SCENARIO, keep=False)
    assert run.run().succeeded
    traj = trajectory_from_log(log)
    # One sample per tick; the recorder writes the truth every truth_period_s, NaN at the other ticks.
    np.testing.assert_allclose(traj.t_s, observed_run.t_s, rtol=0, atol=1e-9)
    known = np.all(np.isfinite(traj.position_m), axis=1)
    assert known.sum() >= 10
    np.testing.assert_allclose(traj.position_m[known], observed_run.position_m[known], rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.nav_position_m, observed_run.nav_position_m, rtol=0, atol=1e-12)
    assert traj.phase == observed_run.phase
    out = tmp_path / "figs"
    assert cli.main(["plot", str(log), "--out", str(out)]) == 0
    assert _is_png(out / "vehicle_pose.png")


@pytest.mark.parametrize("argv, message", [
    (["plot", "--out", "OUT"], "give a LOG"),
    (["plot", "missing.mcap", "--out", "OUT"], "no such log file"),
    (["plot", "--static-test", "--duration-s", "-1", "--out", "OUT"], "--duration-s"),
    (["plot", "--static-test", "--out", "NOPARENT/deeper"], "--out"),
])
def test_bad_plot_input_is_one_line_and_exit_2(argv, message, tmp_path, capsys) -> None:
    argv = [a.replace("OUT", str(tmp_path / "o")).replace("NOPARENT", str(tmp_path / "none")) for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
