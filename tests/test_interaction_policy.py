"""Exploration logic with a fake robot: the Protocols implemented by a tiny kinematic world.

The fake world moves two box parts as their joint dictates when the fake arm's pad pushes a
face or its gripper pulls a part (no physics: the truth is the kinematics written here), so
the whole loop -- action geometry, execution through the Protocols, belief and policy -- is
tested against a known joint, without the simulator.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from artreg import se3
from artreg.interaction.actions import PartBox
from artreg.interaction.belief import KinematicBelief
from artreg.interaction.joints import (
    estimate_joint,
    hinge_inliers,
    line_distance,
    relative_poses,
)
from artreg.interaction.policy import Decision, GreedyPolicy
from artreg.interaction.session import explore_pair
from artreg.robots import ArmState, MoveResult, Robot, TactileReading
from artreg.robots.protocols import Arm, TactileSensor

L, W, H = 0.12, 0.06, 0.04
PAD_OFFSET = np.array([0.0, -0.07, 0.0])  # left pad centre in the tool frame, gripper open


def _pose(x, y, yaw=0.0, z=H / 2):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def _about(pivot, angle):
    """Rotation by `angle` about the vertical line through `pivot`."""
    R = _pose(0, 0, angle, 0)
    D = R.copy()
    D[:3, 3] = pivot - R[:3, :3] @ pivot
    return D


class FakeWorld:
    """Two 12 x 6 x 4 cm parts end to end along world x, joined by `joint`.

    revolute: a vertical hinge at the corner on the `hinge_side` (+1: +y) where they meet,
    opening (relative angle >= 0) when either part is pushed towards that side.
    """

    def __init__(self, joint, yaw=0.0, hinge_side=1.0, stuck_turn=0.0, slip_after=np.inf):
        self.joint, self.hinge_side, self.stuck_turn = joint, hinge_side, stuck_turn
        self.slip_after = slip_after  # the first grasp loses the part after this slide (m)
        self.slid = 0.0
        R = _pose(0, 0, yaw, 0)
        self.poses = [R @ _pose(-L / 2, 0.0), R @ _pose(L / 2 + 0.002, 0.0)]
        self.pivot = (R @ np.r_[0.001, hinge_side * W / 2, H / 2, 1.0])[:3]
        self.slide = R[:3, 0]
        self.angle = 0.0  # relative hinge angle, >= 0
        self.held: int | None = None
        self.grasped: int | None = None
        self.pad_touch = False

    def inside(self, k, p, margin=1e-3):
        q = se3.inverse(self.poses[k]) @ np.r_[p, 1.0]
        return bool(np.all(np.abs(q[:3]) <= np.array([L, W, 2 * H]) / 2 + margin))

    def part_under(self, p):
        for k in (0, 1):
            q = se3.inverse(self.poses[k]) @ np.r_[p, 1.0]
            if np.all(np.abs(q[:2]) <= np.array([L, W]) / 2):
                return k
        return None

    def move_both(self, D):
        self.poses = [D @ T for T in self.poses]
        self.pivot = (D @ np.r_[self.pivot, 1.0])[:3]
        self.slide = D[:3, :3] @ self.slide

    def pad_moved(self, old, new):
        """The pad went from `old` to `new`: push whatever part it is in."""
        hit = [k for k in (0, 1) if self.inside(k, new)]
        self.pad_touch = bool(hit)
        if not hit:
            return
        k, delta = hit[0], new - old
        shift = np.eye(4)
        shift[:3, 3] = delta
        if self.joint != "revolute":
            self.move_both(shift)
            return
        r = new - self.pivot
        r[2] = 0.0
        dth = float(np.cross(r, delta)[2] / (r @ r))
        # Relative angle = angle(part 1) - angle(part 0): turning part 1 by +dth opens it.
        opening = dth if k == 1 else -dth
        opening *= self.hinge_side
        if self.angle + opening < 0:  # at the stop: the pair moves as one,
            # turning by `stuck_turn` of the turn the push would give it about its middle
            mid = (self.poses[0][:3, 3] + self.poses[1][:3, 3]) / 2
            rm = new - mid
            rm[2] = 0.0
            turn = self.stuck_turn * float(np.cross(rm, delta)[2] / (rm @ rm))
            self.move_both(_about(mid, turn) @ shift)
            return
        self.angle += opening
        self.poses[k] = _about(self.pivot, dth) @ self.poses[k]

    def hand_moved(self, old, new):
        """The closed gripper carried part `grasped` from `old` to `new`."""
        shift = np.eye(4)
        shift[:3, 3] = new - old
        if self.joint == "prismatic" and self.held is not None and self.held != self.grasped:
            shift[:3, 3] = (shift[:3, 3] @ self.slide) * self.slide
            self.poses[self.grasped] = shift @ self.poses[self.grasped]
            self.slid += float(np.linalg.norm(shift[:3, 3]))
            if self.slid >= self.slip_after:  # the grasp slips off: the pads lose it, once
                self.grasped, self.slip_after = None, np.inf
        elif self.held is None:
            self.move_both(shift)
        # rigid or hinged and held: nothing gives (the pads slip over the part)


class FakePad:
    """Implements TactileSensor: four taxels round the pad centre."""

    def __init__(self, arm, world, offset):
        self.arm, self.world, self.offset = arm, world, offset

    def read(self):
        T = self.arm.ee
        c = T[:3, :3] @ self.offset + T[:3, 3]
        n = T[:3, :3] @ np.array([0.0, 1.0, 0.0]) * np.sign(-self.offset[1] or 1.0)
        pts = c + np.array([[0, 0, 0.01], [0, 0, -0.01], [0.01, 0, 0], [-0.01, 0, 0]])
        touch = self.world.pad_touch if self is self.arm.pads[0] else False
        touch = touch or self.world.grasped is not None
        forces = np.tile([2.0 if touch else 0.0, 0.0, 0.0], (4, 1))
        return TactileReading(0.0, pts, np.tile(n, (4, 1)), forces, touch)


class FakeArm:
    """Implements Arm over the fake world: straight moves in 5 mm ticks, stops checked."""

    def __init__(self, name, world, ee, pads=False):
        self.name, self.world, self.ee = name, world, ee.copy()
        self.open = True
        self.pads = [FakePad(self, world, PAD_OFFSET), FakePad(self, world, -PAD_OFFSET)]
        if not pads:
            self.pads = []
        self.holding = False
        self.moves = 0

    def state(self):
        return ArmState(self.name, np.zeros(9), [], [], self.ee.copy())

    def pad_centre(self):
        return self.ee[:3, :3] @ PAD_OFFSET + self.ee[:3, 3]

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        self.moves += 1
        start = self.ee.copy()
        n = max(1, int(np.ceil(np.linalg.norm(world_T_ee_target[:3, 3] - start[:3, 3]) / 0.005)))
        for i in range(1, n + 1):
            old_pad, old_ee = self.pad_centre(), self.ee[:3, 3].copy()
            self.ee = world_T_ee_target.copy()
            self.ee[:3, 3] = start[:3, 3] + i / n * (world_T_ee_target[:3, 3] - start[:3, 3])
            if self.pads and self.open:
                self.world.pad_moved(old_pad, self.pad_centre())
            if self.pads and not self.open and self.world.grasped is not None:
                self.world.hand_moved(old_ee, self.ee[:3, 3])
            if stop == "unexpected_contact" and self.world.pad_touch:
                return MoveResult(False, stop, self.ee.copy(), 0.0, 0.0)
            if callable(stop) and stop(self):
                return MoveResult(False, "callable", self.ee.copy(), 0.0, 0.0)
        return MoveResult(True, None, self.ee.copy(), 0.0, 0.0)

    def open_gripper(self):
        self.open = True
        if self.pads:
            self.world.grasped = None

    def close_until_contact(self, max_force=10.0):
        self.open = False
        if not self.pads:
            return False
        self.world.grasped = self.world.part_under(self.ee[:3, 3])
        return self.world.grasped is not None

    def hold(self, force_n):
        self.world.held = self.world.part_under(self.ee[:3, 3])
        self.holding = self.world.held is not None
        return self.holding

    def wrench(self):
        f = np.zeros(6)
        if self.holding:
            f[2] = 8.0
        if self.pads and self.world.pad_touch:
            f[1] = 8.0  # the pad's own four 2 N taxels
        return f


class FakeObserver:
    def __init__(self, world):
        self.world = world
        self.frames = 0

    def start(self):
        return [PartBox(T, [L, W, H], H) for T in self.world.poses]

    def track(self, motions=()):
        self.frames += 1
        return [T.copy() for T in self.world.poses]


class NoCamera:
    """Implements Camera for a robot whose frames the fake observers never ask for."""

    def capture(self):
        raise AssertionError("the fake observers read the fake world, not a camera")


def _robot(pusher, holder):
    """The fake arms as a Robot bundle: the holder carries the camera, the pusher the pads."""
    return Robot(NoCamera(), holder, pusher, pusher.pads)


def _rig(joint, yaw=0.0, hinge_side=1.0, stuck_turn=0.0, slip_after=np.inf):
    world = FakeWorld(joint, yaw, hinge_side, stuck_turn, slip_after)
    R = _pose(0, 0, yaw, 0)
    pusher = FakeArm("tactile", world, R @ _pose(0.1, -0.35, 0.0, 0.3), pads=True)
    holder = FakeArm("camera", world, R @ _pose(-0.1, 0.35, 0.0, 0.4))
    world.holder = holder
    return world, pusher, holder


def test_the_fakes_implement_the_protocols():
    _, pusher, holder = _rig("rigid")
    assert isinstance(pusher, Arm) and isinstance(holder, Arm)
    assert isinstance(pusher.pads[0], TactileSensor)


def _explore(joint, **kw):
    own = ("first", "heading", "max_actions", "noise", "targets", "verdict_noise")
    world, pusher, holder = _rig(joint, **{k: v for k, v in kw.items() if k not in own})
    lines = []
    res = explore_pair(
        FakeObserver(world),
        _robot(pusher, holder),
        report=lines.append,
        **{k: v for k, v in kw.items() if k in own},
    )
    return world, res, lines


@pytest.mark.parametrize("yaw", [0.0, 1.1, -2.5])
def test_rigid_takes_two_pushes_and_a_hold_pull(yaw):
    _world, res, lines = _explore("rigid", yaw=yaw)
    assert res.joint_type == "rigid" and res.final
    assert [s.decision.kind for s in res.steps] == ["push", "push", "hold-pull"]
    assert [s.verdict for s in res.steps] == ["none", "none", "none"]
    # The pushes moved the object (they are informative, not void), in opposite directions.
    assert res.steps[0].decision.heading @ res.steps[1].decision.heading < 0
    assert res.steps[0].decision.part != res.steps[1].decision.part
    assert lines[-1].startswith("stop") and "belief rigid (final)" in lines[-2]


@pytest.mark.parametrize("yaw", [0.0, 2.0])
def test_prismatic_is_found_by_the_hold_pull(yaw):
    _world, res, _ = _explore("prismatic", yaw=yaw)
    assert res.joint_type == "prismatic" and res.final
    assert [s.verdict for s in res.steps] == ["none", "none", "prismatic"]
    assert res.steps[-1].result.completed
    # The slide is fitted from the tracked poses: along the parts' line, 5 cm observed.
    axis0 = res.estimate.axis
    assert abs(axis0 @ np.array([1.0, 0, 0])) > 0.999  # part 0's x is the slide
    assert res.estimate.range[1] - res.estimate.range[0] == pytest.approx(0.05, abs=0.002)
    joint = ET.fromstring(res.urdf()).find("joint")
    assert joint.get("type") == "prismatic"
    urdf_axis = np.array(joint.find("axis").get("xyz").split(), float)
    assert abs(urdf_axis[0]) == pytest.approx(1.0, abs=1e-6)  # along the slide, either sign


def test_a_pull_that_loses_the_part_after_a_short_slide_is_void_and_pulled_again():
    """The fake slide's first grasp slips off after 1 cm (two 5 mm ticks; under the 1.5 cm verdict
    threshold): that pull was cut short, so it must not count as "nothing slid" (three of
    those make a prismatic pair rigid); the pull is tried again and finds the slide."""
    _world, res, _ = _explore("prismatic", slip_after=0.009)
    pulls = [s for s in res.steps if s.decision.kind == "hold-pull"]
    assert pulls[0].result.stopped_by == "contact_lost" and pulls[0].verdict == "void"
    assert res.joint_type == "prismatic" and res.final
    assert pulls[-1].verdict == "prismatic" and pulls[-1].result.completed


@pytest.mark.parametrize("yaw", [0.0, 0.7, -1.9])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_side_hinge_opens_from_one_side_and_is_found_either_way(yaw, side):
    world, res, _ = _explore("revolute", yaw=yaw, hinge_side=side)
    assert res.joint_type == "revolute" and res.final
    verdicts = [s.verdict for s in res.steps]
    assert verdicts.count("revolute") == 3
    # Pushed the closing way first, the pair moves as one: one more action, no more.
    assert len(verdicts) in (3, 4)
    if len(verdicts) == 4:
        assert verdicts[0] == "none"
    # The hinge line, from the tracked poses against the fake's pivot.
    point, axis = res.estimate.in_world(res.poses[-1, 0])
    assert abs(axis[2]) == pytest.approx(1.0, abs=1e-6)
    offset = (point - world.pivot)[:2]
    assert np.linalg.norm(offset) < 1e-6
    assert world.angle > np.radians(10)


@pytest.mark.parametrize("along", [-1.0, 1.0])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_other_way_is_against_the_push_as_it_went(along, side):
    """A first heading nearly along the parts (its Vy sign barely set) that closes the hinge;
    the pair, stuck, turns as one by ~20 degrees. The next push must go against that push
    as executed: the heading's negation would give the same Vy sign, the closing way, again."""
    heading = np.r_[along, -side * 0.05, 0.0]  # 3 degrees off the parts' length
    world, res, _ = _explore("revolute", hinge_side=side, stuck_turn=0.6, heading=heading)
    verdicts = [s.verdict for s in res.steps]
    assert verdicts[0] == "none", verdicts  # closing first, by construction
    assert verdicts[1] == "revolute", verdicts  # then the opening way, at once
    assert res.joint_type == "revolute" and res.final and len(verdicts) == 4
    assert world.angle > np.radians(10)


