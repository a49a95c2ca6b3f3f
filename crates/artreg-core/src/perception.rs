//! Perception's numerical core (paper Sec. 3.4.1): the neighbour graph (exact k nearest on a
//! grid), PCA normals, connected components, depth-image tests and RANSAC scores. The Python
//! pipeline is `artreg.perception.segment`; the bindings are `artreg-py`'s `perception.rs`.

mod edges;
mod frame;
mod graph;
mod grid;
mod image;
mod noise;
mod normals;
mod plane;
mod voxel;

pub use edges::{
    region_graph, ColourFeature, DepthView, GraphParams, RegionGraph, COLOUR_FLOOR, DARK_LEVEL,
};
pub use frame::{back_project, split_frame, FrameSplit, SplitParams};
pub use graph::{components, spread_labels};
pub use grid::{knn_self, knn_within, pairs_within};
pub use image::{boundary_mask, segment_gaps, Pinhole};
pub use noise::{measure_noise, NoiseScaled, RangeNoise};
pub use normals::pca_normals;
pub use plane::plane_inlier_counts;
pub use voxel::{level_size, voxel_means, Voxels, MAX_LEVEL};

#[cfg(test)]
pub(crate) mod testing {
    /// A seeded cloud: a jittered surface patch, a dense cluster, a few far points.
    pub(crate) fn cloud(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        };
        (0..n)
            .map(|i| match i % 10 {
                0 => [next() * 2.0, next() * 2.0, next() * 2.0],
                1 | 2 => [
                    0.5 + 0.002 * next(),
                    0.5 + 0.002 * next(),
                    0.5 + 0.002 * next(),
                ],
                _ => [0.3 * next(), 0.3 * next(), 0.01 * next()],
            })
            .collect()
    }
}
