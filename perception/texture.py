"""The texture of the panel the front camera detects (paper sec. III: a "texture-rich surface" that
feature-based algorithms can find).

The texture is generated, deterministically, from a fixed seed: random filled polygons, disks, rings,
strokes and text-like glyphs at three scales (large shapes survive at 4-8 m where the panel is ~60-120
pixels wide, small ones give features close up), in high-contrast greys with mild blue/yellow tints. The
shapes are irregular and unrepeated so that ORB descriptors are distinctive, and no colour is saturated
(the valve's painted marks are the only saturated red-orange in the scene).

The generated image ships as ``perception/data/panel_texture.png``; regenerate it with::

    python -m perception.texture

and a test checks that regeneration reproduces the shipped file bit for bit. Its physical size is
``vehicles/config/panel.yaml`` ``texture`` (0.8 x 0.6 m); the default 800 x 600 pixels is 1 mm per pixel.
Texture pixel (u, v) (centres at integers) lies at ``y = (u + 0.5) * width_m / width_px - width_m / 2``,
``z = (v + 0.5) * height_m / height_px - height_m / 2`` in the panel frame P (on the face, x = 0), see
:func:`texture_px_to_panel`.
"""

from __future__ import annotations

import string
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import ArrayLike

from iauv.geometry import Array

TEXTURE_PATH = Path(__file__).parent / "data" / "panel_texture.png"
TEXTURE_SEED = 20140914          # fixed: the shipped texture is this seed's
_SUPERSAMPLE = 2                  # drawn at twice the size, then area-averaged: anti-aliased, deterministic


def generate_panel_texture(width_px: int = 800, height_px: int = 600, seed: int = TEXTURE_SEED) -> np.ndarray:
    """Draw the panel texture: an (height_px, width_px, 3) uint8 BGR image, the same for the same seed."""
    rng = np.random.default_rng(seed)
    s = _SUPERSAMPLE
    W, H = width_px * s, height_px * s
    img = np.empty((H, W, 3), np.uint8)
    img[:] = (128, 128, 128)
    diag = float(np.hypot(W, H))

    def colour() -> tuple[int, int, int]:
        grey = int(rng.choice([15, 40, 70, 185, 215, 245]))
        tint = int(rng.integers(-25, 26))        # + : yellowish, - : bluish; never saturated
        return (int(np.clip(grey - tint, 0, 255)), int(np.clip(grey, 0, 255)),
                int(np.clip(grey + tint // 2, 0, 255)))

    # Large, medium and small shapes: sizes as fractions of the diagonal, counts per scale.
    for size_frac, count in ((0.12, 28), (0.045, 110), (0.016, 420)):
        for _ in range(count):
            size = size_frac * diag * rng.uniform(0.5, 1.3)
            cx, cy = rng.uniform(0, W), rng.uniform(0, H)
            kind = rng.choice(["polygon", "polygon", "disk", "ring", "stroke", "glyph"])
            c = colour()
            if kind == "polygon":
                n = int(rng.integers(3, 7))
                ang = np.sort(rng.uniform(0, 2 * np.pi, n))
                rad = size * rng.uniform(0.4, 1.0, n)
                pts = np.column_stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)]).astype(np.int32)
                cv2.fillPoly(img, [pts], c, cv2.LINE_8)
            elif kind == "disk":
                cv2.circle(img, (int(cx), int(cy)), max(2, int(size * 0.6)), c, -1, cv2.LINE_8)
            elif kind == "ring":
                cv2.circle(img, (int(cx), int(cy)), max(3, int(size * 0.7)), c,
                           max(2, int(size * 0.2)), cv2.LINE_8)
            elif kind == "stroke":
                a = rng.uniform(0, np.pi)
                dx, dy = size * np.cos(a), size * np.sin(a)
                cv2.line(img, (int(cx - dx), int(cy - dy)), (int(cx + dx), int(cy + dy)), c,
                         max(2, int(size * rng.uniform(0.08, 0.25))), cv2.LINE_8)
            else:
                alphabet = list(string.ascii_uppercase + string.digits)
                text = "".join(rng.choice(alphabet, int(rng.integers(1, 4))))
                font = int(rng.choice([cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX,
                                       cv2.FONT_HERSHEY_TRIPLEX]))
                scale = size / 22.0
                cv2.putText(img, text, (int(cx - size), int(cy + size * 0.5)), font, scale, c,
                            max(2, int(scale * 2.5)), cv2.LINE_8)
    # A dark frame: the texture's edge is a strong, well-localised boundary against the structure.
    border = int(0.012 * diag)
    cv2.rectangle(img, (0, 0), (W - 1, H - 1), (20, 20, 20), border, cv2.LINE_8)
    return cv2.resize(img, (width_px, height_px), interpolation=cv2.INTER_AREA)


def load_panel_texture(path: str | Path | None = None) -> np.ndarray:
    """The shipped texture (BGR uint8)."""
    path = Path(path or TEXTURE_PATH)
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FileNotFoundError(f"cannot read the panel texture {path}")
    return image


def write_panel_texture(path: str | Path | None = None) -> Path:
    """Regenerate the texture and write it as PNG (lossless, so the file is reproducible)."""
    path = Path(path or TEXTURE_PATH)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), generate_panel_texture(), [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"cannot write {path}")
    return path


def texture_px_to_panel(uv_px: ArrayLike, texture_shape: tuple[int, ...],
                        size_m: tuple[float, float]) -> Array:
    """Texture pixel coordinates (N, 2) to points (N, 3) on the panel face in frame P (x = 0): the texture's
    image x axis runs along P y, its image y axis along P z, its centre at P's origin."""
    uv = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    h_px, w_px = texture_shape[:2]
    width_m, height_m = size_m
    y = (uv[:, 0] + 0.5) * (width_m / w_px) - width_m / 2.0
    z = (uv[:, 1] + 0.5) * (height_m / h_px) - height_m / 2.0
    return np.column_stack([np.zeros(len(uv)), y, z])


def texture_to_panel_homography(texture_shape: tuple[int, ...], size_m: tuple[float, float]) -> Array:
    """3 x 3 matrix from texture pixels (u, v, 1) to panel-face coordinates (y, z, 1) in metres."""
    h_px, w_px = texture_shape[:2]
    width_m, height_m = size_m
    sx, sy = width_m / w_px, height_m / h_px
    return np.array([[sx, 0.0, 0.5 * sx - width_m / 2.0], [0.0, sy, 0.5 * sy - height_m / 2.0],
                     [0.0, 0.0, 1.0]])


if __name__ == "__main__":
    print(write_panel_texture())
