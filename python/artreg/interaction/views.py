"""Explanations of a pair's view at rest: pure functions of the parts' models and the points.

A pair observer (:class:`~artreg.interaction.observer.PairObserver`) tracks each part with
its own one-view model, and one-view models fail in known ways: a near-symmetric part fits a
wrong turn as well as the right one, a part mostly hidden under the other rolls onto its side
to fit the surface a turned lid uncovers, a part that stayed drifts at rest. So each view at
rest is also explained by simpler hypotheses -- "this part stayed", "the pair kept its
relative pose", "the pair kept its relative orientation", "every part stands on the table
(or on the other part, the pair tipped as one)" -- and the simplest that fits the view's
points as well as the tracked poses is kept. Each hypothesis test here takes the models
(:class:`PartModels`), the poses and the points, and returns a decision; none reads or
changes an observer, so each is tested on constructed scenes (tests/test_interaction_views.py).

The world frame's z axis is the vertical (the robot's base frame, ROS REP 103): parts stand
on a horizontal support and turn about the vertical when pushed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3

__all__ = [
    "FirstView",
    "PartModels",
    "ViewConfig",
    "carried_off",
    "covered",
    "hidden_in",
    "look_alikes",
    "relative",
    "resting_part",
    "simplest",
    "stayed",
    "stood_up",
    "uncovered",
    "upright",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ViewConfig:
    """Thresholds of the explanations of a view at rest (lengths in m, angles in degrees).

    Attributes
    ----------
    fit_margin : float
        A simpler hypothesis is kept when its fit (mean truncated distance) is at most this
        fraction worse than the tracked poses' (:func:`simplest`).
    still_slack : float
        A part's old pose fits its points "as well" as its tracked pose with this much slack
        besides `fit_margin` (:func:`stayed`, :func:`carried_off`).
    part_slack : float
        A hypothesis must also fit each part's own points within twice `fit_margin` plus this
        of its tracked pose's fit (:func:`simplest`).
    max_tilt : float
        A part tracked tilted further than this from its start is stood up again
        (:func:`upright`). Upright parts are tracked within 0.1-1.3 degrees of the vertical
        (side hinges, seeds 0-19); a base tracked 9.8 degrees tilted put a hinge axis 7.6
        degrees off (stacked seed 12), a lid tracked 7.7 degrees tilted once was upright.
    max_tip : float
        A part tracked tipped by at most this, fitting clearly better than upright, is
        tipped indeed (a pushed pair leaning over); beyond lie the 60-120 degree rolls of a
        mostly hidden part's one-view model (:func:`upright`).
    carried_turn, carried_shift : float
        A hypothesis that carries a part further than these from its pose at the last view
        at rest is a different explanation from "it stayed" (:func:`carried_off`).
    unexplained_fit : float
        A view at rest whose points lie farther than this (mean truncated distance) from the
        parts' models at their tracked poses is not explained: the pair fell over or left the
        view. Over 40 seeds a class (stacked 120) every view at rest of a pair left standing
        fits within 4.5 mm, each of six pairs knocked over 8.0 mm or worse.
    top_band, square : float
        Model points this close below the highest are the top face, and a top face whose
        sides differ by less than `square` is square (:func:`look_alikes`).
    hidden_depth, hidden : float
        A point is covered in a depth image when the surface seen at its pixel is this much
        nearer; a part is taken as covered when this fraction of its points in the image are
        (:func:`uncovered`).
    under : float
        A point with a point of the other part's first frames this near horizontally, higher
        by `hidden_depth`, lay under it (the observer leaves such points out).
    """

    fit_margin: float = 0.1
    still_slack: float = 2e-4
    part_slack: float = 5e-4
    max_tilt: float = 8.0
    max_tip: float = 45.0
    carried_turn: float = 1.0
    carried_shift: float = 2e-3
    unexplained_fit: float = 0.006
    top_band: float = 0.005
    square: float = 0.01
    hidden_depth: float = 0.01
    hidden: float = 0.8
    under: float = 0.005

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


@dataclass
class PartModels:
    """Each part's model (part frame), its kd-tree, its start pose, and the fit settings.

    Attributes
    ----------
    models : list of (M_i, 3) float64
        Model points in each part's frame.
    starts : list of (4, 4) float64
        Each part's ``world_T_part`` at the start (its vertical is the start's).
    gate : float
        Distances are truncated at this (m): the trackers' gate.
    min_points : int
        A part seen by fewer points than this is not judged by them.
    """

    models: list[Array]
    starts: list[Array]
    gate: float
    min_points: int
    trees: list[Any] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from scipy.spatial import cKDTree

        if len(self.models) != len(self.starts):
            raise ValueError("models and starts must have one entry per part")
        self.trees = [cKDTree(m) for m in self.models]

    def part_fit(self, i: int, T: Array, pts: Array) -> float:
        """Mean distance of part `i`'s points to its model at pose `T`, truncated at the gate
        (0.0 for no points)."""
        if not len(pts):
            return 0.0
        local = (pts - T[:3, 3]) @ T[:3, :3]
        d = self.trees[i].query(local, distance_upper_bound=self.gate)[0]
        return float(np.minimum(d, self.gate).mean())

    def fit(self, poses: Sequence[Array], segs: Sequence[Array]) -> float:
        """Mean distance of every part's points to its model, truncated at the gate."""
        d = [
            np.minimum(
                tree.query((pts - T[:3, 3]) @ T[:3, :3], distance_upper_bound=self.gate)[0],
                self.gate,
            )
            for tree, T, pts in zip(self.trees, poses, segs, strict=True)
        ]
        return float(np.concatenate(d).mean())

    def inlier_fraction(self, i: int, T: Array, pts: Array) -> float:
        """Fraction of part `i`'s points within the gate of its model at pose `T`."""
        local = (pts - T[:3, 3]) @ T[:3, :3]
        return float(np.mean(self.trees[i].query(local)[0] < self.gate))

    def shift_fit(self, poses: Sequence[Array], i: int, own: Array, steps: int = 20) -> list[Array]:
        """`poses` with part `i`'s translation refined, its rotation held (point-to-point
        steps until a step moves it less than 0.1 mm: nearest-point matches slide slowly
        along faces); `poses` unchanged when fewer than `min_points` points match."""
        T = np.array(poses[i], dtype=np.float64)
        model = self.models[i]
        for _ in range(steps):
            local = (own - T[:3, 3]) @ T[:3, :3]
            d, idx = self.trees[i].query(local, distance_upper_bound=self.gate)
            ok = d < self.gate
            if ok.sum() < self.min_points:
                return list(poses)
            step = (own[ok] - (model[idx[ok]] @ T[:3, :3].T + T[:3, 3])).mean(axis=0)
            T[:3, 3] += step
            if np.linalg.norm(step) < 1e-4:
                break
        out = list(poses)
        out[i] = T
        return out


