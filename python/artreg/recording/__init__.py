"""Recordings: sensor frames on disk, in a plain, versioned format every artreg tool reads.

A recording is a folder::

    run1/
      manifest.json          what the folder holds (below)
      frames/000000.npz      one numpy archive per frame, in time order
      frames/000001.npz
      ...

``manifest.json`` (schema version 1)::

    {"format": "artreg-recording", "schema_version": 1, "artreg_version": "0.1.0",
     "metadata": {...free-form...},
     "frames": [{"file": "frames/000000.npz", "timestamp": 0.0}, ...]}

Each ``.npz`` (loaded with ``allow_pickle=False``; units metres, seconds, newtons; float64
unless said) holds:

================== ============== =========================================================
array              shape / dtype  meaning
================== ============== =========================================================
timestamp          ()             seconds
world_T_camera     (4, 4)         camera pose, OpenCV axes (x right, y down, z forward)
intrinsics         (6,)           width, height, fx, fy, cx, cy (pixels; centres at integers)
rgb                (H, W, 3) u8   colour image           } an RGB-D image, or
depth              (H, W)         metres, 0 = invalid     } a cloud, or both
points             (N, 3)         cloud in the camera frame (finite points only)
point_colors       (N, 3)         RGB in [0, 1] per point (optional)
tactile_names      (P,) str       one entry per tactile pad (all tactile_* optional, together)
tactile_counts     (P,) int64     taxels per pad; the arrays below are the pads concatenated
tactile_timestamps (P,)           seconds
tactile_in_contact (P,) bool
tactile_positions  (T, 3)         world position of each taxel
tactile_normals    (T, 3)         world outward normal of each taxel
tactile_forces     (T, 3)         (normal, shear1, shear2) N on each taxel, pad frame
joint_names        (J,) str       e.g. "tactile/panda_joint1" (optional, with positions)
joint_positions    (J,)           radians or metres
gt_names           (K,) str       simulator truth "<body id>:<link index>" (optional)
gt_poses           (K, 4, 4)      world_T_link of each
object_ids         (H, W) int32   simulator masks: body id, -1 = none (optional)
link_ids           (H, W) int32   link index, -1 = base (optional)
robot_mask         (H, W) bool    pixels on the robot, left out of segmentation (optional)
================== ============== =========================================================

Readers refuse a manifest whose ``format`` is not ``"artreg-recording"`` or whose
``schema_version`` is newer than they know (``ValueError`` naming the field), raise
``FileNotFoundError`` for a missing folder or manifest, and skip (and report) a frame file
that is missing, truncated or breaks the table above. A change that an older reader would
misread bumps ``SCHEMA_VERSION``; adding an optional array does not.

:class:`RecordingWriter` writes, :class:`Recording` reads, :class:`RecordedFrame` is the
frame (also what :mod:`artreg.ros` makes of a bag); ``artreg.sim.recorder`` records the
simulation. Pure numpy: no simulator, no ROS.
"""

from artreg.recording.format import (
    FORMAT_NAME,
    MANIFEST,
    SCHEMA_VERSION,
    CorruptFrameError,
    decode_frame,
    encode_frame,
)
from artreg.recording.frame import RecordedFrame, project_points
from artreg.recording.reader import Recording, SkippedFrame
from artreg.recording.writer import RecordingWriter

__all__ = [
    "FORMAT_NAME",
    "MANIFEST",
    "SCHEMA_VERSION",
    "CorruptFrameError",
    "RecordedFrame",
    "Recording",
    "RecordingWriter",
    "SkippedFrame",
    "decode_frame",
    "encode_frame",
    "project_points",
]
