//! Depth-image tests: boundary pixels (silhouettes, jumps, valleys) and free space.

use super::noise::NoiseScaled;
use crate::error::{Error, Result};

/// Pinhole intrinsics of a depth image: focal lengths and principal point, in pixels.
#[derive(Debug, Clone, Copy)]
pub struct Pinhole {
    /// Focal length along columns.
    pub fx: f64,
    /// Focal length along rows.
    pub fy: f64,
    /// Principal point column.
    pub cx: f64,
    /// Principal point row.
    pub cy: f64,
}

/// Kept pixels of an `h x w` depth image (row-major) on a silhouette, a depth jump or a depth
/// valley (`artreg.perception.gaps.boundary_pixels` documents the tests).
///
/// A kept pixel is a boundary pixel when a 4-neighbour is not kept or lies farther from it
/// in 3D than `jump_factor` pixel footprints (`max(z) / min(fx, fy)`), or when it or a
/// neighbour along the row (column) is a valley: deeper than the mean of the kept pixels
/// `stencil` away along the row (column) by more than `valley` at its depth. One pass over the
/// image, comparing squared lengths (the mask can differ from a rooted comparison only for a
/// pair within rounding of the threshold).
///
/// # Errors
/// [`Error::Invalid`] if the slices do not hold `h * w` values or `stencil` is 0.
pub fn boundary_mask(
    depth: &[f64],
    keep: &[bool],
    h: usize,
    w: usize,
    camera: Pinhole,
    jump_factor: f64,
    valley: NoiseScaled,
    stencil: usize,
) -> Result<Vec<bool>> {
    if depth.len() != h * w || keep.len() != h * w {
        return Err(Error::Invalid {
            arg: "depth",
            message: format!("depth and keep must hold {h} x {w} values"),
        });
    }
    if stencil == 0 {
        return Err(Error::Invalid {
            arg: "valley_stencil",
            message: "must be >= 1".to_owned(),
        });
    }
    let rx: Vec<f64> = (0..w).map(|c| (c as f64 - camera.cx) / camera.fx).collect();
    let ry: Vec<f64> = (0..h).map(|r| (r as f64 - camera.cy) / camera.fy).collect();
    // |p_a - p_b| <= jump_factor * max(z) / f, squared (no root, no division per pixel).
    let scale = jump_factor / camera.fx.min(camera.fy);
    let far = |d2: f64, za: f64, zb: f64| {
        let lim = za.max(zb) * scale;
        d2 > lim * lim
    };
    let mut interior = keep.to_vec();
    for r in 0..h {
        let row = &depth[r * w..(r + 1) * w];
        let kept = &keep[r * w..(r + 1) * w];
        // Along the row: both points share the ray's y factor.
        for c in 0..w.saturating_sub(1) {
            let (za, zb) = (row[c], row[c + 1]);
            let cut = !(kept[c] && kept[c + 1]) || {
                let dx = za * rx[c] - zb * rx[c + 1];
                let dy = (za - zb) * ry[r];
                let dz = za - zb;
                far(dx * dx + dy * dy + dz * dz, za, zb)
            };
            if cut {
                interior[r * w + c] = false;
                interior[r * w + c + 1] = false;
            }
        }
        if r + 1 == h {
            continue;
        }
        // Down the column: both share the x factor.
        let below = &depth[(r + 1) * w..(r + 2) * w];
        let kept_below = &keep[(r + 1) * w..(r + 2) * w];
        for (c, &x) in rx.iter().enumerate().take(w) {
            let (za, zb) = (row[c], below[c]);
            let cut = !(kept[c] && kept_below[c]) || {
                let dx = (za - zb) * x;
                let dy = za * ry[r] - zb * ry[r + 1];
                let dz = za - zb;
                far(dx * dx + dy * dy + dz * dz, za, zb)
            };
            if cut {
                interior[r * w + c] = false;
                interior[(r + 1) * w + c] = false;
            }
        }
    }
    let valley = |m: usize, lo: usize, hi: usize| -> bool {
        keep[m]
            && keep[lo]
            && keep[hi]
            && depth[m] - 0.5 * (depth[lo] + depth[hi]) > valley.at(depth[m])
    };
    let st = stencil;
    if w > 2 * st {
        for r in 0..h {
            for c in st..w - st {
                let m = r * w + c;
                if valley(m, m - st, m + st) {
                    interior[m - 1] = false;
                    interior[m] = false;
                    interior[m + 1] = false;
                }
            }
        }
    }
    if h > 2 * st {
        for r in st..h - st {
            for c in 0..w {
                let m = r * w + c;
                if valley(m, m - st * w, m + st * w) {
                    interior[m - w] = false;
                    interior[m] = false;
                    interior[m + w] = false;
                }
            }
        }
    }
    Ok(keep.iter().zip(&interior).map(|(&k, &i)| k && !i).collect())
}

