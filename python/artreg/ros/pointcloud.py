"""``sensor_msgs/PointCloud2`` <-> numpy arrays, vectorised through structured dtypes.

A PointCloud2 is ``height x width`` records of ``point_step`` bytes, rows ``row_step`` bytes
apart, each record holding the named fields at their offsets (padding anywhere), in the byte
order ``is_bigendian`` declares. Decoding builds one numpy structured dtype from the fields
(offsets, ``itemsize = point_step``, that byte order) and views the bytes through it: no
per-point Python. Colour is the PCL convention: a field ``rgb`` or ``rgba`` whose 4 bytes,
read as a uint32 in the message's byte order, are ``0x(AA)RRGGBB`` (declared FLOAT32, the
"packed float", or UINT32), or separate UINT8 fields ``r``, ``g``, ``b``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.robots.types import CameraIntrinsics
from artreg.ros.messages import MessageFactory

__all__ = [
    "DATATYPES",
    "CloudArrays",
    "cloud_dtype",
    "intrinsics_from_organised_cloud",
    "message_bytes",
    "pointcloud2_from_arrays",
    "pointcloud2_to_arrays",
    "structured_from_pointcloud2",
]

Array = NDArray[np.float64]

#: sensor_msgs/PointField datatype -> numpy type code (byte order added per message).
DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_CODES = {v: k for k, v in DATATYPES.items()}


class CloudArrays(NamedTuple):
    """A decoded cloud.

    Attributes
    ----------
    points : ndarray, float64, (N, 3) or (H, W, 3)
        Organised clouds (``height > 1``) keep their grid and their NaN points; unorganised
        ones drop non-finite points.
    colors : ndarray or None
        RGB in [0, 1], the same leading shape as `points`; None without a colour field.
    """

    points: Array
    colors: Array | None


def message_bytes(data: Any) -> NDArray[np.uint8]:
    """A message's ``data`` field as a uint8 array (numpy array, bytes, array.array or list)."""
    if isinstance(data, np.ndarray):
        return data.view(np.uint8).reshape(-1) if data.dtype.itemsize == 1 else data.view(np.uint8)
    try:
        return np.frombuffer(memoryview(data), dtype=np.uint8)
    except TypeError:
        return np.asarray(data, dtype=np.uint8)


def cloud_dtype(fields: Sequence[Any], point_step: int, bigendian: bool) -> np.dtype:
    """The structured dtype of one point record.

    Parameters
    ----------
    fields : sequence of PointField-like (``name``, ``offset``, ``datatype``, ``count``)
    point_step : int
        Record size in bytes (padding included).
    bigendian : bool

    Raises
    ------
    ValueError
        An unknown datatype, a field past ``point_step``, or two fields with one name.
    """
    order = ">" if bigendian else "<"
    names, formats, offsets = [], [], []
    for f in fields:
        if f.datatype not in DATATYPES:
            raise ValueError(f"fields: {f.name!r} has unknown datatype {f.datatype}")
        count = int(f.count) if int(f.count) > 0 else 1
        base = np.dtype(order + DATATYPES[f.datatype])
        if f.offset < 0 or f.offset + base.itemsize * count > point_step:
            raise ValueError(
                f"fields: {f.name!r} (offset {f.offset}, {count} x {base.itemsize} bytes) "
                f"does not fit in point_step {point_step}"
            )
        if f.name in names:
            raise ValueError(f"fields: {f.name!r} appears twice")
        names.append(f.name)
        formats.append(base if count == 1 else (base, (count,)))
        offsets.append(int(f.offset))
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": int(point_step)}
    )


def structured_from_pointcloud2(msg: Any) -> NDArray[Any]:
    """The cloud's records as a structured array of shape (height, width) (a copy).

    Rows are cut to ``width * point_step`` bytes, so ``row_step`` padding is dropped.

    Raises
    ------
    ValueError
        ``data`` shorter than ``height * row_step``, or a ``row_step`` below
        ``width * point_step``; the message names the field.
    """
    h, w = int(msg.height), int(msg.width)
    step, row = int(msg.point_step), int(msg.row_step)
    dtype = cloud_dtype(msg.fields, step, bool(msg.is_bigendian))
    if row < w * step:
        raise ValueError(f"row_step {row} is below width * point_step = {w * step}")
    buf = message_bytes(msg.data)
    if buf.size < h * row:
        raise ValueError(f"data has {buf.size} bytes, height * row_step needs {h * row}")
    rows = buf[: h * row].reshape(h, row)[:, : w * step]
    return np.ascontiguousarray(rows).view(dtype).reshape(h, w)