@dataclass
class FirstView:
    """The frame the parts' models were made from, and each part's points in it (world).

    Surface a model never saw (a base's top under the lid at the start, uncovered when the
    lid turns) has no model points to match: fitted anyway, it pulls the part's pose until
    some model surface covers it -- a base tracked 16-102 degrees off (stacked seeds 28, 44,
    46, 55, 77). :meth:`seen_first` leaves such points out of a part's update.
    """

    frame: Any
    clouds: list[Array]
    trees: list[Any] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from scipy.spatial import cKDTree

        self.trees = [cKDTree(c[:, :2]) if len(c) else None for c in self.clouds]

    def under_other(self, i: int, pts: Array, cfg: ViewConfig) -> NDArray[np.bool_]:
        """Which world points of part `i` lay under the other part at the start: hidden in
        the first frame, with a point of the other part's first points within `under`
        horizontally and higher by `hidden_depth`."""
        tree, z = self.trees[1 - i], self.clouds[1 - i][:, 2]
        if tree is None:
            return np.zeros(len(pts), dtype=bool)
        d, idx = tree.query(pts[:, :2], distance_upper_bound=cfg.under)
        above = d < cfg.under
        above[above] = z[idx[above]] > pts[above, 2] + cfg.hidden_depth
        if above.any():
            above &= hidden_in(self.frame, pts, cfg.hidden_depth)[1]
        return above

    def seen_first(self, i: int, pts: Array, cfg: ViewConfig, min_points: int) -> Array:
        """Part `i`'s points but those under the other part at the start (:meth:`under_other`);
        all of them when fewer than `min_points` would be left.

        Only surface under the other part is left out: side by side, a part that slid shows
        surface the other hid from the camera's slant in the first frame where its model did
        see some (leaving out every point the first frame hid, slides of seeds 0-39 had axes
        1.30 / 4.07 degrees off, mean / max, and one type wrong; leaving out those under the
        other part, 1.08 / 3.42 and none wrong).
        """
        if len(pts) < min_points:
            return pts
        keep = ~self.under_other(i, pts, cfg)
        return pts[keep] if keep.sum() >= min_points else pts


