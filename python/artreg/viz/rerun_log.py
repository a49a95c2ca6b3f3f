"""Live visualisation with rerun: one small interface every runner calls.

:class:`RerunLog` writes a ``.rrd`` file (open it with ``rerun FILE.rrd``; no viewer is
started here) with, on the timelines ``frame`` (sequence) and ``time`` (seconds):

=============================== ============ ============================================
entity path                     archetype    what
=============================== ============ ============================================
``world/cloud``                 Points3D     the frame's valid pixels, coloured
``world/segments/<i>``          Points3D     segment i's points, one colour per segment
``world/parts/<i>``             Transform3D  part i's pose (``world_T_part``)
``world/parts/<i>/axes``        Arrows3D     its frame's axes (x red, y green, z blue)
``world/parts/<i>/covariance``  Ellipsoids3D 3-sigma of the position covariance, part frame
``world/tactile/<pad>``         Arrows3D     each pressed taxel's force (normal direction)
``plots/tactile/<pad>``         Scalars      the pad's total normal force, N
``plots/parts/<i>/sigma_mm``    Scalars      1-sigma position uncertainty
``plots/parts/<i>/gt_error_mm`` Scalars      error against ground truth (when known)
=============================== ============ ============================================

The runners use the module-level :func:`active` log (a no-op :class:`NullLog` unless a
:func:`session` is open), so their code has no branch for "visualising or not". rerun is the
``rerun`` extra (``pip install 'artreg[rerun]'``); without it :func:`session` says how to
install it and the run goes on without a ``.rrd``.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3

__all__ = ["INSTALL_HINT", "NullLog", "RerunLog", "RerunUnavailable", "active", "session"]

INSTALL_HINT = (
    "--viz rerun needs the rerun extra: pip install 'artreg[rerun]' (or pip install rerun-sdk); "
    "going on without it (the PNGs are still written)"
)
_PALETTE = np.array(
    [
        [228, 26, 28],
        [55, 126, 184],
        [77, 175, 74],
        [152, 78, 163],
        [255, 127, 0],
        [166, 86, 40],
        [247, 129, 191],
        [153, 153, 153],
    ],
    dtype=np.uint8,
)


class RerunUnavailable(ImportError):
    """rerun-sdk is not installed."""


class NullLog:
    """The log used when nothing is visualised: every call does nothing."""

    path: Path | None = None

    def frame(self, *args: Any, **kwargs: Any) -> None:
        """Log a frame (ignored)."""

    def parts(self, *args: Any, **kwargs: Any) -> None:
        """Log part poses (ignored)."""

    def tactile(self, *args: Any, **kwargs: Any) -> None:
        """Log tactile readings (ignored)."""

    def close(self) -> None:
        """Nothing to close."""


class RerunLog(NullLog):
    """Writes a rerun recording to `path` (see the module docstring for what is logged).

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file (its folder is created).
    app_id : str
        rerun application id.
    max_points : int
        Clouds are subsampled to about this many points (the file stays small).

    Raises
    ------
    RerunUnavailable
        rerun-sdk is not installed (the message says how to install it).
    """

    def __init__(self, path: str | Path, app_id: str = "artreg", max_points: int = 20000) -> None:
        try:
            import rerun as rr
        except ImportError:
            raise RerunUnavailable(INSTALL_HINT) from None
        self._rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.max_points = int(max_points)
        self._rec = rr.RecordingStream(app_id)
        self._rec.save(str(self.path))
        self._rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._frame = -1

    def _time(self, timestamp: float | None) -> None:
        self._frame += 1
        self._rec.set_time("frame", sequence=self._frame)
        if timestamp is not None:
            self._rec.set_time("time", duration=float(timestamp))

    def _thin(self, *arrays: NDArray[Any]) -> list[NDArray[Any]]:
        n = len(arrays[0])
        step = max(1, -(-n // self.max_points))
        return [a[::step] for a in arrays]

    def frame(
        self,
        frame: Any,
        segments: Sequence[Any] = (),
        tactile: Sequence[Any] = (),
        tactile_names: Sequence[str] = (),
    ) -> None:
        """Start a new time step and log the frame's cloud, its segments and the pads.

        Parameters
        ----------
        frame : RGBDFrame or RecordedFrame
            Anything with ``to_point_cloud`` (RGBDFrame) or ``to_rgbd``, and ``timestamp``.
        segments : sequence of Part
        tactile : sequence of TactileReading, or of sensors (anything with ``read()``)
            Sensors are read here (a runner passes its pads as they are).
        tactile_names : sequence of str
            Default: each sensor's ``name``, else ``pad<i>``.
        """
        rr = self._rr
        self._time(getattr(frame, "timestamp", None))
        rgbd = frame.to_rgbd() if hasattr(frame, "to_rgbd") else frame
        cloud = rgbd.to_point_cloud(stride=2)
        pts, cols = self._thin(cloud.points, cloud.colors)
        self._rec.log("world/cloud", rr.Points3D(pts, colors=cols, radii=0.001))
        for i, part in enumerate(segments):
            (p,) = self._thin(np.asarray(part.points))
            self._rec.log(
                f"world/segments/{i}",
                rr.Points3D(p, colors=_PALETTE[i % len(_PALETTE)], radii=0.0015),
            )
        self.tactile(tactile, tactile_names)

    def parts(
        self,
        poses: Sequence[NDArray[np.float64]],
        covariances: Sequence[NDArray[np.float64]] | None = None,
        gt_errors: Sequence[float | None] | None = None,
    ) -> None:
        """Log every part's frame, its 3-sigma position ellipsoid and its scalars."""
        rr = self._rr
        for i, T in enumerate(poses):
            T = np.asarray(T, dtype=np.float64)
            base = f"world/parts/{i}"
            q = se3.to_quaternion(T[:3, :3])
            self._rec.log(
                base, rr.Transform3D(translation=T[:3, 3], quaternion=rr.Quaternion(xyzw=q))
            )
            self._rec.log(
                f"{base}/axes",
                rr.Arrows3D(
                    vectors=0.05 * np.eye(3), colors=[[255, 0, 0], [0, 255, 0], [0, 0, 255]]
                ),
            )
            if covariances is not None:
                # The translational block is in the part frame (right perturbation), the
                # entity's own frame: the ellipsoid's axes are its eigenvectors.
                C = np.asarray(covariances[i], dtype=np.float64)[:3, :3]
                w, V = np.linalg.eigh(0.5 * (C + C.T))
                if np.linalg.det(V) < 0:
                    V[:, 0] *= -1
                half = 3.0 * np.sqrt(np.clip(w, 0.0, None))
                self._rec.log(
                    f"{base}/covariance",
                    rr.Ellipsoids3D(
                        half_sizes=[half],
                        quaternions=[rr.Quaternion(xyzw=se3.to_quaternion(V))],
                        colors=_PALETTE[i % len(_PALETTE)],
                    ),
                )
                sigma = float(np.sqrt(max(np.trace(C), 0.0)))
                self._rec.log(f"plots/parts/{i}/sigma_mm", rr.Scalars(1000.0 * sigma))
            err = gt_errors[i] if gt_errors is not None and i < len(gt_errors) else None
            if err is not None:
                self._rec.log(f"plots/parts/{i}/gt_error_mm", rr.Scalars(1000.0 * float(err)))

    def tactile(self, readings: Sequence[Any], names: Sequence[str] = ()) -> None:
        """Log each pad's pressed taxels as force arrows and its total normal force.

        `readings` are TactileReadings or sensors with ``read()`` (and ``name``).
        """
        rr = self._rr
        for i, item in enumerate(readings):
            r = item.read() if hasattr(item, "read") else item
            name = names[i] if i < len(names) else getattr(item, "name", f"pad{i}")
            fn = np.asarray(r.forces)[:, 0]
            on = fn > 0
            # Arrows point into what the pad touches, 1 cm per newton.
            self._rec.log(
                f"world/tactile/{name}",
                rr.Arrows3D(
                    origins=np.asarray(r.positions)[on],
                    vectors=np.asarray(r.normals)[on] * fn[on, None] * 0.01,
                    colors=[255, 200, 0],
                ),
            )
            self._rec.log(f"plots/tactile/{name}", rr.Scalars(float(fn.sum())))

    def close(self) -> None:
        """Flush and close the ``.rrd`` file."""
        self._rec.flush()
        self._rec.disconnect()


_ACTIVE: NullLog = NullLog()


def active() -> NullLog:
    """The log runners write to: the open :func:`session`'s, else a :class:`NullLog`."""
    return _ACTIVE


@contextlib.contextmanager
def session(kind: str | None, path: str | Path) -> Iterator[NullLog]:
    """Make a log for ``--viz kind`` the :func:`active` one for the ``with`` block.

    Parameters
    ----------
    kind : {"rerun", "none", None}
    path : str or Path
        The ``.rrd`` file.

    Yields
    ------
    RerunLog, or NullLog when `kind` is none or rerun is missing (the install hint is then
    printed to stderr).
    """
    global _ACTIVE
    if kind not in (None, "none", "rerun"):
        raise ValueError(f"kind must be 'rerun' or 'none', got {kind!r}")
    log: NullLog = NullLog()
    if kind == "rerun":
        try:
            log = RerunLog(path)
        except RerunUnavailable as exc:
            print(str(exc), file=sys.stderr)
    previous, _ACTIVE = _ACTIVE, log
    try:
        yield log
    finally:
        _ACTIVE = previous
        log.close()
