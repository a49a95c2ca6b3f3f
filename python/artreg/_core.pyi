# Hand-written stub of the native module artreg._core (checked by mypy.stubtest in CI).
# Each topic's bindings own one section; keep sections in the order of crates/artreg-py/src/lib.rs.
from typing import Any

import numpy as np
from numpy.typing import NDArray

__version__: str
# pyo3 fills __all__ with every name the module adds; each section appends its names here.
__all__ = [  # noqa: RUF022 (grouped by section, not sorted)
    "__version__",
    # se3
    "se3_adjoint",
    "se3_compose",
    "se3_exp",
    "se3_inverse",
    "se3_left_jacobian",
    "se3_left_jacobian_inverse",
    "se3_log",
    "se3_minus",
    "se3_plus",
    "se3_right_jacobian",
    "se3_right_jacobian_inverse",
    "se3_transform_points",
    "so3_from_quaternion",
    "so3_to_quaternion",
    # nn
    "ModelIndex",
    # tracker
    "Tracker",
    "tracker_default_config",
    "tracker_multi_update",
    # perception
    "cloud_knn",
    "cloud_normals",
    "graph_components",
    "depth_boundaries",
    "plane_inlier_counts",
    "segment_gaps",
    "cloud_knn_within",
    "cloud_pairs",
    "spread_labels",
    "frame_split",
    "frame_points",
    "voxel_means",
    "region_graph",
]

_F64 = NDArray[np.float64]

# --- se3 (crates/artreg-py/src/se3.rs) ---------------------------------------------------
def se3_exp(xi: Any) -> _F64: ...
def se3_log(T: Any) -> _F64: ...
def se3_inverse(T: Any) -> _F64: ...
def se3_adjoint(T: Any) -> _F64: ...
def se3_left_jacobian(xi: Any) -> _F64: ...
def se3_right_jacobian(xi: Any) -> _F64: ...
def se3_left_jacobian_inverse(xi: Any) -> _F64: ...
def se3_right_jacobian_inverse(xi: Any) -> _F64: ...
def se3_compose(T1: Any, T2: Any) -> _F64: ...
def se3_plus(T: Any, xi: Any) -> _F64: ...
def se3_minus(T1: Any, T2: Any) -> _F64: ...
def se3_transform_points(T: Any, points: Any) -> _F64: ...
def so3_from_quaternion(q: Any) -> _F64: ...
def so3_to_quaternion(R: Any) -> _F64: ...

# --- nn (crates/artreg-py/src/nn.rs) -----------------------------------------------------
import typing as _typing  # noqa: E402

@_typing.final
class ModelIndex:
    """Exact nearest-neighbour index over a model cloud; ties go to the lowest index."""

    def __new__(
        cls, points: Any, kind: str = "kdtree", cell: float = 0.002, margin: float = 0.0
    ) -> ModelIndex: ...
    def query(self, queries: Any) -> tuple[NDArray[np.int64], _F64]: ...
    def normals(self) -> _F64: ...
    def mean_spacing(self) -> float: ...
    @property
    def points(self) -> _F64: ...
    @property
    def kind(self) -> str: ...
    @property
    def cell(self) -> float | None: ...
    @property
    def nbytes(self) -> int: ...
    def __len__(self) -> int: ...

# --- tracker (crates/artreg-py/src/tracker.rs) -------------------------------------------
from typing import final  # noqa: E402

_Estimate = tuple[_F64, _F64, float, float, float, bool, int, int, int, _F64, _F64]

