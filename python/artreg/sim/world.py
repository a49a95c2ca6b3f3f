"""The simulated tabletop: one pybullet client, a table, objects, two arms, cameras, pads."""

from __future__ import annotations

import tempfile
from pathlib import Path
from types import TracebackType
from typing import Literal

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from artreg.robots.robot import Robot
from artreg.robots.types import CameraIntrinsics, as_pose
from artreg.sim._geometry import look_at
from artreg.sim.arms import HAND_T_CAMERA, SimArm, panda_urdf
from artreg.sim.bodies import SimObject
from artreg.sim.camera import AZURE_KINECT, DepthNoise, LowLight, SimCamera
from artreg.sim.objects import FRICTION, ObjectSpec, PairSpec, part_meshes, write_urdf
from artreg.sim.png import write_png
from artreg.sim.sensor import KinectNoise
from artreg.sim.tactile import TactilePad

__all__ = ["CAMERA_ARM_BASE", "DEFAULT_VIEW", "TABLE_SIZE", "TACTILE_ARM_BASE", "World"]

#: Table top (x, y) in metres; its surface is the plane z = 0. The paper's workspace,
#: 1.0 m x 0.55 m, is its centre.
TABLE_SIZE = (1.2, 0.8)
_TABLE_THICKNESS = 0.04
#: Arm bases, just beyond the table's long edges, offset along x so that reaching into the
#: workspace from both sides at once keeps the elbows apart; each faces the table centre.
CAMERA_ARM_BASE = (-0.3, 0.5, 0.0)
TACTILE_ARM_BASE = (0.3, -0.5, 0.0)
#: Where the wrist camera looks from when a World starts: 0.6 m above the table, tilted.
DEFAULT_VIEW = look_at((0.0, 0.25, 0.62), (0.0, 0.0, 0.0), up=(0.0, -1.0, 0.0))


def _facing_centre(xyz: tuple[float, float, float]) -> NDArray[np.float64]:
    """Base pose at `xyz` with its x axis (the Panda's reach) towards the table centre."""
    yaw = np.arctan2(-xyz[1], -xyz[0])
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = xyz
    return T


