"""PartNet-Mobility objects: read an object folder and sample per-link model clouds.

An object folder holds ``mobility.urdf`` (links with visual meshes, joints with limits),
the meshes it names (``textured_objs/*.obj``) and, optionally, ``meta.json`` whose
``model_cat`` names the category. The dataset's terms forbid redistributing it, so this
module only ever reads a folder the user points it at.

Model clouds are sampled on each link's meshes, area-weighted and seeded. PartNet meshes
are assemblies of parts with many faces hidden inside the link; points on those faces are
never seen by a camera and only pull a registration towards the inside, so the default
keeps the *outer* surface: a point is kept if a ray from outside reaches it unobstructed
from at least one of a fixed set of directions (ray casting on the link's own mesh).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

__all__ = [
    "PAPER_CATEGORY",
    "ArticulatedObject",
    "Joint",
    "Link",
    "ModelCloud",
    "Visual",
    "find_objects",
    "link_mesh",
    "load_object",
    "model_clouds",
    "sample_surface",
]

# The paper's four categories under the dataset's ``model_cat`` names: its "blade" objects
# are knives, its "drawer" objects are storage furniture and tables with sliding drawers.
PAPER_CATEGORY: dict[str, str] = {
    "dishwasher": "dishwasher",
    "eyeglasses": "eyeglasses",
    "knife": "blade",
    "blade": "blade",
    "storagefurniture": "drawer",
    "table": "drawer",
    "drawer": "drawer",
}

Surface = Literal["outer", "all"]


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _origin(elem: ET.Element | None) -> np.ndarray:
    """The 4x4 transform of a URDF ``<origin xyz rpy>`` element (identity when absent)."""
    T = np.eye(4)
    if elem is None:
        return T
    T[:3, :3] = _rpy_matrix(np.array(elem.get("rpy", "0 0 0").split(), dtype=float))
    T[:3, 3] = np.array(elem.get("xyz", "0 0 0").split(), dtype=float)
    return T


@dataclass(frozen=True)
class Visual:
    """One visual mesh of a link: ``link_T_visual`` places the mesh (unscaled) in the link."""

    mesh_path: Path
    link_T_visual: np.ndarray
    mesh_scale: np.ndarray


@dataclass(frozen=True)
class Link:
    """A URDF link and its visual meshes (the base link of PartNet objects has none)."""

    name: str
    visuals: tuple[Visual, ...]


@dataclass(frozen=True)
class Joint:
    """A URDF joint; ``lower``/``upper`` are the limits (0 for fixed joints)."""

    name: str
    type: str
    parent: str
    child: str
    parent_T_joint: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float

    @property
    def movable(self) -> bool:
        """Whether the joint moves (revolute, prismatic or continuous)."""
        return self.type in ("revolute", "prismatic", "continuous")

    def value_at(self, fraction: float) -> float:
        """The joint value at ``fraction`` in [0, 1] of its range (the paper's joint value)."""
        return self.lower + float(fraction) * (self.upper - self.lower)


@dataclass(frozen=True)
class ArticulatedObject:
    """An articulated object read from a URDF folder.

    Attributes
    ----------
    name : str
        The folder's name.
    category : str
        Lower-case category (``meta.json``'s ``model_cat``, else the folder name before "_").
    urdf_path : pathlib.Path
        The URDF file.
    scale : float
        Scale applied to every mesh and joint origin (1.0: the dataset's units used as metres).
    links, joints : tuple
        As in the URDF, in file order.
    """

    name: str
    category: str
    urdf_path: Path
    scale: float
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    meta: dict = field(default_factory=dict)

    @property
    def paper_category(self) -> str | None:
        """The paper's category this object belongs to, or None if none."""
        return PAPER_CATEGORY.get(self.category)

    @property
    def movable_joints(self) -> tuple[Joint, ...]:
        """The joints that move, in file order."""
        return tuple(j for j in self.joints if j.movable)

    @property
    def mesh_links(self) -> tuple[Link, ...]:
        """The links that have geometry (the ones a benchmark tracks), in file order."""
        return tuple(link for link in self.links if link.visuals)

    def moves(self, link: str) -> bool:
        """Whether `link` moves with some joint: a movable joint on its path to the root
        (the base and everything fixed to it do not)."""
        parent = {j.child: j for j in self.joints}
        seen = set()
        while link in parent and link not in seen:
            seen.add(link)
            joint = parent[link]
            if joint.movable:
                return True
            link = joint.parent
        return False


def load_object(folder: str | Path, scale: float = 1.0) -> ArticulatedObject:
    """Read one object folder holding ``mobility.urdf`` (or a single ``*.urdf``).

    Parameters
    ----------
    folder : str or pathlib.Path
        The object's folder.
    scale : float, default 1.0
        Uniform scale (1.0 is the paper's protocol: the dataset's units as metres).

    Raises
    ------
    FileNotFoundError
        If ``folder`` does not exist.
    ValueError
        If ``folder`` holds no URDF, the URDF is not well-formed XML or lacks a joint's
        parent or child, a number in it does not parse, a mesh it names is missing, or
        ``scale`` is not positive; the message names the file.
    """
    folder = Path(folder)
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive finite number, got {scale!r}")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder: no object folder at {folder}")
    urdf = folder / "mobility.urdf"
    if not urdf.is_file():
        candidates = sorted(folder.glob("*.urdf"))
        if len(candidates) != 1:
            raise ValueError(f"folder must hold mobility.urdf or exactly one *.urdf: {folder}")
        urdf = candidates[0]
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"folder: {urdf} is not well-formed XML ({exc})") from None
    try:
        links, joints = _links_and_joints(root, urdf)
    except _UrdfError:
        raise
    except (ValueError, TypeError) as exc:  # numbers that do not parse ("1 0 x", "abc")
        raise ValueError(f"folder: {urdf} has a bad value ({exc})") from None
    meta: dict = {}
    if (folder / "meta.json").is_file():
        try:
            meta = json.loads((folder / "meta.json").read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"folder: {folder / 'meta.json'} is not valid JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise ValueError(f"folder: {folder / 'meta.json'} must hold a JSON object")
    category = str(meta.get("model_cat") or folder.name.split("_")[0]).lower()
    return ArticulatedObject(
        folder.name, category, urdf, float(scale), tuple(links), tuple(joints), meta
    )


class _UrdfError(ValueError):
    """A URDF problem whose message already names the file."""


def _links_and_joints(root: ET.Element, urdf: Path) -> tuple[list[Link], list[Joint]]:
    """The links and joints of a parsed URDF, in file order."""
    links = []
    for link in root.findall("link"):
        visuals = []
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            if mesh is None:
                continue  # primitive shapes are not used by PartNet-Mobility
            path = (urdf.parent / mesh.get("filename", "")).resolve()
            if not path.is_file():
                raise _UrdfError(f"folder: mesh {path} named by {urdf} does not exist")
            mesh_scale = np.array(mesh.get("scale", "1 1 1").split(), dtype=float)
            visuals.append(Visual(path, _origin(vis.find("origin")), mesh_scale))
        links.append(Link(link.get("name", ""), tuple(visuals)))
    joints = []
    for j in root.findall("joint"):
        limit = j.find("limit")
        axis = j.find("axis")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise _UrdfError(
                f"folder: {urdf}: joint {j.get('name', '')!r} needs a <parent> and a <child>"
            )
        joints.append(
            Joint(
                name=j.get("name", ""),
                type=j.get("type", "fixed"),
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                parent_T_joint=_origin(j.find("origin")),
                axis=np.array(
                    (axis.get("xyz", "1 0 0") if axis is not None else "1 0 0").split(), float
                ),
                lower=float(limit.get("lower", 0.0)) if limit is not None else 0.0,
                upper=float(limit.get("upper", 0.0)) if limit is not None else 0.0,
            )
        )
    return links, joints


def find_objects(path: str | Path) -> list[Path]:
    """The object folders under ``path``: itself if it is one, else its sorted sub-folders.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If ``path`` is not a folder or holds no object folder.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"path: {path} does not exist")
    if not path.is_dir():
        raise ValueError(f"path is not a folder: {path}")
    if (path / "mobility.urdf").is_file():
        return [path]
    found = sorted(p for p in path.iterdir() if (p / "mobility.urdf").is_file())
    if not found:
        raise ValueError(f"path holds no object folder (none with mobility.urdf): {path}")
    return found


def link_mesh(obj: ArticulatedObject, link: str) -> tuple[np.ndarray, np.ndarray]:
    """All visual meshes of one link as one triangle mesh in the (scaled) link frame.

    Returns
    -------
    vertices : (V, 3) float64
    triangles : (F, 3) int64
    """
    import open3d as o3d  # heavy; only needed when sampling

    by_name = {lk.name: lk for lk in obj.links}
    if link not in by_name:
        raise ValueError(f"link {link!r} is not a link of {obj.name}")
    verts, tris, offset = [], [], 0
    for vis in by_name[link].visuals:
        mesh = o3d.io.read_triangle_mesh(str(vis.mesh_path), enable_post_processing=False)
        v = np.asarray(mesh.vertices, dtype=np.float64) * vis.mesh_scale
        t = np.asarray(mesh.triangles, dtype=np.int64)
        v = v @ vis.link_T_visual[:3, :3].T + vis.link_T_visual[:3, 3]
        verts.append(v * obj.scale)
        tris.append(t + offset)
        offset += len(v)
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(verts), np.concatenate(tris)


def _fibonacci_directions(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors on the sphere (deterministic)."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / n)
    theta = math.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def _outer_mask(
    vertices: np.ndarray, triangles: np.ndarray, points: np.ndarray, n_directions: int
) -> np.ndarray:
    """Whether each point is reached unobstructed by a ray from outside along some direction."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(vertices.astype(np.float32)), o3d.core.Tensor(triangles.astype(np.uint32))
    )
    extent = float(np.linalg.norm(vertices.max(0) - vertices.min(0))) + 1e-9
    # A hit within this of the point counts as the point itself (float32 ray casting).
    tol = 1e-4 * extent + 1e-6
    visible = np.zeros(len(points), dtype=bool)
    for d in _fibonacci_directions(n_directions):
        todo = ~visible
        if not todo.any():
            break
        origins = points[todo] + 2.0 * extent * d
        rays = np.hstack([origins, np.broadcast_to(-d, origins.shape)]).astype(np.float32)
        t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
        visible[np.flatnonzero(todo)[t_hit >= 2.0 * extent - tol]] = True
    return visible


