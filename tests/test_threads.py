"""Trackers and threads (issue 10).

The filter steps release the GIL, so trackers updated from several Python threads run at
once; they must give bit-identical results to a serial run. One tracker shared between
threads is made safe by a per-tracker lock (the rule in the Tracker docstring and README,
"Robustness"): calls take turns, and nothing raises "Already borrowed".
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from artreg import MultiTracker, Tracker, TrackerConfig, se3

THREADS = 4
FRAMES = 12


def _part(k: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Part `k`: a seeded model and its frames (a slow screw motion, noise, some outliers)."""
    rng = np.random.default_rng(100 + k)
    model = rng.uniform(-0.04, 0.04, size=(800, 3))
    step = se3.exp(np.r_[0.002, -0.001, 0.0005, 0.0, 0.0, 0.01 * (k + 1)])
    T, frames = np.eye(4), []
    for _ in range(FRAMES):
        T = step @ T
        seen = model[rng.random(len(model)) < 0.8]
        noisy = se3.transform_points(T, seen) + rng.normal(0, 0.001, seen.shape)
        frames.append(np.vstack([noisy, rng.uniform(-0.2, 0.2, size=(40, 3))]))
    return model, frames


PARTS = [_part(k) for k in range(THREADS)]


def _track(k: int, config: TrackerConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    model, frames = PARTS[k]
    trk = Tracker(model, np.eye(4), config)
    out = []
    for f in frames:
        est = trk.update(f)
        out.append((est.world_T_part, est.covariance))
    return out


def _in_threads(jobs: list[Callable[[], object]]) -> list[object]:
    """Runs the jobs in threads started together; re-raises the first error."""
    results: list[object] = [None] * len(jobs)
    errors: list[BaseException] = []
    barrier = threading.Barrier(len(jobs))

    def run(i: int) -> None:
        try:
            barrier.wait()
            results[i] = jobs[i]()
        except BaseException as e:  # handed to the main thread
            errors.append(e)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(len(jobs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return results


def _assert_identical(a: list, b: list) -> None:
    for (pa, ca), (pb, cb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(ca, cb)


def test_trackers_in_parallel_threads_equal_serial_runs_bit_for_bit() -> None:
    for config in (TrackerConfig(), TrackerConfig(search="kdtree")):
        serial = [_track(k, config) for k in range(THREADS)]
        parallel = _in_threads([lambda k=k, c=config: _track(k, c) for k in range(THREADS)])
        for s, p in zip(serial, parallel, strict=True):
            _assert_identical(s, p)  # type: ignore[arg-type]


def test_multitrackers_in_parallel_threads_equal_serial_runs() -> None:
    def run(pair: int) -> list[tuple[np.ndarray, np.ndarray]]:
        a, b = 2 * pair % THREADS, (2 * pair + 1) % THREADS
        shift = np.eye(4)
        shift[0, 3] = 0.3  # part b stands 30 cm away from part a
        trks = [
            Tracker(PARTS[a][0], np.eye(4), TrackerConfig()),
            Tracker(PARTS[b][0], shift, TrackerConfig()),
        ]
        mt = MultiTracker(trks)
        out = []
        for fa, fb in zip(PARTS[a][1], PARTS[b][1], strict=True):
            ests = mt.update([fa, se3.transform_points(shift, fb)]).estimates
            out.extend((e.world_T_part, e.covariance) for e in ests)
        return out

    serial = [run(p) for p in range(2)]
    parallel = _in_threads([lambda p=p: run(p) for p in range(2)])
    for s, p in zip(serial, parallel, strict=True):
        _assert_identical(s, p)  # type: ignore[arg-type]


def test_one_tracker_shared_by_threads_is_safe_and_applies_every_frame_once() -> None:
    model, frames = PARTS[0]
    frame = frames[0]  # every call applies the same frame, so any order gives one answer
    per_thread = 6
    shared = Tracker(model, np.eye(4), TrackerConfig())

    def hammer() -> int:
        for _ in range(per_thread):
            shared.update(frame)
            _ = shared.world_T_part, shared.covariance, shared.lost  # reads while others write
        return per_thread

    assert _in_threads([hammer] * THREADS) == [per_thread] * THREADS
    serial = Tracker(model, np.eye(4), TrackerConfig())
    for _ in range(THREADS * per_thread):
        serial.update(frame)
    np.testing.assert_array_equal(shared.world_T_part, serial.world_T_part)
    np.testing.assert_array_equal(shared.covariance, serial.covariance)


def test_a_multitracker_and_direct_calls_on_a_shared_tracker_take_turns() -> None:
    model, frames = PARTS[1]
    shared = Tracker(model, np.eye(4), TrackerConfig())
    other = Tracker(PARTS[2][0], se3.exp(np.r_[0.3, 0, 0, 0, 0, 0]), TrackerConfig())
    multi = MultiTracker([shared, other])

    def direct() -> None:
        for f in frames[:6]:
            shared.update(f)
            shared.predict()

    def together() -> None:
        for f in frames[:6]:
            multi.update([f])

    _in_threads([direct, together, direct])
    P = shared.covariance
    assert np.abs(P - P.T).max() <= 1e-12 * np.abs(P).max()
    assert np.linalg.eigvalsh(P).min() > 0
