"""pybullet stand-in for the paper's robots (Sec. 4.1), behind the ``artreg.robots`` seam.

Headless (DIRECT), seeded, one pybullet client per ``World`` (several Worlds can live in one
process or a process pool). Units metres / radians / seconds; poses 4x4 ``world_T_x``.

Layout: the table top is the plane z = 0 (1.2 m x 0.8 m, the paper's 1.0 m x 0.55 m
workspace at its centre). The camera arm (a Franka Panda with the wrist RGB-D camera) stands
at (-0.3, +0.5, 0), the tactile arm (a second Panda; pybullet_data has no UR5 / Robotiq) at
(+0.3, -0.5, 0), both facing the table centre.

Quick reference::

    from artreg.sim import World, ObjectSpec, PairSpec
    with World(seed=0, background="plain", lighting="normal") as world:
        obj = world.add_object(PairSpec(ObjectSpec("cuboid", color="red"),
                                        ObjectSpec("cube", color="blue"), joint="revolute"))
        world.settle()
        frame = world.camera.capture()          # RGBDFrame: what a real camera gives
        masks = world.camera.truth()            # FrameTruth: object_ids / link_ids
        cloud = frame.to_point_cloud(stride=2)  # PointCloud in the world frame
        truth = obj.link_poses()                # {-1: world_T_base, 0: world_T_link0}

Ground truth and conventions others rely on:

- Ground truth travels apart from the frames the pipeline is given:
  ``SimCamera.truth()`` (or ``capture_with_truth()``) returns the last frame's
  :class:`~artreg.sim.camera.FrameTruth`. Its ``object_ids`` holds pybullet body ids
  (``SimObject.body_id``; the arms' ids are
  ``world.arm_body_ids``); -1 for nothing and for the table. ``link_ids`` holds the link
  index (-1 = base). The tiny renderer's pixel convention and the depth linearisation are
  handled in ``artreg.sim.camera`` (the cloud matches ray casts to < 0.1 mm).
- ``SimObject.link_poses()`` gives URDF link frames (not pybullet's inertial frames).
  Generated parts have their frame at their bounding-box centre, x along the length, z up,
  except a hinged pair's link 0, whose frame is on the hinge axis (see ``objects``).
  ``SimObject.link_meshes()`` gives world-frame meshes of generated objects.
- ``world.arms`` is ``{"camera": SimArm, "tactile": SimArm}``; ``world.tactile`` the two
  pads of the tactile arm (left 4 x 4, right 4 x 6 taxels). ``world.point_camera(T)`` moves
  the wrist camera; ``world.free_camera(T, intrinsics, noise)`` makes a fixed camera.
- Reach: with the fingers pointing down at table height, the tactile arm reaches about
  x >= -0.3 m of the workspace and the camera arm about x <= 0.0 m near y = -0.25 m
  (``SimArm.reachable(T)`` asks without moving the arm). The tactile arm pushes with the
  pads on its fingers' inner faces, gripper open so the fingers straddle what it pushes
  (``SimArm.pad_pose(point, direction)``); pad centres must stay >= 2.6 cm above the table.
- Side hinges open one way, like a door hinge between touching parts: the axis is at the
  corner on the +y side of the pair's frame, so pushing either part at its far end towards
  +y opens it, while pushing towards -y presses the parts together and moves them as one.
  The top hinge ("revolute-top") turns both ways; a slide opens by pulling the second part
  away along the first part's x axis (0-12 cm).
- Sensors average the last 4 physics steps (1/60 s): pybullet's contact forces come as
  impulses that vary from step to step while an object slides. "contact_lost" waits for
  0.1 s without pad contact (a pushed light object runs ahead of the pad for a few ticks).
- Arms: ``move_linear(T, speed, stop)`` with stop "contact_lost" (pads), "unexpected_contact"
  (any contact of the arm) or a callable(arm) -> bool, checked at 60 Hz; ``open_gripper``,
  ``close_until_contact(max_force)``, ``hold(force_n)`` (press along the tool z axis),
  ``wrench()`` (contact forces on hand and fingers, world frame, N and N m about the tool
  origin; pressing down reads +z), ``joint_torques()``, ``teleport(T)`` (IK, no physics).
- Depth noise of ``world.camera``: ``DepthNoise()`` (sigma = 0.5 mm + 1 mm/m^2 z^2, along the
  ray); ``World(depth_noise=None)`` gives exact depth. Depth outside 0.25-2.88 m is 0.
  ``KinectNoise()`` (``artreg.sim.sensor``) adds depth-edge, grazing-angle, flying-pixel and
  quantisation effects; ``sensor_profile("none" | "kinect")`` names the benchmarks' profiles.
- ``World(arms=False)``: no arms; ``world.camera`` is then a free camera at DEFAULT_VIEW.
- ``artreg.sim.scenes``: ``random_scene(seed, n_parts=None, pairs=True, arm_touching=False,
  **world_kw) -> Scene`` (``scene.world``, ``.specs``, ``.objects``, ``.parts`` as (body id,
  link) pairs matching the masks, ``.touched``); ``random_layout`` gives the same specs and
  poses without a world; ``build_scene(name, seed)`` builds the named ``SCENES``. A pair
  whose parts share a colour has one part on top, or a height step >= 1 cm
  (``scenes.MIN_STEP``), or a gap >= 3 mm (``scenes.MIN_GAP``) between the parts.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# Exports load lazily (PEP 562), so `artreg sim --help` and `artreg --help` work without
# importing pybullet.
_EXPORTS = {
    "JointInfo": "bodies",
    "SimObject": "bodies",
    "AZURE_KINECT": "camera",
    "DepthNoise": "camera",
    "FrameTruth": "camera",
    "LowLight": "camera",
    "KinectNoise": "sensor",
    "SENSOR_PROFILES": "sensor",
    "sensor_profile": "sensor",
    "SimCamera": "camera",
    "COLORS": "objects",
    "SHAPES": "objects",
    "ObjectSpec": "objects",
    "PairSpec": "objects",
    "DEFAULT_VIEW": "world",
    "TABLE_SIZE": "world",
    "World": "world",
    "look_at": "_geometry",
}

__all__ = [
    "AZURE_KINECT",
    "COLORS",
    "DEFAULT_VIEW",
    "SENSOR_PROFILES",
    "SHAPES",
    "TABLE_SIZE",
    "DepthNoise",
    "FrameTruth",
    "JointInfo",
    "KinectNoise",
    "LowLight",
    "ObjectSpec",
    "PairSpec",
    "SimCamera",
    "SimObject",
    "World",
    "look_at",
    "sensor_profile",
]

if TYPE_CHECKING:
    from artreg.sim._geometry import look_at
    from artreg.sim.bodies import JointInfo, SimObject
    from artreg.sim.camera import AZURE_KINECT, DepthNoise, FrameTruth, LowLight, SimCamera
    from artreg.sim.objects import COLORS, SHAPES, ObjectSpec, PairSpec
    from artreg.sim.sensor import SENSOR_PROFILES, KinectNoise, sensor_profile
    from artreg.sim.world import DEFAULT_VIEW, TABLE_SIZE, World


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"artreg.sim.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'artreg.sim' has no attribute {name!r}")
