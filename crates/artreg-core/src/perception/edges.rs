//! The region-growing graph of a downsampled cloud in one pass (paper Sec. 3.4.1): k nearest
//! neighbours, statistical outliers, PCA normals, and per edge the geometry, colour and
//! free-space tests (`artreg.perception.regions` documents the tests).

use super::grid::knn_self;
use super::image::{segment_gaps, Pinhole};
use super::noise::NoiseScaled;
use super::normals::pca_normals;
use crate::error::{Error, Result};

/// Floor added to every colour channel before its direction is taken: dark pixels' hue is
/// mostly sensor noise (`artreg.perception.colour`).
pub const COLOUR_FLOOR: f64 = 0.02;
/// Mean RGB under which two colours' hue is not compared.
pub const DARK_LEVEL: f64 = 0.05;

/// Colour features: unit direction of `rgb + floor`, log of its mean brightness, and the mean
/// brightness of the clipped colour (`artreg.perception.colour.colour_features`).
#[derive(Debug, Clone, Copy)]
pub struct ColourFeature {
    /// Unit RGB direction.
    pub direction: [f64; 3],
    /// `ln(mean(rgb + floor))`.
    pub log_brightness: f64,
    /// `mean(rgb)`, clipped to `[0, 1]`.
    pub brightness: f64,
}

impl ColourFeature {
    /// The feature of an RGB colour in `[0, 1]` (values outside are clipped).
    pub fn new(rgb: [f64; 3], floor: f64) -> ColourFeature {
        let raw = rgb.map(|v| v.clamp(0.0, 1.0));
        let c = raw.map(|v| v + floor);
        let norm = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        ColourFeature {
            direction: c.map(|v| v / norm),
            log_brightness: ((c[0] + c[1] + c[2]) / 3.0).ln(),
            brightness: (raw[0] + raw[1] + raw[2]) / 3.0,
        }
    }

