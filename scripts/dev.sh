#!/usr/bin/env bash
# Set-up, main job and tests for artreg, from a fresh machine or a warm one.
#   scripts/dev.sh demo [ARGS]   set up, then run `artreg demo ARGS`
#   scripts/dev.sh test          set up, then run every check CI runs
#   scripts/dev.sh test-latest   the same checks in .venv-latest, at the newest versions
#                                the wheel's ranges allow (drift check; not part of CI)
#   scripts/dev.sh setup         set up only (the locked venv and the installed wheel)
#   scripts/dev.sh docs          set up, then build the docs site into artreg-out/site
#   scripts/dev.sh lock          refresh requirements/lock.txt to the newest versions
#   scripts/dev.sh lock-keep     update the lock to pyproject.toml, keeping the other pins
# Set-up is idempotent: a venv in .venv, system libraries Open3D needs, every Python
# dependency at the version (and hash) requirements/lock.txt pins, and a release abi3 wheel
# built by maturin and installed (not editable) into the venv. The wheel's own metadata
# keeps version ranges (pyproject.toml), so users of `pip install artreg` are not pinned.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=${ARTREG_VENV:-$ROOT/.venv}
LOCK=$ROOT/requirements/lock.txt
PY=$VENV/bin/python
export PYO3_PYTHON=$PY
step() { printf '\n==> [%4ss] %s\n' "$SECONDS" "$*"; }

# The lock covers the extras `all` and `dev` and the build tools (requirements/tools.in),
# universal (markers for every platform and Python >= 3.11), hashes included. $1: --upgrade
# (every package to its newest version) or empty (keep the pins, add what pyproject.toml
# now asks for and drop what it no longer does).
lock() {
  "$PY" -m pip install -q --disable-pip-version-check "uv>=0.5"
  "$VENV/bin/uv" pip compile pyproject.toml requirements/tools.in --extra all --extra dev \
    --universal --python-version 3.11 --generate-hashes $1 --quiet \
    --custom-compile-command "make lock" -o "$LOCK"
}

# $1: "locked" (every package from $LOCK) or "latest" (the newest the wheel's ranges allow).
setup() {
  command -v cargo >/dev/null || { echo "cargo not found: install Rust (rustup) first" >&2; exit 1; }
  if [ ! -x "$PY" ]; then
    step "creating virtual environment $VENV"
    python3 -m venv "$VENV"
  fi
  "$PY" -m pip install -q --disable-pip-version-check --upgrade pip
  if [ "$1" = locked ]; then
    # The stamp skips pip when the venv already holds this lock.
    local stamp="$VENV/.artreg-lock.sha256" want
    want=$(sha256sum "$LOCK" | cut -d' ' -f1)
    if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
      step "installing the locked dependencies (requirements/lock.txt)"
      "$PY" -m pip install -q --disable-pip-version-check --require-hashes --no-deps -r "$LOCK"
      echo "$want" >"$stamp"
    fi
  else
    "$PY" -m pip install -q --disable-pip-version-check --upgrade "maturin>=1.8,<2"
  fi
  step "building the release wheel (maturin, abi3)"
  rm -rf dist
  "$VENV/bin/maturin" build --release --out dist --quiet
  WHEEL=$(ls dist/artreg-*.whl)
  if [ "$1" = locked ]; then
    step "installing $WHEEL (its dependencies come from the lock)"
  else
    step "installing $WHEEL with extras [all,dev] at their newest versions"
    "$PY" -m pip install -q --disable-pip-version-check --upgrade --upgrade-strategy eager \
      "$WHEEL[all,dev]"
  fi
  "$PY" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$WHEEL"
  "$PY" -m pip check >/dev/null || { "$PY" -m pip check >&2; exit 1; }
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
  "$PY" - <<'PY'
import importlib.metadata as md
names = ("numpy", "scipy", "open3d", "pybullet", "matplotlib", "probreg", "dask", "rerun-sdk")
print("versions: " + ", ".join(f"{n} {md.version(n)}" for n in names))
PY
}

# The docs site (mkdocs.yml): --strict, so a broken link or reference fails the build.
docs() {
  NO_MKDOCS_2_WARNING=1 "$VENV/bin/mkdocs" build --strict --quiet
  echo "docs built into $ROOT/artreg-out/site (open index.html)"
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
  step "mkdocs build --strict (the docs site)"
  docs
  # Two workers (the CI machine's two cores); worksteal keeps the long simulated trials from
  # piling up on one of them.
  step "pytest (against the installed wheel, 2 workers)"
  (cd "$ROOT" && "$VENV/bin/pytest" -q -n 2 --dist worksteal --durations=15)
}

case "${1:-}" in
  demo)
    shift
    setup locked
    step "artreg demo $*"
    exec "$VENV/bin/artreg" demo "$@"
    ;;
  test)
    setup locked
    run_tests
    ;;
  setup)
    setup locked
    ;;
  docs)
    setup locked
    docs
    ;;
  test-latest)
    VENV=${ARTREG_VENV:-$ROOT/.venv-latest}
    PY=$VENV/bin/python
    export PYO3_PYTHON=$PY
    setup latest
    run_tests
    ;;
  lock)
    [ -x "$PY" ] || python3 -m venv "$VENV"
    lock --upgrade
    ;;
  lock-keep)
    [ -x "$PY" ] || python3 -m venv "$VENV"
    lock ""
    ;;
  *)
    echo "usage: scripts/dev.sh demo [ARGS] | test | test-latest | setup | docs | lock | lock-keep" >&2
    exit 2
    ;;
esac
