"""Push and hold-pull actions from part geometry (paper Sec. 3.4.2, "Action Execution").

Pure geometry: where to push, hold, grasp and pull, and in which direction, from each part's
oriented bounding box (OBB) and principal axes Vx (major), Vy (middle), Vz (minor). Running
the actions on arms is :mod:`artreg.interaction.execution`; issue 8's push controller reuses
:func:`plan_push` with its own push point offsets.

* Push ``a = {p, d}``: ``d`` along Vy (horizontal part of it), ``p`` on the OBB face that
  ``d`` enters, moved along Vx to within ``zeta`` of the edge away from the other part (the
  longest lever about a hinge), 10 cm for articulation detection.
* Hold ``{p, d}``: ``d`` along -Vz of part 1 (pressing onto it), ``p`` on part 1's top face,
  ``zeta`` from its OBB edge away from part 2 (given part 1's points, where its top is wide
  enough for the hand); about 8 N.
* Pull ``{p, d}``: grasp part 2 from above at ``zeta`` from its edge away from part 1, closing
  across Vy2; pull 5 cm along Vx2, away from part 1 (a near-square part 2: along the slide).
  Hold and pull sit near diametrically opposite edges so the two arms keep apart (paper).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ActionConfig",
    "HoldPullAction",
    "PartBox",
    "PushAction",
    "plan_hold_pull",
    "plan_push",
]

Array = NDArray[np.float64]
_UP = np.array([0.0, 0.0, 1.0])


def _pose(value: ArrayLike, name: str) -> Array:
    T = np.asarray(value, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{name} must be a finite (4, 4) pose, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) <= 0:
        raise ValueError(f"{name} must hold a rotation (orthonormal, det +1)")
    return T


def _positive(value: float, name: str, zero_ok: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise ValueError(f"{name} must be {'>= 0' if zero_ok else '> 0'}, got {value!r}")
    return v


def _horizontal(v: Array, name: str) -> Array:
    h = v - (v @ _UP) * _UP
    n = float(np.linalg.norm(h))
    if n < 1e-6:
        raise ValueError(f"{name} is vertical: no horizontal direction to act along")
    return h / n


@dataclass(frozen=True)
class ActionConfig:
    """Parameters of push and hold-pull actions (metres, newtons, m/s).

    Attributes
    ----------
    zeta : float
        Tolerance: how far inside the OBB edge the push, hold and grasp points go.
    push_distance : float
        10 cm for articulation detection (paper).
    pull_distance : float
        5 cm (paper).
    hold_force : float
        About 8 N: holds a part still without damaging it (paper Sec. 4.2).
    grip_force : float
        Grasping force of the pulling gripper.
    push_depth : float
        The pad's centre goes this far below the part's top, so the pad meets the side face
        even when the camera sees only the top.
    pad_reach : float
        How far below the pad's centre the finger reaches (half the 5 cm pad).
    table_clearance : float
        Gap kept between the fingertips and the support plane (z = `support_z`).
    support_z : float
        Height of the support plane in the world frame.
    pre_contact : float
        Pushes start this far before the face.
    approach_height : float
        Moves to and from an action go through this height above its point.
    speed : float
        Speed of pushes and pulls.
    travel_speed : float
        Speed of moves through free space to and from an action (descents and lifts near
        the parts go at most 0.1 m/s).
    segments : int
        A push is split into this many equal moves, with a progress call after each, so the
        camera (on the other arm) can track the parts during the push.
    free_travel : bool
        Travel to and from actions by free-space (joint-space) moves where the arm offers
        them (``move_free``), falling back to straight tool lines; False: straight lines only.
    """

    zeta: float = 0.02
    push_distance: float = 0.10
    pull_distance: float = 0.05
    hold_force: float = 8.0
    grip_force: float = 15.0
    push_depth: float = 0.012
    pad_reach: float = 0.025
    table_clearance: float = 0.004
    support_z: float = 0.0
    pre_contact: float = 0.015
    approach_height: float = 0.12
    speed: float = 0.05
    travel_speed: float = 0.2
    segments: int = 4
    free_travel: bool = False

    def __post_init__(self) -> None:
        for name in (
            "push_distance",
            "pull_distance",
            "hold_force",
            "grip_force",
            "pad_reach",
            "pre_contact",
            "approach_height",
            "speed",
            "travel_speed",
        ):
            _positive(getattr(self, name), name)
        for name in ("zeta", "push_depth", "table_clearance"):
            _positive(getattr(self, name), name, zero_ok=True)
        if not np.isfinite(self.support_z):
            raise ValueError(f"support_z must be finite, got {self.support_z!r}")
        if isinstance(self.segments, bool) or not isinstance(self.segments, int):
            raise TypeError(f"segments must be an int, got {type(self.segments).__name__}")
        if self.segments < 1:
            raise ValueError(f"segments must be >= 1, got {self.segments}")


@dataclass(frozen=True, eq=False)
class PartBox:
    """A part's oriented bounding box: the geometry actions are planned from.

    Attributes
    ----------
    world_T_box : (4, 4) float64
        Box frame: columns Vx, Vy, Vz (major, middle, minor), origin at the box centre.
    extents : (3,) float64
        Edge lengths along Vx, Vy, Vz, metres.
    top_z : float or None
        Height of the part's highest point (world z); None takes the box's highest corner.
        Give it when known: a one-view box tilts a little, and its corners overshoot.
    """

    world_T_box: Array
    extents: Array
    top_z: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "world_T_box", _pose(self.world_T_box, "world_T_box").copy())
        e = np.asarray(self.extents, dtype=np.float64)
        if e.shape != (3,) or not np.all(np.isfinite(e)) or np.any(e < 0):
            raise ValueError(f"extents must be three lengths >= 0, got {self.extents!r}")
        object.__setattr__(self, "extents", e.copy())
        if self.top_z is not None:
            if not np.isfinite(self.top_z):
                raise ValueError(f"top_z must be finite, got {self.top_z!r}")
            object.__setattr__(self, "top_z", float(self.top_z))

    @classmethod
    def from_part(cls, part: object) -> PartBox:
        """From a segmented ``artreg.perception.Part`` (its axes, OBB centre and extents)."""
        try:
            axes, centre = part.axes, part.obb_center  # type: ignore[attr-defined]
            extents = part.obb_extents  # type: ignore[attr-defined]
        except AttributeError:
            raise TypeError(
                f"part must have axes, obb_center and obb_extents, got {type(part).__name__}"
            ) from None
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = axes, centre
        points = getattr(part, "points", None)
        top = None
        if points is not None and len(points):
            top = float(np.max(np.asarray(points)[:, 2]))
        return cls(T, extents, top)

    @property
    def center(self) -> Array:
        """Box centre, world frame."""
        return self.world_T_box[:3, 3].copy()

    def axis(self, k: int) -> Array:
        """Box axis k (0 = Vx, 1 = Vy, 2 = Vz), world frame."""
        return self.world_T_box[:3, k].copy()

    def corners(self) -> Array:
        """(8, 3) world-frame corners."""
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        local = signs * self.extents / 2
        return local @ self.world_T_box[:3, :3].T + self.world_T_box[:3, 3]

    @property
    def top(self) -> float:
        """Highest point of the part (world z): `top_z`, or the box's highest corner."""
        if self.top_z is not None:
            return self.top_z
        return float(self.corners()[:, 2].max())

    def turned(self) -> PartBox:
        """The same box with Vx and Vy swapped, so :func:`plan_push` pushes along Vx: the
        frame (-Vy, Vx, Vz), turned by -90 degrees about Vz (still right-handed)."""
        T = self.world_T_box.copy()
        T[:3, 0], T[:3, 1] = -self.world_T_box[:3, 1], self.world_T_box[:3, 0]
        return PartBox(T, self.extents[[1, 0, 2]], self.top_z)

    def moved(self, delta: ArrayLike) -> PartBox:
        """The box carried by a world-frame motion ``delta`` (e.g. new pose @ inv(old pose))."""
        D = _pose(delta, "delta")
        T = D @ self.world_T_box
        top = None if self.top_z is None else self.top_z + T[2, 3] - self.world_T_box[2, 3]
        return PartBox(T, self.extents, top)


