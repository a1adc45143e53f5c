"""Configuration of the stub vehicle's world: the navigation sensors (``vehicles/config/sensors.yaml``), the
tank, its current-making thruster and the contact mechanics (``vehicles/config/tank.yaml``), how the
real plant differs from the nominal vehicle parameters (``vehicles/config/plant.yaml``), and
:class:`StubConfig`, which bundles them with the vehicle parameters, the panel and the vehicle layout.

Every file is validated by the pydantic models below; a malformed file raises
:class:`iauv.errors.ConfigError` as ``file:line:col: message``.

>>> cfg = load_stub_config()
>>> cfg.sensors.dvl.rate_hz, cfg.tank.size_m
(5.0, [16.0, 8.0, 5.0])

``load_stub_config(overrides_dir)`` takes each file from ``overrides_dir`` when it is there and from
``vehicles/config`` otherwise, so a test or a user can replace one file without copying the others.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated

from pydantic import Field, model_validator

from iauv.vehicles.layout import (
    CONFIG_DIR,
    LayoutConfig,
    PanelConfig,
    Positive,
    Strict,
    Vec2,
    Vec3,
    load_layout,
    load_panel,
)
from iauv.vehicles.params import VehicleParams, load_vehicle_params
from iauv.yamlsrc import config_loader

NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, le=1)]
PositiveVec3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]


def _ordered(pair: list[float], what: str) -> None:
    if pair[0] > pair[1]:
        raise ValueError(f"{what} must be [low, high] with low <= high, got {pair}")


# ---------------------------------------------------------------------------------------------------------
# sensors.yaml


class DvlConfig(Strict):
    rate_hz: Positive
    velocity_std_mps: NonNegative
    bias_std_mps: NonNegative = 0.0            # per-run constant offset of each axis (1 sigma)
    scale_error_std: NonNegative = 0.0         # per-run scale-factor error of each axis (1 sigma, fraction)
    dropout_rate_hz: NonNegative = 0.0         # bottom-lock losses per second while locked
    dropout_mean_s: NonNegative = 0.0          # mean duration of a loss (exponential)
    latency_s: NonNegative = 0.0               # a reading measures the state this long before its stamp


class AhrsConfig(Strict):
    rate_hz: Positive
    roll_pitch_std_rad: NonNegative
    yaw_std_rad: NonNegative
    angular_velocity_std_radps: NonNegative
    heading_bias_std_rad: NonNegative = 0.0    # per-run constant heading offset (1 sigma)
    heading_random_walk_rad_per_sqrt_s: NonNegative = 0.0   # slow heading drift: a random walk
    latency_s: NonNegative = 0.0


class DepthConfig(Strict):
    rate_hz: Positive
    std_m: NonNegative
    offset_std_m: NonNegative = 0.0            # per-run constant offset (1 sigma)
    latency_s: NonNegative = 0.0


class GpsConfig(Strict):
    rate_hz: Positive
    std_m: NonNegative
    max_depth_m: Positive          # fixes only while the antenna is out of the water


class SensorsConfig(Strict):
    dvl: DvlConfig
    ahrs: AhrsConfig
    depth: DepthConfig
    gps: GpsConfig

    def ideal(self) -> SensorsConfig:
        """The same sensors with white noise only: no bias, drift, dropout or latency."""
        zero = {"dvl": ("bias_std_mps", "scale_error_std", "dropout_rate_hz", "dropout_mean_s", "latency_s"),
                "ahrs": ("heading_bias_std_rad", "heading_random_walk_rad_per_sqrt_s", "latency_s"),
                "depth": ("offset_std_m", "latency_s")}
        return self.model_copy(update={
            name: getattr(self, name).model_copy(update=dict.fromkeys(fields, 0.0))
            for name, fields in zero.items()})


# ---------------------------------------------------------------------------------------------------------
# tank.yaml


class PhysicsConfig(Strict):
    dt_s: Annotated[float, Field(gt=0, le=0.1)] = 0.02
    contact_substeps: Annotated[int, Field(ge=1, le=50)] = 4
    contact_margin_m: NonNegative = 0.3   # substeps only while a contact point is this close to the panel
    roll_pitch: bool = False              # roll and pitch as passively stable DoFs (False: held at zero)


class WallsConfig(Strict):
    hull_radius_m: Positive               # the vehicle as a sphere of this radius against walls and floor
    stiffness_n_per_m: Positive
    damping_ns_per_m: NonNegative


class TankThrusterConfig(Strict):
    """The current-making thruster beside the panel (paper sec. VIII) and the jet it makes."""

    enabled: bool = False
    position_in_panel_m: Vec3
    yaw_in_panel_rad: float
    max_thrust_n: Positive
    setpoint_range: Annotated[list[Fraction], Field(min_length=2, max_length=2)]
    redraw_period_s: Positive
    time_constant_s: NonNegative
    nozzle_radius_m: Positive
    spreading_rate: Annotated[float, Field(gt=0, lt=1)]   # growth of the half-velocity radius per metre
    turbulence_intensity: Annotated[list[Fraction], Field(min_length=2, max_length=2)]   # axial, lateral
    hull_half_length_m: NonNegative                       # bow and stern points where the jet is sampled
    max_range_m: Positive

    @model_validator(mode="after")
    def _check(self) -> TankThrusterConfig:
        _ordered(self.setpoint_range, "setpoint_range")
        return self


class ContactConfig(Strict):
    stiffness_n_per_m: Positive
    damping_ns_per_m: NonNegative
    wall_damping_ns_per_m: NonNegative
    friction_coefficient: NonNegative
    friction_damping_ns_per_m: NonNegative
    seat_tolerance_m: Positive
    radial_tolerance_m: NonNegative
    panel_thickness_m: Positive
    hull_points_m: Annotated[list[Vec3], Field(min_length=0)]
    face_y_m: Vec2
    face_z_m: Vec2

    @model_validator(mode="after")
    def _check(self) -> ContactConfig:
        _ordered(self.face_y_m, "face_y_m")
        _ordered(self.face_z_m, "face_z_m")
        return self


class TankConfig(Strict):
    size_m: PositiveVec3
    origin_ned_m: Vec3                    # the tank's north-west corner at the surface
    physics: PhysicsConfig = PhysicsConfig()
    walls: WallsConfig
    thruster: TankThrusterConfig
    contact: ContactConfig


# ---------------------------------------------------------------------------------------------------------
# plant.yaml


class ThrusterImperfections(Strict):
    """How the stub's thrusters differ from the nominal ``thrust = max_thrust_n u |u|`` of girona500.yaml."""

    deadband: Fraction = 0.0              # |u| below this gives no thrust
    reverse_ratio: Annotated[float, Field(gt=0, le=1)] = 1.0   # reverse thrust / forward thrust at equal |u|
    gain_std: NonNegative = 0.0           # unit-to-unit spread of the thrust gain (1 sigma, fraction)