def relative(poses: Sequence[Array]) -> Array:
    """``part1_T_part2`` from the two parts' poses."""
    return se3.inverse(poses[0]) @ poses[1]


def stayed(
    m: PartModels, cfg: ViewConfig, poses: list[Array], rest: Sequence[Array], segs: Sequence[Array]
) -> list[Array]:
    """Each part at its pose of the last view at rest (`rest`), where that fits its own
    points as well as the tracked pose (within `fit_margin`, plus `still_slack`).

    A part the action did not move should not move in the track. A part mostly hidden (a base
    under a lid that turned on its pin) is tracked from a few points whose visible outline
    changes with the lid, and its track could drift by tens of degrees at rest; scored on its
    own points (not diluted by the other part's many), its old pose tells whether it stayed.
    """
    if len(rest) != len(poses):
        return poses
    out = list(poses)
    for i, (T, old, pts) in enumerate(zip(poses, rest, segs, strict=True)):
        if len(pts) < m.min_points:
            continue
        now, then = m.part_fit(i, T, pts), m.part_fit(i, old, pts)
        if then <= now * (1.0 + cfg.fit_margin) + cfg.still_slack:
            out[i] = old
    return out


def carried_off(
    m: PartModels,
    cfg: ViewConfig,
    h: Sequence[Array],
    poses: Sequence[Array],
    rest: Sequence[Array],
    segs: Sequence[Array],
) -> bool:
    """Hypothesis `h` moves a part whose points fit its pose at the last view at rest as
    well as (within `fit_margin`, plus `still_slack`) the pose `h` carries it to.

    A push on one part moves the other only through the joint, so "the other part stayed" is
    the physical default, and its points still fitting its old pose are evidence for it. A
    part seen by few points (a cube base under a lid) fits "carried round with the turned
    lid" as well as "stayed"; without this preference the rigid explanation, tried first as
    the simplest, wins and a real hinge turn is read as no motion. Only parts `h` carries
    (``h[i] is not poses[i]``) by more than `carried_turn` / `carried_shift` from their old
    pose are checked. A part with fewer than `min_points` points in view is carried off by
    any such `h`: nothing seen says it moved (stacked seed 7: a cube base wholly under a lid
    that turned 69 degrees was carried round with it, and tracked 69 degrees off after).
    """
    if len(rest) != len(poses):
        return False
    for i, (T, pts) in enumerate(zip(h, segs, strict=True)):
        if T is poses[i]:
            continue
        old = rest[i]
        d = se3.minus(np.asarray(T), old)
        turn, shift = np.degrees(np.linalg.norm(d[3:])), np.linalg.norm(T[:3, 3] - old[:3, 3])
        if turn <= cfg.carried_turn and shift <= cfg.carried_shift:
            continue
        if len(pts) < m.min_points:
            return True  # nothing seen of it says it moved: it stayed
        then, there = m.part_fit(i, old, pts), m.part_fit(i, np.asarray(T), pts)
        if then <= there * (1.0 + cfg.fit_margin) + cfg.still_slack:
            return True
    return False


