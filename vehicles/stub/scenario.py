"""Scenario files: where the vehicle starts, which currents blow, how noisy the sensors are, where the panel
stands and which faults strike when. The format is documented in ``docs/scenarios.md``; a malformed file
raises :class:`iauv.errors.ScenarioError` as ``file:line:col: message``.

>>> import numpy as np
>>> scenario = parse_scenario("name: demo\\nseed: 3\\n", "demo.yaml")
>>> state = scenario.draw_start(np.random.default_rng(scenario.seed))
>>> bool(-5.5 < state.eta[0] - 6.0 < -2.5)     # 3-5 m in front of the default panel
True

The start pose is drawn per axis: ``value = U(low, high) (or mean) + N(0, std)``, in the panel frame P
(default; the paper's "random position in the tank with the panel in the field of view", Palomeras et al.,
IROS 2014, sec. I and VIII) or in the world (NED). In P the yaw is by default measured from the bearing to
the panel, so a small yaw keeps the panel in the front camera's view wherever the vehicle starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from iauv.errors import ScenarioError, SeveralErrors
from iauv.geometry import Array, pose_to_T
from iauv.limits import MAX_REPORTED_ERRORS
from iauv.vehicles.layout import Positive, Strict, Vec2, Vec3, WorldPose, load_panel
from iauv.vehicles.layout import T_world_panel as _panel_T
from iauv.vehicles.stub.dynamics import RigidBodyState
from iauv.yamlsrc import SourcedYaml, load_yaml, parse_yaml, problems, validate

NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, le=1)]

FAULT_KINDS = ("sensor_dropout", "camera_blackout", "detection_dropout", "thruster_failure", "panel_moved",
               "current_gust", "depth_spike", "valve_stuck", "arm_joint_stuck", "receptacle_offset")
FaultKind = Literal["sensor_dropout", "camera_blackout", "detection_dropout", "thruster_failure",
                    "panel_moved", "current_gust", "depth_spike", "valve_stuck", "arm_joint_stuck",
                    "receptacle_offset"]


# ---------------------------------------------------------------------------------------------------------
# Start pose


class Axis(Strict):
    """One axis of the start distribution: ``U(uniform[0], uniform[1])`` if ``uniform`` is given, else
    ``mean``; plus ``N(0, std)``. A plain number in the file means a fixed value."""

    uniform: Vec2 | None = None
    mean: float = 0.0
    std: NonNegative = 0.0

    @model_validator(mode="after")
    def _check(self) -> Axis:
        if self.uniform is not None:
            if self.uniform[0] > self.uniform[1]:
                raise ValueError(f"uniform must be [low, high] with low <= high, got {self.uniform}")
            if "mean" in self.model_fields_set:
                raise ValueError("give either 'uniform' or 'mean', not both")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        base = float(rng.uniform(self.uniform[0], self.uniform[1])) if self.uniform is not None else self.mean
        return base + (float(rng.normal(0.0, self.std)) if self.std > 0 else 0.0)


def _axis(value: Any) -> Any:
    if isinstance(value, bool):
        return value        # let validation reject it
    if isinstance(value, (int, float)):
        return {"mean": float(value)}
    if isinstance(value, str):      # (not pydantic's "a dictionary"; iauv.yamlsrc adds the hint for 1e-3)
        raise ValueError(f"must be a number or a mapping of uniform/mean/std, got the text {value!r}")
    return value


class Start(Strict):
    frame: Literal["panel", "world"] = "panel"
    yaw_from: Literal["panel_bearing", "frame"] = "panel_bearing"
    x_m: Axis = Axis(uniform=[-5.0, -3.0])
    y_m: Axis = Axis(uniform=[-1.0, 1.0])
    z_m: Axis = Axis(uniform=[-0.5, 0.5])
    yaw_rad: Axis = Axis(uniform=[-0.2, 0.2])

    @field_validator("x_m", "y_m", "z_m", "yaw_rad", mode="before")
    @classmethod
    def _as_axis(cls, value: Any) -> Any:
        return _axis(value)

    @model_validator(mode="after")
    def _check(self) -> Start:
        if self.frame == "world" and self.yaw_from == "panel_bearing" and "yaw_from" in self.model_fields_set:
            raise ValueError("yaw_from: panel_bearing needs frame: panel")
        return self


# ---------------------------------------------------------------------------------------------------------
# Currents, sensors, panel


class TankThrusterOverride(Strict):
    enabled: bool = True
    position_in_panel_m: Vec3 | None = None
    yaw_in_panel_rad: float | None = None
    max_thrust_n: Positive | None = None
    setpoint_range: Annotated[list[Fraction], Field(min_length=2, max_length=2)] | None = None
    redraw_period_s: Positive | None = None
    time_constant_s: NonNegative | None = None

    @model_validator(mode="after")
    def _check(self) -> TankThrusterOverride:
        if self.setpoint_range is not None and self.setpoint_range[0] > self.setpoint_range[1]:
            raise ValueError(f"setpoint_range must be [low, high] with low <= high, "
                             f"got {self.setpoint_range}")
        return self

    def updates(self) -> dict[str, Any]:
        return {k: v for k, v in self.model_dump().items() if v is not None}


#: The strongest water current a scenario may give: about the fastest tidal streams there are (some 5 m/s,
#: ten knots, in Norway's Saltstraumen and Scotland's Pentland Firth), over three times the Girona 500's
#: top speed (docs/parameters.md, "Vehicle dynamics and thrusters": 1.4 m/s). Beyond it the stub is not a
#: model of anything (at 50 m/s the vehicle is thrown through the tank and the filter diverges).
MAX_CURRENT_MPS = 5.0


class Currents(Strict):
    constant_ned_mps: Vec3 = [0.0, 0.0, 0.0]
    tank_thruster: TankThrusterOverride | None = None

    @field_validator("constant_ned_mps")
    @classmethod
    def _physical(cls, value: list[float]) -> list[float]:
        speed = math.sqrt(sum(v * v for v in value))
        if not speed <= MAX_CURRENT_MPS:
            raise ValueError(f"a current of {speed:.3g} m/s: at most {MAX_CURRENT_MPS:g} m/s, about the "
                             f"fastest tidal streams")
        return value


class DvlOverride(Strict):
    rate_hz: Positive | None = None
    velocity_std_mps: NonNegative | None = None


class AhrsOverride(Strict):
    rate_hz: Positive | None = None
    roll_pitch_std_rad: NonNegative | None = None
    yaw_std_rad: NonNegative | None = None
    angular_velocity_std_radps: NonNegative | None = None


class DepthOverride(Strict):
    rate_hz: Positive | None = None
    std_m: NonNegative | None = None


class GpsOverride(Strict):
    rate_hz: Positive | None = None
    std_m: NonNegative | None = None
    max_depth_m: Positive | None = None


class SensorOverrides(Strict):
    dvl: DvlOverride = DvlOverride()
    ahrs: AhrsOverride = AhrsOverride()
    depth: DepthOverride = DepthOverride()
    gps: GpsOverride = GpsOverride()

    def updates(self) -> dict[str, dict[str, float]]:
        out = {}
        for name in ("dvl", "ahrs", "depth", "gps"):
            values = {k: v for k, v in getattr(self, name).model_dump().items() if v is not None}
            if values:
                out[name] = values
        return out


# ---------------------------------------------------------------------------------------------------------
# Faults


class Trigger(Strict):
    node_started: Annotated[str, Field(min_length=1)]
    after_s: NonNegative = 0.0


class FaultEntry(Strict):
    kind: FaultKind
    at_s: NonNegative | None = None
    when: Trigger | None = None
    duration_s: Positive | None = None
    params: dict[str, Any] = {}

    @model_validator(mode="after")
    def _check(self) -> FaultEntry:
        if (self.at_s is None) == (self.when is None):
            raise ValueError("a fault needs exactly one of 'at_s' or 'when'")
        if self.kind == "current_gust" and self.duration_s is None:
            raise ValueError("current_gust needs 'duration_s'")
        return self


class SensorDropoutParams(Strict):
    sensor: Literal["dvl", "ahrs", "depth", "gps"]


class CameraBlackoutParams(Strict):
    camera: Literal["front", "stereo"]


class DetectionDropoutParams(Strict):
    detector: Literal["panel", "valve", "connector", "jaw_marker"]


class ArmJointStuckParams(Strict):
    joint: Annotated[int, Field(ge=0, le=3)]   # 0-2: the ECA's joints 1-3 (pistons), 3: the jaw rotation


class ThrusterFailureParams(Strict):
    thruster: Annotated[int, Field(ge=0)] | Annotated[str, Field(min_length=1)]


class PanelMovedParams(Strict):
    delta_position_m: Vec3 = [0.0, 0.0, 0.0]
    delta_yaw_rad: float = 0.0


class CurrentGustParams(Strict):
    force_ned_n: Vec3


class DepthSpikeParams(Strict):
    offset_m: float


class ReceptacleOffsetParams(Strict):
    offset_m: Vec3


class NoParams(Strict):
    pass


FAULT_PARAMS: dict[str, type[Strict]] = {
    "sensor_dropout": SensorDropoutParams,
    "camera_blackout": CameraBlackoutParams,
    "detection_dropout": DetectionDropoutParams,
    "thruster_failure": ThrusterFailureParams,
    "panel_moved": PanelMovedParams,
    "current_gust": CurrentGustParams,
    "depth_spike": DepthSpikeParams,
    "valve_stuck": NoParams,
    "arm_joint_stuck": ArmJointStuckParams,
    "receptacle_offset": ReceptacleOffsetParams,
}


@dataclass(frozen=True, eq=False)
class Fault:
    """One fault of a scenario's schedule. Identity matters: ``inject``/``clear`` act on this object.

    ``at_s`` faults are fired by the world's clock; ``when`` faults (``node_started``, ``after_s``) by the
    executive. ``duration_s`` None means the fault lasts until cleared. ``params`` are validated per kind.
    """

    kind: str
    params: MappingProxyType
    at_s: float | None = None
    node_started: str | None = None
    after_s: float = 0.0
    duration_s: float | None = None
    index: int = 0
    file: str | None = None
    line: int | None = None
    column: int | None = None

    @classmethod
    def make(cls, kind: str, params: dict[str, Any] | None = None, *, at_s: float | None = None,
             duration_s: float | None = None, node_started: str | None = None, after_s: float = 0.0) -> Fault:
        """Build and validate a fault in code (tests, the executive): ``Fault.make("sensor_dropout",
        {"sensor": "dvl"}, duration_s=5)``. Raises ScenarioError on bad parameters."""
        if kind not in FAULT_PARAMS:
            raise ScenarioError(f"unknown fault kind '{kind}'; expected one of {list(FAULT_KINDS)}")
        doc = SourcedYaml(data=params or {}, file="<fault>")
        p = validate(FAULT_PARAMS[kind], doc, error=ScenarioError)
        return cls(kind=kind, params=MappingProxyType(p.model_dump()), at_s=at_s, node_started=node_started,
                   after_s=after_s, duration_s=duration_s)

    def matches(self, kind: str, **match: Any) -> bool:
        return self.kind == kind and all(self.params.get(k) == v for k, v in match.items())

    def where(self) -> str:
        parts = [p for p in (self.file, self.line, self.column) if p is not None]
        return ":".join(str(p) for p in parts)

    def describe(self) -> dict[str, Any]:
        """A JSON-able description (for summaries and logs)."""
        out: dict[str, Any] = {"kind": self.kind, "params": dict(self.params)}
        if self.at_s is not None:
            out["at_s"] = self.at_s
        if self.node_started is not None:
            out["when"] = {"node_started": self.node_started, "after_s": self.after_s}
        if self.duration_s is not None:
            out["duration_s"] = self.duration_s
        return out


# ---------------------------------------------------------------------------------------------------------
# The file


class Imperfections(Strict):
    """Which device imperfections a run has (all by default; ``imperfections: false`` switches all off)."""

    sensors: bool = True        # biases, drift, bottom-lock losses, latency (sensors.yaml)
    thrusters: bool = True      # deadband, reverse asymmetry, gain spread (plant.yaml)
    plant: bool = True          # mass, inertia, added mass, damping drawn per run (plant.yaml)

    def __bool__(self) -> bool:
        return self.sensors or self.thrusters or self.plant


def _imperfections(value: Any) -> Any:
    if isinstance(value, bool):
        return {"sensors": value, "thrusters": value, "plant": value}
    return value


class ScenarioFile(Strict):
    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    seed: Annotated[int, Field(ge=0)] | None = None
    start: Start = Start()
    currents: Currents = Currents()
    sensors: SensorOverrides = SensorOverrides()
    panel: WorldPose | None = None
    imperfections: Imperfections = Imperfections()
    faults: list[FaultEntry] = []

    @field_validator("imperfections", mode="before")
    @classmethod
    def _as_switches(cls, value: Any) -> Any:
        return _imperfections(value)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build it with :func:`load_scenario` or :func:`parse_scenario`."""

    name: str
    description: str = ""
    seed: int | None = None
    start: Start = field(default_factory=Start)
    currents: Currents = field(default_factory=Currents)
    sensors: SensorOverrides = field(default_factory=SensorOverrides)
    panel: WorldPose | None = None
    imperfections: Imperfections = field(default_factory=Imperfections)
    faults: tuple[Fault, ...] = ()
    file: str | None = None
    start_mark: tuple[int, int] | None = None

    @classmethod
    def default(cls) -> Scenario:
        """No current, no faults, the default start distribution."""
        return cls(name="default")

    @property
    def timed_faults(self) -> tuple[Fault, ...]:
        return tuple(f for f in self.faults if f.at_s is not None)

    @property
    def triggered_faults(self) -> tuple[Fault, ...]:
        """The faults the executive fires when a node starts (``when: {node_started, after_s}``)."""
        return tuple(f for f in self.faults if f.node_started is not None)

    def T_world_panel(self, default: Array | None = None) -> Array:
        """The panel pose this scenario asks for: its ``panel`` override, else ``default``, else
        ``panel.yaml``'s."""
        if self.panel is not None:
            return pose_to_T(self.panel.position_m, [0.0, 0.0, self.panel.yaw_rad])
        return default if default is not None else _panel_T(load_panel())

    def draw_start(self, rng: np.random.Generator, T_world_panel: Array | None = None) -> RigidBodyState:
        """Draw a start state (at rest, level) from the start distribution, x, y, z then yaw."""
        s = self.start
        x, y, z = s.x_m.draw(rng), s.y_m.draw(rng), s.z_m.draw(rng)
        yaw = s.yaw_rad.draw(rng)
        if s.frame == "world":
            return RigidBodyState.at([x, y, z], (yaw + math.pi) % (2 * math.pi) - math.pi)
        T = np.asarray(self.T_world_panel(T_world_panel), dtype=float)
        p = T[:3, :3] @ np.array([x, y, z]) + T[:3, 3]
        panel_yaw = math.atan2(T[1, 0], T[0, 0])
        ref = math.atan2(-y, -x) if s.yaw_from == "panel_bearing" else 0.0
        heading = panel_yaw + ref + yaw
        return RigidBodyState.at(p, (heading + math.pi) % (2 * math.pi) - math.pi)


