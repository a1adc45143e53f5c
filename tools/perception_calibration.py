"""Calibrating the modelled panel detections on the image detector: measure, fit, compare.

The modelled perception mode (:mod:`perception.modelled`) draws a panel detection from the truth with a
Gaussian error of std ``std_i (d / d_ref) ** k`` on each camera axis ``i`` (position x, y, z, rotation about
x, y, z) and reports a covariance. This module ties both to what the real image detector
(:class:`perception.panel.PanelDetector`, ORB + homography + dense refinement) achieves on the stub's
rendered front-camera images:

1. :func:`grid_views` lays out views over ranges, incidence angles (the camera's bearing off the panel's
   normal), lateral offsets of the aim point and image noise levels; each view is jittered by a few
   centimetres and a degree or two per sample, as a moving vehicle's views are.
2. :func:`measure` renders each sample with an exactly calibrated camera (the calibration errors of the
   unit are modelled separately, see ``docs/stub.md``), runs the detector and records its error in the
   camera frame (rotation as ``log(R_measured R_true^T)``, the convention of
   :class:`vehicles.hal.Detection`), the standard deviations it reports (from its own residuals and
   inliers), and whether it detected the panel at all.
3. :func:`fit` fits the detector's systematic depth error ``b (d / d_ref) ** k`` (least squares), then the
   modelled law to the rest by least squares on ``log |e|`` (a scale and an exponent per axis; for a
   Gaussian, ``E[log |e|] = log std - 0.635``), and the same law to the reported stds (one exponent); the
   dropout is the fraction of missed samples.
4. :func:`compare` reports, on other views, the rms of ``(e - bias) / std_model(d)`` per axis (1 if the
   model's spread is right) and its mean (0 if the model's bias is right).

``python -m iauv.tools.perception_calibration`` runs the documented grid and prints the fitted block for
``vehicles/config/cameras.yaml`` (``modelled.panel``) with the held-out comparison.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import cv2
import numpy as np

from iauv.geometry import Array, inv_T, pose_to_T
from iauv.perception.panel import PanelDetector
from iauv.vehicles.cameras import CameraConfig, ModelledPanel, load_camera_config
from iauv.vehicles.layout import T_body_front_camera, T_world_panel, load_layout, load_panel
from iauv.vehicles.stub.front_camera import FrontCamera

AXES = ("x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad")
_LOG_ABS_GAUSS = -0.6351814227307391     # E[log |N(0, 1)|] = -(gamma + log 2) / 2


@dataclass(frozen=True)
class View:
    range_m: float          # camera to the panel's centre
    incidence_deg: float    # bearing of the camera off the panel's normal
    offset_m: float         # the camera aims this far to the side of the panel's centre
    noise_std: float        # image sensor noise (grey levels)


@dataclass
class Sample:
    view: View
    distance_m: float                 # true camera-to-panel distance of the jittered sample
    error: Array | None               # [x y z rx ry rz] in the camera frame, None if not detected
    reported_std: Array | None        # sqrt of the detector's covariance diagonal


def grid_views(ranges_m, incidences_deg, offsets_m, noise_stds) -> list[View]:
    return [View(r, a, o, n) for r in ranges_m for a in incidences_deg for o in offsets_m for n in noise_stds]


def _camera_pose(view: View, rng: np.random.Generator, T_world_panel_: Array) -> Array:
    """T_world_camera of one jittered sample of ``view`` (camera level with the panel's centre)."""
    a = math.radians(view.incidence_deg) + rng.uniform(-0.02, 0.02)
    r = view.range_m + rng.uniform(-0.05, 0.05)
    # In P (x into the face): the camera in front, at bearing a off the normal, looking at the aim point.
    cam = np.array([-r * math.cos(a), r * math.sin(a), rng.uniform(-0.05, 0.05)])
    aim = np.array([0.0, view.offset_m, 0.0])
    yaw = math.atan2(aim[1] - cam[1], aim[0] - cam[0]) + rng.uniform(-0.02, 0.02)
    T_panel_body_axes = pose_to_T(cam, [0.0, 0.0, yaw])     # body-like axes at the camera (x forward)
    forward_optical = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
                                [0.0, 0.0, 0.0, 1.0]])      # optical (x right, y down, z forward) in body
    return T_world_panel_ @ T_panel_body_axes @ forward_optical


