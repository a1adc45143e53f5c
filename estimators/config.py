"""Configuration of the EKF-SLAM filter (``estimators/ekf.yaml``), validated by pydantic.

>>> config = load_ekf_config()
>>> config.gate_probability
0.999

A malformed file raises :class:`iauv.errors.ConfigError` with file, line and column. Every field's source
is given in the YAML file's comments.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field

from iauv.vehicles.layout import Positive, Strict
from iauv.yamlsrc import config_loader

EKF_CONFIG_PATH = Path(__file__).parent / "ekf.yaml"

NonNeg = Annotated[float, Field(ge=0)]
NonNegVec3 = Annotated[list[NonNeg], Field(min_length=3, max_length=3)]
PositiveVec3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]


class EkfConfig(Strict):
    """Noises and tuning of :class:`estimators.ekf_slam.EkfSlam` (see ``ekf.yaml`` for sources)."""

    implementation: Literal["kernels", "filterpy"] = "kernels"   # which path of EkfSlam runs
    acceleration_noise_std_mps2: PositiveVec3      # n in eq. (2), body axes u, v, w
    ahrs_std_rad: NonNegVec3 = [0.0, 0.0, 0.0]       # roll, pitch, yaw; 0 = the paper's noise-free input
    initial_velocity_std_mps: Positive = 0.2
    landmark_position_std_m: PositiveVec3            # default R, position of the panel in the body frame
    landmark_rpy_std_rad: PositiveVec3               # default R, orientation of the panel in the world
    landmark_initial_position_std_floor_m: NonNeg = 0.0
    landmark_initial_rpy_std_floor_rad: NonNeg = 0.0
    gate_probability: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.999
    relock_after_rejections: Annotated[int, Field(ge=0)] = 3
    remap_after_rejections: Annotated[int, Field(ge=1)] = 15
    remap_after_transient_rejections: Annotated[int, Field(ge=1)] = 3
    dvl_latency_s: NonNeg = 0.0                      # a DVL reading measured this long before its stamp
    pd_check_interval: Annotated[int, Field(ge=1)] = 50
    min_eigenvalue: Positive = 1e-12


load_ekf_config = config_loader(EkfConfig, EKF_CONFIG_PATH)
