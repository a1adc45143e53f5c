"""Merging of motion requests per DoF (controllers/merge.py): priority, free axes, equal-priority
addition, pose conflicts, expiry, and the mode each DoF ends up in."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iauv.controllers.merge import ControlMode, RequestConflictError, find_conflicts, merge_requests
from iauv.vehicles.hal import MotionRequest, Priority, RequestKind, axes_mask

X, Y, Z, ROLL, PITCH, YAW = range(6)


def req(kind: RequestKind, values, axes, requester="b", priority=Priority.NORMAL, stamp_s=0.0,
        expiry_s=0.3) -> MotionRequest:
    return MotionRequest(kind, tuple(float(v) for v in values), axes_mask(*axes), requester,
                         priority=priority, stamp_s=stamp_s, expiry_s=expiry_s)


def pose(values, axes, **kw):
    return req(RequestKind.POSE, values, axes, **kw)


def twist(values, axes, **kw):
    return req(RequestKind.TWIST, values, axes, **kw)


def wrench(values, axes, **kw):
    return req(RequestKind.WRENCH, values, axes, **kw)


def test_no_requests_leave_every_dof_idle():
    merged = merge_requests([], now_s=0.0)
    assert merged.idle()
    assert merged.modes() == [None] * 6


def test_higher_priority_takes_the_dof_and_lower_priority_fills_only_free_axes():
    normal = pose((1, 2, 3, 0, 0, 0.5), ("x", "y", "z", "yaw"), requester="homing")
    safety = twist((0, 0, -0.3, 0, 0, 0), ("z",), requester="ascend", priority=Priority.SAFETY)
    merged = merge_requests([normal, safety], now_s=0.0)
    assert merged.dofs[Z].mode is ControlMode.TWIST
    assert merged.dofs[Z].twist == pytest.approx(-0.3)
    assert merged.dofs[Z].requesters == ("ascend",)
    for dof, goal in ((X, 1.0), (Y, 2.0), (YAW, 0.5)):
        assert merged.dofs[dof].mode is ControlMode.POSE
        assert merged.dofs[dof].pose == pytest.approx(goal)
        assert merged.dofs[dof].priority == Priority.NORMAL


def test_lower_priority_values_are_ignored_on_a_taken_axis_even_for_the_same_kind():
    low = twist((0.4, 0, 0, 0, 0, 0), ("x",), requester="low", priority=Priority.TELEOP_LOW)
    high = twist((0.1, 0, 0, 0, 0, 0), ("x",), requester="high", priority=Priority.TELEOP)
    merged = merge_requests([low, high], now_s=0.0)
    assert merged.dofs[X].twist == pytest.approx(0.1)
    assert merged.dofs[X].requesters == ("high",)


def test_equal_priority_twists_add_on_shared_axes():
    a = twist((0.2, 0, 0.1, 0, 0, 0), ("x", "z"), requester="a")
    b = twist((0.1, 0.05, 0, 0, 0, 0), ("x", "y"), requester="b")
    merged = merge_requests([a, b], now_s=0.0)
    assert merged.dofs[X].twist == pytest.approx(0.3)
    assert merged.dofs[Y].twist == pytest.approx(0.05)
    assert merged.dofs[Z].twist == pytest.approx(0.1)
    assert set(merged.dofs[X].requesters) == {"a", "b"}


def test_equal_priority_wrenches_add_on_shared_axes():
    a = wrench((35, 0, 0, 0, 0, 2), ("x", "yaw"), requester="push")
    b = wrench((-5, 0, 0, 0, 0, 1), ("x", "yaw"), requester="trim")
    merged = merge_requests([a, b], now_s=0.0)
    assert merged.dofs[X].wrench == pytest.approx(30.0)
    assert merged.dofs[YAW].wrench == pytest.approx(3.0)
    assert merged.dofs[X].mode is ControlMode.WRENCH


def test_conflicting_equal_priority_poses_on_one_axis_raise():
    a = pose((1, 0, 3, 0, 0, 0), ("x", "z"), requester="a")
    b = pose((0, 0, 4, 0, 0, 0), ("z",), requester="b")
    with pytest.raises(RequestConflictError, match="'z'.*'a'.*'b'"):
        merge_requests([a, b], now_s=0.0)


def test_agreeing_equal_priority_poses_are_not_a_conflict():
    a = pose((1, 0, 3, 0, 0, 0), ("x", "z"), requester="a")
    b = pose((0, 0, 3, 0, 0, 0), ("z",), requester="b")
    merged = merge_requests([a, b], now_s=0.0)
    assert merged.dofs[Z].pose == pytest.approx(3.0)


def test_yaw_poses_are_compared_wrapped_so_pi_and_minus_pi_agree():
    a = pose((0, 0, 0, 0, 0, math.pi), ("yaw",), requester="a")
    b = pose((0, 0, 0, 0, 0, -math.pi), ("yaw",), requester="b")
    assert find_conflicts([a, b]) == []
    c = pose((0, 0, 0, 0, 0, math.pi - 0.1), ("yaw",), requester="c")
    assert len(find_conflicts([a, c])) == 1


def test_poses_on_one_axis_at_different_priorities_are_not_a_conflict():
    a = pose((0, 0, 3, 0, 0, 0), ("z",), requester="a")
    b = pose((0, 0, 0.5, 0, 0, 0), ("z",), requester="surface", priority=Priority.SAFETY_HIGH)
    merged = merge_requests([a, b], now_s=0.0)
    assert merged.dofs[Z].pose == pytest.approx(0.5)


def test_expired_requests_are_dropped_and_one_just_at_its_expiry_still_counts():
    r = twist((0.3, 0, 0, 0, 0, 0), ("x",), stamp_s=10.0, expiry_s=0.25)
    assert merge_requests([r], now_s=10.25).dofs[X] is not None
    assert merge_requests([r], now_s=10.26).idle()


def test_an_expired_conflicting_pose_is_not_a_conflict_any_more():
    old = pose((0, 0, 3, 0, 0, 0), ("z",), requester="old", stamp_s=0.0)
    new = pose((0, 0, 4, 0, 0, 0), ("z",), requester="new", stamp_s=1.0)
    merged = merge_requests([old, new], now_s=1.0)
    assert merged.dofs[Z].pose == pytest.approx(4.0)


def test_paper_push_is_a_surge_wrench_with_heave_and_yaw_rate_held_by_the_velocity_loop():
    # Sec. IV: X = 35 N on the wrench controller while w = 0 and yaw rate = 0 on the velocity controller.
    push = wrench((35, 0, 0, 0, 0, 0), ("x",), requester="push")
    hold = twist((0, 0, 0, 0, 0, 0), ("z", "yaw"), requester="push")
    merged = merge_requests([push, hold], now_s=0.0)
    assert merged.modes() == [ControlMode.WRENCH, None, ControlMode.TWIST, None, None, ControlMode.TWIST]
    assert merged.dofs[X].wrench == pytest.approx(35.0)


def test_paper_approach_holds_depth_and_heading_by_pose_with_surge_by_velocity():
    holdp = pose((0, 0, 4.5, 0, 0, 0.7), ("z", "yaw"), requester="approach")
    surge = twist((0.4, 0, 0, 0, 0, 0), ("x",), requester="approach")
    merged = merge_requests([holdp, surge], now_s=0.0)
    assert merged.modes() == [ControlMode.TWIST, None, ControlMode.POSE, None, None, ControlMode.POSE]


def test_mixed_kinds_at_equal_priority_give_the_outer_loop_and_keep_the_rest_as_feed_forward():
    p = pose((0, 0, 3, 0, 0, 0), ("z",), requester="a")
    t = twist((0, 0, 0.05, 0, 0, 0), ("z",), requester="b")
    w = wrench((0, 0, -4, 0, 0, 0), ("z",), requester="c")
    merged = merge_requests([w, t, p], now_s=0.0)
    dof = merged.dofs[Z]
    assert dof.mode is ControlMode.POSE
    assert (dof.pose, dof.twist, dof.wrench) == pytest.approx((3.0, 0.05, -4.0))
    merged = merge_requests([w, t], now_s=0.0)
    assert merged.dofs[Z].mode is ControlMode.TWIST
    assert merged.dofs[Z].wrench == pytest.approx(-4.0)


def test_a_higher_priority_wrench_beats_a_lower_priority_pose():
    p = pose((0, 0, 3, 0, 0, 0), ("z",), requester="a")
    w = wrench((0, 0, -50, 0, 0, 0), ("z",), requester="ascend", priority=Priority.SAFETY)
    dof = merge_requests([p, w], now_s=0.0).dofs[Z]
    assert dof.mode is ControlMode.WRENCH
    assert dof.pose is None and dof.wrench == pytest.approx(-50.0)


def test_a_non_finite_value_on_a_driven_axis_is_rejected_but_is_ignored_on_a_disabled_axis():
    bad = twist((math.nan, 0, 0, 0, 0, 0), ("x",))
    with pytest.raises(ValueError, match="not finite"):
        merge_requests([bad], now_s=0.0)
    fine = twist((0.2, math.nan, 0, 0, 0, 0), ("x",))
    assert merge_requests([fine], now_s=0.0).dofs[X].twist == pytest.approx(0.2)


_kinds = st.sampled_from([RequestKind.TWIST, RequestKind.WRENCH])
_request = st.builds(
    lambda kind, vals, mask, who, prio: MotionRequest(kind, tuple(vals), tuple(mask), who, priority=prio),
    _kinds,
    st.lists(st.floats(-100, 100), min_size=6, max_size=6),
    st.lists(st.booleans(), min_size=6, max_size=6),
    st.sampled_from(["a", "b", "c", "d"]),
    st.sampled_from([Priority.NORMAL, Priority.SAFETY, Priority.TELEOP]),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(_request, max_size=6), st.randoms(use_true_random=False))
def test_merging_does_not_depend_on_the_order_requests_arrived_in(requests, rnd):
    shuffled = list(requests)
    rnd.shuffle(shuffled)
    a = merge_requests(requests, now_s=0.0)
    b = merge_requests(shuffled, now_s=0.0)
    assert a.modes() == b.modes()
    for da, db in zip(a.dofs, b.dofs, strict=True):
        if da is not None:
            assert (da.priority, da.twist, da.wrench) == (db.priority, db.twist, db.wrench)


def test_make_request_stamps_now_and_takes_the_configured_expiry():
    from iauv.controllers.config import load_gains
    from iauv.controllers.merge import make_request

    r = make_request(RequestKind.POSE, (1, 2, 3, 0, 0, 0.5), ["z", "yaw"], "approach", now_s=7.5,
                     priority=Priority.SAFETY)
    assert r.stamp_s == 7.5 and r.expiry_s == load_gains().request_expiry_s
    assert r.disable_axis == (True, True, False, True, True, False)
    assert r.priority == Priority.SAFETY
    assert merge_requests([r], now_s=7.5 + r.expiry_s + 0.01).idle()