def simplest(
    m: PartModels,
    cfg: ViewConfig,
    poses: list[Array],
    rest: Sequence[Array],
    refs: Sequence[Array],
    segs: Sequence[Array],
    slide: bool = True,
) -> tuple[list[Array], dict[str, Any]]:
    """The simplest explanation of a view at rest that fits as well as the tracked poses,
    and the fits it was chosen by (``tracked``, ``rigid``, ``slide``, ``chosen``).

    One-view models of near-symmetric parts fit a wrong turn about as well as the right one,
    so after an action a part's tracked orientation can be off by 5-20 degrees -- a relative
    turn that is not there. So the hypotheses "the pair kept its relative pose" (rigid: one
    part carried by the other's tracked pose, each way round) and "the pair kept its relative
    orientation" (a slide: one part's rotation from the other's, its translation refitted)
    are scored against the tracked poses on this view's points (:meth:`PartModels.fit`), and
    the simplest whose fit is within `fit_margin` of the tracked poses' is kept. `refs` are
    the relative poses (``part1_T_part2``) the hypotheses keep: at the start and before the
    last action. Without `slide` only the rigid hypotheses are tried (after a push: a
    symmetric part, such as a cube on a pin, that turned and slid fits "kept its orientation"
    as well as the turn). Before those, a part that stayed goes back to its pose at the last
    view at rest `rest` (:func:`stayed`), and a hypothesis that carries a part away from
    where its points say it stayed is passed over (:func:`carried_off`).
    """
    poses = stayed(m, cfg, poses, rest, segs)
    tracked = m.fit(poses, segs)
    limit = tracked * (1.0 + cfg.fit_margin)
    T1, T2 = poses
    rigid, turned = [], []
    for ref in refs:
        rigid += [[T1, T1 @ ref], [T2 @ se3.inverse(ref), T2]]
        if slide:
            R2, R1 = T2.copy(), T1.copy()
            R2[:3, :3] = T1[:3, :3] @ ref[:3, :3]
            R1[:3, :3] = T2[:3, :3] @ ref[:3, :3].T
            turned += [m.shift_fit([T1, R2], 1, segs[1]), m.shift_fit([R1, T2], 0, segs[0])]
    fits: dict[str, Any] = {"tracked": tracked}
    # Each part's own fit too: a part seen by few points (a base under a lid) barely moves
    # the mean over both, so "it was carried by the other" would pass unseen.
    own = [m.part_fit(i, T, pts) for i, (T, pts) in enumerate(zip(poses, segs, strict=True))]
    own_limit = [f * (1.0 + 2 * cfg.fit_margin) + cfg.part_slack for f in own]
    for name, group in (("rigid", rigid), ("slide", turned)):
        if not group:
            break
        scores = [m.fit(h, segs) for h in group]
        fits[name] = min(scores)
        for k in np.argsort(scores, kind="stable"):
            if scores[k] > limit:
                break
            h = group[k]
            if carried_off(m, cfg, h, poses, rest, segs):
                continue
            if all(
                m.part_fit(i, h[i], pts) <= own_limit[i] or h[i] is poses[i]
                for i, pts in enumerate(segs)
            ):
                fits["chosen"] = name
                return [np.asarray(T) for T in h], fits
    fits["chosen"] = "tracked"
    return poses, fits


