"""The stub's forward-looking camera: renders what the front camera of the Girona 500 sees of the panel.

The scene is planar pieces in the panel frame P (``vehicles/config/panel.yaml``): the textured panel
(``perception/data/panel_texture.png``, 0.8 x 0.6 m, on the face x = 0), the plain grey structure around
it, the three funnel mouths (muted yellow rings with a dark throat), and the two lower panels that carry
the valve and the connector (plain plates at the valve's depth in x). Everything else is open water.
From behind the face only the structure's plain back is drawn.
Pieces are clipped against the camera's near plane and projected with the pinhole intrinsics from
``vehicles/config/cameras.yaml`` at the mount ``vehicles.layout.T_body_front_camera``, both with the unit's
calibration error (``front.calibration_error``: the detectors assume the nominal values), so the field of
view is respected: the panel leaves the image when the vehicle turns away and is cut when close.
The clean image then gets the underwater look (:func:`vehicles.stub.render.underwater`) with a per-pixel
distance map of the surfaces.

Simplifications: the funnels are drawn as flat rings (no cone interior, no shading), the structure has no
frame bars or legs, there are no shadows, and the texture is sampled from a mip-map level chosen once per
frame from the panel's distance (strong obliquity aliases a little more than a real camera would).

    cam = FrontCamera(load_camera_config(), load_panel(), load_layout())
    image = cam.render(T_world_body, T_world_panel(panel), rng)     # (480, 640, 3) uint8 BGR
"""

from __future__ import annotations

import math
from functools import cached_property

import cv2
import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array, inv_T
from iauv.perception.texture import load_panel_texture, texture_to_panel_homography
from iauv.vehicles.cameras import CameraConfig, CameraIntrinsics
from iauv.vehicles.layout import LayoutConfig, PanelConfig, T_body_front_camera
from iauv.vehicles.stub.render import (
    draw_polygon,
    plane_homography,
    project_polygon,
    underwater,
    warp_texture,
)

STRUCTURE_BGR = (105, 110, 110)        # painted steel of the structure, plain (no features)
LOWER_PANEL_BGR = (95, 100, 100)
FUNNEL_BGR = (60, 165, 185)            # muted yellow (not the valve's saturated red-orange)
FUNNEL_INNER_BGR = (40, 95, 110)
THROAT_BGR = (15, 15, 15)
STRUCTURE_MARGIN_M = 0.08              # structure plate beyond the outermost funnel mouth
LOWER_PANEL_HALF_SIZE_M = (0.26, 0.20)  # (y, z) half sizes of the plate holding valve and connector
_CIRCLE_N = 28


def _rect_yz(x_m: float, y0: float, y1: float, z0: float, z1: float) -> Array:
    return np.array([[x_m, y0, z0], [x_m, y1, z0], [x_m, y1, z1], [x_m, y0, z1]])


def _circle_yz(x_m: float, y: float, z: float, r: float) -> Array:
    a = np.linspace(0.0, 2.0 * math.pi, _CIRCLE_N, endpoint=False)
    return np.column_stack([np.full(_CIRCLE_N, x_m), y + r * np.cos(a), z + r * np.sin(a)])


