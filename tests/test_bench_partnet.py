"""The PartNet-Mobility loader and model sampling, on generated objects (no dataset needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from artreg.bench.generated import CATEGORIES, generate_object, generate_objects
from artreg.bench.partnet import find_objects, link_mesh, load_object, model_clouds, sample_surface


@pytest.fixture(scope="module")
def objects(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return generate_objects(tmp_path_factory.mktemp("gen"), seed=3)


def test_loader_reads_generated_objects(objects: list[Path]) -> None:
    want = {  # category -> (paper category, movable joint types, mesh links)
        "dishwasher": ("dishwasher", ["revolute"], 2),
        "eyeglasses": ("eyeglasses", ["revolute", "revolute"], 3),
        "drawer": ("drawer", ["prismatic"], 2),
        "blade": ("blade", ["prismatic"], 2),
    }
    assert [load_object(f).category for f in objects] == list(CATEGORIES)
    for folder in objects:
        obj = load_object(folder)
        paper, types, n_links = want[obj.category]
        assert obj.paper_category == paper
        assert [j.type for j in obj.movable_joints] == types
        assert len(obj.mesh_links) == n_links
        for j in obj.movable_joints:
            assert j.upper > j.lower
            assert j.value_at(0.0) == j.lower and j.value_at(1.0) == pytest.approx(j.upper)
    root = objects[0].parent
    assert find_objects(root) == sorted(objects)
    assert find_objects(objects[1]) == [objects[1]]


def test_generation_is_seeded(tmp_path: Path) -> None:
    a = generate_object("drawer", tmp_path / "a", seed=5)
    b = generate_object("drawer", tmp_path / "b", seed=5)
    c = generate_object("drawer", tmp_path / "c", seed=6)
    assert (a / "mobility.urdf").read_text() == (b / "mobility.urdf").read_text()
    assert (a / "mobility.urdf").read_text() != (c / "mobility.urdf").read_text()


def test_scale_scales_meshes(objects: list[Path]) -> None:
    v1, t1 = link_mesh(load_object(objects[0]), "link_0")
    v2, t2 = link_mesh(load_object(objects[0], scale=0.5), "link_0")
    np.testing.assert_allclose(v2, 0.5 * v1)
    np.testing.assert_array_equal(t1, t2)


def _unit_cube() -> tuple[np.ndarray, np.ndarray]:
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    f = np.array(
        [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    )  # fmt: skip
    return v, f


def test_sampling_is_on_the_surface_and_area_weighted() -> None:
    v, f = _unit_cube()
    # Stretch x by 3: the four faces parallel to x get 3x the area of the two others.
    v = v * [3.0, 1.0, 1.0]
    pts, nrm = sample_surface(v, f, 20000, np.random.default_rng(0), surface="all")
    on_x = np.isclose(pts[:, 0], 0) | np.isclose(pts[:, 0], 3)
    on_y = np.isclose(pts[:, 1], 0) | np.isclose(pts[:, 1], 1)
    on_z = np.isclose(pts[:, 2], 0) | np.isclose(pts[:, 2], 1)
    assert np.all(on_x | on_y | on_z)  # every point on a face
    # expected share of the x-faces: 2 / (2 + 4 * 3) = 1/7; binomial sd ~ 0.0025
    assert abs(on_x.mean() - 1 / 7) < 0.01
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0)
    again, _ = sample_surface(v, f, 20000, np.random.default_rng(0), surface="all")
    np.testing.assert_array_equal(pts, again)


def test_outer_sampling_drops_hidden_faces() -> None:
    v, f = _unit_cube()
    inner = 0.25 + 0.5 * v  # a cube hidden inside the unit cube
    verts = np.vstack([v, inner])
    tris = np.vstack([f, f + 8])
    pts, _ = sample_surface(verts, tris, 3000, np.random.default_rng(1), surface="outer")
    inside = np.all((pts > 0.2) & (pts < 0.8), axis=1)
    assert not inside.any()
    everything, _ = sample_surface(verts, tris, 3000, np.random.default_rng(1), surface="all")
    assert np.all((everything > 0.2) & (everything < 0.8), axis=1).mean() > 0.1


def test_sampling_rejects_bad_input() -> None:
    v, f = _unit_cube()
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="vertices"):
        sample_surface(v[:, :2], f, 10, rng)
    with pytest.raises(ValueError, match="n_points"):
        sample_surface(v, f, 0, rng)
    with pytest.raises(ValueError, match="surface"):
        sample_surface(v, f, 10, rng, surface="inner")  # type: ignore[arg-type]


def test_loader_rejects_bad_folders(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="folder"):
        load_object(tmp_path)
    with pytest.raises(ValueError, match="scale"):
        load_object(tmp_path, scale=-1.0)
    with pytest.raises(ValueError, match="path"):
        find_objects(tmp_path)


def test_model_frames_agree_with_the_simulator(objects: list[Path]) -> None:
    """Rendered link segments lie on the model clouds moved by the simulator's link poses:
    the loader's link frames are the simulator's, checked against an independent renderer."""
    from artreg.bench.scene import ObjectScene

    for folder in objects:
        obj = load_object(folder)
        clouds = model_clouds(obj, n_points=20000, seed=0, surface="all")
        scene = ObjectScene(obj, width=160, height=120)
        try:
            scene.aim([c.points for c in clouds])
            scene.set_joint_fractions([0.7] * len(obj.movable_joints))
            cap = scene.capture(500, np.random.default_rng(0))
        finally:
            scene.close()
        for c, seg, T in zip(clouds, cap.segments, cap.world_T_links, strict=True):
            assert len(seg) > 20, (obj.name, c.link)
            tree = cKDTree(c.points)
            # From a random surface point, the nearest sample is as far as the samples'
            # own nearest-neighbour spacing (Poisson sampling): 1.5x that is the tolerance.
            spacing = np.median(tree.query(c.points, k=2)[0][:, 1])
            d, _ = tree.query((seg - T[:3, 3]) @ T[:3, :3])
            assert np.median(d) < 1.5 * spacing, (obj.name, c.link, np.median(d), spacing)
            # ... and the check can fail: a frame off by 5 cm along each axis is caught.
            d_off, _ = tree.query((seg - T[:3, 3] - [0.05, 0.05, 0.05]) @ T[:3, :3])
            assert np.median(d_off) > 1.5 * spacing, (obj.name, c.link)
