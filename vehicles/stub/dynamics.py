"""Rigid-body dynamics of the stub Girona 500 and its thrusters, in Fossen's style.

Two models, chosen by ``tank.yaml`` ``physics.roll_pitch``: :func:`step_lists_6dof` with roll and pitch as
passively stable degrees of freedom (the default; compiled by numba from :func:`step_6dof`) and
:func:`step_lists` in 4 DoF (surge, sway, heave, yaw; roll and pitch held at zero). With body velocity
``nu = [u, v, w, p, q, r]`` and the velocity relative to the water ``nu_r = nu - nu_c`` (``nu_c`` the
current rotated into the body frame), the model is Fossen's
(Handbook of Marine Craft Hydrodynamics and Motion Control, 2011: ch. 6 for the rigid body and
hydrodynamics, ch. 4 for the restoring forces, ch. 10 for currents)::

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

with the added mass ``M_A`` and the damping ``D(nu_r) = D_l + D_q |nu_r|`` of
``vehicles/config/girona500.yaml``. For a current constant in NED, ``nu_c`` turns with the vehicle:
``nu_c_dot = -S(omega) nu_c``. The body origin is the centre of gravity; the thrusters' positions in the
layout give their moments (the thruster allocation matrix), the contact forces act at the probes and the
hull points (:mod:`vehicles.stub.contact`).

**4 DoF.** In the horizontal plane the Coriolis terms are::

    C_RB nu   = [-m v r,  m u r, 0]                        (surge, sway, yaw rows)
    C_A nu_r  = [-Yv v_r r, Xu u_r r, (Yv - Xu) u_r v_r]   (Xu, Yv the added masses; Munk moment)

and the roll and pitch moments of ``tau`` are ignored (no restoring forces: neutrally buoyant).

**6 DoF.** The full rigid-body and added-mass Coriolis terms of a diagonal inertia (``-m omega x v``,
``-omega x I omega``, ``-omega x (M_A v_r)`` and the Munk moments ``-v_r x (M_A v_r)``); the restoring
moments of a neutrally buoyant vehicle whose centre of buoyancy ``r_b`` (``centre_of_buoyancy_m``) is above
its centre of gravity (Fossen eq. 4.6 with ``W = B``, ``r_g = 0``)::

    K = -W (y_b cos(theta) cos(phi) - z_b cos(theta) sin(phi))
    M =  W (z_b sin(theta) + x_b cos(theta) cos(phi))
    N = -W (x_b cos(theta) sin(phi) + y_b sin(theta))

(for ``r_b = (0, 0, -BG)``: ``K = -W BG cos(theta) sin(phi)``, ``M = -W BG sin(theta)``); the roll and pitch
damping and inertia of ``girona500.yaml``'s rotational entries; and the moment of the translational drag
``D(nu_r) nu_r`` acting at the hulls' centre, taken at the centre of buoyancy (so the drag of a surge, or the
tank jet's push across the hull, pitches or rolls the vehicle; the jet's yaw moment from where along the
hull it pushes is added by the world). Attitude kinematics ``Theta_dot = T(Theta) omega`` (Fossen eq. 2.29).
Nominally ``W BG`` = 48 N m/rad against 130 N m s of damping and 8 kg m^2 of inertia: roll and pitch are
overdamped, returning level with a 2.7 s time constant.

Integration is semi-implicit (symplectic Euler): each velocity is advanced with its damping treated
implicitly, ``nu' = (M nu + dt (F + d nu_c)) / (M + dt d)`` with ``d = D_l + D_q |nu_r|`` taken at the old
velocity, then the pose is advanced with the new velocity (at mid-step heading in 4 DoF; in 6 DoF with the
rotation at mid-step to first order, ``R (I + dt/2 S(omega))``). The damping term cannot make it unstable
at any step; at the stub's dt of 0.05 s the explicit Coriolis and restoring terms are far inside their
stability limit (the restoring stiffness gives ``omega_n dt`` = 0.12).

Simplifications: constant added mass and damping coefficients (no dependence on the vehicle's attitude or
on the arm's configuration), no rotational added mass (girona500.yaml has none), the centre of gravity at
the body origin, the drag's point of action fixed (not dependent on the direction of the flow), the
centre of buoyancy not drawn per run.

>>> from iauv.vehicles.params import load_vehicle_params
>>> params = load_vehicle_params()
>>> s = RigidBodyState.at([0.0, 0.0, 2.0], 0.0)
>>> for _ in range(1500):
...     s = dynamics_step(s, [280.0, 0, 0, 0, 0, 0], [0.0, 0.0, 0.0], params, 0.02)
>>> round(float(s.nu[0]), 2)   # sqrt(280 / 148)
1.38
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from iauv.geometry import Array
from iauv.vehicles.params import VehicleParams
from iauv.vehicles.stub.config import PlantSpread, ThrusterImperfections


def _vec6(values: ArrayLike | None) -> Array:
    if values is None:
        return np.zeros(6)
    out = np.array(values, dtype=float).reshape(6)
    return out


@dataclass
class RigidBodyState:
    """True state of the vehicle: NED pose ``eta = [x, y, z, roll, pitch, yaw]`` (m, rad) and body twist
    ``nu = [u, v, w, p, q, r]`` (m/s, rad/s)."""

    eta: Array = field(default_factory=lambda: np.zeros(6))
    nu: Array = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        self.eta = _vec6(self.eta)
        self.nu = _vec6(self.nu)

    @classmethod
    def at(cls, position_m: ArrayLike, yaw_rad: float = 0.0, nu: ArrayLike | None = None) -> RigidBodyState:
        """A state at ``position_m`` (NED) heading ``yaw_rad``, level, with twist ``nu`` (default at rest)."""
        p = np.asarray(position_m, dtype=float).reshape(3)
        return cls(np.array([p[0], p[1], p[2], 0.0, 0.0, float(yaw_rad)]), _vec6(nu))

    def copy(self) -> RigidBodyState:
        return RigidBodyState(self.eta.copy(), self.nu.copy())

    @property
    def position_m(self) -> Array:
        return self.eta[:3]

    @property
    def yaw_rad(self) -> float:
        return float(self.eta[5])


@dataclass(frozen=True)
class _Coefficients:
    """Per-DoF constants precomputed from :class:`VehicleParams` for the hot path."""

    m: float
    xu: float     # added masses (positive numbers: -X_udot, -Y_vdot, -Z_wdot, -N_rdot)
    yv: float
    zw: float
    nr: float
    m11: float
    m22: float
    m33: float
    m66: float
    dl: tuple[float, float, float, float]   # linear damping u, v, w, r
    dq: tuple[float, float, float, float]   # quadratic damping u, v, w, r
    # Roll and pitch (the 6-DoF step only).
    ix: float = 0.0
    iy: float = 0.0
    iz: float = 0.0
    m44: float = 0.0                        # Ixx - K_pdot
    m55: float = 0.0                        # Iyy - M_qdot
    dl_pq: tuple[float, float] = (0.0, 0.0)  # linear damping p, q
    dq_pq: tuple[float, float] = (0.0, 0.0)  # quadratic damping p, q
    wb: tuple[float, float, float] = (0.0, 0.0, 0.0)   # W r_b: weight times the centre of buoyancy (N m)
    r_cp: tuple[float, float, float] = (0.0, 0.0, 0.0)  # where the translational drag acts (m, body)
    # the 6-DoF step's constants in one float64 array (its compiled step takes them so)
    packed_6dof: Array = field(default_factory=lambda: np.zeros(0), compare=False)


_COEFFICIENTS: dict[int, tuple[VehicleParams, _Coefficients]] = {}


def coefficients(params: VehicleParams) -> _Coefficients:
    """The model constants of ``params`` (cached per params object)."""
    hit = _COEFFICIENTS.get(id(params))
    if hit is not None and hit[0] is params:
        return hit[1]
    a = params.added_mass
    dl = params.linear_damping
    dq = params.quadratic_damping
    m = float(params.mass_kg)
    ix, iy, iz = (float(v) for v in params.inertia_kgm2)
    weight = m * float(params.gravity_mps2)
    rb = tuple(float(v) for v in params.centre_of_buoyancy_m)
    c = _Coefficients(
        m=m, xu=float(a[0]), yv=float(a[1]), zw=float(a[2]), nr=float(a[5]),
        m11=m + a[0], m22=m + a[1], m33=m + a[2], m66=iz + a[5],
        dl=(float(dl[0]), float(dl[1]), float(dl[2]), float(dl[5])),
        dq=(float(dq[0]), float(dq[1]), float(dq[2]), float(dq[5])),
        ix=ix, iy=iy, iz=iz, m44=ix + float(a[3]), m55=iy + float(a[4]),
        dl_pq=(float(dl[3]), float(dl[4])), dq_pq=(float(dq[3]), float(dq[4])),
        wb=(weight * rb[0], weight * rb[1], weight * rb[2]), r_cp=(rb[0], rb[1], rb[2]),  # type: ignore[arg-type]
    )
    dl, dq = c.dl, c.dq
    c = replace(c, packed_6dof=np.array((
        c.m, c.xu, c.yv, c.zw, c.m11, c.m22, c.m33, c.m44, c.m55, c.m66, c.ix, c.iy, c.iz,
        dl[0], dl[1], dl[2], dl[3], dq[0], dq[1], dq[2], dq[3],
        c.dl_pq[0], c.dl_pq[1], c.dq_pq[0], c.dq_pq[1],
        *c.wb, *c.r_cp), dtype=np.float64))
    _COEFFICIENTS[id(params)] = (params, c)
    return c


def step_lists(eta: list[float], nu: list[float], tau: list[float], current_ned_mps: list[float],
               c: _Coefficients, dt_s: float) -> tuple[list[float], list[float]]:
    """The dynamics step on plain lists (the world's hot path); see :func:`dynamics_step`."""
    x, y, z, _, _, psi = eta
    u, v, w, _, _, r = nu
    cy = math.cos(psi)
    sy = math.sin(psi)
    # Current in the body frame (roll = pitch = 0): nu_c = R(psi)^T v_c.
    cn, ce, cd = current_ned_mps
    uc = cy * cn + sy * ce
    vc = -sy * cn + cy * ce
    wc = cd
    ur = u - uc
    vr = v - vc
    wr = w - wc
    m = c.m
    dl = c.dl
    dq = c.dq
    # Explicit forces: thrust and contact + rigid-body and added-mass Coriolis + M_A nu_c_dot,
    # with nu_c_dot = -S(omega) nu_c = [r vc, -r uc, 0].
    fx = tau[0] + m * v * r + c.yv * vr * r + c.xu * r * vc
    fy = tau[1] - m * u * r - c.xu * ur * r - c.yv * r * uc
    fz = tau[2]
    fn = tau[5] + (c.xu - c.yv) * ur * vr
    # Semi-implicit damping: d (nu' - nu_c), d evaluated at the old relative velocity.
    du = dl[0] + dq[0] * abs(ur)
    dv = dl[1] + dq[1] * abs(vr)
    dw = dl[2] + dq[2] * abs(wr)
    dr = dl[3] + dq[3] * abs(r)
    u1 = (c.m11 * u + dt_s * (fx + du * uc)) / (c.m11 + dt_s * du)
    v1 = (c.m22 * v + dt_s * (fy + dv * vc)) / (c.m22 + dt_s * dv)
    w1 = (c.m33 * w + dt_s * (fz + dw * wc)) / (c.m33 + dt_s * dw)
    r1 = (c.m66 * r + dt_s * fn) / (c.m66 + dt_s * dr)
    # Kinematics, eta_dot = J(eta) nu, with the new velocities and the mid-step heading.
    psi_mid = psi + 0.5 * dt_s * r1
    cm = math.cos(psi_mid)
    sm = math.sin(psi_mid)
    psi1 = psi + dt_s * r1
    if psi1 >= math.pi or psi1 < -math.pi:
        psi1 = (psi1 + math.pi) % (2.0 * math.pi) - math.pi
    return (
        [x + dt_s * (cm * u1 - sm * v1), y + dt_s * (sm * u1 + cm * v1), z + dt_s * w1, 0.0, 0.0, psi1],
        [u1, v1, w1, 0.0, 0.0, r1],
    )


def step_6dof(eta: Sequence[float], nu: Sequence[float], tau: Sequence[float],
              current_ned_mps: Sequence[float], packed: Array, dt_s: float) -> tuple[float, ...]:
    """The 6-DoF dynamics step (see the module docstring for the equations) on scalars: ``eta``, ``nu``,
    ``tau`` (6 each), the current (3), the model constants ``packed`` (``_Coefficients.packed_6dof``) ->
    the new ``eta`` and ``nu`` as one 12-tuple. The world runs it compiled
    (:data:`step_6dof_compiled`, the same source); as Python it is the reference the compiled step is
    checked against, bit for bit (``tests/test_stub_dynamics.py``)."""
    x, y, z, phi, theta, psi = eta
    u, v, w, p, q, r = nu
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cy, sy = math.cos(psi), math.sin(psi)
    # R = R_world_body (ZYX); the current in the body frame is nu_c = R^T v_c.
    r00, r01, r02 = cy * ct, cy * st * sf - sy * cf, cy * st * cf + sy * sf
    r10, r11, r12 = sy * ct, sy * st * sf + cy * cf, sy * st * cf - cy * sf
    r20, r21, r22 = -st, ct * sf, ct * cf
    cn, ce, cd = current_ned_mps
    uc = r00 * cn + r10 * ce + r20 * cd
    vc = r01 * cn + r11 * ce + r21 * cd
    wc = r02 * cn + r12 * ce + r22 * cd
    ur = u - uc
    vr = v - vc
    wr = w - wc
    k = packed
    m, xu, yv, zw, m11, m22, m33, m44 = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7]
    m55, m66, ix, iy, iz, lu, lv, lw = k[8], k[9], k[10], k[11], k[12], k[13], k[14], k[15]
    lr, qu, qv, qw, qr, lp, lq, qp = k[16], k[17], k[18], k[19], k[20], k[21], k[22], k[23]
    qq, wbx, wby, wbz, xp, yp, zp = k[24], k[25], k[26], k[27], k[28], k[29], k[30]
    du = lu + qu * abs(ur)
    dv = lv + qv * abs(vr)
    dw = lw + qw * abs(wr)
    dr = lr + qr * abs(r)
    dp = lp + qp * abs(p)
    dqq = lq + qq * abs(q)
    # Explicit forces: thrust and contact, -C_RB nu - C_A(nu_r) nu_r + M_A nu_c_dot (nu_c_dot = -w x nu_c).
    fx = tau[0] + m * (v * r - w * q) + yv * vr * r - zw * wr * q + xu * (r * vc - q * wc)
    fy = tau[1] + m * (w * p - u * r) + zw * wr * p - xu * ur * r + yv * (p * wc - r * uc)
    fz = tau[2] + m * (u * q - v * p) + xu * ur * q - yv * vr * p + zw * (q * uc - p * vc)
    # Moments: Munk moments of the added mass, the rigid body's gyroscopic terms, the restoring moments
    # -g(eta) of a neutrally buoyant vehicle (Fossen 2011, eq. 4.6, r_g = 0) and the translational drag's
    # moment about the centre of gravity, acting at r_cp.
    fdx, fdy, fdz = -du * ur, -dv * vr, -dw * wr
    fk = (tau[3] + (yv - zw) * vr * wr + (iy - iz) * q * r
          - wby * ct * cf + wbz * ct * sf + yp * fdz - zp * fdy)
    fm = (tau[4] + (zw - xu) * ur * wr + (iz - ix) * r * p
          + wbz * st + wbx * ct * cf + zp * fdx - xp * fdz)
    fn = (tau[5] + (xu - yv) * ur * vr + (ix - iy) * p * q
          - wbx * ct * sf - wby * st + xp * fdy - yp * fdx)
    # Semi-implicit damping as in the 4-DoF step.
    u1 = (m11 * u + dt_s * (fx + du * uc)) / (m11 + dt_s * du)
    v1 = (m22 * v + dt_s * (fy + dv * vc)) / (m22 + dt_s * dv)
    w1 = (m33 * w + dt_s * (fz + dw * wc)) / (m33 + dt_s * dw)
    p1 = (m44 * p + dt_s * fk) / (m44 + dt_s * dp)
    q1 = (m55 * q + dt_s * fm) / (m55 + dt_s * dqq)
    r1 = (m66 * r + dt_s * fn) / (m66 + dt_s * dr)
    # Attitude, Theta_dot = T(Theta) omega (Fossen eq. 2.29), with the new rates at the old attitude. The
    # position moves with the rotation at mid-step to first order, R (I + dt/2 S(omega)): R applied to
    # v' = v + dt/2 omega x v (no trigonometry beyond the old attitude's).
    qs = q1 * sf + r1 * cf
    phi1 = phi + dt_s * (p1 + qs * st / ct)
    theta1 = theta + dt_s * (q1 * cf - r1 * sf)
    psi1 = psi + dt_s * qs / ct
    h = 0.5 * dt_s
    ub = u1 + h * (q1 * w1 - r1 * v1)
    vb = v1 + h * (r1 * u1 - p1 * w1)
    wb = w1 + h * (p1 * v1 - q1 * u1)
    dx = r00 * ub + r01 * vb + r02 * wb
    dy = r10 * ub + r11 * vb + r12 * wb
    dz = r20 * ub + r21 * vb + r22 * wb
    if psi1 >= math.pi or psi1 < -math.pi:
        psi1 = (psi1 + math.pi) % (2.0 * math.pi) - math.pi
    return (x + dt_s * dx, y + dt_s * dy, z + dt_s * dz, phi1, theta1, psi1, u1, v1, w1, p1, q1, r1)


