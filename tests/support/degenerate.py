"""Seeded scenes whose view leaves directions of the pose unobserved, with tactile contacts that
observe them: the covariance consistency and visuo-tactile tests and
``benches/bench_consistency.py``.

Each scene is a model (points on the whole surface, part frame), the true poses and, per
frame, the camera's points (sampled on the part of the surface in view, 1 mm noise in every
coordinate: the tracker's own noise model) and the contacts (1 mm noise). The part frame is
the shape's frame; the first pose is the tracker's start (the truth). With ``walk`` the unseen
directions random-walk with the tracker's default process noise, so the truth is a draw from
the filter's own motion model there and its NEES can be judged on all six directions.

* :func:`slab`: the issue's case. A 30 x 30 x 5 cm slab slides 2 mm a frame along x; the
  camera sees a 12 cm window of its top face, so the slide is invisible to depth; eight
  contacts a frame on its +x edge.
* :func:`box_one_face`: a 12 x 8 x 5 cm box seen only from above through a window that hides
  its ends, sliding along x; contacts on its +x end face.
* :func:`flat_cylinder`: a cylinder (radius 3.5 cm, 12 cm long, axis z) with a flat cut along
  its side, turning about its axis by 0.01 rad a frame; the camera sees its round side (not
  the flat, not the ends), so the turn is invisible to depth; contacts on the flat.
* :func:`sphere`: a 5 cm sphere turning about a fixed axis and drifting; half of it in view:
  its position is seen, its turn is not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]
NOISE = 0.001


@dataclass
class Sequence:
    """A model, its true poses, and per frame the camera's points and the contacts."""

    model: Array
    poses: list[Array]
    clouds: list[Array]
    contacts: list[Array]
    #: The tangent direction ``(v, w)`` the camera cannot see (part frame).
    unseen: Array


def _pose(rotvec: Array | list[float], t: Array | list[float]) -> Array:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def _world(T: Array, p: Array) -> Array:
    return p @ T[:3, :3].T + T[:3, 3]


def _noisy(rng: np.random.Generator, p: Array) -> Array:
    return p + rng.normal(0.0, NOISE, p.shape)


def _box_surface(rng: np.random.Generator, half: Array, n: int) -> Array:
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]] * 2)
    face = rng.choice(6, size=n, p=areas / areas.sum())
    axis, sign = face % 3, np.where(face < 3, 1.0, -1.0)
    p = rng.uniform(-1.0, 1.0, size=(n, 3)) * half
    p[np.arange(n), axis] = sign * half[axis]
    return p


#: The tracker's default process noise per frame (translation m, rotation rad): a random walk
#: of these steps along the unseen directions is a draw from the filter's own motion model.
WALK = (0.003, 0.03)


def _walk(rng: np.random.Generator, frames: int, dims: list[int]) -> list[Array]:
    """Right-tangent increments (6,) per frame: Gaussian with the default process noise on
    `dims`, zero elsewhere."""
    sigma = np.array([WALK[0]] * 3 + [WALK[1]] * 3)
    mask = np.isin(np.arange(6), dims)
    return [rng.normal(0.0, sigma) * mask for _ in range(frames)]


def _se3_exp(xi: Array) -> Array:
    """exp of a right-tangent vector (v, w): rotation exp(w), translation J(w) v."""
    w, v = xi[3:], xi[:3]
    th = np.linalg.norm(w)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    J = (
        np.eye(3)
        if th < 1e-12
        else (np.eye(3) + (1 - np.cos(th)) / th**2 * W + (th - np.sin(th)) / th**3 * W @ W)
    )
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(w).as_matrix()
    T[:3, 3] = J @ v
    return T


def slab(
    seed: int, frames: int = 30, touch: bool = True, scene_points: int = 500, walk: bool = False
) -> Sequence:
    """The issue's slab: 30 x 30 x 5 cm, its top face at z = 5 cm on the table, sliding 2 mm a
    frame along x under a camera that sees the 12 x 12 cm window |x|, |y| <= 6 cm of the top
    face; the contacts are 8 points along the +x edge's face (mid-height), 1 mm noise. With
    `walk` the slab instead random-walks in x, y and yaw (what the window cannot see) with the
    tracker's default process noise."""
    rng = np.random.default_rng(seed)
    half = np.array([0.15, 0.15, 0.025])
    model = _box_surface(rng, half, 2000)
    steps = _walk(rng, frames, [0, 1, 5])
    poses, clouds, contacts = [], [], []
    T = _pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.025])
    for k in range(frames + 1):
        if k > 0:
            T = T @ _se3_exp(steps[k - 1]) if walk else _pose([0.0] * 3, [0.002 * k, 0.0, 0.025])
        xy = rng.uniform(-0.06, 0.06, (scene_points, 2))
        clouds.append(_noisy(rng, np.c_[xy, np.full(scene_points, 0.05)]))
        edge = np.c_[np.full(8, 0.15), np.linspace(-0.1, 0.1, 8), np.zeros(8)]
        contacts.append(_noisy(rng, _world(T, edge)) if touch else np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.eye(6)[0])