class FrontCamera:
    """Renders the front camera's image of the panel from the true vehicle and panel poses."""

    camera_name = "front"

    def __init__(self, camera_cfg: CameraConfig, panel_cfg: PanelConfig, layout_cfg: LayoutConfig,
                 texture: np.ndarray | None = None) -> None:
        self.camera_cfg = camera_cfg
        self.panel_cfg = panel_cfg
        # The unit as built: its true intrinsics and mount (cameras.yaml front.calibration_error); the
        # detectors use the nominal ones.
        self.intrinsics: CameraIntrinsics = camera_cfg.front.true_intrinsics()
        self.T_body_camera = T_body_front_camera(layout_cfg) @ camera_cfg.front.T_nominal_true()
        tex = load_panel_texture() if texture is None else texture
        self.texture_size_m = (panel_cfg.texture.width_m, panel_cfg.texture.height_m)
        # Mip-map: level l is the texture downsampled 2^l times (area averaging against aliasing).
        self._pyramid = [tex]
        while min(self._pyramid[-1].shape[:2]) > 48:
            self._pyramid.append(cv2.pyrDown(self._pyramid[-1]))
        self._build_scene()

    def _build_scene(self) -> None:
        p = self.panel_cfg
        w, h = self.texture_size_m
        f = p.funnels
        ys = [c[0] for c in f.centres_yz_m] + [-w / 2, w / 2]
        zs = [c[1] for c in f.centres_yz_m] + [-h / 2, h / 2]
        m = f.mouth_radius_m + STRUCTURE_MARGIN_M
        x0 = f.mouth_x_m
        self._structure = _rect_yz(x0, min(ys) - m, max(ys) + m, min(zs) - m, max(zs) + STRUCTURE_MARGIN_M)
        self._texture_rect = _rect_yz(0.0, -w / 2, w / 2, -h / 2, h / 2)
        self._funnels = [(_circle_yz(x0, y, z, f.mouth_radius_m),
                          _circle_yz(x0, y, z, 0.55 * f.mouth_radius_m + 0.45 * f.throat_radius_m),
                          _circle_yz(x0, y, z, f.throat_radius_m)) for y, z in f.centres_yz_m]
        # The lower panel: one plate spanning the valve and the connector, at their depth in x.
        vy, vz = (p.valve.position_m[1] + p.connector.position_m[1]) / 2, p.valve.position_m[2]
        self._lower_x = float(min(p.valve.position_m[0], p.connector.position_m[0]))
        hy, hz = LOWER_PANEL_HALF_SIZE_M
        self._lower = _rect_yz(self._lower_x, vy - hy, vy + hy, vz - hz, vz + hz)

    @cached_property
    def _rays(self) -> tuple[Array, Array, Array]:
        """Per pixel: normalised image coordinates x', y' and the ray length |(x', y', 1)|."""
        K = self.intrinsics.K
        u = (np.arange(self.intrinsics.width, dtype=np.float32) - K[0, 2]) / K[0, 0]
        v = (np.arange(self.intrinsics.height, dtype=np.float32) - K[1, 2]) / K[1, 1]
        U, V = np.meshgrid(u, v)
        return U.astype(np.float32), V.astype(np.float32), np.sqrt(U * U + V * V + 1).astype(np.float32)

    def _plane_distance_into(self, distance: Array, mask: np.ndarray | None, T_camera_panel: Array,
                             x_m: float) -> None:
        """Write the distance (m) along each pixel's ray to the plane x = x_m of P (inf where the ray misses
        it) into ``distance``, where ``mask`` > 127 (everywhere without a mask).

        Only the mask's bounding box is computed, in float32 buffers kept between frames: per pixel the
        operations and their order are those of the whole-image formula (the same values), without the
        six image-sized temporaries (a few per cent of a run with rendered images)."""
        if mask is None:
            x0, y0, w, h = 0, 0, distance.shape[1], distance.shape[0]
        else:
            x0, y0, w, h = cv2.boundingRect(mask)       # the box of the mask's non-zero pixels
            if w == 0 or h == 0:
                return
        box = (slice(y0, y0 + h), slice(x0, x0 + w))
        n = T_camera_panel[:3, 0]
        offset = float(n @ T_camera_panel[:3, 3] + x_m)
        U, V, norm = (a[box] for a in self._rays)
        denom, d = (b[:h * w].reshape(h, w) for b in self._distance_buffers)
        # denom = U n_x + V n_y + n_z and d = (offset |ray|) / denom, as float32, step by step.
        np.multiply(U, np.float32(n[0]), out=denom)
        np.multiply(V, np.float32(n[1]), out=d)
        np.add(denom, d, out=denom)
        np.add(denom, np.float32(n[2]), out=denom)
        np.multiply(np.float32(offset), norm, out=d)
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(d, denom, out=d)
        d[~(d > 0)] = np.inf
        if mask is None:
            distance[box] = d
        else:
            np.copyto(distance[box], d, where=mask[box] > 127)

    @cached_property
    def _distance_buffers(self) -> tuple[Array, Array]:
        size = self.intrinsics.height * self.intrinsics.width
        return np.empty(size, np.float32), np.empty(size, np.float32)

    def T_camera_panel(self, T_world_body: ArrayLike, T_world_panel: ArrayLike) -> Array:
        """True pose of the panel frame P in the camera optical frame."""
        T_world_camera = np.asarray(T_world_body, dtype=float) @ self.T_body_camera
        return inv_T(T_world_camera) @ np.asarray(T_world_panel, dtype=float)

    def render_clean(self, T_camera_panel: Array) -> tuple[np.ndarray, Array]:
        """The scene without the underwater look: (BGR image, per-pixel distance map with inf for water)."""
        K = self.intrinsics.K
        H, W = self.intrinsics.height, self.intrinsics.width
        image = np.zeros((H, W, 3), np.uint8)
        upper = np.zeros((H, W), np.uint8)
        lower = np.zeros((H, W), np.uint8)
        poly = project_polygon(K, T_camera_panel, self._lower)
        if poly is not None:
            draw_polygon(image, poly, LOWER_PANEL_BGR)
            draw_polygon(lower, poly, 255)
        poly = project_polygon(K, T_camera_panel, self._structure)
        # Seen from behind (camera beyond the face, x > 0 in P) the structure shows its plain back.
        from_front = float(inv_T(T_camera_panel)[0, 3]) < 0.0
        if poly is not None:
            draw_polygon(image, poly, STRUCTURE_BGR)
            draw_polygon(upper, poly, 255)
        if poly is not None and from_front:
            self._draw_texture(image, T_camera_panel)
            for rings, colour in zip(zip(*self._funnels, strict=True),
                                     (FUNNEL_BGR, FUNNEL_INNER_BGR, THROAT_BGR), strict=True):
                for ring in rings:
                    q = project_polygon(K, T_camera_panel, ring)
                    if q is not None:
                        draw_polygon(image, q, colour)
        distance = np.full((H, W), np.inf, np.float32)
        self._plane_distance_into(distance, lower, T_camera_panel, self._lower_x)
        self._plane_distance_into(distance, upper, T_camera_panel, 0.0)
        return image, distance

    def _draw_texture(self, image: np.ndarray, T_camera_panel: Array) -> None:
        K = self.intrinsics.K
        poly = project_polygon(K, T_camera_panel, self._texture_rect)
        if poly is None:
            return
        # Mip level from the texture's magnification at the panel's (clamped) depth.
        depth = max(float(T_camera_panel[2, 3]), 0.05)
        texel_m = self.texture_size_m[0] / self._pyramid[0].shape[1]
        texels_per_px = depth / (K[0, 0] * texel_m)
        level = int(np.clip(math.floor(math.log2(max(texels_per_px, 1e-9))), 0, len(self._pyramid) - 1))
        tex = self._pyramid[level]
        # pyrDown keeps pixel i of a level at pixel 2 i of the level below.
        A = texture_to_panel_homography(self._pyramid[0].shape, self.texture_size_m) @ \
            np.diag([2.0 ** level, 2.0 ** level, 1.0])
        H_img_tex = plane_homography(K, T_camera_panel) @ A
        warp_texture(image, tex, H_img_tex, poly)

    def render(self, T_world_body: ArrayLike, T_world_panel: ArrayLike,
               rng: np.random.Generator) -> np.ndarray:
        """The camera image (H, W, 3) uint8 BGR for the true vehicle pose ``T_world_body`` and panel pose
        ``T_world_panel``, with underwater attenuation, lamp fall-off, blur and noise drawn from ``rng``."""
        image, distance = self.render_clean(self.T_camera_panel(T_world_body, T_world_panel))
        return underwater(image, distance, rng, self.camera_cfg.underwater)
