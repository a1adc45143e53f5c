"""Merging motion requests per degree of freedom, in the style of cola2.

Several behaviours may send :class:`vehicles.hal.MotionRequest`s at once (the approach sends a pose on
``z`` and ``yaw`` and a twist on ``u``; a safety behaviour may take over ``z``). Each request names the
axes it drives through its disable-axis mask. :func:`merge_requests` turns the active requests into one
:class:`DofCommand` per DoF, following these rules:

1. **Expiry.** A request with ``now_s - stamp_s > expiry_s`` is dropped (``MotionRequest.active``). A request
   that is not renewed therefore stops acting, and with no request left the vehicle gets zero thrust.
2. **Priority, per DoF.** For each DoF, only the requests of the highest priority that drive that DoF are
   used; requests of lower priority fill only the axes that every higher-priority request leaves free.
3. **Equal priority, same kind.** Twist values add, wrench values add. Two poses on the same axis are a
   conflict unless they agree (within ``pose_tolerance``, angles compared wrapped): a conflict raises
   :class:`RequestConflictError`. Two behaviours holding the same axis at different places is a mistake in
   the mission, and the controller cannot pick one safely, so it is reported loudly rather than averaged.
4. **Equal priority, different kinds.** The outermost loop requested decides the DoF's mode,
   pose > twist > wrench, and the other kinds become feed-forward terms of the cascade on that DoF: a twist
   is added to the pose loop's velocity setpoint, a wrench to the velocity loop's output. So a pose request
   drives the whole cascade (pose -> twist -> wrench), a twist request starts at the velocity loop, a wrench
   request is applied directly, and nothing a behaviour asks for at the winning priority is silently lost.

The paper's manoeuvres never put two kinds on one DoF: the approach is pose on ``z, yaw`` with twist on
``u``, homing is pose on ``x, y, z, yaw``, and the push is a wrench ``X = 35 N`` with twist ``w = 0, r = 0``
(Palomeras et al., IROS 2014, Sec. IV and Fig. 3). Each DoF is merged independently, as the cascade of
Fig. 3 treats each DoF independently.

>>> from iauv.vehicles.hal import MotionRequest, RequestKind, axes_mask
>>> push = MotionRequest(RequestKind.WRENCH, (35.0, 0, 0, 0, 0, 0), axes_mask("x"), "push")
>>> hold = MotionRequest(RequestKind.TWIST, (0, 0, 0.0, 0, 0, 0.0), axes_mask("z", "yaw"), "push")
>>> merged = merge_requests([push, hold], now_s=0.0)
>>> [m.value if m else None for m in merged.modes()]
['wrench', None, 'twist', None, None, 'twist']
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from iauv.controllers.config import load_gains
from iauv.geometry import wrap_angle
from iauv.vehicles.hal import DOF_NAMES, MotionRequest, Priority, RequestKind, axes_mask

ANGULAR_DOFS = (3, 4, 5)


class ControlMode(enum.Enum):
    """Which loop of the cascade a DoF's command enters."""

    POSE = "pose"
    TWIST = "twist"
    WRENCH = "wrench"


_MODE_OF_KIND = {RequestKind.POSE: ControlMode.POSE, RequestKind.TWIST: ControlMode.TWIST,
                 RequestKind.WRENCH: ControlMode.WRENCH}
_OUTERMOST_FIRST = (RequestKind.POSE, RequestKind.TWIST, RequestKind.WRENCH)


class RequestConflictError(ValueError):
    """Two requests of equal priority ask for different poses on the same DoF."""


@dataclass(frozen=True)
class DofCommand:
    """The merged command on one DoF.

    ``pose`` is the setpoint in POSE mode (None otherwise). ``twist`` and ``wrench`` are the sums of the
    twist and wrench values requested at the winning priority: the setpoint in TWIST / WRENCH mode, a
    feed-forward term in the modes further out (0.0 when none was requested).
    """

    mode: ControlMode
    priority: int
    pose: float | None
    twist: float
    wrench: float
    requesters: tuple[str, ...]


@dataclass(frozen=True)
class MergedCommand:
    """One entry per DoF ``[x, y, z, roll, pitch, yaw]``; None where no active request drives the DoF."""

    dofs: tuple[DofCommand | None, ...]

    def modes(self) -> list[ControlMode | None]:
        return [d.mode if d is not None else None for d in self.dofs]

    def idle(self) -> bool:
        return all(d is None for d in self.dofs)