def _belief(*its):
    b = KinematicBelief()
    for action, part, moved_rel in its:
        rel = np.stack([_pose(L, 0.0, 0.0), moved_rel])
        b.update(action, part, rel, moved=True)
    return b


TURN = _pose(L, 0.0, 0.3)
SLIDE = _pose(L + 0.05, 0.0, 0.0)
STILL = _pose(L, 0.0, 0.0)


def test_belief_rules():
    b = _belief(("push", 0, STILL))
    assert b.belief == "undecided" and not b.final
    b = _belief(("push", 0, STILL), ("push", 1, STILL), ("hold-pull", 1, STILL))
    assert b.belief == "rigid" and b.final and b.run == 3
    b = _belief(("push", 0, STILL), ("push", 1, STILL), ("hold-pull", 1, SLIDE))
    assert b.belief == "prismatic" and b.final
    # "none" is neutral for a hinge: it neither counts nor breaks the run.
    b = _belief(("push", 0, TURN), ("push", 1, STILL), ("push", 0, TURN))
    assert b.belief == "revolute" and b.run == 2 and not b.final
    b = _belief(("push", 0, TURN), ("push", 1, STILL), ("push", 0, TURN), ("push", 1, TURN))
    assert b.final
    # A slide after two turns is inconsistent with the hinge: the run restarts.
    b = _belief(("push", 0, TURN), ("push", 1, TURN), ("hold-pull", 1, SLIDE))
    assert b.belief == "revolute" and b.run == 0
    # A slide seen in a push alone does not count (pushes move a rigid pair as one: more
    # likely a tracking slip); once a hold-pull has found the slide, it does.
    b = _belief(("push", 0, STILL), ("push", 1, STILL), ("push", 0, SLIDE))
    assert b.belief == "undecided" and not b.final
    b = _belief(("push", 0, SLIDE), ("push", 1, STILL), ("hold-pull", 1, SLIDE))
    assert b.belief == "prismatic" and b.final
    # The count is a config value.
    b1 = KinematicBelief(consistent=1)
    b1.update("push", 0, np.stack([STILL, TURN]))
    assert b1.final


