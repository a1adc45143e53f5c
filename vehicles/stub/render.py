"""Small, fast rendering helpers for the stub vehicle's cameras.

The stub does not ray-trace: a camera image is painted from a few planar pieces (the textured panel, the
structure, funnels, painted marks, occluders) projected with an ideal pinhole, then made to look underwater.

- :func:`project`: world points to pixels and depths, given ``T_camera_world`` (the pose of the world in the
  camera optical frame, x right, y down, z forward).
- :func:`clip_polygon_near` / :func:`project_polygon`: a planar polygon clipped to the part in front of the
  camera, then projected (so a panel half behind the camera is drawn correctly).
- :func:`plane_homography`, :func:`warp_texture`, :func:`warp_planar_texture`: perspective warp of a textured
  rectangle into the image (``cv2.warpPerspective`` over the polygon's bounding box only), composited in
  place through a mask that is returned.
- :func:`draw_polygon`, :func:`draw_disk`: filled, anti-aliased, sub-pixel shapes for marks and occluders.
- :func:`underwater`: colour attenuation and backscatter with distance, lamp fall-off and vignetting, blur,
  sensor noise drawn from the run's ``numpy.random.Generator``.

Example::

    image = np.full((480, 640, 3), 40, np.uint8)
    uv, depth = project(K, T_camera_world, corners_world)
    mask = warp_planar_texture(image, texture, uv)          # composited in place
    image = underwater(image, float(depth.mean()), rng, cfg.underwater)

The underwater model is a simplified Jaffe-McGlamery one, per colour channel c and pixel distance d::

    I_c = J_c * g * L(d) * V(u, v) * t_c + B_c * (1 - t_c),   t_c = exp(-a_c * d)
    L(d) = 1 / (1 + (d / light_falloff_m)^2)

with J the scene colour, g the lamp gain, V the vignetting of the lamps' cone, a the attenuation per metre
and B the veiling (backscatter) colour. Simplifications: one path length (camera to object) instead of
lamp-to-object-to-camera, no forward-scatter blur growing with distance (one global blur), no caustics,
no marine snow.
"""

from __future__ import annotations

import sys
from functools import lru_cache
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtri

from iauv.geometry import Array, transform_points
from iauv.vehicles.cameras import UnderwaterConfig
from iauv.vehicles.stub import render_kernels as kernels

_SHIFT = 4                 # sub-pixel bits for cv2 drawing functions
_SCALE = float(1 << _SHIFT)
_DISK_BIAS_PX = 0.5        # see draw_disk
_FILL_BIAS_PX = 0.5        # see shrink_polygon
DISTANCE_BIN_M = 0.05      # distance resolution of the underwater look-up tables (bins 0..254; 255 = water)


def project(K: ArrayLike, T_camera_world: ArrayLike, points_world: ArrayLike) -> tuple[Array, Array]:
    """Project world points into the image.

    Returns ``uv`` (N, 2) in pixels and ``depth`` (N,) along the optical axis in metres. Points at or
    behind the camera (depth <= 0) get ``uv = nan``.
    """
    K = np.asarray(K, dtype=float)
    p = transform_points(T_camera_world, points_world)
    depth = p[:, 2].copy()
    uv = np.full((len(p), 2), np.nan)
    ok = depth > 1e-9
    q = p[ok] @ K.T
    uv[ok] = q[:, :2] / q[:, 2:3]
    return uv, depth


def clip_polygon_near(points_camera: ArrayLike, near_m: float = 0.02) -> Array:
    """Clip a planar polygon (M, 3) in the camera frame to the half-space ``z >= near_m``
    (Sutherland-Hodgman against one plane). Returns the clipped vertices (possibly empty)."""
    P = np.ascontiguousarray(points_camera, dtype=float).reshape(-1, 3)
    # Compiled (render_kernels.clip_near: the same arithmetic, a loop per vertex is its cost in numpy).
    return kernels.clip_near(P, float(near_m))


