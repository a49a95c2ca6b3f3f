"""Tactile contacts at the default ``TrackerConfig``: a contact on a face the camera cannot see
fixes the direction the view leaves open, and without it the error stays within what the
covariance reports. Scenes from ``support/degenerate.py`` (1 mm noise on the camera's points
and the contacts), the tracker started at the truth, over several seeds."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import Tracker, se3
from support import degenerate as dg

SEEDS = range(5)


def _errors(seq: dg.Sequence, touch: bool) -> tuple[np.ndarray, np.ndarray]:
    """The error along the scene's unseen direction at every frame and its reported sd."""
    trk = Tracker(seq.model, seq.poses[0])
    err, sd = [], []
    for k in range(1, len(seq.poses)):
        est = trk.update(seq.clouds[k], seq.contacts[k] if touch else None)
        err.append(se3.minus(seq.poses[k], est.world_T_part) @ seq.unseen)
        sd.append(np.sqrt(seq.unseen @ est.covariance @ seq.unseen))
    return np.abs(err), np.array(sd)


@pytest.mark.parametrize("seed", SEEDS)
def test_contacts_on_the_slab_edge_fix_the_slide_the_camera_cannot_see(seed: int) -> None:
    """The issue's case: a 30 x 30 x 5 cm slab slides 2 mm a frame along x, the camera sees a
    12 cm window of its top face (the slide is invisible to depth), 8 contacts a frame on its
    +x edge, 30 frames, 1 mm noise. With the contacts the x error is at least 10x lower than
    without and under 3 mm at every frame; without them, within 5 reported sigmas."""
    without, sd = _errors(dg.slab(seed, touch=False), touch=False)
    with_touch, _ = _errors(dg.slab(seed), touch=True)
    assert without[-1] > 0.05  # the view alone lets the slab go (6 cm of slide)
    assert with_touch[-1] * 10 <= without[-1], (with_touch[-1], without[-1])
    assert with_touch.max() < 0.003, with_touch.max()
    assert without[-1] <= 5 * sd[-1], (without[-1], sd[-1])


@pytest.mark.parametrize(
    "make",
    [dg.box_one_face, dg.flat_cylinder],
    ids=["box_one_face", "flat_cylinder"],
)
def test_contacts_on_an_unseen_face_fix_what_the_view_leaves_open(make) -> None:
    """A box seen from above through a window that hides its ends (its slide along x unseen)
    with contacts on its +x end face; a cylinder with a flat, turning about its axis, seen on
    its round side, with contacts on the flat (the turn unseen). Over the seeds the contacts
    cut the mean error along the unseen direction at least 5x, and in every seed at least 3x
    (in a seed the view alone can follow part of the turn: seed 4's mean error without
    contacts is under half the others', with them it is the same as theirs)."""
    without, with_touch = [], []
    for seed in SEEDS:
        without.append(_errors(make(seed, touch=False), touch=False)[0].mean())
        with_touch.append(_errors(make(seed), touch=True)[0].mean())
    ratios = np.array(without) / np.array(with_touch)
    assert np.mean(without) >= 5.0 * np.mean(with_touch), ratios
    assert ratios.min() >= 3.0, ratios
