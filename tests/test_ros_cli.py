"""The ROS options of the command line: bad combinations and a missing ROS master are one-line errors with
exit 2, never a traceback, and the default vehicle stays the in-process stub."""

from __future__ import annotations

import subprocess
import sys

import pytest
from ros_master import ROOT, free_port, require_ros

from iauv.tools.cli import main, make_parser


def test_the_default_vehicle_is_the_in_process_stub():
    args = make_parser().parse_args(["run", "missions/dock.yaml"])
    assert args.vehicle == "stub" and args.ros_mode == "cola2" and args.ros_namespace == ""


@pytest.mark.parametrize("argv, message", [
    (["run", "missions/dock.yaml", "--vehicle", "ros", "--scenario",
      "vehicles/stub/scenarios/tank_current.yaml"],
     "give it to `iauv sim --ros --scenario FILE`"),
    (["run", "missions/dock.yaml", "--vehicle", "car"], "invalid choice: 'car'"),
    (["sim"], "the following arguments are required: --ros"),
    (["sim", "--ros", "--rate", "0"], "invalid rate '0'"),
    (["sim", "--ros", "--scenario", "no/such.yaml"], "--scenario: no such file 'no/such.yaml'"),
])
def test_bad_ros_options_are_one_line_errors(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_no_ros_master_is_a_one_line_error_that_names_the_uri(capsys, monkeypatch):
    require_ros()
    uri = f"http://127.0.0.1:{free_port()}"
    monkeypatch.setenv("ROS_MASTER_URI", uri)
    assert main(["run", "missions/dock.yaml", "--vehicle", "ros"]) == 2
    err = capsys.readouterr().err
    assert f"no ROS master at {uri}" in err and len(err.strip().splitlines()) == 1


def run_without_rospy(*argv: str) -> subprocess.CompletedProcess:
    """``iauv ARGV`` in a child process where ``import rospy`` fails, as on a machine without ROS."""
    code = ("import sys; sys.modules['rospy'] = None; from iauv.tools.cli import main; "
            f"sys.exit(main({list(argv)!r}))")
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_without_ros_the_ros_commands_say_how_to_install_it_and_the_rest_works():
    served = run_without_rospy("sim", "--ros")
    assert served.returncode == 2 and "apt-get install ros-core" in served.stderr
    assert "Traceback" not in served.stderr
    checked = run_without_rospy("check", "missions/dock.yaml")
    assert checked.returncode == 0, checked.stderr