def project_polygon(K: ArrayLike, T_camera_world: ArrayLike, polygon_world: ArrayLike,
                    near_m: float = 0.02) -> Array | None:
    """Pixels of a planar world polygon's visible part (in front of ``near_m``), or None if none is."""
    K = np.asarray(K, dtype=float)
    P = clip_polygon_near(transform_points(T_camera_world, polygon_world), near_m)
    if len(P) < 3:
        return None
    q = P @ K.T
    return q[:, :2] / q[:, 2:3]


def plane_homography(K: ArrayLike, T_camera_plane: ArrayLike, axes: tuple[int, int] = (1, 2)) -> Array:
    """Homography from plane coordinates ``(a, b)`` (metres along the plane frame's ``axes``; the third
    coordinate is 0) to pixels: ``H = K [r_a r_b t]``. The panel frame P's face is ``x = 0``, spanned by
    y and z, hence the default axes."""
    K = np.asarray(K, dtype=float)
    T = np.asarray(T_camera_plane, dtype=float)
    M = np.column_stack([T[:3, axes[0]], T[:3, axes[1]], T[:3, 3]])
    return K @ M


def shrink_polygon(polygon_uv: ArrayLike, offset_px: float) -> Array:
    """Move every edge of a simple polygon (M, 2) inwards by ``offset_px`` (mitred corners, the miter
    capped at 4 offsets). OpenCV's fill paints the boundary pixels in full, so a polygon filled as given
    is about half a pixel too large all round; :func:`draw_polygon` compensates with this."""
    P = np.asarray(polygon_uv, dtype=float).reshape(-1, 2)
    n = len(P)
    if n < 3 or offset_px == 0:
        return P
    # Compiled (render_kernels.shrink: the same values, at a fraction of the cost of the array calls
    # below); they run only when the kernel cannot be sure of the area's sign (status -1).
    shrunk, status = kernels.shrink(np.ascontiguousarray(P), float(offset_px))
    if status >= 0:
        return shrunk
    area2 = float(np.dot(P[:, 0], np.roll(P[:, 1], -1)) - np.dot(P[:, 1], np.roll(P[:, 0], -1)))
    if abs(area2) < 1e-9:
        return P
    e = np.roll(P, -1, axis=0) - P                                   # edge i: P[i] -> P[i+1]
    length = np.linalg.norm(e, axis=1)
    length[length == 0] = 1.0
    e /= length[:, None]
    # Inward normal: left of the edge for counter-clockwise polygons in image coordinates (y down).
    sign = 1.0 if area2 > 0 else -1.0
    normal = sign * np.column_stack([-e[:, 1], e[:, 0]])
    n_prev, n_next = np.roll(normal, 1, axis=0), normal              # edges meeting at vertex i
    bis = n_prev + n_next
    cos_half2 = np.maximum((1.0 + np.sum(n_prev * n_next, axis=1)) / 2.0, 1.0 / 16.0)
    bis_norm = np.linalg.norm(bis, axis=1)
    bis_norm[bis_norm == 0] = 1.0
    return P + (bis / bis_norm[:, None]) * (offset_px / np.sqrt(cos_half2))[:, None]


def _polygon_mask(shape: tuple[int, int], polygon_uv: Array) -> Array:
    mask = np.zeros(shape, np.uint8)
    pts = np.round(shrink_polygon(polygon_uv, _FILL_BIAS_PX) * _SCALE).astype(np.int32)
    cv2.fillPoly(mask, [pts], 255, cv2.LINE_8, _SHIFT)
    return mask


