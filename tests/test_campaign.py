"""Monte Carlo campaigns (executive/campaign.py): outputs, statistics recomputed from runs.csv, determinism,
interruption and resume, the Dask scheduler, and one-line errors for bad input."""

from __future__ import annotations

import io
import json
import math
import statistics
from collections import Counter
from pathlib import Path

import pytest
import scipy.stats

from iauv.tools import cli
from iauv.tools.campaign import (
    COLUMNS,
    CampaignSpec,
    campaign_statistics,
    deterministic_rows,
    format_row,
    read_rows,
    recovered_reasons,
    run_campaign,
    run_trial,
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
    # Every run ran to an outcome of the mission: no run crashed into an ERROR row.
    assert [r["seed"] for r in rows if r["status"] not in ("SUCCESS", "FAILURE")] == []
    assert not any("EXCEPTION" in r["failure_reasons"] for r in rows)
    assert all(r["sim_time_s"] > 0 and r["wall_time_s"] > 0 for r in rows)
    succeeded = [r for r in rows if r["status"] == "SUCCESS"]
    assert succeeded, "no docking succeeded"
    assert all(r["docking_time_s"] is not None and r["docking_attempts"] >= 1 for r in succeeded)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True
    assert summary["seeds"] == {"first": 40, "last": 40 + RUNS - 1, "count": RUNS}   # one range
    assert summary["docking"] is True and summary["paper"]["sigma_y_m"] == 0.0376
    assert summary["statistics"]["runs"] == RUNS
    for name in ("homing_errors.png", "docking_time.png", "starts.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert sorted(p.name for p in campaign.figures) == ["docking_time.png", "homing_errors.png", "starts.png"]


def test_summary_statistics_equal_values_computed_independently_from_runs_csv(campaign) -> None:
    """Each number of summary.json against the same number computed here another way: Python's
    statistics module, scipy's Wilson interval, counts by hand over the rows of runs.csv."""
    summary = json.loads((campaign.out_dir / "summary.json").read_text())
    stats = summary["statistics"]
    rows = read_rows(campaign.out_dir / "runs.csv")
    ok = sum(r["status"] == "SUCCESS" for r in rows)
    assert stats["runs"] == RUNS and stats["successes"] == ok and stats["success_rate"] == ok / RUNS
    wilson = scipy.stats.binomtest(ok, RUNS).proportion_ci(confidence_level=0.95, method="wilson")
    assert stats["success_rate_ci95"] == pytest.approx([wilson.low, wilson.high], rel=1e-9)
    homed = [r for r in rows if r["homing_x_m"] is not None]
    assert stats["homing"]["n"] == len(homed) >= 2
    for axis in ("x", "y", "z"):
        values = [r[f"homing_{axis}_m"] for r in homed]
        assert stats["homing"][f"mean_{axis}_m"] == pytest.approx(statistics.fmean(values), rel=1e-9)
        assert stats["homing"][f"sigma_{axis}_m"] == pytest.approx(statistics.stdev(values), rel=1e-9)
    yaw = [r["homing_yaw_rad"] for r in homed]
    assert stats["homing"]["sigma_yaw_deg"] == pytest.approx(math.degrees(statistics.stdev(yaw)), rel=1e-9)
    times = [r["docking_time_s"] for r in rows if r["docking_time_s"] is not None]
    cuts = statistics.quantiles(times, n=20, method="inclusive")   # 5 %, 10 %, ... 95 %
    assert stats["docking_time_s"]["n"] == len(times)
    assert stats["docking_time_s"]["mean"] == pytest.approx(statistics.fmean(times), rel=1e-9)
    assert [stats["docking_time_s"][k] for k in ("p5", "p50", "p95")] == \
        pytest.approx([cuts[0], cuts[9], cuts[18]], rel=1e-9)
    assert stats["mission_time_s"]["mean"] == pytest.approx(statistics.fmean(r["sim_time_s"] for r in rows))
    assert stats["docking_attempts_mean"] == pytest.approx(sum(r["docking_attempts"] for r in rows) / RUNS)
    final = Counter(r["failure_reasons"].split(";")[-1] for r in rows if r["status"] != "SUCCESS")
    assert stats["final_failure_reasons"] == dict(final)
    for name in ("default", "tank_current"):
        mine = [r for r in rows if r["scenario"] == name]
        assert stats["by_scenario"][name]["runs"] == len(mine) == RUNS // 2
        assert stats["by_scenario"][name]["successes"] == sum(r["status"] == "SUCCESS" for r in mine)
    table = summary_table(stats)
    assert "3.76 cm" in table and f"{ok} of {RUNS}" in table
    assert f"{100 * statistics.stdev(r['homing_y_m'] for r in homed):.2f} cm" in table


def test_rows_round_trip_exactly_through_runs_csv(campaign, tmp_path: Path) -> None:
    rows = read_rows(campaign.out_dir / "runs.csv")
    path = tmp_path / "runs.csv"
    path.write_text(",".join(COLUMNS) + "\n" + "".join(format_row(r) for r in rows))
    assert read_rows(path) == rows
    assert campaign_statistics(read_rows(path)) == campaign_statistics(rows)


def test_a_run_that_raised_is_an_error_row_that_reads_back_and_is_counted(tmp_path: Path) -> None:
    # A campaign's own ERROR row (a run that raised: here its mission cannot be loaded) must read back, or
    # the campaign could never be summarised nor resumed.
    row = run_trial(str(tmp_path / "missing.yaml"), None, 7)
    assert row["status"] == "ERROR" and row["failure_reasons"].startswith("EXCEPTION_")
    path = tmp_path / "runs.csv"
    path.write_text(",".join(COLUMNS) + "\n" + format_row(row))
    (back,) = read_rows(path)
    assert back["seed"] == 7 and back["status"] == "ERROR" and back["arm_waypoints"] == 0
    stats = campaign_statistics([back])
    assert stats["runs"] == 1 and stats["successes"] == 0
    # A row written before the counts were zeros (an empty arm_waypoints) reads too.
    path.write_text(",".join(COLUMNS) + "\n" + format_row({**row, "arm_waypoints": None}))
    assert read_rows(path)[0]["arm_waypoints"] is None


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
    (["campaign", MISSION, "--runs", "2", "--out", ""], "--out: give the folder"),
    (["campaign", MISSION, "--runs", "2", "--out", "/proc/no/such"], "--out: cannot make '/proc/no/such'"),
])
def test_bad_campaign_input_is_one_line_and_exit_2(argv, message, tmp_path, capsys) -> None:
    argv = [a.replace("OUT", str(tmp_path / "out")) for a in argv]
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
    rows = read_rows(tmp_path / "runs.csv")
    assert [(r["seed"], r["status"]) for r in rows] == [(41, "SUCCESS")]   # seed 41 docks in still water
    assert code == 0 and "paper (sec. VIII)" in out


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


