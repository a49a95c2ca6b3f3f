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


def robot_points_mask(
    points: ArrayLike,
    robot_state: object | Sequence[object] | None,
    *,
    margin: float = 0.003,
    viewpoint: ArrayLike | None = None,
) -> NDArray[np.bool_]:
    """Mask of the points on the posed robot link meshes.

    With a ``viewpoint`` (the camera position) this is the paper's projection of the robot
    mesh onto the cloud: a ray is cast from the camera to each point, and a point is the
    robot's when the ray meets a link mesh no more than ``margin`` in front of the point
    (the robot's surface is what the camera saw there). Without one, a point is the robot's
    when it lies within ``margin`` of a mesh (an unsigned distance query; for clouds merged
    from several views). On this machine the ray cast costs ~0.5 us a point and the distance
    query ~3.3 us (``benches/bench_perception.py``).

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

    Returns
    -------
    ndarray of bool, shape (N,)
        True for points on the robot.
    """
    pts = as_points("points", points, allow_empty=True)
    pad = positive("margin", margin)
    view = None if viewpoint is None else as_vector3("viewpoint", viewpoint)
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
    ray = pts[idx] - view
    length = np.linalg.norm(ray, axis=1)
    ray /= np.maximum(length, 1e-12)[:, None]
    rays = np.hstack([np.broadcast_to(view, ray.shape), ray]).astype(np.float32)
    t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    hit[idx] = t_hit < length + pad
    return hit