class PlantSpread(Strict):
    """Per-run relative spread (1 sigma) of the plant's parameters around girona500.yaml's nominal values;
    the controllers keep the nominal ones."""

    mass_std: NonNegative = 0.0
    inertia_std: NonNegative = 0.0
    added_mass_std: NonNegative = 0.0
    linear_damping_std: NonNegative = 0.0
    quadratic_damping_std: NonNegative = 0.0
    min_factor: Annotated[float, Field(gt=0, le=1)] = 0.5   # a drawn factor is clipped to [min, 2 - min]


class PlantConfig(Strict):
    thrusters: ThrusterImperfections = ThrusterImperfections()
    spread: PlantSpread = PlantSpread()


# ---------------------------------------------------------------------------------------------------------
# Loaders


load_sensors_config = config_loader(SensorsConfig, CONFIG_DIR / "sensors.yaml")
load_tank_config = config_loader(TankConfig, CONFIG_DIR / "tank.yaml")
load_plant_config = config_loader(PlantConfig, CONFIG_DIR / "plant.yaml")


@dataclass(frozen=True)
class StubConfig:
    """Everything the stub world needs to know before a scenario is applied."""

    params: VehicleParams
    panel: PanelConfig
    layout: LayoutConfig
    sensors: SensorsConfig
    tank: TankConfig
    plant: PlantConfig = PlantConfig()

    def with_roll_pitch(self, on: bool = True) -> StubConfig:
        """The same configuration with roll and pitch free (``on``) or held at zero (``tank.yaml``
        ``physics.roll_pitch``)."""
        physics = self.tank.physics.model_copy(update={"roll_pitch": bool(on)})
        return replace(self, tank=self.tank.model_copy(update={"physics": physics}))


def load_stub_config(overrides_dir: str | Path | None = None) -> StubConfig:
    """Load the six configuration files, each from ``overrides_dir`` if it holds one by that name."""

    def pick(name: str) -> Path:
        if overrides_dir is not None:
            candidate = Path(overrides_dir) / name
            if candidate.exists():
                return candidate
        return CONFIG_DIR / name

    return StubConfig(
        params=load_vehicle_params(pick("girona500.yaml")),
        panel=load_panel(pick("panel.yaml")),
        layout=load_layout(pick("layout.yaml")),
        sensors=load_sensors_config(pick("sensors.yaml")),
        tank=load_tank_config(pick("tank.yaml")),
        plant=load_plant_config(pick("plant.yaml")),
    )
