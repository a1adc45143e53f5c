"""Rendering helpers, the camera configuration and the stub's front camera."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from iauv.errors import ConfigError
from iauv.geometry import make_T, pose_to_T
from iauv.perception.texture import load_panel_texture
from iauv.vehicles.cameras import CameraIntrinsics, load_camera_config
from iauv.vehicles.layout import CONFIG_DIR, T_world_panel, load_layout, load_panel
from iauv.vehicles.stub import render_kernels
from iauv.vehicles.stub.front_camera import FrontCamera
from iauv.vehicles.stub.render import (
    _lut_channels,
    _per_channel_lut,
    clip_polygon_near,
    draw_disk,
    draw_polygon,
    project,
    project_polygon,
    random_bytes,
    shrink_polygon,
    underwater,
    warp_planar_texture,
)

CFG = load_camera_config().without_calibration_error()   # an exactly calibrated unit
K = CFG.front.intrinsics().K


@pytest.fixture(scope="module")
def camera() -> FrontCamera:
    return FrontCamera(CFG, load_panel(), load_layout())


def vehicle_in_panel(x_m: float, y_m: float = 0.0, z_m: float = 0.0, yaw_rad: float = 0.0) -> np.ndarray:
    panel = load_panel()
    return T_world_panel(panel) @ pose_to_T([x_m, y_m, z_m], [0.0, 0.0, yaw_rad])


# -- configuration ---------------------------------------------------------------------------------------

def test_front_intrinsics_put_the_image_edge_at_half_the_horizontal_field_of_view():
    intr = CFG.front.intrinsics()
    edge_angle = math.atan((intr.width / 2) / intr.fx)
    assert math.degrees(2 * edge_angle) == pytest.approx(CFG.front.hfov_deg)
    assert (intr.width, intr.height) == (640, 480)
    assert intr.cx == pytest.approx((intr.width - 1) / 2) and intr.fy == intr.fx
    assert np.all(intr.dist == 0)


def test_stereo_view_at_working_distance_holds_valve_and_connector():
    intr = CFG.stereo.intrinsics()
    panel = load_panel()
    span_m = abs(panel.connector.position_m[1] - panel.valve.position_m[1]) + 2 * panel.valve.handle_radius_m
    view_m = 0.55 * intr.width / intr.fx
    assert view_m > 1.5 * span_m


def test_camera_config_with_unknown_key_is_a_located_config_error(tmp_path):
    text = (CONFIG_DIR / "cameras.yaml").read_text()
    bad = tmp_path / "cameras.yaml"
    bad.write_text(text.replace("  rate_hz: 5.0", "  rate_hz: 5.0\n  shutter_s: 0.01", 1))
    with pytest.raises(ConfigError) as err:
        load_camera_config(bad)
    assert "shutter_s" in str(err.value) and str(err.value).startswith(f"{bad}:")


# -- projection and drawing --------------------------------------------------------------------------------

def test_project_gives_pinhole_pixels_and_nan_behind_the_camera():
    uv, depth = project(K, np.eye(4), [[0.0, 0.0, 2.0], [0.5, -0.25, 2.0], [0.0, 0.0, -1.0]])
    assert uv[0] == pytest.approx([K[0, 2], K[1, 2]])
    assert uv[1] == pytest.approx([K[0, 2] + K[0, 0] * 0.25, K[1, 2] - K[1, 1] * 0.125])
    assert np.all(np.isnan(uv[2])) and depth[2] == -1.0


def test_project_uses_the_camera_pose_of_the_world():
    T_camera_world = make_T(np.eye(3), [0.0, 0.0, 3.0])     # world origin 3 m in front of the camera
    uv, depth = project(K, T_camera_world, [[0.0, 0.0, 0.0]])
    assert depth[0] == pytest.approx(3.0) and uv[0] == pytest.approx([K[0, 2], K[1, 2]])


def test_polygon_crossing_the_near_plane_is_clipped_to_the_visible_part():
    quad = np.array([[-1.0, 0.0, -0.5], [1.0, 0.0, -0.5], [1.0, 0.0, 2.0], [-1.0, 0.0, 2.0]])
    clipped = clip_polygon_near(quad, near_m=0.1)
    assert len(clipped) == 4 and np.all(clipped[:, 2] >= 0.1 - 1e-12)
    assert clip_polygon_near(quad - [0, 0, 3.0], near_m=0.1).shape == (0, 3)
    uv = project_polygon(K, np.eye(4), quad, near_m=0.1)
    assert uv is not None and np.all(np.isfinite(uv))


def test_warped_texture_fills_exactly_its_quadrilateral_and_matches_a_resize():
    texture = load_panel_texture()
    image = np.full((480, 640, 3), 7, np.uint8)
    corners = [[100.0, 60.0], [500.0, 60.0], [500.0, 360.0], [100.0, 360.0]]
    mask = warp_planar_texture(image, texture, corners)
    inside = mask > 0
    assert abs(int(inside.sum()) - 400 * 300) < 0.01 * 400 * 300
    assert np.all(image[~inside] == 7)
    reference = cv2.resize(texture, (400, 300), interpolation=cv2.INTER_LINEAR)
    diff = np.abs(image[70:350, 110:490].astype(int) - reference[10:290, 10:390].astype(int))
    assert diff.mean() < 12


@pytest.mark.parametrize("radius_px", [2.0, 5.0, 12.0, 40.0])
def test_disk_covers_its_area(radius_px):
    image = np.zeros((200, 200), np.uint8)
    draw_disk(image, (100.3, 99.6), radius_px, 255)
    assert image.sum() / 255 == pytest.approx(math.pi * radius_px ** 2, rel=0.08 if radius_px < 5 else 0.02)


def test_polygon_covers_its_area():
    image = np.zeros((200, 200), np.uint8)
    draw_polygon(image, [[20, 20], [120, 20], [120, 70]], 255)
    assert image.sum() / 255 == pytest.approx(0.5 * 100 * 50, rel=0.04)


# -- the underwater look ------------------------------------------------------------------------------------

def test_open_water_shows_the_veiling_colour_with_the_configured_noise():
    image = np.full((120, 160, 3), 200, np.uint8)
    out = underwater(image, np.full((120, 160), np.inf, np.float32), np.random.default_rng(1), CFG.underwater)
    mean = out.reshape(-1, 3).mean(axis=0)
    assert mean == pytest.approx(CFG.underwater.veiling_bgr, abs=0.5)
    assert out.reshape(-1, 3).std(axis=0) == pytest.approx([CFG.underwater.noise_std] * 3, rel=0.1)


def test_contrast_fades_and_red_is_lost_first_with_distance():
    texture = cv2.resize(load_panel_texture(), (320, 240))
    rng = np.random.default_rng(2)
    near, far = underwater(texture, 1.0, rng, CFG.underwater), underwater(texture, 6.0, rng, CFG.underwater)
    assert far.std() < 0.6 * near.std()
    ratio = far.reshape(-1, 3).mean(axis=0) / near.reshape(-1, 3).mean(axis=0)
    assert ratio[2] < ratio[0]                      # red (channel 2) darkens more than blue


def test_underwater_noise_comes_from_the_generator_only():
    image = cv2.resize(load_panel_texture(), (320, 240))
    a = underwater(image, 2.0, np.random.default_rng(5), CFG.underwater)
    b = underwater(image, 2.0, np.random.default_rng(5), CFG.underwater)
    c = underwater(image, 2.0, np.random.default_rng(6), CFG.underwater)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_distance_map_and_scalar_distance_agree():
    image = cv2.resize(load_panel_texture(), (320, 240))
    cfg = CFG.underwater.model_copy(update={"noise_std": 0.0})
    a = underwater(image, 2.0, np.random.default_rng(0), cfg)
    b = underwater(image, np.full((240, 320), 2.0, np.float32), np.random.default_rng(0), cfg)
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


# -- the front camera --------------------------------------------------------------------------------------

def _texture_centre_px(camera: FrontCamera, T_world_body: np.ndarray) -> np.ndarray:
    panel = load_panel()
    T_camera_panel = camera.T_camera_panel(T_world_body, T_world_panel(panel))
    uv, _ = project(camera.intrinsics.K, T_camera_panel, [[0.0, 0.0, 0.0]])
    return uv[0]


def test_front_camera_sees_the_panel_centred_below_the_axis_when_facing_it(camera):
    panel = load_panel()
    T_world_body = vehicle_in_panel(-2.0)
    image = camera.render(T_world_body, T_world_panel(panel), np.random.default_rng(0))
    assert image.shape == (480, 640, 3) and image.dtype == np.uint8
    centre = _texture_centre_px(camera, T_world_body)
    assert centre[0] == pytest.approx(319.5, abs=1) and centre[1] > 239.5   # camera is above the body origin
    u, v = int(centre[0]), int(centre[1])
    patch = cv2.cvtColor(image[v - 40:v + 40, u - 60:u + 60], cv2.COLOR_BGR2GRAY)
    assert patch.std() > 15                         # the texture, not water
    _, distance = camera.render_clean(camera.T_camera_panel(T_world_body, T_world_panel(panel)))
    water = image[np.isinf(distance)]
    assert len(water) > 1000
    assert water.mean(axis=0) == pytest.approx(CFG.underwater.veiling_bgr, abs=1.0)


def test_panel_leaves_the_image_when_the_vehicle_turns_away(camera):
    panel = load_panel()
    image = camera.render(vehicle_in_panel(-2.0, yaw_rad=1.2), T_world_panel(panel), np.random.default_rng(0))
    mean = image.reshape(-1, 3).mean(axis=0)
    assert mean == pytest.approx(CFG.underwater.veiling_bgr, abs=1.0)
    assert image.reshape(-1, 3).std(axis=0).max() < 2 * CFG.underwater.noise_std


def test_panel_is_cut_by_the_image_border_when_close_and_offset(camera):
    panel = load_panel()
    _, distance = camera.render_clean(camera.T_camera_panel(vehicle_in_panel(-1.6, y_m=1.0),
                                                            T_world_panel(panel)))
    seen = np.isfinite(distance)
    assert seen[:, 0].any() and not seen[:, -1].any()   # the structure runs off the left border only
    assert 0.1 < seen.mean() < 0.6
    assert distance[seen].min() > 1.1


def test_distance_map_grows_towards_the_far_side_of_an_oblique_panel(camera):
    panel = load_panel()
    _, distance = camera.render_clean(camera.T_camera_panel(vehicle_in_panel(-2.0, yaw_rad=0.35),
                                                            T_world_panel(panel)))
    row = distance[300]
    cols = np.flatnonzero(np.isfinite(row))
    assert len(cols) > 50
    left, right = row[cols[0]], row[cols[-1]]
    assert abs(left - right) > 0.1              # one side of the structure is nearer than the other


def test_panel_seen_from_behind_shows_its_plain_back(camera):
    panel = load_panel()
    T_world_body = vehicle_in_panel(1.5, yaw_rad=math.pi)        # behind the structure, looking at it
    clean, distance = camera.render_clean(camera.T_camera_panel(T_world_body, T_world_panel(panel)))
    seen = np.isfinite(distance)
    assert seen.mean() > 0.2
    assert clean[seen].std(axis=0).max() < 3.0                    # one plain colour: no texture, no funnels


def test_front_camera_render_is_reproducible_from_the_seed(camera):
    panel = load_panel()
    T_world_body = vehicle_in_panel(-2.5, y_m=0.2, yaw_rad=0.1)
    a = camera.render(T_world_body, T_world_panel(panel), np.random.default_rng(9))
    b = camera.render(T_world_body, T_world_panel(panel), np.random.default_rng(9))
    assert np.array_equal(a, b)


def test_custom_intrinsics_scale_the_panel_in_the_image():
    wide = CameraIntrinsics.from_hfov(640, 480, 80.0)
    narrow = CameraIntrinsics.from_hfov(640, 480, 40.0)
    assert narrow.fx > 2 * wide.fx


# ---- the speed-ups give the very same numbers --------------------------------------------------------

def _shrink_reference(P: np.ndarray, offset_px: float) -> np.ndarray:
    """The fill-bias shrink in array form (the formula render_kernels.shrink implements)."""
    area2 = float(np.dot(P[:, 0], np.roll(P[:, 1], -1)) - np.dot(P[:, 1], np.roll(P[:, 0], -1)))
    if abs(area2) < 1e-9:
        return P
    e = np.roll(P, -1, axis=0) - P
    length = np.linalg.norm(e, axis=1)
    length[length == 0] = 1.0
    e /= length[:, None]
    normal = (1.0 if area2 > 0 else -1.0) * np.column_stack([-e[:, 1], e[:, 0]])
    n_prev, n_next = np.roll(normal, 1, axis=0), normal
    bis = n_prev + n_next
    cos_half2 = np.maximum((1.0 + np.sum(n_prev * n_next, axis=1)) / 2.0, 1.0 / 16.0)
    bis_norm = np.linalg.norm(bis, axis=1)
    bis_norm[bis_norm == 0] = 1.0
    return P + (bis / bis_norm[:, None]) * (offset_px / np.sqrt(cos_half2))[:, None]


def _clip_reference(P: np.ndarray, near_m: float) -> np.ndarray:
    out = []
    for i in range(len(P)):
        a, b = P[i], P[(i + 1) % len(P)]
        if a[2] >= near_m:
            out.append(a)
        if (a[2] >= near_m) != (b[2] >= near_m):
            out.append(a + (near_m - a[2]) / (b[2] - a[2]) * (b - a))
    return np.array(out).reshape(-1, 3)


def test_compiled_polygon_shrink_and_clip_give_the_array_formulas_bit_for_bit():
    rng = np.random.default_rng(11)
    for k in range(3000):
        n = int(rng.integers(3, 40))
        if k % 3 == 0:      # a ring, as the funnels are drawn
            a = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
            P = rng.uniform(0.0, 640.0, 2) + rng.uniform(0.1, 400.0) * np.column_stack([np.cos(a), np.sin(a)])
        elif k % 3 == 1:    # nearly collinear: the area's sign is in doubt
            t = rng.uniform(0.0, 1.0, n)
            P = np.column_stack([t * 300.0, t * 200.0]) + rng.normal(0.0, 1e-9, (n, 2))
        else:
            P = rng.uniform(-1e4, 1e4, (n, 2))
        offset = float(rng.choice([0.5, -0.5, 1.7]))
        assert shrink_polygon(P, offset).tobytes() == _shrink_reference(P.copy(), offset).tobytes()
        shrunk, status = render_kernels.shrink(P, offset)
        if status == 0:
            assert shrunk.tobytes() == _shrink_reference(P.copy(), offset).tobytes()
        Q = np.column_stack([rng.uniform(-1.0, 1.0, (n, 2)), rng.uniform(-0.5, 3.0, n)])
        assert clip_polygon_near(Q, 0.02).tobytes() == _clip_reference(Q, 0.02).tobytes()


def test_random_bytes_are_the_generators_own_bytes_and_leave_it_in_the_same_state():
    for n in (1, 3, 4, 5, 1001, 480 * 640 * 3):
        a, b = np.random.default_rng(n), np.random.default_rng(n)
        assert random_bytes(a, n).tobytes() == b.bytes(n)
        assert a.random() == b.random()


def test_per_channel_lookup_equals_opencvs_three_channel_lookup():
    rng = np.random.default_rng(2)
    idx = rng.integers(0, 256, (48, 64), dtype=np.uint8)
    lut = rng.integers(0, 256, (256, 1, 3), dtype=np.uint8)
    expected = cv2.LUT(cv2.cvtColor(idx, cv2.COLOR_GRAY2BGR), lut)
    assert np.array_equal(_per_channel_lut(idx, _lut_channels(lut)), expected)
