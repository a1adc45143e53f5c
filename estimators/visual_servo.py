"""Visual-servo correction of the arm's joint estimates from a marker on the jaw (paper sec. VI, eqs. 12-14).

The ECA's hall-effect joint readings are relative and go through a non-linear piston transmission, so the
end effector's Cartesian position drifts from the truth towards the edges of the workspace. A marker on the
jaw grip, seen by the down-looking camera, gives the end-effector pose directly; inverse kinematics turns
it into joint angles, and the difference to the hall readings is kept as per-joint offsets that correct
the readings between detections. Notation (Palomeras et al., IROS 2014, Fig. 5): ``^aM_b`` is the pose of
b in a, written ``T_a_b`` here; b the arm base, c the camera, m the jaw marker, e the end effector.

- Calibration, eq. (12), once, with the arm still where the camera sees the marker clearly::

      ^bM_c = ^bM_e (^cM_m ^mM_e)^-1         calibrate_T_base_camera(T_camera_marker, q, kin, T_marker_ee)

  where ``^bM_e`` is the forward kinematics of the (hall) joint readings. The paper prints eq. (12) with
  ``^bM_e`` on the left-hand side and calls it "the desired relation"; that is a typo: the unknown being
  computed is ``^bM_c`` (the right-hand side already contains ``^bM_e``, and eq. (13) uses ``^bM_c``).
- Every marker detection, eq. (13)::

      ^bM_e = ^bM_c ^cM_m ^mM_e              ee_from_marker(T_base_camera, T_camera_marker, T_marker_ee)

  then inverse kinematics of the 4-DoF arm (joints 1-3 from the position, joint 4 from the orientation
  about the forearm axis), :func:`joints_from_marker`.
- Offsets, eq. (14): ``offset = estimated - internal`` (:func:`joint_offsets`), and between two
  detections ``q = hall + offset`` (:class:`VisualServoJointEstimator`).

Example, with a stub arm whose hall readings are off by a bias::

    est = VisualServoJointEstimator(kin, T_base_camera, T_marker_ee)
    est.update(detection.T_camera_object, q_hall_at_image_time)
    q = est.joints(q_hall_now)

The marker pose must be paired with hall readings taken at the same instant (the arm may be moving).
The calibration inherits the hall error at the calibration pose and any error of ``^mM_e``; both are
small at a pose near the middle of the joint ranges, and the error in ``^bM_c`` largely cancels for
objects that the same camera detects (eq. 15), since both they and the end effector are then mapped into
the base frame through the same transform.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array, inv_T, wrap_angle
from iauv.vehicles.arm_kinematics import N_JOINTS, ArmKinematics, UnreachableError


def calibrate_T_base_camera(T_camera_marker: ArrayLike, q: ArrayLike, kin: ArmKinematics,
                            T_marker_ee: ArrayLike) -> Array:
    """``^bM_c = ^bM_e (^cM_m ^mM_e)^-1``, eq. (12) (the paper's left-hand side ``^bM_e`` is a typo).

    ``q``: the joint readings while the arm is still and the marker clearly seen; ``T_camera_marker``:
    the marker detection (``^cM_m``); ``T_marker_ee``: the fixed pose of the end effector in the marker
    frame (``^mM_e``, the inverse of the configured ``T_ee_marker``).
    """
    T_base_ee = kin.fk(q)
    T_camera_ee = np.asarray(T_camera_marker, dtype=float) @ np.asarray(T_marker_ee, dtype=float)
    return T_base_ee @ inv_T(T_camera_ee)


def ee_from_marker(T_base_camera: ArrayLike, T_camera_marker: ArrayLike, T_marker_ee: ArrayLike) -> Array:
    """``^bM_e = ^bM_c ^cM_m ^mM_e``, eq. (13): the end-effector pose seen through the jaw marker."""
    return (np.asarray(T_base_camera, dtype=float) @ np.asarray(T_camera_marker, dtype=float)
            @ np.asarray(T_marker_ee, dtype=float))


def joints_from_marker(T_base_camera: ArrayLike, T_camera_marker: ArrayLike, T_marker_ee: ArrayLike,
                       kin: ArmKinematics, q_seed: ArrayLike) -> Array:
    """Joint angles of the observed end-effector pose (eq. 13 then inverse kinematics).

    Joints 1-3 solve the tool position; joint 4 is the rotation about the forearm axis that best matches
    the observed orientation. The solution nearest ``q_seed`` (e.g. the current estimate) is chosen, and
    joint limits are not enforced: a noisy view of an arm at its limit may land just beyond it. Raises
    ``vehicles.arm_kinematics.UnreachableError`` when the observed position is out of the arm's reach
    (a wrong detection).
    """
    T_base_ee = ee_from_marker(T_base_camera, T_camera_marker, T_marker_ee)
    return kin.ik_pose(T_base_ee, q_seed, respect_limits=False)


def joint_offsets(q_estimated: ArrayLike, q_hall: ArrayLike) -> Array:
    """``offset = estimated - internal``, eq. (14); the jaw rotation's offset is wrapped to [-pi, pi)."""
    off = np.asarray(q_estimated, dtype=float).reshape(N_JOINTS) - np.asarray(q_hall, dtype=float).reshape(
        N_JOINTS)
    off[3] = float(wrap_angle(float(off[3])))
    return off


class VisualServoJointEstimator:
    """Keeps the latest eq. (14) offsets and corrects hall readings with them.

    ``update(T_camera_marker, q_hall)`` refreshes the offsets from one marker detection (``q_hall``: the
    hall readings at the image's time); ``joints(q_hall)`` gives ``hall + offsets`` (hall alone until the
    first detection). ``smoothing`` in (0, 1] blends a new offset with the previous one
    (``offset <- offset + smoothing * (new - offset)``); 1, the default, replaces it as the paper does.
    A detection whose end-effector position is out of the arm's reach, or (if ``max_jump_rad`` is set)
    whose joints differ from the current estimate by more than ``max_jump_rad``, is rejected as an outlier:
    the offsets are kept and ``update`` returns False.
    """

    def __init__(self, kin: ArmKinematics, T_base_camera: ArrayLike, T_marker_ee: ArrayLike, *,
                 smoothing: float = 1.0, max_jump_rad: float | None = None) -> None:
        if not 0.0 < smoothing <= 1.0:
            raise ValueError("smoothing must be in (0, 1]")
        self.kin = kin
        self.T_base_camera = np.asarray(T_base_camera, dtype=float)
        self.T_marker_ee = np.asarray(T_marker_ee, dtype=float)
        self.smoothing = smoothing
        self.max_jump_rad = max_jump_rad
        self._offsets = np.zeros(N_JOINTS)
        self._has_offsets = False
        self._last_update_s: float | None = None
        self.n_updates = 0
        self.n_rejected = 0

    @classmethod
    def calibrated(cls, kin: ArmKinematics, T_camera_marker: ArrayLike, q_hall: ArrayLike,
                   T_marker_ee: ArrayLike, **kwargs: float | None) -> VisualServoJointEstimator:
        """An estimator whose ``^bM_c`` comes from one calibration view (eq. 12)."""
        T_base_camera = calibrate_T_base_camera(T_camera_marker, q_hall, kin, T_marker_ee)
        return cls(kin, T_base_camera, T_marker_ee, **kwargs)  # type: ignore[arg-type]

    @property
    def offsets(self) -> Array:
        return self._offsets.copy()

    @property
    def has_offsets(self) -> bool:
        return self._has_offsets

    @property
    def last_update_s(self) -> float | None:
        return self._last_update_s

    def joints(self, q_hall: ArrayLike) -> Array:
        """Best joint estimate between detections: hall readings plus the latest offsets."""
        return np.asarray(q_hall, dtype=float).reshape(N_JOINTS) + self._offsets

    def ee_pose(self, q_hall: ArrayLike) -> Array:
        """``T_base_ee`` of the corrected joints."""
        return self.kin.fk(self.joints(q_hall))

    def update(self, T_camera_marker: ArrayLike, q_hall: ArrayLike, t_s: float | None = None) -> bool:
        """Refresh the offsets from a marker detection paired with the hall readings at its time."""
        seed = self.joints(q_hall)
        try:
            q_est = joints_from_marker(self.T_base_camera, T_camera_marker, self.T_marker_ee, self.kin, seed)
        except UnreachableError:
            self.n_rejected += 1
            return False
        if self.max_jump_rad is not None and self._has_offsets:
            jump = q_est - seed
            jump[3] = wrap_angle(float(jump[3]))
            if float(np.max(np.abs(jump))) > self.max_jump_rad:
                self.n_rejected += 1
                return False
        new = joint_offsets(q_est, q_hall)
        if self._has_offsets and self.smoothing < 1.0:
            delta = new - self._offsets
            delta[3] = wrap_angle(float(delta[3]))
            new = self._offsets + self.smoothing * delta
        self._offsets = new
        self._has_offsets = True
        self._last_update_s = t_s
        self.n_updates += 1
        return True

    def reset(self) -> None:
        """Forget the offsets (e.g. after re-initialising the encoders)."""
        self._offsets = np.zeros(N_JOINTS)
        self._has_offsets = False
        self._last_update_s = None
