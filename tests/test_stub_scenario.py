"""Scenario files and the stub's configuration files: the shipped examples load, start poses follow the
distribution, and every malformed file raises a one-line error naming file, line and column."""

import math

import numpy as np
import pytest

from iauv.errors import ConfigError, ScenarioError
from iauv.vehicles.layout import T_world_panel, load_panel
from iauv.vehicles.stub.config import load_stub_config
from iauv.vehicles.stub.scenario import SCENARIO_DIR, Fault, load_scenario, parse_scenario

PANEL_T = T_world_panel(load_panel())


def in_panel(state, T=PANEL_T):
    p = T[:3, :3].T @ (state.eta[:3] - T[:3, 3])
    return p, state.eta[5] - math.atan2(T[1, 0], T[0, 0])


@pytest.mark.parametrize("name", ["default", "tank_current"])
def test_the_shipped_example_scenarios_load(name):
    scenario = load_scenario(SCENARIO_DIR / f"{name}.yaml")
    assert scenario.name == name
    assert scenario.seed is not None
    state = scenario.draw_start(np.random.default_rng(scenario.seed))
    p, _ = in_panel(state)
    assert -6.0 < p[0] < -2.0          # in front of the panel


def test_the_tank_current_example_switches_the_tank_thruster_on():
    scenario = load_scenario(SCENARIO_DIR / "tank_current.yaml")
    assert scenario.currents.tank_thruster is not None and scenario.currents.tank_thruster.enabled
    assert scenario.currents.tank_thruster.setpoint_range == [0.3, 0.7]
    assert scenario.currents.tank_thruster.redraw_period_s == 20.0


def test_uniform_start_poses_stay_inside_the_box_in_the_panel_frame():
    scenario = parse_scenario(
        "name: box\nstart:\n  yaw_from: frame\n  x_m: {uniform: [-4.0, -3.0]}\n"
        "  y_m: {uniform: [-0.5, 0.5]}\n  z_m: 0.25\n  yaw_rad: {uniform: [-0.1, 0.1]}\n")
    rng = np.random.default_rng(0)
    points = []
    for _ in range(400):
        p, yaw = in_panel(scenario.draw_start(rng))
        points.append([p[0], p[1], p[2], yaw])
    points = np.array(points)
    assert points[:, 0].min() >= -4.0 and points[:, 0].max() <= -3.0
    assert points[:, 1].min() >= -0.5 and points[:, 1].max() <= 0.5
    assert np.all(points[:, 2] == pytest.approx(0.25))
    assert np.abs(points[:, 3]).max() <= 0.1 + 1e-12
    assert points[:, 0].max() - points[:, 0].min() > 0.9     # it does spread over the box


def test_gaussian_start_axes_have_the_given_mean_and_std():
    scenario = parse_scenario("name: g\nstart: {frame: world, yaw_from: frame, x_m: {mean: 1.0, std: 0.2},"
                              " y_m: 0.0, z_m: 2.0, yaw_rad: 0.0}\n")
    rng = np.random.default_rng(1)
    xs = np.array([scenario.draw_start(rng).eta[0] for _ in range(4000)])
    assert xs.mean() == pytest.approx(1.0, abs=0.02)
    assert xs.std() == pytest.approx(0.2, rel=0.05)


def test_by_default_the_start_yaw_looks_at_the_panel():
    scenario = parse_scenario("name: look\nstart: {y_m: {uniform: [-2.0, 2.0]}, yaw_rad: 0.0}\n")
    rng = np.random.default_rng(2)
    for _ in range(50):
        s = scenario.draw_start(rng)
        to_panel = PANEL_T[:2, 3] - s.eta[:2]
        assert s.eta[5] == pytest.approx(math.atan2(to_panel[1], to_panel[0]), abs=1e-9)


def test_the_start_follows_the_panel_override():
    scenario = parse_scenario("name: moved\npanel: {position_m: [0.0, 2.0, 2.5], yaw_rad: 1.5707963}\n"
                              "start: {x_m: -3.0, y_m: 0.0, z_m: 0.0, yaw_rad: 0.0}\n")
    s = scenario.draw_start(np.random.default_rng(0))
    assert s.eta[:3] == pytest.approx([0.0, -1.0, 2.5], abs=1e-6)   # 3 m in front of a panel facing east
    assert s.eta[5] == pytest.approx(math.pi / 2, abs=1e-6)


