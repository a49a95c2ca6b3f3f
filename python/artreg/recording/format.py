"""The recording format, version 1: a frame as named arrays, and the manifest's schema.

See the package docstring (and docs/recording-format.md) for the layout on disk. This module
only maps a :class:`RecordedFrame` to the arrays of its ``.npz`` file and back, and checks a
manifest; the writer and reader do the file work.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg.recording.frame import RecordedFrame
from artreg.robots.types import CameraIntrinsics, TactileReading

__all__ = [
    "FORMAT_NAME",
    "MANIFEST",
    "SCHEMA_VERSION",
    "CorruptFrameError",
    "check_manifest",
    "decode_frame",
    "encode_frame",
]

FORMAT_NAME = "artreg-recording"
#: Bumped on any change a version-1 reader could misread; readers refuse newer versions.
SCHEMA_VERSION = 1
MANIFEST = "manifest.json"


class CorruptFrameError(ValueError):
    """A frame file that cannot be read or does not follow the schema (readers skip it)."""


def encode_frame(frame: RecordedFrame) -> dict[str, NDArray[Any]]:
    """The arrays stored in a frame's ``.npz`` file (schema version 1).

    Strings are stored as numpy unicode arrays, so files load with ``allow_pickle=False``.
    """
    out: dict[str, NDArray[Any]] = {
        "timestamp": np.array(frame.timestamp, dtype=np.float64),
        "world_T_camera": frame.world_T_camera,
    }
    k = frame.intrinsics
    if k is not None:
        out["intrinsics"] = np.array([k.width, k.height, k.fx, k.fy, k.cx, k.cy], np.float64)
    if frame.has_image:
        out["rgb"], out["depth"] = frame.rgb, frame.depth  # type: ignore[assignment]
    if frame.points is not None:
        out["points"] = frame.points
        if frame.point_colors is not None:
            out["point_colors"] = frame.point_colors
    if frame.tactile:
        r = frame.tactile
        out["tactile_names"] = np.array(frame.tactile_names, dtype=np.str_)
        out["tactile_counts"] = np.array([len(x.positions) for x in r], np.int64)
        out["tactile_timestamps"] = np.array([x.timestamp for x in r], np.float64)
        out["tactile_in_contact"] = np.array([x.in_contact for x in r], np.bool_)
        for key in ("positions", "normals", "forces"):
            out[f"tactile_{key}"] = np.concatenate([getattr(x, key) for x in r])
    if frame.joint_names:
        out["joint_names"] = np.array(frame.joint_names, dtype=np.str_)
        out["joint_positions"] = frame.joint_positions
    if frame.ground_truth:
        out["gt_names"] = np.array(list(frame.ground_truth), dtype=np.str_)
        out["gt_poses"] = np.array(list(frame.ground_truth.values()))
    for name in ("object_ids", "link_ids", "robot_mask"):
        if getattr(frame, name) is not None:
            out[name] = getattr(frame, name)
    return out


def _get(arrays: Any, key: str, file: str, kind: str | None = None) -> NDArray[Any]:
    try:
        arr = arrays[key]
    except KeyError:
        raise CorruptFrameError(f"{file}: missing array {key!r}") from None
    if kind is not None and arr.dtype.kind not in kind:
        raise CorruptFrameError(f"{file}: {key} has dtype {arr.dtype}, expected kind {kind!r}")
    return arr


def decode_frame(arrays: Any, file: str, index: int = -1) -> RecordedFrame:
    """Build a frame from the arrays of its ``.npz`` file (a mapping of name to array).

    Raises
    ------
    CorruptFrameError
        A required array is missing, has the wrong type or shape, or the values break the
        frame's rules (e.g. NaN depth); the message names the file and the array.
    """
    keys = set(arrays.keys()) if hasattr(arrays, "keys") else set(arrays)
    try:
        kw: dict[str, Any] = {
            "timestamp": float(_get(arrays, "timestamp", file, "fiu")),
            "world_T_camera": _get(arrays, "world_T_camera", file, "f"),
            "index": index,
        }
        if "intrinsics" in keys:
            w, h, fx, fy, cx, cy = (float(x) for x in _get(arrays, "intrinsics", file, "f"))
            kw["intrinsics"] = CameraIntrinsics(int(w), int(h), fx, fy, cx, cy)
        if "rgb" in keys or "depth" in keys:
            kw["rgb"] = _get(arrays, "rgb", file, "u")
            kw["depth"] = _get(arrays, "depth", file, "f")
        if "points" in keys:
            kw["points"] = _get(arrays, "points", file, "f")
            if "point_colors" in keys:
                kw["point_colors"] = _get(arrays, "point_colors", file, "f")
        if "tactile_names" in keys:
            names = [str(x) for x in _get(arrays, "tactile_names", file, "U")]
            counts = _get(arrays, "tactile_counts", file, "iu")
            if counts.shape != (len(names),) or np.any(counts < 0):
                raise CorruptFrameError(f"{file}: tactile_counts must be one count per pad")
            stamps = _get(arrays, "tactile_timestamps", file, "f")
            contact = _get(arrays, "tactile_in_contact", file, "b")
            cols = {
                k: _get(arrays, f"tactile_{k}", file, "f")
                for k in ("positions", "normals", "forces")
            }
            total = int(counts.sum())
            for k, v in cols.items():
                if v.shape != (total, 3):
                    raise CorruptFrameError(f"{file}: tactile_{k} must have shape ({total}, 3)")
            cuts = np.cumsum(counts)[:-1]
            split = {k: np.split(v, cuts) for k, v in cols.items()}
            kw["tactile"] = tuple(
                TactileReading(
                    float(stamps[i]),
                    split["positions"][i],
                    split["normals"][i],
                    split["forces"][i],
                    bool(contact[i]),
                )
                for i in range(len(names))
            )
            kw["tactile_names"] = tuple(names)
        if "joint_names" in keys:
            kw["joint_names"] = tuple(str(x) for x in _get(arrays, "joint_names", file, "U"))
            kw["joint_positions"] = _get(arrays, "joint_positions", file, "f")
        if "gt_names" in keys:
            names = [str(x) for x in _get(arrays, "gt_names", file, "U")]
            poses = _get(arrays, "gt_poses", file, "f")
            if poses.shape != (len(names), 4, 4):
                raise CorruptFrameError(f"{file}: gt_poses must have shape ({len(names)}, 4, 4)")
            kw["ground_truth"] = dict(zip(names, poses, strict=True))
        for name in ("object_ids", "link_ids"):
            if name in keys:
                kw[name] = _get(arrays, name, file, "iu")
        if "robot_mask" in keys:
            kw["robot_mask"] = _get(arrays, "robot_mask", file, "b")
        return RecordedFrame(**kw)
    except CorruptFrameError:
        raise
    except (TypeError, ValueError, IndexError) as exc:
        raise CorruptFrameError(f"{file}: {exc}") from None


def check_manifest(manifest: Any, where: str) -> list[dict[str, Any]]:
    """Check a parsed manifest against the schema; return its frame entries.

    Raises
    ------
    ValueError
        Naming the field that is wrong (``format``, ``schema_version``, ``frames[i].file``, ...).
    """
    if not isinstance(manifest, dict):
        raise ValueError(
            f"{where}: the manifest must be a JSON object, got {type(manifest).__name__}"
        )
    if manifest.get("format") != FORMAT_NAME:
        raise ValueError(f"{where}: format must be {FORMAT_NAME!r}, got {manifest.get('format')!r}")
    version = manifest.get("schema_version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise ValueError(f"{where}: schema_version must be an integer, got {version!r}")
    if not 1 <= version <= SCHEMA_VERSION:
        raise ValueError(
            f"{where}: schema_version {version} is not supported (this artreg reads 1 to "
            f"{SCHEMA_VERSION}; a newer artreg wrote it?)"
        )
    frames = manifest.get("frames")
    if not isinstance(frames, list):
        raise ValueError(f"{where}: frames must be a list, got {type(frames).__name__}")
    for i, entry in enumerate(frames):
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: frames[{i}] must be an object")
        file = entry.get("file")
        if not isinstance(file, str) or not file or file.startswith("/") or ".." in file.split("/"):
            raise ValueError(f"{where}: frames[{i}].file must be a relative path, got {file!r}")
        t = entry.get("timestamp")
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            raise ValueError(f"{where}: frames[{i}].timestamp must be a number, got {t!r}")
    metadata = manifest.get("metadata", {})
    if not isinstance(metadata, dict):
        raise ValueError(f"{where}: metadata must be an object")
    return frames
