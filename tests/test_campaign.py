"""Monte Carlo campaigns (executive/campaign.py): outputs, statistics recomputed from runs.csv, determinism,
interruption and resume, the Dask scheduler, and one-line errors for bad input."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import pytest

from iauv.tools import cli
from iauv.tools.campaign import (
    COLUMNS,
    CampaignSpec,
    campaign_statistics,
    deterministic_rows,
    format_row,
    read_rows,
    run_campaign,
    statistics_from_csv,
    summary_table,
    wilson_interval,
)

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "missions" / "dock.yaml")
SCENARIOS = (str(ROOT / "vehicles/stub/scenarios/default.yaml"),
             str(ROOT / "vehicles/stub/scenarios/tank_current.yaml"))
SPEC = CampaignSpec(mission=MISSION, scenarios=SCENARIOS, perception="model", first_seed=40)
RUNS = 24


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("campaign")
    return run_campaign(SPEC, RUNS, out, workers=2, progress=False)


def test_campaign_of_24_runs_writes_runs_csv_summary_and_plots(campaign) -> None:
    out = campaign.out_dir
    rows = read_rows(out / "runs.csv")
    assert [r["seed"] for r in rows] == list(range(40, 40 + RUNS))
    assert {r["scenario"] for r in rows} == {"default", "tank_current"}
    assert [r["scenario"] for r in rows[:2]] == ["default", "tank_current"]   # alternating by index
    assert all(r["status"] in ("SUCCESS", "FAILURE", "ERROR") for r in rows)
    assert all(r["sim_time_s"] > 0 and r["wall_time_s"] > 0 for r in rows)
    succeeded = [r for r in rows if r["status"] == "SUCCESS"]
    assert succeeded, "no docking succeeded"
    assert all(r["docking_time_s"] is not None and r["docking_attempts"] >= 1 for r in succeeded)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True and summary["seeds"] == [40, 40 + RUNS - 1]
    assert summary["statistics"]["runs"] == RUNS
    for name in ("homing_errors.png", "docking_time.png", "starts.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert sorted(p.name for p in campaign.figures) == ["docking_time.png", "homing_errors.png", "starts.png"]


def test_summary_statistics_equal_those_recomputed_from_runs_csv(campaign) -> None:
    summary = json.loads((campaign.out_dir / "summary.json").read_text())
    recomputed = json.loads(json.dumps(statistics_from_csv(campaign.out_dir / "runs.csv")))
    assert summary["statistics"] == recomputed
    stats = summary["statistics"]
    rows = read_rows(campaign.out_dir / "runs.csv")
    ok = sum(r["status"] == "SUCCESS" for r in rows)
    assert stats["successes"] == ok and stats["success_rate"] == ok / RUNS
    low, high = stats["success_rate_ci95"]
    assert low <= ok / RUNS <= high
    homed = [r["homing_y_m"] for r in rows if r["homing_y_m"] is not None]
    mean = sum(homed) / len(homed)
    sigma = math.sqrt(sum((v - mean) ** 2 for v in homed) / (len(homed) - 1))
    assert stats["homing"]["sigma_y_m"] == pytest.approx(sigma, rel=1e-12)
    table = summary_table(stats)
    assert "3.76 cm" in table and f"{ok} of {RUNS}" in table


def test_rows_round_trip_exactly_through_runs_csv(campaign, tmp_path: Path) -> None:
    rows = read_rows(campaign.out_dir / "runs.csv")
    path = tmp_path / "runs.csv"
    path.write_text(",".join(COLUMNS) + "\n" + "".join(format_row(r) for r in rows))
    assert read_rows(path) == rows
    assert campaign_statistics(read_rows(path)) == campaign_statistics(rows)


def test_interrupted_campaign_resumes_without_rerunning_and_reproduces_runs_csv(campaign, tmp_path) -> None:
    first = run_campaign(SPEC, RUNS, tmp_path, workers=1, progress=False, plots=False, stop_after=5)
    assert first.interrupted and first.ran == 5
    done = [r["seed"] for r in read_rows(tmp_path / "runs.csv")]
    assert len(done) == 5
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] is False and summary["statistics"]["runs"] == 5
    # A killed campaign leaves a row cut short: it is dropped and that seed run again.
    with open(tmp_path / "runs.csv", "a") as fh:
        fh.write("99999,default,SUCC")
    seen: list[int] = []
    second = run_campaign(SPEC, RUNS, tmp_path, workers=2, progress=False, plots=False,
                          on_row=lambda row: seen.append(row["seed"]))
    assert not second.interrupted and second.ran == RUNS - 5
    assert sorted(seen) == sorted(set(range(40, 40 + RUNS)) - set(done))
    # The same seeds give the same runs.csv, whatever the interruption and the worker count.
    assert deterministic_rows(read_rows(tmp_path / "runs.csv")) == \
        deterministic_rows(read_rows(campaign.out_dir / "runs.csv"))
    again = run_campaign(SPEC, RUNS, tmp_path, workers=2, progress=False, plots=False)
    assert again.ran == 0


def test_campaign_on_a_dask_local_cluster_gives_the_same_rows_as_local_processes(campaign, tmp_path) -> None:
    distributed = pytest.importorskip("distributed", reason="dask distributed (optional extra) not installed")
    runs = 6
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        result = run_campaign(SPEC, runs, tmp_path, scheduler=cluster.scheduler_address, progress=False,
                              plots=False)
    assert result.ran == runs
    local = [r for r in read_rows(campaign.out_dir / "runs.csv") if r["seed"] < 40 + runs]
    assert deterministic_rows(read_rows(tmp_path / "runs.csv")) == deterministic_rows(local)


def test_wilson_interval_matches_the_published_values() -> None:
    # 11 of 12 (the paper's dockings): Wilson 95 % interval 0.646-0.985.
    low, high = wilson_interval(11, 12)
    assert low == pytest.approx(0.6461, abs=5e-4) and high == pytest.approx(0.9851, abs=5e-4)
    low, high = wilson_interval(1000, 1000)
    assert high == 1.0 and low == pytest.approx(0.99617, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.parametrize("argv, message", [
    (["campaign", "missing.yaml", "--runs", "3", "--out", "OUT"], "no such mission file"),
    (["campaign", MISSION, "--runs", "0", "--out", "OUT"], "--runs"),
    (["campaign", MISSION, "--runs", "two", "--out", "OUT"], "--runs"),
    (["campaign", MISSION, "--runs", "2", "--workers", "0", "--out", "OUT"], "--workers"),
    (["campaign", MISSION, "--runs", "2", "--scenario", "nope.yaml", "--out", "OUT"], "--scenario"),
    (["campaign", MISSION, "--runs", "2", "--scheduler", "tcp://127.0.0.1:1", "--out", "OUT"], "--scheduler"),
    (["campaign", MISSION, "--runs", "2", "--scheduler", "nonsense", "--out", "OUT"], "--scheduler"),
    (["campaign", MISSION, "--runs", "2", "--out", "NOPARENT/deeper"], "--out"),
])
def test_bad_campaign_input_is_one_line_and_exit_2(argv, message, tmp_path, capsys) -> None:
    argv = [a.replace("OUT", str(tmp_path / "out")).replace("NOPARENT", str(tmp_path / "none")) for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err
    assert not (tmp_path / "out" / "runs.csv").exists()


def test_a_directory_holding_another_campaign_is_refused_unless_fresh(campaign, tmp_path, capsys) -> None:
    other = CampaignSpec(mission=MISSION, scenarios=SCENARIOS[:1], first_seed=40)
    run_campaign(other, 1, tmp_path, workers=1, progress=False, plots=False)
    argv = ["campaign", MISSION, "--runs", "1", "--seed", "41", "--scenario", SCENARIOS[0], "--out",
            str(tmp_path), "--workers", "1", "--quiet"]
    assert cli.main(argv) == 2
    assert "different campaign (first_seed differ)" in capsys.readouterr().err
    code = cli.main([*argv, "--fresh"])
    out = capsys.readouterr().out
    assert code in (0, 1) and "paper (sec. VIII)" in out
    assert [r["seed"] for r in read_rows(tmp_path / "runs.csv")] == [41]


def test_a_directory_in_use_by_a_running_campaign_is_refused(tmp_path, capsys) -> None:
    import fcntl

    tmp_path.joinpath("campaign.lock").touch()
    with open(tmp_path / "campaign.lock") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        code = cli.main(["campaign", MISSION, "--runs", "1", "--out", str(tmp_path), "--workers", "1"])
    assert code == 2 and "another campaign is running" in capsys.readouterr().err
    assert not (tmp_path / "runs.csv").exists()


def test_panel_in_view_needs_the_whole_textured_panel_inside_the_front_image() -> None:
    from iauv.tools.campaign import panel_in_view

    def start(x, y=0.0, z=0.0, yaw=0.0):
        return {"start_x_m": x, "start_y_m": y, "start_z_m": z, "start_yaw_rad": yaw}

    assert panel_in_view(start(-4.0)) is True
    assert panel_in_view(start(-2.6, z=-1.0)) is False       # high and close: the panel below the image
    assert panel_in_view(start(-4.0, yaw=1.2)) is False      # looking away
    assert panel_in_view(start(2.0)) is False                # behind the panel's face
    assert panel_in_view({"start_x_m": None}) is None


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_bar_in_a_terminal_counts_runs_successes_and_failures_by_reason():
    from iauv.tools.campaign import _Progress

    out = _Terminal()
    meter = _Progress(3, 0, 0, out, True)
    for status, reasons in (("SUCCESS", ""), ("FAILURE", "PANEL_LOST"), ("FAILURE", "PANEL_LOST;TIMEOUT")):
        meter.update({"status": status, "failure_reasons": reasons})
    meter.close()
    text = out.getvalue()
    assert "3/3" in text and "1 succeeded" in text and "PANEL_LOST 1" in text and "TIMEOUT 1" in text
    assert "\u2501" in text              # the bar itself


def test_the_progress_off_a_terminal_is_status_lines_with_the_failures():
    from iauv.tools.campaign import _Progress

    out = io.StringIO()
    meter = _Progress(2, 0, 0, out, True)
    meter.update({"status": "FAILURE", "failure_reasons": "PANEL_LOST"})
    meter.update({"status": "SUCCESS", "failure_reasons": ""})
    meter.close()
    last = out.getvalue().splitlines()[-1]
    assert last.startswith("campaign: 2/2 runs, 1 succeeded (50.0 %)")
    assert last.endswith("failed: PANEL_LOST 1")