def warp_texture(image: np.ndarray, texture: np.ndarray, H_image_texture: ArrayLike,
                 polygon_uv: ArrayLike | None = None) -> np.ndarray:
    """Warp ``texture`` through the homography ``H_image_texture`` (texture pixels to image pixels) and
    composite it into ``image`` in place, inside ``polygon_uv`` (default: the texture's projected border).

    Only the polygon's bounding box is warped, so small or partly visible textures are cheap. Returns the
    (H, W) uint8 mask (255 where the texture was drawn).
    """
    h_img, w_img = image.shape[:2]
    H = np.asarray(H_image_texture, dtype=float)
    if polygon_uv is None:
        th, tw = texture.shape[:2]
        corners = np.array([[-0.5, -0.5], [tw - 0.5, -0.5], [tw - 0.5, th - 0.5], [-0.5, th - 0.5]])
        q = np.column_stack([corners, np.ones(4)]) @ H.T
        if np.any(q[:, 2] <= 0):
            raise ValueError("texture corners behind the camera: pass the clipped polygon_uv")
        polygon_uv = q[:, :2] / q[:, 2:3]
    poly = np.asarray(polygon_uv, dtype=float).reshape(-1, 2)
    mask = np.zeros((h_img, w_img), np.uint8)
    if len(poly) < 3 or not np.all(np.isfinite(poly)):
        return mask
    x0 = int(max(0, np.floor(poly[:, 0].min())))
    y0 = int(max(0, np.floor(poly[:, 1].min())))
    x1 = int(min(w_img, np.ceil(poly[:, 0].max()) + 1))
    y1 = int(min(h_img, np.ceil(poly[:, 1].max()) + 1))
    if x1 <= x0 or y1 <= y0:
        return mask
    shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
    warped = cv2.warpPerspective(texture, shift @ H, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REPLICATE)
    sub_mask = _polygon_mask((y1 - y0, x1 - x0), poly - [x0, y0])
    if warped.ndim == 2 and image.ndim == 3:
        warped = cv2.cvtColor(warped, cv2.COLOR_GRAY2BGR)
    roi = image[y0:y1, x0:x1]
    cv2.copyTo(warped, sub_mask, roi)
    mask[y0:y1, x0:x1] = sub_mask
    return mask


def warp_planar_texture(image: np.ndarray, texture: np.ndarray, corners_uv: ArrayLike) -> np.ndarray:
    """Warp a textured rectangle into ``image`` (in place) given the image positions of the texture's four
    corners, in the order top-left, top-right, bottom-right, bottom-left of the texture image. The
    rectangle must be wholly in front of the camera (else clip it and use :func:`warp_texture`).
    Returns the (H, W) uint8 compositing mask."""
    th, tw = texture.shape[:2]
    src = np.array([[-0.5, -0.5], [tw - 0.5, -0.5], [tw - 0.5, th - 0.5], [-0.5, th - 0.5]], np.float32)
    dst = np.asarray(corners_uv, dtype=np.float32).reshape(4, 2)
    H = cv2.getPerspectiveTransform(src, dst)
    return warp_texture(image, texture, H, dst.astype(float))


def draw_polygon(image: np.ndarray, polygon_uv: ArrayLike, colour: ArrayLike | float) -> None:
    """Fill a polygon (M, 2) in pixels, anti-aliased, with sub-pixel vertices, in place (shrunk by
    OpenCV's half-pixel boundary bias, so the painted area matches the polygon's)."""
    poly = np.asarray(polygon_uv, dtype=float).reshape(-1, 2)
    if len(poly) < 3 or not np.all(np.isfinite(poly)):
        return
    pts = np.round(shrink_polygon(poly, _FILL_BIAS_PX) * _SCALE).astype(np.int32)
    cv2.fillPoly(image, [pts], _colour(colour, image), cv2.LINE_AA, _SHIFT)


def draw_disk(image: np.ndarray, centre_uv: ArrayLike, radius_px: float, colour: ArrayLike | float) -> None:
    """Fill a disk, anti-aliased, with a sub-pixel centre and radius, in place.

    OpenCV's rasteriser paints the boundary pixels in full, which makes a disk about half a pixel larger
    in radius than asked; the radius is reduced by ``_DISK_BIAS_PX`` so that the painted area is pi r^2."""
    c = np.asarray(centre_uv, dtype=float).reshape(2)
    if not np.all(np.isfinite(c)) or not np.isfinite(radius_px) or radius_px <= 0:
        return
    centre = (int(round(c[0] * _SCALE)), int(round(c[1] * _SCALE)))
    r = max(radius_px - _DISK_BIAS_PX, 0.5 * radius_px)
    cv2.circle(image, centre, max(1, int(round(r * _SCALE))), _colour(colour, image), -1,
               cv2.LINE_AA, _SHIFT)


