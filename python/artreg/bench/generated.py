"""PartNet-like articulated objects of the paper's four categories, written at run time.

The benchmark must run without the (non-redistributable) PartNet-Mobility data, so this
module writes objects shaped like the paper's categories as ``mobility.urdf`` + OBJ meshes
in the dataset's layout, readable by :func:`artreg.bench.partnet.load_object`:

- ``dishwasher``: a box open at the front and a door hinged at its lower front edge (revolute);
- ``eyeglasses``: a frame and two temples hinged at its corners (two revolute joints);
- ``drawer``: a cabinet open at the front and a drawer sliding out of it (prismatic);
- ``blade``: a handle and a blade sliding out of it along its length (prismatic).

Sizes are in the dataset's normalised range (~1-1.5 units across, used as metres as the
paper does) and are jittered by up to +-15 % from a seed. Like the dataset, a massless
``base`` link carries the object through a fixed joint that turns it so its front faces -x
(as the dataset's objects do once its base joint turns them z-up); z is up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["CATEGORIES", "generate_object", "generate_objects"]

CATEGORIES: tuple[str, ...] = ("dishwasher", "eyeglasses", "drawer", "blade")

# A box: (centre xyz, size xyz) in its link frame.
Box = tuple[tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True)
class _JointSpec:
    name: str
    type: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float


def _box_mesh(boxes: Sequence[Box]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward-wound triangles of a union of axis-aligned boxes."""
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    # Two triangles per face, counter-clockwise seen from outside.
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ]
    )  # fmt: skip
    centre = np.array([b[0] for b in boxes], dtype=float)
    size = np.array([b[1] for b in boxes], dtype=float)
    verts = (centre[:, None, :] + corners[None] * size[:, None, :]).reshape(-1, 3)
    tris = (faces[None] + 8 * np.arange(len(boxes))[:, None, None]).reshape(-1, 3)
    return verts, tris


def _write_obj(path: Path, boxes: Sequence[Box]) -> None:
    verts, tris = _box_mesh(boxes)
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tris]  # OBJ indices start at 1
    path.write_text("\n".join(lines) + "\n")


def _open_box(dx: float, dy: float, dz: float, t: float, open_side: str) -> list[Box]:
    """Five walls of thickness ``t`` of a box centred at the origin, one side ("+x", "+z") open."""
    walls: dict[str, Box] = {
        "-x": ((-dx / 2 + t / 2, 0, 0), (t, dy, dz)),
        "+x": ((dx / 2 - t / 2, 0, 0), (t, dy, dz)),
        "-y": ((0, -dy / 2 + t / 2, 0), (dx, t, dz)),
        "+y": ((0, dy / 2 - t / 2, 0), (dx, t, dz)),
        "-z": ((0, 0, -dz / 2 + t / 2), (dx, dy, t)),
        "+z": ((0, 0, dz / 2 - t / 2), (dx, dy, t)),
    }
    return [box for side, box in walls.items() if side != open_side]


def _shapes(category: str, s: np.ndarray) -> tuple[dict[str, list[Box]], list[_JointSpec]]:
    """Link boxes and joints of one category; ``s`` (8,) are the size jitter factors."""
    if category == "dishwasher":
        dx, dy, dz, t = 1.0 * s[0], 1.0 * s[1], 1.2 * s[2], 0.04
        body = [*_open_box(dx, dy, dz, t, "+x"), ((0, 0, -0.1 * dz), (dx - 2 * t, dy - 2 * t, t))]
        # The door's frame sits on the hinge (lower front edge); closed, it stands upright.
        door: list[Box] = [
            ((0.03, 0, dz / 2), (0.06, dy, dz)),
            ((0.09, 0, 0.85 * dz), (0.06, 0.5 * dy, 0.05)),
        ]
        joints = [
            _JointSpec(
                "joint_0", "revolute", "link_0", (dx / 2, 0, -dz / 2), (0, 1, 0), 0.0, 1.5708
            )
        ]
        return {"link_0": door, "link_1": body}, joints
    if category == "eyeglasses":
        w, h, length = 1.3 * s[0], 0.4 * s[1], 0.9 * s[2]
        frame = [
            ((0, 0, h / 2 - 0.025), (0.03, w, 0.05)),
            ((0, w / 4, 0), (0.02, 0.45 * w, 0.9 * h)),
            ((0, -w / 4, 0), (0.02, 0.45 * w, 0.9 * h)),
        ]
        temple = [
            ((-length / 2, 0, 0), (length, 0.03, 0.05)),
            ((-length + 0.05, 0, -0.06), (0.1, 0.03, 0.12)),
        ]
        hinge_z = h / 2 - 0.025
        joints = [
            _JointSpec(
                "joint_0", "revolute", "link_0", (0, w / 2, hinge_z), (0, 0, 1), 0.0, 1.3963
            ),
            _JointSpec(
                "joint_1", "revolute", "link_1", (0, -w / 2, hinge_z), (0, 0, -1), 0.0, 1.3963
            ),
        ]
        return {"link_0": temple, "link_1": temple, "link_2": frame}, joints
    if category == "drawer":
        dx, dy, dz, t = 0.9 * s[0], 1.2 * s[1], 0.8 * s[2], 0.04
        cabinet = _open_box(dx, dy, dz, t, "+x")
        ix, iy, iz = dx - 2 * t, dy - 2.5 * t, dz - 2.5 * t
        tray = _open_box(ix, iy, iz, 0.03, "+z")
        drawer = [((b[0][0] - ix / 2, b[0][1], b[0][2]), b[1]) for b in tray]
        drawer.append(((0.02, 0, 0), (0.04, dy - t, dz - t)))  # front panel, flush when closed
        drawer.append(((0.08, 0, 0.1 * dz), (0.06, 0.3 * dy, 0.05)))  # handle
        joints = [
            _JointSpec(
                "joint_0", "prismatic", "link_0", (dx / 2 - 0.02, 0, 0), (1, 0, 0), 0.0, 0.6 * dx
            )
        ]
        return {"link_0": drawer, "link_1": cabinet}, joints
    if category == "blade":
        length, wy, wz = 1.0 * s[0], 0.18 * s[1], 0.07 * s[2]
        handle: list[Box] = [((0, 0, 0), (length, wy, wz))]
        blade_len = 0.9 * length
        # At joint value 0 the blade sticks out of the handle's +x end by a tenth of its length.
        blade: list[Box] = [((-blade_len / 2, 0, 0), (blade_len, 0.6 * wy, 0.2 * wz))]
        joints = [
            _JointSpec(
                "joint_0",
                "prismatic",
                "link_0",
                (length / 2 + 0.1 * blade_len, 0, 0),
                (1, 0, 0),
                0.0,
                0.85 * length,
            )
        ]
        return {"link_0": blade, "link_1": handle}, joints
    raise ValueError(f"category must be one of {CATEGORIES}, got {category!r}")


