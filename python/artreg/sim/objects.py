"""Run-time URDFs of the paper's 3D-printed shapes and of articulated pairs of them.

Paper Sec. 4.1: cube, cuboid, oval, butter, sine and triangle shapes (5-25 cm), each with
hidden holes that take a 500 g weight to shift the centre of mass, joined in pairs by a side
hinge, an overlapping top hinge on a pin, a prismatic slide along the long axis, or rigidly.
Every shape is a profile extruded along z; the profile is x-monotone (y between lo(x) and
hi(x)), so both the visual mesh and a convex decomposition for collision come from the same
strips. A pair looks the same whatever its joint: only the URDF joint differs.

Frames: each part's link frame sits at the centre of its bounding box, x along the length,
z up; a pair's first part is the base link (index -1), the second is link 0. For hinged pairs
link 0's frame is on the hinge axis (URDF puts a child frame on its joint), axes parallel to
the part's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from artreg.robots.types import Mesh

__all__ = [
    "COLORS",
    "DEFAULT_SIZES",
    "FRICTION",
    "SHAPES",
    "ObjectSpec",
    "PairSpec",
    "part_meshes",
    "profile_mesh",
    "write_urdf",
]

Shape = Literal["cube", "cuboid", "oval", "butter", "sine", "triangle"]
Joint = Literal["rigid", "revolute", "revolute-top", "prismatic"]

SHAPES: tuple[str, ...] = ("cube", "cuboid", "oval", "butter", "sine", "triangle")
JOINTS: tuple[str, ...] = ("rigid", "revolute", "revolute-top", "prismatic")

#: (length, width, height) in metres when an ObjectSpec gives no size.
DEFAULT_SIZES: dict[str, tuple[float, float, float]] = {
    "cube": (0.06, 0.06, 0.06),
    "cuboid": (0.16, 0.07, 0.05),
    "oval": (0.14, 0.08, 0.04),
    "butter": (0.15, 0.07, 0.045),
    "sine": (0.18, 0.07, 0.04),
    "triangle": (0.14, 0.10, 0.04),
}

COLORS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.12, 0.10),
    "green": (0.15, 0.65, 0.20),
    "blue": (0.12, 0.30, 0.85),
    "yellow": (0.95, 0.80, 0.10),
    "orange": (0.95, 0.50, 0.08),
    "purple": (0.55, 0.20, 0.70),
    "grey": (0.50, 0.50, 0.52),
    "black": (0.08, 0.08, 0.08),
}

#: PLA printed at partial infill: a 16 x 7 x 5 cm cuboid weighs ~0.3 kg (paper: 200-400 g).
DENSITY_KG_M3 = 700.0
#: The paper's calibrated weight.
SLOT_MASS_KG = 0.5
#: Lateral friction of every part (pybullet multiplies it with the other surface's).
FRICTION = 0.6
#: Bullet's default margin around convex hulls (m).
COLLISION_MARGIN = 0.001
_STRIPS = 24  # samples along x for curved profiles


@dataclass(frozen=True)
class ObjectSpec:
    """One 3D-printed-like part.

    Parameters
    ----------
    shape : {"cube", "cuboid", "oval", "butter", "sine", "triangle"}
    size : (3,) float or None
        (length along x, width along y, height along z), metres, each in [0.02, 0.30];
        None takes ``DEFAULT_SIZES[shape]``.
    color : str or (3,) float
        A name from ``COLORS`` or RGB in [0, 1].
    com_slot : {None, 0, 1, 2}
        Which hidden weight slot holds the 500 g weight: 0 at x = -L/3, 1 at the centre,
        2 at x = +L/3 (slots 0 and 2 shift the centre of mass along the length).
    """

    shape: Shape = "cuboid"
    size: tuple[float, float, float] | None = None
    color: str | tuple[float, float, float] = "blue"
    com_slot: int | None = None

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {self.shape!r}")
        given = DEFAULT_SIZES[self.shape] if self.size is None else self.size
        try:
            dims = tuple(float(s) for s in given)
        except (TypeError, ValueError):
            raise TypeError(f"size must be three numbers, got {self.size!r}") from None
        if len(dims) != 3 or not all(0.02 <= s <= 0.30 for s in dims):
            raise ValueError(f"size must be three lengths in [0.02, 0.30] m, got {self.size!r}")
        object.__setattr__(self, "size", dims)
        if isinstance(self.color, str):
            if self.color not in COLORS:
                raise ValueError(f"color must be one of {tuple(COLORS)} or RGB, got {self.color!r}")
        else:
            rgb = tuple(float(c) for c in self.color)
            if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
                raise ValueError(f"color must be RGB in [0, 1], got {self.color!r}")
            object.__setattr__(self, "color", rgb)
        if self.com_slot not in (None, 0, 1, 2) or isinstance(self.com_slot, bool):
            raise ValueError(f"com_slot must be None, 0, 1 or 2, got {self.com_slot!r}")

    @property
    def dims(self) -> tuple[float, float, float]:
        """(length, width, height) in metres."""
        assert self.size is not None
        return self.size

    @property
    def rgb(self) -> tuple[float, float, float]:
        """Colour as RGB in [0, 1]."""
        return COLORS[self.color] if isinstance(self.color, str) else self.color

    def profile(self, n: int = _STRIPS) -> tuple[NDArray[np.float64], ...]:
        """Sample the profile: x (n+1,), lo(x), hi(x), centred on the bounding box."""
        L, W, _ = self.dims
        if self.shape in ("cube", "cuboid"):
            x = np.array([-L / 2, L / 2])
            return x, np.full(2, -W / 2), np.full(2, W / 2)
        # Cosine spacing puts samples where curved ends change fastest.
        x = -np.cos(np.linspace(0.0, np.pi, n + 1)) * L / 2
        if self.shape == "oval":
            half = W / 2 * np.sqrt(np.clip(1.0 - (2 * x / L) ** 2, 0.0, 1.0))
            return x, -half, half
        if self.shape == "butter":  # a bar with rounded corners (radius W/4)
            r = W / 4
            over = np.clip(np.abs(x) - (L / 2 - r), 0.0, r)
            half = W / 2 - r + np.sqrt(r**2 - over**2)
            return x, -half, half
        if self.shape == "sine":  # one long edge is two periods of a wave, 20% of the width deep
            x = np.linspace(-L / 2, L / 2, n + 1)
            hi = W / 2 - 0.2 * W * (1.0 - np.cos(4 * np.pi * x / L)) / 2
            return x, np.full_like(x, -W / 2), hi
        # triangle: base along y = -W/2, apex at (0, W/2)
        x = np.linspace(-L / 2, L / 2, 3)
        return x, np.full(3, -W / 2), np.array([-W / 2, W / 2, -W / 2])

    @property
    def convex(self) -> bool:
        """Whether the extruded shape is convex (a single collision hull is exact)."""
        return self.shape != "sine"

    def volume(self) -> float:
        """Volume of the extrusion in m^3 (trapezoid rule on the sampled profile)."""
        x, lo, hi = self.profile()
        return float(np.trapezoid(hi - lo, x) * self.dims[2])

    def mesh(self) -> Mesh:
        """Closed, outward-wound triangle mesh of the part in its link frame."""
        x, lo, hi = self.profile()
        return profile_mesh(x, lo, hi, self.dims[2])


@dataclass(frozen=True)
class PairSpec:
    """Two parts joined by a joint; the pair looks the same whatever `joint` is.

    Parameters
    ----------
    first, second : ObjectSpec
        The base part and the jointed part.
    joint : {"rigid", "revolute", "revolute-top", "prismatic"}
        "revolute": vertical side hinge at the corner where the parts meet end to end (opens
        in +angle); "revolute-top": `second` lies on top of `first`, overlapping, turning on a
        vertical pin; "prismatic": `second` slides along the long (x) axis, away from `first`;
        "rigid": fixed.
    layout : {"side", "top"} or None
        "side": end to end along x, both on the table; "top": `second` on top of `first`.
        None picks "top" for "revolute-top" and "side" otherwise.
    gap : float
        Clearance between the parts' facing ends in the side layout, metres (>= 0).
    joint_friction : float or None
        Friction of the joint (N m or N); None picks 0.002 N m (hinge) or 0.5 N (slide).
        A stiffer hinge turns a light base part along with the pushed one.
    top_offset : float or None
        Top layout: x of `second`'s centre in `first`'s frame, in [-L/2, L/2] of `first`
        (the pin stays mid-overlap). None: over `first`'s +x end (L/2), where a heavy second
        part over a narrow end (a triangle's tip) can tip the pair over.
    """

    first: ObjectSpec
    second: ObjectSpec
    joint: Joint = "revolute"
    layout: Literal["side", "top"] | None = None
    gap: float = 0.0
    joint_friction: float | None = None
    top_offset: float | None = None
    limits: tuple[float, float] = field(init=False, default=(0.0, 0.0))

    def __post_init__(self) -> None:
        for name in ("first", "second"):
            if not isinstance(getattr(self, name), ObjectSpec):
                raise TypeError(f"{name} must be an ObjectSpec")
        if self.joint not in JOINTS:
            raise ValueError(f"joint must be one of {JOINTS}, got {self.joint!r}")
        layout = self.layout or ("top" if self.joint == "revolute-top" else "side")
        if layout not in ("side", "top"):
            raise ValueError(f"layout must be 'side' or 'top', got {self.layout!r}")
        if self.joint == "revolute-top" and layout != "top":
            raise ValueError("joint 'revolute-top' needs layout 'top'")
        if self.joint == "revolute" and layout != "side":
            raise ValueError("joint 'revolute' (side hinge) needs layout 'side'")
        object.__setattr__(self, "layout", layout)
        if not isinstance(self.gap, (int, float)) or not (0.0 <= self.gap <= 0.05):
            raise ValueError(f"gap must be in [0, 0.05] m, got {self.gap!r}")
        if self.joint_friction is not None and not (
            isinstance(self.joint_friction, (int, float)) and self.joint_friction >= 0
        ):
            raise ValueError(f"joint_friction must be >= 0, got {self.joint_friction!r}")
        if self.top_offset is not None:
            half = self.first.dims[0] / 2
            if layout != "top":
                raise ValueError("top_offset needs layout 'top'")
            if not isinstance(self.top_offset, (int, float)) or not abs(self.top_offset) <= half:
                raise ValueError(
                    f"top_offset must be in [-{half:g}, {half:g}] m, got {self.top_offset!r}"
                )
        limits = {
            "rigid": (0.0, 0.0),
            "revolute": (0.0, 2.0),
            # A pin turns freely (a URDF "continuous" joint): a hard stop at +-pi met by a
            # lid pushed on round flung light pairs off the table (pybullet's limit impulse).
            "revolute-top": (-np.inf, np.inf),
            "prismatic": (0.0, 0.12),
        }[self.joint]
        object.__setattr__(self, "limits", limits)

    @property
    def friction(self) -> float:
        """Joint friction actually used (N m for hinges, N for the slide)."""
        if self.joint_friction is not None:
            return self.joint_friction
        return 0.5 if self.joint == "prismatic" else 0.002

    def placement(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Where the second part's centre and the joint origin are, in the first part's frame.

        Returns
        -------
        centre : (3,) float64
            Bounding-box centre of `second`.
        joint_origin : (3,) float64
            Origin of link 0's frame (on the hinge axis for revolute joints, else `centre`).
        """
        La, Wa, Ha = self.first.dims
        Lb, Wb, Hb = self.second.dims
        if self.layout == "side":
            centre = np.array([La / 2 + self.gap + Lb / 2, 0.0, (Hb - Ha) / 2])
            if self.joint == "revolute":
                pivot = np.array([La / 2 + self.gap / 2, min(Wa, Wb) / 2, centre[2]])
                return centre, pivot
            return centre, centre
        # top: second rests on first, its centre above first's +x end (or top_offset),
        # pinned mid-overlap
        x = La / 2 if self.top_offset is None else float(self.top_offset)
        centre = np.array([x, 0.0, Ha / 2 + Hb / 2])
        if self.joint == "revolute-top":
            overlap_lo, overlap_hi = max(-La / 2, x - Lb / 2), min(La / 2, x + Lb / 2)
            pivot = np.array([(overlap_lo + overlap_hi) / 2, 0.0, centre[2]])
            return centre, pivot
        return centre, centre


def profile_mesh(
    x: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], height: float
) -> Mesh:
    """Extrude an x-monotone profile (y in [lo(x), hi(x)]) to a closed mesh, z in +-height/2.

    Faces are wound counter-clockwise seen from outside (normals point out).
    """
    n = len(x)
    zb, zt = -height / 2, height / 2
    # Vertex 4i+k: k = 0 bottom-lo, 1 bottom-hi, 2 top-lo, 3 top-hi at sample i.
    v = np.empty((n, 4, 3))
    v[:, :, 0] = x[:, None]
    v[:, [0, 2], 1] = lo[:, None]
    v[:, [1, 3], 1] = hi[:, None]
    v[:, [0, 1], 2] = zb
    v[:, [2, 3], 2] = zt
    i = np.arange(n - 1)[:, None] * 4
    j = i + 4
    bl, bh, tl, th = 0, 1, 2, 3
    quads = [
        # (a, b, c), (a, c, d) per strip, each tuple of (offset-base, corner)
        ((i, tl), (j, tl), (j, th), (i, th)),  # top (+z)
        ((i, bl), (i, bh), (j, bh), (j, bl)),  # bottom (-z)
        ((i, bh), (i, th), (j, th), (j, bh)),  # hi wall (+y side)
        ((i, bl), (j, bl), (j, tl), (i, tl)),  # lo wall (-y side)
    ]
    faces = []
    for (a0, a1), (b0, b1), (c0, c1), (d0, d1) in quads:
        a, b, c, d = a0 + a1, b0 + b1, c0 + c1, d0 + d1
        faces.append(np.hstack([a, b, c]))
        faces.append(np.hstack([a, c, d]))
    last = 4 * (n - 1)
    faces.append(np.array([[bl, th, bh], [bl, tl, th]]))  # x = x[0] end (-x)
    faces.append(np.array([[last + bl, last + bh, last + th], [last + bl, last + th, last + tl]]))
    return Mesh(v.reshape(-1, 3), np.vstack(faces).astype(np.int64))