@dataclass(frozen=True, eq=False)
class PushAction:
    """A push ``a = {p, d}`` (paper Sec. 3.4.2).

    Attributes
    ----------
    point : (3,) float64
        Where the pad's face centre first meets the part, world frame.
    direction : (3,) float64
        Horizontal unit push direction.
    distance : float
        How far to push past first contact, metres.
    depth : float
        The part's depth along `direction` (its OBB width there): a face that is not flat
        (a triangle's slope, a wave) may meet the pad up to this much later.
    """

    point: Array
    direction: Array
    distance: float
    depth: float = 0.0


@dataclass(frozen=True, eq=False)
class HoldPullAction:
    """A hold on part 1 and a grasp-and-pull on part 2 (paper Sec. 3.4.2).

    Attributes
    ----------
    hold_point : (3,) float64
        On part 1's top face, world frame.
    hold_direction : (3,) float64
        Unit pressing direction (along -Vz1: into the part).
    hold_force : float
        Newtons.
    grasp_point : (3,) float64
        Where the gripper's tool frame (between the pads) goes to grasp part 2.
    grasp_closing : (3,) float64
        Horizontal unit direction the fingers close along (across part 2, Vy2).
    pull_direction : (3,) float64
        Horizontal unit pull direction (along Vx2, away from part 1).
    pull_distance : float
        Metres.
    hold_closing : (3,) float64 or None
        Horizontal unit direction the holding hand's closed fingers lie along; None: across
        the pull.
    """

    hold_point: Array
    hold_direction: Array
    hold_force: float
    grasp_point: Array
    grasp_closing: Array
    pull_direction: Array
    pull_distance: float
    hold_closing: Array | None = None


