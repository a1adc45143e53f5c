"""Recoverable transients end in SUCCESS on the bundled missions (issue: the red-team fault table).

- A 5 s depth spike at the start: the panel is mapped from the spiked depth; when the reading comes back
  the filter forces it through its gate and moves the mapped panel with the vehicle, and a few detections
  disagreeing with the map right after such a transient map the panel again (estimators/ekf.yaml,
  remap_after_transient_rejections). Seeds 305 and 308 failed all three attempts before.
- A 10 s AHRS dropout before mapping is ridden out.
- A panel that moves during homing is mapped again by the filter once its detections keep disagreeing
  with the map (remap_after_rejections).

Each runs through ``iauv run`` with a scenario file of ``tests/data/scenarios``, on seeds the suite uses
nowhere else. Without any transient, the transient handling never acts (a normal run is unchanged).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "tests" / "data" / "scenarios"

CASES = [
    ("dock", "depth_spike_at_start", 305),
    ("dock", "depth_spike_at_start", 308),
    ("triton", "depth_spike_at_start", 305),
    ("dock", "ahrs_dropout_before_mapping", 305),
    ("dock", "panel_moved_during_homing", 305),
    ("triton", "panel_moved_during_homing", 308),
]


@pytest.mark.parametrize(("mission", "scenario", "seed"), CASES)
def test_a_recoverable_transient_ends_in_success(mission, scenario, seed, capsys):
    code = main(["run", str(ROOT / "missions" / f"{mission}.yaml"), "--scenario",
                 str(SCENARIOS / f"{scenario}.yaml"), "--seed", str(seed), "--perception", "model", "--quiet",
                 "--json", "-"])
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "SUCCESS", summary["failures"]
    assert code == 0
    assert summary["dockings"] and summary["dockings"][-1]["status"] == "SUCCESS"


def test_the_depth_spike_is_put_right_by_the_filter_not_by_luck():
    """The filter saw the transient (forced depth updates moved the mapped panel) and ends with the panel
    mapped where it is: within 5 cm of the truth in depth."""
    run = assemble(RunSpec(mission=ROOT / "missions" / "dock.yaml",
                           scenario=SCENARIOS / "depth_spike_at_start.yaml", seed=305, perception="model"))
    result = run.run()
    assert result.status == "SUCCESS"
    ekf = run.vehicle.stack.navigation.ekf
    assert ekf.map_shifts >= 1 and ekf.forced_updates >= 1
    panel_z_m = run.vehicle.truth()["panel"]["position_m"][2]
    assert abs(ekf.x[8, 0] - panel_z_m) < 0.05


# triton at seed 306 remapped the panel in its final undocking until the filter took back the DVL readings
# it rejected when the probes hit the seats (estimators/ekf_slam.py, "A rejected DVL streak that was real"):
# the estimate docked 13 cm deeper than the seats and disagreed with the camera once it backed out.
@pytest.mark.parametrize("mission", ["dock", "triton"])
def test_without_a_transient_the_map_is_never_moved_or_remade(mission):
    run = assemble(RunSpec(mission=ROOT / "missions" / f"{mission}.yaml", seed=306, perception="model"))
    assert run.run().status == "SUCCESS"
    ekf = run.vehicle.stack.navigation.ekf
    assert ekf.map_shifts == 0 and ekf.remaps == 0 and not ekf.map_in_doubt


@pytest.mark.parametrize("seed", [300, 304, 307])
def test_a_docked_estimate_is_at_the_seats_it_hit(seed):
    # The probes hitting the seats stop the vehicle within a tenth of a second; the DVL readings at zero
    # the gate rejects there are taken back (estimators/ekf_slam.py). Before, the estimate coasted on and
    # docked 12-16 cm deeper than the seats on these seeds; now the stop between two 5 Hz readings is left.
    run = assemble(RunSpec(mission=ROOT / "missions" / "dock.yaml", seed=seed, perception="model"))
    assert run.run().status == "SUCCESS"
    est = run.vehicle.navigation.estimate()
    lm = est.landmark
    yaw = float(lm.rpy_rad[2])
    d = np.asarray(est.position_m) - np.asarray(lm.position_m)
    estimated_x_m = math.cos(yaw) * d[0] + math.sin(yaw) * d[1]        # body origin along the panel's axis
    true_x_m = run.vehicle.truth()["vehicle"]["in_panel"]["position_m"][0]
    assert abs(estimated_x_m - true_x_m) < 0.05
