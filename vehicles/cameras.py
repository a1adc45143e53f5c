"""Camera configuration (``vehicles/config/cameras.yaml``): the front and stereo cameras' rate, resolution and
field of view, and the parameters of the underwater look the stub renders.

>>> cfg = load_camera_config()
>>> K = cfg.front.intrinsics().K
>>> round(float(K[0, 0]), 1)   # focal length in pixels from the 55 deg horizontal field of view
614.7

The intrinsics are an ideal pinhole: square pixels, principal point at the image centre (pixel centres at
integer coordinates, so ``cx = (width - 1) / 2``), no distortion. A real camera would be calibrated and its
images rectified first; the stub renders rectified images directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated

import numpy as np
from pydantic import Field

from iauv.geometry import Array, make_T, rpy_to_R
from iauv.vehicles.layout import CONFIG_DIR, Strict, Vec2
from iauv.yamlsrc import config_loader

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, le=1)]
Probability = Annotated[float, Field(ge=0, lt=1)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec3NonNeg = Annotated[list[NonNegative], Field(min_length=3, max_length=3)]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a rectified camera: ``K`` (3 x 3), image size and distortion (all zeros)."""

    K: Array
    width: int
    height: int
    dist: Array = field(default_factory=lambda: np.zeros(5))

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float) -> CameraIntrinsics:
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        K = np.array([[fx, 0.0, (width - 1) / 2.0], [0.0, fx, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
        return cls(K=K, width=int(width), height=int(height))

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])


class CalibrationError(Strict):
    """How this camera unit differs from its nominal calibration (the one its detectors use): the
    residual errors of its intrinsic and mounting calibrations, fixed for the unit (all zero by default)."""

    focal_rel: float = 0.0                       # true focal length = nominal (1 + focal_rel)
    principal_point_px: Vec2 = [0.0, 0.0]        # true principal point - nominal (u, v)
    mount_position_m: Vec3 = [0.0, 0.0, 0.0]     # true camera origin in the nominal camera frame
    mount_rpy_rad: Vec3 = [0.0, 0.0, 0.0]        # true camera axes in the nominal camera frame
    baseline_m: float = 0.0                      # a stereo pair's true baseline - nominal (layout.yaml)


class CameraModel(Strict):
    rate_hz: Positive
    width: Annotated[int, Field(ge=16, le=8192)]
    height: Annotated[int, Field(ge=16, le=8192)]
    hfov_deg: Annotated[float, Field(gt=1, lt=179)]
    calibration_error: CalibrationError = CalibrationError()

    def intrinsics(self) -> CameraIntrinsics:
        """The nominal intrinsics: what the detectors assume."""
        return CameraIntrinsics.from_hfov(self.width, self.height, self.hfov_deg)

    def true_intrinsics(self) -> CameraIntrinsics:
        """The unit's actual intrinsics: what the stub renders with."""
        nominal = self.intrinsics()
        e = self.calibration_error
        K = nominal.K.copy()
        K[0, 0] *= 1.0 + e.focal_rel
        K[1, 1] *= 1.0 + e.focal_rel
        K[0, 2] += e.principal_point_px[0]
        K[1, 2] += e.principal_point_px[1]
        return CameraIntrinsics(K=K, width=nominal.width, height=nominal.height, dist=nominal.dist)

    def T_nominal_true(self) -> Array:
        """The unit's actual optical frame in its nominal one (the mounting calibration's error)."""
        e = self.calibration_error
        return make_T(rpy_to_R(e.mount_rpy_rad), e.mount_position_m)

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


class UnderwaterConfig(Strict):
    """Parameters of :func:`vehicles.stub.render.underwater` (colour order B, G, R like OpenCV images)."""

    attenuation_per_m: Vec3NonNeg
    veiling_bgr: Annotated[list[Annotated[float, Field(ge=0, le=255)]], Field(min_length=3, max_length=3)]
    light_gain: Positive
    light_falloff_m: Positive
    vignetting: Fraction
    blur_sigma_px: NonNegative
    noise_std: NonNegative


class PanelDetectorConfig(Strict):
    """Parameters of :class:`perception.panel.PanelDetector`."""

    n_features: Annotated[int, Field(ge=50)]
    scale_factor: Annotated[float, Field(gt=1, le=2)]
    n_levels: Annotated[int, Field(ge=1, le=16)]
    patch_size_px: Annotated[int, Field(ge=7, le=63)]
    fast_threshold: Annotated[int, Field(ge=1, le=100)]
    template_features: Annotated[int, Field(ge=100)]
    template_scales: Annotated[list[Annotated[float, Field(gt=0, le=1)]], Field(min_length=1)]
    template_levels: Annotated[int, Field(ge=1, le=16)]
    template_scale_margin: Annotated[float, Field(ge=1)]
    ratio: Annotated[float, Field(gt=0, lt=1)]
    ransac_threshold_px: Positive
    ransac_iterations: Annotated[int, Field(ge=10)]
    min_inliers: Annotated[int, Field(ge=6)]
    full_quality_inliers: Annotated[int, Field(ge=6)]
    min_outline_area_px: NonNegative
    max_outline_side_ratio: Annotated[float, Field(gt=1)]
    max_reprojection_rms_px: Positive
    min_distance_m: NonNegative
    max_distance_m: Positive
    max_incidence_deg: Annotated[float, Field(gt=0, lt=90)]
    roi_margin_px: NonNegative
    pixel_noise_floor_px: NonNegative
    covariance_inflation: Annotated[float, Field(ge=1)]
    ecc_refinement: bool
    ecc_max_template_px: Annotated[int, Field(ge=32)]
    ecc_iterations: Annotated[int, Field(ge=1)]
    ecc_gauss_filter_px: Annotated[int, Field(ge=1)]
    ecc_min_correlation: Annotated[float, Field(gt=0, lt=1)]
    ecc_whole_min_correlation: Annotated[float, Field(gt=0, lt=1)]
    ecc_max_corner_shift_px: Positive
    ecc_mask_radius_fraction: Annotated[float, Field(gt=0, le=1)]
    ecc_min_grid_points: Annotated[int, Field(ge=4)]
    max_unrefined_tilt_std_deg: Positive
    ecc_covariance_factor: Annotated[float, Field(gt=0, le=1)]
    partial_view_rotation_std_floor_deg: Positive


class ModelledObject(Strict):
    """Visibility rules and pose noise of one object in :class:`perception.modelled.ModelledPerception`.

    Noise std at distance d is ``std * (d / reference_distance_m) ** distance_exponent``; position noise
    is along the camera's optical axes (z = depth), rotation noise a small rotation about them."""

    position_std_m: Vec3NonNeg
    rotation_std_rad: Vec3NonNeg
    reference_distance_m: Positive
    distance_exponent: NonNegative
    min_distance_m: NonNegative
    max_distance_m: Positive
    min_visible_fraction: Annotated[float, Field(gt=0, le=1)]
    max_incidence_deg: Annotated[float, Field(gt=0, le=90)]
    edge_margin_px: NonNegative
    dropout_probability: Probability
    distance_exponents: Annotated[list[float], Field(min_length=6, max_length=6)] | None = None
    # per axis [x y z rx ry rz], instead of distance_exponent


class ModelledPanel(ModelledObject):
    nominal_inliers: Positive          # modelled inlier count up to the reference distance, whole panel seen
    inliers_zero_distance_m: Positive  # the modelled count falls linearly to zero at this distance
    min_image_coverage: Fraction       # close up: enough texture in view even if most of it is outside
    # The image detector's systematic depth error: depth_bias_m (d / reference_distance_m) ** exponent.
    depth_bias_m: float = 0.0
    depth_bias_exponent: NonNegative = 1.0
    # The stds the image detector reports (from its residuals and inliers), the same law: the reported
    # covariance. None: report the noise's own std.
    reported_position_std_m: Vec3NonNeg | None = None
    reported_rotation_std_rad: Vec3NonNeg | None = None
    reported_distance_exponent: NonNegative = 2.0


class ModelledConfig(Strict):
    panel: ModelledPanel
    valve: ModelledObject
    connector: ModelledObject
    jaw_marker: ModelledObject


class CameraConfig(Strict):
    front: CameraModel
    stereo: CameraModel
    underwater: UnderwaterConfig
    panel_detector: PanelDetectorConfig
    modelled: ModelledConfig

    def without_calibration_error(self) -> CameraConfig:
        """The same cameras as if each unit matched its nominal calibration exactly."""
        return self.model_copy(update={
            "front": self.front.model_copy(update={"calibration_error": CalibrationError()}),
            "stereo": self.stereo.model_copy(update={"calibration_error": CalibrationError()})})


load_camera_config = config_loader(CameraConfig, CONFIG_DIR / "cameras.yaml")