/// `x` rounded to the nearest integer, ties to even (as `f64::round_ties_even` and
/// `numpy.rint`), for `|x| < 2^51`, inline: adding and subtracting 1.5 * 2^52 leaves no
/// fraction bits, and the default rounding mode rounds ties to even. (Without SSE4.1 the
/// standard function is a call to libm's `rint`, a fifth of the free-space test's cost.)
#[inline(always)]
fn round_ties_even(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    if x.abs() < 2_251_799_813_685_248.0 {
        (x + SHIFT) - SHIFT
    } else {
        x.round_ties_even()
    }
}

/// Which segments `a[i] -> b[i]` (camera frame) pass in front of a farther surface or a hole
/// of the `h x w` depth image (`artreg.perception.gaps.crosses_gap` documents the test):
/// `samples` interior points per segment, each projected to its nearest pixel (ties to even,
/// as `numpy.rint`); a gap where the pixel has no depth or one more than `tolerance` (at the
/// sample's depth) behind the sample. NumPy's arithmetic order, so the answer is the same.
///
/// # Errors
/// [`Error::Invalid`] if `a` and `b` differ in length or `depth` does not hold `h * w` values.
pub fn segment_gaps(
    a: &[[f64; 3]],
    b: &[[f64; 3]],
    depth: &[f64],
    h: usize,
    w: usize,
    camera: Pinhole,
    tolerance: NoiseScaled,
    samples: usize,
) -> Result<Vec<bool>> {
    if a.len() != b.len() {
        return Err(Error::Invalid {
            arg: "end",
            message: format!("one per start: {} starts, {} ends", a.len(), b.len()),
        });
    }
    if depth.len() != h * w {
        return Err(Error::Invalid {
            arg: "depth",
            message: format!("must hold {h} x {w} values, got {}", depth.len()),
        });
    }
    let fractions: Vec<f64> = (1..=samples)
        .map(|k| k as f64 / (samples + 1) as f64)
        .collect();
    Ok(a.iter()
        .zip(b)
        .map(|(p, q)| {
            fractions.iter().any(|&s| {
                let x = p[0] + s * (q[0] - p[0]);
                let y = p[1] + s * (q[1] - p[1]);
                let z = p[2] + s * (q[2] - p[2]);
                if z <= 1e-9 {
                    return false;
                }
                let col = round_ties_even(camera.fx * x / z + camera.cx);
                let row = round_ties_even(camera.fy * y / z + camera.cy);
                if !(row >= 0.0 && row < h as f64 && col >= 0.0 && col < w as f64) {
                    return false;
                }
                let seen = depth[row as usize * w + col as usize];
                seen <= 0.0 || seen > z + tolerance.at(z)
            })
        })
        .collect())
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_ties_to_even_matches_the_standard_function() {
        for x in [
            -2.5, -1.5, -0.5, -0.4999, 0.0, 0.5, 1.5, 2.5, 3.49, 639.5, 640.5, -1e12, 1e300,
        ] {
            assert_eq!(round_ties_even(x), x.round_ties_even(), "{x}");
        }
        let mut v = 0.123f64;
        for _ in 0..10_000 {
            v = (v * 7919.0 + 0.37) % 1300.0 - 650.0;
            assert_eq!(round_ties_even(v), v.round_ties_even(), "{v}");
        }
    }

    #[test]
    fn segment_gaps_see_a_hole_and_a_farther_surface() {
        // A 5 x 5 image at 1 m, a hole at the centre pixel, a far pixel at (0, 0).
        let mut depth = vec![1.0; 25];
        depth[12] = 0.0;
        depth[0] = 1.5;
        let cam = Pinhole {
            fx: 10.0,
            fy: 10.0,
            cx: 2.0,
            cy: 2.0,
        };
        // On the surface: across the centre (the hole), along the bottom row (no gap), and
        // next to (0, 0) (farther); a segment in front of the surface (a gap behind it).
        let a = [
            [-0.1, 0.0, 1.0],
            [-0.2, 0.2, 1.0],
            [-0.2, -0.2, 1.0],
            [-0.2, 0.2, 0.9],
        ];
        let b = [
            [0.1, 0.0, 1.0],
            [0.2, 0.2, 1.0],
            [-0.2, -0.18, 1.0],
            [0.2, 0.2, 0.9],
        ];
        let tol = NoiseScaled::fixed(0.003);
        let gaps = segment_gaps(&a, &b, &depth, 5, 5, cam, tol, 5).unwrap();
        assert_eq!(gaps, vec![true, false, true, true]);
        assert!(segment_gaps(&a, &b[..2], &depth, 5, 5, cam, tol, 5).is_err());
        // A tolerance of 0.25 z^2 (0.2 m at 0.9 m) hides the 0.1 m gap behind the segment in
        // front, not the 0.5 m step to the far pixel.
        let noisy = NoiseScaled {
            floor: 0.003,
            factor: 1.0,
            noise: crate::perception::RangeNoise { a: 0.0, b: 0.25 },
        };
        let gaps = segment_gaps(&a, &b, &depth, 5, 5, cam, noisy, 5).unwrap();
        assert_eq!(gaps, vec![true, false, true, false]);
    }
}
