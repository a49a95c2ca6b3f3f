#!/usr/bin/env bash
# Instructions per tracker update (valgrind callgrind; repeatable on a loaded machine), for the
# artreg-core of any commits: 100 updates of Q = |O| = 2000 on the box scene of
# crates/artreg-core/benches/support/box_scene.rs, one iteration, counted as the difference of
# 110 and 10 updates so the model's index build drops out. Cell 0 = kd-tree. MEASUREMENTS picks
# the measurement model(s): "point" (paper eq. 12, the default) and/or "plane" (commits from
# e46328f on).
#
#   benches/callgrind_tracker.sh [commit ...]          (default: HEAD)
#   CELLS="0.002 0.005 0" benches/callgrind_tracker.sh 74c7827 HEAD
#   CELLS=0.005 MEASUREMENTS="point plane" benches/callgrind_tracker.sh HEAD
#   VS_ICP=1 benches/callgrind_tracker.sh        (also: Open3D point-to-plane ICP against the
#       work tree's installed artreg, each called from Python on bench_tracker.py's speed cloud,
#       all threads counted, the difference of 22 and 2 calls; minutes under valgrind)
#
# Figures: BENCHMARKS.md, "Tracker". Needs valgrind; builds in a temporary directory.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d /tmp/artreg-callgrind.XXXXXX)
cells=${CELLS:-"0.002 0.005 0"}
measurements=${MEASUREMENTS:-point}
[ $# -eq 0 ] && set -- HEAD
for rev in "$@"; do
    src="$work/$rev"
    mkdir -p "$src"
    git -C "$repo" archive "$rev" Cargo.toml crates/artreg-core | tar -x -C "$src"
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
    # The point driver names no measurement field, so it builds for commits before it existed.
    if [ "$measurement" = plane ]; then
        field="measurement: artreg_core::tracker::MeasurementKind::Plane,"
    else
        field=""
    fi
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
    let cfg = TrackerConfig { iterations: 1, search, $field ..TrackerConfig::default() };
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
            valgrind --tool=callgrind --callgrind-out-file=/dev/null \
                "$drv/target/release/driver" "$cell" "$1" 2>&1 |
                awk '/refs:/ {gsub(",", "", $4); print $4}'
        }
        a=$(ir 10)
        b=$(ir 110)
        echo "$rev $measurement cell=$cell: $(( (b - a) / 100 )) instructions per update"
    done
    done
done
rm -rf "$work"
if [ -n "${VS_ICP:-}" ]; then
    for method in icp $measurements; do
        ir() {
            OMP_NUM_THREADS=1 valgrind --tool=callgrind --callgrind-out-file=/dev/null \
                "$repo/.venv/bin/python" "$repo/benches/bench_tracker.py" --part calls \
                --calls "$method:$1" 2>&1 | awk '/refs:/ {gsub(",", "", $4); print $4}'
        }
        a=$(ir 2)
        b=$(ir 22)
        echo "python $method: $(( (b - a) / 20 )) instructions per call"
    done
fi