def _colour(colour: ArrayLike | float, image: np.ndarray) -> tuple[float, ...] | float:
    c = np.asarray(colour, dtype=float).reshape(-1)
    if image.ndim == 2 or len(c) == 1:
        return float(c[0])
    return tuple(float(v) for v in c[:3])


@lru_cache(maxsize=16)
def _vignetting_map(height: int, width: int, strength: float) -> np.ndarray:
    """Relative lamp brightness over the image as (H, W, 3) uint8 in 1/255: 255 at the centre,
    255 * (1 - strength) at the corners (quadratic in the radius)."""
    y = (np.arange(height, dtype=np.float32) - (height - 1) / 2.0) / ((height - 1) / 2.0)
    x = (np.arange(width, dtype=np.float32) - (width - 1) / 2.0) / ((width - 1) / 2.0)
    r2 = (x[None, :] ** 2 + y[:, None] ** 2) / 2.0
    v = np.round(255.0 * (1.0 - strength * r2)).astype(np.uint8)
    v3 = cv2.cvtColor(v, cv2.COLOR_GRAY2BGR)
    v3.flags.writeable = False
    return v3


@lru_cache(maxsize=16)
def _noise_lut(std: float) -> np.ndarray:
    """Gaussian quantiles for the 256 values of a uniform random byte, rounded to integer grey levels:
    noise with (about) the given std, truncated at +-2.9 std, at the cost of one random byte a sample."""
    q = ndtri((np.arange(256) + 0.5) / 256.0)
    return np.clip(np.round(std * q / q.std()), -127, 127).astype(np.int8)


def _distance_lut_key(cfg: UnderwaterConfig) -> tuple:
    return tuple(cfg.attenuation_per_m), tuple(cfg.veiling_bgr), cfg.light_gain, cfg.light_falloff_m


def _distance_luts(cfg: UnderwaterConfig) -> tuple[np.ndarray, np.ndarray, float]:
    return _distance_luts_cached(*_distance_lut_key(cfg))


def _distance_lut_channels(cfg: UnderwaterConfig) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """The gain and backscatter tables of :func:`_distance_luts` split into their channels."""
    return _distance_lut_channels_cached(*_distance_lut_key(cfg))


@lru_cache(maxsize=16)
def _distance_lut_channels_cached(*key: Any) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    gain_lut, offset_lut, _ = _distance_luts_cached(*key)
    return _lut_channels(gain_lut), _lut_channels(offset_lut)


