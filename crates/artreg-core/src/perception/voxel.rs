//! Voxel downsampling to voxel means, with voxels that grow with the depth noise.
//!
//! Region growing compares neighbouring nodes' normals and positions; a node must average
//! enough of the surface that its noise is small against its spacing. With noise that grows
//! with range (and does not average away when neighbouring pixels' errors are correlated), one
//! voxel size cannot serve every range: level `l` voxels have the edge `size * sqrt(2)^l`, and
//! a point's level is the least one whose edge reaches `NoiseScaled::at(z)` at its depth.

use super::noise::NoiseScaled;
use crate::error::{Error, Result};

/// Bits per axis of a voxel key (2^20 voxels: over 3 km at 3 mm).
const AXIS_BITS: u32 = 20;
/// The highest level (an edge of `size * 2^7.5`).
pub const MAX_LEVEL: u8 = 15;

/// A cloud grouped into voxels (see [`voxel_means`]).
#[derive(Debug, Clone)]
pub struct Voxels {
    /// The voxel of every point, numbered in (level, x, y, z) key order.
    pub group: Vec<u32>,
    /// Each voxel's level.
    pub level: Vec<u8>,
    /// Each voxel's mean point.
    pub points: Vec<[f64; 3]>,
    /// Each voxel's mean colour.
    pub colours: Vec<[f64; 3]>,
}

/// The edge of a level-`level` voxel.
#[inline]
pub fn level_size(size: f64, level: u8) -> f64 {
    size * std::f64::consts::SQRT_2.powi(level as i32)
}

/// The least level whose edge (from `sizes`, [`level_size`] of levels `0..=MAX_LEVEL`)
/// reaches `length`; [`MAX_LEVEL`] beyond.
#[inline]
fn level_for(sizes: &[f64], length: f64) -> u8 {
    sizes
        .iter()
        .position(|&s| s >= length)
        .unwrap_or(MAX_LEVEL as usize) as u8
}