def measure(views: list[View], samples_per_view: int, seed: int = 0,
            cameras: CameraConfig | None = None) -> list[Sample]:
    """Render and detect ``samples_per_view`` jittered samples of each view (see the module docstring)."""
    base = (cameras or load_camera_config()).without_calibration_error()
    panel, layout = load_panel(), load_layout()
    T_wp = T_world_panel(panel)
    T_body_camera = T_body_front_camera(layout)
    detector = PanelDetector.from_config(panel, base.front.intrinsics())
    rng = np.random.default_rng(seed)
    out: list[Sample] = []
    cams: dict[float, FrontCamera] = {}
    for view in views:
        if view.noise_std not in cams:
            cfg = base.model_copy(update={"underwater": base.underwater.model_copy(
                update={"noise_std": view.noise_std})})
            cams[view.noise_std] = FrontCamera(cfg, panel, layout)
        camera = cams[view.noise_std]
        for _ in range(samples_per_view):
            T_world_camera = _camera_pose(view, rng, T_wp)
            T_world_body = T_world_camera @ inv_T(T_body_camera)
            truth = inv_T(T_world_camera) @ T_wp
            image = camera.render(T_world_body, T_wp, rng)
            det = detector.detect(image, 0.0)
            d = float(np.linalg.norm(truth[:3, 3]))
            if det is None:
                out.append(Sample(view, d, None, None))
                continue
            dR = det.T_camera_object[:3, :3] @ truth[:3, :3].T
            rvec = cv2.Rodrigues(dR)[0].ravel()
            err = np.concatenate([det.T_camera_object[:3, 3] - truth[:3, 3], rvec])
            out.append(Sample(view, d, err, np.sqrt(np.diag(det.covariance))))
    return out


@dataclass
class Fit:
    reference_distance_m: float
    std_at_reference: Array          # per axis
    exponents: Array                 # per axis
    depth_bias_m: float              # at the reference distance
    depth_bias_exponent: float
    reported_std_at_reference: Array
    reported_exponent: float
    dropout: float
    samples: int

    def bias(self, distance_m: Array) -> Array:
        out = np.zeros((len(distance_m), 6))
        out[:, 2] = self.depth_bias_m * (np.asarray(distance_m) / self.reference_distance_m) \
            ** self.depth_bias_exponent
        return out

    def std(self, distance_m: Array) -> Array:
        ratio = np.asarray(distance_m)[:, None] / self.reference_distance_m
        return self.std_at_reference[None, :] * ratio ** self.exponents[None, :]


def _log_law(distances: Array, values: Array, reference_m: float) -> tuple[float, float]:
    """Least squares of log v_i = log s + k log(d_i / d_ref)."""
    A = np.column_stack([np.ones(len(distances)), np.log(distances / reference_m)])
    coef, *_ = np.linalg.lstsq(A, np.log(np.maximum(values, 1e-12)), rcond=None)
    return math.exp(coef[0]), float(coef[1])


def fit(samples: list[Sample], reference_distance_m: float = 2.0) -> Fit:
    hit = [s for s in samples if s.error is not None]
    d = np.array([s.distance_m for s in hit])
    err = np.array([s.error for s in hit])
    rep = np.array([s.reported_std for s in hit])
    ratio = d / reference_distance_m
    # Depth bias b ratio^k: k on a grid, b by least squares for each; the best pair.
    best = (math.inf, 0.0, 1.0)
    for k in np.arange(0.0, 4.01, 0.1):
        basis = ratio ** k
        b = float(basis @ err[:, 2] / (basis @ basis))
        r = float(np.sum((err[:, 2] - b * basis) ** 2))
        if r < best[0]:
            best = (r, b, float(k))
    _, b, kb = best
    resid = err.copy()
    resid[:, 2] -= b * ratio ** kb
    scales, exps = np.zeros(6), np.zeros(6)
    for i in range(6):
        s, k = _log_law(d, np.abs(resid[:, i]), reference_distance_m)
        scales[i], exps[i] = s / math.exp(_LOG_ABS_GAUSS), k
    # The reported stds: one exponent for all axes (fitted on the mean log), one scale per axis.
    r_k = _log_law(d, np.exp(np.mean(np.log(rep), axis=1)), reference_distance_m)[1]
    r_scales = np.exp(np.mean(np.log(rep) - r_k * np.log(ratio)[:, None], axis=0))
    return Fit(reference_distance_m, scales, exps, b, kb, r_scales, r_k, 1.0 - len(hit) / len(samples),
               len(samples))