def _check_box(box: object, name: str) -> PartBox:
    if not isinstance(box, PartBox):
        raise TypeError(f"{name} must be a PartBox, got {type(box).__name__}")
    return box


def _point3(value: ArrayLike, name: str) -> Array:
    q = np.asarray(value, dtype=np.float64)
    if q.shape != (3,) or not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be a finite 3-vector, got shape {q.shape}")
    return q


def _edge_sign(axis_h: Array, centre: Array, toward: ArrayLike | None, name: str) -> float:
    """+1 or -1 along `axis_h` towards `toward` (0 when no point is given)."""
    if toward is None:
        return 0.0
    q = _point3(toward, name)
    s = float(axis_h @ (q - centre))
    return 1.0 if s >= 0 else -1.0


def _reach_z(top: float, config: ActionConfig) -> float:
    """Height of a pad centre below a part's top, keeping the fingertips off the table."""
    lowest = config.support_z + config.pad_reach + config.table_clearance
    return max(top - config.push_depth, lowest)


def plan_push(
    box: PartBox,
    sign: float = 1.0,
    away_from: ArrayLike | None = None,
    config: ActionConfig | None = None,
    offset: float | None = None,
) -> PushAction:
    """A push along the part's Vy onto its OBB face, near the edge away from another part.

    Parameters
    ----------
    box : PartBox
        The part to push.
    sign : {+1, -1}
        Push along +Vy or -Vy (horizontal projections).
    away_from : (3,) array_like, optional
        Another part's centre: the push point moves along Vx to ``zeta`` inside the edge
        farther from it (the longest lever about a joint between them); and of Vx, Vy, the
        one more nearly across the line to it serves as Vy (they differ only for near-square
        parts, whose principal axes are arbitrary). None: through the centre, along Vy.
    config : ActionConfig, optional
    offset : float, optional
        Instead of `away_from`, the push point's signed offset along Vx from the centre,
        metres (clipped to ``zeta`` inside the edge); the controller's perimeter shift.

    Returns
    -------
    PushAction
    """
    box = _check_box(box, "box")
    config = ActionConfig() if config is None else config
    if not isinstance(config, ActionConfig):
        raise TypeError(f"config must be an ActionConfig, got {type(config).__name__}")
    if sign not in (1, -1, 1.0, -1.0):
        raise ValueError(f"sign must be +1 or -1, got {sign!r}")
    c = box.center
    vx, vy = _horizontal(box.axis(0), "box Vx"), _horizontal(box.axis(1), "box Vy")
    ex, ey = box.extents[0], box.extents[1]
    if away_from is not None:
        away_from = _point3(away_from, "away_from")
        # Vy lies across the line to the other part for the paper's end-to-end and stacked
        # pairs; a near-square top (a cube: 8 x 6 cm seen from one view) has arbitrary Vx,
        # Vy, so take the axis across that line: the lever about a joint between the parts
        # is longest, and the open gripper's far finger stays clear of the other part.
        line = np.asarray(away_from, dtype=np.float64) - c
        if abs(vy @ line) > abs(vx @ line):
            vx, vy, ex, ey = vy, vx, ey, ex
    d = float(sign) * vy
    reach = max(ex / 2 - config.zeta, 0.0)
    if offset is not None:
        along = float(np.clip(offset, -reach, reach))
    else:
        along = -_edge_sign(vx, c, away_from, "away_from") * reach
    # The face d enters: half the box's horizontal depth along d behind the centre.
    depth = ey / 2
    p = c - depth * d + along * vx
    p[2] = _reach_z(box.top, config)
    return PushAction(p, d, config.push_distance, float(ey))