def _build(doc: SourcedYaml) -> Scenario:
    model = validate(ScenarioFile, doc, error=ScenarioError)
    faults = []
    for i, entry in enumerate(model.faults):
        prefix = ("faults", i, "params")
        try:
            params = validate(FAULT_PARAMS[entry.kind], doc, error=ScenarioError, data=entry.params,
                              prefix=prefix)
        except ScenarioError as exc:
            raise ScenarioError(f"faults.{i} ({entry.kind}) params: {exc.message}", file=exc.file,
                                line=exc.line, column=exc.column) from None
        line, column = doc.mark(("faults", i))
        faults.append(Fault(
            kind=entry.kind, params=MappingProxyType(params.model_dump()), at_s=entry.at_s,
            node_started=entry.when.node_started if entry.when else None,
            after_s=entry.when.after_s if entry.when else 0.0, duration_s=entry.duration_s, index=i,
            file=doc.file, line=line, column=column))
    return Scenario(name=model.name, description=model.description, seed=model.seed, start=model.start,
                    currents=model.currents, sensors=model.sensors, panel=model.panel,
                    imperfections=model.imperfections, faults=tuple(faults),
                    file=doc.file, start_mark=doc.mark(("start",)))


def parse_scenario(text: str, file: str | Path = "<scenario>") -> Scenario:
    """Parse and validate scenario text; ``file`` names it in error messages."""
    return _build(parse_yaml(text, file, error=ScenarioError))


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file."""
    return _build(load_yaml(path, error=ScenarioError))


class ScenarioErrors(SeveralErrors, ScenarioError):
    """Several problems of one scenario file (``iauv check``), in file order."""


def scenario_problems(path: str | Path, limit: int = MAX_REPORTED_ERRORS) -> list[ScenarioError]:
    """Every problem of the scenario file at ``path`` that :func:`load_scenario` would refuse it for (up to
    ``limit``), each located: the file's own, then those of each fault's ``params`` (of the faults whose
    kind is known). Empty when it loads."""
    doc = load_yaml(path, error=ScenarioError)
    found: list[ScenarioError] = problems(ScenarioFile, doc, error=ScenarioError, limit=limit)  # type: ignore[assignment]
    entries = doc.data.get("faults") if isinstance(doc.data, dict) else None
    for i, entry in enumerate(entries if isinstance(entries, list) else []):
        if len(found) >= limit or not isinstance(entry, dict) or entry.get("kind") not in FAULT_PARAMS:
            continue
        params = entry.get("params", {})
        for exc in problems(FAULT_PARAMS[entry["kind"]], doc, error=ScenarioError, data=params,
                            prefix=("faults", i, "params"), limit=limit - len(found)):
            found.append(ScenarioError(f"faults.{i} ({entry['kind']}) params: {exc.message}", file=exc.file,
                                       line=exc.line, column=exc.column))
    return sorted(found, key=lambda e: (e.line or 0, e.column or 0))     # in file order


SCENARIO_DIR = Path(__file__).parent / "scenarios"
