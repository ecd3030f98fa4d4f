//! Test support for the estimator tests: an analytic visual forward model (a planar
//! 3-link arm on the table seen by a pinhole camera) and the free energy of SPEC.md §1
//! written out independently of the estimator.

#![allow(dead_code)]
// Index loops over joints and image coordinates read like the equations they check.
#![allow(clippy::needless_range_loop)]

pub mod root;

use rhi_core::fe::{EstimatorConfig, Sensations, VisuoTactile};
use rhi_core::{CoreError, ForwardModel};

/// Image width, px: normalised image units are px / 640 (SPEC.md §1).
pub const IMAGE_WIDTH_PX: f64 = 640.0;

/// A planar 3-link arm in the table plane z = 0, all joints about the vertical, seen by
/// a pinhole camera (640×480, focal 525 px) above and behind its base. Output: the
/// end-effector's image location in normalised image units.
#[derive(Debug, Clone)]
pub struct PlanarArmCamera {
    links_m: [f64; 3],
    camera_m: [f64; 3],
    right: [f64; 3],
    down: [f64; 3],
    forward: [f64; 3],
    focal_px: f64,
    centre_px: [f64; 2],
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalise(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

impl Default for PlanarArmCamera {
    fn default() -> Self {
        let camera_m = [-0.4, 0.05, 0.7];
        let target_m = [0.45, 0.25, 0.0];
        let forward = normalise(sub(target_m, camera_m));
        let right = normalise(cross(forward, [0.0, 0.0, 1.0]));
        // OpenCV convention: x right, y down, z forward, so down = forward × right.
        let down = cross(forward, right);
        Self {
            links_m: [0.40, 0.35, 0.20],
            camera_m,
            right,
            down,
            forward,
            focal_px: 525.0,
            centre_px: [320.0, 240.0],
        }
    }
}

impl PlanarArmCamera {
    /// End-effector position in the world, m, and ∂p/∂q (3×3, row-major [axis*3 + joint]).
    pub fn end_effector(&self, q: &[f64]) -> ([f64; 3], [f64; 9]) {
        let mut p = [0.0; 3];
        let mut dp = [0.0; 9];
        let mut phi = 0.0;
        for i in 0..3 {
            phi += q[i];
            let (s, c) = phi.sin_cos();
            p[0] += self.links_m[i] * c;
            p[1] += self.links_m[i] * s;
            // Link i moves with every joint j ≤ i.
            for j in 0..=i {
                dp[j] += -self.links_m[i] * s;
                dp[3 + j] += self.links_m[i] * c;
            }
        }
        (p, dp)
    }

    /// Image location, normalised, and its Jacobian (2×3, row-major) analytically.
    pub fn project(&self, q: &[f64]) -> ([f64; 2], [f64; 6]) {
        let (p, dp) = self.end_effector(q);
        let rel = sub(p, self.camera_m);
        let (x, y, z) = (
            dot(self.right, rel),
            dot(self.down, rel),
            dot(self.forward, rel),
        );
        let k = self.focal_px / IMAGE_WIDTH_PX;
        let uv = [
            (self.focal_px * x / z + self.centre_px[0]) / IMAGE_WIDTH_PX,
            (self.focal_px * y / z + self.centre_px[1]) / IMAGE_WIDTH_PX,
        ];
        // ∂u/∂p = k·(right/z − x·forward/z²), ∂v/∂p = k·(down/z − y·forward/z²).
        let mut jac = [0.0; 6];
        for j in 0..3 {
            let dpj = [dp[j], dp[3 + j], dp[6 + j]];
            let (dx, dy, dz) = (
                dot(self.right, dpj),
                dot(self.down, dpj),
                dot(self.forward, dpj),
            );
            jac[j] = k * (dx / z - x * dz / (z * z));
            jac[3 + j] = k * (dy / z - y * dz / (z * z));
        }
        (uv, jac)
    }

    /// Image location, normalised.
    pub fn g_v(&self, q: &[f64]) -> [f64; 2] {
        self.project(q).0
    }
}

impl ForwardModel for PlanarArmCamera {
    fn input_dim(&self) -> usize {
        3
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn value(&self, x: &[f64], value: &mut [f64]) -> Result<(), CoreError> {
        value.copy_from_slice(&self.g_v(x));
        Ok(())
    }
    fn value_and_jacobian(
        &self,
        x: &[f64],
        value: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), CoreError> {
        let (uv, jac) = self.project(x);
        value.copy_from_slice(&uv);
        jacobian.copy_from_slice(&jac);
        Ok(())
    }
}

/// The true joint angles of the tests, rad.
pub const Q_TRUE: [f64; 3] = [0.3, 0.7, 0.5];

/// The paper's likelihood g_t (its eq. "touch"), written from SPEC.md §1.
pub fn g_t(config: &EstimatorConfig, g_v: [f64; 2], s: &Sensations) -> f64 {
    match (s.seen_touch, s.synchrony_s) {
        (Some(o), Some(delta)) => {
            let d2 = (g_v[0] - o[0]).powi(2) + (g_v[1] - o[1]).powi(2);
            s.touch
                * config.a1
                * (-config.b1 * d2).exp()
                * config.a2
                * (-config.b2 * delta * delta).exp()
        }
        _ => 0.0,
    }
}

/// The negative free energy F of SPEC.md §1 (without its constant), every term on
/// (modality both); the own-arm term when `s.own_hand` is given. For gated fusion the
/// gate w is a precision held at `gate` (the estimator does not differentiate it).
pub fn negative_free_energy(
    config: &EstimatorConfig,
    arm: &PlanarArmCamera,
    belief: &[f64],
    prior: &[f64],
    s: &Sensations,
    gate: Option<f64>,
) -> f64 {
    let gv = arm.g_v(belief);
    let mut f = 0.0;
    for d in 0..3 {
        f -= (belief[d] - prior[d]).powi(2) / (2.0 * config.sigma_x[d]);
        f -= (s.joints_rad[d] - belief[d]).powi(2) / (2.0 * config.sigma_p[d]);
    }
    if let Some(sv) = s.own_hand {
        for o in 0..2 {
            f -= (sv[o] - gv[o]).powi(2) / (2.0 * config.sigma_v[o]);
        }
    }
    match config.visuo_tactile {
        VisuoTactile::Likelihood => {
            f -= (s.touch - g_t(config, gv, s)).powi(2) / (2.0 * config.sigma_vt[0]);
        }
        VisuoTactile::GatedFusion => {
            if let Some(o_v) = s.seen_touch {
                let w = gate.unwrap_or_else(|| g_t(config, gv, s));
                for o in 0..2 {
                    f -= w * (o_v[o] - gv[o]).powi(2) / (2.0 * config.sigma_vt[o]);
                }
            }
        }
    }
    f
}

/// Central-difference gradient of `f` at `x`, step `h`.
pub fn central_gradient(f: impl Fn(&[f64]) -> f64, x: &[f64], h: f64) -> Vec<f64> {
    (0..x.len())
        .map(|d| {
            let mut plus = x.to_vec();
            let mut minus = x.to_vec();
            plus[d] += h;
            minus[d] -= h;
            (f(&plus) - f(&minus)) / (2.0 * h)
        })
        .collect()
}

/// max |a − b| ≤ rtol · max |b|, with a message.
pub fn assert_close_rel(a: &[f64], b: &[f64], rtol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= rtol * scale,
        "{what}: {a:?} vs {b:?}, max error {err:e} > {rtol:e}·{scale:e}"
    );
}