def compare(samples: list[Sample], fit_: Fit) -> tuple[Array, Array]:
    """Per axis: rms and mean of ``(e - bias_model(d)) / std_model(d)`` over the detected samples."""
    hit = [s for s in samples if s.error is not None]
    d = np.array([s.distance_m for s in hit])
    err = np.array([s.error for s in hit])
    z = (err - fit_.bias(d)) / fit_.std(d)
    return np.sqrt(np.mean(z * z, axis=0)), np.mean(z, axis=0)


def fit_from_config(cfg: ModelledPanel) -> Fit:
    """The fit the configuration holds (``cameras.yaml`` ``modelled.panel``)."""
    exps = cfg.distance_exponents if cfg.distance_exponents is not None else [cfg.distance_exponent] * 6
    rep_p = cfg.reported_position_std_m or cfg.position_std_m
    rep_r = cfg.reported_rotation_std_rad or cfg.rotation_std_rad
    return Fit(cfg.reference_distance_m, np.array([*cfg.position_std_m, *cfg.rotation_std_rad]),
               np.array(exps), cfg.depth_bias_m, cfg.depth_bias_exponent, np.array([*rep_p, *rep_r]),
               cfg.reported_distance_exponent, cfg.dropout_probability, 0)


#: The documented grid: the fit uses FIT_VIEWS, the check (tests/test_perception_calibration.py) other ones.
FIT_VIEWS = grid_views([1.5, 2.5, 3.5, 4.5, 5.5], [0.0, 20.0, 40.0], [0.0, 0.15], [3.0, 6.0])
HELD_OUT_VIEWS = grid_views([2.0, 3.0, 4.0, 5.0], [10.0, 30.0], [0.08], [4.5])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m iauv.tools.perception_calibration",
                                     description="fit the modelled panel detections to the image detector")
    parser.add_argument("--samples", type=int, default=6, help="jittered samples per view (default 6)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error("--samples must be at least 1")
    cv2.setNumThreads(1)
    f = fit(measure(FIT_VIEWS, args.samples, args.seed))
    held = measure(HELD_OUT_VIEWS, args.samples, args.seed + 1)
    rms, mean = compare(held, f)
    fmt = lambda a: "[" + ", ".join(f"{v:.5f}" for v in a) + "]"   # noqa: E731
    print(f"# fitted on {f.samples} samples of {len(FIT_VIEWS)} views (seed {args.seed}); "
          f"dropout {f.dropout:.3f}")
    print(f"position_std_m: {fmt(f.std_at_reference[:3])}")
    print(f"rotation_std_rad: {fmt(f.std_at_reference[3:])}")
    print(f"reference_distance_m: {f.reference_distance_m}")
    print(f"distance_exponents: {fmt(f.exponents)}")
    print(f"depth_bias_m: {f.depth_bias_m:.5f}")
    print(f"depth_bias_exponent: {f.depth_bias_exponent:.1f}")
    print(f"reported_position_std_m: {fmt(f.reported_std_at_reference[:3])}")
    print(f"reported_rotation_std_rad: {fmt(f.reported_std_at_reference[3:])}")
    print(f"reported_distance_exponent: {f.reported_exponent:.3f}")
    print(f"# held out ({len(held)} samples): rms(e / std) {fmt(rms)}, mean(e / std) {fmt(mean)}, "
          f"dropout {1 - sum(s.error is not None for s in held) / len(held):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
