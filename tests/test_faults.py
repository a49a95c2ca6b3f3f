"""Faults in the simulated loop (issue 10): the pipeline keeps running, and says when it is wrong.

Two objects on the simulated table, the wrist camera's frames segmented with the arms masked
out and tracked by a MultiTracker with the tactile contacts, one frame at a time as the
control loop observes (``artreg.control``). Faults injected: dropped frames (predict only), a
tactile pad going silent, a segmentation merging both parts into one segment, the tactile arm
occluding an object, and an object knocked far away and brought back. Throughout, nothing
raises; the affected track is flagged lost within 3 frames (``lost_after``) and re-acquired
within 5 frames of being back in view; the unaffected track stays within 1 cm of the
simulator's ground truth.

The control loop's own observer (:class:`artreg.control.observer.SegmentTracker`) is driven
through a dropped camera frame and a part leaving the view as ``run_to_goal`` calls it: a
frame that fails to arrive is taken as dropped, and the poses stay finite.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("pybullet")
pytest.importorskip("open3d")

from artreg import MultiTracker, Tracker, se3
from artreg.control.loop import _Guarded
from artreg.perception import segment
from artreg.robots import Robot
from artreg.sim import World
from support.tabletop import cuboid_and_cube
from support.tabletop import translation as _pose

LOST_WITHIN = 3
FOUND_WITHIN = 5


class Pipeline:
    """Capture, segment (arms masked out), one MultiTracker update with the tactile points.

    A dropped frame is a predict; a silent pad contributes no contact points; `merge` hands
    the tracker one segment holding every part's points.
    """

    def __init__(self, world: World, objects: list[Any]) -> None:
        self.world = world
        parts = segment(world.camera.capture(), self._arms())
        assert len(parts) == 2, "the test scene must segment into its two objects"
        # Part k is the object whose base is nearest its centroid.
        starts = [o.base_pose()[:3, 3] for o in objects]
        order = [int(np.argmin([np.linalg.norm(p.centroid - s) for p in parts])) for s in starts]
        assert sorted(order) == [0, 1]
        self.objects = objects
        self.trackers = [Tracker.from_segment(parts[i].points, support_height=0.0) for i in order]
        self.multi = MultiTracker(self.trackers)
        # object_T_part, to score a track against the object's true pose.
        self.object_T_part = [
            se3.inverse(o.base_pose()) @ t.world_T_part
            for o, t in zip(objects, self.trackers, strict=True)
        ]
        self.silent: set[int] = set()

    def _arms(self) -> list[Any]:
        return [a.state() for a in self.world.arms.values()]

    def frame(self, drop: bool = False, merge: bool = False) -> list[bool]:
        """One frame; each track's lost flag after it."""
        if drop:
            for t in self.trackers:
                t.predict()
            return [t.lost for t in self.trackers]
        parts = segment(self.world.camera.capture(), self._arms())
        segs = [p.points for p in parts]
        if merge and segs:
            segs = [np.concatenate(segs)]
        pads = [p for i, p in enumerate(self.world.tactile) if i not in self.silent]
        touch = [p.read().contact_points() for p in pads]
        touch_pts = np.concatenate(touch) if touch else np.zeros((0, 3))
        if not segs and not len(touch_pts):
            for t in self.trackers:
                t.predict()
        else:
            self.multi.update(segs, touch_pts if len(touch_pts) else None)
        return [t.lost for t in self.trackers]

    def errors(self) -> list[float]:
        """Distance of each tracked part origin from where the object's true pose puts it (m)."""
        return [
            float(np.linalg.norm((o.base_pose() @ oTp)[:3, 3] - t.world_T_part[:3, 3]))
            for o, oTp, t in zip(self.objects, self.object_T_part, self.trackers, strict=True)
        ]


@pytest.fixture(scope="module")
def scene():
    with cuboid_and_cube() as world_and_objects:
        yield world_and_objects


def _frames_until(pipe: Pipeline, part: int, lost: bool, limit: int) -> int:
    """Frames (1-based) until track `part` has the given lost flag; limit + 1 if never."""
    for k in range(1, limit + 1):
        if pipe.frame()[part] == lost:
            return k
    return limit + 1