def test_void_iterations_do_not_count_and_vary_the_next_action():
    b = KinematicBelief()
    pol = GreedyPolicy(first=1, heading=(0, 1.0, 0), pull=0)
    d = pol.decide(b)
    assert (d.kind, d.part) == ("push", 1)
    seen = []
    for _ in range(3):
        b.update("push", d.part, np.stack([STILL, STILL]), moved=False)
        pol.record(d)
        d = pol.decide(b)
        seen.append((d.part, float(d.heading[1])))
    assert b.belief == "undecided" and b.informative == []
    # Other part; other side; other part and other side.
    assert seen == [(0, 1.0), (1, -1.0), (0, -1.0)]


def test_a_void_run_of_pulls_and_pushes_varies_the_pushes():
    b = KinematicBelief()
    pol = GreedyPolicy(first=0, heading=(0, 1.0, 0), pull=1)
    moves = [
        Decision("push", 0, np.array([0, 1.0, 0]), ""),
        Decision("push", 1, np.array([0, -1.0, 0]), ""),
        Decision("hold-pull", 1, None, ""),
        Decision("hold-pull", 0, None, ""),
        Decision("push", 0, np.array([0, 1.0, 0]), ""),
    ]
    for d, informative in zip(moves, [True, True, False, False, False], strict=True):
        b.update(d.kind, d.part, np.stack([STILL, STILL]), moved=informative)
        pol.record(d)
    d = pol.decide(b)  # the void push after two void pulls: vary that push
    assert (d.kind, d.part, float(d.heading[1])) == ("push", 1, 1.0)


