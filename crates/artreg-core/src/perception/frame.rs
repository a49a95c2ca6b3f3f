//! A frame's pixels by their height above the support plane (`artreg.perception.segment`'s
//! first stage, after RANSAC): the table, the points kept for segmentation, a part's foot.

use super::image::Pinhole;
use super::noise::{measure_noise, RangeNoise};
use crate::error::{Error, Result};

/// How [`split_frame`] sorts pixels (metres; `*_sigmas` in standard deviations of the
/// table's measured single-pixel noise at the pixel's depth).
#[derive(Debug, Clone, Copy)]
pub struct SplitParams {
    /// Pixels nearer the plane than this are the table's (the RANSAC inlier distance).
    pub plane_distance: f64,
    /// Points are kept from `max(table_sigmas * sigma(z), min_band)` above the plane.
    pub table_sigmas: f64,
    /// The least band.
    pub min_band: f64,
    /// Pixels higher than `foot_sigmas * sigma(z)` but within the band are a part's foot.
    pub foot_sigmas: f64,
    /// Points higher than this are left out.
    pub max_height: f64,
    /// The noise is measured on every `stride`-th row and column.
    pub stride: usize,
    /// Depth bins of the measurement.
    pub bins: usize,
    /// Samples a bin needs.
    pub min_samples: usize,
    /// The single-pixel noise used when the plane shows too little to measure it (metres).
    pub fallback_sigma: f64,
}

/// The pixels of one frame, sorted (see [`split_frame`]).
#[derive(Debug, Clone)]
pub struct FrameSplit {
    /// Per pixel (row-major): within `plane_distance` of the plane.
    pub table: Vec<bool>,
    /// Row-major indices of the kept pixels (above the band, below `max_height`).
    pub kept: Vec<u32>,
    /// Row-major indices of the foot pixels (the band's upper part).
    pub foot: Vec<u32>,
    /// The noise of a single pixel and of a 3 x 3 mean; without a measurement, the fallback
    /// sigma for a pixel and zero for a mean.
    pub noise: (RangeNoise, RangeNoise),
    /// Whether `noise` was measured on this frame.
    pub measured: bool,
}

/// Sorts the valid pixels of an `h x w` depth image (row-major, metres, 0: invalid) by their
/// height above the plane `normal . x + offset = 0` of the camera frame (`normal` towards the
/// camera).
///
/// The height of pixel (u, v) is `z (normal . ray(u, v)) + offset` with the pinhole's ray;
/// the table's noise against depth is measured on the pixels within `plane_distance`
/// ([`measure_noise`]), and a pixel is kept when it is higher than
/// `max(table_sigmas * sigma(z), min_band)` (the table's own noise reaches that high for
/// ~1e-4 of its pixels at 3.5 sigma) and lower than `max_height`.
///
/// # Errors
/// [`Error::Invalid`] if `depth` does not hold `h * w` values.
pub fn split_frame(
    depth: &[f64],
    h: usize,
    w: usize,
    camera: Pinhole,
    normal: [f64; 3],
    offset: f64,
    params: SplitParams,
) -> Result<FrameSplit> {
    if depth.len() != h * w {
        return Err(Error::Invalid {
            arg: "depth",
            message: format!("must hold {h} x {w} values, got {}", depth.len()),
        });
    }
    // numpy's order: (n_x ray_x + n_y ray_y) + n_z, times z, plus the offset.
    let rx: Vec<f64> = (0..w)
        .map(|c| normal[0] * ((c as f64 - camera.cx) / camera.fx))
        .collect();
    let mut height = vec![0.0; h * w];
    for r in 0..h {
        let ry = normal[1] * ((r as f64 - camera.cy) / camera.fy);
        let row = r * w..(r + 1) * w;
        for ((out, &z), &x) in height[row.clone()].iter_mut().zip(&depth[row]).zip(&rx) {
            *out = z * (x + ry + normal[2]) + offset;
        }
    }
    let measured = measure_noise(
        &height,
        depth,
        h,
        w,
        params.plane_distance,
        params.stride,
        params.bins,
        params.min_samples,
    );
    let noise = measured.unwrap_or((
        RangeNoise {
            a: params.fallback_sigma,
            b: 0.0,
        },
        RangeNoise::default(),
    ));
    let pixel = noise.0;
    let mut table = vec![false; h * w];
    let (mut kept, mut foot) = (Vec::new(), Vec::new());
    for m in 0..h * w {
        let z = depth[m];
        if z <= 0.0 {
            continue;
        }
        let up = height[m];
        table[m] = up.abs() < params.plane_distance;
        let sigma = pixel.sigma(z);
        let band = (params.table_sigmas * sigma).max(params.min_band);
        if up > band && up < params.max_height {
            kept.push(m as u32);
        } else if up > params.foot_sigmas * sigma && up <= band {
            foot.push(m as u32);
        }
    }
    Ok(FrameSplit {
        table,
        kept,
        foot,
        noise,
        measured: measured.is_some(),
    })
}

