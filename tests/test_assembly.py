"""One run assembly: ``iauv run``, a campaign, the pytest plugin's trial and a replay build the same run
from the same mission, scenario and seed, node-triggered scenario faults included."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from iauv.tools import cli
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.campaign import CampaignSpec, read_rows, run_campaign
from iauv.tools.pytest_plugin import MissionTrial
from iauv.tools.replay import replay

ROOT = Path(__file__).resolve().parents[1]
DOCK = ROOT / "missions" / "dock.yaml"

# The front camera goes dark one second into the first homing, for four seconds: the guard aborts that
# attempt (PANEL_LOST) and the retry docks.
BLACKOUT = """\
name: homing_blackout_4s
faults:
  - kind: camera_blackout
    when: {node_started: Homing, after_s: 1.0}
    duration_s: 4.0
    params: {camera: front}
"""


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "blackout.yaml"
    path.write_text(BLACKOUT, encoding="utf-8")
    return path


def _cli_summary(tmp_path: Path, scenario: Path, seed: int) -> dict:
    out = tmp_path / "run.json"
    code = cli.main(["run", str(DOCK), "--scenario", str(scenario), "--seed", str(seed), "--perception",
                     "model", "--quiet", "--json", str(out)])
    summary = json.loads(out.read_text(encoding="utf-8"))
    assert code == (0 if summary["status"] == "SUCCESS" else 1)
    return summary


def test_iauv_run_and_a_one_run_campaign_agree_on_a_scenario_with_a_node_triggered_fault(tmp_path, scenario):
    seed = 5
    summary = _cli_summary(tmp_path, scenario, seed)
    reasons = [f["reason"] for f in summary["failures"]]
    attempts = sum(d["attempts"] for d in summary["dockings"])
    assert "PANEL_LOST" in reasons and attempts == 2     # the fault fired, and the retry recovered

    spec = CampaignSpec(mission=str(DOCK), scenarios=(str(scenario),), perception="model", first_seed=seed)
    run_campaign(spec, 1, tmp_path / "campaign", workers=1, progress=False, plots=False)
    [row] = read_rows(tmp_path / "campaign" / "runs.csv")
    assert row["status"] == summary["status"]
    assert row["failure_reasons"] == ";".join(reasons)
    assert row["docking_attempts"] == attempts
    assert row["sim_time_s"] == pytest.approx(summary["sim_time_s"], abs=1e-9)


def test_the_pytest_plugins_trial_and_a_recorded_run_fire_the_scenarios_node_triggered_faults(tmp_path,
                                                                                          scenario):
    seed = 5
    summary = _cli_summary(tmp_path, scenario, seed)
    trial = MissionTrial(str(DOCK), scenario=scenario, seed=seed, perception="model")
    trial.run()
    assert [f["reason"] for f in trial.summary["failures"]] == [f["reason"] for f in summary["failures"]]
    assert [fault.kind for _, fault in trial.fired] == ["camera_blackout"]

    log = tmp_path / "run.mcap"
    recorded = assemble(RunSpec(DOCK, scenario=scenario, seed=seed, perception="model", log_path=log))
    result = recorded.run()
    assert result.summary["failures"] == summary["failures"]
    assert replay(log).identical


def test_a_bad_scenario_is_refused_before_the_vehicle_is_built(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nfaults:\n  - kind: no_such_fault\n    at_s: 1.0\n", encoding="utf-8")
    built = []
    code = cli.main(["run", str(DOCK), "--scenario", str(bad), "--quiet"],
                    vehicle_factory=lambda *a, **k: built.append(a))
    assert code == 2 and built == []