def test_policy_stops_when_final_or_out_of_budget():
    b = _belief(("push", 0, STILL), ("push", 1, STILL), ("hold-pull", 1, STILL))
    pol = GreedyPolicy(max_actions=3)
    for _ in range(3):
        pol.record(Decision("push", 0, np.array([0, 1.0, 0]), ""))
    assert pol.decide(b).kind == "stop"
    b2 = _belief(("push", 0, STILL), ("push", 1, STILL))
    pol2 = GreedyPolicy(max_actions=2)
    for _ in range(2):
        pol2.record(Decision("push", 0, np.array([0, 1.0, 0]), ""))
    d = pol2.decide(b2)
    assert d.kind == "stop" and "budget" in d.reason


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="consistent"):
        KinematicBelief(consistent=0)
    with pytest.raises(ValueError, match="action"):
        KinematicBelief().update("poke", 0, np.stack([STILL, STILL]))
    with pytest.raises(ValueError, match="first"):
        GreedyPolicy(first=2)
    with pytest.raises(ValueError, match="heading"):
        GreedyPolicy(heading=(0, 0, 1.0))
    with pytest.raises(TypeError, match="belief"):
        GreedyPolicy().decide("revolute")
    with pytest.raises(ValueError, match="recorded"):
        GreedyPolicy().decide(_belief(("push", 0, STILL)))


