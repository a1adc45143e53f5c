"""Kinematics of the ECA / CSIP ARM 5E, the Girona 500's 4-DoF manipulator (``config/arm.yaml``).

The arm is a standard Denavit-Hartenberg chain of four revolute joints (slew, shoulder, elbow, jaw
rotation), ``T_{i-1,i} = Rz(q_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, followed by a fixed
translation along the forearm axis to the V-shaped tool point (``tool.offset_along_axis_m``). Every pose
is in the arm base frame (frame 0); ``vehicles.layout.T_body_arm_base`` mounts it on the vehicle.

- ``fk(q)``: ``T_base_ee`` (4 x 4), the tool frame (z along the forearm axis);
- ``fk_all(q)``: the frames 0..4 and the tool frame, for drawing and occlusion capsules;
- ``jacobian(q)``: the 6 x 4 geometric Jacobian ``[v; w] = J qdot`` at the tool point;
- ``position_jacobian(q)``: its first three rows;
- ``ik(position_base_m, q_seed)``: joints that put the tool point at a position. The arm has 4 DoF and
  the jaw rotation (joint 4) turns about the forearm axis, which holds the tool point, so a position fixes
  joints 1-3 and leaves joint 4 free: it keeps the seed's value or a requested ``jaw_angle_rad``.

>>> kin = ArmKinematics(load_arm_config())
>>> q = kin.ik([0.47, 0.12, 0.78])
>>> bool(np.allclose(kin.fk(q)[:3, 3], [0.47, 0.12, 0.78]))
True

Geometry of the inverse kinematics: joint 1 turns the arm's plane about z0; in that plane (coordinates
u along x1, v along y1 = z0) the shoulder and the elbow form a planar two-link arm whose second "link" is
the fixed vector from the elbow axis to the tool point, of length ``l = hypot(a3, d4 + tool)`` at an
angle ``beta = atan2(-(d4 + tool), a3)`` to x3. The elbow angle follows from the law of cosines and the
shoulder angle from the triangle, giving up to four solutions (two slews, elbow up or down); the one
within the joint limits nearest the seed is returned.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field, model_validator

from iauv.errors import ConfigError
from iauv.geometry import Array, inv_T, make_T, pose_to_T, wrap_angle
from iauv.vehicles.layout import CONFIG_DIR, Positive, Strict, Vec3
from iauv.yamlsrc import config_loader

N_JOINTS = 4
NonNeg = Annotated[float, Field(ge=0)]


class PistonConfig(Strict):
    """A linear piston between two pivots driving a revolute joint (the ECA's joints 1-3).

    One pivot is on the previous link at ``pivot_a_m`` from the crank's axis, the other on the crank at
    ``pivot_b_m``; the angle between the two pivot arms is ``psi = psi_at_mid_rad + direction *
    swing_ratio * (q - q_mid)`` (``q_mid`` the middle of the joint's range; ``swing_ratio`` < 1 when a lever
    between the crank and the joint makes the crank swing less than the joint) and the piston length
    follows from the law of cosines, ``L^2 = a^2 + b^2 - 2 a b cos(psi)``. See ``vehicles/stub/arm.py``.
    """

    pivot_a_m: Positive
    pivot_b_m: Positive
    psi_at_mid_rad: float
    swing_ratio: Positive = 1.0
    direction: Literal[-1, 1] = 1

    def psi_rad(self, q_rad: float | Array, q_mid_rad: float) -> float | Array:
        return self.psi_at_mid_rad + self.direction * self.swing_ratio * (q_rad - q_mid_rad)

    def length_m(self, q_rad: float | Array, q_mid_rad: float) -> float | Array:
        """Piston length at joint angle ``q_rad`` (law of cosines)."""
        a, b = self.pivot_a_m, self.pivot_b_m
        return np.sqrt(a * a + b * b - 2.0 * a * b * np.cos(self.psi_rad(q_rad, q_mid_rad)))

    def dlength_dq(self, q_rad: float, q_mid_rad: float) -> float:
        """dL/dq = direction * swing_ratio * a b sin(psi) / L."""
        a, b = self.pivot_a_m, self.pivot_b_m
        psi = self.psi_rad(q_rad, q_mid_rad)
        return float(self.direction * self.swing_ratio * a * b * math.sin(psi)
                     / self.length_m(q_rad, q_mid_rad))


class JointConfig(Strict):
    name: str
    init_limit: Literal["lower", "upper"] = "lower"
    a_m: float
    alpha_rad: float
    d_m: float
    theta_offset_rad: float
    lower_rad: float
    upper_rad: float
    min_speed_radps: Positive
    max_speed_radps: Positive
    deadband_radps: NonNeg
    link_radius_m: Positive
    piston: PistonConfig | None = None

    @model_validator(mode="after")
    def _check(self) -> JointConfig:
        if not self.lower_rad < self.upper_rad:
            raise ValueError(f"joint {self.name}: lower_rad must be below upper_rad")
        if not self.deadband_radps <= self.min_speed_radps <= self.max_speed_radps:
            raise ValueError(f"joint {self.name}: need deadband_radps <= min_speed_radps <= max_speed_radps")
        if self.piston is not None:
            p = self.piston
            for q in (self.lower_rad, self.upper_rad):
                psi = p.psi_rad(q, self.mid_rad)
                if not 0.0 < psi < math.pi:
                    raise ValueError(f"joint {self.name}: the piston's pivot angle leaves (0, pi) within "
                                     "the joint limits, so its length would not be monotonic")
        return self

    @property
    def mid_rad(self) -> float:
        return 0.5 * (self.lower_rad + self.upper_rad)


class ToolConfig(Strict):
    offset_along_axis_m: float = 0.0


class JawConfig(Strict):
    actuation_time_s: Positive = 1.5
    initially_closed: bool = False
    length_m: Positive = 0.10


class JawMarkerConfig(Strict):
    dictionary: str = "DICT_4X4_50"
    id: Annotated[int, Field(ge=0)]
    size_m: Positive
    position_m: Vec3
    rpy_rad: Vec3 = [0.0, 0.0, 0.0]


class EncoderConfig(Strict):
    noise_std_m: NonNeg
    jaw_rotate_noise_std_rad: NonNeg
    zero_offset_range_rad: NonNeg


class ModelErrorConfig(Strict):
    """Spread of the simulated arm's true kinematics around the nominal DH table (stub only)."""

    link_length_std_m: NonNeg = 0.0
    theta_offset_std_rad: NonNeg = 0.0


class ResolvedRateConfig(Strict):
    gain_per_s: Positive
    damping_max: NonNeg
    singular_value_threshold: Positive
    limit_margin_rad: NonNeg
    waypoint_tolerance_m: Positive
    jaw_gain_per_s: Positive
    jaw_tolerance_rad: Positive


class ArmConfig(Strict):
    joints: Annotated[list[JointConfig], Field(min_length=N_JOINTS, max_length=N_JOINTS)]
    tool: ToolConfig = ToolConfig()
    jaw: JawConfig = JawConfig()
    marker: JawMarkerConfig
    encoders: EncoderConfig
    model_errors: ModelErrorConfig = ModelErrorConfig()
    command_timeout_s: Positive = 0.3
    stowed_q_rad: Annotated[list[float], Field(min_length=N_JOINTS, max_length=N_JOINTS)]
    calibration_q_rad: Annotated[list[float], Field(min_length=N_JOINTS, max_length=N_JOINTS)]
    resolved_rate: ResolvedRateConfig

    @model_validator(mode="after")
    def _check(self) -> ArmConfig:
        for key in ("stowed_q_rad", "calibration_q_rad"):
            for j, q in zip(self.joints, getattr(self, key), strict=True):
                if not j.lower_rad <= q <= j.upper_rad:
                    raise ValueError(f"{key}: joint {j.name} is outside its limits")
        if self.joints[3].piston is not None:
            raise ValueError("joint 4 (jaw rotation) is direct-drive: piston must be null")
        if self.joints[3].a_m != 0.0:
            raise ValueError("joint 4 must have a_m = 0 so that it turns about the forearm axis")
        return self

    @property
    def lower_rad(self) -> Array:
        return np.array([j.lower_rad for j in self.joints])

    @property
    def upper_rad(self) -> Array:
        return np.array([j.upper_rad for j in self.joints])

    @property
    def init_limits_rad(self) -> Array:
        """The limit each joint is pressed against for initialisation."""
        return np.array([j.lower_rad if j.init_limit == "lower" else j.upper_rad for j in self.joints])

    @property
    def min_speed_radps(self) -> Array:
        return np.array([j.min_speed_radps for j in self.joints])

    @property
    def max_speed_radps(self) -> Array:
        return np.array([j.max_speed_radps for j in self.joints])

    @property
    def deadband_radps(self) -> Array:
        return np.array([j.deadband_radps for j in self.joints])

    def T_ee_marker(self) -> Array:
        """Pose of the jaw marker in the end-effector (tool) frame; the paper's ^mM_e is its inverse."""
        return pose_to_T(self.marker.position_m, self.marker.rpy_rad)

    def T_marker_ee(self) -> Array:
        """The paper's ^mM_e: the end effector in the jaw-marker frame."""
        return inv_T(self.T_ee_marker())


load_arm_config = config_loader(ArmConfig, CONFIG_DIR / "arm.yaml")


_FK_CACHE_SIZE = 4      # configurations whose tool pose ArmKinematics.fk keeps


class UnreachableError(ValueError):
    """No joint configuration within the limits puts the tool point at the requested position."""


def dh_transform(a_m: float, alpha_rad: float, d_m: float, theta_rad: float) -> Array:
    """Standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``."""
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    return np.array([
        ct, -st * ca, st * sa, a_m * ct,
        st, ct * ca, -ct * sa, a_m * st,
        0.0, sa, ca, d_m,
        0.0, 0.0, 0.0, 1.0,
    ]).reshape(4, 4)          # (a flat list: cheaper to convert than nested rows)


class ArmKinematics:
    """Forward/inverse kinematics and Jacobians of the 4-DoF arm, all in the arm base frame."""

    def __init__(self, cfg: ArmConfig) -> None:
        self.cfg = cfg
        self.joints = cfg.joints
        self.lower_rad = cfg.lower_rad
        self.upper_rad = cfg.upper_rad
        self._T_4_ee = make_T(np.eye(3), [0.0, 0.0, cfg.tool.offset_along_axis_m])
        self._fk_cache: dict[bytes, list[Array]] = {}
        j2, j3, j4 = cfg.joints[1], cfg.joints[2], cfg.joints[3]
        d_tool = j4.d_m + cfg.tool.offset_along_axis_m
        # Elbow-to-tool vector in frame 2, after the elbow's rotation: a3 x3 + d x(z3), a fixed length at a
        # fixed angle beta from x3 (see the module docstring).
        self._l_forearm = math.hypot(j3.a_m, d_tool)
        self._beta = math.atan2(-d_tool * math.sin(j3.alpha_rad), j3.a_m)
        self._a2 = j2.a_m
        if abs(math.sin(j3.alpha_rad)) < 1e-9 or cfg.joints[1].alpha_rad != 0.0 or j2.d_m or j3.d_m:
            raise ConfigError("the inverse kinematics expects the ECA's structure: alpha2 = 0, "
                              "alpha3 = +-pi/2, d2 = d3 = 0")

    # ----------------------------------------------------------------------------------------------------
    # Forward kinematics

    def fk_all(self, q: ArrayLike) -> list[Array]:
        """``[T_base_0 (identity), T_base_1, ..., T_base_4, T_base_ee]``: every link frame and the tool."""
        q = self._q(q)
        frames = [np.eye(4)]
        T = np.eye(4)
        for j, qi in zip(self.joints, q, strict=True):
            T = T @ dh_transform(j.a_m, j.alpha_rad, j.d_m, qi + j.theta_offset_rad)
            frames.append(T)
        frames.append(T @ self._T_4_ee)
        return frames

    def fk(self, q: ArrayLike) -> Array:
        """``T_base_ee``: the tool frame (origin at the V-shaped tool point, z along the forearm axis).
        The results of the last few configurations are kept: callers ask for the same ones several times a
        step (the true and the estimated joints, for the stub's truth)."""
        return self._frames(q)[-1].copy()

    def _frames(self, q: ArrayLike) -> list[Array]:
        """:meth:`fk_all`, kept for the last few configurations (read-only: callers copy what they
        return)."""
        q = self._q(q)
        key = q.tobytes()
        frames = self._fk_cache.get(key)
        if frames is None:
            frames = self.fk_all(q)
            if len(self._fk_cache) >= _FK_CACHE_SIZE:
                del self._fk_cache[next(iter(self._fk_cache))]   # the oldest
            self._fk_cache[key] = frames
        return frames

    def jacobian(self, q: ArrayLike) -> Array:
        """Geometric Jacobian (6 x 4) at the tool point: rows ``[vx vy vz wx wy wz]`` in the base frame.

        Column i is ``[z_{i-1} x (p_ee - o_{i-1}); z_{i-1}]`` for revolute joint i.
        """
        frames = self._frames(q)
        px, py, pz = frames[-1][:3, 3].tolist()
        J = np.zeros((6, N_JOINTS))
        for i in range(N_JOINTS):
            F = frames[i]
            zx, zy, zz = F[:3, 2].tolist()
            ox, oy, oz = F[:3, 3].tolist()
            dx, dy, dz = px - ox, py - oy, pz - oz
            # z x (p_ee - o), written out: numpy's cross costs more than the rest of the column.
            J[0, i] = zy * dz - zz * dy
            J[1, i] = zz * dx - zx * dz
            J[2, i] = zx * dy - zy * dx
            J[3, i], J[4, i], J[5, i] = zx, zy, zz
        return J

    def position_jacobian(self, q: ArrayLike) -> Array:
        """The position rows (3 x 4) of :meth:`jacobian`; column 4 is zero (the tool is on joint 4's axis)."""
        return self.jacobian(q)[:3, :]

    def within_limits(self, q: ArrayLike, tol_rad: float = 1e-9) -> bool:
        q = self._q(q)
        return bool(np.all(q >= self.lower_rad - tol_rad) and np.all(q <= self.upper_rad + tol_rad))

    def clip_to_limits(self, q: ArrayLike) -> Array:
        return np.clip(self._q(q), self.lower_rad, self.upper_rad)

    # ----------------------------------------------------------------------------------------------------
    # Inverse kinematics

    def ik_candidates(self, position_base_m: ArrayLike) -> list[Array]:
        """Every (q1, q2, q3) placing the tool point at the position, ignoring limits (q4 = 0)."""
        p = np.asarray(position_base_m, dtype=float).reshape(3)
        j1 = self.joints[0]
        r_xy = math.hypot(p[0], p[1])
        out: list[Array] = []
        slews = [math.atan2(p[1], p[0]), math.atan2(-p[1], -p[0])] if r_xy > 1e-12 else [0.0]
        for k, theta1 in enumerate(slews):
            r = r_xy if k == 0 else -r_xy
            # The planar chain in frame 1 (u along x1, v along y1 = z0), from frame 1's origin.
            u = r - j1.a_m
            v = p[2] - j1.d_m
            c_phi = (u * u + v * v - self._a2**2 - self._l_forearm**2) / (2.0 * self._a2 * self._l_forearm)
            if c_phi > 1.0 + 1e-12 or c_phi < -1.0 - 1e-12:
                continue
            c_phi = max(-1.0, min(1.0, c_phi))
            for sign in (1.0, -1.0):
                phi = sign * math.acos(c_phi)       # angle of the forearm vector relative to link 2
                theta2 = math.atan2(v, u) - math.atan2(self._l_forearm * math.sin(phi),
                                                       self._a2 + self._l_forearm * math.cos(phi))
                theta3 = phi - self._beta
                q = np.array([theta1 - j1.theta_offset_rad,
                              theta2 - self.joints[1].theta_offset_rad,
                              theta3 - self.joints[2].theta_offset_rad,
                              0.0])
                q[:3] = [self._nearest_in_range(q[i], i) for i in range(3)]
                out.append(q)
                if c_phi in (1.0, -1.0):
                    break
        return out

    def ik(self, position_base_m: ArrayLike, q_seed: ArrayLike | None = None, *,
           jaw_angle_rad: float | None = None, respect_limits: bool = True) -> Array:
        """Joints that put the tool point at ``position_base_m`` (base frame).

        Joint 4 is ``jaw_angle_rad`` if given, else the seed's value (else 0). Among the solutions within the
        joint limits, the nearest to the seed (else to the stowed pose) is returned. With
        ``respect_limits=False`` (estimation from a measurement), the nearest solution is returned whatever
        the limits. Raises :class:`UnreachableError` when there is none.
        """
        seed = self._q(self.cfg.stowed_q_rad if q_seed is None else q_seed)
        p = np.asarray(position_base_m, dtype=float).reshape(3)
        candidates = self.ik_candidates(p)
        if not candidates:
            reach = self._a2 + self._l_forearm
            raise UnreachableError(f"position {np.round(p, 4).tolist()} m is beyond the arm's reach "
                                   f"(shoulder-to-tool distance must be within {reach:.3f} m and "
                                   f"{abs(self._a2 - self._l_forearm):.3f} m)")
        q4 = seed[3] if jaw_angle_rad is None else float(jaw_angle_rad)
        for q in candidates:
            q[3] = q4
        if respect_limits:
            candidates = [q for q in candidates if self.within_limits(q, tol_rad=1e-7)]
            if not candidates:
                raise UnreachableError(f"position {np.round(p, 4).tolist()} m is within reach but every "
                                       "solution breaks a joint limit")
            candidates = [self.clip_to_limits(q) for q in candidates]
        return min(candidates, key=lambda q: float(np.sum((q[:3] - seed[:3]) ** 2)))

    def reachable(self, position_base_m: ArrayLike) -> bool:
        try:
            self.ik(position_base_m)
        except UnreachableError:
            return False
        return True

    def jaw_angle_from_rotation(self, q123: ArrayLike, R_base_ee: ArrayLike) -> float:
        """Joint 4 that best matches an observed tool orientation, given joints 1-3.

        ``R_3_ee = R_base_3(q)^T R_base_ee = Rz(q4 + offset4)`` for the 4-DoF arm; with a measured rotation
        (not exactly of that form) the angle of its projection on the x-y plane is used.
        """
        q = np.zeros(N_JOINTS)
        q[:3] = np.asarray(q123, dtype=float).reshape(-1)[:3]
        R_base_3 = self.fk_all(q)[3][:3, :3]
        R_3_ee = R_base_3.T @ np.asarray(R_base_ee, dtype=float)
        theta4 = math.atan2(R_3_ee[1, 0] - R_3_ee[0, 1], R_3_ee[0, 0] + R_3_ee[1, 1])
        return float(wrap_angle(theta4 - self.joints[3].theta_offset_rad))

    def ik_pose(self, T_base_ee: ArrayLike, q_seed: ArrayLike | None = None, *,
                respect_limits: bool = False) -> Array:
        """Joints 1-3 from the tool position and joint 4 from the tool orientation (eq. 13's inverse)."""
        T = np.asarray(T_base_ee, dtype=float)
        q = self.ik(T[:3, 3], q_seed, respect_limits=respect_limits)
        q4 = self.jaw_angle_from_rotation(q[:3], T[:3, :3])
        if q_seed is not None:  # keep the estimate continuous with the seed rather than jumping by 2 pi
            q4 = float(self._q(q_seed)[3] + wrap_angle(q4 - self._q(q_seed)[3]))
        q[3] = q4
        return q

    # ----------------------------------------------------------------------------------------------------

    def _nearest_in_range(self, angle: float, i: int) -> float:
        """The 2 pi-equivalent of ``angle`` closest to the middle of joint i's range."""
        mid = 0.5 * (self.lower_rad[i] + self.upper_rad[i])
        return float(mid + wrap_angle(angle - mid))

    @staticmethod
    def _q(q: ArrayLike) -> Array:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (N_JOINTS,):
            raise ValueError(f"expected {N_JOINTS} joint angles, got {q.shape[0]}")
        return q

