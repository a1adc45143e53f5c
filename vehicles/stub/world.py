"""The stub vehicle's physical world: one fixed-step simulation of the vehicle, the panel, the tank's
currents, the contact between them and the navigation sensors, with the scenario's faults.

:class:`StubWorld` is the core of the stub's devices (:class:`~iauv.vehicles.stub.devices.StubDevices`
composes it with the cameras and the arm; the vehicle's software is the stack's). Each
:meth:`StubWorld.step` advances the world by ``dt_s``:

1. the thrusters follow their setpoints (lag, saturation; :class:`~vehicles.stub.dynamics.ThrusterBank`);
2. the tank thruster's jet (a water velocity at the hull) adds to the constant current, which enters the
   damping; any ``current_gust`` and the external wrench of the step (the arm's reaction) are added as
   forces (:mod:`vehicles.stub.current`);
3. contact with the panel and the tank walls (:mod:`vehicles.stub.contact`) and the rigid-body dynamics
   (:mod:`vehicles.stub.dynamics`: 4 DoF, or 6 DoF with roll and pitch free when ``tank.yaml``
   ``physics.roll_pitch`` is on) are integrated together, in ``contact_substeps`` sub-steps while a
   contact point is near the panel face (stiff springs), in one step otherwise;
4. time advances, the time-based fault schedule fires and expires faults;
5. the sensors take the readings due (:mod:`vehicles.stub.sensors`).

Imperfections (unless the scenario says ``imperfections: false``): the plant's mass, inertia, added mass
and damping are drawn around the nominal values of ``girona500.yaml`` for each run, the thrusters have a
deadband, a weaker reverse thrust and a unit-to-unit gain spread (``plant.yaml``), and the sensors have
biases, drift, dropouts and latency (``sensors.yaml``). The vehicle stack's controllers and filter keep the
nominal values.

Determinism: all randomness comes from the Generator handed in (spawned once into the start pose, the tank
thruster and the sensors, and once more into the plant and the thruster units), so the same seed gives
bit-identical trajectories and readings.

>>> import numpy as np
>>> from iauv.vehicles.stub.config import load_stub_config
>>> from iauv.vehicles.stub.scenario import Scenario
>>> world = StubWorld(load_stub_config(), Scenario.default(), np.random.default_rng(0))
>>> for _ in range(50):
...     world.step(np.zeros(5))
>>> round(world.t_s, 6), len(world.read_dvl()), world.docked
(2.5, 12, False)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from iauv.errors import ScenarioError
from iauv.geometry import Array, inv_T, pose_to_T, rotation_rows
from iauv.vehicles.hal import AhrsReading, DepthReading, DvlReading, GpsReading
from iauv.vehicles.layout import T_world_panel as panel_T
from iauv.vehicles.stub.config import StubConfig
from iauv.vehicles.stub.contact import ContactModel, TankWalls
from iauv.vehicles.stub.current import TankThruster
from iauv.vehicles.stub.dynamics import (
    RigidBodyState,
    ThrusterBank,
    coefficients,
    perturbed_params,
    step_lists,
    step_lists_6dof,
)
from iauv.vehicles.stub.scenario import Fault, Scenario
from iauv.vehicles.stub.sensors import NavigationSensors

_MAX_START_DRAWS = 1000      # start draws tried before a scenario's start distribution is declared unusable


@dataclass
class ActiveFault:
    fault: Fault
    started_s: float
    ends_s: float          # math.inf for a fault without a duration


class StubWorld:
    """The simulated world of one run. See the module docstring for what a step does.

    ``start`` overrides the scenario's start distribution; ``dt_s`` overrides ``tank.yaml``'s physics step.
    """

    def __init__(self, config: StubConfig, scenario: Scenario, rng: np.random.Generator, *,
                 start: RigidBodyState | None = None, dt_s: float | None = None) -> None:
        self.config = config
        self.scenario = scenario
        tank = config.tank
        self.dt_s = float(dt_s if dt_s is not None else tank.physics.dt_s)
        self.t_s = 0.0
        self._k = 0
        self._substeps = int(tank.physics.contact_substeps)
        self._margin = float(tank.physics.contact_margin_m)
        rng_start, rng_jet, rng_sensors = rng.spawn(3)
        rng_plant, rng_thrusters = rng.spawn(1)[0].spawn(2)   # a fourth child: the three above are unchanged
        real = scenario.imperfections

        # The scenario's overrides of the configuration.
        sensors_cfg = config.sensors
        for name, values in scenario.sensors.updates().items():
            sensors_cfg = sensors_cfg.model_copy(
                update={name: getattr(sensors_cfg, name).model_copy(update=values)})
        if not real.sensors:
            sensors_cfg = sensors_cfg.ideal()
        self.sensors_config = sensors_cfg
        jet_cfg = tank.thruster
        if scenario.currents.tank_thruster is not None:
            jet_cfg = jet_cfg.model_copy(update=scenario.currents.tank_thruster.updates())
        self.current_ned_mps: tuple[float, float, float] = tuple(
            float(v) for v in scenario.currents.constant_ned_mps)  # type: ignore[assignment]
        self.water_velocity_ned_mps = self.current_ned_mps   # at the vehicle, with the jet, last step

        self._T_panel_base: Array = scenario.T_world_panel(panel_T(config.panel))
        self._panel = _panel_tuple(self._T_panel_base)
        self._T_panel = self._T_panel_base.copy()
        self._T_panel_inv = inv_T(self._T_panel)

        # The plant: drawn around the nominal parameters (the controllers keep the nominal ones).
        plant = config.plant
        self.params = (perturbed_params(config.params, plant.spread, rng_plant) if real.plant
                       else config.params)
        self._coef = coefficients(self.params)
        self.roll_pitch = bool(tank.physics.roll_pitch)
        self._step = step_lists_6dof if self.roll_pitch else step_lists
        self.thrusters = ThrusterBank(self.params, plant.thrusters if real.thrusters else None, rng_thrusters)
        self.tank_thruster = TankThruster(jet_cfg, self._T_panel_base, rng_jet)
        self.contact = ContactModel(config.panel, config.layout, tank.contact)
        self.walls = TankWalls(tank)
        self.sensors = NavigationSensors(sensors_cfg, rng_sensors, dt_s=self.dt_s)

        # A drawn start outside the tank is drawn again (the operators place the vehicle where it fits); a
        # distribution that (almost) never fits, or a given start outside, is the scenario's error.
        s = start if start is not None else scenario.draw_start(rng_start, self._T_panel_base)
        draws = 1
        while start is None and not self.walls.inside(s.eta[:3]) and draws < _MAX_START_DRAWS:
            s = scenario.draw_start(rng_start, self._T_panel_base)
            draws += 1
        self.start_draws = draws
        if not self.walls.inside(s.eta[:3]):
            line, column = scenario.start_mark or (None, None)
            tried = f" in {draws} draws" if start is None else ""
            raise ScenarioError(
                f"start pose {np.round(s.eta[:3], 2).tolist()} is outside the tank{tried} "
                f"(the centre of mass {tank.walls.hull_radius_m} m clear of walls and floor, in the water)",
                file=scenario.file, line=line, column=column)
        self._eta: list[float] = []
        self._nu: list[float] = []
        self._state_cache: RigidBodyState | None = None
        self.teleport(s)

        self._external = [0.0] * 6
        self._contact = [0.0] * 6
        self._unseated: tuple[bool, ...] = (False,) * len(config.layout.probes_tip_m)
        self._no_contact = [0.0] * 6
        self.seated = self._unseated
        self.docked = False

        # Faults.
        self._active: list[ActiveFault] = []
        self.fault_log: list[tuple[float, str, Fault]] = []   # (t_s, "injected" | "cleared", fault)
        for f in scenario.faults:
            if f.kind == "thruster_failure":
                try:
                    self.thrusters.index(f.params["thruster"])
                except ValueError as exc:
                    raise ScenarioError(f"faults.{f.index} (thruster_failure): {exc}", file=f.file,
                                        line=f.line, column=f.column) from None
        self._pending = sorted(scenario.timed_faults, key=lambda f: (f.at_s, f.index))
        self._dropped: frozenset[str] = frozenset()
        self._gust_ned = (0.0, 0.0, 0.0)
        self._depth_offset = 0.0
        self._run_schedule()

    # -----------------------------------------------------------------------------------------------------
    # State

    @property
    def state(self) -> RigidBodyState:
        """The true vehicle state (a fresh copy each physics step)."""
        if self._state_cache is None:
            self._state_cache = RigidBodyState(np.array(self._eta), np.array(self._nu))
        return self._state_cache

    def T_world_body(self) -> Array:
        """The true vehicle pose as a transform (cheaper than going through :attr:`state`)."""
        eta = self._eta
        return pose_to_T(eta[0:3], eta[3:6])

    @property
    def T_world_panel(self) -> Array:
        """The true panel pose (changes while a ``panel_moved`` fault is active)."""
        return self._T_panel

    @property
    def T_panel_world(self) -> Array:
        """The inverse of :attr:`T_world_panel` (world poses into the panel frame P), kept with it."""
        return self._T_panel_inv

    @property
    def contact_wrench(self) -> Array:
        """The body wrench of the panel contact at the last (sub)step."""
        return np.array(self._contact)

    @property
    def active_faults(self) -> tuple[Fault, ...]:
        return tuple(a.fault for a in self._active)

    def fault_active(self, kind: str, **match: Any) -> bool:
        """Whether a fault of ``kind`` whose params match ``match`` is active:
        ``world.fault_active("camera_blackout", camera="front")``."""
        return any(a.fault.matches(kind, **match) for a in self._active)

    def teleport(self, state: RigidBodyState) -> None:
        """Put the vehicle at ``state``, as the paper's operators moved it by hand between two dockings
        (roll and pitch are zeroed unless they are free, ``tank.yaml`` ``physics.roll_pitch``). The
        thrusters, faults and clock are left as they are."""
        if not self.walls.inside(state.eta[:3]):
            raise ValueError(f"position {np.round(state.eta[:3], 2).tolist()} is outside the tank")
        self._eta = [float(v) for v in state.eta]
        self._nu = [float(v) for v in state.nu]
        if not self.roll_pitch:
            self._eta[3] = self._eta[4] = 0.0
            self._nu[3] = self._nu[4] = 0.0
        self._state_cache = None

    # -----------------------------------------------------------------------------------------------------
    # Stepping

    def add_external_wrench(self, tau_body: ArrayLike) -> None:
        """Add a body wrench ``[X, Y, Z, K, M, N]`` to the next step only (the arm's reaction, a push)."""
        t = np.asarray(tau_body, dtype=float).reshape(6).tolist()
        ext = self._external
        for i in range(6):
            ext[i] += t[i]

    def step(self, thruster_setpoints: ArrayLike) -> None:
        """Advance the world by one physics step ``dt_s`` with these thruster setpoints (in [-1, 1])."""
        dt = self.dt_s
        eta, nu = self._eta, self._nu
        sp = thruster_setpoints.tolist() if isinstance(thruster_setpoints, np.ndarray) \
            else list(thruster_setpoints)
        tau = self.thrusters.step_list(sp, dt)
        ext = self._external
        if any(ext):
            for i in range(6):
                tau[i] += ext[i]
                ext[i] = 0.0
        # The jet is a velocity of the water (it adds to the constant current in the damping); gusts are
        # NED forces, turned into the body frame.
        jet = self.tank_thruster
        jet.update(self.t_s, dt)
        cur = self.current_ned_mps
        if jet.enabled:
            jn, je, jd = jet.water_velocity_ned(eta, dt)
            cur = (cur[0] + jn, cur[1] + je, cur[2] + jd)
        self.water_velocity_ned_mps = cur
        if jet.enabled and self.roll_pitch:
            self._jet_yaw_moment(tau, eta, nu, jn, je)
        fn, fe, gd = self._gust_ned
        if fn != 0.0 or fe != 0.0 or gd != 0.0:
            if self.roll_pitch:
                (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_rows(eta[3], eta[4], eta[5])
                tau[0] += r00 * fn + r10 * fe + r20 * gd
                tau[1] += r01 * fn + r11 * fe + r21 * gd
                tau[2] += r02 * fn + r12 * fe + r22 * gd
            else:
                c, s = math.cos(eta[5]), math.sin(eta[5])
                tau[0] += c * fn + s * fe
                tau[1] += -s * fn + c * fe
                tau[2] += gd
        # Contact and dynamics, sub-stepped near the panel.
        contact = self.contact
        near = contact.may_touch(self._panel, eta, self._margin)
        n = self._substeps if near else 1
        h = dt / n
        coef = self._coef
        step = self._step
        seated = self.seated
        for _ in range(n):
            if near:
                w, seated = contact.wrench_lists(self._panel, eta, nu)
                self._contact = w
                tau_k = [tau[i] + w[i] for i in range(6)]
            else:
                tau_k = tau
            walls = self.walls.wrench_lists(eta, nu)
            if walls is not None:
                tau_k = [tau_k[i] + walls[i] for i in range(6)]
            eta, nu = step(eta, nu, tau_k, cur, coef, h)
        if not near:
            seated = self._unseated
            self._contact = self._no_contact
        self._eta, self._nu = eta, nu
        self._state_cache = None
        self.seated = seated
        self.docked = all(seated)
        self._k += 1
        self.t_s = self._k * dt       # an integer step count: no drift of the clock over long runs
        if self._pending or self._active:
            self._run_schedule()
        self.sensors.sample(self.t_s, eta, nu, depth_offset_m=self._depth_offset, dropped=self._dropped)

    def _jet_yaw_moment(self, tau: list[float], eta: list[float], nu: list[float], jn: float,
                        je: float) -> None:
        """Add the yaw moment of the jet's force, which acts where along the hull the jet is (the centroid of
        its speed at bow, centre and stern), not at the centre of gravity. The force is the damping's
        (``D(nu_r)`` at this step's relative velocity) on the jet's velocity across the hull; its heights
        above the centre of gravity are taken care of in the dynamics (the drag acts at ``r_cp``)."""
        x_c = self.tank_thruster.force_centre_x_m
        if x_c == 0.0:
            return
        c, s = math.cos(eta[5]), math.sin(eta[5])
        cur = self.water_velocity_ned_mps
        v_rel = nu[1] - (-s * cur[0] + c * cur[1])
        coef = self._coef
        d = coef.dl[1] + coef.dq[1] * abs(v_rel)
        tau[5] += x_c * d * (-s * jn + c * je)

    # -----------------------------------------------------------------------------------------------------
    # Faults

    def inject(self, fault: Fault) -> None:
        """Start ``fault`` now; it ends after its ``duration_s`` (if any) or when cleared."""
        ends = self.t_s + fault.duration_s if fault.duration_s is not None else math.inf
        self._active.append(ActiveFault(fault, self.t_s, ends))
        self.fault_log.append((self.t_s, "injected", fault))
        if fault.kind == "thruster_failure":
            self.thrusters.fail(fault.params["thruster"])
        self._apply_faults()

    def clear(self, fault: Fault) -> None:
        """End ``fault`` (a no-op if it is not active)."""
        before = len(self._active)
        self._active = [a for a in self._active if a.fault is not fault]
        if len(self._active) == before:
            return
        self.fault_log.append((self.t_s, "cleared", fault))
        if fault.kind == "thruster_failure":
            i = self.thrusters.index(fault.params["thruster"])
            still = any(a.fault.kind == "thruster_failure"
                        and self.thrusters.index(a.fault.params["thruster"]) == i for a in self._active)
            if not still:
                self.thrusters.restore(i)
        self._apply_faults()

    def _apply_faults(self) -> None:
        """Recompute the combined effect of the active faults."""
        dropped = set()
        gust = [0.0, 0.0, 0.0]
        depth = 0.0
        dpos = np.zeros(3)
        dyaw = 0.0
        for a in self._active:
            f = a.fault
            if f.kind == "sensor_dropout":
                dropped.add(f.params["sensor"])
            elif f.kind == "current_gust":
                for i in range(3):
                    gust[i] += float(f.params["force_ned_n"][i])
            elif f.kind == "depth_spike":
                depth += float(f.params["offset_m"])
            elif f.kind == "panel_moved":
                dpos += np.asarray(f.params["delta_position_m"], dtype=float)
                dyaw += float(f.params["delta_yaw_rad"])
        self._dropped = frozenset(dropped)
        self._gust_ned = (gust[0], gust[1], gust[2])
        self._depth_offset = depth
        base = self._T_panel_base
        yaw0 = math.atan2(base[1, 0], base[0, 0])
        self._T_panel = pose_to_T(base[:3, 3] + dpos, [0.0, 0.0, yaw0 + dyaw])
        self._T_panel_inv = inv_T(self._T_panel)
        self._panel = _panel_tuple(self._T_panel)

    def _run_schedule(self) -> None:
        t = self.t_s + 1e-9
        for a in [a for a in self._active if a.ends_s <= t]:
            self.clear(a.fault)
        while self._pending and self._pending[0].at_s <= t:   # type: ignore[operator]
            self.inject(self._pending.pop(0))

    # -----------------------------------------------------------------------------------------------------
    # Raw sensor reads (readings since the last call; nothing while a dropout is active)

    def read_dvl(self) -> list[DvlReading]:
        return self.sensors.read_dvl()

    def read_ahrs(self) -> list[AhrsReading]:
        return self.sensors.read_ahrs()

    def read_depth(self) -> list[DepthReading]:
        return self.sensors.read_depth()

    def read_gps(self) -> list[GpsReading]:
        return self.sensors.read_gps()

    # -----------------------------------------------------------------------------------------------------
    # Summaries

    def vehicle_in_panel(self) -> tuple[Array, float]:
        """The vehicle's body origin in the (true) panel frame P and its yaw relative to the panel."""
        px, py, pz, ppsi = self._panel
        c, s = math.cos(ppsi), math.sin(ppsi)
        dx, dy = self._eta[0] - px, self._eta[1] - py
        rel = (self._eta[5] - ppsi + math.pi) % (2.0 * math.pi) - math.pi
        return np.array([c * dx + s * dy, -s * dx + c * dy, self._eta[2] - pz]), rel

    def truth(self) -> dict[str, Any]:
        """The true state of the world as plain JSON-able data."""
        eta, nu = self._eta, self._nu
        p_in_panel, yaw_in_panel = self.vehicle_in_panel()
        px, py, pz, ppsi = self._panel
        jet = self.tank_thruster
        return {
            "t_s": self.t_s,
            "vehicle": {
                "position_m": [eta[0], eta[1], eta[2]],
                "rpy_rad": [eta[3], eta[4], eta[5]],
                "velocity_mps": [nu[0], nu[1], nu[2]],
                "angular_velocity_radps": [nu[3], nu[4], nu[5]],
                "in_panel": {"position_m": p_in_panel.tolist(), "yaw_rad": yaw_in_panel},
            },
            "panel": {"position_m": [px, py, pz], "yaw_rad": ppsi},
            "docked": self.docked,
            "seated": list(self.seated),
            "contact_wrench": list(self._contact),
            "thrust_n": self.thrusters.thrust_n.tolist(),
            "failed_thrusters": [n for n, f in zip(self.thrusters.names, self.thrusters.failed, strict=True)
                                 if f],
            "current_ned_mps": list(self.current_ned_mps),
            "water_velocity_ned_mps": list(self.water_velocity_ned_mps),
            "tank_thruster": {"enabled": jet.enabled, "setpoint": jet.setpoint if jet.enabled else 0.0,
                              "thrust_n": jet.thrust_n},
            "active_faults": [a.fault.describe() for a in self._active],
        }


def _panel_tuple(T: Array) -> tuple[float, float, float, float]:
    return (float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), math.atan2(T[1, 0], T[0, 0]))