def test_blocked_actions_do_not_spend_the_budget_up_to_twice_its_size():
    b = KinematicBelief()
    pol = GreedyPolicy(first=0, heading=(0, 1.0, 0), pull=1, max_actions=2)
    for k in range(4):
        d = pol.decide(b)
        assert d.kind == "push", k  # blocked approaches spent nothing: the budget is left
        b.update("push", d.part, np.stack([STILL, STILL]), moved=False)
        pol.record(d, spent=False)
    assert pol.spent == 0
    d = pol.decide(b)
    assert d.kind == "stop" and "attempts" in d.reason
    # Spent ones do count.
    b2, pol2 = KinematicBelief(), GreedyPolicy(max_actions=2)
    for _ in range(2):
        d = pol2.decide(b2)
        b2.update("push", d.part, np.stack([STILL, STILL]), moved=False)
        pol2.record(d)
    assert pol2.decide(b2).kind == "stop" and pol2.spent == 2


def test_a_part_whose_pushes_are_blocked_twice_counts_as_tried():
    # Part 0's pushes moved both as one; part 1's were blocked twice: hold and pull.
    b = KinematicBelief()
    pol = GreedyPolicy(first=0, heading=(0, 1.0, 0), pull=1)
    steps = [(0, True), (1, False), (0, True), (1, False), (0, True)]
    for part, informative in steps:
        d = Decision("push", part, np.array([0, 1.0, 0]), "")
        b.update("push", part, np.stack([STILL, STILL]), moved=informative)
        pol.record(d, spent=informative)
    assert pol.decide(b).kind == "hold-pull"


