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

Imperfections (``sensors.yaml``; :meth:`SensorsConfig.ideal` switches them off):

- **DVL**: a per-run offset and scale-factor error on each axis, and bottom-lock losses, a two-state process
  (lost with rate ``dropout_rate_hz`` while locked, back after an exponential time of mean ``dropout_mean_s``)
  during which no reading is given.
- **AHRS**: a per-run heading offset and a heading random walk (the slow drift of the heading unit).
- **Depth**: a per-run zero offset.
- **Latency**: a reading stamped ``t`` measures the state at ``t - latency_s`` (rounded to physics steps), as
  when a driver stamps messages on arrival.

The per-run draws and both random processes come from one extra stream spawned after the four noise streams,
so the white noise of each sensor is the same whether the imperfections are on or off.

Simplifications: no outliers; roll and pitch have white noise only; a sample is taken at the first physics
step at or after its scheduled time (with the stub's 0.05 s step every rate of ``sensors.yaml`` falls on a
step; a 20 Hz AHRS on a 0.02 s step would alternate 0.04 s and 0.06 s intervals).

>>> import numpy as np
>>> from iauv.vehicles.stub.config import load_sensors_config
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

    def _draw(self, n: int) -> list[float]:
        return self._rng.standard_normal(n).tolist()

    def take(self, n: int) -> list[float]:
        i = self._next
        if i + n > len(self._values):
            self._values = self._values[i:] + self._draw(self._block)
            i = 0
        self._next = i + n
        return self._values[i:i + n]

    def one(self) -> float:
        """The next draw (``take(1)[0]`` without the list)."""
        i = self._next
        if i >= len(self._values):
            self._values = self._draw(self._block)
            i = 0
        self._next = i + 1
        return self._values[i]


class _Uniforms(_Normals):
    """Uniform draws in [0, 1) of a stream, drawn ahead in blocks as :class:`_Normals` (``random(n)`` gives
    the same numbers as n calls of ``random()``)."""

    __slots__ = ()

    def _draw(self, n: int) -> list[float]:
        return self._rng.random(n).tolist()


