"""SVD rigid transform between matched point sets (paper eqs. 7-11)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from iauv.estimators.rigid_transform import DegeneratePointsError, rigid_transform

finite = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, allow_infinity=False)


def _rotation(q: tuple[float, float, float, float]) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q / np.linalg.norm(q)).as_matrix()


def _angle_rad(R1: np.ndarray, R2: np.ndarray) -> float:
    return float(np.linalg.norm(Rotation.from_matrix(R1 @ R2.T).as_rotvec()))


quaternions = st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 0.1)


@settings(max_examples=200, deadline=None)
@given(q=quaternions, t=st.tuples(finite, finite, finite), seed=st.integers(0, 2**32 - 1),
       n=st.integers(3, 12))
def test_noise_free_points_give_the_exact_rotation_and_translation(q, t, seed, n):
    R_true = _rotation(q)
    t_true = 5.0 * np.asarray(t)
    A = np.random.default_rng(seed).normal(0.0, 0.1, (n, 3))
    # A nearly collinear cloud is refused (tested below), not solved.
    assume(np.linalg.svd(A - A.mean(axis=0), compute_uv=False)[1] > 1e-3)
    B = A @ R_true.T + t_true                     # eq. (7): B = R A + t
    R, t_est = rigid_transform(A, B)
    np.testing.assert_allclose(R, R_true, atol=1e-9)
    np.testing.assert_allclose(t_est, t_true, atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)


def _uncorrected_det(A: np.ndarray, B: np.ndarray) -> float:
    """det(V U^T) of eqs. (8)-(10) before the reflection correction."""
    U, _, Vt = np.linalg.svd((A - A.mean(axis=0)).T @ (B - B.mean(axis=0)))
    return float(np.linalg.det(Vt.T @ U.T))


@pytest.mark.parametrize("yaw_rad", [0.0, 0.7, math.pi, -2.5])
def test_coplanar_points_give_a_proper_rotation(yaw_rad):
    # Coplanar points (the three painted valve ends and the centre): SVD's V U^T can be a reflection here.
    A = np.array([[0.06, 0.0, 0.0], [0.0, 0.06, 0.0], [-0.06, 0.0, 0.0], [0.0, 0.0, 0.0]])
    R_true = Rotation.from_euler("ZYX", [yaw_rad, 0.3, -0.2]).as_matrix()
    B = A @ R_true.T + [0.1, 0.2, 0.5]
    if yaw_rad in (0.0, math.pi):
        assert _uncorrected_det(A, B) == pytest.approx(-1.0)   # the raw SVD answer is a reflection
    R, t = rigid_transform(A, B)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R, R_true, atol=1e-9)
    np.testing.assert_allclose(A @ R.T + t, B, atol=1e-12)


def test_a_mirrored_point_set_gets_the_best_proper_rotation_not_the_reflection():
    rng = np.random.default_rng(4)
    A = rng.normal(0.0, 0.1, (8, 3))
    B = A * [1.0, 1.0, -1.0]                      # a mirror image: no rotation maps A onto B
    R, t = rigid_transform(A, B)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert _uncorrected_det(A, B) == pytest.approx(-1.0)       # raw SVD: the reflection diag(1, 1, -1)
    assert not np.allclose(R, np.diag([1.0, 1.0, -1.0]), atol=1e-3)
    # It is the least-squares optimum among rotations (Kabsch, independently implemented in scipy).
    A0, B0 = A - A.mean(axis=0), B - B.mean(axis=0)
    best, _ = Rotation.align_vectors(B0, A0)
    cost = np.sum((A0 @ R.T - B0) ** 2)
    assert cost == pytest.approx(np.sum((A0 @ best.as_matrix().T - B0) ** 2), rel=1e-9)
    np.testing.assert_allclose(t, B.mean(axis=0) - R @ A.mean(axis=0), atol=1e-12)   # eq. (11)


def test_error_grows_in_proportion_to_the_noise():
    rng = np.random.default_rng(8)
    A = rng.normal(0.0, 0.06, (6, 3))
    R_true = Rotation.from_euler("ZYX", [0.4, -0.1, 0.2]).as_matrix()
    t_true = np.array([0.3, -0.1, 0.6])
    B = A @ R_true.T + t_true
    direction = rng.normal(0.0, 1.0, A.shape)
    errors = []
    for sigma in (1e-5, 1e-4, 1e-3):
        R, t = rigid_transform(A + sigma * direction, B)
        errors.append((_angle_rad(R, R_true), np.linalg.norm(t - t_true)))
    errors = np.array(errors)
    # Linear in the noise for small noise: ten times the noise, ten times the error.
    np.testing.assert_allclose(errors[1] / errors[0], 10.0, rtol=0.05)
    np.testing.assert_allclose(errors[2] / errors[1], 10.0, rtol=0.2)


def test_millimetre_noise_on_valve_sized_points_gives_a_sub_degree_rotation():
    rng = np.random.default_rng(9)
    A0 = np.array([[0.06, 0.0, 0.0], [0.0, 0.06, 0.0], [-0.06, 0.0, 0.0]])   # the three painted ends
    angles, residuals = [], []
    for _ in range(300):
        R_true = Rotation.random(random_state=rng).as_matrix()
        B = A0 @ R_true.T + rng.normal(0.0, 1.0, 3)
        A = A0 + rng.normal(0.0, 0.001, A0.shape)        # 1 mm triangulation noise
        R, t = rigid_transform(A, B)
        angles.append(_angle_rad(R, R_true))
        residuals.append(np.sqrt(np.mean(np.sum((A @ R.T + t - B) ** 2, axis=1))))
    assert np.median(angles) < math.radians(1.5)
    assert np.percentile(angles, 99) < math.radians(5.0)
    assert np.mean(residuals) < 0.001                    # the fit absorbs part of the noise


def test_more_points_average_the_noise_down():
    rng = np.random.default_rng(10)
    R_true = Rotation.from_euler("ZYX", [1.0, 0.2, 0.1]).as_matrix()

    def mean_error(n):
        errs = []
        for _ in range(200):
            A = rng.normal(0.0, 0.1, (n, 3))
            B = A @ R_true.T
            R, _ = rigid_transform(A + rng.normal(0.0, 0.002, A.shape), B)
            errs.append(_angle_rad(R, R_true))
        return np.mean(errs)

    assert mean_error(40) < 0.5 * mean_error(4)


@pytest.mark.parametrize(
    ("A", "message"),
    [
        ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], "at least 3"),
        ([[0.0, 0.0, 0.0]], "at least 3"),
        ([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [-3.0, -3.0, -3.0]], "collinear"),
        ([[0.5, 0.1, 0.2]] * 4, "collinear"),
        ([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 1e-13, 0.0]], "collinear"),
    ],
)
def test_too_few_or_collinear_points_are_refused(A, message):
    A = np.asarray(A, dtype=float)
    B = A + [1.0, 2.0, 3.0]
    with pytest.raises(DegeneratePointsError, match=message):
        rigid_transform(A, B)


def test_point_sets_of_different_sizes_are_refused():
    with pytest.raises(DegeneratePointsError, match="differ in size"):
        rigid_transform(np.zeros((4, 3)), np.zeros((3, 3)))


def test_degenerate_points_error_is_a_value_error():
    assert issubclass(DegeneratePointsError, ValueError)
