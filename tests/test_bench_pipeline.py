"""A reduced ``artreg bench partnet`` run end to end, on generated objects, in CI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from artreg.bench import report
from artreg.bench.partnet import load_object, model_clouds
from artreg.bench.runner import object_folder, plan_trials, run_trial
from artreg.cli import main


def _adi_brute(points: np.ndarray, gt: np.ndarray, est: np.ndarray) -> float:
    a = points @ gt[:3, :3].T + gt[:3, 3]
    b = points @ est[:3, :3].T + est[:3, 3]
    return float(np.linalg.norm(a[:, None] - b[None], axis=2).min(axis=1).mean())


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bench")
    argv = ["bench", "partnet", "--objects", "generated", "--methods", "icp-p2p,pf"]
    argv += ["--poses", "1", "--points", "1500", "--scene-points", "300", "--budget", "10"]
    argv += ["--workers", "1", "--seed", "4", "--out", str(out)]
    assert main(argv) == 0
    return out


def test_run_writes_valid_results_report_and_plots(run_dir: Path) -> None:
    doc = report.load_results(run_dir / "results.json")  # validates the schema
    recs = doc["records"]
    # 4 generated objects x 1 pose x 2 methods, each method on the same trials
    assert len(recs) == 8
    assert sorted({r["category"] for r in recs}) == ["blade", "dishwasher", "drawer", "eyeglasses"]
    for obj in {r["object"] for r in recs}:
        pair = [r for r in recs if r["object"] == obj]
        assert [r["method"] for r in pair] == ["icp-p2p", "pf"]
        assert pair[0]["joint_values"] == pair[1]["joint_values"]
        assert pair[0]["gt_world_T_links"] == pair[1]["gt_world_T_links"]
    text = (run_dir / "report.md").read_text()
    assert "Split `generated`, sensor `kinect`" in text  # the CLI's default profile
    assert "\n| icp-p2p | " in text and "| ancsh: not run |" in text
    for r in recs:  # a moving link is one the sampled joint values carried off its start
        assert r["noise"] == "kinect" and r["moving"].count(False) == 1
        for mv, T0, T in zip(
            r["moving"], r["init_world_T_links"], r["gt_world_T_links"], strict=True
        ):
            assert mv == (not np.allclose(T0, T, atol=1e-9))
    for png in ("adi_violin.png", "adi_vs_joint.png"):
        assert (run_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_recorded_adi_matches_brute_force(run_dir: Path) -> None:
    doc = json.loads((run_dir / "results.json").read_text())
    for r in doc["records"]:
        spec = r["spec"]
        with object_folder(spec["source"]) as folder:
            obj = load_object(folder)
            clouds = model_clouds(obj, n_points=spec["n_model_points"], seed=spec["seed"])
        assert len(clouds) == len(r["adi_m"])
        for c, a, gt, est in zip(
            clouds, r["adi_m"], r["gt_world_T_links"], r["est_world_T_links"], strict=True
        ):
            assert a == pytest.approx(_adi_brute(c.points, np.array(gt), np.array(est)), rel=1e-9)


def test_bad_arguments_exit_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "partnet", "--methods", "nope", "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert "methods" in captured.err and captured.out == ""


def test_generated_objects_leave_no_folder_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))  # where the runner's folders go
    with object_folder("generated:drawer:3") as folder:
        assert (folder / "mobility.urdf").is_file()
        assert folder.is_relative_to(tmp_path)
    assert not folder.exists()
    specs = plan_trials(
        ["generated:drawer:3"], ["icp-p2p"], poses=1, n_model_points=400, max_scene_points=100,
        budget=2,
    )  # fmt: skip
    (rec,) = run_trial(specs[0])
    assert rec["object"] == "Drawer_gen3" and len(rec["adi_m"]) == 2
    assert list(tmp_path.iterdir()) == []


def test_runs_of_other_methods_merge_into_one(run_dir: Path) -> None:
    # benches/merge_partnet_results.py: the run split by method and merged back is the run.
    import copy
    import importlib.util

    path = Path(__file__).parents[1] / "benches" / "merge_partnet_results.py"
    spec = importlib.util.spec_from_file_location("merge_partnet_results", path)
    assert spec is not None and spec.loader is not None
    merge_mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(merge_mod)
    doc = report.load_results(run_dir / "results.json")
    parts = []
    for m in ("pf", "icp-p2p"):
        part = copy.deepcopy(doc)
        part["settings"]["methods"] = [m]
        part["records"] = [r for r in doc["records"] if r["method"] == m]
        parts.append(part)
    records, settings = merge_mod.merge(parts)
    assert settings["methods"] == ["pf", "icp-p2p"]
    key = lambda r: (r["object"], r["method"])  # noqa: E731
    assert sorted(records, key=key) == sorted(doc["records"], key=key)
    parts[1]["settings"]["seed"] = 99
    with pytest.raises(ValueError, match="seed"):
        merge_mod.merge(parts)
    parts[1]["settings"]["seed"] = doc["settings"]["seed"]
    with pytest.raises(ValueError, match="more than one run"):
        merge_mod.merge([parts[0], parts[0]])
    # --drop: a method's records left out of a run of all methods, replaced by a re-run.
    rest = merge_mod.drop(doc, "pf")
    assert rest["settings"]["methods"] == [m for m in doc["settings"]["methods"] if m != "pf"]
    assert all(r["method"] != "pf" for r in rest["records"]) and doc["records"] != rest["records"]
    records, _ = merge_mod.merge([rest, parts[0]])
    assert sorted(records, key=key) == sorted(doc["records"], key=key)
    with pytest.raises(ValueError, match="not in the run"):
        merge_mod.drop(rest, "pf")


def test_the_sequence_measurement_is_checked_used_and_recorded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ValueError, match="sequence_measurement"):
        plan_trials(["generated:drawer:3"], ["artreg"], poses=1, sequence_measurement="nope")
    with pytest.raises(SystemExit) as exc:  # argparse: a usage error, exit 2
        main(["bench", "partnet", "--sequence-measurement", "nope", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "--sequence-measurement" in capsys.readouterr().err
    # The same frames tracked with two measurements: the option reaches the tracker.
    kw = dict(poses=1, protocol="sequence", n_model_points=600, max_scene_points=150, budget=10)
    est = {}
    for kind in ("point", "quadric"):
        (spec,) = plan_trials(["generated:drawer:3"], ["artreg"], sequence_measurement=kind, **kw)
        (rec,) = run_trial(spec)
        assert rec["spec"]["sequence_measurement"] == kind
        est[kind] = np.array(rec["est_world_T_links"])
    assert np.abs(est["point"] - est["quadric"]).max() > 1e-6
    out = tmp_path / "run"
    argv = ["bench", "partnet", "--objects", "generated", "--methods", "icp-p2p"]
    argv += ["--poses", "1", "--points", "300", "--scene-points", "50", "--budget", "2"]
    argv += ["--protocol", "sequence", "--sequence-measurement", "plane", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 0
    doc = report.load_results(out / "results.json")
    assert doc["settings"]["sequence_measurement"] == "plane"
    assert "protocol `sequence` (artreg measurement `plane`)" in (out / "report.md").read_text()
