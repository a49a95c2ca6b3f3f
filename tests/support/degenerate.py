"""Seeded scenes whose view leaves directions of the pose unobserved, with tactile contacts that
observe them: the covariance consistency and visuo-tactile tests and
``benches/bench_consistency.py``.

Each scene is a model (points on the whole surface, part frame), the true poses and, per
frame, the camera's points (sampled on the part of the surface in view, 1 mm noise in every
coordinate: the tracker's own noise model) and the contacts (1 mm noise). The part frame is
the shape's frame; the first pose is the tracker's start (the truth), unless stated.

* :func:`slab`: the issue's case. A 30 x 30 x 5 cm slab slides 2 mm a frame along x; the
  camera sees a 12 cm window of its top face, so the slide is invisible to depth; eight
  contacts a frame on its +x edge.
* :func:`box_one_face`: a 12 x 8 x 5 cm box seen only from above (its top face; the sides hidden
  by neighbours), sliding and turning in the table plane; contacts on its +x side face.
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


def slab(seed: int, frames: int = 30, touch: bool = True, scene_points: int = 500) -> Sequence:
    """The issue's slab: 30 x 30 x 5 cm, its top face at z = 5 cm on the table, sliding 2 mm a
    frame along x under a camera that sees the 12 x 12 cm window |x|, |y| <= 6 cm of the top
    face; the contacts are 8 points along the +x edge's face (mid-height), 1 mm noise."""
    rng = np.random.default_rng(seed)
    half = np.array([0.15, 0.15, 0.025])
    model = _box_surface(rng, half, 2000)
    poses, clouds, contacts = [], [], []
    for k in range(frames + 1):
        T = _pose([0.0, 0.0, 0.0], [0.002 * k, 0.0, 0.025])
        xy = rng.uniform(-0.06, 0.06, (scene_points, 2))
        clouds.append(_noisy(rng, np.c_[xy, np.full(scene_points, 0.05)]))
        edge = np.c_[np.full(8, 0.15), np.linspace(-0.1, 0.1, 8), np.zeros(8)]
        contacts.append(_noisy(rng, _world(T, edge)) if touch else np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.eye(6)[0])


def box_one_face(seed: int, frames: int = 25, touch: bool = True) -> Sequence:
    """A 12 x 8 x 5 cm box on the table, seen only from above (points on its top face, the
    sides hidden), sliding 1.5 mm a frame along x with a little y and yaw; the contacts are a
    4 x 2 pad on its +x side face."""
    rng = np.random.default_rng(seed)
    half = np.array([0.06, 0.04, 0.025])
    model = _box_surface(rng, half, 2000)
    phase = rng.uniform(0, 2 * np.pi, 2)
    poses, clouds, contacts = [], [], []
    for k in range(frames + 1):
        T = _pose(
            [0.0, 0.0, 0.02 * np.sin(0.2 * k + phase[0])],
            [0.0015 * k, 0.002 * np.sin(0.25 * k + phase[1]), 0.025],
        )
        top = np.c_[rng.uniform(-1, 1, (600, 2)) * half[:2], np.full(600, half[2])]
        clouds.append(_noisy(rng, _world(T, top)))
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


def flat_cylinder(seed: int, frames: int = 30, touch: bool = True, turn: float = 0.01) -> Sequence:
    """The flat cylinder lying with its axis along world z (a spit), turning about it by `turn`
    a frame; the camera sees its round side facing -x in the world (angles 120-240 degrees,
    |z| <= 4 cm: not the flat, which faces +x, nor the ends); the contacts are a 4 x 2 pad on
    the flat."""
    rng = np.random.default_rng(seed)
    model = _flat_cylinder_surface(rng, 3000)
    poses, clouds, contacts = [], [], []
    for k in range(frames + 1):
        T = _pose([0.0, 0.0, turn * k], [0.0, 0.0, 0.3])
        phi = rng.uniform(np.radians(120), np.radians(240), 600)
        z = rng.uniform(-0.04, 0.04, 600)
        clouds.append(_noisy(rng, np.c_[RADIUS * np.cos(phi), RADIUS * np.sin(phi), 0.3 + z]))
        y, zz = np.meshgrid(np.linspace(-0.015, 0.015, 4), [-0.02, 0.02])
        pad = np.c_[np.full(y.size, RADIUS * np.cos(FLAT)), y.ravel(), zz.ravel()]
        contacts.append(_noisy(rng, _world(T, pad)) if touch else np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.eye(6)[5])


def sphere(seed: int, frames: int = 30, radius: float = 0.05) -> Sequence:
    """A sphere turning by 0.02 rad a frame about a seeded axis and drifting 1 mm a frame; the
    camera sees the hemisphere facing it (world -y), so the position is seen and the turn is
    not. ``unseen`` is the rotation axis (its ``w`` part; every turn is unseen)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(4000, 3))
    model = radius * u / np.linalg.norm(u, axis=1, keepdims=True)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    drift = rng.normal(size=3)
    drift *= 0.001 / np.linalg.norm(drift)
    poses, clouds, contacts = [], [], []
    for k in range(frames + 1):
        T = _pose(0.02 * k * axis, np.array([0.0, 0.0, 0.4]) + k * drift)
        d = rng.normal(size=(2400, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        d = d[d[:, 1] < -0.2][:600]
        clouds.append(_noisy(rng, T[:3, 3] + radius * d))
        contacts.append(np.empty((0, 3)))
        poses.append(T)
    return Sequence(model, poses, clouds, contacts, np.r_[0.0, 0.0, 0.0, axis])
