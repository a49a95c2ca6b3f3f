"""The greedy exploration policy: which action next, from the belief (paper Sec. 3.4.2).

Push first. If the pushed part moved alone (a ``"revolute"`` verdict), push the other part to
confirm, in the same world direction (a side hinge opens the same way from either part). If
both moved as one, push the other part the opposite way: a side hinge pushed against its
stop moves as one body, the other way it opens. If pushes cannot decide (rigid or
prismatic), hold part 1 and pull part 2. Then repeat whatever confirms the belief, cheapest
first (pushes), until the belief is final or the action budget is spent.

Directions are world-frame *headings*: the planner turns a heading into the sign of the
pushed part's Vy (``sign(Vy . heading)``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.interaction.belief import KinematicBelief

__all__ = ["Decision", "GreedyPolicy"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Decision:
    """The next action.

    Attributes
    ----------
    kind : {"push", "hold-pull", "stop"}
    part : int
        The part to push, or to pull (the other one is held); -1 for "stop".
    heading : (3,) float64 or None
        World-frame horizontal push heading (pushes only).
    reason : str
        Why, in words (printed by ``artreg explore``).
    """

    kind: Literal["push", "hold-pull", "stop"]
    part: int
    heading: Array | None
    reason: str


def _unit_h(v: ArrayLike, name: str) -> Array:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got shape {a.shape}")
    a = a.copy()
    a[2] = 0.0
    n = float(np.linalg.norm(a))
    if n < 1e-9:
        raise ValueError(f"{name} must have a horizontal component")
    return a / n


class GreedyPolicy:
    """Chooses pushes and hold-pulls for a two-part object.

    Parameters
    ----------
    first : int
        The part pushed first (0 or 1): e.g. the one on top, whose motion tells most.
    heading : (3,) array_like
        The first push's world heading (e.g. away from the pushing arm's base, so its hand
        comes from its own side).
    pull : int
        The part the hold-pull pulls (the other is held): e.g. the one nearer the pulling arm.
    max_actions : int
        Budget; the policy says "stop" when it is spent, final or not. An action recorded
        as not spent (its approach was blocked and nothing moved: the hand never reached the
        part) does not count, but the policy stops after ``2 * max_actions`` actions of
        either kind.
    """

    def __init__(
        self, first: int = 0, heading: ArrayLike = (0.0, 1.0, 0.0), pull: int = 1, max_actions=8
    ) -> None:
        for name, v in (("first", first), ("pull", pull)):
            if v not in (0, 1) or isinstance(v, bool):
                raise ValueError(f"{name} must be 0 or 1, got {v!r}")
        if isinstance(max_actions, bool) or not isinstance(max_actions, int) or max_actions < 1:
            raise ValueError(f"max_actions must be an int >= 1, got {max_actions!r}")
        self.first, self.pull, self.max_actions = first, pull, max_actions
        self.heading = _unit_h(heading, "heading")
        self._headings: list[Array | None] = []
        self._spent: list[bool] = []

    def record(self, decision: Decision, spent: bool = True) -> None:
        """Remember the heading an action used (call once per action, with its decision);
        `spent` False: the action never reached the part (see the class doc)."""
        self._headings.append(None if decision.heading is None else decision.heading.copy())
        self._spent.append(bool(spent))

    @property
    def spent(self) -> int:
        """Actions recorded so far that count against the budget."""
        return sum(self._spent)

    def _history(self, belief: KinematicBelief) -> tuple:
        """The belief's iterations, checked against the recorded actions."""
        if not isinstance(belief, KinematicBelief):
            raise TypeError(f"belief must be a KinematicBelief, got {type(belief).__name__}")
        hist = belief.history
        if len(hist) != len(self._headings):
            raise ValueError(
                f"belief has {len(hist)} iterations but {len(self._headings)} were recorded"
            )
        return hist

    def _budget_spent(self, hist: tuple) -> Decision | None:
        """ "stop" once the budget (or twice its size in attempts) is spent, else None."""
        if self.spent >= self.max_actions:
            return Decision("stop", -1, None, f"budget of {self.max_actions} actions spent")
        if len(hist) >= 2 * self.max_actions:
            return Decision("stop", -1, None, f"{len(hist)} attempts, most of them blocked")
        return None

    def decide(self, belief: KinematicBelief) -> Decision:
        """The next action given the belief so far (its history must match `record` calls)."""
        hist = self._history(belief)
        if belief.final:
            return Decision("stop", -1, None, f"{belief.belief} is final")
        spent = self._budget_spent(hist)
        if spent is not None:
            return spent
        pairs = list(zip(hist, self._headings, strict=True))
        if not pairs:
            return Decision("push", self.first, self.heading, "push first")
        last, h = pairs[-1]
        if last.verdict == "void":
            return self._after_void(pairs)
        b = belief.belief
        pushes = [(it, hh) for it, hh in pairs if it.action == "push" and it.verdict != "void"]
        if b == "revolute":
            revs = [(it, hh) for it, hh in pushes if it.verdict == "revolute"]
            if not revs:
                # Only a pull turned the hinge: push the pulled part the way not yet tried.
                p = [it for it in hist if it.verdict == "revolute"][-1].part
                tried = [hh for it, hh in pushes if it.part == p and hh is not None]
                heading = -tried[-1] if tried else self.heading
                return Decision("push", p, heading, "the pull turned it: push that part")
            r_last, r_h = revs[-1]
            if last.verdict == "revolute":
                return Decision("push", 1 - last.part, r_h, "moved alone: push the other part")
            if last.action == "push" and last.part == r_last.part:
                # The part that turned the hinge moved both this time: the hinge is at a
                # stop, so the other way turns it back.
                assert h is not None
                return Decision("push", last.part, -h, "at a stop: push back")
            return Decision("push", r_last.part, r_h, "confirm the hinge where it opened")
        if not pushes:  # only hold-pulls so far
            return Decision("push", self.first, self.heading, "push")
        p_last, p_h = pushes[-1]
        assert p_h is not None
        if b == "undecided":
            # A part whose pushes were all void twice (its approach blocked, say) is tried.
            voids = Counter(
                it.part for it, _ in pairs if it.action == "push" and it.verdict == "void"
            )
            tried_parts = {it.part for it, _ in pushes} | {p for p, n in voids.items() if n >= 2}
            if len(tried_parts) < 2:
                return Decision("push", 1 - p_last.part, -p_h, "moved as one: push the other")
            return Decision("hold-pull", self.pull, None, "pushes cannot tell: hold and pull")
        if b == "prismatic":
            pulls = [it for it in belief.informative if it.action == "hold-pull"]
            if pulls and pulls[-1].verdict != "prismatic":
                return Decision("hold-pull", self.pull, None, "confirm the slide")
            return Decision("push", 1 - p_last.part, -p_h, "confirm: pushes move both as one")
        # rigid: no relative motion so far; pushes are the cheaper confirmation.
        return Decision("push", 1 - p_last.part, -p_h, "confirm rigid")

    def refine(self, belief: KinematicBelief, why: str, widened: bool = True) -> Decision:
        """One more action for the joint estimate once the type is decided.

        A slide is pulled once more: the part its last sliding pull pulled, pulled again (away
        from the other part, so further along the slide: a second slid view, at twice the
        slide, which the one view after a single pull cannot be checked against). Only one
        such pull: once two pulls have slid it, "stop".

        A hinge is turned further: the part whose push last turned it, pushed the same way
        again (a wider arc fixes the pivot better: the pivot's uncertainty falls as the arc
        grows). If that push just moved both (the hinge at a stop) or did not widen the arc
        seen so far (`widened` False: a part's push direction follows its turned faces, so
        "the same way" can turn it back), the other way. `why` (the uncertainty above its
        target) goes into the reason.
        """
        hist = self._history(belief)
        spent = self._budget_spent(hist)
        if spent is not None:
            return spent
        pairs = list(zip(hist, self._headings, strict=True))
        if belief.belief == "prismatic":
            slid = [it for it in hist if it.action == "hold-pull" and it.verdict == "prismatic"]
            if len(slid) != 1:
                return Decision("stop", -1, None, f"prismatic, {len(slid)} slid views: done")
            if hist[-1].verdict == "void":
                d = self._after_void(pairs)
                return Decision(d.kind, d.part, d.heading, f"{d.reason} ({why})")
            return Decision("hold-pull", slid[0].part, None, f"pull the slide further ({why})")
        revs = [(it, hh) for it, hh in pairs if it.action == "push" and it.verdict == "revolute"]
        if belief.belief != "revolute" or not revs:
            return Decision("stop", -1, None, f"{belief.belief}: nothing to turn further")
        last, h = pairs[-1]
        if last.verdict == "void":
            d = self._after_void(pairs)
            return Decision(d.kind, d.part, d.heading, f"{d.reason} ({why})")
        r_last, r_h = revs[-1]
        if last.action == "push" and last.part == r_last.part:
            assert h is not None
            if last.verdict == "none":
                return Decision("push", last.part, -h, f"at a stop: turn it back ({why})")
            if not widened:
                return Decision("push", last.part, -h, f"the arc did not widen: back ({why})")
        return Decision("push", r_last.part, r_h, f"turn the hinge further ({why})")

    def _after_void(self, pairs: list) -> Decision:
        """The last action told nothing (missed, blocked): vary it, cycling through the options."""
        trailing = []
        for it, hh in reversed(pairs):
            if it.verdict != "void":
                break
            trailing.append((it, hh))
        last, _ = pairs[-1]
        if last.action == "hold-pull":
            if len(trailing) % 2 == 1:
                return Decision("hold-pull", 1 - last.part, None, "pull failed: swap the parts")
            return Decision("push", self.first, self.heading, "pulls failed: push")
        # Vary the pushes of the trailing void run (pulls in it have no heading).
        void_pushes = [(it, hh) for it, hh in trailing if it.action == "push"]
        n = len(void_pushes)
        first_void, h0 = void_pushes[-1]
        assert h0 is not None
        options = [
            (1 - first_void.part, h0, "try the other part"),
            (first_void.part, -h0, "try the other side"),
            (1 - first_void.part, -h0, "try the other part, other side"),
        ]
        part, heading, why = options[(n - 1) % 3]
        return Decision("push", part, heading, f"push told nothing: {why}")