def test_the_pipeline_survives_every_fault_and_flags_the_affected_track(scene) -> None:
    world, a, b = scene
    pipe = Pipeline(world, [a, b])
    for _ in range(3):
        assert pipe.frame() == [False, False]
    assert max(pipe.errors()) < 0.01

    # Dropped frames: predictions only; a missing frame is no evidence of a lost part.
    for _ in range(3):
        assert pipe.frame(drop=True) == [False, False]
    for _ in range(2):
        assert pipe.frame() == [False, False]
    assert max(pipe.errors()) < 0.01

    # A pad goes silent: the frames go on with the camera alone.
    pipe.silent = set(range(len(world.tactile)))
    for _ in range(3):
        assert pipe.frame() == [False, False]
    pipe.silent = set()
    assert max(pipe.errors()) < 0.01

    # One segment holding both parts: the point-level assignment splits it.
    for _ in range(3):
        assert pipe.frame(merge=True) == [False, False]
    assert max(pipe.errors()) < 0.01

    # The tactile arm between the camera and the cube (object b) hides all of it (and two
    # thirds of the cuboid: its track goes on from what is left).
    arm = world.arms["tactile"]
    home = arm.ee_pose()
    seen, truth = world.camera.capture_with_truth()
    in_view = int(np.sum(truth.object_ids == b.body_id))
    over = home.copy()
    over[:3, 3] = seen.world_T_camera[:3, 3] + 0.5 * (
        a.base_pose()[:3, 3] - seen.world_T_camera[:3, 3]
    )
    over[1, 3] += 0.02
    arm.teleport(over)
    hidden, truth = world.camera.capture_with_truth()
    left = int(np.sum(truth.object_ids == b.body_id))
    assert left == 0, f"the arm must hide the cube ({left} of {in_view} pixels left)"
    assert len(segment(hidden, pipe._arms())) == 1
    assert _frames_until(pipe, 1, True, LOST_WITHIN) <= LOST_WITHIN
    assert not pipe.trackers[0].lost and pipe.errors()[0] < 0.01
    arm.teleport(home)
    assert _frames_until(pipe, 1, False, FOUND_WITHIN) <= FOUND_WITHIN
    pipe.frame()
    assert max(pipe.errors()) < 0.01

    # The cuboid (object a) knocked 1.5 m away, out of view, then put back 5 mm off its spot.
    spot = a.base_pose()
    a.set_pose(spot @ _pose(1.5, 0.0, 0.0))
    assert _frames_until(pipe, 0, True, LOST_WITHIN) <= LOST_WITHIN
    for _ in range(2):
        assert pipe.frame()[0]  # stays lost while away, and
    assert not pipe.trackers[1].lost and pipe.errors()[1] < 0.01  # the cube is unaffected
    a.set_pose(_pose(0.005, 0.0, 0.0) @ spot)
    world.settle(0.2)
    assert _frames_until(pipe, 0, False, FOUND_WITHIN) <= FOUND_WITHIN
    pipe.frame()
    assert max(pipe.errors()) < 0.01
    for t in pipe.trackers:
        P = t.covariance
        assert np.abs(P - P.T).max() <= 1e-12 * np.abs(P).max()
        assert np.linalg.eigvalsh(P).min() > 0


def test_the_control_loop_observer_keeps_answering_through_faults(scene) -> None:
    from artreg.control.observer import SegmentTracker

    world, a, _ = scene
    camera = world.camera

    class Dropping:
        """A camera whose next frame fails (a driver timeout) or arrives."""

        fail = False

        def capture(self) -> Any:
            if self.fail:
                raise TimeoutError("camera frame dropped")
            return camera.capture()

    cam = Dropping()
    robot = world.robot()
    obs = SegmentTracker(Robot(cam, robot.camera_arm, robot.tool_arm, robot.tactile), parts=2)
    obs.start()
    loop = _Guarded(obs)  # how run_to_goal calls its observer
    spot = a.base_pose()
    poses = [loop.track()]
    cam.fail = True
    with pytest.raises(TimeoutError):
        obs.track()  # the observer itself does not hide a dead camera, but the loop
    np.testing.assert_array_equal(loop.track(), poses[-1])  # takes it as a dropped frame
    assert loop.dropped == 1
    cam.fail = False
    a.set_pose(spot @ _pose(1.5, 0.0, 0.0))  # a part leaving the view
    for _ in range(3):
        poses.append(loop.track())
    a.set_pose(spot)
    world.settle(0.2)
    for _ in range(3):
        poses.append(loop.track())
    assert loop.dropped == 1 and np.all(np.isfinite(np.array(poses)))


def test_the_control_loop_takes_a_failing_frame_as_dropped_but_not_the_first() -> None:
    class Flaky:
        calls = 0

        def track(self, motions: Any = ()) -> list[np.ndarray]:
            self.calls += 1
            if self.calls in (1, 3):
                raise TimeoutError("no frame")
            return [np.eye(4) * self.calls]

    loop = _Guarded(Flaky())
    with pytest.raises(TimeoutError):
        loop.track()  # nothing to stand in for the very first frame
    second = loop.track()
    assert loop.track() is second and loop.dropped == 1
    np.testing.assert_array_equal(loop.track()[0], np.eye(4) * 4)


def test_the_exploration_observer_flags_a_part_gone_and_finds_it_back(scene) -> None:
    """The pair observer (exploration's) searches starts every frame; a part taken out of view
    must still be flagged lost within 3 frames and found within 5 of its return."""
    from artreg.interaction.observer import PairObserver

    world, a, b = scene
    obs = PairObserver(world.robot())
    obs.start()
    # Part k of the observer is the object whose base is nearest its tracked origin.
    objects = [a, b]
    k = [
        int(
            np.argmin(
                [np.linalg.norm(o.base_pose()[:3, 3] - t.world_T_part[:3, 3]) for o in objects]
            )
        )
        for t in obs.trackers
    ]
    assert sorted(k) == [0, 1]
    cube = k.index(1)
    object_T_part = [
        se3.inverse(objects[j].base_pose()) @ t.world_T_part
        for j, t in zip(k, obs.trackers, strict=True)
    ]

    def errors() -> list[float]:
        return [
            float(np.linalg.norm((objects[j].base_pose() @ T)[:3, 3] - t.world_T_part[:3, 3]))
            for j, T, t in zip(k, object_T_part, obs.trackers, strict=True)
        ]

    def frames_until(lost: bool, limit: int) -> int:
        for n in range(1, limit + 1):
            obs.track()
            if obs.lost[cube] == lost:
                return n
        return limit + 1

    for _ in range(2):
        obs.track()
        assert obs.lost == [False, False]
    spot = b.base_pose()
    b.set_pose(spot @ _pose(1.5, 0.0, 0.0))  # knocked out of view
    assert frames_until(True, LOST_WITHIN) <= LOST_WITHIN
    obs.track()
    assert obs.lost[cube] and not obs.lost[1 - cube]  # stays lost while away
    assert errors()[1 - cube] < 0.01
    b.set_pose(_pose(0.005, 0.0, 0.0) @ spot)
    world.settle(0.2)
    assert frames_until(False, FOUND_WITHIN) <= FOUND_WITHIN
    assert obs.lost == [False, False] and max(errors()) < 0.01
