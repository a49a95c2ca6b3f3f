"""Pushes whose hand gets there: approach and sweep clear of the parts (stacked pairs).

:func:`~artreg.interaction.actions.plan_push` puts the pad on a face of the pushed part's
OBB; the hand comes down from above onto the start point, ``pre_contact`` before the face,
with its fingers open, then moves along the push direction. With one part on top of another
(a lid on a pin) that descent often lands a finger on the overhanging part, and the push is
stopped before it starts (``approach_blocked``), or the fingers run into it on the way.

:func:`plan_clear_push` tries the planned push first and, when the hand would not get
through, other faces of the part (both signs of Vx and Vy) and other points along each face,
and picks the first whose fingers come down and travel clear of every part's box. The
pushed part's pad height is raised above a lower part the pad would pass over (a lid
overhanging its base is pushed above the base's top, not through it). Pure geometry on the
parts' boxes and the hand's size (:class:`HandGeometry`), like the rest of the planning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.interaction.actions import ActionConfig, PartBox, PushAction, plan_push

__all__ = ["HandGeometry", "are_stacked", "free_travel", "plan_clear_push"]

Array = NDArray[np.float64]
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class HandGeometry:
    """The pushing hand's fingers, as the planner sees them (metres).

    The defaults are the simulated tactile Panda's (``artreg.sim.arms``): fingers 3 cm wide
    and 1.2 cm thick, their inner faces 14 cm apart when open; the pad is on the inner face
    of one finger, the other finger is ahead of it along the push.

    Attributes
    ----------
    finger_width : float
        Across the push direction.
    finger_thickness : float
        Along the push direction, behind the pad's face.
    opening : float
        From the pad's face to the far finger's inner face, gripper open.
    margin : float
        Clearance kept around every part's box (a one-view box is a few mm off).
    """

    finger_width: float = 0.03
    finger_thickness: float = 0.012
    opening: float = 0.14
    margin: float = 0.005

    def __post_init__(self) -> None:
        for name in ("finger_width", "finger_thickness", "opening", "margin"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise TypeError(f"{name} must be a finite number, got {v!r}")
            if v < 0 or (v == 0 and name != "margin"):
                raise ValueError(f"{name} must be > 0, got {v!r}")


def _h(v: Array) -> Array:
    h = np.array([v[0], v[1], 0.0])
    n = float(np.linalg.norm(h))
    return h / n if n > 1e-9 else h


def _overlaps(
    centre: Array, d: Array, half_len: float, half_wid: float, box: PartBox, margin: float
) -> bool:
    """A horizontal rectangle (centre, long side along unit `d`) and a box's footprint
    (inflated by `margin`) overlap: no separating axis among the rectangle's sides and the
    box's horizontal axes (exact for an upright box)."""
    across = np.cross(_UP, d)
    R = box.world_T_box[:3, :3]
    c = box.center
    for u in (d, across, _h(R[:, 0]), _h(R[:, 1])):
        if not np.any(u):
            continue
        r_rect = half_len * abs(d @ u) + half_wid * abs(across @ u)
        r_box = float(np.sum(box.extents / 2 * np.abs(R.T @ u))) + margin
        if abs((centre - c)[:2] @ u[:2]) > r_rect + r_box:
            return False
    return True


#: Footprints overlapping by more than this (m) with tops this far apart are stacked.
STACK_OVERLAP = 0.01


def are_stacked(a: PartBox, b: PartBox) -> bool:
    """One part lies on the other: footprints overlap by over `STACK_OVERLAP` (side-by-side
    parts' one-view boxes may overlap a few mm), tops differ by as much."""
    if abs(a.top - b.top) <= STACK_OVERLAP:
        return False
    vx = _h(a.axis(0))
    return _overlaps(a.center, vx, a.extents[0] / 2, a.extents[1] / 2, b, -STACK_OVERLAP)


def free_travel(
    action: PushAction,
    pushed: PartBox,
    others: Sequence[PartBox],
    config: ActionConfig | None = None,
    hand: HandGeometry | None = None,
    step: float = 0.005,
) -> float:
    """How far (m) the hand can move along a push from its start before a finger meets a box.

    The fingers come down vertically onto the start (``pre_contact`` before the face) and
    then sweep along the push; the pad's finger may meet `pushed` (that is the push) but no
    other box, the far finger no box at all. A box counts only where its top is above the
    fingers' lowest point (``pad_reach`` below the pad's centre). 0 means the descent itself
    is blocked; ``pre_contact + distance`` means the whole push is clear.
    """
    config = ActionConfig() if config is None else config
    hand = HandGeometry() if hand is None else hand
    d = _h(action.direction)
    bottom = float(action.point[2]) - config.pad_reach
    total = config.pre_contact + action.distance
    start = np.asarray(action.point, dtype=np.float64) - config.pre_contact * d
    # (rectangle centre at the start, the boxes it must miss) per finger
    pad = start - hand.finger_thickness / 2 * d
    far = start + (hand.opening + hand.finger_thickness / 2) * d
    fingers = [(pad, list(others)), (far, [pushed, *others])]
    fingers = [(c, [b for b in bs if b.top > bottom + 1e-3]) for c, bs in fingers]

    def clear(s: float) -> bool:
        # The rectangle swept by a finger moving s along d from the start.
        half_len = (hand.finger_thickness + s) / 2
        return not any(
            _overlaps(c + s / 2 * d, d, half_len, hand.finger_width / 2, b, hand.margin)
            for c, bs in fingers
            for b in bs
        )

    if not clear(0.0):
        return 0.0
    s = 0.0
    while s < total:
        nxt = min(s + step, total)
        if not clear(nxt):
            return s
        s = nxt
    return total