@lru_cache(maxsize=16)
def _distance_luts_cached(attenuation_per_m: tuple[float, ...], veiling_bgr: tuple[float, ...],
                          light_gain: float, light_falloff_m: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Per distance bin (``DISTANCE_BIN_M`` wide; the last bin is open water) and channel: the gain
    ``g L(d) t_c(d)`` (uint8, scaled by the returned factor) and the backscatter ``B_c (1 - t_c(d))``."""
    d = np.arange(256) * DISTANCE_BIN_M
    a = np.asarray(attenuation_per_m, dtype=float)
    B = np.asarray(veiling_bgr, dtype=float)
    t = np.exp(-np.outer(d, a))                                       # (256, 3)
    lamp = light_gain / (1.0 + (d / light_falloff_m) ** 2)
    gain = lamp[:, None] * t
    offset = B[None, :] * (1.0 - t)
    gain[255], offset[255] = 0.0, B                                   # open water
    scale = min(255.0, 255.0 / max(float(gain.max()), 1e-9))
    gain_lut = np.round(gain * scale).astype(np.uint8).reshape(256, 1, 3)
    offset_lut = np.round(offset).astype(np.uint8).reshape(256, 1, 3)
    return gain_lut, offset_lut, scale


def distance_index(distance_m: ArrayLike) -> np.ndarray:
    """Distance map (H, W) in metres to bin indices (uint8) for :func:`underwater`: ``inf`` (open water)
    and distances beyond the last bin (``254 * DISTANCE_BIN_M``) map to 255, open water."""
    d = np.asarray(distance_m, dtype=np.float32)
    idx = cv2.convertScaleAbs(d, alpha=1.0 / DISTANCE_BIN_M)  # rounds and saturates; inf -> 255
    return idx


def underwater(image: np.ndarray, distance_m: float | ArrayLike, rng: np.random.Generator,
               cfg: UnderwaterConfig) -> np.ndarray:
    """Give a clean rendered BGR ``image`` (H, W, 3) uint8 the underwater look; returns a new uint8 image.

    ``distance_m`` is the camera-to-surface distance: a scalar for the whole image, or an (H, W) map where
    ``inf`` marks open water (which shows the veiling colour only). Distances are binned
    ``DISTANCE_BIN_M`` wide (a 1 % change of transmission per bin at most) and surfaces farther than
    ``254 * DISTANCE_BIN_M`` render as open water. Steps: optical blur, vignetting, attenuation, lamp
    fall-off and backscatter per channel (through look-up tables, all in 8-bit arithmetic), then additive
    Gaussian sensor noise (rounded to grey levels) drawn from ``rng``.
    """
    h, w = image.shape[:2]
    src = image
    if cfg.blur_sigma_px > 0:
        src = cv2.GaussianBlur(image, (0, 0), cfg.blur_sigma_px)
    gain_lut, offset_lut, scale = _distance_luts(cfg)
    if np.ndim(distance_m) == 0:
        d = float(distance_m)
        i = int(round(d / DISTANCE_BIN_M)) if np.isfinite(d) else 255
        i = min(max(i, 0), 255)
        gain = tuple(float(v) / scale for v in gain_lut[i, 0]) + (0.0,)
        lit = cv2.multiply(src, _vignetting_map(h, w, float(cfg.vignetting)), scale=1.0 / 255.0)
        out = cv2.add(cv2.multiply(lit, gain), tuple(float(v) for v in offset_lut[i, 0]) + (0.0,))
    else:
        idx = distance_index(np.asarray(distance_m, dtype=np.float32).reshape(h, w))
        lit = cv2.multiply(src, _vignetting_map(h, w, float(cfg.vignetting)), scale=1.0 / 255.0)
        gain_channels, offset_channels = _distance_lut_channels(cfg)
        out = cv2.multiply(lit, _per_channel_lut(idx, gain_channels), scale=1.0 / scale)
        out = cv2.add(out, _per_channel_lut(idx, offset_channels))
    if cfg.noise_std > 0:
        raw = random_bytes(rng, out.size).reshape(out.shape)
        out = cv2.add(out, cv2.LUT(raw, _noise_lut(float(cfg.noise_std))), dtype=cv2.CV_8U)
    return out


def _per_channel_lut(idx: np.ndarray, channels: tuple[np.ndarray, ...]) -> np.ndarray:
    """``cv2.LUT`` of the single-channel ``idx`` replicated to three channels through a (256, 1, 3) table
    given as its three channels (:func:`_lut_channels`): the same image, made as three single-channel
    look-ups merged (OpenCV's three-channel look-up is about twice as slow, and the replicated index image
    is not needed)."""
    return cv2.merge([cv2.LUT(idx, channel) for channel in channels])


def _lut_channels(lut: np.ndarray) -> tuple[np.ndarray, ...]:
    """The three channels of a (256, 1, 3) look-up table as contiguous (256,) tables."""
    return tuple(np.ascontiguousarray(lut[:, 0, c]) for c in range(lut.shape[2]))


def random_bytes(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random bytes from ``rng`` as a uint8 array: the very bytes (and the same advance of the
    generator) of ``rng.bytes(n)``, which numpy makes from ``integers(0, 2**32, size=ceil(n / 4),
    dtype=uint32)`` read little-endian, but without its three copies (``bytes`` is several times slower
    than the draw itself on an image's worth). Checked against ``rng.bytes`` in the tests."""
    words = rng.integers(0, 4294967296, size=(n - 1) // 4 + 1, dtype=np.uint32)
    if words.dtype.byteorder == ">" or (words.dtype.byteorder == "=" and sys.byteorder == "big"):
        words = words.astype("<u4")
    return words.view(np.uint8)[:n]
