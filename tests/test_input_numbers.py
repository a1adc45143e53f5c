"""Numbers are validated where they are read: finite, of the right type, within their unit's magnitude,
ranges ordered; missions, scenarios and configuration alike (iauv.numbers, strict validation)."""

from __future__ import annotations

import re

import pytest

from iauv.errors import ConfigError, MissionError, ScenarioError
from iauv.executive.loader import parse_mission
from iauv.numbers import UNIT_BOUNDS, first_out_of_range
from iauv.tools.cli import main
from iauv.vehicles.stub.scenario import parse_scenario
from iauv.yamlsrc import config_loader


def assert_located(message: str, expected: str) -> None:
    """``message`` is ``expected`` with COL a column number (the exact columns are checked in
    test_mission_errors; here the point is the line, the message and that there is a column)."""
    pattern = re.escape(expected).replace("COL", r"\d+")
    assert re.match(pattern, message), message
    assert "\n" not in message


@pytest.mark.parametrize(
    ("node", "expected"),
    [
        ("{push: {force_n: 1.0e+9}}", "<mission>:2:COL: push: 'force_n' = 1e+09 is out of range"),
        ("{wait: {duration_s: '5'}}", "<mission>:2:COL: wait: 'duration_s': Input should be a valid number"),
        ("{wait: {duration_s: true}}", "<mission>:2:COL: wait: 'duration_s': Input should be a valid number"),
        ("{retry: {attempts: true, child: {succeed: }}}", "<mission>:2:COL: retry: 'attempts': Input should"),
        ("{timeout: {timeout_s: 1.0e+300, child: {succeed: }}}",
         "<mission>:2:COL: timeout: 'timeout_s' = 1e+300"),
        ("{move_away: {random: true, x_range_m: [3.0, -3.0]}}",
         "<mission>:2:COL: move_away: 'x_range_m' must be [low, high] with low <= high"),
        ("{go_to_approach_waypoint: {max_surge_mps: 1.0e+5}}",
         "<mission>:2:COL: go_to_approach_waypoint: 'max_surge_mps' = 100000 is out of range"),
    ],
)
def test_bad_numbers_in_missions_are_located_errors(node, expected):
    with pytest.raises(MissionError) as info:
        parse_mission(f"mission: m\ntree: {node}\n")
    assert_located(str(info.value), expected)


def test_a_bad_number_reached_through_a_parameter_names_the_parameter():
    text = ("mission: m\nparameters:\n  f: {type: float, default: 1.0e+200}\n"
            "tree: {push: {force_n: $f}}\n")
    with pytest.raises(MissionError, match=r"<mission>:4:24: push: 'force_n' = 1e\+200 .* \(from \$f\)"):
        parse_mission(text)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("seed: true\n", "s.yaml:2:COL: 'seed': Input should be a valid integer"),
        ("start: {x_m: {mean: 1.0e+200}}\n", "s.yaml:2:COL: 'mean' = 1e+200 is out of range"),
        ("start: {yaw_rad: 1.0e+9}\n", "s.yaml:2:COL: 'yaw_rad' = 1e+09 is out of range"),
        ("start: {x_m: {uniform: [1.0, -1.0]}}\n", "s.yaml:2:COL: 'uniform' must be [low, high]"),
        ("currents: {constant_ned_mps: [1.0e+30, 0, 0]}\n", "s.yaml:2:COL: 'constant_ned_mps' = 1e+30"),
        ("sensors: {dvl: {rate_hz: '5'}}\n", "s.yaml:2:COL: 'sensors.dvl.rate_hz': Input should be a valid"),
        ("panel: {position_m: [.nan, 0, 0]}\n", "s.yaml:2:COL: non-finite number"),
        ("faults:\n  - {kind: thruster_failure, at_s: 1, params: {thruster: true}}\n",
         "s.yaml:3:COL: faults.0 (thruster_failure) params:"),
        ("faults:\n  - {kind: depth_spike, at_s: 1, duration_s: '5', params: {offset_m: 1}}\n",
         "s.yaml:3:COL: 'faults.0.duration_s': Input should be a valid number"),
    ],
)
def test_bad_numbers_in_scenarios_are_located_errors(text, expected):
    with pytest.raises(ScenarioError) as info:
        parse_scenario("name: s\n" + text, "s.yaml")
    assert_located(str(info.value), expected)


def test_configuration_numbers_are_held_to_the_same_rules(tmp_path):
    from iauv.vehicles.layout import Mount

    path = tmp_path / "mount.yaml"
    path.write_text("position_m: [0.1, 0.0, 1.0e+12]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"mount\.yaml:1:24: 'position_m' = 1e\+12 is out of range"):
        config_loader(Mount, path)()


def test_every_unit_bound_is_far_above_the_bundled_values_and_the_bundled_files_pass():
    # The bundled missions and configuration load under the bounds (they are loaded by other tests too);
    # a value just inside the bound of a unit passes, one just outside does not.
    for unit, bound in UNIT_BOUNDS.items():
        assert first_out_of_range({f"x_{unit}": bound}) is None
        assert first_out_of_range({f"x_{unit}": bound * 1.01}) is not None
    assert main(["check", "missions/triton.yaml", "missions/dock.yaml"]) == 0


@pytest.mark.parametrize("value", ["1e400", "nan", "inf", "-1", "1e300"])
def test_out_of_range_command_line_durations_exit_2(value, capsys):
    assert main(["run", "--timeout-s", value]) == 2
    err = capsys.readouterr().err
    assert "invalid duration" in err and err.count("\n") == 1
