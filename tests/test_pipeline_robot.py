"""The pipeline runs on any robot behind the Protocols, and never reads the simulator's truth.

Two checks against the simulator as the truth of what the library may touch:

- every call that returns simulator truth (a body's link poses, joints, meshes; a frame's
  ground-truth masks) is traced, during ``artreg explore``, ``artreg control`` and ``artreg
  demo``: none may come from a module of the library (perception, tracking, interaction,
  control, robots, the observers, the pipeline) -- only from the trials' scoring;
- the same trials run on the simulated robot behind wrappers that expose only the Protocol
  methods (tests/support/robot.py) give the same rows, field for field.
"""

from __future__ import annotations

import sys
from typing import Any

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("open3d")

from artreg.cli import main
from support.robot import NoCamera, StubArm, protocol_only

#: Modules of the library: they reach the hardware through artreg.robots only.
LIBRARY = (
    "artreg.perception",
    "artreg.tracking",
    "artreg.interaction",
    "artreg.control",
    "artreg.robots",
    "artreg.observe",
    "artreg.pipeline",
)


def _trace_truth(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str]]:
    """Wrap every truth-returning call of the simulator; return the list its callers go in."""
    from artreg.sim.bodies import SimObject
    from artreg.sim.camera import SimCamera

    calls: list[tuple[str, str]] = []

    def traced(cls: type, name: str) -> None:
        original = getattr(cls, name)

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            frame = sys._getframe(1)
            # The nearest artreg module on the stack is the one asking.
            while frame is not None and not str(frame.f_globals.get("__name__", "")).startswith(
                "artreg."
            ):
                frame = frame.f_back
            caller = str(frame.f_globals["__name__"]) if frame is not None else "?"
            calls.append((f"{cls.__name__}.{name}", caller))
            return original(*args, **kwargs)

        monkeypatch.setattr(cls, name, wrapper)

    for name in ("link_poses", "joint_info", "joint_positions", "base_pose", "link_meshes"):
        traced(SimObject, name)
    for name in ("truth", "capture_with_truth"):
        traced(SimCamera, name)
    return calls


@pytest.mark.slow
def test_explore_control_and_demo_read_no_simulator_truth_in_the_library(tmp_path, monkeypatch):
    calls = _trace_truth(monkeypatch)
    # The trials run in this process (the serial executor), where the calls are traced.
    serial = ["--trials", "1", "--seed", "300", "--executor", "serial"]
    runs = [
        ["explore", "--joint", "prismatic", *serial],
        ["control", "--object", "revolute", *serial],
        ["demo", "--joint", "rigid", "--seed", "300"],
    ]
    for args in runs:
        main([*args, "--out", str(tmp_path / args[0])])
        assert (tmp_path / args[0] / "results.json").exists()
    callers = {c for _, c in calls}
    # The truth was read (the trials score against it) ...
    assert any(c.startswith("artreg.trials") for c in callers), callers
    # ... but never by the library.
    offenders = sorted({(what, c) for what, c in calls if c.startswith(LIBRARY)})
    assert offenders == []


def _no_cpu_row(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k != "cpu_seconds"}


@pytest.mark.slow
def test_exploration_and_control_on_a_protocol_only_robot_match_the_simulator():
    from artreg.trials import control, explore

    direct = explore.run_trial("prismatic", 301, max_actions=3)
    wrapped = explore.run_trial("prismatic", 301, max_actions=3, robot=protocol_only)
    assert direct.row["actions"] >= 1
    assert wrapped.row == direct.row
    direct_c = control.run_trial("prismatic", "standard", 301)
    wrapped_c = control.run_trial("prismatic", "standard", 301, robot=protocol_only)
    assert direct_c["explore_actions"] >= 1 and direct_c["steps"] >= 1
    assert _no_cpu_row(wrapped_c) == _no_cpu_row(direct_c)


def test_the_protocol_only_wrappers_hide_the_simulator():
    from artreg.sim import World

    with World(seed=0) as world:
        robot = protocol_only(world.robot())
        with pytest.raises(AttributeError, match="not part of the robot Protocols"):
            _ = robot.tool_arm.teleport  # type: ignore[attr-defined]
        with pytest.raises(AttributeError, match="not part of the robot Protocols"):
            _ = robot.camera.truth  # type: ignore[attr-defined]
        assert robot.tool_arm.name == "tactile" and robot.camera.capture().depth.size


def test_a_robot_names_the_part_that_does_not_implement_its_protocol():
    from artreg.robots import Robot

    with pytest.raises(TypeError, match=r"camera must implement artreg\.robots\.Camera"):
        Robot(object(), StubArm(), StubArm())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"tool_arm must implement artreg\.robots\.Arm"):
        Robot(NoCamera(), StubArm(), object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"tactile\[1\] must implement"):
        Robot(NoCamera(), StubArm(), StubArm(), [_Pad(), object()])  # type: ignore[list-item]


class _Pad:
    def read(self) -> Any:
        raise AssertionError("not read")