# The same function compiled by numba (cache=True: compiled once per machine, as the filter's kernels).
# The explicit signature makes numba convert a caller's integers rather than compile another version.
step_6dof_compiled = njit(
    "UniTuple(f8, 12)(UniTuple(f8, 6), UniTuple(f8, 6), UniTuple(f8, 6), UniTuple(f8, 3), f8[::1], f8)",
    cache=True)(step_6dof)


def step_lists_6dof(eta: list[float], nu: list[float], tau: list[float], current_ned_mps: list[float],
                    c: _Coefficients, dt_s: float) -> tuple[list[float], list[float]]:
    """The 6-DoF dynamics step on plain lists: :func:`step_lists` with roll and pitch as passively stable
    degrees of freedom (:func:`step_6dof`, compiled)."""
    r = step_6dof_compiled(tuple(eta), tuple(nu), tuple(tau), tuple(current_ned_mps), c.packed_6dof, dt_s)
    return list(r[:6]), list(r[6:])


def dynamics_step(state: RigidBodyState, tau_body: ArrayLike, current_ned_mps: ArrayLike,
                  params: VehicleParams, dt_s: float, *, roll_pitch: bool = False) -> RigidBodyState:
    """Advance ``state`` by ``dt_s`` under the body wrench ``tau_body = [X, Y, Z, K, M, N]`` (N, N m) in a
    water current ``current_ned_mps`` (NED, m/s). With ``roll_pitch`` the 6-DoF model
    (:func:`step_lists_6dof`); otherwise roll and pitch stay zero and ``K`` and ``M`` are ignored."""
    step = step_lists_6dof if roll_pitch else step_lists
    eta, nu = step(
        state.eta.tolist(), state.nu.tolist(), np.asarray(tau_body, dtype=float).reshape(6).tolist(),
        np.asarray(current_ned_mps, dtype=float).reshape(3).tolist(), coefficients(params), dt_s)
    return RigidBodyState(np.array(eta), np.array(nu))


