"""EKF-SLAM throughput: predict + DVL update + landmark update cycles per second on one core.

One cycle is what the stub vehicle does at a DVL reading with the panel in view: predict to the reading's
time with the AHRS attitude (eq. 2), apply the DVL velocity, then a panel detection (eqs. 3-4). The
vehicle moves and the detections are generated from the true geometry with noise, so the landmark updates
pass the gate. Time is this process's CPU time (``time.process_time``; BLAS is pinned to one thread by
``benchmarks/run.py``), so other load on the machine does not count; the best of a few repetitions is
reported.
"""

from __future__ import annotations

import time

import numpy as np

from iauv.estimators.config import load_ekf_config
from iauv.estimators.ekf_slam import EkfSlam, landmark_observation
from iauv.geometry import inv_T, pose_to_T
from iauv.vehicles.hal import DvlReading

CYCLES = 3000
REPEATS = 5
DT_S = 0.2            # DVL period (5 Hz, docs/parameters.md, "Sensors")


Readings = tuple[list[DvlReading], list[np.ndarray], list[np.ndarray]]


def _scenario(rng: np.random.Generator, n: int) -> Readings:
    """Pre-generated readings so the timed loop measures the filter only."""
    T_world_panel = pose_to_T([6.0, 0.0, 3.0], [0.0, 0.0, 0.0])
    position = np.array([0.0, 0.0, 3.0])
    velocity = np.array([0.05, 0.0, 0.0])
    dvl, rpys, zs = [], [], []
    for k in range(n):
        t = (k + 1) * DT_S
        rpy = np.array([0.01, -0.02, 0.05 * np.sin(0.1 * t)]) + rng.normal(0.0, 0.002, 3)
        position = position + pose_to_T(position, rpy)[:3, :3] @ velocity * DT_S
        dvl.append(DvlReading(t_s=t, velocity_mps=velocity + rng.normal(0.0, 0.003, 3), std_mps=0.003))
        T_body_panel = inv_T(pose_to_T(position, rpy)) @ T_world_panel
        T_body_panel[:3, 3] += rng.normal(0.0, 0.01, 3)
        rpys.append(rpy)
        zs.append(landmark_observation(T_body_panel, rpy))
    return dvl, rpys, zs


def cycles_per_s(structured: bool = True, cycles: int = CYCLES, repeats: int = REPEATS) -> float:
    config = load_ekf_config()
    dvl, rpys, zs = _scenario(np.random.default_rng(0), cycles)
    best = 0.0
    for _ in range(repeats):
        ekf = EkfSlam(config, [0.0, 0.0, 3.0], 0.1, 0.0, structured=structured)
        ekf.update_landmark(0.0, zs[0], None, rpys[0])
        t0 = time.process_time()
        for reading, rpy, z in zip(dvl, rpys, zs, strict=True):
            ekf.predict_to(reading.t_s, rpy)
            ekf.update_dvl(reading, rpy)
            ekf.update_landmark(reading.t_s, z, None, rpy)
        elapsed = time.process_time() - t0
        if ekf.rejected_outliers > cycles // 20:
            raise RuntimeError(f"benchmark scenario is inconsistent: {ekf.rejected_outliers} rejections")
        best = max(best, cycles / elapsed)
    return best


METRICS = {"ekf_cycles_per_s": cycles_per_s}

if __name__ == "__main__":
    print(f"structured {cycles_per_s(True):10.0f} cycles/s")
    print(f"filterpy   {cycles_per_s(False):10.0f} cycles/s")