# Per-part pose noise for the joint estimate's uncertainty (2 mm, 2 degrees; the trials').
NOISE = np.r_[np.full(3, 2e-3), np.full(3, np.radians(2.0))]


def _explore_refined(targets, max_actions=8):
    return _explore("revolute", max_actions=max_actions, noise=NOISE, targets=targets)


def test_a_hinge_whose_pivot_is_uncertain_is_turned_further_within_the_budget():
    """A pivot target no arc can meet: after the belief is final, the part whose push last
    turned the hinge is pushed again until the budget is spent, the same way while that
    widens the arc seen so far and the other way when it did not; the fitted hinge line
    stays right, and a target already met adds no action."""
    _, plain, _ = _explore("revolute")
    _, res, lines = _explore_refined((None, 1e-5), max_actions=7)
    n = len(plain.steps)
    assert [s.verdict for s in res.steps[:n]] == [s.verdict for s in plain.steps]
    extra = res.steps[n:]
    assert res.actions == 7 and len(extra) == 7 - n
    assert all("pivot sd" in s.decision.reason for s in extra)
    assert all(s.decision.part == plain.steps[-1].decision.part for s in extra)
    assert res.joint_type == "revolute" and lines[-1] == "stop: budget of 7 actions spent"
    # Which way each extra push went follows from whether the one before widened the arc.
    rel = res.rest_poses
    from artreg.interaction import relative_poses

    r = relative_poses(rel[:, 0], rel[:, 1])
    turns = se3.log(se3.compose(r, se3.inverse(r[0])))[:, 3:] @ res.estimate.axis
    for i, step in enumerate(extra[1:], start=n + 1):
        seen = turns[: i + 1]  # view 0 is the start, view j the one after action j
        widened = seen[-1] > seen[:-1].max() or seen[-1] < seen[:-1].min()
        way = "turn the hinge further" if widened else "the arc did not widen: back"
        assert step.decision.reason.startswith(way), (i, step.decision.reason)
    _, axis = res.estimate.in_world(res.poses[-1, 0])
    assert abs(axis[2]) == pytest.approx(1.0, abs=1e-6)
    _, met, _ = _explore_refined((None, 1.0))
    assert len(met.steps) == n


def test_the_verdicts_take_their_own_noise():
    """`verdict_noise`, not `noise`, decides what a verdict counts as motion: the fake
    hinge's pushes (turns of tens of degrees) are revolute under the tracker-like noise, and
    nothing under a verdict noise of 30 degrees and 10 cm per part, which such turns are
    within; the joint fit keeps `noise` either way."""
    _, plain, _ = _explore("revolute", noise=NOISE, targets=(None, None))
    assert plain.joint_type == "revolute" and plain.final
    assert plain.steps[0].verdict == "revolute"
    wide = np.r_[np.full(3, 0.1), np.full(3, np.radians(30.0))]
    _, blind, _ = _explore("revolute", noise=NOISE, targets=(None, None), verdict_noise=wide)
    assert blind.steps[0].decision.kind == "push" and blind.steps[0].verdict == "none"
    assert blind.joint_type != "revolute"


def test_noise_and_targets_go_together():
    world, pusher, holder = _rig("revolute")
    with pytest.raises(ValueError, match="noise and targets"):
        explore_pair(FakeObserver(world), _robot(pusher, holder), noise=NOISE)


class TurnedAfterPullObserver(FakeObserver):
    """Tracks both parts turned by `turn` (rad, about the vertical through part 0) while the
    slide stands between 4 and 6 cm, as the tracker did at prismatic seed 19's one slid view."""

    def __init__(self, world, turn):
        super().__init__(world)
        self.turn = turn

    def track(self, motions=()):
        poses = super().track(motions)
        if 0.04 < self.world.slid < 0.06:
            D = _about(self.world.poses[0][:3, 3], self.turn)
            poses = [D @ T for T in poses]
        return poses