def plan_hold_pull(
    hold_box: PartBox,
    pull_box: PartBox,
    config: ActionConfig | None = None,
    hold_points: ArrayLike | None = None,
    turn_about: ArrayLike | None = None,
) -> HoldPullAction:
    """Hold part 1 (`hold_box`) down near its far edge; grasp and pull part 2 away from it.

    Parameters
    ----------
    hold_box, pull_box : PartBox
        Part 1 (held) and part 2 (pulled).
    config : ActionConfig, optional
    hold_points : (M, 3) array_like, optional
        Surface points, world frame (e.g. the tracked models; those outside part 1's box
        footprint are ignored, so every part's points may be given). With them the hold
        goes where part 1 is: on the line ``zeta`` from its OBB edge only where the top
        there is at least ``HOLD_WIDTH`` wide, else as far out as it is, and centred across
        it. A tapering part (triangle) has no material on the OBB's centre line near its
        ends; the hand came down beside the part and pushed it.
    turn_about : (3,) array_like, optional
        Pull across the line from this point (world; its height is ignored) to the grasp,
        counter-clockwise seen from above, instead of away from part 1: round a pin near it
        (a grasp within 1 mm of it, horizontally, keeps the pull away from part 1). For a
        part on top of the other, give part 1's centre: a pin lies where they overlap, and a
        pull away from part 1 runs through it, so the pin holds and the grasp slips
        (revolute-top seeds 39 and 88 read rigid so).

    Returns
    -------
    HoldPullAction
    """
    b1, b2 = _check_box(hold_box, "hold_box"), _check_box(pull_box, "pull_box")
    config = ActionConfig() if config is None else config
    if not isinstance(config, ActionConfig):
        raise TypeError(f"config must be an ActionConfig, got {type(config).__name__}")
    pts = None if hold_points is None else np.asarray(hold_points, dtype=np.float64)
    if pts is not None and (pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts))):
        raise ValueError(f"hold_points must be a finite (M, 3) array, got shape {pts.shape}")
    c1, c2 = b1.center, b2.center
    vx1 = _horizontal(b1.axis(0), "hold_box Vx")
    vx2, vy2 = _horizontal(b2.axis(0), "pull_box Vx"), _horizontal(b2.axis(1), "pull_box Vy")
    ex2 = b2.extents[0]
    if abs(vy2 @ (c2 - c1)) > abs(vx2 @ (c2 - c1)):
        # Near-square part 2 (arbitrary principal axes, see plan_push): pull along the line
        # between the parts, as Vx2 lies for the paper's pairs.
        vx2, vy2, ex2 = vy2, vx2, b2.extents[1]
    s1 = -_edge_sign(vx1, c1, c2, "pull_box centre")
    s2 = _edge_sign(vx2, c2, c1, "hold_box centre") * -1.0
    hold = c1 + s1 * max(b1.extents[0] / 2 - config.zeta, 0.0) * vx1
    if pts is not None:
        found = _supported_hold(pts, b1, s1 * vx1, b1.extents[0] / 2 - config.zeta)
        hold = hold if found is None else found
    hold[2] = b1.top
    vz1 = b1.axis(2)
    press = -vz1 if vz1[2] > 0 else vz1  # into the part, whichever way Vz was made to point
    grasp = c2 + s2 * max(ex2 / 2 - config.zeta, 0.0) * vx2
    grasp[2] = _reach_z(b2.top, config)
    pull = s2 * vx2
    line = (c2 - c1) - ((c2 - c1) @ _UP) * _UP
    if b2.extents[1] >= _SQUARE * b2.extents[0] and np.linalg.norm(line) > 1e-6:
        # A near-square part 2's axes tell nothing of the slide (a cube's lie anywhere in
        # its top; along a face normal 33 deg off the slide, a cube slid 6.4 of 8.4 cm and
        # stopped 2.1 cm from its goal: goal-driven trial prismatic/standard 502). Grasped
        # across its faces, it is pulled along the slide of the end-to-end pair: part 1's
        # major axis where part 1 is long (one well-defined axis, where the line between
        # the centres turns with either box centre's error), else that line.
        line = line / np.linalg.norm(line)
        long1 = b1.extents[1] < _SQUARE * b1.extents[0]
        pull = (vx1 if vx1 @ line >= 0 else -vx1) if long1 else line
    hold_closing = None
    if turn_about is not None:
        about = np.asarray(turn_about, dtype=np.float64)
        if about.shape != (3,) or not np.all(np.isfinite(about)):
            raise ValueError(f"turn_about must be a finite 3-vector, got shape {about.shape}")
        arm = grasp - about
        arm -= (arm @ _UP) * _UP
        if np.linalg.norm(arm) > 1e-3:  # a grasp right over the point keeps its pull
            # The holding hand keeps its fingers across the pull away from part 1.
            c = np.cross(pull, -_UP)
            hold_closing = c / np.linalg.norm(c)
            pull = np.cross(_UP, arm) / np.linalg.norm(arm)
    return HoldPullAction(
        hold, press, config.hold_force, grasp, vy2, pull, config.pull_distance, hold_closing
    )