def _tilt_only(D: Array) -> Array:
    """The smallest rotation taking the vertical where rotation `D` takes it (no yaw)."""
    z = D[:, 2]
    axis = np.cross([0.0, 0.0, 1.0], z)
    n = np.linalg.norm(axis)
    if n < 1e-12:
        return np.eye(3)
    angle = np.arctan2(n, z[2])
    return se3.exp(np.r_[0.0, 0.0, 0.0, axis / n * angle])[:3, :3]


def stood_up(
    m: PartModels,
    i: int,
    poses: Sequence[Array],
    rest: Sequence[Array],
    pts: Array,
    R: Array,
    j: int | None,
    turns: Sequence[float],
) -> tuple[Array, float]:
    """Part `i`'s best-fitting pose standing on the table (`j` None, `R` the identity) or on
    part `j`, tipped by `R` (world frame), and its fit (:meth:`PartModels.part_fit`).

    The start orientation, tipped by `R` and turned about the support's vertical by the
    tracked yaw or the yaw at the last view at rest (`rest`, if given), each plus `turns`
    (degrees); its position refitted (:meth:`PartModels.shift_fit`) from the tracked one --
    on the table at its start height; on part `j` also from where part `j`'s motion since
    the last view at rest carries it (a tipped-over part's tracked position can be
    centimetres off).
    """
    S, T = m.starts[i], poses[i]
    rest = rest if len(rest) == len(poses) else []
    yaws = []
    for P in (T, *rest[i : i + 1]):
        Dr = R.T @ P[:3, :3] @ S[:3, :3].T
        yaws.append(np.arctan2(Dr[1, 0] - Dr[0, 1], Dr[0, 0] + Dr[1, 1]))
    at = [np.r_[T[:2, 3], S[2, 3]]] if j is None else [T[:3, 3]]
    if j is not None and rest:
        at.append((poses[j] @ se3.inverse(rest[j]) @ rest[i])[:3, 3])
    best, best_fit = T, np.inf
    for yaw in yaws:
        for deg in turns:
            c, s_ = np.cos(yaw + np.radians(deg)), np.sin(yaw + np.radians(deg))
            Z = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
            for p in at:
                U = np.eye(4)
                U[:3, :3], U[:3, 3] = R @ Z @ S[:3, :3], p
                moved = [U if k == i else P for k, P in enumerate(poses)]
                cand = m.shift_fit(moved, i, pts)[i]
                if j is None:
                    cand[2, 3] = S[2, 3]
                f = m.part_fit(i, cand, pts)
                if f < best_fit:
                    best, best_fit = cand, f
    return best, best_fit