def _explore_turned(turn, slide_target):
    world, pusher, holder = _rig("prismatic")
    noise = None if slide_target is None else NOISE
    obs = TurnedAfterPullObserver(world, turn)
    res = explore_pair(obs, _robot(pusher, holder), noise=noise, slide_target=slide_target)
    _, axis = res.estimate.in_world(res.final_pose)
    return world, res, np.degrees(np.arccos(min(abs(axis @ world.slide), 1.0)))


def test_a_slide_seen_in_one_uncertain_pull_is_pulled_once_more():
    """One slid view tracked 5 degrees turned (both parts) puts the slide's world axis 5
    degrees off (the relative poses are right, the view's part-0 pose that carries the axis
    into the world is not), and nothing in one slid view can check it: the axis sd is large.
    One more pull of the same part slides it 5 cm further, and the axis fitted with the
    second, right view is the fake's own slide (world x), with a smaller sd; a target the
    one-pull fit already meets adds nothing."""
    world, plain, err = _explore_turned(np.radians(5.0), None)
    assert [s.verdict for s in plain.steps] == ["none", "none", "prismatic"]
    assert err == pytest.approx(5.0, abs=0.1)
    one = estimate_joint(
        relative_poses(plain.rest_poses[:, 0], plain.rest_poses[:, 1]),
        kind="prismatic",
        noise=NOISE,
    ).axis_std_deg
    target = np.radians(one / 2)
    world, res, err = _explore_turned(np.radians(5.0), target)
    assert [s.decision.kind for s in res.steps] == ["push", "push", "hold-pull", "hold-pull"]
    assert res.steps[-1].decision.part == res.steps[-2].decision.part
    assert f"axis sd {one:.1f} deg" in res.steps[-1].decision.reason
    assert res.steps[-1].verdict == "prismatic" and res.joint_type == "prismatic"
    assert world.slid == pytest.approx(0.10, abs=0.003)
    assert res.estimate.range[1] - res.estimate.range[0] == pytest.approx(world.slid, abs=0.003)
    assert err < 0.5 and res.estimate.axis_std_deg < one
    _, met, _ = _explore_turned(np.radians(5.0), np.radians(one * 1.01))
    assert len(met.steps) == 3


def test_slide_target_is_checked():
    world, pusher, holder = _rig("prismatic")
    for bad in (-0.1, True, "1"):
        with pytest.raises(ValueError, match="slide_target"):
            explore_pair(FakeObserver(world), _robot(pusher, holder), noise=NOISE, slide_target=bad)
    with pytest.raises(ValueError, match="slide_target needs noise"):
        explore_pair(FakeObserver(world), _robot(pusher, holder), slide_target=0.1)


class OffAtOneViewObserver(FakeObserver):
    """Tracks part 1 `shift` (m, world x) off at the `view`-th view at rest (0: the start) and
    the frames leading to it, as the tracker put a base under a lid 2-7 cm off at some
    views (revolute-top seeds 10 and 13); the truth elsewhere."""

    def __init__(self, world, view, shift):
        super().__init__(world)
        self.view, self.shift, self.rest_views = view, shift, 0

    def track(self, motions=()):
        poses = super().track(motions)
        if not motions:
            self.rest_views += 1
        # With settle_frames=2 the start views the parts twice at rest (the second is view
        # 0) and each action once, after its frame with the action's motion.
        if not motions and self.rest_views - 2 == self.view:
            D = np.eye(4)
            D[0, 3] = self.shift
            poses[1] = D @ poses[1]
        return poses


def test_a_view_tracked_off_is_left_out_of_the_hinge_estimate():
    """Part 1 tracked 4 cm off at the view after the second action: the hinge is fitted to
    the other views (the off view not used), and its world line is the fake's own hinge."""
    world, pusher, holder = _rig("revolute")
    obs = OffAtOneViewObserver(world, view=2, shift=0.04)
    res = explore_pair(obs, _robot(pusher, holder), settle_frames=2)
    assert res.joint_type == "revolute" and len(res.rest_poses) >= 4
    assert res.used is not None and not res.used[2] and res.used.sum() == len(res.used) - 1
    point, axis = res.estimate.in_world(res.final_pose)
    assert line_distance(point, axis, world.pivot, [0.0, 0.0, 1.0]) < 1e-6
    # The robust fit over every view finds the view off too (an outlier of its mixture).
    rest = res.rest_poses
    plain = estimate_joint(relative_poses(rest[:, 0], rest[:, 1]), kind="revolute")
    assert not plain.inliers[2] and plain.inliers.sum() == len(rest) - 1
    p, a = plain.in_world(res.final_pose)
    assert line_distance(p, a, world.pivot, [0.0, 0.0, 1.0]) < 1e-6


