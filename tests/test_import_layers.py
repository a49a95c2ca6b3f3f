"""Data flows one way (docs/architecture.md): the library never imports the simulator.

robots, perception, tracking, interaction and control talk to hardware only through the
``artreg.robots`` Protocols, so none of their modules may import ``artreg.sim`` or pybullet,
anywhere in the file. Only the packages that wire a world to the library may (WIRING below),
with no exceptions.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import artreg

PACKAGE = Path(artreg.__file__).parent
FORBIDDEN = ("pybullet", "pybullet_data", "artreg.sim")


def _imports(path: Path, module: str | None = None) -> set[str]:
    """Absolute names of every module a file imports, anywhere in it (relative ones resolved).

    `module` is the file's dotted module name (default: from its place in the package).
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    if module is None:
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    else:
        parts = module.split(".")
    if parts[-1] == "__init__":
        parts = parts[:-1]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts[: len(parts) - node.level + (path.name == "__init__.py")]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant):
                names.add(str(node.args[0].value))
    return names


def _hits(names: set[str]) -> set[str]:
    return {n for n in names if any(n == f or n.startswith(f + ".") for f in FORBIDDEN)}


#: The packages that drive the simulator: the simulator itself, the benchmark harness (its
#: protocols run in pybullet) and the simulated trials (where a real robot's driver would be
#: wired in instead). No other module may import it, the command line's included.
WIRING = ("sim", "bench", "trials")


def _library_files() -> list[Path]:
    return [f for f in PACKAGE.rglob("*.py") if f.relative_to(PACKAGE).parts[0] not in WIRING]


def test_no_library_module_imports_the_simulator():
    files = _library_files()
    rels = {str(f.relative_to(PACKAGE)) for f in files}
    assert {"robots/types.py", "robots/protocols.py", "se3.py"} <= rels
    offenders = {str(f.relative_to(PACKAGE)): sorted(_hits(_imports(f))) for f in files}
    assert {f: h for f, h in offenders.items() if h} == {}


def test_the_walker_sees_every_import_form(tmp_path):
    # The walker itself must catch plain, from-, relative and importlib imports.
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import pybullet\nfrom ..sim import world\nimport importlib\n"
        "def f():\n    from artreg.sim.camera import SimCamera\n"
        "    importlib.import_module('pybullet_data')\n"
    )
    assert _hits(_imports(probe, "artreg.robots.probe")) >= {
        "pybullet",
        "artreg.sim",
        "artreg.sim.world",
        "artreg.sim.camera",
        "pybullet_data",
    }


def test_robots_and_the_cli_load_without_pybullet():
    code = (
        "import sys, artreg.robots, artreg.cli; artreg.cli.build_parser(); "
        "print(sorted(m for m in ('pybullet', 'open3d', 'artreg.sim.world') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
