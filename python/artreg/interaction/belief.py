"""The kinematic belief kept across exploration iterations (paper Sec. 3.4).

An *iteration* is one action (a push or a hold-pull) together with the observation of the
parts before, during (pushes only: the camera arm stands still) and after it. Each iteration
gives a *verdict* from the relative motion of the two parts it saw (the joint type
``estimate_joint`` chooses for part 2's poses in part 1's frame, the same model selection
as an offline fit; the noise, given the observer's, decides what counts as motion):

* ``"revolute"``: part 2 turned relative to part 1 (for a push: the pushed part moved alone);
* ``"prismatic"``: part 2 slid relative to part 1 without turning;
* ``"none"``: no relative motion (both moved as one, or the held part kept the other still);
* ``"void"``: the action told nothing (no contact, or neither part moved), and is not counted.

The belief is the joint type the verdicts support: the majority of the ``"revolute"`` and
``"prismatic"`` verdicts if there are any; else ``"rigid"`` once a hold-pull has found no
relative motion; else ``"undecided"`` (pushes alone cannot tell rigid from prismatic). A
push's ``"prismatic"`` verdict counts only once a hold-pull has found the slide too: a push
moves a rigid pair, or a pair on a slide pushed across it, as one body, so a slide seen in a
push alone is more likely a part tracked sliding along the other's face (a rigid triangle and
butter pair, rigid seed 10: none, none, then a push read as a 2 cm slide made "prismatic"
final) than the slide; the hold-pull is the action that tests it. An
iteration is *consistent* with a belief when its verdict is the one the belief predicts:
``"revolute"`` for revolute; ``"prismatic"``, or ``"none"`` from a push (a push across a slide
moves both parts), for prismatic; ``"none"`` for rigid. A ``"none"`` verdict is *neutral* for a
revolute belief (a side hinge pushed against its stop moves as one body): it neither counts
nor breaks the run. The belief is *final* once ``consistent`` iterations (default 3, the
paper's count) are consistent with it with no inconsistent one since.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from artreg.interaction.joints import estimate_joint, relative_noise

__all__ = ["BELIEFS", "Iteration", "JointThresholds", "KinematicBelief", "verdict"]

Verdict = Literal["revolute", "prismatic", "none", "void"]
Belief = Literal["undecided", "rigid", "revolute", "prismatic"]
BELIEFS: tuple[str, ...] = ("undecided", "rigid", "revolute", "prismatic")
ACTIONS = ("push", "hold-pull")


@dataclass(frozen=True)
class JointThresholds:
    """When the parts count as having moved at all (the exploration's bookkeeping of an
    action: whether it was informative, or cut short), not how they are joined (the verdict's
    model selection decides that).

    Attributes
    ----------
    min_rotation : float
        Radians: the scale of a turn that counts (a third of it makes an action
        informative). The default, 5 degrees, is well above the tracker's orientation noise
        and well below the ~30+ degrees a 10 cm push turns a hinged part.
    min_translation : float
        Metres: the same for a displacement. The default, 1.5 cm, is a third of the 5 cm
        hold-pull.
    """

    min_rotation: float = float(np.radians(5.0))
    min_translation: float = 0.015

    def __post_init__(self) -> None:
        for name in ("min_rotation", "min_translation"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class Iteration:
    """One action and what it showed.

    Attributes
    ----------
    action : {"push", "hold-pull"}
    part : int
        Index of the part pushed or pulled.
    verdict : {"revolute", "prismatic", "none", "void"}
    rotation : float
        Largest relative rotation seen during the iteration, radians.
    translation : float
        Largest relative displacement of part 2's origin seen, metres.
    belief : str
        The belief after this iteration.
    """

    action: str
    part: int
    verdict: str
    rotation: float
    translation: float
    belief: str


def verdict(
    part1_T_part2: ArrayLike,
    moved: bool = True,
    noise: ArrayLike | None = None,
) -> tuple[Verdict, float, float]:
    """The verdict of one iteration from its relative poses (first = before the action).

    Parameters
    ----------
    part1_T_part2 : (K, 4, 4) array_like
        Part 2 in part 1's frame over the iteration, K >= 2.
    moved : bool
        Whether the action moved anything at all (and touched the part); False gives
        ``"void"``.
    noise : (2,) or (6,) array_like, optional
        The observer's pose noise (:func:`~artreg.interaction.joints.estimate_joint`); two
        views cannot estimate it, so without it the models' prior noise decides.

    Returns
    -------
    verdict, rotation, translation
        The verdict (the model :func:`~artreg.interaction.joints.estimate_joint` chooses;
        rigid is ``"none"``), and the largest relative rotation (rad) and displacement (m).
    """
    est = estimate_joint(part1_T_part2, noise=noise)
    if not moved:
        return "void", est.max_rotation, est.max_translation
    kind: Verdict = "none" if est.type == "rigid" else est.type
    return kind, est.max_rotation, est.max_translation


class KinematicBelief:
    """The belief over how two parts are joined, updated once per iteration.

    Parameters
    ----------
    consistent : int
        Consecutive consistent informative iterations that make the belief final (the
        paper's three).
    thresholds : JointThresholds, optional
        When an action counts as having moved the parts at all (:class:`JointThresholds`).
    noise : (2,) or (6,) array_like, optional
        The observer's pose noise, for the verdicts (:func:`verdict`).
    """

    def __init__(
        self,
        consistent: int = 3,
        thresholds: JointThresholds | None = None,
        noise: ArrayLike | None = None,
    ) -> None:
        if isinstance(consistent, bool) or not isinstance(consistent, (int, np.integer)):
            raise TypeError(f"consistent must be an int, got {type(consistent).__name__}")
        if consistent < 1:
            raise ValueError(f"consistent must be >= 1, got {consistent}")
        if thresholds is not None and not isinstance(thresholds, JointThresholds):
            kind = type(thresholds).__name__
            raise TypeError(f"thresholds must be a JointThresholds, got {kind}")
        self.consistent = int(consistent)
        self.thresholds = thresholds or JointThresholds()
        if noise is not None:
            relative_noise(noise)  # a ValueError naming `noise` now, not at the first verdict
        self.noise = None if noise is None else np.array(noise, dtype=np.float64)
        self._history: list[Iteration] = []

    @property
    def history(self) -> tuple[Iteration, ...]:
        """Every iteration so far, oldest first."""
        return tuple(self._history)

    @property
    def informative(self) -> list[Iteration]:
        """The iterations whose verdict is not ``"void"``."""
        return [it for it in self._history if it.verdict != "void"]

    def update(
        self,
        action: str,
        part: int,
        part1_T_part2: ArrayLike,
        moved: bool = True,
    ) -> str:
        """Add one iteration; return the new belief.

        Parameters
        ----------
        action : {"push", "hold-pull"}
        part : int
            The part acted on.
        part1_T_part2 : (K, 4, 4) array_like
            Part 2 in part 1's frame over the iteration (before, [during], after).
        moved : bool
            False when the action touched nothing or nothing moved (a ``"void"`` iteration).
        """
        if action not in ACTIONS:
            raise ValueError(f"action must be one of {ACTIONS}, got {action!r}")
        if isinstance(part, bool) or not isinstance(part, (int, np.integer)) or part < 0:
            raise ValueError(f"part must be an int >= 0, got {part!r}")
        kind, rot, trans = verdict(part1_T_part2, moved, self.noise)
        self._history.append(Iteration(action, int(part), kind, rot, trans, ""))
        b = self.belief
        self._history[-1] = Iteration(action, int(part), kind, rot, trans, b)
        return b

    @property
    def belief(self) -> str:
        """``"undecided"``, ``"rigid"``, ``"revolute"`` or ``"prismatic"`` (module doc)."""
        its = self.informative
        pulled = any(it.action == "hold-pull" and it.verdict == "prismatic" for it in its)
        counted = [
            v
            for v in (it.verdict for it in its)
            if v == "revolute" or (v == "prismatic" and pulled)
        ]
        moving = Counter(counted)
        if moving:
            top = max(moving.values())
            # Ties: the most recent of the leading verdicts.
            for it in reversed(its):
                if moving.get(it.verdict) == top:
                    return it.verdict
        if any(it.action == "hold-pull" and it.verdict == "none" for it in its):
            return "rigid"
        return "undecided"

    @staticmethod
    def relation(belief: str, it: Iteration) -> str:
        """``"consistent"``, ``"neutral"`` or ``"inconsistent"``: `it` against `belief`.

        A hinge pushed against its stop, or dragged along by its heavier part, moves as one
        body, so a ``"none"`` verdict neither supports nor refutes a revolute belief.
        """
        v, a = it.verdict, it.action
        if v == "void":
            return "neutral"
        if belief == "revolute":
            return {"revolute": "consistent", "none": "neutral"}.get(v, "inconsistent")
        if belief == "prismatic":
            ok = v == "prismatic" or (v == "none" and a == "push")
            return "consistent" if ok else "inconsistent"
        if belief == "rigid":
            return "consistent" if v == "none" else "inconsistent"
        return "inconsistent"

    @property
    def run(self) -> int:
        """Consistent iterations since the last inconsistent one (neutral ones skipped)."""
        b, n = self.belief, 0
        for it in reversed(self.informative):
            r = self.relation(b, it)
            if r == "inconsistent":
                break
            n += r == "consistent"
        return n

    @property
    def final(self) -> bool:
        """The belief is decided and the last `consistent` informative iterations agree."""
        return self.belief != "undecided" and self.run >= self.consistent

    def joint_type(self) -> str:
        """The belief as a joint type (rigid / revolute / prismatic); undecided reads as rigid.

        Undecided means no action produced relative motion, so rigid is the best guess.
        """
        b = self.belief
        return "rigid" if b == "undecided" else b
