//! Depth noise against range, measured on the support plane (`artreg.perception.noise`).
//!
//! A depth sensor's noise grows with range, and neighbouring pixels' errors may be correlated
//! (a structured-light Kinect matches 9 x 9 windows: a 3 x 3 pixel mean is barely less noisy
//! than one pixel). The support plane is a flat surface in every frame, seen at the objects'
//! ranges: [`measure_noise`] fits `sigma(z) = a + b z^2` to its residuals in depth bins, for
//! single pixels and for 3 x 3 pixel means, and [`NoiseScaled`] turns a fixed length into one
//! that grows with that noise.

/// A depth noise standard deviation `a + b z^2` (metres, `z` the depth in metres).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RangeNoise {
    /// The standard deviation at range 0 (metres).
    pub a: f64,
    /// Its growth with the square of the range (1 / metre).
    pub b: f64,
}

impl RangeNoise {
    /// The standard deviation at depth `z`.
    #[inline]
    pub fn sigma(&self, z: f64) -> f64 {
        self.a + self.b * z * z
    }
}

/// A length that grows with the depth noise at range `z`: `max(floor, factor * sigma(z))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseScaled {
    /// The least value (metres), whatever the noise.
    pub floor: f64,
    /// Standard deviations of the noise.
    pub factor: f64,
    /// The noise.
    pub noise: RangeNoise,
}

impl NoiseScaled {
    /// The same length at every range.
    pub fn fixed(value: f64) -> NoiseScaled {
        NoiseScaled {
            floor: value,
            factor: 0.0,
            noise: RangeNoise::default(),
        }
    }

    /// The length at range `z` (metres).
    #[inline]
    pub fn at(&self, z: f64) -> f64 {
        self.floor.max(self.factor * self.noise.sigma(z))
    }
}

/// The standard deviation of a Gaussian per unit of median absolute deviation.
const MAD_TO_SIGMA: f64 = 1.0 / 0.6745;