def make_request(kind: RequestKind, values: Sequence[float], axes: Sequence[str], requester: str,
                 now_s: float, *, priority: int = Priority.NORMAL,
                 expiry_s: float | None = None) -> MotionRequest:
    """A request stamped ``now_s`` that drives only the named ``axes`` (of ``x y z roll pitch yaw``),
    expiring after ``expiry_s`` (default: ``request_expiry_s`` of ``controllers/gains.yaml``, ~3 control
    periods as in cola2).

    >>> r = make_request(RequestKind.TWIST, (0.3, 0, 0, 0, 0, 0), ["x"], "approach", now_s=12.0)
    >>> r.disable_axis, r.expiry_s
    ((False, True, True, True, True, True), 0.3)
    """
    if expiry_s is None:
        expiry_s = load_gains().request_expiry_s
    return MotionRequest(kind, tuple(float(v) for v in values), axes_mask(*axes), requester,
                         priority=priority, stamp_s=float(now_s), expiry_s=float(expiry_s))


def _pose_difference(dof: int, a: float, b: float) -> float:
    return abs(float(wrap_angle(a - b))) if dof in ANGULAR_DOFS else abs(a - b)


def check_request(req: MotionRequest) -> None:
    """Reject a malformed request: wrong lengths, or a non-finite value on an axis it drives."""
    if len(req.values) != 6 or len(req.disable_axis) != 6:
        raise ValueError(f"request from '{req.requester}': values and disable_axis need 6 entries")
    try:
        if math.isfinite(sum(req.values)):
            return  # every value finite: the usual case, checked once per request at a tick's rate
    except TypeError:
        pass        # something not a number; the loop below says where, if on a driven axis
    for i, (v, off) in enumerate(zip(req.values, req.disable_axis, strict=True)):
        if not off and not math.isfinite(v):
            raise ValueError(f"request from '{req.requester}': {req.kind.value} value on "
                             f"'{DOF_NAMES[i]}' is not finite ({v})")


def find_conflicts(requests: Iterable[MotionRequest], *, pose_tolerance: float = 1e-6) -> list[str]:
    """Describe every pair of equal-priority pose requests that disagree on a shared DoF.

    Pairwise, whatever higher-priority requests do on that DoF: a conflict is a mistake in the mission even
    while it is masked.
    """
    poses = [r for r in requests if r.kind is RequestKind.POSE]
    problems = []
    for i, a in enumerate(poses):
        for b in poses[i + 1:]:
            if a.priority != b.priority:
                continue
            for dof in range(6):
                if a.disable_axis[dof] or b.disable_axis[dof]:
                    continue
                if _pose_difference(dof, a.values[dof], b.values[dof]) > pose_tolerance:
                    problems.append(
                        f"conflicting pose requests on '{DOF_NAMES[dof]}' at priority {a.priority}: "
                        f"'{a.requester}' wants {a.values[dof]:g}, '{b.requester}' wants {b.values[dof]:g}")
    return problems


def merge_requests(requests: Sequence[MotionRequest], now_s: float, *,
                   pose_tolerance: float = 1e-6) -> MergedCommand:
    """Merge the requests active at ``now_s`` per DoF (rules in the module docstring).

    Raises :class:`RequestConflictError` on conflicting equal-priority poses and ``ValueError`` on a
    malformed request.
    """
    active = [r for r in requests if r.active(now_s)]
    for r in active:
        check_request(r)
    conflicts = find_conflicts(active, pose_tolerance=pose_tolerance)
    if conflicts:
        raise RequestConflictError("; ".join(conflicts))
    # Deterministic order; the sums are exactly rounded (fsum), so they do not depend on it either.
    active.sort(key=lambda r: (-int(r.priority), r.requester, r.kind.value))

    dofs: list[DofCommand | None] = []
    for dof in range(6):
        on_axis = [r for r in active if not r.disable_axis[dof]]
        if not on_axis:
            dofs.append(None)
            continue
        top = max(int(r.priority) for r in on_axis)
        level = [r for r in on_axis if int(r.priority) == top]
        kinds = {r.kind for r in level}
        kind = next(k for k in _OUTERMOST_FIRST if k in kinds)
        poses = [r.values[dof] for r in level if r.kind is RequestKind.POSE]
        dofs.append(DofCommand(
            mode=_MODE_OF_KIND[kind],
            priority=top,
            pose=float(poses[0]) if poses else None,
            twist=math.fsum(r.values[dof] for r in level if r.kind is RequestKind.TWIST),
            wrench=math.fsum(r.values[dof] for r in level if r.kind is RequestKind.WRENCH),
            requesters=tuple(dict.fromkeys(r.requester for r in level)),
        ))
    return MergedCommand(tuple(dofs))
