"""Lost and found in the control loop (issue 10): the observer says when a part is gone, and
the loop waits for it instead of pushing blind.

Two objects on the simulated table, tracked by the control loop's observer
(:class:`artreg.control.observer.SegmentTracker`) frame by frame; one is knocked out of view
and put back. Truth is the simulator's object poses.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from artreg import se3
from artreg.control.loop import LOST_PATIENCE, run_to_goal
from artreg.interaction.actions import PartBox
from support.robot import stub_robot
from support.scenes import pose as _rotvec_pose
from support.tabletop import cuboid_and_cube
from support.tabletop import translation as _pose

#: Issue 10: flagged lost within 3 frames, found again within 5 of being back in view.
LOST_WITHIN, FOUND_WITHIN = 3, 5


@pytest.fixture(scope="module")
def scene():
    pytest.importorskip("pybullet")
    pytest.importorskip("open3d")
    from artreg.control.observer import SegmentTracker

    with cuboid_and_cube() as (world, a, b):
        obs = SegmentTracker(world.robot(), parts=2)
        obs.start()
        yield world, obs, [a, b]


def _object_order(obs: Any, objects: list[Any]) -> list[int]:
    """Per tracked part, the index of the object whose base is nearest its start pose."""
    return [
        int(
            np.argmin(
                [np.linalg.norm(o.base_pose()[:2, 3] - t.world_T_part[:2, 3]) for o in objects]
            )
        )
        for t in obs.trackers
    ]


def test_a_part_out_of_view_is_lost_held_and_found_again(scene) -> None:
    world, obs, objects = scene
    order = _object_order(obs, objects)
    assert sorted(order) == [0, 1]
    # object_T_part, to score a track against the object's true pose.
    o_T_p = [
        se3.inverse(objects[order[k]].base_pose()) @ t.world_T_part
        for k, t in enumerate(obs.trackers)
    ]

    def errors(poses: list[np.ndarray]) -> list[float]:
        return [
            float(np.linalg.norm((objects[order[k]].base_pose() @ o_T_p[k])[:2, 3] - P[:2, 3]))
            for k, P in enumerate(poses)
        ]

    for _ in range(2):
        poses = obs.track()
        assert obs.lost == [False, False]
    assert max(errors(poses)) < 0.01

    gone = order.index(0)  # the tracked part that is the cuboid
    other = 1 - gone
    spot = objects[0].base_pose()
    held = poses[gone].copy()
    objects[0].set_pose(spot @ _pose(1.5, 0.0, 0.0))  # knocked out of view
    for _ in range(LOST_WITHIN):
        poses = obs.track()
        if obs.lost[gone]:
            break
    assert obs.lost[gone], f"not flagged lost within {LOST_WITHIN} frames"
    for _ in range(2):  # stays lost while away, held where it was last seen
        poses = obs.track()
        assert obs.lost == [gone == 0, gone == 1]
        np.testing.assert_allclose(poses[gone], held, atol=1e-9)
        assert errors(poses)[other] < 0.01  # the cube is unaffected

    # Put back 6 cm from where it was (beyond the per-frame search around the held pose).
    objects[0].set_pose(_pose(0.0, -0.06, 0.0) @ spot)
    world.settle(0.2)
    # Re-acquired: the flag cleared and the track on the object again (within 1 cm).
    for _ in range(FOUND_WITHIN):
        poses = obs.track()
        if not obs.lost[gone] and errors(poses)[gone] < 0.01:
            break
    assert not obs.lost[gone], f"not found again within {FOUND_WITHIN} frames"
    assert errors(poses)[gone] < 0.01, f"not back on the object within {FOUND_WITHIN} frames"
    assert obs.lost == [False, False] and errors(poses)[other] < 0.01


class _Observer:
    """A part at the identity pose, reported lost on its first `lost_frames` frames."""

    def __init__(self, lost_frames: int) -> None:
        self.calls, self.lost_frames = 0, lost_frames

    def track(self, motions: Any = ()) -> list[np.ndarray]:
        self.calls += 1
        return [np.eye(4)]

    @property
    def lost(self) -> list[bool]:
        return [1 <= self.calls <= self.lost_frames]


def _box() -> PartBox:
    return PartBox(_pose(0.05, 0.0, 0.025), np.array([0.06, 0.06, 0.05]), 0.05)


def test_the_loop_waits_at_rest_for_a_lost_part_and_goes_on_when_it_is_found() -> None:
    # Lost on the first three frames, then found at its goal: the loop waits (no action),
    # then sees the goal reached.
    obs = _Observer(lost_frames=3)
    res = run_to_goal(obs, [_box()], np.eye(4)[None], stub_robot(), max_steps=5)
    assert res.halted is None and res.waited == 3 and res.reached and not res.steps
    assert obs.calls == 1 + 3  # the first frame, then three at rest


def test_the_loop_stops_when_a_part_stays_lost() -> None:
    goal = np.eye(4)[None].copy()
    goal[0, 0, 3] = 0.05  # 5 cm off: a push would be planned, were the part not lost
    obs = _Observer(lost_frames=100)
    res = run_to_goal(obs, [_box()], goal, stub_robot(), max_steps=10)
    assert res.halted == "lost" and not res.reached and not res.steps
    assert res.waited == LOST_PATIENCE


def test_reregister_puts_drifted_tracks_back_on_the_parts() -> None:
    # Both objects moved (5 cm, 3 cm and a 20 deg turn) with no frame tracked: the tracks
    # stay where they were; reregister() must put each back on its own object, scored
    # against the simulator's poses (the check the loop makes before it stops on a pair).
    pytest.importorskip("pybullet")
    pytest.importorskip("open3d")
    from artreg.control.observer import SegmentTracker

    with cuboid_and_cube() as (world, a, b):
        objects = [a, b]
        obs = SegmentTracker(world.robot(), parts=2)
        obs.start()
        order = _object_order(obs, objects)
        assert sorted(order) == [0, 1]
        o_T_p = [
            se3.inverse(objects[order[k]].base_pose()) @ t.world_T_part
            for k, t in enumerate(obs.trackers)
        ]
        a.set_pose(
            _pose(0.05, 0.05, 0.0)
            @ a.base_pose()
            @ _rotvec_pose([0.0, 0.0, np.radians(20.0)], [0.0, 0.0, 0.0])
        )
        b.set_pose(_pose(0.0, -0.03, 0.0) @ b.base_pose())
        world.settle()
        before = [t.world_T_part.copy() for t in obs.trackers]
        poses = obs.reregister()
        assert poses is not None
        for k, P in enumerate(poses):
            truth = objects[order[k]].base_pose() @ o_T_p[k]
            assert np.linalg.norm(P[:2, 3] - truth[:2, 3]) < 0.005
            assert np.linalg.norm(before[k][:2, 3] - truth[:2, 3]) > 0.025  # it had drifted
            np.testing.assert_allclose(obs.trackers[k].world_T_part, P)
        assert obs.lost == [False, False]
