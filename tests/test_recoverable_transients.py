"""Recoverable transients end in SUCCESS on the bundled docking mission: a panel that moves during homing
is mapped again by the filter once its detections keep disagreeing with the map (ekf.yaml
remap_after_rejections), and a 10 s AHRS dropout before mapping is ridden out."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from iauv.tools.cli import main

ROOT = Path(__file__).resolve().parents[1]

TRANSIENTS = {
    "panel_moved": "  - {kind: panel_moved, when: {node_started: Homing, after_s: 1.0},\n"
                   "     params: {delta_position_m: [0.0, 0.3, 0.0], delta_yaw_rad: 0.1}}\n",
    "ahrs_dropout": "  - {kind: sensor_dropout, at_s: 0.0, duration_s: 10.0, params: {sensor: ahrs}}\n",
}


@pytest.mark.parametrize("name", sorted(TRANSIENTS))
def test_a_recoverable_transient_ends_in_success(name, tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"name: {name}\nfaults:\n{TRANSIENTS[name]}", encoding="utf-8")
    code = main(["run", str(ROOT / "missions" / "dock.yaml"), "--scenario", str(scenario), "--perception",
                 "model", "--quiet", "--json", "-"])
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "SUCCESS", summary["failures"]
    assert code == 0
