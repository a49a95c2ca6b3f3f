"""Removal of the points on the robot bodies (paper Sec. 3.4.1, second step).

The paper projects the robot's meshes, posed by the joint states, onto the cloud and drops
the points they cover. Here each point's distance to the posed link meshes is queried with
Open3D's ``RaycastingScene`` (a BVH over all triangles; measured against alternatives in
``benches/bench_perception.py``) and points closer than a margin are removed. The margin
absorbs depth noise and the difference between collision and visual meshes; only points
inside the meshes' padded bounding boxes are queried, which is most of the saving.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.perception._checks import as_points, positive


def _meshes_of(robot_state) -> list:
    """The posed link meshes of one ``ArmState``, a sequence of them, or of meshes."""
    if robot_state is None:
        return []
    if hasattr(robot_state, "link_meshes"):
        return list(robot_state.link_meshes)
    if hasattr(robot_state, "vertices") and hasattr(robot_state, "faces"):
        return [robot_state]
    if isinstance(robot_state, Iterable):
        out = []
        for item in robot_state:
            out.extend(_meshes_of(item))
        return out
    raise TypeError(
        "robot_state must be an ArmState, a Mesh, or a sequence of them, "
        f"got {type(robot_state).__name__}"
    )


def robot_points_mask(
    points: ArrayLike,
    robot_state: object | Sequence[object] | None,
    *,
    margin: float = 0.008,
) -> NDArray[np.bool_]:
    """Mask of the points within ``margin`` of any posed robot link mesh.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        World-frame points.
    robot_state : ArmState or Mesh or sequence of them, or None
        Anything with ``link_meshes`` (an ``artreg.robots.ArmState``) or posed meshes with
        ``vertices`` (V, 3) and ``faces`` (F, 3) in the world frame. None: no robot.
    margin : float
        Distance in metres under which a point counts as the robot's.

    Returns
    -------
    ndarray of bool, shape (N,)
        True for points on the robot.
    """
    pts = as_points("points", points, allow_empty=True)
    pad = positive("margin", margin)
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
        near |= np.all((pts >= lo) & (pts <= hi), axis=1)
        verts.append(v)
        tris.append(f + offset)
        offset += v.shape[0]
    if not near.any():
        return hit
    import open3d as o3d  # the perception extra; imported late so the module loads without it

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.concatenate(verts).astype(np.float32)),
        o3d.core.Tensor(np.concatenate(tris).astype(np.uint32)),
    )
    query = o3d.core.Tensor(pts[near].astype(np.float32))
    dist = scene.compute_distance(query).numpy()
    hit[near] = dist < pad
    return hit
