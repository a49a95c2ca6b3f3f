"""A small seeded scene generator: shapes, one-view visibility, depth-like noise, outliers.

Everything is NumPy and seeded through ``numpy.random.Generator``, so the tracker tests stand
on their own (no simulator). Shapes are sampled uniformly on their surfaces with outward
normals; a camera sees a point when its surface faces the camera and no other part of the
object hides it (hidden-point removal, Katz et al. 2007, on top of back-face culling).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, cKDTree
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]
Sampler = Callable[[np.random.Generator, int], tuple[Array, Array]]


def box(half: tuple[float, float, float]) -> Sampler:
    """A box with half extents ``half``, centred at the origin."""
    h = np.asarray(half, dtype=np.float64)

    def sample(rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        areas = np.array([h[1] * h[2], h[0] * h[2], h[0] * h[1]] * 2)
        face = rng.choice(6, size=n, p=areas / areas.sum())
        axis, sign = face % 3, np.where(face < 3, 1.0, -1.0)
        p = rng.uniform(-1.0, 1.0, size=(n, 3)) * h
        p[np.arange(n), axis] = sign * h[axis]
        normal = np.zeros((n, 3))
        normal[np.arange(n), axis] = sign
        return p, normal

    return sample


def cylinder(radius: float, half_height: float) -> Sampler:
    """A closed cylinder along z, centred at the origin."""

    def sample(rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        side, cap = 2 * np.pi * radius * 2 * half_height, np.pi * radius**2
        on_side = rng.uniform(size=n) < side / (side + 2 * cap)
        phi = rng.uniform(0, 2 * np.pi, size=n)
        z = rng.uniform(-half_height, half_height, size=n)
        r = radius * np.sqrt(rng.uniform(size=n))
        top = np.where(rng.uniform(size=n) < 0.5, 1.0, -1.0)
        p = np.where(
            on_side[:, None],
            np.c_[radius * np.cos(phi), radius * np.sin(phi), z],
            np.c_[r * np.cos(phi), r * np.sin(phi), top * half_height],
        )
        normal = np.where(
            on_side[:, None],
            np.c_[np.cos(phi), np.sin(phi), np.zeros(n)],
            np.c_[np.zeros(n), np.zeros(n), top],
        )
        return p, normal

    return sample


def l_shape(a: float, b: float, t: float, depth: float) -> Sampler:
    """A non-convex L-shaped prism: two slabs (a x t and t x b) joined at a corner, along z."""
    slab1, slab2 = box((a / 2, t / 2, depth / 2)), box((t / 2, b / 2, depth / 2))
    off1, off2 = np.array([a / 2 - t / 2, 0.0, 0.0]), np.array([0.0, b / 2 - t / 2, 0.0])
    centre = (off1 * a * t + off2 * b * t) / (a * t + b * t)

    def sample(rng: np.random.Generator, n: int) -> tuple[Array, Array]:
        out_p, out_n = np.empty((0, 3)), np.empty((0, 3))
        while len(out_p) < n:
            first = rng.uniform(size=2 * n) < a / (a + b)
            p1, n1 = slab1(rng, 2 * n)
            p2, n2 = slab2(rng, 2 * n)
            p = np.where(first[:, None], p1 + off1, p2 + off2)
            nn = np.where(first[:, None], n1, n2)
            # Drop the faces buried inside the other slab.
            inside1 = np.all(np.abs(p - off1) < [a / 2, t / 2, depth / 2 + 1], axis=1)
            inside2 = np.all(np.abs(p - off2) < [t / 2, b / 2, depth / 2 + 1], axis=1)
            keep = np.where(first, ~inside2, ~inside1) | (np.abs(nn[:, 2]) > 0.5)
            keep &= ~(np.all(np.abs(p - off1) < [a / 2 - 1e-9, t / 2 - 1e-9, 1], axis=1) & ~first)
            keep &= ~(np.all(np.abs(p - off2) < [t / 2 - 1e-9, b / 2 - 1e-9, 1], axis=1) & first)
            out_p = np.vstack([out_p, p[keep] - centre])
            out_n = np.vstack([out_n, nn[keep]])
        return out_p[:n], out_n[:n]

    return sample


SHAPES: dict[str, Sampler] = {
    "box": box((0.06, 0.04, 0.025)),
    "cylinder": cylinder(0.035, 0.06),
    "l_shape": l_shape(0.12, 0.09, 0.03, 0.04),
}


def pose(rotvec: Array | list[float], t: Array | list[float]) -> Array:
    """A 4x4 pose from a rotation vector and a translation."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def transform(T: Array, p: Array) -> Array:
    return p @ T[:3, :3].T + T[:3, 3]


