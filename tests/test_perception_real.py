"""Segmentation of real Kinect frames against hand-labelled boxes (issue 26).

Truth: the laptop's and the small box's extents in each frame, labelled once by hand on the
RGB images (rendered to PNG and read off by eye, to a few pixels; depth and colour are
registered, the data's README). The frames are PCL test data read from
``/work/shared/data/real-kinect`` (``tests/support/real_kinect.py``); the tests skip without
them. Nothing in the pipeline reads these boxes.

Before the depth noise was measured (``artreg.perception.noise``), the laptop came out whole
but the box's top broke into 3-4 fragments.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg.perception import segment_frame
from support import real_kinect

pytest.importorskip("open3d")  # reads the .pcd files

# (first row, last row, first column, last column), inclusive, per frame (oldest first).
BOXES = {
    "laptop": [(142, 320, 130, 378), (140, 318, 124, 370), (131, 310, 120, 368)],
    "box": [(177, 316, 372, 506), (174, 312, 366, 498), (165, 303, 362, 495)],
}
#: Pixels the hand labels may be off by: an object's box grown by this holds its part, shrunk
#: by it holds only its part (the laptop's and the box's boxes overlap by ~6 columns).
SLACK = 8
#: A part of at least this many pixels lying mostly inside an object's box is a fragment of
#: it (~1 % of the laptop's ~37k pixels, ~2 % of the box's ~13k).
MIN_FRAGMENT = 300

PATHS = real_kinect.frame_paths()
pytestmark = pytest.mark.skipif(not PATHS, reason="real Kinect frames not available")


def _inside(rows, cols, box, grow):
    r0, r1, c0, c1 = box
    return (rows >= r0 - grow) & (rows <= r1 + grow) & (cols >= c0 - grow) & (cols <= c1 + grow)


@pytest.fixture(scope="module")
def segmented():
    return [segment_frame(real_kinect.load_frame(p)).labels for p in PATHS]


@pytest.mark.parametrize("index", range(3))
def test_the_laptop_and_the_box_are_one_whole_part_each(segmented, index):
    """Each labelled object is one part: that part lies within the object's box, holds at
    least 95 % of the labelled pixels inside it, and no other part of ``MIN_FRAGMENT`` pixels
    lies mostly inside it; the two objects are different parts."""
    if index >= len(segmented):
        pytest.skip("frame not available")
    labels = segmented[index]
    found = {}
    for name, boxes in BOXES.items():
        box = boxes[index]
        rows, cols = np.nonzero(labels >= 0)
        lab = labels[rows, cols]
        core = _inside(rows, cols, box, -SLACK)
        sizes = np.bincount(lab[core])
        part = int(np.argmax(sizes))
        found[name] = part
        assert sizes[part] >= 0.95 * core.sum(), (name, index, sizes)
        mine = lab == part
        assert _inside(rows[mine], cols[mine], box, SLACK).mean() >= 0.98, (name, index)
        for other in np.flatnonzero(np.bincount(lab) >= MIN_FRAGMENT):
            if other == part:
                continue
            theirs = lab == other
            share = _inside(rows[theirs], cols[theirs], box, 0).mean()
            assert share < 0.5, f"{name} in frame {index}: part {other} is a fragment"
    assert found["laptop"] != found["box"]