def _write_obj(path: Path, mesh: Mesh) -> None:
    lines = [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


def _inertial(spec: ObjectSpec, offset: NDArray[np.float64]) -> str:
    """URDF <inertial> of a part (bounding-box inertia scaled to its mass) plus its weight."""
    L, W, H = spec.dims
    m = DENSITY_KG_M3 * spec.volume()
    com = np.zeros(3)
    inertia = m / 12.0 * np.array([W**2 + H**2, L**2 + H**2, L**2 + W**2])
    if spec.com_slot is not None:
        slot = np.array([(spec.com_slot - 1) * L / 3, 0.0, 0.0])
        total = m + SLOT_MASS_KG
        com = slot * SLOT_MASS_KG / total
        # Parallel-axis theorem about the new centre of mass (the weight as a point mass).
        d_shell, d_slot = -com, slot - com
        for d, mass in ((d_shell, m), (d_slot, SLOT_MASS_KG)):
            inertia += mass * (d @ d - d**2)
        m = total
    c = com + offset
    ixx, iyy, izz = inertia
    return (
        f'<inertial><origin xyz="{c[0]:.9g} {c[1]:.9g} {c[2]:.9g}"/><mass value="{m:.9g}"/>'
        f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>'
        "</inertial>"
    )


def _link(name: str, spec: ObjectSpec, offset: NDArray[np.float64], folder: Path) -> str:
    """URDF <link> whose geometry is centred at `offset` in the link frame."""
    visual = folder / f"{name}_visual.obj"
    _write_obj(visual, spec.mesh())
    xyz = f'xyz="{offset[0]:.9g} {offset[1]:.9g} {offset[2]:.9g}"'
    r, g, b = spec.rgb
    parts = [
        f'<link name="{name}">',
        _inertial(spec, offset),
        f'<visual><origin {xyz}/><geometry><mesh filename="{visual}"/></geometry>'
        f'<material name="{name}_mat"><color rgba="{r:.6g} {g:.6g} {b:.6g} 1"/></material>'
        "</visual>",
    ]
    x, lo, hi = spec.profile()
    # Bullet inflates a convex hull by its collision margin: inset the hull by the margin so
    # contacts and ray casts meet the visual surface (corners round off by 1 mm).
    m = COLLISION_MARGIN
    L, _, H = spec.dims
    x = np.clip(x, -L / 2 + m, L / 2 - m)
    lo, hi = lo + m, hi - m
    mid = (lo + hi) / 2
    lo, hi = np.minimum(lo, mid), np.maximum(hi, mid)
    # pybullet collides a mesh by its convex hull: concave profiles get one hull per strip.
    pieces = [(0, len(x))] if spec.convex else [(k, k + 2) for k in range(len(x) - 1)]
    for k, (a, b_) in enumerate(pieces):
        path = folder / f"{name}_collision{k}.obj"
        _write_obj(path, profile_mesh(x[a:b_], lo[a:b_], hi[a:b_], H - 2 * m))
        parts.append(
            f'<collision><origin {xyz}/><geometry><mesh filename="{path}"/></geometry></collision>'
        )
    parts.append("</link>")
    # One element per line: pybullet reads a URDF in pieces of at most 8191 characters and
    # joins them with newlines, so a longer line is cut wherever it reaches the limit (a
    # mesh filename cut in two is "not found"; a pair of two sine parts, 50 meshes, made an
    # 8.3k-character line). An element line is a path (< 4096) plus ~200 characters.
    return "\n".join(parts)


def write_urdf(spec: ObjectSpec | PairSpec, folder: Path, name: str = "object") -> Path:
    """Write `spec` as a URDF (plus its meshes) into `folder`; return the URDF path.

    One XML element per line (pybullet cuts lines longer than 8191 characters); mesh
    filenames are absolute, so the URDF text can be copied elsewhere and still load.
    """
    folder.mkdir(parents=True, exist_ok=True)
    zero = np.zeros(3)
    if isinstance(spec, ObjectSpec):
        body = _link(f"{name}_part0", spec, zero, folder)
    elif isinstance(spec, PairSpec):
        centre, origin = spec.placement()
        kinds = {"rigid": "fixed", "prismatic": "prismatic", "revolute-top": "continuous"}
        kind = kinds.get(spec.joint, "revolute")
        axis = "1 0 0" if spec.joint == "prismatic" else "0 0 1"
        lower, upper = spec.limits
        bounds = "" if kind == "continuous" else f'lower="{lower:.9g}" upper="{upper:.9g}" '
        body = "\n".join(
            [
                _link(f"{name}_part0", spec.first, zero, folder),
                _link(f"{name}_part1", spec.second, centre - origin, folder),
                f'<joint name="{name}_joint" type="{kind}"><parent link="{name}_part0"/>'
                f'<child link="{name}_part1"/>'
                f'<origin xyz="{origin[0]:.9g} {origin[1]:.9g} {origin[2]:.9g}"/>'
                f'<axis xyz="{axis}"/><limit {bounds}'
                f'effort="100" velocity="10"/><dynamics friction="{spec.friction:.9g}"/></joint>',
            ]
        )
    else:
        raise TypeError(f"spec must be an ObjectSpec or PairSpec, got {type(spec).__name__}")
    path = folder / f"{name}.urdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}\n</robot>\n')
    return path


def part_meshes(spec: ObjectSpec | PairSpec) -> dict[int, Mesh]:
    """Each part's mesh in its URDF link frame, keyed by pybullet link index (-1 = base)."""
    if isinstance(spec, ObjectSpec):
        return {-1: spec.mesh()}
    centre, origin = spec.placement()
    m1 = spec.second.mesh()
    return {-1: spec.first.mesh(), 0: Mesh(m1.vertices + (centre - origin), m1.faces)}