def _colours(rec: NDArray[Any], bigendian: bool) -> Array | None:
    names = rec.dtype.names or ()
    for key in ("rgb", "rgba"):
        if key in names:
            # The packed float's bits are the colour: reinterpret, never convert the value.
            raw = rec[key]
            if raw.dtype.itemsize != 4:
                raise ValueError(f"fields: {key!r} must be 4 bytes (FLOAT32 or UINT32)")
            bits = raw.view(np.dtype((">" if bigendian else "<") + "u4")).astype(np.uint32)
            rgb = np.stack([(bits >> 16) & 0xFF, (bits >> 8) & 0xFF, bits & 0xFF], axis=-1)
            return rgb.astype(np.float64) / 255.0
    if {"r", "g", "b"} <= set(names):
        rgb = np.stack([rec["r"], rec["g"], rec["b"]], axis=-1).astype(np.float64)
        return rgb / 255.0 if np.issubdtype(rec["r"].dtype, np.integer) else rgb
    return None


def pointcloud2_to_arrays(msg: Any) -> CloudArrays:
    """Decode a PointCloud2 (any object with its fields: rosbags, rclpy, rospy).

    Parameters
    ----------
    msg : sensor_msgs/PointCloud2
        Needs fields ``x``, ``y``, ``z`` (any numeric datatype).

    Returns
    -------
    CloudArrays
        ``points`` float64, (H, W, 3) when organised (``height > 1``, NaN kept), else (N, 3)
        with non-finite points dropped; ``colors`` in [0, 1] or None.

    Raises
    ------
    ValueError
        Missing x/y/z, a bad layout (see :func:`structured_from_pointcloud2`).
    """
    rec = structured_from_pointcloud2(msg)
    names = rec.dtype.names or ()
    missing = [c for c in "xyz" if c not in names]
    if missing:
        raise ValueError(f"fields: the cloud has no {', '.join(missing)} (it has {list(names)})")
    pts = np.stack([rec["x"], rec["y"], rec["z"]], axis=-1).astype(np.float64)
    cols = _colours(rec, bool(msg.is_bigendian))
    if int(msg.height) > 1:
        return CloudArrays(pts, cols)
    pts, cols = pts.reshape(-1, 3), None if cols is None else cols.reshape(-1, 3)
    ok = np.isfinite(pts).all(axis=1)
    if ok.all():
        return CloudArrays(pts, cols)
    return CloudArrays(pts[ok], None if cols is None else cols[ok])