# A mission without docking whose runs all meet a failure and recover from it (the selector takes the
# second branch); with the final fail, each run fails too, with another reason.
RECOVERING = """mission: hover
description: no docking; a failure each run recovers from
tree:
  sequence:
    - selector:
        - fail: {reason: TIMEOUT, message: the first way out timed out}
        - wait: {duration_s: 0.5}
"""


def _recovering_campaign(tmp_path, capsys, tail: str = "") -> tuple[int, str, dict]:
    mission = tmp_path / "hover.yaml"
    mission.write_text(RECOVERING + tail)
    code = cli.main(["campaign", str(mission), "--runs", "3", "--seed", "5", "--out", str(tmp_path / "out"),
                     "--workers", "1", "--quiet"])
    return code, capsys.readouterr().out, json.loads((tmp_path / "out" / "summary.json").read_text())


def test_a_campaign_of_a_mission_without_docking_prints_no_paper_column(tmp_path, capsys) -> None:
    code, out, summary = _recovering_campaign(tmp_path, capsys)
    assert code == 0
    assert "paper" not in out and "sec. VIII" not in out and "homing" not in out
    assert out.splitlines()[0] == ("campaign of hover.yaml: 3 runs, seeds 5 to 7, perception model (the "
                                   "default of iauv campaign), scenarios the stub's default")
    assert summary["docking"] is False and summary["paper"] is None
    assert sorted(p.name for p in (tmp_path / "out").glob("*.png")) == ["starts.png"]


def test_recovered_failures_are_reported_apart_from_final_reasons(tmp_path, capsys) -> None:
    code, out, summary = _recovering_campaign(tmp_path, capsys)
    stats = summary["statistics"]
    assert stats["successes"] == 3
    assert stats["final_failure_reasons"] == {}                  # no run failed ...
    assert stats["recovered_failure_reasons"] == {"TIMEOUT": 3}  # ... each recovered from a TIMEOUT
    assert "recovered failures (runs) | TIMEOUT x3" in out and "final reason" not in out


def test_the_final_reason_of_a_failed_run_is_not_counted_as_recovered(tmp_path, capsys) -> None:
    code, out, summary = _recovering_campaign(tmp_path, capsys, "    - fail: {reason: NOT_SEATED}\n")
    stats = summary["statistics"]
    assert code == 1 and stats["successes"] == 0
    assert stats["final_failure_reasons"] == {"NOT_SEATED": 3}
    assert stats["recovered_failure_reasons"] == {"TIMEOUT": 3}
    assert "failures (final reason)   | NOT_SEATED x3" in out
    assert "recovered failures (runs) | TIMEOUT x3" in out


def test_recovered_reasons_of_a_row() -> None:
    assert recovered_reasons({"status": "SUCCESS", "failure_reasons": "PANEL_LOST;TIMEOUT"}) == \
        ["PANEL_LOST", "TIMEOUT"]
    assert recovered_reasons({"status": "FAILURE", "failure_reasons": "PANEL_LOST;PANEL_LOST"}) == \
        ["PANEL_LOST"]
    assert recovered_reasons({"status": "FAILURE", "failure_reasons": "NOT_SEATED"}) == []
    assert recovered_reasons({"status": "SUCCESS", "failure_reasons": ""}) == []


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
