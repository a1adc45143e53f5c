"""The run's record: structured failures, phases and dockings, written by the behaviours (and the runner)
as the run goes; the runner turns it into the summary (:mod:`iauv.executive.report`).

Every failure is data, not a log line: the node that failed, an UPPER_SNAKE_CASE reason code a mission can
branch on (``PANEL_LOST``, ``TIMEOUT``, ``NOT_SEATED``, ``DEPTH_LIMIT``...), a human message and the time.
Phases are the nodes marked ``phase:`` in the mission, with their status and start/end times; ``dockings``
is filled by the docking behaviours (one entry per docking attempt sequence, with the homing error);
``arm_waypoints`` by the arm behaviours (every waypoint reached: the waypoint and the estimated tool
point; on a simulation an observer adds the true error).

The JSON summary printed by ``iauv run --json``::

    {"status": "SUCCESS", "seed": 1, "sim_time_s": 98.4, "wall_time_s": 2.1, "ticks": 984,
     "phases": [{"name": "Docking", "status": "SUCCESS", "start_s": 0.0, "end_s": 98.4}],
     "dockings": [{"start_s": 0.0, "end_s": 98.4, "status": "SUCCESS", "attempts": 1,
                   "homing_error": {"x_m": 0.01, "y_m": -0.02, "z_m": 0.0, "yaw_rad": 0.003}}],
     "failures": [], "world": {...}}
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from iauv.limits import MAX_REPORTED_FAILURES


@dataclass(frozen=True)
class Failure:
    node: str
    reason: str
    message: str
    t_s: float


@dataclass
class Phase:
    name: str
    status: str          # "RUNNING", "SUCCESS", "FAILURE" or "HALTED"
    start_s: float
    end_s: float | None = None


@dataclass
class HomingError:
    """Vehicle pose error at the end of homing, in the docking waypoint's frame (x into the panel)."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float


@dataclass
class Docking:
    start_s: float
    end_s: float | None = None
    status: str = "RUNNING"
    attempts: int = 1
    homing_error: HomingError | None = None


@dataclass
class ArmWaypoint:
    """A waypoint an arm behaviour reached: the waypoint (arm base frame, and the camera frame where its
    object was seen), the estimated tool point (arm base, m) and, filled in by an observer of a
    simulation (``iauv.tools.observers.ArmWaypointObserver``, for analysis only), ``true_error_m``: the true
    tool point's distance to the waypoint, both in the camera frame, so that a camera calibration error
    common to the object and the tool cancels as it does in the manipulation."""

    node: str
    t_s: float
    target_base_m: list[float]
    target_camera_m: list[float]
    estimated_base_m: list[float]
    true_error_m: float | None = None
    servoing: bool = False
    contact: bool = False         # ended by a contact short of the waypoint (e.g. a stab in its seat)


@dataclass
class RunReport:
    """Collects what happened during one run; the runner turns it into the summary."""

    failures: list[Failure] = field(default_factory=list)
    phases: list[Phase] = field(default_factory=list)
    dockings: list[Docking] = field(default_factory=list)
    arm_waypoints: list[ArmWaypoint] = field(default_factory=list)
    failures_dropped: int = 0     # failures beyond MAX_REPORTED_FAILURES, counted only

    def add_failure(self, *, node: str, reason: str, message: str, t_s: float,
                    keep: bool = False) -> Failure:
        """Record a failure; beyond :data:`iauv.limits.MAX_REPORTED_FAILURES` only counted, unless
        ``keep`` (the runner's own failures, which end the run)."""
        failure = Failure(node=node, reason=reason, message=" ".join(str(message).split()), t_s=float(t_s))
        if len(self.failures) < MAX_REPORTED_FAILURES or keep:
            self.failures.append(failure)
        else:
            self.failures_dropped += 1
        return failure

    @property
    def last_failure(self) -> Failure | None:
        return self.failures[-1] if self.failures else None

    def start_docking(self, t_s: float, attempts: int = 1) -> Docking:
        """Open a docking entry (a docking behaviour calls this when it starts)."""
        docking = Docking(start_s=float(t_s), attempts=int(attempts))
        self.dockings.append(docking)
        return docking

    def finish_docking(self, docking: Docking, *, t_s: float, status: str, attempts: int | None = None,
                       homing_error: HomingError | None = None) -> None:
        docking.end_s = float(t_s)
        docking.status = status
        if attempts is not None:
            docking.attempts = int(attempts)
        if homing_error is not None:
            docking.homing_error = homing_error

    def add_arm_waypoint(self, **entry: Any) -> ArmWaypoint:
        """Record a reached arm waypoint (the arm behaviours call this)."""
        waypoint = ArmWaypoint(**entry)
        self.arm_waypoints.append(waypoint)
        return waypoint

    def as_dict(self) -> dict[str, Any]:
        return {
            "phases": [asdict(p) for p in self.phases],
            "dockings": [asdict(d) for d in self.dockings],
            "failures": [asdict(f) for f in self.failures],
            "arm_waypoints": [asdict(w) for w in self.arm_waypoints],
            **({"failures_dropped": self.failures_dropped} if self.failures_dropped else {}),
        }