def _hinge_views(seed, arc_deg, k=8, off=(), noise=NOISE):
    """Views at rest of a vertical pin 5 cm from part 0's origin, part 1 turned over
    `arc_deg`; the views in `off` have part 1 tracked 4 cm off (along world x)."""
    rng = np.random.default_rng(seed)
    pivot = np.array([0.05, 0.0, 0.0])
    base = _pose(0.0, 0.0)
    lid = _pose(0.09, 0.02, 0.3)
    views = []
    for j, a in enumerate(np.radians(np.linspace(0.0, arc_deg, k))):
        T1 = _about(pivot, a) @ lid
        if j in off:
            T1 = T1.copy()
            T1[0, 3] += 0.04
        views.append(
            [se3.plus(base, rng.normal(size=6) * noise), se3.plus(T1, rng.normal(size=6) * noise)]
        )
    return np.array(views), pivot


def test_the_hinge_estimate_leaves_out_views_off_it_only_when_that_fixes_the_pivot_better():
    from artreg.interaction.session import _fit

    small = NOISE / 4  # 0.5 mm, 0.5 degree
    static, pivot = _hinge_views(0, 100.0, off=(3, 6), noise=small)
    est, _, used = _fit(static, "revolute", None, small)
    assert np.array_equal(np.flatnonzero(~used), [3, 6])
    point, axis = est.in_world(static[-1, 0])
    assert line_distance(point, axis, pivot, [0.0, 0.0, 1.0]) < 2e-3
    everything = estimate_joint(relative_poses(static[:, 0], static[:, 1]), "revolute", small)
    assert est.pivot_std < everything.pivot_std
    # Over an 8-degree arc the hinge hardly fixes the pivot (sd centimetres): the view off
    # is found, but leaving it out does not always fix the pivot better. The estimate is
    # the one with the smaller pivot sd, and both cases occur here.
    left_out = set()
    for seed in range(6):
        static, _ = _hinge_views(seed, 8.0, off=(3,))
        est, _, used = _fit(static, "revolute", None, NOISE)
        rel = relative_poses(static[:, 0], static[:, 1])
        keep = hinge_inliers(rel)
        assert np.array_equal(np.flatnonzero(~keep), [3])
        all_views = estimate_joint(rel, "revolute", NOISE)
        fewer = estimate_joint(rel[keep], "revolute", NOISE)
        assert est.pivot_std == min(all_views.pivot_std, fewer.pivot_std)
        assert np.array_equal(
            used, keep if fewer.pivot_std < all_views.pivot_std else np.ones_like(keep)
        )
        left_out.add(bool(not used.all()))
    assert left_out == {True, False}


class FellAtViewObserver(FakeObserver):
    """Says its views at rest are unexplained (``explains_view``) after the first `at` of
    them, as the tracker observer does once a pushed pair fell over."""

    def __init__(self, world, at):
        super().__init__(world)
        self.at, self.views = at, 0

    def track(self, motions=()):
        if not motions:
            self.views += 1
        return super().track(motions)

    def explains_view(self):
        return self.views <= self.at


def test_a_view_the_models_no_longer_explain_voids_its_action_and_stops():
    world, pusher, holder = _rig("revolute")
    obs = FellAtViewObserver(world, at=3)  # the start's two views and the first push's
    res = explore_pair(obs, _robot(pusher, holder), settle_frames=2)
    # The fake hinge's pushes turn it ("revolute" each), until the view after the second.
    assert res.fell and [s.verdict for s in res.steps] == ["revolute", "void"]
    assert len(res.rest_poses) == 2  # the start and the first push's view; not the second's
    assert not res.final
    # An observer whose every view is explained (the fakes above) explores to the end.
    world, pusher, holder = _rig("revolute")
    plain = explore_pair(FakeObserver(world), _robot(pusher, holder), settle_frames=2)
    assert not plain.fell and plain.final
