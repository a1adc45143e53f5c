"""``iauv run MISSION --vehicle ros [--ros-namespace NS] [--ros-mode cola2|devices]``: the vehicle a run is
ticked against, when it is a ROS vehicle rather than the in-process stub.

The command line adds the options with :func:`add_arguments` and asks :func:`vehicle_factory` for the
vehicle: None for the stub (the default), else a factory with the stub factory's signature that connects
to the ROS vehicle (:class:`iauv.ros.cola2_vehicle.Cola2Vehicle`); :func:`simulation_for` gives the runner
what it advances (ROS time). The scenario, seed and perception mode
belong to the vehicle then (``iauv sim --ros`` takes them), so ``--scenario`` is refused.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from iauv.errors import CommandLineError
from iauv.ros.cola2_vehicle import Cola2Vehicle, RosTime
from iauv.tools.ros_sim import add_ros_arguments, default_loopback

VEHICLES = ("stub", "ros")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--vehicle", choices=VEHICLES, default="stub",
                        help="the in-process stub (default) or a ROS 1 vehicle: cola2, or `iauv sim --ros`")
    add_ros_arguments(parser)


def vehicle_factory(args: argparse.Namespace) -> Callable[..., Any] | None:
    if getattr(args, "vehicle", "stub") != "ros":
        return None
    if args.scenario is not None:
        raise CommandLineError("--scenario belongs to the vehicle with --vehicle ros: give it to "
                               "`iauv sim --ros --scenario FILE`")
    if getattr(args, "log", None) is not None:
        raise CommandLineError("--log is not available with --vehicle ros (the recorder needs the simulation "
                               "in process); record on the ROS side with rosbag")
    if args.ros_mode != "cola2":
        raise CommandLineError("--ros-mode devices is not available yet; use --ros-mode cola2")

    def connect(seed: int, scenario: Any, perception: str = "model") -> Cola2Vehicle:
        default_loopback()
        return Cola2Vehicle(args.ros_namespace)

    return connect


def simulation_for(vehicle: Any) -> Any:
    """What the runner advances: ROS time for a ROS vehicle (:class:`RosTime`), else the vehicle itself
    (the in-process stub is its own simulation)."""
    return RosTime(vehicle) if isinstance(vehicle, Cola2Vehicle) else vehicle