def perturbed_params(params: VehicleParams, spread: PlantSpread, rng: np.random.Generator) -> VehicleParams:
    """A plant drawn around the nominal ``params``: each mass, inertia, added-mass and damping coefficient
    times its own factor ``1 + std N(0, 1)`` (clipped to ``[min_factor, 2 - min_factor]``), drawn in that
    order from ``rng``. The thrusters are left as they are (see :class:`ThrusterBank` for theirs)."""
    lo, hi = spread.min_factor, 2.0 - spread.min_factor

    def scaled(values: list[float], std: float) -> list[float]:
        f = np.clip(1.0 + std * rng.standard_normal(len(values)), lo, hi)
        return [float(v * k) for v, k in zip(values, f, strict=True)]

    return params.model_copy(update={
        "mass_kg": scaled([params.mass_kg], spread.mass_std)[0],
        "inertia_kgm2": scaled(list(params.inertia_kgm2), spread.inertia_std),
        "added_mass": scaled(list(params.added_mass), spread.added_mass_std),
        "linear_damping": scaled(list(params.linear_damping), spread.linear_damping_std),
        "quadratic_damping": scaled(list(params.quadratic_damping), spread.quadratic_damping_std),
    })


class ThrusterBank:
    """The vehicle's thrusters: setpoints in [-1, 1] with a first-order lag per thruster, thrust
    ``max_thrust_n * u |u|`` and the body wrench through the thruster allocation matrix.

    With ``imperfections`` (``vehicles/config/plant.yaml``) each unit's thrust is ``g_j max_thrust_n u |u|``
    with its own gain ``g_j = 1 + gain_std N(0, 1)`` (drawn once from ``rng``), times ``reverse_ratio`` when
    ``u < 0``, and zero while ``|u| < deadband``; the lag acts on the setpoint before these.

    The lag is discretised exactly, ``u += (sp - u) (1 - exp(-dt / T))``. The wrench of a step is that of the
    thrusters at mid-step, ``u_mid = u + (sp - u) (1 - exp(-dt / 2T))``: it stands for the thrust over the
    whole step to second order, where the end-of-step thrust would lead the true response by half a step
    (on 60 s of random thrust steps at dt 0.05 s this cuts the drift from a 1 ms reference from 5.1 to
    2.1 cm; ``tests/test_stub_dynamics.py``). A failed thruster produces no thrust whatever its setpoint
    until it is restored (then it spins up from zero through its lag).

    >>> from iauv.vehicles.params import load_vehicle_params
    >>> bank = ThrusterBank(load_vehicle_params())
    >>> for _ in range(100):
    ...     tau = bank.step([1.0, 1.0, 0.0, 0.0, 0.0], 0.02)
    >>> round(float(tau[0]))
    280
    """

    def __init__(self, params: VehicleParams, imperfections: ThrusterImperfections | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.names: tuple[str, ...] = tuple(t.name for t in params.thrusters)
        self.n = len(self.names)
        imp = imperfections or ThrusterImperfections()
        gains = [1.0] * self.n
        if imp.gain_std > 0.0:
            if rng is None:
                raise ValueError("a thruster gain spread needs a random generator")
            gains = np.clip(1.0 + imp.gain_std * rng.standard_normal(self.n), 0.5, 1.5).tolist()
        self.gains: tuple[float, ...] = tuple(gains)
        self._max = [float(t.max_thrust_n) * g for t, g in zip(params.thrusters, gains, strict=True)]
        self._deadband = float(imp.deadband)
        self._reverse = float(imp.reverse_ratio)
        self._tc = [float(t.time_constant_s) for t in params.thrusters]
        tam = params.thruster_allocation_matrix()
        self.tam: Array = tam
        # Columns as tuples of (row, coefficient) for the non-zero entries: cheap scalar accumulation.
        self._cols = [tuple((i, float(tam[i, j])) for i in range(6) if abs(tam[i, j]) > 1e-12)
                      for j in range(self.n)]
        self._u = [0.0] * self.n
        self._thrust = [0.0] * self.n
        self._failed = [False] * self.n
        self.failures = 0          # fail and restore calls so far: a watcher compares it to see a change
        self._alpha_dt = -1.0
        self._alpha = [1.0] * self.n
        self._alpha_mid = [1.0] * self.n

    def index(self, thruster: int | str) -> int:
        """Index of a thruster given by index or name; ValueError if there is no such thruster."""
        if isinstance(thruster, str):
            if thruster not in self.names:
                raise ValueError(f"no thruster named '{thruster}'; expected one of {list(self.names)}")
            return self.names.index(thruster)
        i = int(thruster)
        if not 0 <= i < self.n:
            raise ValueError(f"thruster index {i} out of range 0..{self.n - 1}")
        return i

    def fail(self, index: int | str) -> None:
        i = self.index(index)
        self.failures += 1
        self._failed[i] = True
        self._u[i] = 0.0
        self._thrust[i] = 0.0

    def restore(self, index: int | str) -> None:
        self.failures += 1
        self._failed[self.index(index)] = False

    @property
    def failed(self) -> tuple[bool, ...]:
        return tuple(self._failed)

    @property
    def thrust_n(self) -> Array:
        """Current thrust of each thruster (N)."""
        return np.array(self._thrust)

    @property
    def actual_setpoints(self) -> Array:
        """The lagged setpoints each thruster is actually running at."""
        return np.array(self._u)

    def step(self, setpoints: ArrayLike, dt_s: float) -> Array:
        """Advance the thrusters by ``dt_s`` towards ``setpoints`` (clipped to [-1, 1]); return the body
        wrench ``[X, Y, Z, K, M, N]`` they produce over the step (at mid-step, see the class docstring);
        :attr:`thrust_n` is the thrust at the end of the step."""
        sp = setpoints.tolist() if isinstance(setpoints, np.ndarray) else list(setpoints)
        return np.array(self.step_list(sp, dt_s))

    def step_list(self, sp: list[float], dt_s: float) -> list[float]:
        """:meth:`step` on plain lists (the world's hot path)."""
        if len(sp) != self.n:
            raise ValueError(f"expected {self.n} thruster setpoints, got {len(sp)}")
        if dt_s != self._alpha_dt:
            self._alpha = [1.0 - math.exp(-dt_s / tc) if tc > 0 else 1.0 for tc in self._tc]
            self._alpha_mid = [1.0 - math.exp(-0.5 * dt_s / tc) if tc > 0 else 1.0 for tc in self._tc]
            self._alpha_dt = dt_s
        tau = [0.0] * 6
        u = self._u
        # The thrust law of the class docstring (max_thrust_n g_j u |u|, times reverse_ratio below zero,
        # nothing inside the deadband), written out for the lagged setpoint and the mid-step one: this runs
        # per physics step and thruster, so no call per unit and the per-unit lists read from locals.
        failed, alpha, alpha_mid, thrust = self._failed, self._alpha, self._alpha_mid, self._thrust
        max_n, cols, deadband, reverse = self._max, self._cols, self._deadband, self._reverse
        for j in range(self.n):
            if failed[j]:
                continue
            s = float(sp[j])
            s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
            if s != s:  # NaN setpoint: treat as zero
                s = 0.0
            u0 = u[j]
            u_mid = u0 + (s - u0) * alpha_mid[j]
            uj = u0 + (s - u0) * alpha[j]
            u[j] = uj
            a = abs(uj)
            if a < deadband:
                thrust[j] = 0.0
            else:
                f = max_n[j] * uj * a
                thrust[j] = f * reverse if uj < 0.0 else f
            a = abs(u_mid)
            if a < deadband:
                continue                       # no thrust at mid-step: nothing to add to tau
            f = max_n[j] * u_mid * a
            if u_mid < 0.0:
                f = f * reverse
            for i, k in cols[j]:
                tau[i] += k * f
        return tau
