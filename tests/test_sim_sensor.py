"""The Kinect-like sensor model against closed forms on synthetic depth images."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from artreg.robots.types import CameraIntrinsics
from artreg.sim import AZURE_KINECT, KinectNoise, sensor_profile
from artreg.sim.sensor import incidence_angles

K = AZURE_KINECT  # 640 x 480, f = 504 px
# Every effect off: a profile that only does what a test switches on.
QUIET = {
    "axial_base": 0.0,
    "axial_quad": 0.0,
    "axial_angle": 0.0,
    "lateral_px": 0.0,
    "lateral_angle_px": 0.0,
    "quantisation": 0.0,
    "flying_rate": 0.0,
}


def _rays(k: CameraIntrinsics = K) -> np.ndarray:
    v, u = np.mgrid[0 : k.height, 0 : k.width]
    return np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)], axis=-1)


def _plane_depth(normal: np.ndarray, point: np.ndarray, k: CameraIntrinsics = K):
    """Exact depth of the plane n . X = n . point along each pixel's ray (z = 1 rays), and
    the true incidence angle per pixel; 0 / NaN where the ray misses it."""
    r = _rays(k)
    nr = r @ normal
    with np.errstate(divide="ignore"):
        z = np.where(nr != 0, float(normal @ point) / nr, 0.0)
    z[z <= 0] = 0.0
    cos = np.abs(nr) / np.linalg.norm(r, axis=-1)
    theta = np.where(z > 0, np.arccos(np.clip(cos, 0, 1)), np.nan)
    return z, theta


@pytest.mark.parametrize("depth", [1.0, 3.0])
def test_axial_sigma_on_a_facing_plane_matches_the_profile(depth):
    model = KinectNoise(quantisation=0.0)
    z, theta = _plane_depth(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, depth]))
    out = model.apply(z, K, np.random.default_rng(1))
    # Closed form: Nguyen et al. 2012 at this depth and each pixel's ray angle.
    sigma = (
        0.0012
        + 0.0019 * (depth - 0.4) ** 2
        + 0.0001 / math.sqrt(depth) * theta**2 / (np.pi / 2 - theta) ** 2
    )
    r = ((out - z) / sigma).ravel()
    n = r.size
    # The sample std of n standard normals has standard error 1 / sqrt(2 n); 5 of them.
    assert abs(r.std() - 1.0) < 5 / math.sqrt(2 * n)
    assert abs(r.mean()) < 5 / math.sqrt(n)
    centre = model.axial_sigma(depth, 0.0)
    assert centre == pytest.approx(0.0012 + 0.0019 * (depth - 0.4) ** 2)


def test_axial_sigma_grows_quadratically_between_two_depths():
    model = KinectNoise(quantisation=0.0)
    stds = []
    for depth in (1.0, 3.0):
        z, _ = _plane_depth(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, depth]))
        out = model.apply(z, K, np.random.default_rng(2))
        centre = (slice(200, 280), slice(280, 360))  # rays within ~5 deg: angle term < 1 %
        stds.append((out - z)[centre].std())
    ratio = (0.0012 + 0.0019 * 2.6**2) / (0.0012 + 0.0019 * 0.6**2)
    n = 80 * 80  # relative standard error of each std 1 / sqrt(2 n) = 0.9 %
    assert stds[1] / stds[0] == pytest.approx(ratio, rel=5 * math.sqrt(2) / math.sqrt(2 * n))


def test_incidence_angles_on_a_tilted_plane_are_exact():
    a = math.radians(60)
    z, theta = _plane_depth(np.array([math.sin(a), 0.0, math.cos(a)]), np.array([0.0, 0.0, 2.0]))
    est = incidence_angles(z, K)
    ok = np.isfinite(theta) & (z < 10)
    assert np.nanmax(np.abs(est[ok] - theta[ok])) < 1e-6


def test_grazing_pixels_are_dropped_above_the_threshold_and_kept_below():
    model = KinectNoise(**{**QUIET, "axial_base": 0.001}, grazing_deg=75.0)
    a = math.radians(70)
    z, theta = _plane_depth(np.array([math.sin(a), 0.0, math.cos(a)]), np.array([0.0, 0.0, 2.0]))
    z[z > 6.0] = 0.0  # the plane's far part: a border with nothing
    theta[z == 0] = np.nan
    out = model.apply(z, K, np.random.default_rng(3))
    deg = np.degrees(theta)
    assert (deg > 76).sum() > 1000 and (deg < 74).sum() > 1000
    assert np.all(out[deg > 75.5] == 0)
    assert np.all(out[deg < 74.5] > 0)


def test_flying_pixels_only_at_discontinuities():
    z = np.full((K.height, K.width), 1.0)
    z[:, 320:] = 2.0
    out = KinectNoise(**{**QUIET, "flying_rate": 1.0}).apply(z, K, np.random.default_rng(4))
    changed = out != z
    cols = np.unique(np.nonzero(changed)[1])
    assert set(cols) == {319, 320}
    assert changed[:, 319].all() and changed[:, 320].all()
    assert np.all((out[changed] > 1.0) & (out[changed] < 2.0))
    # A smooth tilted plane has no discontinuity where the grazing cut keeps it: nothing
    # flies (a surface beyond ~84 degrees jumps by more than 10 footprints a pixel).
    a = math.radians(60)
    plane, theta = _plane_depth(np.array([math.sin(a), 0.0, math.cos(a)]), np.array([0, 0, 2.0]))
    plane[plane > 6.0] = 0.0
    flat = KinectNoise(**{**QUIET, "flying_rate": 1.0}).apply(plane, K, np.random.default_rng(4))
    inner = (plane > 0) & (np.degrees(np.nan_to_num(theta, nan=90.0)) < 78)
    inner[:, :-1] &= plane[:, 1:] > 0  # away from the border with nothing
    inner[:, 1:] &= plane[:, :-1] > 0
    assert inner.sum() > 10000
    assert np.array_equal(flat[inner], plane[inner])


def test_flying_rate_is_the_fraction_of_discontinuity_pixels_that_fly():
    z = np.full((K.height, K.width), 1.0)
    z[:, 320:] = 2.0
    out = KinectNoise(**{**QUIET, "flying_rate": 0.3}).apply(z, K, np.random.default_rng(5))
    n = 2 * K.height
    rate = (out[:, 319:321] != z[:, 319:321]).mean()
    assert abs(rate - 0.3) < 5 * math.sqrt(0.3 * 0.7 / n)


def test_lateral_noise_moves_only_depth_edges_by_the_profile_sigma():
    z = np.full((K.height, K.width), 1.0)
    z[:, 320:] = 2.0
    model = KinectNoise(**{**QUIET, "lateral_px": 0.8})
    out = model.apply(z, K, np.random.default_rng(6))
    changed = out != z
    inner = changed[1:-1, 1:-1]  # the image border is an edge with nothing beyond it
    assert set(np.unique(np.nonzero(inner)[1] + 1)) <= {319, 320}
    assert np.all(np.isin(out[changed], (0.0, 1.0, 2.0)))
    # Column 319 reads across the edge when its column offset rounds to >= 1:
    # P(N(0, sigma_L^2) >= 0.5), sigma_L = 0.8 px (no angle term in this profile).
    p = 1 - norm.cdf(0.5 / 0.8)
    rate = changed[1:-1, 319].mean()
    n = K.height - 2
    assert abs(rate - p) < 5 * math.sqrt(p * (1 - p) / n)


def test_depth_is_quantised_to_whole_steps():
    rng = np.random.default_rng(7)
    z = 1.5 + 0.2 * np.sin(np.linspace(0, 3, K.width))[None, :] + rng.random((K.height, 1)) * 0.01
    for step in (0.001, 0.004):
        out = KinectNoise(**{**QUIET, "quantisation": step}).apply(z, K, rng)
        q = out / step
        assert np.allclose(q, np.rint(q), atol=1e-9)
        assert np.max(np.abs(out - z)) <= step / 2 + 1e-12


def test_same_seed_same_frame_and_input_unchanged():
    z, _ = _plane_depth(np.array([0.3, 0.1, 1.0]), np.array([0.0, 0.0, 2.0]))
    z[:, 300:] *= 1.3
    before = z.copy()
    model = KinectNoise()
    a = model.apply(z, K, np.random.default_rng(8))
    b = model.apply(z, K, np.random.default_rng(8))
    c = model.apply(z, K, np.random.default_rng(9))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.array_equal(z, before)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"grazing_deg": 95.0}, "grazing_deg"),
        ({"grazing_deg": 0.0}, "grazing_deg"),
        ({"flying_rate": 1.5}, "flying_rate"),
        ({"axial_base": -0.001}, "axial_base"),
        ({"axial_quad": float("nan")}, "axial_quad"),
        ({"quantisation": float("inf")}, "quantisation"),
        ({"edge_jump_px": 0.0}, "edge_jump_px"),
    ],
)
def test_bad_parameters_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        KinectNoise(**kwargs)


def test_bad_profile_and_depth_are_named():
    assert sensor_profile("none") is None
    assert isinstance(sensor_profile("kinect"), KinectNoise)
    with pytest.raises(ValueError, match="noise"):
        sensor_profile("realsense")
    with pytest.raises(TypeError, match="lateral_px"):
        KinectNoise(lateral_px="1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="depth"):
        KinectNoise().apply(np.ones((10, 10)), K, np.random.default_rng(0))
