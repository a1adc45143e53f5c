"""The simulated ECA arm: true joint motion, the drivers' speed shaping, and relative hall-effect encoders
read through a non-linear piston transmission (paper sec. VI; ``vehicles/config/arm.yaml``).

What is simulated, per control step ``step(dt_s)``:

- **Joint motion.** The true angles integrate the last joint-velocity command, shaped as the ECA's drivers
  do (:func:`shape_joint_speeds`): a command smaller than the dead-band is a stop, one between the
  dead-band and the minimum commanded speed (0.06 rad/s for joints 1-3, 0.2 rad/s for the jaw rotation)
  is raised to the minimum, and one above the maximum is clipped. A joint stops at its mechanical limits
  (``at_limits``, the simulation's truth: the drivers report no such flag). A command that is not renewed
  within ``command_timeout_s`` stops the arm. Joint motion is kinematic: no arm dynamics, no load, no lag.
- **Encoders.** Joints 1-3 are driven by linear pistons, so their hall-effect counts measure piston
  length. The piston acts between a pivot on the previous link at distance ``a`` from the crank's axis and
  one on the crank at ``b``; with ``psi`` the angle between the two pivot arms (``PistonConfig``), its
  length is given by the law of cosines::

      L(q) = sqrt(a^2 + b^2 - 2 a b cos(psi(q))),   psi(q) = psi_mid + direction * swing_ratio * (q - q_mid)

  The driver converts length back to angle with a *linear* law, the tangent at the middle of the range::

      q_hall = q_mid + (L(q) - L(q_mid)) / L'(q_mid)

  ``psi_mid`` is chosen at the inflection of ``L(psi)`` (``cos psi = b / a``), so the conversion's error
  is cubic in the distance from the middle: hundredths of a degree near the middle of the range, 1-2 deg
  at the ends, which is 1-3 cm at the tool near the edges of the workspace and a few mm in the middle, the
  behaviour the paper reports. The jaw rotation is direct-drive: its counts are linear in the angle.
  Counts are relative: at power-up they are off by an unknown zero (uniform in
  ``+-zero_offset_range_rad``, drawn from the generator) until :meth:`StubArm.set_zero` is called with
  every joint against a mechanical limit. Zeroing at a limit fixes the piston's absolute length (known
  there from the geometry); from then on the reading is the linear law above, plus a small noise (on the
  piston length for joints 1-3, on the angle for joint 4). So right after ``set_zero`` a reading is the
  linear law's value for the limit, which differs from the limit angle by the transmission error there
  (up to about 2 deg), not the limit angle itself.
  A piston acting directly on a joint (``swing_ratio`` 1) over the ECA's 90-120 deg ranges would make a
  linear law err by 5-10 deg at the ends; ``swing_ratio`` < 1 stands for a lever between the crank and the
  joint, chosen so that the error is of the size the paper reports.
- **Jaw.** Opening or closing takes ``jaw.actuation_time_s``.

- **Kinematic model error.** The paper also blames "the uncertainty in the kinematics model": the
  simulated arm's true DH lengths and angle offsets differ from the nominal table by small random amounts
  (``model_errors`` in the configuration, drawn once from the generator; ``model_errors=False`` for an
  exact arm). All truth (``T_base_ee``, the marker, the capsules) uses the true kinematics.

Simplified relative to the real arm: the transmission's only error is the linearisation (no backlash, no
compliance, no load-dependent deflection), and the piston geometry is this project's choice, not the
ECA's.

>>> import numpy as np
>>> from iauv.vehicles.arm_kinematics import load_arm_config
>>> arm = StubArm(load_arm_config(), np.random.default_rng(0))
>>> arm.set_joint_velocities([0.0, 0.03, 0.0, 0.0])  # raised to the 0.06 rad/s minimum
>>> arm.step(1.0)
>>> round(float(arm.q_true_rad[1] - arm.cfg.stowed_q_rad[1]), 3)
0.06
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.arm_kinematics import N_JOINTS, ArmConfig, ArmKinematics
from iauv.vehicles.hal import JointEncoderReading

LIMIT_EPS_RAD = 1e-9


def shape_joint_speeds(qdot_radps: ArrayLike, cfg: ArmConfig) -> Array:
    """The speeds the ECA's drivers actually apply for a joint-velocity command.

    Per joint: ``|cmd| < deadband`` gives 0; ``deadband <= |cmd| < min`` gives ``sign(cmd) * min``;
    ``|cmd| > max`` gives ``sign(cmd) * max``; anything else is applied as commanded.
    """
    cmd = np.asarray(qdot_radps, dtype=float).reshape(N_JOINTS).tolist()
    out = [0.0] * N_JOINTS
    for i, (c, joint) in enumerate(zip(cmd, cfg.joints, strict=True)):
        mag = abs(c)
        if c == 0.0 or mag < joint.deadband_radps or not math.isfinite(c):
            continue
        speed = min(max(mag, joint.min_speed_radps), joint.max_speed_radps)
        out[i] = speed if c > 0.0 else -speed
    return np.array(out)


def perturbed_kinematics(cfg: ArmConfig, rng: np.random.Generator) -> ArmConfig:
    """A copy of ``cfg`` whose DH ``a``, ``d`` (where non-zero) and ``theta_offset`` are perturbed by
    ``cfg.model_errors``: the true arm that the nominal DH table describes only approximately."""
    me = cfg.model_errors
    joints = []
    for j in cfg.joints:
        da, dd = rng.normal(0.0, me.link_length_std_m, 2)
        dth = rng.normal(0.0, me.theta_offset_std_rad)
        update: dict[str, float] = {"theta_offset_rad": j.theta_offset_rad + dth}
        if j.a_m != 0.0:
            update["a_m"] = j.a_m + da
        if j.d_m != 0.0:
            update["d_m"] = j.d_m + dd
        joints.append(j.model_copy(update=update))
    return cfg.model_copy(update={"joints": joints})


class PistonTransmission:
    """The driver's view of joints 1-3: piston length and its linear conversion to an angle."""

    def __init__(self, cfg: ArmConfig) -> None:
        self.cfg = cfg
        # The driver's linear law per joint, (q_mid, L(q_mid), dL/dq at q_mid): constants of the arm.
        self._linear = [None if j.piston is None else
                        (j.mid_rad, float(j.piston.length_m(j.mid_rad, j.mid_rad)),
                         j.piston.dlength_dq(j.mid_rad, j.mid_rad))
                        for j in cfg.joints]

    def piston_length_m(self, q_rad: ArrayLike) -> Array:
        """Piston length of each joint (NaN for the direct-drive jaw rotation)."""
        q = np.asarray(q_rad, dtype=float).reshape(N_JOINTS)
        out = np.full(N_JOINTS, np.nan)
        for i, j in enumerate(self.cfg.joints):
            if j.piston is not None:
                out[i] = j.piston.length_m(q[i], j.mid_rad)
        return out

    def length_to_angle(self, i: int, length_m: float) -> float:
        """The driver's linear law for joint i: tangent of L(q) at the middle of the range."""
        law = self._linear[i]
        assert law is not None
        mid_rad, L_mid, dL_dq = law
        return mid_rad + (length_m - L_mid) / dL_dq

    def reading_rad(self, q_rad: ArrayLike, length_noise_m: ArrayLike | None = None,
                    angle_noise_rad: float = 0.0) -> Array:
        """Initialised encoder readings for true angles ``q_rad`` (noise-free unless noise is given)."""
        q = np.asarray(q_rad, dtype=float).reshape(N_JOINTS)
        noise = np.zeros(N_JOINTS) if length_noise_m is None else np.asarray(length_noise_m, dtype=float)
        lengths = self.piston_length_m(q)
        out = q.copy()
        for i, j in enumerate(self.cfg.joints):
            if j.piston is not None:
                out[i] = self.length_to_angle(i, float(lengths[i] + noise[i]))
        out[3] = q[3] + angle_noise_rad
        return out

    def error_rad(self, q_rad: ArrayLike) -> Array:
        """Noise-free transmission error ``reading - true`` per joint (0 for the jaw rotation)."""
        q = np.asarray(q_rad, dtype=float).reshape(N_JOINTS)
        return self.reading_rad(q) - q