/// Groups `points` (with their `colours`) into voxels and averages each.
///
/// A point's level is the least whose edge [`level_size`]`(size, level)` reaches
/// `edge.at(z)`, `z` its depth (`depth[i]`); its voxel is `floor((p - min) / edge)` per axis,
/// `min` the cloud's lowest corner. Voxels are numbered in the order of their (level, x, y, z) keys (the
/// order of `numpy.unique` on the keys), and the means are sums in the points' order over
/// counts, as `numpy.bincount` gives.
///
/// # Errors
/// [`Error::Invalid`] if the slices differ in length, `size` is not a positive finite length,
/// or the cloud spans more than 2^20 voxels along an axis; [`Error::NonFinite`] if a
/// coordinate or a depth is NaN or infinite.
pub fn voxel_means(
    points: &[[f64; 3]],
    colours: &[[f64; 3]],
    depth: &[f64],
    size: f64,
    edge: NoiseScaled,
) -> Result<Voxels> {
    let n = points.len();
    if colours.len() != n || depth.len() != n {
        return Err(Error::Invalid {
            arg: "colors",
            message: format!(
                "points, colors and depth must match: {n}, {}, {}",
                colours.len(),
                depth.len()
            ),
        });
    }
    if !(size.is_finite() && size > 0.0) {
        return Err(Error::Invalid {
            arg: "voxel_size",
            message: format!("must be a positive finite length, got {size}"),
        });
    }
    if points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(Error::NonFinite { arg: "points" });
    }
    if depth.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { arg: "depth" });
    }
    let mut lo = [f64::INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
        }
    }
    let limit = (1u64 << AXIS_BITS) as f64;
    let sizes: Vec<f64> = (0..=MAX_LEVEL).map(|l| level_size(size, l)).collect();
    let mut keys = Vec::with_capacity(n);
    for (p, &z) in points.iter().zip(depth) {
        let level = level_for(&sizes, edge.at(z));
        let s = sizes[level as usize];
        let mut key = (level as u64) << (3 * AXIS_BITS);
        for a in 0..3 {
            // (p - min) >= 0: truncation is the floor, without a call into libm.
            let k = ((p[a] - lo[a]) / s) as u64 as f64;
            if k >= limit {
                return Err(Error::Invalid {
                    arg: "points",
                    message: format!("span more than 2^{AXIS_BITS} voxels of {s} m along an axis"),
                });
            }
            key |= (k as u64) << (AXIS_BITS * (2 - a as u32));
        }
        keys.push(key);
    }
    // Open addressing: voxels numbered as first met, then renumbered in key order.
    let capacity = (2 * n).next_power_of_two().max(16);
    let mask = capacity - 1;
    let mut slots: Vec<(u64, u32)> = vec![(u64::MAX, 0); capacity];
    let mut firsts: Vec<u64> = Vec::new();
    let mut seen = Vec::with_capacity(n);
    for &key in &keys {
        let mut slot = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 20) as usize & mask;
        loop {
            let (k, id) = slots[slot];
            if k == key {
                seen.push(id);
                break;
            }
            if k == u64::MAX {
                slots[slot] = (key, firsts.len() as u32);
                seen.push(firsts.len() as u32);
                firsts.push(key);
                break;
            }
            slot = (slot + 1) & mask;
        }
    }
    let mut order: Vec<u32> = (0..firsts.len() as u32).collect();
    order.sort_unstable_by_key(|&v| firsts[v as usize]);
    let mut rank = vec![0u32; firsts.len()];
    for (r, &v) in order.iter().enumerate() {
        rank[v as usize] = r as u32;
    }
    let m = firsts.len();
    let group: Vec<u32> = seen.iter().map(|&v| rank[v as usize]).collect();
    let mut sums = vec![[0.0; 3]; m];
    let mut colour_sums = vec![[0.0; 3]; m];
    let mut counts = vec![0u32; m];
    for i in 0..n {
        let g = group[i] as usize;
        for a in 0..3 {
            sums[g][a] += points[i][a];
            colour_sums[g][a] += colours[i][a];
        }
        counts[g] += 1;
    }
    let mean = |s: [f64; 3], c: u32| s.map(|v| v / c as f64);
    Ok(Voxels {
        level: order
            .iter()
            .map(|&v| (firsts[v as usize] >> (3 * AXIS_BITS)) as u8)
            .collect(),
        points: (0..m).map(|g| mean(sums[g], counts[g])).collect(),
        colours: (0..m).map(|g| mean(colour_sums[g], counts[g])).collect(),
        group,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::RangeNoise;

    #[test]
    fn levels_grow_by_a_root_two_step() {
        let sizes: Vec<f64> = (0..=MAX_LEVEL).map(|l| level_size(1.0, l)).collect();
        assert_eq!(level_for(&sizes, 0.5), 0);
        assert_eq!(level_for(&sizes, 1.0), 0);
        assert_eq!(level_for(&sizes, 1.2), 1);
        assert_eq!(level_for(&sizes, std::f64::consts::SQRT_2), 1);
        assert_eq!(level_for(&sizes, 1.5), 2);
        assert_eq!(level_for(&sizes, 1.9), 2);
        assert_eq!(level_for(&sizes, 1e9), MAX_LEVEL);
        assert!((level_size(0.003, 2) - 0.006).abs() < 1e-15);
    }

    #[test]
    fn means_and_numbering_match_a_direct_grouping() {
        // A 10 x 10 grid of points 1 mm apart at z = 0.5 (level 0, 3 mm voxels) and another
        // at z = 2 where the noise asks for 6 mm voxels (level 2).
        let mut pts = Vec::new();
        let mut depth = Vec::new();
        for (z, dz) in [(0.5, 0.0), (2.0, 0.001)] {
            for i in 0..100 {
                pts.push([(i % 10) as f64 * 0.001, (i / 10) as f64 * 0.001, z + dz]);
                depth.push(z);
            }
        }
        let cols: Vec<[f64; 3]> = (0..200).map(|i| [i as f64, 0.0, 1.0]).collect();
        let edge = NoiseScaled {
            floor: 0.003,
            factor: 1.0,
            noise: RangeNoise { a: 0.0, b: 0.0015 },
        };
        let v = voxel_means(&pts, &cols, &depth, 0.003, edge).unwrap();
        // Level 0: 4 x 4 voxels of 3 mm (the last row and column hold one line of points);
        // level 2: 2 x 2 of 6 mm, the z offset of 1 mm inside one voxel.
        assert_eq!(v.points.len(), 16 + 4);
        assert_eq!(v.level.iter().filter(|&&l| l == 0).count(), 16);
        assert_eq!(v.level.iter().filter(|&&l| l == 2).count(), 4);
        for g in 0..v.points.len() {
            let members: Vec<usize> = (0..200).filter(|&i| v.group[i] as usize == g).collect();
            let n = members.len() as f64;
            for (a, &got) in v.points[g].iter().enumerate() {
                let want = members.iter().map(|&i| pts[i][a]).sum::<f64>() / n;
                assert!((got - want).abs() < 1e-15);
            }
            let want = members.iter().map(|&i| cols[i][0]).sum::<f64>() / n;
            assert!((v.colours[g][0] - want).abs() < 1e-12);
        }
        // Key order: every level-0 voxel before every level-2 one.
        assert!(v.level.windows(2).all(|p| p[0] <= p[1]));
        assert!(voxel_means(&pts, &cols[1..], &depth, 0.003, edge).is_err());
        assert!(voxel_means(&pts, &cols, &depth, 0.0, edge).is_err());
        let far = vec![[0.0, 0.0, 0.0], [1e4, 0.0, 0.0]];
        let ones = vec![[0.0; 3]; 2];
        assert!(voxel_means(&far, &ones, &[1.0, 1.0], 0.003, edge).is_err());
    }
}