/// Median of `values` (sorted in place; the mean of the middle two for an even count).
fn median(values: &mut [f64]) -> f64 {
    values.sort_unstable_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// The median absolute deviation about the median, scaled to a standard deviation.
fn robust_sigma(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    let m = median(&mut v);
    for x in &mut v {
        *x = (*x - m).abs();
    }
    median(&mut v) * MAD_TO_SIGMA
}

/// Least squares of `sigma ~ a + b z^2` over the bins (equal weights) with `a, b >= 0`.
fn fit_quadratic(z: &[f64], sigma: &[f64]) -> RangeNoise {
    let n = z.len() as f64;
    let x: Vec<f64> = z.iter().map(|v| v * v).collect();
    let xm = x.iter().sum::<f64>() / n;
    let ym = sigma.iter().sum::<f64>() / n;
    let var: f64 = x.iter().map(|v| (v - xm) * (v - xm)).sum();
    let cov: f64 = x.iter().zip(sigma).map(|(v, s)| (v - xm) * (s - ym)).sum();
    let b = if var > 0.0 { cov / var } else { 0.0 };
    let a = ym - b * xm;
    if b < 0.0 {
        RangeNoise { a: ym, b: 0.0 }
    } else if a < 0.0 {
        // Through the origin.
        let xx: f64 = x.iter().map(|v| v * v).sum();
        let xy: f64 = x.iter().zip(sigma).map(|(v, s)| v * s).sum();
        RangeNoise { a: 0.0, b: xy / xx }
    } else {
        RangeNoise { a, b }
    }
}

/// The plane's noise against depth: `(single pixel, 3 x 3 pixel mean)`.
///
/// `height` is every pixel's signed distance to the fitted plane and `depth` its depth (0:
/// invalid), both row-major `h x w`. Every `stride`-th row and column (from 1) is sampled
/// where the 3 x 3 block around it is wholly on the plane (valid, `|height| < on_plane`). The
/// samples are split by depth into up to `bins` bins of equal count (at least `min_samples`
/// each); a bin's noise is the median absolute deviation about its own median, which leaves
/// out slow misfits of the plane (lens distortion, a floor that is not flat) between bins;
/// `a + b z^2` is fitted to the bins' (median depth, noise). `None` when fewer than
/// `min_samples` blocks lie on the plane.
#[allow(clippy::too_many_arguments)]
pub fn measure_noise(
    height: &[f64],
    depth: &[f64],
    h: usize,
    w: usize,
    on_plane: f64,
    stride: usize,
    bins: usize,
    min_samples: usize,
) -> Option<(RangeNoise, RangeNoise)> {
    if h < 3 || w < 3 || height.len() != h * w || depth.len() != h * w || stride == 0 {
        return None;
    }
    let flat = |m: usize| depth[m] > 0.0 && height[m].abs() < on_plane;
    let mut samples: Vec<(f64, f64, f64)> = Vec::new(); // (depth, height, block mean)
    for r in (1..h - 1).step_by(stride) {
        'pixel: for c in (1..w - 1).step_by(stride) {
            let mut sum = 0.0;
            for dr in [r - 1, r, r + 1] {
                for dc in [c - 1, c, c + 1] {
                    let m = dr * w + dc;
                    if !flat(m) {
                        continue 'pixel;
                    }
                    sum += height[m];
                }
            }
            let m = r * w + c;
            samples.push((depth[m], height[m], sum / 9.0));
        }
    }
    let min_samples = min_samples.max(1);
    if samples.len() < min_samples {
        return None;
    }
    samples.sort_by(|p, q| p.0.total_cmp(&q.0));
    let n_bins = bins.clamp(1, samples.len() / min_samples);
    let (mut zs, mut pixel, mut block) = (Vec::new(), Vec::new(), Vec::new());
    // Equal counts, the first bins one larger (as numpy.array_split).
    let (size, extra) = (samples.len() / n_bins, samples.len() % n_bins);
    let mut start = 0;
    for bin in 0..n_bins {
        let end = start + size + usize::from(bin < extra);
        let chunk = &samples[start..end];
        let mut z: Vec<f64> = chunk.iter().map(|s| s.0).collect();
        zs.push(median(&mut z));
        pixel.push(robust_sigma(&chunk.iter().map(|s| s.1).collect::<Vec<_>>()));
        block.push(robust_sigma(&chunk.iter().map(|s| s.2).collect::<Vec<_>>()));
        start = end;
    }
    Some((fit_quadratic(&zs, &pixel), fit_quadratic(&zs, &block)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A uniform (0, 1) sequence and a standard normal from it (Box-Muller), seeded.
    fn normals(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / ((1u64 << 53) as f64)
        };
        (0..n)
            .map(|_| {
                let (u, v) = (next(), next());
                (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
            })
            .collect()
    }

    #[test]
    fn noise_of_a_plane_with_independent_gaussian_pixels() {
        // Depth from 0.5 m (top row) to 1.5 m (bottom), sigma = 1 mm + 2 mm z^2 per pixel,
        // independent: the 3 x 3 means have a third of it.
        let (h, w) = (240, 320);
        let truth = RangeNoise { a: 0.001, b: 0.002 };
        let e = normals(h * w, 5);
        let depth: Vec<f64> = (0..h * w)
            .map(|m| 0.5 + (m / w) as f64 / h as f64)
            .collect();
        let height: Vec<f64> = (0..h * w).map(|m| e[m] * truth.sigma(depth[m])).collect();
        let (pixel, block) = measure_noise(&height, &depth, h, w, 0.05, 2, 8, 50).unwrap();
        for z in [0.6, 1.0, 1.4] {
            let (p, b) = (pixel.sigma(z), block.sigma(z));
            assert!((p / truth.sigma(z) - 1.0).abs() < 0.05, "pixel {p} at {z}");
            assert!(
                (b / (truth.sigma(z) / 3.0) - 1.0).abs() < 0.08,
                "block {b} at {z}"
            );
        }
        // Too few blocks on the plane (a tight inlier distance leaves almost none): None.
        assert!(measure_noise(&height, &depth, h, w, 1e-5, 2, 8, 50).is_none());
        assert!(measure_noise(&height, &depth[1..], h, w, 0.05, 2, 8, 50).is_none());
    }

    #[test]
    fn noise_scaled_lengths_keep_their_floor() {
        let t = NoiseScaled {
            floor: 0.003,
            factor: 3.0,
            noise: RangeNoise {
                a: 0.0005,
                b: 0.001,
            },
        };
        assert_eq!(t.at(0.5), 0.003);
        assert!((t.at(2.0) - 3.0 * 0.0045).abs() < 1e-15);
        assert_eq!(NoiseScaled::fixed(0.01).at(100.0), 0.01);
    }
}
