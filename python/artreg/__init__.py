"""artreg: visuo-tactile pose tracking and manipulation of unseen (articulated) objects.

The numerical core (SE(3), the manifold UKF, correspondence search) is Rust, exposed as
``artreg._core``; this package adds the Python-facing API and, behind optional extras,
perception (``artreg[perception]``), simulation (``artreg[sim]``) and benchmarks
(``artreg[bench]``).
"""

from artreg import se3
from artreg._core import __version__
from artreg.registration import (
    RegistrationConfig,
    RegistrationResult,
    register,
    register_parts,
    register_segments,
)
from artreg.tracking import MultiTracker, PoseEstimate, Tracker, TrackerConfig

__all__ = [
    "MultiTracker",
    "PoseEstimate",
    "RegistrationConfig",
    "RegistrationResult",
    "Tracker",
    "TrackerConfig",
    "__version__",
    "register",
    "register_parts",
    "register_segments",
    "se3",
]