def upright(
    m: PartModels,
    cfg: ViewConfig,
    poses: list[Array],
    rest: Sequence[Array],
    segs: Sequence[Array],
    turns: Sequence[float],
) -> list[Array]:
    """Parts tracked tilted by more than `max_tilt` from their start, stood up again -- on
    the table, or on the other part when that one is confidently tipped; `poses` itself
    (the same list) when nothing changes.

    Every part rests on the table (or on the part under it) and is pushed or pulled across
    it, so it turns only about the vertical of what it stands on. A tilt beyond `max_tilt` is
    mostly a tracking failure: a part mostly hidden under another is tracked from a strip of
    side face, and its one-view model rolls onto its side to fit the points a turned lid
    uncovers (60-120 degrees, seen in stacked trials). Such a part gets the best-fitting
    upright pose (:func:`stood_up` with `turns`).

    But a push can tip a whole pair over (stacked seed 4: the pair leant 26 degrees; the
    lid's tilt was tracked within 0.1 degree, the hidden base's 20 degrees further). A part
    is *confidently tipped* when its tilt is at most `max_tip` and its tracked pose fits its
    own points clearly better (`fit_margin` plus `still_slack`) than its best upright pose.
    Every joint here keeps the parts' verticals together (pins and hinges are vertical,
    slides horizontal), so the pair tipped as one: the hypothesis "tipped with part j" keeps
    part j's pose and leaves each other part as tracked within `max_tilt` of j's vertical, or
    stands it up on j. It replaces "upright" (every part tilted beyond `max_tilt` stood up on
    the table; smaller tilts are left as tracked for the joint fit to see) only when it fits
    all the points clearly better, by `fit_margin` -- a hidden base's tilt is not evidence
    enough to tip a well-seen lid (stacked seed 6: a 24 degree base fitting 3.4 mm on 33
    points, its upright lid 1.5 mm on 920).
    """
    cos_tilt = np.cos(np.radians(cfg.max_tilt))
    tilted = {}  # part -> (its tilt since the start, its best pose on the table, fit)
    for i, (T, pts) in enumerate(zip(poses, segs, strict=True)):
        D = T[:3, :3] @ m.starts[i][:3, :3].T  # world-frame rotation since the start
        if D[2, 2] < cos_tilt and len(pts) >= m.min_points:
            tilted[i] = (D, *stood_up(m, i, poses, rest, pts, np.eye(3), None, turns))
    if not tilted:
        return poses
    ratios = {}
    for i, (D, _, on_table) in tilted.items():
        fit = m.part_fit(i, poses[i], segs[i])
        tip = np.degrees(np.arccos(np.clip(D[2, 2], -1.0, 1.0)))
        if tip <= cfg.max_tip and fit * (1.0 + cfg.fit_margin) + cfg.still_slack < on_table:
            ratios[i] = fit / on_table
    table = list(poses)  # the pair upright: every tilted part stood on the table
    for i, (_, best, _) in tilted.items():
        table[i] = best
    out, out_fit = table, m.fit(table, segs)
    for j in sorted(ratios, key=ratios.__getitem__):
        R = _tilt_only(tilted[j][0])
        tipped = list(poses)
        for i, (T, pts) in enumerate(zip(poses, segs, strict=True)):
            D = T[:3, :3] @ m.starts[i][:3, :3].T
            if i == j or len(pts) < m.min_points:
                continue
            if (R.T @ D)[2, 2] < cos_tilt:
                tipped[i] = stood_up(m, i, poses, rest, pts, R, j, turns)[0]
        fit = m.fit(tipped, segs)
        if fit * (1.0 + cfg.fit_margin) < out_fit:
            out, out_fit = tipped, fit
    return out


