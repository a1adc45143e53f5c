"""Missions over ROS 1 end to end: ``iauv run --vehicle ros`` against ``iauv sim --ros`` through a real
``roscore``, in both modes (``cola2``: the stub's vehicle stack behind cola2's topics; ``devices``: iauv's
vehicle stack in the executive over the stub's raw sensor and actuator topics), compared with the
in-process run of the same seed (docs/ros.md says what differs and why).

Each test starts the served stub and the executive as child processes and stops them; the roscore is the
session's (tests/ros_master.py). The in-process runs are made once per mission and arguments.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from ros_master import IAUV, ROOT, require_ros, roscore, start_iauv, stop  # noqa: F401 (fixture)

from iauv.ros import topics
from iauv.ros.cola2_vehicle import WIRE_EXPIRY_S
from iauv.ros.devices import COMMAND_EXPIRY_S
from iauv.ros.messages import load_messages
from iauv.ros.messages import require_ros as ros_modules
from iauv.tools.cli import main

DOCK = "missions/dock.yaml"
TRITON = "missions/triton.yaml"
BLACKOUT = "tests/data/scenarios/front_blackout_during_homing.yaml"
REMAP = ROOT / "tests" / "data" / "missions" / "branches" / "remap.yaml"
RATE = "10"                    # simulated seconds per wall second for the served stub
CONTROL_PERIOD_S = 0.1         # the stub's controller runs at 10 Hz (stack/stack.yaml)
PHYSICS_STEP_S = 0.05          # the served stub publishes /clock once per physics step

MODES = ("cola2", "devices")

pytestmark = pytest.mark.usefixtures("roscore")


@contextmanager
def served_stub(tmp_path: Path, *args: str, rate: str = RATE,
                mode: str = "cola2") -> Iterator[subprocess.Popen]:
    proc = start_iauv("sim", "--ros", "--ros-mode", mode, "--rate", rate, *args,
                      log_path=tmp_path / "sim.log")
    try:
        yield proc
    finally:
        stop(proc)


_IN_PROCESS: dict[tuple[str, ...], tuple[int, dict]] = {}


def run_in_process(tmp_path: Path, mission: str, *args: str) -> tuple[int, dict]:
    key = (mission, *args)
    if key not in _IN_PROCESS:
        out = tmp_path / "in_process.json"
        code = main(["run", mission, *args, "--json", str(out), "--quiet"])
        _IN_PROCESS[key] = (code, json.loads(out.read_text()))
    return _IN_PROCESS[key]


def run_over_ros(tmp_path: Path, mission: str, sim_args: tuple[str, ...],
                 mode: str = "cola2") -> tuple[int, dict]:
    out = tmp_path / "ros.json"
    perception = sim_args[sim_args.index("--perception") + 1] if "--perception" in sim_args else "model"
    with served_stub(tmp_path, *sim_args, mode=mode):
        done = subprocess.run([sys.executable, "-c", IAUV, "run", mission, "--vehicle", "ros", "--ros-mode",
                               mode, "--perception", perception, "--json", str(out), "--quiet"], cwd=ROOT,
                              capture_output=True, text=True, timeout=900)
    assert out.is_file(), done.stderr[-3000:] + (tmp_path / "sim.log").read_text()[-3000:]
    return done.returncode, json.loads(out.read_text())


def phases(summary: dict) -> list[tuple[str, str]]:
    return [(p["name"], p["status"]) for p in summary["phases"]]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("mission", [DOCK, TRITON])
def test_a_mission_over_ros_succeeds_with_the_outcome_and_phases_of_the_in_process_run(tmp_path, mission,
                                                                                      mode):
    seed = ("--seed", "1", "--perception", "model")
    code, local = run_in_process(tmp_path, mission, *seed)
    ros_code, remote = run_over_ros(tmp_path, mission, seed, mode)
    assert code == ros_code == 0, remote["failures"]
    assert remote["status"] == local["status"] == "SUCCESS"
    assert phases(remote) == phases(local)
    assert [d["status"] for d in remote["dockings"]] == [d["status"] for d in local["dockings"]]


def test_the_dock_mission_on_camera_images_over_ros_in_devices_mode_succeeds_as_in_process(tmp_path):
    """The stack's image detectors in the executive, on the served cameras' sensor_msgs/Image frames."""
    seed = ("--seed", "1", "--perception", "images")
    code, local = run_in_process(tmp_path, DOCK, *seed)
    ros_code, remote = run_over_ros(tmp_path, DOCK, seed, "devices")
    assert code == ros_code == 0, remote["failures"]
    assert remote["status"] == local["status"] == "SUCCESS"
    assert phases(remote) == phases(local)
    assert [d["status"] for d in remote["dockings"]] == [d["status"] for d in local["dockings"]]


@pytest.mark.parametrize("mode", MODES)
def test_a_camera_blackout_during_homing_over_ros_gives_the_panel_lost_branch_of_the_in_process_run(
        tmp_path, mode):
    args = ("--seed", "1", "--perception", "model", "--scenario", BLACKOUT)
    code, local = run_in_process(tmp_path, DOCK, *args)
    ros_code, remote = run_over_ros(tmp_path, DOCK, args, mode)
    reasons = [f["reason"] for f in remote["failures"]]
    assert "PANEL_LOST" in reasons
    assert reasons == [f["reason"] for f in local["failures"]]
    assert phases(remote) == phases(local)
    assert ros_code == code and remote["status"] == local["status"]


class Watch:
    """This process's own node: the served stub's clock and thruster setpoints as they arrive (cola2 mode:
    what its controller commands, on thrusters_data; devices mode: what its thrusters apply, on
    iauv/thrusters/status)."""

    def __init__(self, mode: str = "cola2") -> None:
        self.ros = ros = ros_modules()
        msgs = load_messages()
        if not ros.rospy.core.is_initialized():
            ros.rospy.init_node("iauv_tests", anonymous=True, disable_signals=True)
        self.lock = threading.Lock()
        self.clock_s = 0.0
        self.setpoints: list[tuple[float, float]] = []    # (stamp, max |setpoint|)
        watched = (topics.THRUSTERS_DATA, msgs.cola2.Setpoints) if mode == "cola2" else \
            (topics.THRUSTER_STATUS, msgs.iauv.ThrusterStatus)
        self.subs = [
            ros.rospy.Subscriber("/clock", ros.rosgraph_msgs.Clock, self._on_clock, queue_size=100),
            ros.rospy.Subscriber(watched[0].resolve(""), watched[1], self._on_sp, queue_size=100),
        ]

    def _on_clock(self, msg) -> None:
        with self.lock:
            self.clock_s = msg.clock.to_sec()

    def _on_sp(self, msg) -> None:
        with self.lock:
            self.setpoints.append((msg.header.stamp.to_sec(), max((abs(x) for x in msg.setpoints),
                                                                 default=0.0)))

    def close(self) -> None:
        for sub in self.subs:
            sub.unregister()


def wait_for_line(proc: subprocess.Popen, pattern: str, timeout_s: float = 300.0) -> None:
    deadline = time.monotonic() + timeout_s
    for line in proc.stderr:
        if re.search(pattern, line):
            return
        if time.monotonic() > deadline:
            break
    raise AssertionError(f"the executive never printed '{pattern}'")


@pytest.mark.parametrize("mode", MODES)
def test_an_executive_killed_mid_push_leaves_the_served_stub_with_zero_thrust_within_the_request_expiry(
        tmp_path, mode):
    watch = Watch(mode)
    try:
        with served_stub(tmp_path, "--seed", "1", "--perception", "model", rate="4", mode=mode):
            executive = start_iauv("run", DOCK, "--vehicle", "ros", "--ros-mode", mode)
            try:
                wait_for_line(executive, r"phase Push started")
                time.sleep(0.3)                                     # mid-push, in wall time
                with watch.lock:
                    now_s = watch.clock_s
                    pushing = [m for t, m in watch.setpoints if now_s - 0.3 <= t <= now_s]
                executive.send_signal(signal.SIGKILL)
                executive.wait()
                with watch.lock:
                    kill_s = watch.clock_s        # the executive is dead by this time
            finally:
                stop(executive)
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline:
                with watch.lock:
                    if watch.clock_s > kill_s + 2.0:
                        break
                time.sleep(0.05)
            with watch.lock:
                after = [(t, m) for t, m in watch.setpoints if t > kill_s]
    finally:
        watch.close()
    assert executive.returncode == -signal.SIGKILL
    assert pushing and max(pushing) > 0.05            # the thrusters were pushing when it was killed
    zero_at = [t for t, m in after if m == 0.0]
    assert zero_at, "thrust never dropped to zero after the executive died"
    # cola2 mode: the last request was sent before the executive died; the stub applies it at its next
    # physics step, drops it WIRE_EXPIRY_S later and zeroes the setpoints at the controller's next update
    # (one control period). devices mode: the stub holds the last setpoints COMMAND_EXPIRY_S, then applies
    # zero at its next step. This process's view of the clock lags the stub's by up to one /clock message
    # (one step).
    bound_s = (WIRE_EXPIRY_S + CONTROL_PERIOD_S if mode == "cola2" else COMMAND_EXPIRY_S + PHYSICS_STEP_S) \
        + 2 * PHYSICS_STEP_S
    assert zero_at[0] - kill_s <= bound_s + 1e-6
    assert all(m == 0.0 for t, m in after if t >= zero_at[0])     # and it stays zero


@pytest.mark.parametrize("mode", MODES)
def test_a_panel_unmapped_over_ros_is_mapped_again_from_a_new_detection(tmp_path, mode):
    """forget_panel over ROS: in cola2 mode the served stub's filter unmaps the panel on
    iauv/navigation/forget_landmark; in devices mode the executive's own filter does. Mapped, the second
    map_panel (the phase "Mapping again") would succeed at its first tick; unmapped, it waits for a
    detection, as in process (tests/test_forget_panel.py)."""
    code, summary = run_over_ros(tmp_path, str(REMAP), ("--seed", "1", "--perception", "model"), mode)
    assert code == 0 and summary["status"] == "SUCCESS", summary["failures"]
    (first, again) = summary["phases"]
    assert (first["name"], again["name"]) == ("Mapping", "Mapping again")
    assert again["end_s"] - again["start_s"] >= 0.1 - 1e-9


@pytest.mark.parametrize("mode", MODES)
def test_navigation_that_stops_arriving_fails_the_mission_with_nav_stale(tmp_path, mode):
    with served_stub(tmp_path, "--seed", "1", "--perception", "model", mode=mode) as stub:
        executive = start_iauv("run", DOCK, "--vehicle", "ros", "--ros-mode", mode, "--json",
                               str(tmp_path / "ros.json"))
        try:
            wait_for_line(executive, r"phase Approach started")
            stub.send_signal(signal.SIGKILL)              # the vehicle's navigation (and its clock) die
            executive.wait(timeout=60)
        finally:
            stop(executive)
    summary = json.loads((tmp_path / "ros.json").read_text())
    assert executive.returncode == 1 and summary["status"] == "FAILURE"
    assert summary["failures"][-1]["reason"] == "NAV_STALE"


TABLES = {"cola2": "## Topics in cola2 mode", "devices": "## Topics in devices mode"}


def documented_topics(mode: str) -> dict[str, str]:
    """The topic table of docs/ros.md for ``mode``: ``| `name` | `type` | ...`` under its heading."""
    text = (ROOT / "docs" / "ros.md").read_text(encoding="utf-8")
    section = text.split(TABLES[mode] + "\n", 1)[1].split("\n## ", 1)[0]
    return dict(re.findall(r"^\| `([^`]+)` \| `([^`]+)` \|", section, flags=re.M))


@pytest.mark.parametrize("mode", MODES)
def test_rostopic_sees_the_documented_topics_with_the_documented_types(tmp_path, mode):
    documented = documented_topics(mode)
    listed_here = topics.COLA2_TOPICS if mode == "cola2" else topics.DEVICES_TOPICS
    assert documented == {t.name: t.type for t in (*listed_here, topics.CLOCK)}
    with served_stub(tmp_path, "--seed", "1", "--perception", "model", "--ros-namespace", "/girona500",
                     mode=mode):
        deadline = time.monotonic() + 60.0
        while True:
            listed = subprocess.run(["rostopic", "list", "-v"], capture_output=True, text=True, timeout=60)
            seen = dict(re.findall(r"^ \* (\S+) \[(\S+)\]", listed.stdout, flags=re.M))
            wanted = {n if n.startswith("/") else f"/girona500/{n}" for n in documented}
            if wanted <= set(seen) or time.monotonic() > deadline:
                break
            time.sleep(0.5)
    for name, type_ in documented.items():
        full = name if name.startswith("/") else f"/girona500/{name}"
        assert seen.get(full) == type_, (full, listed.stdout)


class DepthWatch:
    """This process's own node: the served vehicle's depth as it arrives (cola2 mode: the navigator's
    estimate on nav_sts; devices mode: the pressure sensor on iauv/sensors/depth)."""

    def __init__(self, mode: str) -> None:
        ros = ros_modules()
        msgs = load_messages()
        if not ros.rospy.core.is_initialized():
            ros.rospy.init_node("iauv_tests", anonymous=True, disable_signals=True)
        self.depths: list[tuple[float, float]] = []      # (stamp, depth)
        if mode == "cola2":
            self.sub = ros.rospy.Subscriber(
                topics.NAV_STS.resolve(""), msgs.cola2.NavSts,
                lambda m: self.depths.append((m.header.stamp.to_sec(), m.position.depth)), queue_size=1000)
        else:
            self.sub = ros.rospy.Subscriber(
                topics.DEPTH.resolve(""), msgs.iauv.Depth,
                lambda m: self.depths.append((m.header.stamp.to_sec(), m.depth)), queue_size=1000)

    def close(self) -> None:
        self.sub.unregister()


@pytest.mark.parametrize("mode", MODES)
def test_a_failed_mission_with_on_failure_surface_brings_the_served_vehicle_up(tmp_path, mode):
    """``--on-failure surface`` over ROS: the mission fails at once 3 m down; the executive asks for the
    ascent and keeps the vehicle's cycle going until it is within 0.5 m of the surface, then stops it.
    The served vehicle's depth on the wire, as this process saw it during the run (in devices mode the
    served stub steps only while an executive drives it), says it got there at the requested 0.3 m/s:
    2 m of ascent in well under 15 s of ROS time (a one-second kick and a coast, as the stack's unrenewed
    request gave in devices mode, took 25.6 s)."""
    mission = tmp_path / "fail.yaml"
    mission.write_text("mission: fail\ntree: {fail: {reason: NOT_SEATED, message: probes not seated}}\n",
                       encoding="utf-8")
    out = tmp_path / "ros.json"
    watch = DepthWatch(mode)
    try:
        # At 4 simulated seconds per wall second, not the 10 of the other tests: in cola2 mode the served
        # vehicle runs free, and a second's stall of the executive on a busy machine would be 10 s of
        # coasting without a renewed request (the ascent then measured 16 s once).
        with served_stub(tmp_path, "--seed", "1", "--perception", "model", mode=mode, rate="4"):
            done = subprocess.run([sys.executable, "-c", IAUV, "run", str(mission), "--vehicle", "ros",
                                   "--ros-mode", mode, "--perception", "model", "--on-failure", "surface",
                                   "--json", str(out), "--quiet"], cwd=ROOT, capture_output=True, text=True,
                                  timeout=300)
            time.sleep(1.0)                               # what is still on its way to this process
    finally:
        watch.close()
    assert done.returncode == 1, done.stderr[-3000:]
    assert json.loads(out.read_text())["failures"][0]["reason"] == "NOT_SEATED"
    assert watch.depths, "no depth on the wire"
    assert max(d for _, d in watch.depths) > 2.5
    # From the first sample deeper than 2.5 m: samples from before the vehicle was there can arrive first.
    deep = next(i for i, (_, d) in enumerate(watch.depths) if d > 2.5)
    left_s = next(t for t, d in watch.depths[deep:] if d < 2.5)       # on its way up
    up_s = next((t for t, d in watch.depths[deep:] if d < 0.5), None)
    assert up_s is not None and up_s - left_s < 15.0, (left_s, up_s, watch.depths[-1])