def box_one_face(seed: int, frames: int = 25, touch: bool = True) -> Sequence:
    """A 12 x 8 x 5 cm box on the table seen only from above through the window |x| <= 3 cm
    (its top face between its hidden ends; its long sides in view), sliding 1 mm a frame along
    x with a little y and yaw; the contacts are a 4 x 2 pad on its +x end face."""
    rng = np.random.default_rng(seed)
    half = np.array([0.06, 0.04, 0.025])
    model = _box_surface(rng, half, 2000)
    phase = rng.uniform(0, 2 * np.pi, 2)
    poses, clouds, contacts = [], [], []
    for k in range(frames + 1):
        T = _pose(
            [0.0, 0.0, 0.02 * np.sin(0.2 * k + phase[0])],
            [0.001 * k, 0.002 * np.sin(0.25 * k + phase[1]), 0.025],
        )
        top = _world(T, np.c_[rng.uniform(-1, 1, (1500, 2)) * half[:2], np.full(1500, half[2])])
        clouds.append(_noisy(rng, top[np.abs(top[:, 0]) <= 0.03][:600]))
        y, z = np.meshgrid(np.linspace(-0.015, 0.015, 4), [-0.008, 0.008])
        pad = np.c_[np.full(y.size, half[0]), y.ravel(), z.ravel()]
        contacts.append(_noisy(rng, _world(T, pad)) if touch else np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.eye(6)[0])


RADIUS, HALF_LENGTH = 0.035, 0.06
#: The flat's half-angle seen from the axis: it cuts the side at x = R cos(FLAT).
FLAT = np.radians(50.0)


def _flat_cylinder_surface(rng: np.random.Generator, n: int) -> Array:
    """Points uniform on a cylinder along z whose side is cut by the plane x = R cos(FLAT)."""
    c, s = RADIUS * np.cos(FLAT), RADIUS * np.sin(FLAT)
    side = 2 * (np.pi - FLAT) * RADIUS * 2 * HALF_LENGTH
    flat = 2 * s * 2 * HALF_LENGTH
    cap = RADIUS**2 * (np.pi - FLAT + np.sin(FLAT) * np.cos(FLAT))
    out = []
    while sum(len(o) for o in out) < n:
        kind = rng.choice(3, size=n, p=np.array([side, flat, 2 * cap]) / (side + flat + 2 * cap))
        phi = rng.uniform(FLAT, 2 * np.pi - FLAT, n)
        z = rng.uniform(-HALF_LENGTH, HALF_LENGTH, n)
        y = rng.uniform(-s, s, n)
        r = RADIUS * np.sqrt(rng.uniform(size=n))
        a = rng.uniform(0, 2 * np.pi, n)
        top = np.where(rng.uniform(size=n) < 0.5, HALF_LENGTH, -HALF_LENGTH)
        p = np.select(
            [kind[:, None] == 0, kind[:, None] == 1],
            [np.c_[RADIUS * np.cos(phi), RADIUS * np.sin(phi), z], np.c_[np.full(n, c), y, z]],
            np.c_[r * np.cos(a), r * np.sin(a), top],
        )
        out.append(p[(kind != 2) | (p[:, 0] <= c)])
    return np.vstack(out)[:n]


def flat_cylinder(
    seed: int, frames: int = 30, touch: bool = True, turn: float = 0.01, walk: bool = False
) -> Sequence:
    """The flat cylinder lying with its axis along world z (a spit), turning about it by `turn`
    a frame (with `walk`, turning about and sliding along it by a random walk with the default
    process noise instead); the camera sees its round side facing -x in the world (angles
    120-240 degrees, |z - 0.3| <= 4 cm: not the flat, which faces +x, nor the ends); the
    contacts are a 4 x 2 pad on the flat."""
    rng = np.random.default_rng(seed)
    model = _flat_cylinder_surface(rng, 3000)
    steps = np.cumsum([np.zeros(6), *_walk(rng, frames, [2, 5])], axis=0)
    poses, clouds, contacts = [], [], []
    for k in range(frames + 1):
        if walk:  # turning about and sliding along the axis
            T = _pose([0.0, 0.0, steps[k][5]], [0.0, 0.0, 0.3 + steps[k][2]])
        else:
            T = _pose([0.0, 0.0, turn * k], [0.0, 0.0, 0.3])
        phi = rng.uniform(np.radians(120), np.radians(240), 600)
        z = rng.uniform(-0.04, 0.04, 600)
        clouds.append(_noisy(rng, np.c_[RADIUS * np.cos(phi), RADIUS * np.sin(phi), 0.3 + z]))
        y, zz = np.meshgrid(np.linspace(-0.015, 0.015, 4), [-0.02, 0.02])
        pad = np.c_[np.full(y.size, RADIUS * np.cos(FLAT)), y.ravel(), zz.ravel()]
        contacts.append(_noisy(rng, _world(T, pad)) if touch else np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.eye(6)[5])


def sphere(seed: int, frames: int = 30, radius: float = 0.05, walk: bool = False) -> Sequence:
    """A sphere turning by 0.02 rad a frame about a seeded axis and drifting 1 mm a frame
    (with `walk`, turning by a random walk with the default process noise instead); the camera
    sees the hemisphere facing it (world -y), so the position is seen and the turn is not.
    ``unseen`` is the first turn's axis in the part frame (every turn is unseen)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(4000, 3))
    model = radius * u / np.linalg.norm(u, axis=1, keepdims=True)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    drift = rng.normal(size=3)
    drift *= 0.001 / np.linalg.norm(drift)
    steps = _walk(rng, frames, [3, 4, 5])
    poses, clouds, contacts = [], [], []
    T = _pose([0.0] * 3, [0.0, 0.0, 0.4])
    for k in range(frames + 1):
        if k > 0:
            T = T @ _se3_exp(steps[k - 1]) if walk else _pose(0.02 * k * axis, T[:3, 3] + drift)
        d = rng.normal(size=(2400, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        d = d[d[:, 1] < -0.2][:600]
        clouds.append(_noisy(rng, T[:3, 3] + radius * d))
        contacts.append(np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.r_[0.0, 0.0, 0.0, axis])
