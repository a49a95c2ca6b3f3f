"""Taxel arrays on the tactile arm's finger pads, driven by pybullet contact points.

Paper Sec. 4.1: XELA (4 x 4) and Contactile (4 x 6 here) arrays on the fingers, each taxel a
3-axis force. pybullet reports a face contact as a few manifold points, so the taxels a body
covers are found by a short ray per taxel through the face, and the body's total contact
force (normal and friction, summed over its contact points on the face) is spread evenly
over them. A contact that covers no taxel centre (an edge, a corner) is split onto the four
nearest taxels with bilinear weights instead. Either way the total force is kept exactly.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from artreg.robots.types import TactileReading
from artreg.sim._geometry import pose_from_pq

__all__ = ["SAMPLE_STEPS", "PadGeometry", "TactilePad"]

#: Readings (pads and the wrist wrench) average the last this many physics steps (1/60 s at
#: the default 240 Hz): a sensor's sampling window.
SAMPLE_STEPS = 4


@dataclass(frozen=True)
class PadGeometry:
    """Where a pad sits on its finger link, in the link frame.

    Attributes
    ----------
    centre : (3,) float
        Centre of the sensing face.
    normal : (3,) float
        Outward unit normal of the face (towards what the pad touches).
    axis1 : (3,) float
        Unit direction of the pad's rows (shear1); shear2 = normal x axis1.
    shape : (int, int)
        Taxels along axis1 and along axis2.
    size : (float, float)
        Extent of the sensing face along axis1 and axis2, metres.
    """

    centre: tuple[float, float, float]
    normal: tuple[float, float, float]
    axis1: tuple[float, float, float]
    shape: tuple[int, int]
    size: tuple[float, float]

    def frame(self) -> NDArray[np.float64]:
        """``link_T_pad``: columns (normal, axis1, axis2), origin at the face centre."""
        n, a1 = np.asarray(self.normal, float), np.asarray(self.axis1, float)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([n, a1, np.cross(n, a1)])
        T[:3, 3] = self.centre
        return T

    def taxel_coords(self) -> NDArray[np.float64]:
        """(T, 2) taxel centres (along axis1, axis2) in the face plane, row-major."""
        (n1, n2), (s1, s2) = self.shape, self.size
        c1 = ((np.arange(n1) + 0.5) / n1 - 0.5) * s1
        c2 = ((np.arange(n2) + 0.5) / n2 - 0.5) * s2
        return np.stack(np.meshgrid(c1, c2, indexing="ij"), axis=-1).reshape(-1, 2)


class TactilePad:
    """One simulated taxel array (implements ``artreg.robots.TactileSensor``).

    Parameters
    ----------
    client, body_id, link : int
        pybullet client, the arm's body and the finger link carrying the pad.
    geometry : PadGeometry
    clock : callable returning float
        Simulated time for timestamps.
    threshold : float
        Total normal force (N) above which ``in_contact`` is True.
    name : str
    """

    #: Contacts further than this (m) off the face's plane or outside its edges are not on the pad.
    FACE_TOLERANCE = 0.002
    #: Half-length (m) of the ray each taxel casts through the face to find what covers it.
    PROBE_DEPTH = 0.0015

    def __init__(
        self,
        client: int,
        body_id: int,
        link: int,
        geometry: PadGeometry,
        clock: Callable[[], float],
        threshold: float = 0.1,
        name: str = "pad",
    ) -> None:
        self.client, self.body_id, self.link = client, body_id, link
        self.geometry = geometry
        self.name = name
        self.threshold = float(threshold)
        self._clock = clock
        self._link_T_pad = geometry.frame()
        self._coords = geometry.taxel_coords()
        self._window: deque[NDArray[np.float64]] = deque(maxlen=SAMPLE_STEPS)
        self._zeros = np.zeros((self.num_taxels, 3))
        self._covered_by: NDArray[np.int64] | None = None
        self._probe_age = 0

    @property
    def num_taxels(self) -> int:
        """Number of taxels in the array."""
        return len(self._coords)

    def world_T_pad(self) -> NDArray[np.float64]:
        """Pad frame in the world: columns (normal, axis1, axis2), origin at the face centre."""
        s = p.getLinkState(
            self.body_id, self.link, computeForwardKinematics=1, physicsClientId=self.client
        )
        return pose_from_pq(s[4], s[5]) @ self._link_T_pad

    def sample(self, contacts: Sequence[tuple[Any, ...]] | None = None) -> None:
        """Record the taxel forces of the step just simulated (``World`` calls this).

        `contacts` are the arm's contact points of that step, if already queried.
        """
        mine = None if contacts is None else [cp for cp in contacts if cp[3] == self.link]
        if mine is not None and not mine:
            self._window.append(self._zeros)
            self._covered_by = None  # re-probe as soon as something touches again
        else:
            self._window.append(self._forces_now(cps=mine))

    def read(self) -> TactileReading:
        """Per-taxel 3-axis force (pad frame) and world position.

        Forces are the mean over the last ``SAMPLE_STEPS`` physics steps: while an object
        slides, pybullet's contact forces are impulses that come and go from step to step,
        and a real array integrates over its sampling period too.
        """
        T = self.world_T_pad()
        R, o = T[:3, :3], T[:3, 3]
        taxels = o + (self._coords @ R[:, 1:].T)
        if self._window:
            forces = np.mean(self._window, axis=0)
        else:  # nothing simulated yet (e.g. after a teleport): read the contacts as they are
            self._covered_by = None
            forces = self._forces_now(T)
        return TactileReading(
            timestamp=self._clock(),
            positions=taxels,
            normals=np.tile(R[:, 0], (self.num_taxels, 1)),
            forces=forces,
            in_contact=bool(forces[:, 0].sum() > self.threshold),
        )

    def _forces_now(
        self,
        T: NDArray[np.float64] | None = None,
        cps: Sequence[tuple[Any, ...]] | None = None,
    ) -> NDArray[np.float64]:
        """Per-taxel forces (pad frame) from the contacts of the last physics step."""
        T = self.world_T_pad() if T is None else T
        R, o = T[:3, :3], T[:3, 3]
        taxels = o + (self._coords @ R[:, 1:].T)
        forces = np.zeros((self.num_taxels, 3))
        if cps is None:
            cps = p.getContactPoints(
                bodyA=self.body_id, linkIndexA=self.link, physicsClientId=self.client
            )
        if cps:
            c = np.array(
                [(*cp[5], *cp[7], cp[9], cp[10], *cp[11], cp[12], *cp[13], cp[2]) for cp in cps]
            )
            pos, n_b, body = c[:, 0:3], c[:, 3:6], c[:, 15].astype(int)
            # Force on the pad (body A): the normal force along B's normal (B -> A); pybullet's
            # friction forces act on B along their directions, so on A against them.
            f_world = c[:, 6:7] * n_b - c[:, 7:8] * c[:, 8:11] - c[:, 11:12] * c[:, 12:15]
            local = (pos - o) @ R
            f_pad = f_world @ R
            f_pad[:, 0] = -f_pad[:, 0]  # pressing pushes against the outward normal
            (s1, s2), tol = self.geometry.size, self.FACE_TOLERANCE
            on_face = (
                (np.abs(local[:, 0]) <= tol)
                & (np.abs(local[:, 1]) <= s1 / 2 + tol)
                & (np.abs(local[:, 2]) <= s2 / 2 + tol)
            )
            if on_face.any():
                # What covers which taxel changes slowly: ray-probe once per sampling window.
                if self._probe_age >= SAMPLE_STEPS or self._covered_by is None:
                    self._covered_by = self._probe(taxels, R[:, 0])
                    self._probe_age = 0
                self._probe_age += 1
                covered_by = self._covered_by
                for b in np.unique(body[on_face]):
                    mine = on_face & (body == b)
                    covered = covered_by == b
                    if covered.any():
                        # pybullet reports a face contact by a few manifold corners; spread
                        # the body's force evenly over the taxels it actually covers.
                        forces[covered] += f_pad[mine].sum(axis=0) / covered.sum()
                    else:  # an edge or a point: split it onto the nearest taxels
                        self._splat(forces, local[mine, 1:], f_pad[mine])
        return forces

    def _probe(self, taxels: NDArray[np.float64], normal: NDArray[np.float64]) -> NDArray[np.int64]:
        """Body id touching each taxel (-1 for none): a short ray out of the face per taxel."""
        start = taxels - self.PROBE_DEPTH * normal
        end = taxels + self.PROBE_DEPTH * normal
        hits = p.rayTestBatch(start.tolist(), end.tolist(), physicsClientId=self.client)
        ids = np.array([h[0] for h in hits], dtype=np.int64)
        ids[ids == self.body_id] = -1
        return ids

    def _splat(
        self, out: NDArray[np.float64], uv: NDArray[np.float64], f: NDArray[np.float64]
    ) -> None:
        """Add forces `f` at face coordinates `uv` onto the taxel grid, bilinearly."""
        shape, size = self.geometry.shape, self.geometry.size
        idx, frac = [], []
        for k in range(2):
            n = shape[k]
            g = (uv[:, k] + size[k] / 2) / (size[k] / n) - 0.5  # in taxel units
            i0 = np.clip(np.floor(g), 0, max(n - 2, 0)).astype(int)
            idx.append(i0)
            frac.append(np.clip(g - i0, 0.0, 1.0) if n > 1 else np.zeros_like(g))
        n2 = shape[1]
        for di in (0, 1):
            for dj in (0, 1):
                if (di and shape[0] == 1) or (dj and n2 == 1):
                    continue
                w = (frac[0] if di else 1 - frac[0]) * (frac[1] if dj else 1 - frac[1])
                np.add.at(out, (idx[0] + di) * n2 + idx[1] + dj, f * w[:, None])