@dataclass(frozen=True)
class ModelCloud:
    """A link's model cloud in its link frame, with the mesh normals at the points."""

    link: str
    points: np.ndarray
    normals: np.ndarray


def sample_surface(
    vertices: np.ndarray,
    triangles: np.ndarray,
    n_points: int,
    rng: np.random.Generator,
    surface: Surface = "outer",
    n_directions: int = 64,
) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform samples on a triangle mesh, with the face normals.

    Parameters
    ----------
    vertices : (V, 3) array_like
    triangles : (F, 3) array_like of int
    n_points : int
        How many points to return.
    rng : numpy.random.Generator
        The source of randomness (the caller seeds it).
    surface : {"outer", "all"}, default "outer"
        "outer" keeps only points visible from outside along one of ``n_directions``.
    n_directions : int, default 64
        Ray directions for the outer-surface test.

    Returns
    -------
    points, normals : (n_points, 3) float64
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ValueError(f"vertices must have shape (V, 3), got {vertices.shape}")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) == 0:
        raise ValueError(f"triangles must have shape (F, 3) with F > 0, got {triangles.shape}")
    if not isinstance(n_points, int | np.integer) or n_points <= 0:
        raise ValueError(f"n_points must be a positive integer, got {n_points!r}")
    if surface not in ("outer", "all"):
        raise ValueError(f"surface must be 'outer' or 'all', got {surface!r}")
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    cross = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    if area.sum() <= 0:
        raise ValueError("triangles have zero total area")
    normals_f = cross / np.maximum(2.0 * area, 1e-300)[:, None]

    def draw(m: int) -> tuple[np.ndarray, np.ndarray]:
        face = rng.choice(len(triangles), size=m, p=area / area.sum())
        u, v = rng.random(m), rng.random(m)
        flip = u + v > 1.0  # fold the unit square onto the triangle: uniform in area
        u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
        pts = a[face] + u[:, None] * (b[face] - a[face]) + v[:, None] * (c[face] - a[face])
        return pts, normals_f[face]

    if surface == "all":
        return draw(n_points)
    # Oversample, keep the outer points, and draw more only if too few survived.
    kept_p, kept_n, have = [], [], 0
    for _ in range(8):
        pts, nrm = draw(max(2 * n_points, 1000))
        mask = _outer_mask(vertices, triangles, pts, n_directions)
        kept_p.append(pts[mask])
        kept_n.append(nrm[mask])
        have += int(mask.sum())
        if have >= n_points:
            break
    pts, nrm = np.concatenate(kept_p), np.concatenate(kept_n)
    if len(pts) < n_points:  # nothing reachable (degenerate mesh): fall back to all faces
        return draw(n_points)
    pick = rng.choice(len(pts), size=n_points, replace=False)
    return pts[pick], nrm[pick]


def model_clouds(
    obj: ArticulatedObject, n_points: int = 10000, seed: int = 0, surface: Surface = "outer"
) -> list[ModelCloud]:
    """One seeded model cloud per link with geometry, in :attr:`ArticulatedObject.mesh_links` order.

    Each link draws from its own generator, seeded from ``seed`` and the link's position,
    so adding a link elsewhere does not change another link's cloud.
    """
    out = []
    for k, link in enumerate(obj.mesh_links):
        v, t = link_mesh(obj, link.name)
        rng = np.random.default_rng([seed, k])
        pts, nrm = sample_surface(v, t, n_points, rng, surface=surface)
        out.append(ModelCloud(link.name, pts, nrm))
    return out