class StubArm:
    """Simulated arm. Truth: ``q_true_rad``, ``T_base_ee()``, ``T_base_jaw_marker()``, ``segments_base()``.
    Device side: ``set_joint_velocities``, ``set_jaw``, ``read_encoders``, ``set_zero``, ``step``."""

    def __init__(self, cfg: ArmConfig, rng: np.random.Generator, *, q0_rad: ArrayLike | None = None,
                 t0_s: float = 0.0, model_errors: bool = True) -> None:
        self.cfg = cfg
        self._rng = rng
        self.true_cfg = perturbed_kinematics(cfg, rng) if model_errors else cfg
        self.kin = ArmKinematics(self.true_cfg)   # the arm's true kinematics, not the nominal model
        self.transmission = PistonTransmission(cfg)
        q0 = np.asarray(cfg.stowed_q_rad if q0_rad is None else q0_rad, dtype=float).reshape(N_JOINTS)
        self._lower_rad, self._upper_rad = cfg.lower_rad, cfg.upper_rad   # (properties that build arrays)
        self._q = np.clip(q0, self._lower_rad, self._upper_rad)
        self._qdot = np.zeros(N_JOINTS)
        self._cmd = np.zeros(N_JOINTS)
        self._t = float(t0_s)
        self._cmd_t = -np.inf
        r = cfg.encoders.zero_offset_range_rad
        self._zero_offset = rng.uniform(-r, r, N_JOINTS)   # unknown counts' zero at power-up
        self._initialised = False
        self._jaw = 1.0 if cfg.jaw.initially_closed else 0.0   # 0 open .. 1 closed
        self._jaw_target = self._jaw

    # --- device side ----------------------------------------------------------------------------------

    def set_joint_velocities(self, qdot_radps: ArrayLike) -> None:
        """Command joint velocities (rad/s); held until renewed or until ``command_timeout_s`` passes."""
        self._cmd = np.asarray(qdot_radps, dtype=float).reshape(N_JOINTS).copy()
        self._cmd_t = self._t

    def set_jaw(self, closed: bool) -> None:
        self._jaw_target = 1.0 if closed else 0.0

    def step(self, dt_s: float) -> None:
        """Advance by ``dt_s``: integrate the shaped command, stop at the limits, move the jaw."""
        if dt_s <= 0.0:
            return
        cmd = self._cmd if self._t - self._cmd_t <= self.cfg.command_timeout_s + 1e-12 else np.zeros(N_JOINTS)
        v = shape_joint_speeds(cmd, self.cfg)
        q_new = np.minimum(np.maximum(self._q + v * dt_s, self._lower_rad), self._upper_rad)   # (= np.clip)
        self._qdot = (q_new - self._q) / dt_s
        self._q = q_new
        rate = dt_s / self.cfg.jaw.actuation_time_s
        self._jaw += min(max(self._jaw_target - self._jaw, -rate), rate)
        self._t += dt_s

    def read_encoders(self) -> JointEncoderReading:
        """Hall-effect readings now: relative to an unknown zero until initialised, then the driver's
        linear conversion of the piston lengths (joints 1-3) plus noise."""
        enc = self.cfg.encoders
        noise = self._rng.normal(0.0, enc.noise_std_m, N_JOINTS) if enc.noise_std_m > 0 else None
        a_noise = float(self._rng.normal(0.0, enc.jaw_rotate_noise_std_rad)) if enc.jaw_rotate_noise_std_rad \
            else 0.0
        # Before initialisation the zero is the power-up one; after, the one fixed at the limits.
        reading = self.transmission.reading_rad(self._q, noise, a_noise) + self._zero_offset
        return JointEncoderReading(t_s=self._t, hall_counts_rad=reading)

    def drive_to_limits_and_zero(self, dt_s: float, speed_radps: float = 0.25, max_steps: int = 2000) -> None:
        """The whole initialisation at the device (paper sec. VI), for tests and benchmarks that drive the
        arm without the mission's ``initialise_arm``: every joint moves at ``speed_radps`` towards its
        initialisation limit (``init_limit`` in ``arm.yaml``) until all are against a limit, then
        :meth:`set_zero` (which raises if ``max_steps`` steps of ``dt_s`` were not enough)."""
        direction = np.array([-1.0 if j.init_limit == "lower" else 1.0 for j in self.cfg.joints])
        for _ in range(max_steps):
            if all(self.at_limits):
                break
            self.set_joint_velocities(speed_radps * direction)
            self.step(dt_s)
        self.set_zero()

    def set_zero(self) -> None:
        """Initialisation (paper sec. VI): the counts' zero is fixed so that each reading becomes the
        driver's value for the joint's initialisation limit (``init_limit`` in ``arm.yaml``). Right only
        with every joint pressed against that limit, which the caller must have made sure of (by driving
        the joints until the counts stop); zeroed elsewhere, the readings are off by the distance to the
        limit, as on the real arm."""
        lo, hi = self.cfg.lower_rad, self.cfg.upper_rad
        # The counts at this instant carry noise, which becomes a small permanent bias of the zero.
        enc = self.cfg.encoders
        noise = self._rng.normal(0.0, enc.noise_std_m, N_JOINTS) if enc.noise_std_m > 0 else None
        limit = np.where([j.init_limit == "lower" for j in self.cfg.joints], lo, hi)
        counted = self.transmission.reading_rad(self._q, noise)
        self._zero_offset = self.transmission.reading_rad(limit) - counted
        self._initialised = True

    # --- state and truth ------------------------------------------------------------------------------

    @property
    def t_s(self) -> float:
        return self._t

    @property
    def initialised(self) -> bool:
        return self._initialised

    @property
    def q_true_rad(self) -> Array:
        return self._q.copy()

    @property
    def qdot_true_radps(self) -> Array:
        """Joint velocities actually applied over the last step."""
        return self._qdot.copy()

    @property
    def at_limits(self) -> tuple[bool, ...]:
        lo, hi = self.cfg.lower_rad, self.cfg.upper_rad
        return tuple(bool(x) for x in (self._q <= lo + LIMIT_EPS_RAD) | (self._q >= hi - LIMIT_EPS_RAD))

    @property
    def jaw_closed(self) -> bool:
        return self._jaw >= 1.0 - 1e-9

    @property
    def jaw_open(self) -> bool:
        return self._jaw <= 1e-9

    @property
    def jaw_fraction_closed(self) -> float:
        return self._jaw

    def T_base_ee(self) -> Array:
        """True pose of the V-shaped tool point (tool frame, z along the forearm axis) in the arm base."""
        return self.kin.fk(self._q)

    def T_base_tool(self) -> Array:
        """Same as :meth:`T_base_ee`: the V-shaped tool point is the end-effector frame's origin."""
        return self.T_base_ee()

    def T_base_jaw_marker(self) -> Array:
        """True pose of the jaw marker in the arm base frame."""
        return self.T_base_ee() @ self.cfg.T_ee_marker()

    def segments_base(self) -> list[tuple[Array, Array, float]]:
        """Link capsules ``(p0, p1, radius_m)`` in the base frame, for occlusion: slew housing, upper arm,
        elbow, and forearm with the jaw (up to the tool point)."""
        frames = self.kin.fk_all(self._q)
        o = [T[:3, 3] for T in frames]
        radii = [j.link_radius_m for j in self.cfg.joints]
        return [(o[0], o[1], radii[0]), (o[1], o[2], radii[1]), (o[2], o[3], radii[2]),
                (o[3], o[5], radii[3])]
