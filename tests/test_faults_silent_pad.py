"""A tactile pad going silent in the middle of a push (issue 10).

The recorder's push scene on the cuboid's end face (``push_scene(face="end")``): the tactile
arm's left pad pushes a red 12 x 7 x 5 cm cuboid along +x, 1.2 cm a frame, beside a still blue
cube, seen by the wrist camera (the pushing arm in view and masked).
The pushed face is where the one-view model has only its extruded outline, and the pad's
contacts match it within a few millimetres, so the tracker fuses them. The frames are
tracked twice by the replay pipeline (segmentation + MultiTracker with the contact points): as
recorded, and with every pad reading nothing (zero force) from frame ``SILENT_FROM`` on, while
the pad is in fact still pushing. The silence must change what the tracker computes (so the pad
was contributing) and nothing else: no exception, no track flagged lost, every part within 1 cm
of the simulator's truth on every frame.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pybullet")
pytest.importorskip("open3d")

from artreg.recording import RecordedFrame
from artreg.robots import TactileReading
from artreg.track import FrameTracker

FRAMES = 9
TOUCH_FROM = 3  # the pad starts 1.5 cm before the face: the first pushes close the gap
SILENT_FROM = 5


def _silenced(frame: RecordedFrame) -> RecordedFrame:
    """The frame as a dead pad reports it: same taxels, no force, no contact."""
    quiet = tuple(
        TactileReading(r.timestamp, r.positions, r.normals, np.zeros_like(r.forces), False)
        for r in frame.tactile
    )
    return replace(frame, tactile=quiet)


@pytest.fixture(scope="module")
def frames() -> list[RecordedFrame]:
    from artreg.sim.recorder import push_scene

    return [f for f, _ in push_scene(frames=FRAMES, face="end")]


def test_a_pad_going_silent_mid_push_leaves_every_track_on_its_object(frames) -> None:
    pressed = [len(f.contact_points()) for f in frames]
    # The fault is real: the pad presses on the cuboid before and after it goes silent.
    assert all(n > 0 for n in pressed[TOUCH_FROM:]), f"contact points per frame: {pressed}"

    faulty = [f if k < SILENT_FROM else _silenced(f) for k, f in enumerate(frames)]
    assert all(len(f.contact_points()) == 0 for f in faulty[SILENT_FROM:])
    healthy, silent = FrameTracker(), FrameTracker()
    for k, (f, g) in enumerate(zip(frames, faulty, strict=True)):
        a, b = healthy.step(f), silent.step(g)
        assert len(b.parts) == 2, f"frame {k}: {b.note}"
        for part in b.parts:
            assert not part.lost, f"frame {k}: a track flagged lost"
            assert part.gt_error is not None and part.gt_error < 0.01, (
                f"frame {k}: {part.gt_error:.4f} m from the simulator's truth"
            )
        same = all(
            np.array_equal(p.world_T_part, q.world_T_part)
            for p, q in zip(a.parts, b.parts, strict=True)
        )
        # Identical until the pad goes silent; after it, the tracker had less to go on.
        assert same == (k < SILENT_FROM), f"frame {k}: silence changed nothing, or too early"


def test_the_push_scene_names_an_unknown_face() -> None:
    from artreg.sim.recorder import push_scene

    with pytest.raises(ValueError, match="face must be 'side' or 'end'"):
        next(push_scene(face="top"))
