"""``forget_panel``: the panel unmapped through the vehicle's navigation, mapped afresh by the next
``map_panel``; recorded and replayed as an output of the tree; refused where the navigator cannot unmap."""

from __future__ import annotations

from pathlib import Path

from test_runner import FakeVehicle, run

from iauv.executive.loader import load_mission
from iauv.ros.cola2_vehicle import Cola2Vehicle
from iauv.ros.cola2_vehicle import _Navigation as Cola2Navigation
from iauv.tools import replay as replay_module
from iauv.tools.assembly import RunSpec, assemble
from iauv.tools.recorder import read_log

REMAP = Path(__file__).parent / "data" / "missions" / "branches" / "remap.yaml"


def test_a_forgotten_panel_is_mapped_again_from_a_new_detection_and_the_log_replays(tmp_path):
    path = tmp_path / "remap.mcap"
    run_ = assemble(RunSpec(load_mission(REMAP), seed=1, perception="model", log_path=path))
    result = run_.run()
    assert result.status == "SUCCESS"
    trace = read_log(path).trace
    assert trace.statuses("forget_panel") == ["SUCCESS"]
    # Mapped, the second map_panel would succeed at its first tick, never RUNNING; unmapped, it waits for a
    # detection (one more tick here: the panel is in view).
    started_s = trace.first_time_s("Map again")
    mapped_s = trace.first_time_s("Map again", "SUCCESS")
    assert started_s is not None and mapped_s is not None and mapped_s - started_s >= 0.1
    outputs = [method for tick in trace.ticks for method, _ in tick.get("outputs") or ()]
    assert outputs.count("navigation.forget_panel") == 1
    assert replay_module.main([str(path), "--verify"]) == 0


class _Unheard:
    """A ROS publisher nobody subscribes to."""

    def get_num_connections(self) -> int:
        return 0

    def publish(self, msg: object) -> None:
        raise AssertionError("published to nobody")


def test_a_navigator_that_cannot_unmap_fails_the_behaviour_with_not_supported():
    # The cola2 adapter's forget_panel where nothing serves iauv/navigation/forget_landmark (cola2's own
    # navigator); the served stub's unmapping over a real roscore: tests/test_ros_end_to_end.py.
    cola2 = object.__new__(Cola2Vehicle)
    cola2._pub_forget, cola2.namespace = _Unheard(), "/girona500"
    vehicle = FakeVehicle()
    vehicle.navigation.forget_panel = Cola2Navigation(cola2).forget_panel
    _, result, _ = run("mission: m\ntree: {forget_panel: {}}\n", vehicle)
    assert result.status == "FAILURE"
    (failure,) = result.report.failures
    assert failure.reason == "NOT_SUPPORTED"
    assert "/girona500/iauv/navigation/forget_landmark" in failure.message