def _raised(
    action: PushAction,
    pushed: PartBox,
    others: Sequence[PartBox],
    config: ActionConfig,
    hand: HandGeometry,
) -> PushAction | None:
    """`action` with the pad above any lower part it would pass over, or None when the pad
    would then miss the pushed part's face (less than 8 mm of it left below its top)."""
    d = _h(action.direction)
    z = float(action.point[2])
    reach = config.pre_contact + action.depth + hand.finger_thickness
    centre = action.point - (config.pre_contact + hand.finger_thickness) * d + reach / 2 * d
    for b in others:
        if b.top < pushed.top - 0.01 and _overlaps(
            centre, d, reach / 2, hand.finger_width / 2, b, hand.margin
        ):
            z = max(z, b.top + config.pad_reach + config.table_clearance)
    if z > pushed.top - 0.008:
        return None
    if z == action.point[2]:
        return action
    p = action.point.copy()
    p[2] = z
    return PushAction(p, action.direction, action.distance, action.depth)


def plan_clear_push(
    box: PartBox,
    sign: float,
    others: Sequence[PartBox],
    config: ActionConfig | None = None,
    heading: ArrayLike | None = None,
    hand: HandGeometry | None = None,
) -> tuple[PushAction, float]:
    """The planned push if the hand gets through, else the best alternative that does.

    Parameters
    ----------
    box : PartBox
        The part to push.
    sign : {+1, -1}
        The planned push's sign along Vy (as :func:`plan_push`).
    others : sequence of PartBox
        The other parts (obstacles; the first one's centre is ``away_from`` for the plan).
    config : ActionConfig, optional
    heading : (3,) array_like, optional
        The heading asked for: alternatives pushing along it are preferred (default: the
        planned push's direction).
    hand : HandGeometry, optional

    Returns
    -------
    action : PushAction
    free : float
        Its :func:`free_travel`; ``pre_contact + push_distance`` when fully clear, 0 when
        nothing was found clear (the planned push is returned then).

    For stacked parts (footprints overlapping) the planned push is along the part's own Vy
    at the end of its Vx away from the other part. The alternatives: both signs along the
    part's Vy and its Vx, the pad at the face's
    middle and at ``zeta`` inside either end and half-way. The first fully clear one is
    taken, in this order: the planned push; along the heading before against it; the
    longest lever about the other part's centre first. Parts side by side keep the planned
    push whenever the hand gets down to it. When none is fully clear, the one that travels
    farthest (if it reaches the face, ``pre_contact`` plus 2 cm).
    """
    config = ActionConfig() if config is None else config
    hand = HandGeometry() if hand is None else hand
    others = list(others)
    for o in others:
        if not isinstance(o, PartBox):
            raise TypeError(f"others must hold PartBoxes, got {type(o).__name__}")
    away = others[0].center if others else None
    planned = plan_push(box, sign, away_from=away, config=config)
    if away is not None and are_stacked(box, others[0]):
        # Stacked parts: the line between the centres is short and its direction arbitrary,
        # so plan_push's choice of Vx or Vy across it (made for parts side by side) is too;
        # push along the part's own Vy at the end of Vx away from the other, the longest
        # lever about a pin between them.
        vx = _h(box.axis(0))
        reach = max(box.extents[0] / 2 - config.zeta, 0.0)
        toward = 1.0 if float(vx @ (away - box.center)) >= 0 else -1.0
        planned = plan_push(box, sign, config=config, offset=-toward * reach)
    h = planned.direction if heading is None else _h(np.asarray(heading, dtype=np.float64))
    total = config.pre_contact + config.push_distance
    cands: list[PushAction] = [planned]
    alts: list[tuple[bool, float, int, PushAction]] = []
    for b in (box, box.turned()):
        reach = max(b.extents[0] / 2 - config.zeta, 0.0)
        for s in (1.0, -1.0):
            for off in (-reach, -reach / 2, 0.0, reach / 2, reach):
                a = plan_push(b, s, config=config, offset=off)
                along = float(a.direction @ h) > 0
                lever = 0.0
                if away is not None:
                    lever_arm = a.point - away
                    lever = float(abs(np.cross(a.direction, lever_arm)[2]))
                alts.append((not along, -lever, len(alts), a))
    cands += [a for *_, a in sorted(alts, key=lambda t: t[:3])]
    stacked = away is not None and are_stacked(box, others[0])
    best, best_free = planned, 0.0
    for n, a in enumerate(cands):
        r = _raised(a, box, others, config, hand)
        if r is None:
            continue
        f = free_travel(r, box, others, config, hand)
        if f >= total - 1e-9 or (n == 0 and f > 0 and not stacked):
            # Parts side by side keep the planned push when the hand gets down: a finger
            # that meets the other part on the way stops the push (unexpected contact)
            # after it moved the part, and an end-on alternative would move both as one.
            return r, f
        if f > best_free:
            best, best_free = r, f
    if best_free < config.pre_contact + 0.02:
        return planned, 0.0
    return best, best_free