@final
class Tracker:
    """One part's tracker (native half of artreg.Tracker)."""

    def __new__(
        cls,
        model_points: Any,
        world_T_part: Any,
        covariance: Any,
        config: dict[str, Any],
        model_normals: Any | None = None,
    ) -> Tracker: ...
    @staticmethod
    def from_index(
        index: ModelIndex,
        world_T_part: Any,
        covariance: Any,
        config: dict[str, Any],
        model_normals: Any | None = None,
    ) -> Tracker: ...
    @staticmethod
    def from_segment(
        points: Any,
        up: Any,
        complete: bool,
        support: float | None,
        covariance: Any,
        config: dict[str, Any],
    ) -> Tracker: ...
    def update(
        self, scene_points: Any, tactile_points: Any | None = None, increment: Any | None = None
    ) -> _Estimate: ...
    def predict(self, increment: Any | None = None) -> None: ...
    def reset(self, world_T_part: Any, covariance: Any) -> None: ...
    @property
    def world_T_part(self) -> _F64: ...
    @property
    def covariance(self) -> _F64: ...
    @property
    def lost(self) -> bool: ...
    @property
    def model_points(self) -> _F64: ...
    @property
    def spacing(self) -> float: ...

def tracker_multi_update(
    trackers: list[Tracker],
    segments: list[Any],
    tactile_points: Any | None = None,
    increments: list[Any] | None = None,
) -> tuple[list[_Estimate], tuple[_F64, _F64]]: ...
def tracker_default_config() -> dict[str, Any]: ...

# --- perception (crates/artreg-py/src/perception.rs) -------------------------------------
def cloud_knn(points: Any, k: int, cell: float) -> tuple[NDArray[np.int64], _F64]: ...
def cloud_normals(points: Any, neighbours: Any, viewpoint: Any) -> tuple[_F64, _F64]: ...
def graph_components(n: int, edges: Any) -> NDArray[np.int64]: ...
def depth_boundaries(
    depth: Any,
    keep: Any,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    jump_factor: float,
    valley_depth: float,
    valley_stencil: int,
    valley_noise: tuple[float, float, float] = ...,
) -> NDArray[np.bool_]: ...
def plane_inlier_counts(
    points: Any, normals: Any, offsets: Any, threshold: float
) -> NDArray[np.int64]: ...
def segment_gaps(
    start: Any,
    end: Any,
    depth: Any,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    tolerance: float,
    samples: int,
    tolerance_noise: tuple[float, float, float] = ...,
) -> NDArray[np.bool_]: ...
def cloud_knn_within(
    reference: Any, queries: Any, k: int, radius: float, cell: float | None = None
) -> tuple[NDArray[np.int64], _F64]: ...
def cloud_pairs(points: Any, radius: float) -> NDArray[np.int64]: ...
def spread_labels(labels: Any, edges: Any, steps: int) -> NDArray[np.int64]: ...
def frame_split(
    depth: Any,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    normal: Any,
    offset: float,
    plane_distance: float,
    table_sigmas: float,
    min_band: float,
    foot_sigmas: float,
    max_height: float,
    stride: int,
    bins: int,
    min_samples: int,
    fallback_sigma: float,
) -> dict[str, Any]: ...
def frame_points(
    depth: Any, fx: float, fy: float, cx: float, cy: float, world_t_camera: Any, pixels: Any
) -> _F64: ...
def voxel_means(
    points: Any,
    colors: Any,
    depth: Any,
    voxel_size: float,
    edge_noise: tuple[float, float, float] = ...,
) -> tuple[NDArray[np.int64], NDArray[np.int64], _F64, _F64]: ...
def region_graph(
    points: Any,
    colors: Any,
    scale: Any,
    viewpoint: Any,
    *,
    k: int,
    cell: float,
    max_edge: float,
    outlier_std_ratio: float,
    min_normal_cos: float,
    max_tangent_offset: float,
    convex_margin: float,
    concave_tolerance: float,
    colour_threshold: float,
    brightness_weight: float,
    min_facing: float,
    depth: Any | None = None,
    fx: float = 0.0,
    fy: float = 0.0,
    cx: float = 0.0,
    cy: float = 0.0,
    camera_t_world: Any | None = None,
    gap_tolerance: float = 0.0,
    gap_noise: tuple[float, float, float] = ...,
    samples: int = 5,
) -> dict[str, Any]: ...