def pointcloud2_from_arrays(
    points: ArrayLike,
    colors: ArrayLike | None = None,
    *,
    frame_id: str,
    stamp_ns: int = 0,
    factory: MessageFactory | None = None,
    dtype: str = "f4",
    bigendian: bool = False,
    padding: int = 0,
    extra: dict[str, ArrayLike] | None = None,
) -> Any:
    """Encode points (and colours) as a PointCloud2 message.

    Parameters
    ----------
    points : array_like, (N, 3) or (H, W, 3)
        An (H, W, 3) grid gives an organised cloud (NaN allowed: ``is_dense`` is then False).
    colors : array_like, same leading shape, RGB in [0, 1], optional
        Stored as the PCL packed float ``rgb``.
    frame_id : str
    stamp_ns : int
        Header stamp, nanoseconds.
    factory : MessageFactory, optional
        Message classes (default ROS 2).
    dtype : {"f4", "f8"}
        Type of x, y, z.
    bigendian : bool
        Byte order of the encoded fields.
    padding : int
        Unused bytes added at the end of each record (exercises ``point_step``).
    extra : dict of str to array_like, optional
        More float fields (one value per point), stored with `dtype`.

    Returns
    -------
    sensor_msgs/PointCloud2 message (``rosbags`` dataclass)
    """
    pts = np.array(points, dtype=np.float64, copy=True)
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        raise ValueError(f"points must have shape (n, 3) or (h, w, 3), got {pts.shape}")
    grid = pts.shape[:-1] if pts.ndim == 3 else (1, pts.shape[0])
    if dtype not in ("f4", "f8"):
        raise ValueError(f"dtype must be 'f4' or 'f8', got {dtype!r}")
    if isinstance(padding, bool) or not isinstance(padding, int) or padding < 0:
        raise ValueError(f"padding must be a non-negative int, got {padding!r}")
    order = ">" if bigendian else "<"
    names, formats = ["x", "y", "z"], [order + dtype] * 3
    cols = None
    if colors is not None:
        cols = np.array(colors, dtype=np.float64, copy=True)
        if cols.shape != pts.shape:
            raise ValueError(f"colors must have shape {pts.shape}, got {cols.shape}")
        names.append("rgb")
        formats.append(order + "u4")  # written as the packed float's bits
    extras = {}
    for key, val in (extra or {}).items():
        arr = np.array(val, dtype=np.float64, copy=True)
        if arr.shape != pts.shape[:-1]:
            raise ValueError(f"extra[{key!r}] must have shape {pts.shape[:-1]}, got {arr.shape}")
        extras[key] = arr
        names.append(key)
        formats.append(order + dtype)
    packed = np.dtype({"names": names, "formats": formats})
    packed_fields = packed.fields
    assert packed_fields is not None  # a dtype built from names always has fields
    offsets = [packed_fields[n][1] for n in names]
    rec_dtype = np.dtype(
        {
            "names": names,
            "formats": formats,
            "offsets": offsets,
            "itemsize": packed.itemsize + padding,
        }
    )
    rec = np.zeros(grid, dtype=rec_dtype)
    flat = pts.reshape(*grid, 3)
    for i, c in enumerate("xyz"):
        rec[c] = flat[..., i]
    if cols is not None:
        c8 = np.clip(np.rint(cols.reshape(*grid, 3) * 255.0), 0, 255).astype(np.uint32)
        rec["rgb"] = (c8[..., 0] << 16) | (c8[..., 1] << 8) | c8[..., 2]
    for key, arr in extras.items():
        rec[key] = arr.reshape(grid)
    f = factory or MessageFactory(2)
    PointField = f.cls("sensor_msgs/msg/PointField")
    code = {n: _CODES[np.dtype(t).str[1:]] for n, t in zip(names, formats, strict=True)}
    code["rgb"] = 7  # FLOAT32: the PCL convention for packed colour
    fields = [
        PointField(name=n, offset=o, datatype=code[n], count=1)
        for n, o in zip(names, offsets, strict=True)
    ]
    return f.make(
        "sensor_msgs/msg/PointCloud2",
        header=f.header(stamp_ns, frame_id),
        height=grid[0],
        width=grid[1],
        fields=fields,
        is_bigendian=bool(bigendian),
        point_step=rec_dtype.itemsize,
        row_step=rec_dtype.itemsize * grid[1],
        data=np.frombuffer(rec.tobytes(), dtype=np.uint8).copy(),
        is_dense=bool(np.isfinite(pts).all()),
    )


def intrinsics_from_organised_cloud(
    points: NDArray[np.float64], tolerance: float = 0.05
) -> CameraIntrinsics | None:
    """The pinhole camera an organised camera-frame cloud was projected from, or None.

    A depth camera's organised cloud (``height > 1``) holds at row ``v``, column ``u`` the
    point ``(x, y, z)`` with ``u = fx x / z + cx`` and ``v = fy y / z + cy``; a least-squares
    line through ``(x / z, u)`` and one through ``(y / z, v)`` over the valid points give the
    intrinsics. A grid that is not a pinhole image (a lidar's rings, points behind the
    sensor) leaves residuals and gives None.

    Parameters
    ----------
    points : ndarray, (H, W, 3)
        The organised cloud (NaN where invalid), camera frame (OpenCV axes).
    tolerance : float
        Largest residual (pixels) of a point against the fitted projection.
    """
    if points.ndim != 3 or points.shape[2] != 3 or min(points.shape[:2]) < 2:
        return None
    h, w = points.shape[:2]
    v, u = np.mgrid[0:h, 0:w]
    z = points[..., 2]
    ok = np.isfinite(points).all(axis=2) & (z > 0)
    if ok.sum() < 3:
        return None
    fit = []
    for ratio, pixel in ((points[..., 0][ok] / z[ok], u[ok]), (points[..., 1][ok] / z[ok], v[ok])):
        if np.ptp(ratio) <= 0:
            return None
        design = np.column_stack([ratio, np.ones_like(ratio)])
        (f, c), *_ = np.linalg.lstsq(design, pixel.astype(np.float64), rcond=None)
        if not (f > 0 and np.abs(design @ (f, c) - pixel).max() <= tolerance):
            return None
        fit.append((float(f), float(c)))
    (fx, cx), (fy, cy) = fit
    return CameraIntrinsics(w, h, fx, fy, cx, cy)
