"""The simulated RGB-D camera against ray casts, known geometry and its noise model."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from artreg.sim import AZURE_KINECT, DepthNoise, ObjectSpec, World
from artreg.sim._geometry import look_at


def _yawed(yaw: float, xyz: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = xyz
    return T


@pytest.fixture(scope="module")
def scene():
    """A yawed cuboid on the table, seen obliquely by an exact camera (half resolution)."""
    world = World(seed=1, arms=False, depth_noise=None)
    obj = world.add_object(
        ObjectSpec("cuboid", size=(0.16, 0.07, 0.05)), _yawed(0.5, (0.02, -0.01, 0.025))
    )
    cam = world.free_camera(look_at((0.3, 0.35, 0.45), (0.0, 0.0, 0.0)), AZURE_KINECT.scaled(0.5))
    yield world, obj, cam, cam.capture_with_truth()
    world.close()


def _world_points(frame):
    pts, pix = frame.camera_points()
    T = frame.world_T_camera
    return pts @ T[:3, :3].T + T[:3, 3], pix


def test_cloud_matches_ray_casts(scene):
    world, obj, _, (frame, truth) = scene
    pts, pix = _world_points(frame)
    k = frame.intrinsics
    # Independent truth: pybullet's ray caster along each pixel's ray (OpenCV pinhole model).
    rays = np.stack([(pix[:, 1] - k.cx) / k.fx, (pix[:, 0] - k.cy) / k.fy, np.ones(len(pix))], 1)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    T = frame.world_T_camera
    start = np.tile(T[:3, 3], (len(rays), 1))
    end = start + 2.0 * rays @ T[:3, :3].T
    hits = []
    for a in range(0, len(rays), 10000):
        hits += p.rayTestBatch(
            start[a : a + 10000].tolist(), end[a : a + 10000].tolist(), physicsClientId=world.client
        )
    hit_ids = np.array([h[0] for h in hits])
    hit_pts = np.array([h[3] for h in hits])
    ids = truth.object_ids[pix[:, 0], pix[:, 1]]
    on_obj = ids == obj.body_id
    assert on_obj.sum() > 1000 and (ids == -1).sum() > 1000
    err = np.linalg.norm(hit_pts - pts, axis=1)
    assert np.median(err[on_obj]) < 1e-4
    assert np.median(err[ids == -1]) < 1e-4
    # The ground-truth mask names the body the ray hits (edges may differ by a pixel).
    expected = np.where(ids == -1, world.table_id, ids)
    assert np.mean(hit_ids == expected) > 0.995


def test_table_points_lie_on_the_plane(scene):
    _, _, _, (frame, truth) = scene
    pts, pix = _world_points(frame)
    table = truth.object_ids[pix[:, 0], pix[:, 1]] == -1
    # An oblique plane exposes a wrong pixel convention or depth linearisation (~1 mm).
    assert np.median(np.abs(pts[table, 2])) < 1e-4


def test_object_points_lie_on_the_box_surface(scene):
    _, obj, _, (frame, truth) = scene
    pts, pix = _world_points(frame)
    mask = (truth.object_ids == obj.body_id) & (truth.link_ids == -1)
    on = mask[pix[:, 0], pix[:, 1]]
    T = obj.link_poses()[-1]
    local = (pts[on] - T[:3, 3]) @ T[:3, :3]
    half = np.array([0.08, 0.035, 0.025])
    # Distance to the surface of an axis-aligned box, for points on or just inside it.
    dist = np.min(half - np.abs(local), axis=1)
    assert np.median(np.abs(dist)) < 1e-4


def test_full_resolution_matches_half_resolution_geometry(scene):
    world, _, cam, _ = scene
    full, truth = world.free_camera(cam.world_T_camera, AZURE_KINECT).capture_with_truth()
    pts, pix = _world_points(full)
    table = truth.object_ids[pix[:, 0], pix[:, 1]] == -1
    assert full.rgb.shape == (480, 640, 3)
    assert np.median(np.abs(pts[table, 2])) < 1e-4


def test_depth_noise_matches_the_documented_model():
    model = DepthNoise(sigma_base=0.001, sigma_quad=0.004)
    with World(seed=3, arms=False, depth_noise=None) as world:
        view = look_at((0.0, 0.6, 0.7), (0.0, -0.1, 0.0))
        k = AZURE_KINECT.scaled(0.5)
        exact = world.free_camera(view, k).capture().depth
        noisy_cam = world.free_camera(view, k, noise=model)
        frames = [noisy_cam.capture().depth for _ in range(3)]
    valid = exact > 0
    z = exact[valid]
    resid = np.concatenate([(f[valid] - z) / model.sigma(z) for f in frames])
    # Standardised residuals of the documented model are N(0, 1).
    assert abs(resid.mean()) < 0.01
    assert abs(resid.std() - 1.0) < 0.02
    # ... at near and far depths alike (the quadratic term is there).
    zz = np.tile(z, 3)
    near, far = zz < np.median(z), zz >= np.median(z)
    assert abs(resid[near].std() - 1.0) < 0.03 and abs(resid[far].std() - 1.0) < 0.03
    assert not np.array_equal(frames[0], frames[1])


def test_noise_is_seeded():
    def grab(seed):
        with World(seed=seed, arms=False) as world:
            return world.camera.capture().depth

    assert np.array_equal(grab(5), grab(5))
    assert not np.array_equal(grab(5), grab(6))


def test_depth_outside_the_working_range_is_invalid():
    with World(seed=0, arms=False, depth_noise=None) as world:
        world.add_object(ObjectSpec("cube", size=(0.2, 0.2, 0.2)))
        # The cube's top is 0.15 m away: closer than the 0.25 m the sensor can measure.
        cam = world.free_camera(
            look_at((0.0, 0.0, 0.35), (0.0, 0.0, 0.0), up=(0, 1, 0)), AZURE_KINECT.scaled(0.25)
        )
        frame, truth = cam.capture_with_truth()
    centre = frame.depth[frame.intrinsics.height // 2, frame.intrinsics.width // 2]
    assert centre == 0.0
    assert truth.object_ids[frame.intrinsics.height // 2, frame.intrinsics.width // 2] >= 0


def test_low_light_darkens_rgb_but_not_depth():
    def grab(lighting):
        with World(seed=2, arms=False, lighting=lighting, depth_noise=None) as world:
            world.add_object(ObjectSpec("cuboid", color="yellow"))
            return world.camera.capture()

    normal, low = grab("normal"), grab("low")
    np.testing.assert_array_equal(normal.depth, low.depth)
    assert low.rgb.mean() < 0.4 * normal.rgb.mean()
    # Noise: neighbouring pixels of the flat table differ in low light, not in normal light.
    assert np.std(np.diff(low.rgb[10, 10:60, 0].astype(float))) > 3.0
    assert np.std(np.diff(normal.rgb[10, 10:60, 0].astype(float))) < 1.0


def test_challenging_background_is_patterned():
    with World(seed=0, arms=False, background="challenging") as world:
        rgb = world.camera.capture().rgb
    assert rgb.reshape(-1, 3).std(axis=0).min() > 40


def test_bad_camera_arguments_are_named():
    with World(seed=0, arms=False) as world:
        with pytest.raises(ValueError, match="world_T_camera"):
            world.free_camera(np.zeros((4, 4)))
        with pytest.raises(ValueError, match="world_T_camera"):
            world.free_camera(np.eye(3))
    with pytest.raises(ValueError, match="background"):
        World(background="busy")
    with pytest.raises(ValueError, match="lighting"):
        World(lighting="dim")