def hidden_in(
    frame: Any, points: Array, margin: float
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Per world point: whether it falls inside `frame`'s image, and whether its pixel there
    sees a valid surface nearer than the point by more than `margin` (hidden behind it)."""
    C = se3.inverse(frame.world_T_camera)
    q = points @ C[:3, :3].T + C[:3, 3]
    k = frame.intrinsics
    z = np.maximum(q[:, 2], 1e-9)
    u = np.rint(k.fx * q[:, 0] / z + k.cx).astype(np.int64)
    v = np.rint(k.fy * q[:, 1] / z + k.cy).astype(np.int64)
    inside = (q[:, 2] > 0) & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    hidden = np.zeros(len(points), dtype=bool)
    d = frame.depth[v[inside], u[inside]]
    hidden[inside] = (d > 0) & (d < z[inside] - margin)
    return inside, hidden


def covered(frame: Any, points: Array, margin: float) -> float:
    """Fraction of world `points` inside `frame`'s image whose pixel sees a surface nearer
    than the point by more than `margin` (0.0 when none falls in the image)."""
    inside, hidden = hidden_in(frame, points, margin)
    return float(hidden[inside].mean()) if inside.any() else 0.0


def uncovered(
    m: PartModels,
    cfg: ViewConfig,
    poses: Sequence[Array],
    rest: Sequence[Array],
    segs: Sequence[Array],
    frame: Any,
    first: Any,
    min_inlier_fraction: float,
) -> list[int]:
    """The parts whose points are surface their model never saw, uncovered where the part
    stayed while the surface it did see got covered: they go back to `rest` (their poses at
    the last view at rest). `frame` is this view's RGB-D frame, `first` the one the models
    were made from.

    A part's model is what the start frames saw of it. A base under a lid is seen as a strip
    of side face; when the lid turns on its pin it covers that strip and uncovers another
    stretch of the base, centimetres from any model point (stacked seed 10: none of the
    base's 92 points within the gate of its 45-point model where it stayed). The tracker then
    slides the model onto the new points (68 mm off), and the hinge fit sees a base that
    moved. Three tests, all on the depth images, say "it stayed and the view of it changed":
    at the old pose (1) fewer than `min_inlier_fraction` of the part's points are within the
    gate of its model; (2) at least `hidden` of its model points that fall in the image lie
    behind the surface seen now (by `hidden_depth`: something nearer covers them); and (3) at
    least `hidden` of its points, carried by the old pose into the first frame, lay behind
    the surface seen there (covered then, so the model could not have them). A part that
    moved leaves its old place open to the camera, failing (2).
    """
    out = []
    for i, (T, old, pts) in enumerate(zip(poses, rest, segs, strict=True)):
        if len(pts) < m.min_points or T is old:
            continue
        if m.inlier_fraction(i, old, pts) >= min_inlier_fraction:
            continue
        S = m.starts[i]
        model_now = m.models[i] @ old[:3, :3].T + old[:3, 3]
        seen_first = ((pts - old[:3, 3]) @ old[:3, :3]) @ S[:3, :3].T + S[:3, 3]
        if (
            covered(frame, model_now, cfg.hidden_depth) >= cfg.hidden
            and covered(first, seen_first, cfg.hidden_depth) >= cfg.hidden
        ):
            out.append(i)
    return out


def look_alikes(m: PartModels, cfg: ViewConfig) -> list[Array]:
    """Per part, the part-frame transforms (identity first) to poses its one-view model fits
    as well as the true one: turns about the vertical through its top face's centre, by 180
    degrees, and by 90 and 270 too when the top face is square (a cube).

    Read off the model at its start pose (its vertical is fixed in the part frame while the
    part stands on the table); sides differing by less than `square` are square.
    """
    out = []
    for model, T in zip(m.models, m.starts, strict=True):
        world = model @ T[:3, :3].T + T[:3, 3]
        top = world[world[:, 2] > world[:, 2].max() - cfg.top_band]
        lo, hi = top[:, :2].min(axis=0), top[:, :2].max(axis=0)
        centre = np.r_[(lo + hi) / 2, 0.0]
        square = abs((hi - lo)[0] - (hi - lo)[1]) < cfg.square
        alts = [np.eye(4)]
        for deg in (90.0, 180.0, 270.0) if square else (180.0,):
            W = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(deg)])
            W[:3, 3] = centre - W[:3, :3] @ centre
            alts.append(se3.inverse(T) @ W @ T)
        out.append(np.array(alts))
    return out


def resting_part(clouds: Sequence[Array], support_height: float) -> int | None:
    """Of two parts' start points (world), the one resting on the other, or None.

    The higher-topped part rests on the other when even its lowest point is above half the
    other's top, heights taken above the support plane at `support_height`: a lid's side
    faces end at its base's top, while a taller part standing beside another mostly shows
    side face down to the table. Not always: at side-by-side seeds 20, 31 and 33 of every
    class the taller part's low side face is hidden. The parts' one-view boxes fail elsewhere
    (a base seen as a strip under its lid gets a box that can miss the lid's footprint, and
    neighbours' boxes can overlap), so
    :func:`~artreg.interaction.session.resting_on_other` asks both.
    """
    if len(clouds) != 2 or not all(len(c) for c in clouds):
        return None
    tops = [float(c[:, 2].max()) - support_height for c in clouds]
    upper = int(np.argmax(tops))
    lowest = float(clouds[upper][:, 2].min()) - support_height
    return upper if lowest > tops[1 - upper] / 2 else None
