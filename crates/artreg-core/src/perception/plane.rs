//! The support plane: RANSAC scores.

use crate::error::{Error, Result};

/// RANSAC scores: for each plane `(normals[h], offsets[h])`, how many `points` lie within
/// `threshold` of it (`|n . p + d| < threshold`, evaluated as `(x nx + y ny) + (z nz + d)`,
/// NumPy's order in `artreg.perception.plane.fit_plane`).
///
/// # Errors
/// [`Error::Invalid`] if `normals` and `offsets` differ in length.
pub fn plane_inlier_counts(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    offsets: &[f64],
    threshold: f64,
) -> Result<Vec<u64>> {
    if normals.len() != offsets.len() {
        return Err(Error::Invalid {
            arg: "offsets",
            message: format!(
                "one per normal: {} normals, {} offsets",
                normals.len(),
                offsets.len()
            ),
        });
    }
    Ok(normals
        .iter()
        .zip(offsets)
        .map(|(n, &d)| {
            points
                .iter()
                .filter(|p| ((p[0] * n[0] + p[1] * n[1]) + (p[2] * n[2] + d)).abs() < threshold)
                .count() as u64
        })
        .collect())
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::testing::cloud;

    #[test]
    fn plane_counts_match_a_direct_count() {
        let pts = cloud(500, 3);
        let normals = [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]];
        let offsets = [-0.005, 0.0, -1.0];
        let counts = plane_inlier_counts(&pts, &normals, &offsets, 0.01).unwrap();
        for (h, n) in normals.iter().enumerate() {
            let want = pts
                .iter()
                .filter(|p| (p[0] * n[0] + p[1] * n[1] + p[2] * n[2] + offsets[h]).abs() < 0.01)
                .count() as u64;
            assert_eq!(counts[h], want);
        }
        assert!(counts[0] > 100); // the patch at z in [0, 0.01] lies on the first plane
        assert!(plane_inlier_counts(&pts, &normals, &offsets[..2], 0.01).is_err());
    }
}
