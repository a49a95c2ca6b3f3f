"""Depth noise against range, measured on the support plane of every frame.

A depth sensor's noise grows with range: a structured-light Kinect's roughly as z^2, with
disparity steps of 2 mm at 0.8 m and 5 mm at 1.35 m. Its neighbouring pixels' errors are
also correlated (it matches 9 x 9 windows), so averaging 3 x 3 pixels divides its noise by
~1.2, where it divides a simulated sensor's independent noise by 3. Lengths tuned on one
sensor at one range then break on another: on real Kinect frames, 3 mm voxel means were as
noisy as the simulator's single pixels, and region growing fell apart into fragments.

The support plane is a flat surface seen at the objects' ranges in every frame. The
segmentation fits ``sigma(z) = a + b z^2`` (the form of the Kinect's and the simulator's
noise models) to the plane's residuals in depth bins, for single pixels and for 3 x 3 pixel
means (what a node of the downsampled cloud averages, correlation included; Rust:
``artreg_core::perception::measure_noise``), and scales its lengths by them
(:class:`artreg.perception.SegmentationConfig`: ``*_noise_factor``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class RangeNoise:
    """Depth noise standard deviations ``a + b z^2`` (metres, z in metres).

    Attributes
    ----------
    pixel : (float, float)
        ``(a, b)`` of a single pixel's noise along the plane normal.
    block : (float, float)
        ``(a, b)`` of the noise of a 3 x 3 pixel mean.
    measured : bool
        False when the plane showed too little to measure (then ``pixel`` is the plane
        inliers' spread and ``block`` zero: the fixed lengths apply).
    """

    pixel: tuple[float, float]
    block: tuple[float, float]
    measured: bool = True

    def pixel_sigma(self, z: ArrayLike) -> NDArray[np.float64]:
        """Single-pixel noise at depth ``z``."""
        return self.pixel[0] + self.pixel[1] * np.square(np.asarray(z, dtype=np.float64))

    def block_sigma(self, z: ArrayLike) -> NDArray[np.float64]:
        """3 x 3 pixel-mean noise at depth ``z``."""
        return self.block[0] + self.block[1] * np.square(np.asarray(z, dtype=np.float64))
