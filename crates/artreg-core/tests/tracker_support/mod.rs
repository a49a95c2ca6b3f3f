//! Shared helpers of the tracker tests: a seeded generator and small synthetic scenes.
#![allow(dead_code)]

use artreg_core::lie::LieGroup;
use artreg_core::SE3;
use nalgebra::{Vector3, Vector6};

#[path = "../common/rng.rs"]
mod rng;
pub use rng::Rng;

impl Rng {
    /// A tangent vector with normal entries: translation std `st`, rotation std `sr`.
    pub fn tangent(&mut self, st: f64, sr: f64) -> Vector6<f64> {
        Vector6::new(
            st * self.normal(),
            st * self.normal(),
            st * self.normal(),
            sr * self.normal(),
            sr * self.normal(),
            sr * self.normal(),
        )
    }
    pub fn unit(&mut self) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal()).normalize()
    }
}

/// Points sampled uniformly (area-weighted) on the surface of a box with half extents `h`.
pub fn box_surface(rng: &mut Rng, h: [f64; 3], n: usize) -> Vec<[f64; 3]> {
    let areas = [h[1] * h[2], h[0] * h[2], h[0] * h[1]];
    let total: f64 = areas.iter().sum();
    (0..n)
        .map(|_| {
            let u = rng.uniform(0.0, total);
            let axis = if u < areas[0] {
                0
            } else if u < areas[0] + areas[1] {
                1
            } else {
                2
            };
            let mut p = [0.0; 3];
            for (k, pk) in p.iter_mut().enumerate() {
                *pk = rng.uniform(-h[k], h[k]);
            }
            p[axis] = if rng.next_f64() < 0.5 {
                -h[axis]
            } else {
                h[axis]
            };
            p
        })
        .collect()
}

/// The points of `model` whose outward box normal faces the camera direction `towards`
/// (model frame): one-view visibility of a convex box.
pub fn visible_box_points(
    model: &[[f64; 3]],
    h: [f64; 3],
    towards: &Vector3<f64>,
) -> Vec<[f64; 3]> {
    model
        .iter()
        .filter(|p| {
            (0..3).any(|k| {
                let on_face = (p[k].abs() - h[k]).abs() < 1e-12;
                on_face && p[k].signum() * towards[k] > 0.05
            })
        })
        .copied()
        .collect()
}

/// World points `T p + noise`.
pub fn observe(rng: &mut Rng, pose: &SE3, pts: &[[f64; 3]], sigma: f64) -> Vec<[f64; 3]> {
    pts.iter()
        .map(|p| {
            let q = pose.act(&Vector3::new(p[0], p[1], p[2]));
            [
                q.x + sigma * rng.normal(),
                q.y + sigma * rng.normal(),
                q.z + sigma * rng.normal(),
            ]
        })
        .collect()
}

/// Translation error (m) and rotation error (rad) of `est` against `truth`.
pub fn pose_error(est: &SE3, truth: &SE3) -> (f64, f64) {
    let d = truth.between(est).log();
    (
        (est.translation() - truth.translation()).norm(),
        Vector3::new(d[3], d[4], d[5]).norm(),
    )
}

/// A seeded one-view scene of a box moving on a smooth trajectory.
pub struct BoxScene {
    pub half: [f64; 3],
    pub model: Vec<[f64; 3]>,
    pub camera: Vector3<f64>,
    pub poses: Vec<SE3>,
}

impl BoxScene {
    /// `frames` poses starting at `start`, with a velocity that turns smoothly
    /// (about `step` m and `turn` rad per frame).
    pub fn new(
        rng: &mut Rng,
        half: [f64; 3],
        model_n: usize,
        start: SE3,
        frames: usize,
        step: f64,
        turn: f64,
    ) -> Self {
        let model = box_surface(rng, half, model_n);
        let mut poses = vec![start];
        let (a, b, c) = (
            rng.uniform(0.0, 6.3),
            rng.uniform(0.0, 6.3),
            rng.uniform(0.0, 6.3),
        );
        for k in 1..frames {
            let t = k as f64 * 0.15;
            let xi = Vector6::new(
                step * (t + a).cos(),
                step * (t + b).sin(),
                0.3 * step * (t + c).cos(),
                turn * (0.7 * t + b).sin(),
                turn * (0.5 * t + c).cos(),
                turn * (0.9 * t + a).sin(),
            );
            // World-frame translation, rotation about the box centre.
            let last = *poses.last().unwrap();
            let inc = SE3::exp(&Vector6::new(0.0, 0.0, 0.0, xi[3], xi[4], xi[5]));
            poses.push(SE3::new(
                inc.rotation().compose(last.rotation()),
                last.translation() + Vector3::new(xi[0], xi[1], xi[2]),
            ));
        }
        Self {
            half,
            model,
            camera: Vector3::new(0.3, -0.4, 0.8),
            poses,
        }
    }

    /// The camera's view of frame `k`: `n` fresh points on the visible faces with `sigma` noise
    /// along the viewing ray and, in addition, `outliers` of them replaced by uniform clutter
    /// within 10 cm of the box.
    pub fn view(
        &self,
        rng: &mut Rng,
        k: usize,
        n: usize,
        sigma: f64,
        outliers: f64,
    ) -> Vec<[f64; 3]> {
        let pose = &self.poses[k];
        let towards = pose
            .rotation()
            .inverse()
            .act(&(self.camera - pose.translation()))
            .normalize();
        let mut pts = Vec::with_capacity(n);
        while pts.len() < n {
            let cand = box_surface(rng, self.half, 4 * n);
            pts.extend(
                visible_box_points(&cand, self.half, &towards)
                    .into_iter()
                    .take(n - pts.len()),
            );
        }
        let mut out = Vec::with_capacity(n);
        for p in pts {
            let w = pose.act(&Vector3::new(p[0], p[1], p[2]));
            if rng.next_f64() < outliers {
                let c = pose.translation();
                out.push([
                    c.x + rng.uniform(-0.1, 0.1),
                    c.y + rng.uniform(-0.1, 0.1),
                    c.z + rng.uniform(-0.1, 0.1),
                ]);
            } else {
                let ray = (w - self.camera).normalize();
                let e = sigma * rng.normal();
                out.push([w.x + e * ray.x, w.y + e * ray.y, w.z + e * ray.z]);
            }
        }
        out
    }
}
