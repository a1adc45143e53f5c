"""The stub vehicle's navigation sensors: DVL, AHRS, depth and GPS, sampled from the true state.

Each sensor runs at its own rate (``vehicles/config/sensors.yaml``; defaults and their sources in the
comments there) and adds zero-mean Gaussian noise of its configured standard deviation, drawn from its own
stream of the run's Generator (spawned once, so that one sensor dropping out does not change the noise of
the others). Readings are the dataclasses of :mod:`vehicles.hal`, stamped with the simulation time of the
physics step at which they were taken, and are buffered until read; each ``read_*`` returns those taken
since the last call, oldest first.

What each one measures (the paper's navigation sensors, sec. III):

- **DVL** (``DvlReading``): body velocity ``[u, v, w]`` over the ground (the tank floor is always in range).
- **AHRS** (``AhrsReading``): roll, pitch, yaw (yaw wrapped to [-pi, pi)) and body rates ``[p, q, r]``.
- **Depth** (``DepthReading``): ``z`` from the pressure sensor, plus any offset a ``depth_spike`` fault adds.
- **GPS** (``GpsReading``): north, east, only while the vehicle is within ``max_depth_m`` of the surface.

Simplifications: white noise only (no biases, no drift, no outliers, no latency); the DVL never loses bottom
lock; a sample is taken at the first physics step at or after its scheduled time (with the stub's 0.05 s
step every rate of ``sensors.yaml`` falls on a step; a 20 Hz AHRS on a 0.02 s step would alternate 0.04 s
and 0.06 s intervals).

>>> import numpy as np
>>> from vehicles.stub.config import load_sensors_config
>>> sensors = NavigationSensors(load_sensors_config(), np.random.default_rng(1))
>>> for k in range(1, 51):
...     sensors.sample(k * 0.02, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0], [0.0] * 6)
>>> len(sensors.read_dvl()), len(sensors.read_ahrs()), len(sensors.read_gps())
(5, 20, 0)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Collection, Sequence

import numpy as np

from iauv.vehicles.hal import AhrsReading, DepthReading, DvlReading, GpsReading
from iauv.vehicles.stub.config import SensorsConfig

SENSOR_NAMES = ("dvl", "ahrs", "depth", "gps")
_BUFFER = 10_000          # readings kept per sensor when nobody reads them (oldest dropped)


class _Schedule:
    """Sample times ``n / rate_hz`` for n = 1, 2, ...; due at the first step at or after each."""

    __slots__ = ("period_s", "n", "next_s")

    def __init__(self, rate_hz: float) -> None:
        self.period_s = 1.0 / rate_hz
        self.n = 1
        self.next_s = self.period_s

    def due(self, t_s: float) -> bool:
        if t_s < self.next_s - 1e-9:
            return False
        # One sample per step even if the step is longer than the period; skip the missed slots.
        self.n = max(self.n + 1, int(math.floor(t_s / self.period_s + 1e-9)) + 1)
        self.next_s = self.n * self.period_s
        return True


class _Normals:
    """Standard normal draws of one sensor's stream, drawn ahead in blocks: the same numbers in the same
    order as one draw per reading (numpy's Generator fills an array one value after another), at a
    fraction of the cost of a call per reading."""

    __slots__ = ("_rng", "_block", "_values", "_next")

    def __init__(self, rng: np.random.Generator, block: int = 600) -> None:
        self._rng = rng
        self._block = block
        self._values: list[float] = []
        self._next = 0

    def take(self, n: int) -> list[float]:
        i = self._next
        if i + n > len(self._values):
            self._values = self._values[i:] + self._rng.standard_normal(self._block).tolist()
            i = 0
        self._next = i + n
        return self._values[i:i + n]


class NavigationSensors:
    """DVL, AHRS, depth and GPS of the stub vehicle. Call :meth:`sample` after every physics step."""

    def __init__(self, cfg: SensorsConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        streams = rng.spawn(len(SENSOR_NAMES))
        self._rng = dict(zip(SENSOR_NAMES, streams, strict=True))
        self._noise = {name: _Normals(stream) for name, stream in self._rng.items()}
        self._schedule = {
            "dvl": _Schedule(cfg.dvl.rate_hz),
            "ahrs": _Schedule(cfg.ahrs.rate_hz),
            "depth": _Schedule(cfg.depth.rate_hz),
            "gps": _Schedule(cfg.gps.rate_hz),
        }
        self._schedule_list = [self._schedule[name] for name in SENSOR_NAMES]
        self._buffers: dict[str, deque] = {name: deque(maxlen=_BUFFER) for name in SENSOR_NAMES}
        self._next_any_s = min(s.next_s for s in self._schedule.values())
        self.taken = 0            # readings taken so far (a reader compares it to see if any are new)

    def sample(self, t_s: float, eta: Sequence[float], nu: Sequence[float], *, depth_offset_m: float = 0.0,
               dropped: Collection[str] = ()) -> None:
        """Take the readings due at ``t_s`` from the true pose ``eta`` and twist ``nu``. Sensors named in
        ``dropped`` take no reading (their samples are lost, not delayed)."""
        if t_s < self._next_any_s - 1e-9:
            return
        cfg = self.cfg
        dvl, ahrs, depth, gps = self._schedule_list        # in SENSOR_NAMES order
        # Noise comes from the sensor's own stream (drawn ahead in blocks) and is applied on plain floats.
        if dvl.due(t_s) and "dvl" not in dropped:
            std = cfg.dvl.velocity_std_mps
            n0, n1, n2 = self._noise["dvl"].take(3)
            self.taken += 1
            self._buffers["dvl"].append(DvlReading(
                t_s=t_s, velocity_mps=np.array([nu[0] + n0 * std, nu[1] + n1 * std, nu[2] + n2 * std]),
                std_mps=std))
        if ahrs.due(t_s) and "ahrs" not in dropped:
            a = cfg.ahrs
            n0, n1, n2, n3, n4, n5 = self._noise["ahrs"].take(6)
            std_rp, std_w = a.roll_pitch_std_rad, a.angular_velocity_std_radps
            yaw = float(eta[5]) + n2 * a.yaw_std_rad
            yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
            self.taken += 1
            self._buffers["ahrs"].append(AhrsReading(
                t_s=t_s,
                rpy_rad=np.array([eta[3] + n0 * std_rp, eta[4] + n1 * std_rp, yaw]),
                angular_velocity_radps=np.array([nu[3] + n3 * std_w, nu[4] + n4 * std_w, nu[5] + n5 * std_w]),
                std_rad=a.yaw_std_rad))
        if depth.due(t_s) and "depth" not in dropped:
            d = float(eta[2]) + depth_offset_m + self._noise["depth"].take(1)[0] * cfg.depth.std_m
            self.taken += 1
            self._buffers["depth"].append(DepthReading(t_s=t_s, depth_m=d, std_m=cfg.depth.std_m))
        if gps.due(t_s) and "gps" not in dropped and float(eta[2]) <= cfg.gps.max_depth_m:
            std = cfg.gps.std_m
            n0, n1 = self._noise["gps"].take(2)
            self.taken += 1
            self._buffers["gps"].append(GpsReading(
                t_s=t_s, north_east_m=np.array([eta[0] + n0 * std, eta[1] + n1 * std]), std_m=std))
        self._next_any_s = min(dvl.next_s, ahrs.next_s, depth.next_s, gps.next_s)

    def _drain(self, name: str) -> list:
        buf = self._buffers[name]
        if not buf:                 # the usual case between two samples
            return []
        out = list(buf)
        buf.clear()
        return out

    def read_dvl(self) -> list[DvlReading]:
        return self._drain("dvl")

    def read_ahrs(self) -> list[AhrsReading]:
        return self._drain("ahrs")

    def read_depth(self) -> list[DepthReading]:
        return self._drain("depth")

    def read_gps(self) -> list[GpsReading]:
        return self._drain("gps")