/// World points of the given row-major pixels of an `h x w` depth image (any width; indices
/// checked), through `world_T_camera` (rotation `rot`, translation `trans`).
///
/// # Errors
/// [`Error::Invalid`] if a pixel index is out of range.
pub fn back_project(
    depth: &[f64],
    w: usize,
    camera: Pinhole,
    rot: [[f64; 3]; 3],
    trans: [f64; 3],
    pixels: &[u32],
) -> Result<Vec<[f64; 3]>> {
    if let Some(&m) = pixels.iter().find(|&&m| m as usize >= depth.len()) {
        return Err(Error::Invalid {
            arg: "pixels",
            message: format!("pixel {m} is outside the {} pixel image", depth.len()),
        });
    }
    let [r0, r1, r2] = rot;
    Ok(pixels
        .iter()
        .map(|&m| {
            let (r, c) = ((m as usize / w) as f64, (m as usize % w) as f64);
            let z = depth[m as usize];
            let (x, y) = (
                (c - camera.cx) / camera.fx * z,
                (r - camera.cy) / camera.fy * z,
            );
            [
                r0[0] * x + r0[1] * y + r0[2] * z + trans[0],
                r1[0] * x + r1[1] * y + r1[2] * z + trans[1],
                r2[0] * x + r2[1] * y + r2[2] * z + trans[2],
            ]
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_on_a_plane_is_kept_above_the_band_and_its_foot_within_it() {
        // Camera 1 m above a table (z = 1 everywhere: normal (0, 0, -1), offset 1), a 10 x 10
        // pixel box 5 cm high, a 2 mm foot ring around it, a hole; noise-free, so the band is
        // the fallback's 3.5 sigma = 3.5 mm.
        let (h, w) = (40, 50);
        let cam = Pinhole {
            fx: 50.0,
            fy: 50.0,
            cx: 25.0,
            cy: 20.0,
        };
        let mut depth = vec![1.0; h * w];
        for r in 10..20 {
            for c in 10..20 {
                depth[r * w + c] = 0.95;
            }
        }
        for c in 9..21 {
            depth[9 * w + c] = 0.998;
        }
        depth[30 * w + 30] = 0.0;
        let params = SplitParams {
            plane_distance: 0.006,
            table_sigmas: 3.5,
            min_band: 0.001,
            foot_sigmas: 1.5,
            max_height: 0.6,
            stride: 2,
            bins: 4,
            min_samples: 50,
            fallback_sigma: 0.001,
        };
        let split = split_frame(&depth, h, w, cam, [0.0, 0.0, -1.0], 1.0, params).unwrap();
        // A noise-free plane measures zero noise: the band is min_band, the foot is kept.
        assert!(split.measured);
        assert!(split.noise.0.sigma(1.0) < 1e-12);
        let mut want: Vec<u32> = (10..20)
            .flat_map(|r| (10..20).map(move |c| (r * w + c) as u32))
            .collect();
        want.extend((9..21).map(|c| (9 * w + c) as u32));
        want.sort_unstable();
        assert_eq!(split.kept, want);
        assert!(split.foot.is_empty());
        assert!(!split.table[30 * w + 30] && split.table[0] && !split.table[15 * w + 15]);
        // With 1 mm of noise (the fallback: too few samples to measure), the 2 mm ring is a
        // foot (above 1.5 sigma, within the 3.5 mm band).
        let few = SplitParams {
            min_samples: 100_000,
            ..params
        };
        let split = split_frame(&depth, h, w, cam, [0.0, 0.0, -1.0], 1.0, few).unwrap();
        assert!(!split.measured);
        assert_eq!(
            split.foot,
            (9..21).map(|c| (9 * w + c) as u32).collect::<Vec<_>>()
        );
        assert_eq!(split.kept.len(), 100);
        assert!(split_frame(&depth[1..], h, w, cam, [0.0, 0.0, -1.0], 1.0, params).is_err());
        // Back-projection: the box's centre pixel (15, 15) at 0.95 m, camera at the origin.
        let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let p = back_project(&depth, w, cam, eye, [0.0, 0.0, 0.0], &[15 * 50 + 15]).unwrap();
        assert_eq!(p[0], [-10.0 / 50.0 * 0.95, -5.0 / 50.0 * 0.95, 0.95]);
        assert!(back_project(&depth, w, cam, eye, [0.0; 3], &[(h * w) as u32]).is_err());
    }
}