class NavigationSensors:
    """DVL, AHRS, depth and GPS of the stub vehicle. Call :meth:`sample` after every physics step."""

    def __init__(self, cfg: SensorsConfig, rng: np.random.Generator, *, dt_s: float = 0.05) -> None:
        self.cfg = cfg
        streams = rng.spawn(len(SENSOR_NAMES))
        self._rng = dict(zip(SENSOR_NAMES, streams, strict=True))
        self._noise = {name: _Normals(stream) for name, stream in self._rng.items()}
        # Imperfections: one further stream (the four above are unchanged by it), split in three.
        rng_draws, rng_lock, rng_drift = rng.spawn(1)[0].spawn(3)
        # Both are read one value at a time and by nothing else, so they are drawn ahead in blocks too.
        self._lock_draws = _Uniforms(rng_lock, block=64)
        self._drift_noise = _Normals(rng_drift)
        d = cfg.dvl
        self.dvl_bias_mps = rng_draws.normal(0.0, 1.0, 3) * d.bias_std_mps
        self.dvl_scale = 1.0 + rng_draws.normal(0.0, 1.0, 3) * d.scale_error_std
        self.heading_bias_rad = float(rng_draws.normal()) * cfg.ahrs.heading_bias_std_rad
        self.depth_offset_m = float(rng_draws.normal()) * cfg.depth.offset_std_m
        self.heading_drift_rad = 0.0
        self.bottom_lock = True
        self._drift_step = cfg.ahrs.heading_random_walk_rad_per_sqrt_s * math.sqrt(1.0 / cfg.ahrs.rate_hz)
        period = 1.0 / d.rate_hz
        self._p_lose = 1.0 - math.exp(-d.dropout_rate_hz * period)
        self._p_regain = 1.0 - math.exp(-period / d.dropout_mean_s) if d.dropout_mean_s > 0 else 1.0
        self._lag = {"dvl": round(d.latency_s / dt_s), "ahrs": round(cfg.ahrs.latency_s / dt_s),
                     "depth": round(cfg.depth.latency_s / dt_s)}
        self._history: deque = deque(maxlen=max(self._lag.values()) + 1)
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
        # The per-sensor pieces :meth:`sample` uses on every physics step, looked up once here.
        self._keep_history = self._history.maxlen > 1
        self._noise_list = [self._noise[name] for name in SENSOR_NAMES]
        self._buffer_list = [self._buffers[name] for name in SENSOR_NAMES]

    def sample(self, t_s: float, eta: Sequence[float], nu: Sequence[float], *, depth_offset_m: float = 0.0,
               dropped: Collection[str] = ()) -> None:
        """Take the readings due at ``t_s`` from the true pose ``eta`` and twist ``nu``. Sensors named in
        ``dropped`` take no reading (their samples are lost, not delayed)."""
        history = self._history
        if self._keep_history:
            history.append((eta, nu))
        if t_s < self._next_any_s - 1e-9:
            return
        cfg = self.cfg
        # Called on every physics step: the per-sensor objects come from lists built once, in SENSOR_NAMES
        # order, and the noise is applied on plain floats (drawn ahead in blocks from each sensor's stream).
        # (Each ``t_s >= s.next_s - 1e-9`` below is the first test of ``s.due``, made inline: most steps
        # only the 20 Hz AHRS is due.)
        dvl, ahrs, depth, gps = self._schedule_list
        noise_dvl, noise_ahrs, noise_depth, noise_gps = self._noise_list
        buf_dvl, buf_ahrs, buf_depth, buf_gps = self._buffer_list
        if t_s >= dvl.next_s - 1e-9 and dvl.due(t_s):
            if self.bottom_lock:
                if self._p_lose > 0.0 and self._lock_draws.one() < self._p_lose:
                    self.bottom_lock = False
            elif self._lock_draws.one() < self._p_regain:
                self.bottom_lock = True
            if self.bottom_lock and "dvl" not in dropped:
                std = cfg.dvl.velocity_std_mps
                n0, n1, n2 = noise_dvl.take(3)
                v = self._delayed(history, "dvl", eta, nu)[1]
                k, b = self.dvl_scale, self.dvl_bias_mps
                self.taken += 1
                velocity = np.array([k[0] * v[0] + b[0] + n0 * std, k[1] * v[1] + b[1] + n1 * std,
                                     k[2] * v[2] + b[2] + n2 * std])
                buf_dvl.append(DvlReading(t_s=t_s, velocity_mps=velocity, std_mps=std))
        if ahrs.due(t_s):
            if self._drift_step > 0.0:
                self.heading_drift_rad += self._drift_step * self._drift_noise.one()
            if "ahrs" not in dropped:
                a = cfg.ahrs
                n0, n1, n2, n3, n4, n5 = noise_ahrs.take(6)
                std_rp, std_w = a.roll_pitch_std_rad, a.angular_velocity_std_radps
                e, w = self._delayed(history, "ahrs", eta, nu)
                yaw = float(e[5]) + self.heading_bias_rad + self.heading_drift_rad + n2 * a.yaw_std_rad
                yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
                self.taken += 1
                buf_ahrs.append(AhrsReading(
                    t_s=t_s,
                    rpy_rad=np.array([e[3] + n0 * std_rp, e[4] + n1 * std_rp, yaw]),
                    angular_velocity_radps=np.array([w[3] + n3 * std_w, w[4] + n4 * std_w,
                                                     w[5] + n5 * std_w]),
                    std_rad=a.yaw_std_rad))
        if t_s >= depth.next_s - 1e-9 and depth.due(t_s) and "depth" not in dropped:
            z = self._delayed(history, "depth", eta, nu)[0][2]
            noise = noise_depth.one() * cfg.depth.std_m
            d = float(z) + self.depth_offset_m + depth_offset_m + noise
            self.taken += 1
            buf_depth.append(DepthReading(t_s=t_s, depth_m=d, std_m=cfg.depth.std_m))
        if t_s >= gps.next_s - 1e-9 and gps.due(t_s) and "gps" not in dropped \
                and float(eta[2]) <= cfg.gps.max_depth_m:
            std = cfg.gps.std_m
            n0, n1 = noise_gps.take(2)
            self.taken += 1
            buf_gps.append(GpsReading(
                t_s=t_s, north_east_m=np.array([eta[0] + n0 * std, eta[1] + n1 * std]), std_m=std))
        self._next_any_s = min(dvl.next_s, ahrs.next_s, depth.next_s, gps.next_s)

    def _delayed(self, history: deque, name: str, eta: Sequence[float],
                 nu: Sequence[float]) -> tuple[Sequence[float], Sequence[float]]:
        """The true state ``latency_s`` before now (the oldest kept one early in a run)."""
        k = self._lag[name]
        if k == 0 or not history:
            return eta, nu
        return history[max(0, len(history) - 1 - k)]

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