def test_faults_are_parsed_with_their_triggers_and_locations():
    scenario = parse_scenario(
        "name: f\nfaults:\n"
        "  - {kind: thruster_failure, at_s: 30.0, duration_s: 5.0, params: {thruster: surge_port}}\n"
        "  - kind: camera_blackout\n    when: {node_started: Homing, after_s: 2.0}\n"
        "    params: {camera: front}\n"
        "  - {kind: valve_stuck, at_s: 0.0}\n", "f.yaml")
    timed, triggered = scenario.timed_faults, scenario.triggered_faults
    assert [f.kind for f in timed] == ["thruster_failure", "valve_stuck"]
    assert timed[0].params["thruster"] == "surge_port" and timed[0].duration_s == 5.0
    assert triggered[0].node_started == "Homing" and triggered[0].after_s == 2.0
    assert triggered[0].matches("camera_blackout", camera="front")
    assert not triggered[0].matches("camera_blackout", camera="stereo")
    assert timed[0].where() == "f.yaml:3:5"


BAD_SCENARIOS = [
    # (text, line of the error, words the message must contain)
    ("name: x\nstart: {x_m: [1, 2\n", 3, "invalid YAML"),
    ("name: x\nseeds: 3\n", 2, "unknown key 'seeds'"),
    ("name: x\nstart:\n  x_m: {uniform: [-1, 1]}\n  pitch_rad: 0.1\n", 4, "unknown key 'pitch_rad'"),
    ("name: x\nseed: three\n", 2, "valid integer"),
    ("name: x\nseed: -1\n", 2, "'seed' must be >= 0"),
    ("name: x\nstart:\n  x_m: {uniform: [1.0, -1.0]}\n", 3, "low <= high"),
    ("name: x\nstart:\n  x_m: 2e-1\n", 3, "got the text '2e-1' (YAML reads 2e-1 as text: write a '.'"),
    ("name: x\nstart:\n  y_m: left\n", 3, "must be a number or a mapping of uniform/mean/std"),
    ("name: x\nstart:\n  y_m: {mean: 0.0, std: -0.1}\n", 3, "'start.y_m.std' must be >= 0"),
    ("name: x\ncurrents:\n  constant_ned_mps: [0.1, 0.0]\n", 3, "at least 3"),
    ("name: x\ncurrents:\n  constant_ned_mps: [30.0, 40.0, 0.0]\n", 3, "a current of 50 m/s: at most 5 m/s"),
    ("name: x\ncurrents:\n  tank_thruster: {setpoint_range: [0.2, 1.5]}\n", 3, "must be <= 1"),
    ("name: x\nsensors:\n  dvl: {velocity_std_mps: -1.0}\n", 3, "velocity_std_mps' must be >= 0"),
    ("name: x\nsensors:\n  sonar: {rate_hz: 1.0}\n", 3, "unknown key 'sonar'"),
    ("name: x\nfaults:\n  - {kind: meteor, at_s: 3.0}\n", 3, "kind"),
    ("name: x\nfaults:\n  - {kind: sensor_dropout, params: {sensor: dvl}}\n", 3,
     "exactly one of 'at_s' or 'when'"),
    ("name: x\nfaults:\n  - {kind: sensor_dropout, at_s: -2.0, params: {sensor: dvl}}\n", 3,
     "'faults.0.at_s' must be >= 0"),
    ("name: x\nfaults:\n  - kind: sensor_dropout\n    at_s: 1.0\n    params: {sensor: sonar}\n", 5,
     "faults.0 (sensor_dropout) params"),
    ("name: x\nfaults:\n  - kind: panel_moved\n    at_s: 1.0\n    params: {delta_pos: [0, 0, 0]}\n", 5,
     "unknown key 'delta_pos'"),
    ("name: x\nfaults:\n  - {kind: current_gust, at_s: 1.0, params: {force_ned_n: [1, 0, 0]}}\n", 3,
     "needs 'duration_s'"),
    ("name: x\nfaults:\n  - {kind: depth_spike, when: {after_s: 1.0}, params: {offset_m: 1.0}}\n", 3,
     "node_started"),
    ("seed: 1\n", 1, "missing required key 'name'"),
]


@pytest.mark.parametrize(("text", "line", "words"), BAD_SCENARIOS)
def test_a_malformed_scenario_raises_a_located_one_line_error(text, line, words):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.yaml")
    message = str(info.value)
    assert message.startswith(f"bad.yaml:{line}:")
    assert words in message
    assert "\n" not in message


def test_a_missing_scenario_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.yaml")


