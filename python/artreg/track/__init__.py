"""Track recorded data: a recording folder or a ROS bag, segmented and tracked frame by frame.

:class:`FrameTracker` is the pipeline (the same live and on replay); :func:`open_source`
opens a folder or a bag; :mod:`artreg.track.cli` is ``artreg track``;
:mod:`artreg.track.outputs` writes the trajectories and plots.
"""

from artreg.track.pipeline import FrameResult, FrameTracker, PartState, TrackConfig
from artreg.track.sources import open_source

__all__ = ["FrameResult", "FrameTracker", "PartState", "TrackConfig", "open_source"]