    /// Chord between the directions (0 when both are darker than [`DARK_LEVEL`]) plus
    /// `brightness_weight` times the log-brightness difference.
    pub fn distance(&self, other: &ColourFeature, brightness_weight: f64) -> f64 {
        let chroma = if self.brightness < DARK_LEVEL && other.brightness < DARK_LEVEL {
            0.0
        } else {
            let d = [0, 1, 2].map(|a| self.direction[a] - other.direction[a]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        chroma + brightness_weight * (self.log_brightness - other.log_brightness).abs()
    }
}

/// The depth image the cloud was seen in, for the free-space test.
#[derive(Debug, Clone)]
pub struct DepthView<'a> {
    /// Row-major depth (metres, 0: invalid), `h x w`.
    pub depth: &'a [f64],
    /// Rows.
    pub h: usize,
    /// Columns.
    pub w: usize,
    /// Its pinhole.
    pub camera: Pinhole,
    /// World to camera: rotation and translation.
    pub rot: [[f64; 3]; 3],
    /// See `rot`.
    pub trans: [f64; 3],
    /// How far behind a segment's sample the seen surface must lie to be a gap.
    pub tolerance: NoiseScaled,
    /// Samples per segment.
    pub samples: usize,
}

/// Parameters of [`region_graph`] (`artreg.perception.SegmentationConfig` documents them).
#[derive(Debug, Clone, Copy)]
pub struct GraphParams {
    /// Neighbours per node.
    pub k: usize,
    /// The grid cell of the neighbour search (any positive value; speed only).
    pub cell: f64,
    /// Longest edge between two nodes of scale 1 (metres); a pair's limit is this times the
    /// larger of their scales.
    pub max_edge: f64,
    /// Statistical outlier threshold, in standard deviations of the mean neighbour distance.
    pub outlier_std_ratio: f64,
    /// Cosine of the largest angle between a smooth edge's normals.
    pub min_normal_cos: f64,
    /// Largest |n . x| of a smooth edge (x its unit direction, n the mean normal).
    pub max_tangent_offset: f64,
    /// Least `(n_i - n_j) . x_ij` of a convex edge.
    pub convex_margin: f64,
    /// Smooth edges turning concave by more than this are cut.
    pub concave_tolerance: f64,
    /// Per-edge colour distance limit.
    pub colour_threshold: f64,
    /// Weight of the log-brightness difference.
    pub brightness_weight: f64,
    /// Nodes whose |cos(normal, line of sight)| is lower do not grow regions.
    pub min_facing: f64,
}

/// The region-growing graph of a cloud (see [`region_graph`]).
#[derive(Debug, Clone, Default)]
pub struct RegionGraph {
    /// Undirected edges `(i, j)`, `i < j`, by `i` then by rank among `i`'s neighbours.
    pub edges: Vec<[u32; 2]>,
    /// Per edge: passes the smoothness-or-convexity test.
    pub geometric: Vec<bool>,
    /// Per edge: `(n_i - n_j) . x_ij` (> 0 convex).
    pub convexity: Vec<f64>,
    /// Per edge: the end colours are within the colour threshold.
    pub coloured: Vec<bool>,
    /// Per edge: does not cross free space (edges failing geometry are not tested: true).
    pub free: Vec<bool>,
    /// Per node: not a statistical outlier.
    pub keep: Vec<bool>,
    /// Per node: kept and facing the camera enough to grow regions.
    pub grows: Vec<bool>,
}

/// The graph region growing runs on, for `points` (world frame) with their RGB `colours` in
/// `[0, 1]`, seen from `viewpoint`, each node of edge scale `scale[i]`.
///
/// Edges join each point to its `k` nearest others (the pair kept from the lower-indexed
/// point's list only) when they are at most `max_edge * max(scale_i, scale_j)` apart and
/// neither is a statistical outlier (mean distance to its `k` nearest above the cloud's mean
/// by `outlier_std_ratio` standard deviations). Normals are PCA normals of the point and its
/// `k` nearest, facing the viewpoint. With a depth view, edges that pass the geometry test
/// are tested for free space. A cloud of at most `k` points has no edges and keeps every node.
///
/// # Errors
/// [`Error::Invalid`] if the slices differ in length or a parameter is out of range;
/// [`Error::NonFinite`] for NaN or infinite coordinates.
pub fn region_graph(
    points: &[[f64; 3]],
    colours: &[[f64; 3]],
    scale: &[f64],
    viewpoint: [f64; 3],
    params: GraphParams,
    view: Option<&DepthView<'_>>,
) -> Result<RegionGraph> {
    let n = points.len();
    if colours.len() != n || scale.len() != n {
        return Err(Error::Invalid {
            arg: "colors",
            message: format!(
                "points, colors and scale must match: {n}, {}, {}",
                colours.len(),
                scale.len()
            ),
        });
    }
    let k = params.k;
    if n <= k {
        return Ok(RegionGraph {
            keep: vec![true; n],
            grows: vec![false; n],
            ..RegionGraph::default()
        });
    }
    let (nbr, dist) = knn_self(points, k, params.cell)?;
    let width = k + 1;
    // Outliers: the mean distance to the k nearest, against the cloud's mean and deviation.
    let mean_d: Vec<f64> = (0..n)
        .map(|i| dist[i * width + 1..(i + 1) * width].iter().sum::<f64>() / k as f64)
        .collect();
    let mu = mean_d.iter().sum::<f64>() / n as f64;
    let sd = (mean_d.iter().map(|d| (d - mu) * (d - mu)).sum::<f64>() / n as f64).sqrt();
    let keep: Vec<bool> = mean_d
        .iter()
        .map(|&d| d <= mu + params.outlier_std_ratio * sd)
        .collect();
    let (normals, _) = pca_normals(points, &nbr, width, viewpoint)?;
    let mut edges = Vec::with_capacity(n * k / 2);
    for i in 0..n {
        for col in 1..width {
            let j = nbr[i * width + col] as usize;
            let limit = params.max_edge * scale[i].max(scale[j]);
            if j > i && dist[i * width + col] <= limit && keep[i] && keep[j] {
                edges.push([i as u32, j as u32]);
            }
        }
    }
    let features: Vec<ColourFeature> = colours
        .iter()
        .map(|&c| ColourFeature::new(c, COLOUR_FLOOR))
        .collect();
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let unit = |a: [f64; 3]| {
        let norm = dot(a, a).sqrt().max(1e-12);
        a.map(|v| v / norm)
    };
    let e = edges.len();
    let (mut geometric, mut convexity, mut coloured) = (
        Vec::with_capacity(e),
        Vec::with_capacity(e),
        Vec::with_capacity(e),
    );
    for &[i, j] in &edges {
        let (i, j) = (i as usize, j as usize);
        let (ni, nj) = (normals[i], normals[j]);
        let x = unit(sub(points[i], points[j]));
        let navg = unit([ni[0] + nj[0], ni[1] + nj[1], ni[2] + nj[2]]);
        let smooth =
            dot(ni, nj) >= params.min_normal_cos && dot(navg, x).abs() <= params.max_tangent_offset;
        let c = dot(sub(ni, nj), x);
        geometric.push((smooth && c >= -params.concave_tolerance) || c > params.convex_margin);
        convexity.push(c);
        coloured.push(
            features[i].distance(&features[j], params.brightness_weight) <= params.colour_threshold,
        );
    }
    let mut free = vec![true; e];
    if let Some(v) = view {
        let to_camera = |p: [f64; 3]| {
            [0, 1, 2]
                .map(|r| v.rot[r][0] * p[0] + v.rot[r][1] * p[1] + v.rot[r][2] * p[2] + v.trans[r])
        };
        let tested: Vec<usize> = (0..e).filter(|&q| geometric[q]).collect();
        let a: Vec<[f64; 3]> = tested
            .iter()
            .map(|&q| to_camera(points[edges[q][0] as usize]))
            .collect();
        let b: Vec<[f64; 3]> = tested
            .iter()
            .map(|&q| to_camera(points[edges[q][1] as usize]))
            .collect();
        let gaps = segment_gaps(&a, &b, v.depth, v.h, v.w, v.camera, v.tolerance, v.samples)?;
        for (&q, gap) in tested.iter().zip(gaps) {
            free[q] = !gap;
        }
    }
    let grows = (0..n)
        .map(|i| {
            let sight = sub(viewpoint, points[i]);
            let facing = dot(normals[i], sight).abs() / dot(sight, sight).sqrt();
            keep[i] && facing >= params.min_facing
        })
        .collect();
    Ok(RegionGraph {
        edges,
        geometric,
        convexity,
        coloured,
        free,
        keep,
        grows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> GraphParams {
        GraphParams {
            k: 8,
            cell: 0.0045,
            max_edge: 0.0045,
            outlier_std_ratio: 3.0,
            min_normal_cos: 20f64.to_radians().cos(),
            max_tangent_offset: 0.35,
            convex_margin: 0.05,
            concave_tolerance: 0.15,
            colour_threshold: 0.12,
            brightness_weight: 0.2,
            min_facing: 0.6,
        }
    }

    /// A 3 mm grid on z = 0 for x in [0, 6 cm), then a step up to z = 2 cm: a red flat
    /// part, and a blue one across x = 3 cm on the lower half; one far outlier.
    fn scene() -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let mut pts = Vec::new();
        let mut cols = Vec::new();
        for i in 0..20 {
            for j in 0..10 {
                let x = i as f64 * 0.003;
                pts.push([x, j as f64 * 0.003, 0.0]);
                cols.push(if x < 0.03 {
                    [0.8, 0.1, 0.1]
                } else {
                    [0.1, 0.1, 0.8]
                });
            }
        }
        pts.push([0.5, 0.5, 0.5]);
        cols.push([0.5, 0.5, 0.5]);
        (pts, cols)
    }

    #[test]
    fn a_flat_two_colour_patch_is_smooth_everywhere_and_split_by_colour() {
        let (pts, cols) = scene();
        let n = pts.len();
        let g = region_graph(
            &pts,
            &cols,
            &vec![1.0; n],
            [0.03, 0.015, 1.0],
            params(),
            None,
        )
        .unwrap();
        assert!(!g.keep[n - 1] && g.keep[..n - 1].iter().all(|&k| k));
        assert!(g
            .edges
            .iter()
            .all(|e| e[0] < e[1] && e[1] as usize != n - 1));
        assert!(g.geometric.iter().all(|&x| x) && g.free.iter().all(|&x| x));
        for (q, e) in g.edges.iter().enumerate() {
            let red = |i: u32| pts[i as usize][0] < 0.03;
            assert_eq!(g.coloured[q], red(e[0]) == red(e[1]), "edge {e:?}");
            assert!(g.convexity[q].abs() < 1e-9);
        }
        // Every node faces the camera above; the outlier does not grow.
        assert!(g.grows[..n - 1].iter().all(|&x| x) && !g.grows[n - 1]);
        // Nodes of scale 0.5 allow half the edge length: the 3 mm spacing exceeds 2.25 mm.
        let g = region_graph(
            &pts,
            &cols,
            &vec![0.5; n],
            [0.03, 0.015, 1.0],
            params(),
            None,
        )
        .unwrap();
        assert!(g.edges.is_empty());
        assert!(region_graph(&pts, &cols[1..], &vec![1.0; n], [0.0; 3], params(), None).is_err());
    }

    #[test]
    fn colour_distance_ignores_hue_in_the_dark_and_weighs_brightness() {
        let red = ColourFeature::new([0.8, 0.1, 0.1], COLOUR_FLOOR);
        let blue = ColourFeature::new([0.1, 0.1, 0.8], COLOUR_FLOOR);
        let dim_red = ColourFeature::new([0.4, 0.05, 0.05], COLOUR_FLOOR);
        assert!(red.distance(&blue, 0.2) > 0.9);
        let d = red.distance(&dim_red, 0.0);
        assert!(d < 0.05, "{d}");
        let dark_a = ColourFeature::new([0.04, 0.0, 0.0], COLOUR_FLOOR);
        let dark_b = ColourFeature::new([0.0, 0.0, 0.04], COLOUR_FLOOR);
        assert!(dark_a.distance(&dark_b, 0.0) == 0.0);
    }
}
