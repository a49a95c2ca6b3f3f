"""Live visualisation with rerun: one small interface every runner calls.

:class:`RerunLog` writes a ``.rrd`` file (open it with ``rerun FILE.rrd``), or streams to a
viewer it spawns or to one already running (rerun's own save / spawn / connect sinks; on the
command line ``--viz rerun``, ``rerun:spawn``, ``rerun:connect[:URL]``), with, on the
timelines ``frame`` (sequence) and ``time`` (seconds):

=============================== ============ ============================================
entity path                     archetype    what
=============================== ============ ============================================
``world/camera``                Transform3D  the camera's pose (``world_T_camera``)
``world/camera/image``          Pinhole      its intrinsics (OpenCV axes: x right, y down)
``world/camera/image``          Image        the colour image
``world/camera/image/depth``    DepthImage   the depth image, metres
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

__all__ = [
    "INSTALL_HINT",
    "SINKS",
    "NullLog",
    "RerunLog",
    "RerunUnavailable",
    "active",
    "parse_viz",
    "session",
]

#: Where a rerun log goes: a ``.rrd`` file, a viewer it starts, or a viewer already running.
SINKS = ("save", "spawn", "connect")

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
    """A rerun recording: into `path`, or streamed to a viewer (see the module docstring for
    what is logged).

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file (its folder is created) for the ``save`` sink; unused otherwise.
    app_id : str
        rerun application id.
    max_points : int
        Clouds are subsampled to about this many points (the file stays small).
    sink : {"save", "spawn", "connect"}
        Write `path`; start a viewer and stream to it; or stream to a running viewer.
    url : str, optional
        The running viewer's address for ``connect`` (rerun's default when None,
        ``rerun+http://127.0.0.1:9876/proxy``).

    Raises
    ------
    RerunUnavailable
        rerun-sdk is not installed (the message says how to install it).
    ValueError
        An unknown `sink`, or a `url` without ``connect``.
    """

    def __init__(
        self,
        path: str | Path,
        app_id: str = "artreg",
        max_points: int = 20000,
        *,
        sink: str = "save",
        url: str | None = None,
    ) -> None:
        if sink not in SINKS:
            raise ValueError(f"sink must be one of {SINKS}, got {sink!r}")
        if url is not None and sink != "connect":
            raise ValueError(f"url is for the 'connect' sink, got sink={sink!r}")
        try:
            import rerun as rr
        except ImportError:
            raise RerunUnavailable(INSTALL_HINT) from None
        self._rr = rr
        self.max_points = int(max_points)
        self._rec = rr.RecordingStream(app_id)
        if sink == "save":
            self.path = Path(path)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._rec.save(str(self.path))
        elif sink == "spawn":
            self._rec.spawn()
        else:
            self._rec.connect_grpc(url)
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
        self._camera(rgbd)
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

    def _camera(self, rgbd: Any) -> None:
        """The camera's pose, pinhole, colour and depth images (a frame that has them)."""
        rr = self._rr
        K = getattr(rgbd, "intrinsics", None)
        if K is None or getattr(rgbd, "rgb", None) is None:
            return
        T = np.asarray(rgbd.world_T_camera, dtype=np.float64)
        q = se3.to_quaternion(T[:3, :3])
        self._rec.log(
            "world/camera", rr.Transform3D(translation=T[:3, 3], quaternion=rr.Quaternion(xyzw=q))
        )
        self._rec.log(
            "world/camera/image",
            rr.Pinhole(
                focal_length=[K.fx, K.fy],
                principal_point=[K.cx, K.cy],
                width=K.width,
                height=K.height,
                camera_xyz=rr.ViewCoordinates.RDF,
            ),
        )
        self._rec.log("world/camera/image", rr.Image(np.asarray(rgbd.rgb)))
        self._rec.log("world/camera/image/depth", rr.DepthImage(np.asarray(rgbd.depth), meter=1.0))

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


def parse_viz(kind: str | None) -> tuple[str, str | None] | None:
    """``--viz``'s value as (sink, url); None for no visualisation.

    ``none`` (or None) -> None; ``rerun`` or ``rerun:save`` -> a ``.rrd`` file;
    ``rerun:spawn`` -> a viewer started for the run; ``rerun:connect`` or
    ``rerun:connect:URL`` -> a viewer already running (rerun's default address, or URL).

    Raises
    ------
    ValueError
        Anything else; the message lists the forms.
    """
    if kind in (None, "none"):
        return None
    head, _, rest = str(kind).partition(":")
    sink, _, url = rest.partition(":")
    sink = sink or "save"
    if head != "rerun" or sink not in SINKS or (url and sink != "connect"):
        raise ValueError(
            f"kind must be 'none', 'rerun', 'rerun:save', 'rerun:spawn' or "
            f"'rerun:connect[:URL]', got {kind!r}"
        )
    return sink, url or None


@contextlib.contextmanager
def session(kind: str | None, path: str | Path) -> Iterator[NullLog]:
    """Make a log for ``--viz kind`` the :func:`active` one for the ``with`` block.

    Parameters
    ----------
    kind : str or None
        ``none``, ``rerun`` (``rerun:save``), ``rerun:spawn`` or ``rerun:connect[:URL]``
        (:func:`parse_viz`).
    path : str or Path
        The ``.rrd`` file of the ``save`` sink.

    Yields
    ------
    RerunLog, or NullLog when `kind` is none or rerun is missing (the install hint is then
    printed to stderr).
    """
    global _ACTIVE
    target = parse_viz(kind)
    log: NullLog = NullLog()
    if target is not None:
        try:
            log = RerunLog(path, sink=target[0], url=target[1])
        except RerunUnavailable as exc:
            print(str(exc), file=sys.stderr)
    previous, _ACTIVE = _ACTIVE, log
    try:
        yield log
    finally:
        _ACTIVE = previous
        log.close()