def _pattern(rng: np.random.Generator, size: int = 512) -> NDArray[np.uint8]:
    """A busy, high-contrast texture: random coloured tiles crossed by diagonal stripes."""
    tiles = rng.integers(0, 256, (16, 16, 3)).astype(np.uint8)
    img = np.kron(tiles, np.ones((size // 16, size // 16, 1), np.uint8))
    yy, xx = np.mgrid[0:size, 0:size]
    stripes = ((xx + yy) // 12) % 3 == 0
    img[stripes] = 255 - img[stripes]
    return img


class World:
    """A seeded, headless pybullet tabletop (paper Sec. 4.1, in simulation).

    Parameters
    ----------
    seed : int
        Seeds every random number in the world (depth and colour noise).
    background : {"plain", "challenging"}
        White table, or a strongly patterned texture on it.
    lighting : {"normal", "low"}
        "low" darkens and adds noise to every camera's RGB; depth is unaffected.
    arms : bool
        Load the camera arm and the tactile arm. Without arms, ``world.camera`` is a free
        camera at ``DEFAULT_VIEW`` and ``world.arms`` is empty.
    depth_noise : DepthNoise or None
        Noise model of ``world.camera`` (None: exact depth).
    intrinsics : CameraIntrinsics
        Of ``world.camera``.
    time_step : float
        Physics step, seconds.
    """

    def __init__(
        self,
        seed: int = 0,
        background: Literal["plain", "challenging"] = "plain",
        lighting: Literal["normal", "low"] = "normal",
        arms: bool = True,
        *,
        depth_noise: DepthNoise | None = DepthNoise(),  # noqa: B008 (frozen, immutable)
        intrinsics: CameraIntrinsics = AZURE_KINECT,
        time_step: float = 1.0 / 240.0,
    ) -> None:
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
            raise TypeError(f"seed must be an int, got {seed!r}")
        if background not in ("plain", "challenging"):
            raise ValueError(f"background must be 'plain' or 'challenging', got {background!r}")
        if lighting not in ("normal", "low"):
            raise ValueError(f"lighting must be 'normal' or 'low', got {lighting!r}")
        if not 0 < time_step <= 0.05:
            raise ValueError(f"time_step must be in (0, 0.05] s, got {time_step!r}")
        self.seed = int(seed)
        self.background, self.lighting = background, lighting
        self.time_step = float(time_step)
        self.time = 0.0
        self._seeds = np.random.SeedSequence(self.seed)
        self._tmp = tempfile.TemporaryDirectory(prefix="artreg-sim-")
        self.folder = Path(self._tmp.name)
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(self.time_step, physicsClientId=self.client)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        self.table_id = self._make_table()
        self.objects: list[SimObject] = []
        self._added = 0  # objects added so far, removed ones included (names add_object's)
        self.arms: dict[str, SimArm] = {}
        self.tactile: list[TactilePad] = []
        self._low_light = LowLight() if lighting == "low" else None
        if arms:
            self.arms["camera"] = SimArm(
                self,
                "camera",
                panda_urdf(self.folder, tactile=False),
                _facing_centre(CAMERA_ARM_BASE),
                pads=False,
            )
            self.arms["tactile"] = SimArm(
                self,
                "tactile",
                panda_urdf(self.folder, tactile=True),
                _facing_centre(TACTILE_ARM_BASE),
                pads=True,
            )
            self.tactile = list(self.arms["tactile"].pads)
            arm = self.arms["camera"]
            hand = arm.hand_link
            self.camera = self._camera(
                intrinsics, lambda: arm.link_pose(hand) @ HAND_T_CAMERA, depth_noise
            )
            self.point_camera(DEFAULT_VIEW)
        else:
            self.camera = self.free_camera(DEFAULT_VIEW, intrinsics, noise=depth_noise)

    # --- construction -------------------------------------------------------------------------

    def _make_table(self) -> int:
        half = [TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2, _TABLE_THICKNESS / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=half,
            rgbaColor=[0.92, 0.92, 0.9, 1],
            physicsClientId=self.client,
        )
        table = p.createMultiBody(
            0, col, vis, [0, 0, -_TABLE_THICKNESS / 2], physicsClientId=self.client
        )
        p.changeDynamics(table, -1, lateralFriction=FRICTION, physicsClientId=self.client)
        if self.background == "challenging":
            rng = np.random.default_rng(self._seeds.spawn(1)[0])
            path = write_png(self.folder / "background.png", _pattern(rng))
            tex = p.loadTexture(str(path), physicsClientId=self.client)
            p.changeVisualShape(
                table, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=self.client
            )
        return table

    def _camera(
        self, intrinsics: CameraIntrinsics, pose, noise: DepthNoise | KinectNoise | None
    ) -> SimCamera:
        return SimCamera(
            self.client,
            intrinsics,
            pose,
            rng=np.random.default_rng(self._seeds.spawn(1)[0]),
            noise=noise,
            low_light=self._low_light,
            clock=lambda: self.time,
            hidden_ids=(self.table_id,),
        )

    def free_camera(
        self,
        world_T_camera: NDArray[np.float64],
        intrinsics: CameraIntrinsics | None = None,
        noise: DepthNoise | KinectNoise | None = None,
    ) -> SimCamera:
        """A camera at a fixed pose, not on an arm (for benchmarks and tests).

        Parameters
        ----------
        world_T_camera : (4, 4) float
            OpenCV axes (x right, y down, z forward).
        intrinsics : CameraIntrinsics or None
            Defaults to the wrist camera's (Azure-Kinect-like, 640 x 480).
        noise : DepthNoise, KinectNoise or None
            The depth sensor's model; exact depth by default.
        """
        T = as_pose(world_T_camera, "world_T_camera").copy()
        k = intrinsics if intrinsics is not None else AZURE_KINECT
        return self._camera(k, lambda: T, noise)

    def robot(self) -> Robot:
        """The world's two arms, wrist camera and tactile pads as the robot bundle the
        library's exploration and control run on (what a real robot's driver provides).

        Raises
        ------
        ValueError
            This World has no arms.
        """
        if not self.arms:
            raise ValueError("this World has no arms (arms=False)")
        return Robot(self.camera, self.arms["camera"], self.arms["tactile"], self.tactile)

    def point_camera(self, world_T_camera: NDArray[np.float64]) -> bool:
        """Teleport the camera arm so the wrist camera sits at `world_T_camera` (by IK).

        Returns True when reached within 0.1 mm; the camera's pose is always read back from
        the arm, so frames stay exact either way.
        """
        arm = self.arms.get("camera")
        if arm is None:
            raise ValueError("this World has no arms (arms=False): use free_camera")
        T = as_pose(world_T_camera, "world_T_camera") @ np.linalg.inv(HAND_T_CAMERA)
        return arm.teleport(T, link=arm.hand_link)

    def add_object(
        self, spec: ObjectSpec | PairSpec, pose: NDArray[np.float64] | None = None
    ) -> SimObject:
        """Generate `spec`'s URDF and load it with its base link frame at `pose`.

        The default pose puts the base part's centre at the origin, resting on the table.
        """
        if not isinstance(spec, (ObjectSpec, PairSpec)):
            raise TypeError(f"spec must be an ObjectSpec or PairSpec, got {type(spec).__name__}")
        if pose is None:
            first = spec if isinstance(spec, ObjectSpec) else spec.first
            pose = np.eye(4)
            pose[2, 3] = first.dims[2] / 2
        T = as_pose(pose, "pose")
        # A fresh name (and folder) for every object, even after removals: pybullet caches
        # mesh files by path for the whole process, so writing new meshes under a removed
        # object's filenames would load the removed object's shapes, visual and collision.
        name = f"object{self._added}"
        self._added += 1
        urdf = write_urdf(spec, self.folder / name, name)
        body = p.loadURDF(
            str(urdf), flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self.client
        )
        obj = SimObject(self.client, body, name, spec, part_meshes(spec))
        obj.set_pose(T)
        for link in obj.link_indices:
            p.changeDynamics(
                body,
                link,
                lateralFriction=FRICTION,
                spinningFriction=0.001,
                rollingFriction=0.0,
                physicsClientId=self.client,
            )
        friction = spec.friction if isinstance(spec, PairSpec) else 0.0
        self._free_joints(obj, friction)
        self.objects.append(obj)
        return obj

    def load_urdf(
        self,
        path: str | Path,
        pose: NDArray[np.float64] | None = None,
        scale: float = 1.0,
        fixed_base: bool = True,
        joint_friction: float = 0.0,
    ) -> SimObject:
        """Load a URDF file, or a folder holding ``mobility.urdf`` (PartNet-Mobility).

        Parameters
        ----------
        path : str or Path
        pose : (4, 4) float or None
            ``world_T_base`` of the base link frame; identity by default.
        scale : float
            pybullet's global scaling (1.0 for the paper's protocol).
        fixed_base : bool
        joint_friction : float
            Friction on every movable joint (N m or N); 0 leaves them free.
        """
        if not isinstance(path, (str, Path)):
            raise TypeError(f"path must be a str or Path, got {type(path).__name__}")
        path = Path(path)
        if path.is_dir():
            path = path / "mobility.urdf"
        if not path.is_file():
            raise FileNotFoundError(f"path: no URDF at {path}")
        if not (isinstance(scale, (int, float)) and scale > 0):
            raise ValueError(f"scale must be positive, got {scale!r}")
        T = np.eye(4) if pose is None else as_pose(pose, "pose")
        try:
            body = p.loadURDF(
                str(path),
                useFixedBase=bool(fixed_base),
                globalScaling=float(scale),
                flags=p.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=self.client,
            )
        except p.error as exc:
            raise ValueError(f"path: pybullet could not load {path}: {exc}") from None
        obj = SimObject(self.client, body, path.parent.name or path.stem)
        obj.set_pose(T)
        self._free_joints(obj, joint_friction)
        self.objects.append(obj)
        self._added += 1
        return obj

    def _free_joints(self, obj: SimObject, friction: float) -> None:
        # pybullet drives every joint with a velocity motor by default; a motor with a small
        # force limit and zero target velocity acts as Coulomb joint friction instead.
        if obj.movable:
            p.setJointMotorControlArray(
                obj.body_id,
                obj.movable,
                p.VELOCITY_CONTROL,
                targetVelocities=[0.0] * len(obj.movable),
                forces=[friction] * len(obj.movable),
                physicsClientId=self.client,
            )

    def remove_object(self, obj: SimObject) -> None:
        """Take an object out of the world.

        pybullet gives the next body loaded the removed body's id, so `obj` must not be used
        afterwards: its ``body_id`` may then name another object.
        """
        self.objects.remove(obj)
        p.removeBody(obj.body_id, physicsClientId=self.client)

    # --- running ------------------------------------------------------------------------------

    @property
    def arm_body_ids(self) -> dict[str, int]:
        """pybullet body id of each arm (as they appear in ``FrameTruth.object_ids``)."""
        return {name: arm.body_id for name, arm in self.arms.items()}

    def step_n(self, n: int) -> None:
        """Advance the physics by `n` steps."""
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative int, got {n!r}")
        sensing = list(self.arms.values())
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
            for arm in sensing:
                arm.sample()
        self.time += n * self.time_step

    def step(self, seconds: float) -> None:
        """Advance the physics by `seconds` (rounded to whole steps)."""
        if not isinstance(seconds, (int, float, np.integer, np.floating)):
            raise TypeError(f"seconds must be a number, got {type(seconds).__name__}")
        if not (np.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds must be >= 0, got {seconds!r}")
        self.step_n(round(seconds / self.time_step))

    def settle(self, seconds: float = 0.5) -> None:
        """Let objects come to rest (an alias of `step` that says why)."""
        self.step(seconds)

    def close(self) -> None:
        """Disconnect the pybullet client and delete the generated files."""
        if self.client is not None and self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1
        self._tmp.cleanup()

    def __enter__(self) -> World:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
