"""Removal of the points on the robot bodies (paper Sec. 3.4.1, second step).

The paper projects the robot's meshes, posed by the joint states, onto the cloud and drops
the points they cover. Here each point is tested against the posed link meshes with
Open3D's ``RaycastingScene`` (Embree over all triangles): by casting the camera's rays
(the paper's projection of the mesh onto the cloud) or, for clouds without a viewpoint, by
point-to-mesh distance (measured against each other in ``benches/bench_perception.py``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from artreg.perception._checks import as_points, as_vector3, positive


def _meshes_of(robot_state) -> list:
    """The posed link meshes of one ``ArmState``, a sequence of them, or of meshes."""
    if robot_state is None:
        return []
    if hasattr(robot_state, "link_meshes"):
        return list(robot_state.link_meshes)
    if hasattr(robot_state, "vertices") and hasattr(robot_state, "faces"):
        return [robot_state]
    if isinstance(robot_state, Iterable) and not isinstance(robot_state, str | bytes):
        # (A str is iterable, and each of its characters is a str again.)
        out = []
        for item in robot_state:
            out.extend(_meshes_of(item))
        return out
    raise TypeError(
        "robot_state must be an ArmState, a Mesh, or a sequence of them, "
        f"got {type(robot_state).__name__}"
    )


def _coarse_to_fine(
    pixels: NDArray[np.intp], ranges: NDArray[np.float64], cast
) -> NDArray[np.bool_]:
    """Robot mask of image points from rays cast on every other row and column.

    The robot's image is a few large blobs, so the rays are cast at the even pixels
    (a quarter), and a pixel takes their answer when all the samples of the 3x3 block of
    2x2 cells around it (6x6 pixels) agree; only the pixels near a change, or near a sample
    without a point (invalid depth, the table), get their own ray, and so do the pixels amid
    robot samples that are nearer the camera than all of them (``ranges``: something in
    front of the robot, such as the edge of a touched object). It differs from casting every
    ray only where a piece narrower than 2 pixels lies wholly between samples of the other
    kind and, amid robot samples, behind them.
    """
    rc = pixels - pixels.min(axis=0)
    width = int(rc[:, 1].max()) // 2 + 1
    cell = (rc[:, 0] >> 1) * width + (rc[:, 1] >> 1)
    sampled = np.flatnonzero(((rc[:, 0] | rc[:, 1]) & 1) == 0)
    shape = (int(cell.max()) // width + 1, width)
    hit = np.zeros(len(pixels), dtype=bool)
    on = cast(sampled)
    hit[sampled] = on
    # Per coarse cell: 2 a sample on the robot, 1 one off it, 0 no point (so that pixels next
    # to it are cast); the 3x3 minimum and maximum tell whether all samples around agree.
    state = np.zeros(shape, dtype=np.int8)
    state.flat[cell[sampled]] = 1 + on
    nearest = np.full(shape, np.inf)
    nearest.flat[cell[sampled]] = ranges[sampled]
    low = ndimage.minimum_filter(state, size=3, mode="constant", cval=0).ravel()[cell]
    high = ndimage.maximum_filter(state, size=3, mode="constant", cval=0).ravel()[cell]
    nearest = ndimage.minimum_filter(nearest, size=3, mode="nearest").ravel()[cell]
    robot_px = (low == 2) & (ranges >= nearest)
    hit |= robot_px
    rest = ~robot_px & (high != 1)  # high == 1: all samples around are off the robot
    rest[sampled] = False
    todo = np.flatnonzero(rest)
    hit[todo] = cast(todo)
    return hit


def robot_points_mask(
    points: ArrayLike,
    robot_state: object | Sequence[object] | None,
    *,
    margin: float = 0.003,
    viewpoint: ArrayLike | None = None,
    pixels: ArrayLike | None = None,
) -> NDArray[np.bool_]:
    """Mask of the points on the posed robot link meshes.

    With a ``viewpoint`` (the camera position) this is the paper's projection of the robot
    mesh onto the cloud: a ray is cast from the camera to each point, and a point is the
    robot's when the ray meets a link mesh no more than ``margin`` beyond the point
    (the robot's surface is what the camera saw there). Without one, a point is the robot's
    when it lies within ``margin`` of a mesh (an unsigned distance query; for clouds merged
    from several views). With the points' ``pixels`` too, rays are cast on a coarse grid and
    only near the robot's outline at full resolution (``_coarse_to_fine``: a third of the
    rays in the arm scenes). On this machine an occlusion ray costs ~0.2 us CPU and the
    distance query ~1.5 us CPU a point (``benches/bench_perception.py``).

    Parameters
    ----------
    points : array_like, shape (N, 3)
        World-frame points.
    robot_state : ArmState or Mesh or sequence of them, or None
        Anything with ``link_meshes`` (an ``artreg.robots.ArmState``) or posed meshes with
        ``vertices`` (V, 3) and ``faces`` (F, 3) in the world frame. None: no robot.
    margin : float
        Metres. The simulated arm's points lie within 1.8 mm of its collision meshes
        (99.9%) while a touched object's points come as close as the pad; 3 mm keeps >= 97%
        of those in the distance test, and nearly all in the ray test.
    viewpoint : array_like, shape (3,), optional
        Camera position the points were seen from.
    pixels : array_like of int, shape (N, 2), optional
        Distinct (row, column) of each point in the image it was seen in; only with
        ``viewpoint``.

    Returns
    -------
    ndarray of bool, shape (N,)
        True for points on the robot.
    """
    pts = as_points("points", points, allow_empty=True)
    pad = positive("margin", margin)
    view = None if viewpoint is None else as_vector3("viewpoint", viewpoint)
    pix = None
    if pixels is not None:
        if view is None:
            raise ValueError("pixels need a viewpoint")
        pix = np.asarray(pixels)
        if not np.issubdtype(pix.dtype, np.integer):
            raise TypeError(f"pixels must be integers, got dtype {pix.dtype}")
        if pix.shape != (pts.shape[0], 2) or (pix.size and pix.min() < 0):
            raise ValueError(f"pixels must be (N, 2) image indices >= 0, got shape {pix.shape}")
    meshes = _meshes_of(robot_state)
    hit = np.zeros(pts.shape[0], dtype=bool)
    if not meshes or pts.shape[0] == 0:
        return hit
    verts, tris, near = [], [], np.zeros(pts.shape[0], dtype=bool)
    offset = 0
    for m in meshes:
        v = as_points("robot_state mesh vertices", m.vertices, allow_empty=True)
        f = np.asarray(m.faces)
        if v.shape[0] == 0 or f.size == 0:
            continue
        if f.ndim != 2 or f.shape[1] != 3 or f.min() < 0 or f.max() >= v.shape[0]:
            raise ValueError("robot_state mesh faces must have shape (f, 3) and index vertices")
        lo, hi = v.min(axis=0) - pad, v.max(axis=0) + pad
        if view is None:
            near |= np.all((pts >= lo) & (pts <= hi), axis=1)
        verts.append(v)
        tris.append(f + offset)
        offset += v.shape[0]
    if not verts:
        return hit
    if view is not None:
        near[:] = True  # a ray can meet a link whose bounding box its point is outside of
    if not near.any():
        return hit
    import open3d as o3d  # the perception extra; imported late so the module loads without it

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.concatenate(verts).astype(np.float32)),
        o3d.core.Tensor(np.concatenate(tris).astype(np.uint32)),
    )
    idx = np.flatnonzero(near)
    if view is None:
        dist = scene.compute_distance(o3d.core.Tensor(pts[idx].astype(np.float32))).numpy()
        hit[idx] = dist < pad
        return hit

    ray = pts - view
    length = np.sqrt(np.einsum("ij,ij->i", ray, ray))
    # Rays scaled to reach `pad` beyond their point, for an occlusion query (any hit, no
    # hit record): a hit at ray parameter t < 1 is a mesh less than `pad` behind the point.
    ray *= ((length + pad) / np.maximum(length, 1e-12))[:, None]

    def cast(sel: NDArray[np.intp]) -> NDArray[np.bool_]:
        rays = np.empty((len(sel), 6), dtype=np.float32)
        rays[:, :3], rays[:, 3:] = view, ray[sel]
        return scene.test_occlusions(o3d.core.Tensor(rays), tfar=1.0).numpy().astype(bool)

    if pix is None:
        return cast(idx)
    return _coarse_to_fine(pix, length, cast)
