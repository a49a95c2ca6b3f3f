#!/usr/bin/env bash
# Set-up, main job and tests for artreg, from a fresh machine or a warm one.
#   scripts/dev.sh demo [ARGS]   set up, then run `artreg demo ARGS`
#   scripts/dev.sh test          set up, then run every check CI runs
# Set-up is idempotent: a venv in .venv, system libraries Open3D needs, Python deps, and a
# release abi3 wheel built by maturin and installed (not editable) into the venv.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=${ARTREG_VENV:-$ROOT/.venv}
PY=$VENV/bin/python
export PYO3_PYTHON=$PY
step() { printf '\n==> %s\n' "$*"; }

setup() {
  command -v cargo >/dev/null || { echo "cargo not found: install Rust (rustup) first" >&2; exit 1; }
  if [ ! -x "$PY" ]; then
    step "creating virtual environment $VENV"
    python3 -m venv "$VENV"
  fi
  "$PY" -m pip install -q --disable-pip-version-check --upgrade pip "maturin>=1.8,<2"
  step "building the release wheel (maturin, abi3)"
  rm -rf dist
  "$VENV/bin/maturin" build --release --out dist --quiet
  WHEEL=$(ls dist/artreg-*.whl)
  step "installing $WHEEL with extras [$1]"
  "$PY" -m pip install -q --disable-pip-version-check "$WHEEL[$1]"
  "$PY" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$WHEEL"
  # Open3D's wheel links libusb, which minimal Debian images lack.
  if ! "$PY" -c "import open3d" >/dev/null 2>&1; then
    step "Open3D cannot import: installing libusb-1.0-0"
    if [ "$(id -u)" = 0 ]; then
      apt-get update -qq && apt-get install -y -qq libusb-1.0-0 >/dev/null
    else
      sudo apt-get update -qq && sudo apt-get install -y -qq libusb-1.0-0 >/dev/null
    fi
    "$PY" -c "import open3d" >/dev/null
  fi
}

run_tests() {
  step "cargo fmt --check"
  cargo fmt --all -- --check
  step "cargo clippy -D warnings"
  cargo clippy --workspace --all-targets --quiet -- -D warnings
  step "cargo test -p artreg-core"
  cargo test -p artreg-core --quiet
  step "ruff"
  "$VENV/bin/ruff" check python tests benches
  "$VENV/bin/ruff" format --check python tests benches
  step "stubtest"
  "$PY" -m mypy.stubtest artreg._core
  step "mypy (python/artreg, settings in pyproject.toml)"
  "$PY" -m mypy
  step "the wheel alone in a fresh venv (core needs numpy only)"
  local fresh
  fresh=$(mktemp -d)
  python3 -m venv "$fresh"
  "$fresh/bin/python" -m pip install -q --disable-pip-version-check dist/artreg-*.whl
  "$fresh/bin/python" - <<'PY'
import sys, numpy as np, artreg
from artreg import se3
assert np.allclose(se3.log(se3.exp(np.full(6, 0.1))), 0.1)
heavy = {"open3d", "pybullet", "scipy", "matplotlib"} & set(sys.modules)
assert not heavy, f"importing artreg pulled in {heavy}"
print(f"artreg {artreg.__version__} imports in a fresh venv with numpy only")
PY
  "$fresh/bin/artreg" --help >/dev/null  # the CLI lists its commands without the extras
  rm -rf "$fresh"
  step "pytest (against the installed wheel)"
  (cd "$ROOT" && "$VENV/bin/pytest" -q --durations=15)
}

case "${1:-}" in
  demo)
    shift
    setup all
    step "artreg demo $*"
    exec "$VENV/bin/artreg" demo "$@"
    ;;
  test)
    setup "all,dev"
    run_tests
    ;;
  *)
    echo "usage: scripts/dev.sh demo [ARGS] | test" >&2
    exit 2
    ;;
esac