def test_a_scenario_file_on_disk_reports_its_path(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("name: s\nfaults:\n  - {kind: sensor_dropout, at_s: 1.0, params: {sensor: 7}}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}:3:")


def test_faults_built_in_code_are_validated():
    assert Fault.make("thruster_failure", {"thruster": 2}).params["thruster"] == 2
    with pytest.raises(ScenarioError, match="unknown fault kind"):
        Fault.make("meteor")
    with pytest.raises(ScenarioError, match="camera"):
        Fault.make("camera_blackout", {"camera": "rear"})


# -------------------------------------------------------------------------------------------------------
# The stub's configuration files


def test_the_shipped_configuration_loads_with_the_papers_numbers():
    cfg = load_stub_config()
    assert cfg.tank.size_m == [16.0, 8.0, 5.0]
    assert cfg.tank.thruster.setpoint_range == [0.3, 0.7] and cfg.tank.thruster.redraw_period_s == 20.0
    assert cfg.tank.thruster.max_thrust_n == pytest.approx(14 * 9.80665, rel=1e-3)
    assert cfg.sensors.dvl.rate_hz == 5.0 and cfg.sensors.ahrs.rate_hz == 20.0
    assert cfg.sensors.ahrs.yaw_std_rad == pytest.approx(math.radians(0.5), rel=0.01)
    assert cfg.sensors.gps.std_m == 0.5 and cfg.sensors.depth.std_m == 0.01


BAD_CONFIGS = [
    ("sensors.yaml", "dvl: {rate_hz: 5.0, velocity_std_mps: 0.003}\nahrs: [1, 2\n", "invalid YAML"),
    ("sensors.yaml", "dvl: {rate_hz: 5.0, velocity_std_mps: 0.003, bias: 1}\n", "unknown key 'bias'"),
    ("sensors.yaml", "dvl: {rate_hz: fast, velocity_std_mps: 0.003}\n", "valid number"),
    ("sensors.yaml", "dvl: {rate_hz: 0.0, velocity_std_mps: 0.003}\n", "'dvl.rate_hz' must be > 0"),
    ("tank.yaml", "size_m: [16.0, 8.0]\n", "at least 3"),
    ("tank.yaml", "physics: {dt_s: 0.5}\n", "'physics.dt_s' must be <= 0.1"),
]


@pytest.mark.parametrize(("name", "text", "words"), BAD_CONFIGS)
def test_a_malformed_configuration_file_raises_a_located_config_error(tmp_path, name, text, words):
    good = (load_stub_config.__globals__["CONFIG_DIR"] / name).read_text()
    path = tmp_path / name
    # Replace the top-level section the bad text defines, keep the rest of the shipped file.
    key = text.split(":", 1)[0]
    kept = []
    skipping = False
    for line in good.splitlines():
        if line.startswith(key + ":"):
            skipping = True
            continue
        if skipping and (line.startswith(" ") or not line.strip()):
            continue
        skipping = False
        kept.append(line)
    path.write_text(text + "\n".join(kept) + "\n")
    with pytest.raises(ConfigError) as info:
        load_stub_config(tmp_path)
    message = str(info.value)
    assert message.startswith(f"{path}:")
    assert message.split(":")[1].isdigit()
    assert words in message and "\n" not in message


# -------------------------------------------------------------------------------------------------------
# Fuzzing: whatever the file holds, the parser answers with a scenario or a located ScenarioError


_KEYS = ["name", "seed", "start", "frame", "x_m", "uniform", "mean", "std", "currents", "constant_ned_mps",
         "tank_thruster", "enabled", "sensors", "dvl", "rate_hz", "panel", "position_m", "yaw_rad", "faults",
         "kind", "at_s", "when", "node_started", "duration_s", "params", "sensor", "thruster", "bogus"]


def _documents():
    from hypothesis import strategies as st

    scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 30), st.floats(-10, 10, allow_nan=False),
                        st.sampled_from(["dvl", "front", "sensor_dropout", "panel", "x", ""]))
    values = st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(_KEYS), inner, max_size=4)),
        max_leaves=12)
    docs = st.dictionaries(st.sampled_from(_KEYS), values, max_size=6)
    return st.one_of(docs, docs.map(lambda d: {**d, "name": "fuzz"}))   # half of them get past 'name'


def test_arbitrary_documents_give_a_scenario_or_a_located_scenario_error():
    pytest.importorskip("hypothesis")
    import yaml
    from hypothesis import given, settings

    @settings(max_examples=300, deadline=None)
    @given(_documents())
    def check(doc):
        text = yaml.safe_dump(doc)
        try:
            parse_scenario(text, "fuzz.yaml")
        except ScenarioError as exc:
            assert str(exc).startswith("fuzz.yaml:") and "\n" not in str(exc)

    check()