#: Part 2 is near-square when its middle extent is at least this fraction of its major.
_SQUARE = 0.8


#: Width of part 1's top a hold needs across the pull: the closed fingertips span ~2 cm.
HOLD_WIDTH = 0.03
#: Half-thickness of the slab of points a candidate hold line is judged on, and its step.
_HOLD_SLAB = 0.005


def _supported_hold(points: Array, box: PartBox, out: Array, reach: float) -> Array | None:
    """The outermost hold on part 1's top, along `out` from its centre, with room for the hand.

    Candidate lines across `out` from `reach` inwards in steps of ``_HOLD_SLAB``; the first
    whose top points (within 5 mm of the highest) span at least ``HOLD_WIDTH`` across gives
    the hold, in the middle of that span. None when no line does (too few points).
    """
    c = box.center
    local = (points - c) @ box.world_T_box[:3, :2]
    points = points[np.all(np.abs(local) <= box.extents[:2] / 2 + 0.002, axis=1)]
    if not len(points):
        return None
    top = points[points[:, 2] >= points[:, 2].max() - 0.005]
    across = np.cross(_UP, out)
    u, v = (top - c) @ out, (top - c) @ across
    for at in np.arange(max(reach, 0.0), -_HOLD_SLAB / 2, -_HOLD_SLAB):
        near = v[np.abs(u - at) <= _HOLD_SLAB]
        if len(near) >= 3 and near.max() - near.min() >= HOLD_WIDTH:
            return c + at * out + (near.max() + near.min()) / 2 * across
    return None
