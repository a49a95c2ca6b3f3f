#!/usr/bin/env bash
# Instructions per tracker update (valgrind callgrind; repeatable on a loaded machine), for the
# artreg-core of any commits: 100 updates of Q = |O| = 2000 on the box scene of
# crates/artreg-core/benches/support/box_scene.rs, one iteration, counted as the difference of
# 110 and 10 updates so the model's index build drops out. Cell 0 = kd-tree. MEASUREMENTS picks
# the measurement model(s): "default" (the commit's own default: point, paper eq. 12, until
# issue 24, quadric since), or by name "point", "plane" (commits from e46328f on) or "quadric"
# (from issue 24 on). ITERATIONS (default 1) sets the linearisations per update; the
# default update runs 3.
#
#   benches/callgrind_tracker.sh [commit ...]          (default: HEAD)
#   CELLS="0.002 0.005 0" benches/callgrind_tracker.sh 74c7827 HEAD
#   CELLS=0.005 MEASUREMENTS="point plane" benches/callgrind_tracker.sh HEAD
#   ITERATIONS=3 CELLS=0.005 benches/callgrind_tracker.sh cb2738f HEAD   (the default update,
#       before and after issue 24)
#   VS_ICP=1 benches/callgrind_tracker.sh        (also: Open3D point-to-plane ICP against the
#       work tree's installed artreg, each called from Python on bench_tracker.py's speed cloud,
#       all threads counted, the difference of 22 and 2 calls; minutes under valgrind)
#   CACHE=1 benches/callgrind_tracker.sh ...     (also data-cache misses per update/call from
#       valgrind's cache simulator, set to this machine's caches: D1 = L1d 32 KiB 8-way and
#       LL = L2 1 MiB 8-way, 64 B lines; D1 misses are the L2 hits the grid lookups wait on)
#   benches/callgrind_tracker.sh WORKTREE        (the work tree's uncommitted artreg-core)
#
# Figures: BENCHMARKS.md, "Tracker". Needs valgrind; builds in a temporary directory.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d /tmp/artreg-callgrind.XXXXXX)
cells=${CELLS:-"0.002 0.005 0"}
measurements=${MEASUREMENTS:-default}
iterations=${ITERATIONS:-1}
if [ -n "${CACHE:-}" ]; then
    vg_cache=(--cache-sim=yes --I1=32768,8,64 --D1=32768,8,64 --LL=1048576,8,64)
else
    vg_cache=()
fi
# Prints "Ir D1-misses LL-data-misses" (the last two 0 without CACHE) of one valgrind run.
counts() {
    awk '/Collected :/ {
        if (NF >= 12) print $4, $8 + $9, $11 + $12; else print $4, 0, 0
    }'
}
# "per update" figures from the counts of n_a and n_b runs.
report() {
    local a b n=$3
    read -r -a a <<<"$1"
    read -r -a b <<<"$2"
    local ir=$(( (b[0] - a[0]) / n )) d1=$(( (b[1] - a[1]) / n )) ll=$(( (b[2] - a[2]) / n ))
    if [ -n "${CACHE:-}" ]; then
        echo "$ir instructions, $d1 D1 misses, $ll LL misses"
    else
        echo "$ir instructions"
    fi
}
[ $# -eq 0 ] && set -- HEAD
for rev in "$@"; do
    src="$work/$rev"
    mkdir -p "$src"
    if [ "$rev" = WORKTREE ]; then
        mkdir -p "$src/crates"
        cp "$repo/Cargo.toml" "$src/"
        cp -r "$repo/crates/artreg-core" "$src/crates/"
    else
        git -C "$repo" archive "$rev" Cargo.toml crates/artreg-core | tar -x -C "$src"
    fi
    for measurement in $measurements; do
    drv="$src/driver-$measurement"
    mkdir -p "$drv/src"
    cp "$repo/crates/artreg-core/benches/support/box_scene.rs" "$drv/src/"
    cat > "$drv/Cargo.toml" <<TOML
[package]
name = "driver"
version = "0.1.0"
edition = "2021"
[workspace]
[dependencies]
artreg-core = { path = "$src/crates/artreg-core" }
nalgebra = "0.35"
[profile.release]
lto = "thin"
TOML
    # The default driver names no measurement field, so it builds for commits before it existed.
    case "$measurement" in
        default) field="" ;;
        point) field="measurement: artreg_core::tracker::MeasurementKind::Point," ;;
        plane) field="measurement: artreg_core::tracker::MeasurementKind::Plane," ;;
        quadric) field="measurement: artreg_core::tracker::MeasurementKind::Quadric," ;;
        *) echo "unknown measurement $measurement" >&2; exit 1 ;;
    esac
    cat > "$drv/src/main.rs" <<RS
use artreg_core::lie::LieGroup;
use artreg_core::nn::SearchKind;
use artreg_core::tracker::{diag6, Tracker, TrackerConfig};
use artreg_core::SE3;
use std::hint::black_box;
mod box_scene;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let cell: f64 = a[1].parse().unwrap();
    let n: usize = a[2].parse().unwrap();
    let pose = SE3::exp(&nalgebra::Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7));
    let search = if cell > 0.0 { SearchKind::Grid { cell } } else { SearchKind::KdTree };
    let cfg = TrackerConfig { iterations: $iterations, search, $field ..TrackerConfig::default() };
    let model = box_scene::surface(2000, 0.0, false);
    let mut trk = Tracker::new(&model, pose, diag6(0.003, 0.03), cfg).unwrap();
    let pts = box_scene::scene(2000, &pose);
    for _ in 0..n {
        black_box(trk.update(&pts, &[], None).unwrap());
    }
}
RS
    (cd "$drv" && cargo build --release -q)
    for cell in $cells; do
        ir() {
            valgrind --tool=callgrind --callgrind-out-file=/dev/null "${vg_cache[@]}" \
                "$drv/target/release/driver" "$cell" "$1" 2>&1 | counts
        }
        a=$(ir 10)
        b=$(ir 110)
        echo "$rev $measurement cell=$cell iterations=$iterations: $(report "$a" "$b" 100) per update"
    done
    done
done
rm -rf "$work"
if [ -n "${VS_ICP:-}" ]; then
    for method in icp $measurements; do
        ir() {
            OMP_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file=/dev/null \
                "${vg_cache[@]}" "$repo/.venv/bin/python" "$repo/benches/bench_tracker.py" \
                --part calls --calls "$method:$1" 2>&1 | counts
        }
        a=$(ir 2)
        b=$(ir 22)
        echo "python $method: $(report "$a" "$b" 20) per call"
    done
fi