def hidden_point_removal(points: Array, camera: Array, exponent: float = 3.0) -> NDArray[np.bool_]:
    """Visible mask by spherical flipping and a convex hull (Katz, Tal and Basri, 2007)."""
    p = points - camera
    norm = np.linalg.norm(p, axis=1, keepdims=True)
    radius = norm.max() * 10**exponent
    flipped = p + 2 * (radius - norm) * p / norm
    hull = ConvexHull(np.vstack([flipped, np.zeros(3)]))
    mask = np.zeros(len(points), dtype=bool)
    mask[hull.vertices[hull.vertices < len(points)]] = True
    return mask


@dataclass
class Scene:
    """One object moving on a smooth random trajectory in front of a fixed camera."""

    sampler: Sampler
    poses: list[Array]
    camera: Array
    model: Array
    rng: np.random.Generator = field(repr=False)

    def view(
        self,
        k: int,
        n: int = 1000,
        sigma: float = 0.001,
        outliers: float = 0.1,
        window: tuple[Array, Array] | None = None,
        isotropic: bool = False,
    ) -> Array:
        """The camera's points of frame ``k``: about ``n`` visible surface points with noise
        ``sigma`` along the viewing ray, a fraction ``outliers`` of them replaced by clutter
        within 10 cm of the object; ``window = (lo, hi)`` keeps only world points inside that
        box (an occluder or the edge of the image); ``isotropic`` draws the noise in every
        coordinate instead (the tracker's own noise model)."""
        T = self.poses[k]
        p, nrm = self.sampler(self.rng, 6 * n)
        w, wn = transform(T, p), nrm @ T[:3, :3].T
        facing = np.einsum("ij,ij->i", wn, self.camera - w) > 0
        w = w[facing]
        w = w[hidden_point_removal(w, self.camera)]
        if window is not None:
            lo, hi = window
            w = w[np.all((w >= lo) & (w <= hi), axis=1)]
        w = w[:n]
        if isotropic:
            w = w + self.rng.normal(0.0, sigma, size=w.shape)
        else:
            ray = (w - self.camera) / np.linalg.norm(w - self.camera, axis=1, keepdims=True)
            w = w + ray * self.rng.normal(0.0, sigma, size=(len(w), 1))
        bad = self.rng.uniform(size=len(w)) < outliers
        w[bad] = T[:3, 3] + self.rng.uniform(-0.1, 0.1, size=(int(bad.sum()), 3))
        return w


def make_scene(
    seed: int,
    shape: str = "box",
    frames: int = 40,
    step: float = 0.002,
    turn: float = 0.015,
    model_points: int = 2000,
    start: Array | None = None,
) -> Scene:
    """A seeded scene: a model of ``model_points`` surface points (part frame = shape frame) and
    ``frames`` poses whose velocity turns smoothly (``step`` m and ``turn`` rad per frame)."""
    rng = np.random.default_rng(seed)
    sampler = SHAPES[shape]
    model, _ = sampler(rng, model_points)
    T = (
        start
        if start is not None
        else pose(rng.normal(0, 0.5, 3), np.array([0.0, 0.0, 0.5]) + rng.normal(0, 0.05, 3))
    )
    phase = rng.uniform(0, 2 * np.pi, size=6)
    poses = [T]
    for k in range(1, frames):
        s = 0.15 * k
        v = step * np.array(
            [np.cos(s + phase[0]), np.sin(s + phase[1]), 0.5 * np.cos(s + phase[2])]
        )
        w = turn * np.array(
            [np.sin(0.7 * s + phase[3]), np.cos(0.5 * s + phase[4]), np.sin(0.9 * s + phase[5])]
        )
        last = poses[-1]
        nxt = np.eye(4)
        nxt[:3, :3] = Rotation.from_rotvec(w).as_matrix() @ last[:3, :3]
        nxt[:3, 3] = last[:3, 3] + v
        poses.append(nxt)
    camera = np.array([0.0, -0.35, 0.9])
    return Scene(sampler, poses, camera, model, rng)


def adi(model: Array, T_gt: Array, T_est: Array) -> float:
    """ADI error (docs/architecture.md, Metrics): mean over model points of the distance to the
    nearest estimated model point."""
    gt, est = transform(T_gt, model), transform(T_est, model)
    d, _ = cKDTree(est).query(gt)
    return float(d.mean())


def translation_error(T_gt: Array, T_est: Array) -> float:
    return float(np.linalg.norm(T_gt[:3, 3] - T_est[:3, 3]))


def rotation_error(T_gt: Array, T_est: Array) -> float:
    return float(Rotation.from_matrix(T_gt[:3, :3].T @ T_est[:3, :3]).magnitude())