def _urdf(name: str, links: dict[str, list[Box]], joints: list[_JointSpec]) -> str:
    body = next(k for k in links if k not in {j.child for j in joints})
    inertial = (
        # At the link origin, so pybullet's inertial frame is the URDF link frame.
        '    <inertial><origin xyz="0 0 0"/><mass value="1"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>\n'
    )
    out = [
        f'<?xml version="1.0"?>\n<robot name="{name}">',
        f'  <link name="base">\n{inertial}  </link>',
    ]
    for link in links:
        mesh = f'<geometry><mesh filename="textured_objs/{link}.obj"/></geometry>'
        out.append(
            f'  <link name="{link}">\n{inertial}'
            f'    <visual><origin xyz="0 0 0"/>{mesh}</visual>\n'
            f'    <collision><origin xyz="0 0 0"/>{mesh}</collision>\n  </link>'
        )
    for j in joints:
        out.append(
            f'  <joint name="{j.name}" type="{j.type}">\n'
            f'    <origin xyz="{j.xyz[0]:.9g} {j.xyz[1]:.9g} {j.xyz[2]:.9g}"/>\n'
            f'    <axis xyz="{j.axis[0]} {j.axis[1]} {j.axis[2]}"/>\n'
            f'    <child link="{j.child}"/>\n    <parent link="{body}"/>\n'
            f'    <limit lower="{j.lower}" upper="{j.upper:.9g}" effort="10" velocity="1"/>\n'
            "  </joint>"
        )
    fixed = len(joints)
    out.append(
        f'  <joint name="joint_{fixed}" type="fixed">\n'
        '    <origin rpy="0 0 3.141592653589793" xyz="0 0 0"/>\n'
        f'    <child link="{body}"/>\n    <parent link="base"/>\n  </joint>\n</robot>\n'
    )
    return "\n".join(out)


def generate_object(category: str, out_dir: str | Path, seed: int = 0) -> Path:
    """Write one object of ``category`` into ``out_dir/<Category>_gen<seed>``; return that folder.

    Parameters
    ----------
    category : {"dishwasher", "eyeglasses", "drawer", "blade"}
    out_dir : str or pathlib.Path
        Parent folder (created if missing).
    seed : int, default 0
        Seeds the size jitter; the same seed writes the same files.
    """
    if category not in CATEGORIES:
        raise ValueError(f"category must be one of {CATEGORIES}, got {category!r}")
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    jitter = np.random.default_rng([int(seed), CATEGORIES.index(category)]).uniform(0.85, 1.15, 8)
    links, joints = _shapes(category, jitter)
    folder = Path(out_dir) / f"{category.capitalize()}_gen{seed}"
    (folder / "textured_objs").mkdir(parents=True, exist_ok=True)
    for link, boxes in links.items():
        _write_obj(folder / "textured_objs" / f"{link}.obj", boxes)
    (folder / "mobility.urdf").write_text(_urdf(folder.name, links, joints))
    (folder / "meta.json").write_text(
        f'{{"model_cat": "{category}", "generated": true, "seed": {seed}}}\n'
    )
    return folder


def generate_objects(
    out_dir: str | Path, categories: Sequence[str] = CATEGORIES, seed: int = 0
) -> list[Path]:
    """Write one object per category (see :func:`generate_object`); return their folders."""
    return [generate_object(c, out_dir, seed) for c in categories]
