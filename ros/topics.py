"""Every ROS topic iauv speaks, with its type, in one place (``docs/ros.md`` lists the same table).

Names are relative: they sit under the vehicle's namespace (``--ros-namespace``, for example
``/girona500``), as cola2's do. ``cola2_*`` topics are cola2's own (``docs/ros.md``);
``iauv/`` topics are the ones iauv adds for what cola2 does not carry: detections, the mapped panel, the
arm, contact sensing and vehicle events. ``/clock`` is global.

    NAV_STS.resolve("/girona500")   # '/girona500/cola2_navigation/nav_sts'
    NAV_STS.type                    # 'cola2_msgs/NavSts'
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str          # relative to the vehicle namespace
    type: str          # ROS type, package/Type
    direction: str     # from the executive's side: "in" (it subscribes) or "out" (it publishes)
    description: str

    def resolve(self, namespace: str) -> str:
        return resolve(self.name, namespace)


def resolve(name: str, namespace: str) -> str:
    """A topic's or parameter's full name under ``namespace`` (a global name, such as /clock, as it is)."""
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"


# cola2's navigator and controller.
NAV_STS = Topic("cola2_navigation/nav_sts", "cola2_msgs/NavSts", "in", "the navigator's estimate")
WORLD_WAYPOINT_REQ = Topic("cola2_control/world_waypoint_req", "cola2_msgs/WorldWaypointReq", "out",
                           "pose requests")
BODY_VELOCITY_REQ = Topic("cola2_control/body_velocity_req", "cola2_msgs/BodyVelocityReq", "out",
                          "twist requests")
BODY_FORCE_REQ = Topic("cola2_control/body_force_req", "cola2_msgs/BodyForceReq", "out", "wrench requests")
THRUSTERS_DATA = Topic("cola2_control/thrusters_data", "cola2_msgs/Setpoints", "in",
                       "thruster setpoints in [-1, 1] (devices mode: out)")

# What iauv adds beside cola2.
NAV_COVARIANCE = Topic("iauv/navigation/covariance", "iauv_msgs/NavCovariance", "in",
                       "full position and velocity covariances of each nav_sts")
LANDMARK = Topic("iauv/navigation/landmark", "iauv_msgs/LandmarkEstimate", "in",
                 "the mapped panel (EKF-SLAM landmark)")
FORGET_LANDMARK = Topic("iauv/navigation/forget_landmark", "std_msgs/UInt32", "out",
                        "unmap the panel (an id, echoed in iauv/navigation/landmark)")
DETECTIONS = Topic("iauv/perception/detections", "iauv_msgs/Detection", "in", "detector outputs")
DETECTORS_ENABLED = Topic("iauv/perception/enabled", "iauv_msgs/DetectorsEnabled", "out",
                          "the detectors the executive needs (latched)")
ARM_STATE = Topic("iauv/arm/state", "iauv_msgs/ArmState", "in", "joint estimates, encoders, jaw")
ARM_JOINT_STATES = Topic("iauv/arm/joint_states", "sensor_msgs/JointState", "in",
                         "the joint estimates for standard ROS tools")
ARM_REQ = Topic("iauv/arm/req", "iauv_msgs/ArmReq", "out",
                "joint-velocity, tool-point and joint-target requests (expire unless renewed)")
ARM_GOAL_STATUS = Topic("iauv/arm/goal_status", "iauv_msgs/ArmGoalStatus", "in",
                        "the arm control's progress on the current tool or joint request")
ARM_CALIBRATE = Topic("iauv/arm/calibrate_camera", "iauv_msgs/CameraCalibrationReq", "out",
                      "asks for the camera-to-arm calibration of eq. 12")
ARM_CAMERA_CALIBRATION = Topic("iauv/arm/camera_calibration", "iauv_msgs/CameraCalibration", "in",
                               "the camera's pose in the arm base in use, and calibration answers (latched)")
ARM_JAW = Topic("iauv/arm/jaw_req", "std_msgs/Bool", "out", "close (true) or open the jaw")
ARM_SET_ZERO = Topic("iauv/arm/set_zero", "std_msgs/UInt32", "out",
                     "arm initialisation (an id, echoed in iauv/arm/state): the encoders' readings become "
                     "the limit angles")
DOCKED = Topic("iauv/docked", "std_msgs/Bool", "in", "contact sensing: all probes seated")
EVENTS = Topic("iauv/events", "iauv_msgs/VehicleEvent", "in", "docked, undocked, fault")

# The raw devices (--ros-mode devices): the sensors' readings in, the actuators' commands out; the vehicle
# stack (iauv.stack) runs in the executive. thrusters_data, jaw_req, set_zero and joint_states are the
# ones above (thrusters_data goes out in this mode; set_zero's id is echoed in arm/encoders).
DVL = Topic("iauv/sensors/dvl", "geometry_msgs/TwistWithCovarianceStamped", "in",
            "DVL: body velocity [u, v, w] and its noise variance")
AHRS = Topic("iauv/sensors/ahrs", "sensor_msgs/Imu", "in", "AHRS: attitude, body angular velocity")
DEPTH = Topic("iauv/sensors/depth", "iauv_msgs/Depth", "in", "the pressure sensor's depth")
GPS = Topic("iauv/sensors/gps", "iauv_msgs/PositionFix", "in", "GPS fixes (north, east), at the surface only")
INITIAL_FIX = Topic("iauv/sensors/initial_fix", "iauv_msgs/PositionFix", "in",
                    "the acoustic fix the filter starts from (latched)")
CAMERA_TRIGGER = Topic("iauv/sensors/camera_trigger", "iauv_msgs/CameraTrigger", "out",
                       "asks the simulated detection sensor for a frame of a camera")
MODELLED_DETECTIONS = Topic("iauv/sensors/modelled_detections", "iauv_msgs/DetectionFrame", "in",
                            "the simulated detection sensor's frames (--perception model)")
IMAGE_TRIGGER = Topic("iauv/sensors/image_trigger", "iauv_msgs/CameraTrigger", "out",
                      "asks the cameras for a frame (--perception images)")
IMAGE_FRAMES = Topic("iauv/sensors/image_frames", "iauv_msgs/DetectionFrame", "in",
                     "the end of a triggered image frame: its images were published (no detections)")
FRONT_IMAGE = Topic("iauv/sensors/camera/front/image_raw", "sensor_msgs/Image", "in", "the front camera")
STEREO_LEFT_IMAGE = Topic("iauv/sensors/camera/stereo_left/image_raw", "sensor_msgs/Image", "in",
                          "the stereo pair's left camera")
STEREO_RIGHT_IMAGE = Topic("iauv/sensors/camera/stereo_right/image_raw", "sensor_msgs/Image", "in",
                           "the stereo pair's right camera")
FRONT_INFO = Topic("iauv/sensors/camera/front/camera_info", "sensor_msgs/CameraInfo", "in",
                   "the front camera's nominal calibration (latched)")
STEREO_LEFT_INFO = Topic("iauv/sensors/camera/stereo_left/camera_info", "sensor_msgs/CameraInfo", "in",
                         "the left camera's nominal calibration (latched)")
STEREO_RIGHT_INFO = Topic("iauv/sensors/camera/stereo_right/camera_info", "sensor_msgs/CameraInfo", "in",
                          "the right camera's nominal calibration (latched)")
#: Each camera's image and calibration topics, by the camera's name (``CameraImage.camera``).
CAMERA_TOPICS: dict[str, tuple[Topic, Topic]] = {
    "front": (FRONT_IMAGE, FRONT_INFO),
    "stereo_left": (STEREO_LEFT_IMAGE, STEREO_LEFT_INFO),
    "stereo_right": (STEREO_RIGHT_IMAGE, STEREO_RIGHT_INFO),
}
THRUSTER_STATUS = Topic("iauv/thrusters/status", "iauv_msgs/ThrusterStatus", "in",
                        "the thrusters' names, fault flags and applied setpoints")
ARM_ENCODERS = Topic("iauv/arm/encoders", "iauv_msgs/JointEncoders", "in",
                     "hall encoders, jaw switch, the last initialisation applied")
STEP_DONE = Topic("iauv/sensors/step_done", "iauv_msgs/StepDone", "in",
                  "a simulator's end of a physics step: the readings published so far")
ARM_JOINT_VELOCITY_CMD = Topic("iauv/arm/joint_velocity_cmd", "sensor_msgs/JointState", "out",
                               "joint velocities for the arm's drivers (expire unless renewed)")

# Simulated time.
CLOCK = Topic("/clock", "rosgraph_msgs/Clock", "in", "simulated time (when use_sim_time is set)")

COLA2_TOPICS: tuple[Topic, ...] = (NAV_STS, WORLD_WAYPOINT_REQ, BODY_VELOCITY_REQ, BODY_FORCE_REQ,
                                   THRUSTERS_DATA, NAV_COVARIANCE, LANDMARK, FORGET_LANDMARK, DETECTIONS,
                                   DETECTORS_ENABLED, ARM_STATE, ARM_JOINT_STATES, ARM_REQ, ARM_GOAL_STATUS,
                                   ARM_CALIBRATE, ARM_CAMERA_CALIBRATION, ARM_JAW, ARM_SET_ZERO, DOCKED,
                                   EVENTS)

DEVICES_TOPICS: tuple[Topic, ...] = (DVL, AHRS, DEPTH, GPS, INITIAL_FIX, CAMERA_TRIGGER, MODELLED_DETECTIONS,
                                     IMAGE_TRIGGER, IMAGE_FRAMES, FRONT_IMAGE, STEREO_LEFT_IMAGE,
                                     STEREO_RIGHT_IMAGE, FRONT_INFO, STEREO_LEFT_INFO, STEREO_RIGHT_INFO,
                                     THRUSTER_STATUS,
                                     THRUSTERS_DATA, ARM_ENCODERS, ARM_JOINT_STATES, ARM_JOINT_VELOCITY_CMD,
                                     ARM_JAW, ARM_SET_ZERO, STEP_DONE)

#: ROS parameter (relative to the namespace): the arm's description (``iauv.vehicles.arm_kinematics.
#: ArmConfig``) as JSON text, set by the vehicle (the served stub) for ``vehicle.arm.config()``.
ARM_CONFIG_PARAM = "iauv/arm/config"
