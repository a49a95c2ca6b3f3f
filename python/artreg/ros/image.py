"""``sensor_msgs/Image`` and ``CameraInfo`` <-> numpy images and ``CameraIntrinsics``.

Depth encodings read: ``16UC1`` / ``mono16`` (millimetres), ``32FC1`` and ``64FC1`` (metres);
NaN, inf and non-positive depths become 0.0 (artreg's "invalid"). Colour: ``rgb8``, ``bgr8``,
``rgba8``, ``bgra8``, ``mono8``. Labels: ``32SC1``. Rows may be padded (``step`` larger than
``width * bytes per pixel``); multi-byte pixels follow ``is_bigendian``. Camera intrinsics come
from ``K`` (images are taken as rectified: the distortion ``D`` is not applied).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.robots.types import CameraIntrinsics
from artreg.ros.messages import MessageFactory, field
from artreg.ros.pointcloud import message_bytes

__all__ = [
    "camera_info_from_intrinsics",
    "depth_from_image",
    "image_from_depth",
    "image_from_labels",
    "image_from_rgb",
    "image_pixels",
    "intrinsics_from_camera_info",
    "labels_from_image",
    "rgb_from_image",
]

#: encoding -> (numpy type code, channels)
_ENCODINGS = {
    "16UC1": ("u2", 1),
    "mono16": ("u2", 1),
    "32FC1": ("f4", 1),
    "64FC1": ("f8", 1),
    "32SC1": ("i4", 1),
    "rgb8": ("u1", 3),
    "bgr8": ("u1", 3),
    "rgba8": ("u1", 4),
    "bgra8": ("u1", 4),
    "mono8": ("u1", 1),
}


def image_pixels(msg: Any) -> NDArray[Any]:
    """An Image's pixels as an (H, W) or (H, W, C) array in native byte order (a copy).

    Raises
    ------
    ValueError
        An unknown encoding, a ``step`` below one row of pixels, or too little ``data``.
    """
    enc = str(msg.encoding)
    if enc not in _ENCODINGS:
        raise ValueError(f"encoding {enc!r} is not supported (known: {sorted(_ENCODINGS)})")
    code, ch = _ENCODINGS[enc]
    dt = np.dtype((">" if msg.is_bigendian else "<") + code)
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if step < w * ch * dt.itemsize:
        raise ValueError(f"step {step} is below one row of {enc} pixels ({w * ch * dt.itemsize})")
    buf = message_bytes(msg.data)
    if buf.size < h * step:
        raise ValueError(f"data has {buf.size} bytes, height * step needs {h * step}")
    rows = np.ascontiguousarray(buf[: h * step].reshape(h, step)[:, : w * ch * dt.itemsize])
    px = rows.view(dt).reshape((h, w) if ch == 1 else (h, w, ch))
    return px.astype(dt.newbyteorder("="))


def depth_from_image(msg: Any) -> NDArray[np.float64]:
    """Metric depth (H, W) float64 of a depth Image; invalid pixels 0.0."""
    if str(msg.encoding) not in ("16UC1", "mono16", "32FC1", "64FC1"):
        raise ValueError(f"encoding {msg.encoding!r} is not a depth encoding")
    px = image_pixels(msg).astype(np.float64)
    if str(msg.encoding) in ("16UC1", "mono16"):
        px /= 1000.0
    px[~np.isfinite(px) | (px < 0)] = 0.0
    return px


def rgb_from_image(msg: Any) -> NDArray[np.uint8]:
    """An (H, W, 3) uint8 RGB image from a colour Image (grey for ``mono8``)."""
    enc = str(msg.encoding)
    if enc not in ("rgb8", "bgr8", "rgba8", "bgra8", "mono8"):
        raise ValueError(f"encoding {enc!r} is not a colour encoding")
    px = image_pixels(msg)
    if enc == "mono8":
        return np.repeat(px[..., None], 3, axis=2)
    px = px[..., :3]
    return np.ascontiguousarray(px[..., ::-1] if enc.startswith("bgr") else px)


def labels_from_image(msg: Any) -> NDArray[np.int32]:
    """An (H, W) int32 label image from a ``32SC1`` Image."""
    if str(msg.encoding) != "32SC1":
        raise ValueError(f"encoding {msg.encoding!r} is not 32SC1")
    return image_pixels(msg).astype(np.int32)


def _image(
    px: NDArray[Any], encoding: str, frame_id: str, stamp_ns: int, f: MessageFactory, big: bool
) -> Any:
    code, ch = _ENCODINGS[encoding]
    dt = np.dtype((">" if big else "<") + code)
    arr = np.ascontiguousarray(px, dtype=dt)
    h, w = arr.shape[:2]
    return f.make(
        "sensor_msgs/msg/Image",
        header=f.header(stamp_ns, frame_id),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=int(big),
        step=w * ch * dt.itemsize,
        data=np.frombuffer(arr.tobytes(), dtype=np.uint8).copy(),
    )


def image_from_depth(
    depth: ArrayLike,
    *,
    frame_id: str,
    stamp_ns: int = 0,
    encoding: str = "32FC1",
    factory: MessageFactory | None = None,
    bigendian: bool = False,
) -> Any:
    """A depth Image of (H, W) metres (0 = invalid).

    ``64FC1`` keeps float64 depth exactly (what artreg's own bags use), ``32FC1`` is the ROS
    norm, ``16UC1`` rounds to millimetres.
    """
    d = np.array(depth, dtype=np.float64, copy=True)
    if d.ndim != 2:
        raise ValueError(f"depth must have shape (h, w), got {d.shape}")
    if encoding == "16UC1":
        d = np.clip(np.rint(d * 1000.0), 0, 65535)
    elif encoding not in ("32FC1", "64FC1"):
        raise ValueError(f"encoding must be '16UC1', '32FC1' or '64FC1', got {encoding!r}")
    return _image(d, encoding, frame_id, stamp_ns, factory or MessageFactory(2), bigendian)


def image_from_rgb(
    rgb: ArrayLike, *, frame_id: str, stamp_ns: int = 0, factory: MessageFactory | None = None
) -> Any:
    """An ``rgb8`` Image of an (H, W, 3) uint8 array."""
    a = np.asarray(rgb)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"rgb must be a uint8 (h, w, 3) array, got {a.dtype} {a.shape}")
    return _image(a, "rgb8", frame_id, stamp_ns, factory or MessageFactory(2), False)


def image_from_labels(
    labels: ArrayLike, *, frame_id: str, stamp_ns: int = 0, factory: MessageFactory | None = None
) -> Any:
    """A ``32SC1`` Image of an (H, W) integer label array."""
    a = np.asarray(labels)
    if a.ndim != 2 or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"labels must be an integer (h, w) array, got {a.dtype} {a.shape}")
    return _image(a, "32SC1", frame_id, stamp_ns, factory or MessageFactory(2), False)


def intrinsics_from_camera_info(msg: Any) -> CameraIntrinsics:
    """Pinhole intrinsics from a CameraInfo's ``K`` (ROS 1 ``K`` or ROS 2 ``k``)."""
    K = np.asarray(field(msg, "k"), dtype=np.float64).reshape(-1)
    if K.size != 9:
        raise ValueError(f"k must hold 9 numbers, got {K.size}")
    if not (K[0] > 0 and K[4] > 0):
        raise ValueError(
            f"k has no positive focal lengths ({K[0]}, {K[4]}): camera not calibrated?"
        )
    return CameraIntrinsics(int(msg.width), int(msg.height), K[0], K[4], K[2], K[5])


def camera_info_from_intrinsics(
    k: CameraIntrinsics, *, frame_id: str, stamp_ns: int = 0, factory: MessageFactory | None = None
) -> Any:
    """A CameraInfo for rectified images with intrinsics `k` (no distortion)."""
    if not isinstance(k, CameraIntrinsics):
        raise TypeError(f"k must be a CameraIntrinsics, got {type(k).__name__}")
    f = factory or MessageFactory(2)
    K = np.array([k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0])
    P = np.array([k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = f.make(
        "sensor_msgs/msg/RegionOfInterest",
        x_offset=0,
        y_offset=0,
        height=0,
        width=0,
        do_rectify=False,
    )
    return f.make(
        "sensor_msgs/msg/CameraInfo",
        header=f.header(stamp_ns, frame_id),
        height=k.height,
        width=k.width,
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=K,
        r=np.eye(3).reshape(-1),
        p=P,
        binning_x=0,
        binning_y=0,
        roi=roi,
    )
