"""``iauv run MISSION --vehicle ros [--ros-namespace NS] [--ros-mode cola2|devices]``: the vehicle a run is
ticked against, when it is a ROS vehicle rather than the in-process stub.

The command line adds the options with :func:`add_arguments` and asks :func:`vehicle_factory` for the
vehicle: None for the stub (the default), else a factory with the stub factory's signature that connects
to the ROS vehicle (:class:`iauv.ros.cola2_vehicle.Cola2Vehicle`, or in devices mode iauv's vehicle stack
over :class:`iauv.ros.devices.RosDevices`); :func:`simulation_for` gives the runner what it advances (ROS
time). The scenario, seed and perception mode
belong to the vehicle then (``iauv sim --ros`` takes them), so ``--scenario`` is refused.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

from iauv.errors import CommandLineError
from iauv.estimators.config import load_ekf_config
from iauv.estimators.ekf_slam import EkfSlam, landmark_measurement
from iauv.ros.cola2_vehicle import Cola2Vehicle, RosTime
from iauv.ros.devices import DevicesVehicle, RosDevices
from iauv.stack.vehicle import VehicleDescription, VehicleStack
from iauv.tools.ros_sim import add_ros_arguments, default_loopback
from iauv.vehicles.hal import DepthReading, DvlReading, GpsReading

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
    def connect(seed: int, scenario: Any, perception: str = "model") -> Cola2Vehicle | DevicesVehicle:
        default_loopback()
        if args.ros_mode == "devices":
            return stack_over_ros(args.ros_namespace, perception)
        return Cola2Vehicle(args.ros_namespace)

    return connect


def stack_over_ros(namespace: str, perception: str = "model") -> DevicesVehicle:
    """``--ros-mode devices``: iauv's vehicle stack (the packaged vehicle description) over the vehicle's
    raw ROS topics, its filter starting from the vehicle's initial fix; its detectors run on the camera
    images (``perception="images"``) or take the simulated detection sensor's frames (``"model"``)."""
    warm_up_filter()
    devices = RosDevices(namespace)
    fix_m, std_m = devices.initial_fix()
    stack = VehicleStack(devices, VehicleDescription.load(), perception=perception, initial_position_m=fix_m,
                         initial_position_std_m=std_m)
    return DevicesVehicle(stack, devices)


def warm_up_filter() -> None:
    """Run a throwaway filter through one reading of each kind and a panel detection, so that its compiled
    kernels are loaded (about 0.3 s of wall time, `docs/architecture.md`: Compiled kernels) before the
    vehicle's clock starts rather than in the first cycle, when the served stub would run on meanwhile."""
    ekf = EkfSlam(load_ekf_config(), np.zeros(3), 0.3, t0_s=0.0)
    rpy = np.zeros(3)
    ekf.predict_to(0.05, rpy)
    ekf.update_dvl(DvlReading(0.05, np.zeros(3), 0.01), rpy)
    ekf.update_depth(DepthReading(0.05, 0.0, 0.01))
    ekf.update_gps(GpsReading(0.05, np.zeros(2), 0.5))
    T_body_camera, T_camera_panel = np.eye(4), np.eye(4)
    T_camera_panel[2, 3] = 3.0
    z, R = landmark_measurement(T_body_camera, T_camera_panel, None, rpy)
    ekf.update_landmark(0.05, z, R, rpy)
    ekf.update_landmark(0.1, z, R, rpy)
    ekf.estimate(rpy, rpy)


def simulation_for(vehicle: Any) -> Any:
    """What the runner advances: ROS time for a ROS vehicle (:class:`RosTime`; in devices mode the stack's
    cycles, :class:`StackCycle`), else the vehicle itself (the in-process stub is its own simulation)."""
    if isinstance(vehicle, Cola2Vehicle):
        return RosTime(vehicle)
    if isinstance(vehicle, DevicesVehicle):
        return vehicle.cycle
    return vehicle
