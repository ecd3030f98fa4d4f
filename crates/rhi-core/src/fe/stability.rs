//! The estimator's own stability test (SPEC.md §1, "Stability of the Euler step").
//!
//! The estimator's dynamics have linear loops whose coefficients are configuration values
//! only: the belief, its prior and their error units (with and without proprioception, and
//! the slow level's offset), and the rubber hand's latent with its error units. One Euler
//! step of Δt maps such a loop's state z to M·z with M = I + Δt·A (A its linear dynamics);
//! an error in z decays from step to step iff the spectral radius ρ(M) < 1.
//! [`EstimatorConfig::validate`](super::EstimatorConfig::validate) computes ρ(M) of every
//! loop before any step is taken and refuses a configuration where it is ≥ 1, naming the
//! key whose change alone makes the loop stable and the bound of that key.
//!
//! ρ(M) = max |1 + Δt·s| over the eigenvalues s of A (faer's, computed on A rather than on
//! M, whose eigenvalues crowd at 1 for a small Δt). The tests check it against faer's
//! eigenvalues of the maps written out independently from SPEC.md, against closed forms of
//! the two-state loops, and against the Euler recursion itself.
//!
//! The estimator's step also asks, at every step with the rubber hand's latent, whether the
//! explicit step is stable on the linearised coupling and how stiff it is
//! ([`euler_within`], [`spectral_radius`]): small matrices, decided without allocating by
//! the Cayley transform and the Routh–Hurwitz test (less precise near the circle than the
//! QR algorithm, enough for choosing a step).
//!
//! Not in these loops, because their coefficients depend on the state: own-arm vision and
//! the visuo-tactile term (g_v′ and g_t at the current belief). The visuo-tactile coupling of
//! the rubber hand's latent is integrated semi-implicitly instead (see the estimator's
//! step), which is stable whatever its stiffness.

use super::config::EstimatorConfig;
use crate::CoreError;

/// Largest loop: belief, prior, e_x, e_p and the slow level's offset b.
pub(crate) const MAX_DIM: usize = 5;

pub(crate) type Matrix = [[f64; MAX_DIM]; MAX_DIM];

/// Whether every eigenvalue of the Euler map I + h·A of the leading `dim`×`dim` block of
/// `a` lies strictly inside the circle of radius `r`.
pub(crate) fn euler_within(a: &Matrix, dim: usize, h: f64, r: f64) -> bool {
    inside(a, dim, 1.0, h, r)
}

/// A linear loop of the estimator whose Euler map [`euler_map_spectral_radius`] measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearLoop {
    /// Joint `joint` with proprioception: state (x̂, μ_x, e_x, e_p) and, with a slow level,
    /// b: x̂̇ = −e_x + e_p, μ̇_x = λ·e_x, ė_x = x̂ − μ_x − σ_x·e_x, ė_p = −x̂ − b − σ_p·e_p,
    /// ḃ = κ·(e_p − b/σ_b) (the sensation s_p is an input). With λ = 0 μ_x is constant, an
    /// input, and with κ = 0 so is b (their eigenvalue 1 would be neutral, not unstable).
    WithProprioception {
        /// The estimated joint, from 0.
        joint: usize,
    },
    /// Joint `joint` without proprioception: state (x̂ − μ_x, e_x), d(x̂ − μ_x)/dt =
    /// −(1 + λ)·e_x, ė_x = (x̂ − μ_x) − σ_x·e_x. (x̂ and μ_x moving together is a neutral
    /// mode, eigenvalue 1 of the map, not an instability; b decays by itself, 1 − Δt·κ/σ_b.)
    WithoutProprioception {
        /// The estimated joint, from 0.
        joint: usize,
    },
    /// The rubber hand's latent while the fake arm is seen, per image coordinate: state
    /// (r̂, e_r, e_o), r̂̇ = −e_r + e_o, ė_r = r̂ − σ_r·e_r, ė_o = −r̂ − σ_o·e_o (μ_r and o_v
    /// are inputs; the visuo-tactile coupling is not linear and not in the loop).
    RubberHandSeen,
    /// The rubber hand's latent while the fake arm is not seen: state (r̂, e_r).
    RubberHandUnseen,
}

impl LinearLoop {
    fn dynamics(self) -> &'static str {
        match self {
            Self::WithProprioception { .. } => {
                "the belief, prior and error units with proprioception"
            }
            Self::WithoutProprioception { .. } => {
                "the belief, prior and error unit e_x without proprioception"
            }
            Self::RubberHandSeen => "the rubber hand's latent while the fake arm is seen",
            Self::RubberHandUnseen => "the rubber hand's latent while the fake arm is not seen",
        }
    }

    fn keys(self, config: &EstimatorConfig) -> &'static str {
        match self {
            Self::WithProprioception { .. } if config.slow.is_some() => {
                "dt_s, lambda, sigma_x, sigma_p, slow.kappa, slow.sigma_b"
            }
            Self::WithProprioception { .. } => "dt_s, lambda, sigma_x, sigma_p",
            Self::WithoutProprioception { .. } => "dt_s, lambda, sigma_x",
            Self::RubberHandSeen => "dt_s, rubber_hand.sigma_r, rubber_hand.sigma_o",
            Self::RubberHandUnseen => "dt_s, rubber_hand.sigma_r",
        }
    }
}

/// The linear dynamics A of `lp` at `config` (ż = A·z + inputs) and its dimension; `None`
/// if the loop does not exist in this configuration (no such joint, no rubber hand's
/// latent). The Euler map is M = I + Δt·A.
fn dynamics(config: &EstimatorConfig, lp: LinearLoop) -> Option<(Matrix, usize)> {
    let mut a: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
    let dim = match lp {
        LinearLoop::WithProprioception { joint } => {
            let (sx, sp) = (*config.sigma_x.get(joint)?, *config.sigma_p.get(joint)?);
            // With λ = 0 the prior is frozen: an input of the loop, not a state (its
            // eigenvalue 1 would be neutral, not unstable).
            let frozen = config.lambda == 0.0;
            let (x, ex, ep) = (0, 1, 2);
            let (mu, b) = if frozen { (None, 3) } else { (Some(4), 3) };
            a[x][ex] = -1.0;
            a[x][ep] = 1.0;
            a[ex][x] = 1.0;
            a[ex][ex] = -sx;
            a[ep][x] = -1.0;
            a[ep][ep] = -sp;
            if let Some(mu) = mu {
                a[mu][ex] = config.lambda;
                a[ex][mu] = -1.0;
            }
            // With κ = 0 the offset is frozen too (b = 0, an input).
            let slow = match config.slow.as_ref().filter(|slow| slow.kappa != 0.0) {
                Some(slow) => {
                    a[ep][b] = -1.0;
                    a[b][ep] = slow.kappa;
                    a[b][b] = -slow.kappa / slow.sigma_b;
                    true
                }
                None => false,
            };
            match (slow, frozen) {
                // Without a slow level and with μ_x: move μ_x from index 4 to 3.
                (false, false) => {
                    for row in &mut a {
                        row[3] = row[4];
                        row[4] = 0.0;
                    }
                    a[3] = a[4];
                    a[4] = [0.0; MAX_DIM];
                    4
                }
                (false, true) => 3,
                (true, false) => 5,
                (true, true) => 4,
            }
        }
        LinearLoop::WithoutProprioception { joint } => {
            let sx = *config.sigma_x.get(joint)?;
            let (w, ex) = (0, 1);
            a[w][ex] = -(1.0 + config.lambda);
            a[ex][w] = 1.0;
            a[ex][ex] = -sx;
            2
        }
        LinearLoop::RubberHandSeen | LinearLoop::RubberHandUnseen => {
            let rc = config.rubber_hand?;
            let (r, er, eo) = (0, 1, 2);
            a[r][er] = -1.0;
            a[er][r] = 1.0;
            a[er][er] = -rc.sigma_r;
            if lp == LinearLoop::RubberHandSeen {
                a[r][eo] = 1.0;
                a[eo][r] = -1.0;
                a[eo][eo] = -rc.sigma_o;
                3
            } else {
                2
            }
        }
    };
    Some((a, dim))
}

/// The spectral radius of the Euler map M = I + Δt·A of `lp` (one step of `config.dt_s`),
/// or `None` if the loop does not exist in this configuration. The configuration is not
/// validated.
#[must_use]
pub fn euler_map_spectral_radius(config: &EstimatorConfig, lp: LinearLoop) -> Option<f64> {
    let (a, dim) = dynamics(config, lp)?;
    Some(euler_radius(&a, dim, config.dt_s))
}

/// The spectral radius of I + `h`·A for the leading `dim`×`dim` block A of `a`, from
/// faer's eigenvalues of A.
fn euler_radius(a: &Matrix, dim: usize, h: f64) -> f64 {
    let a = faer::Mat::<f64>::from_fn(dim, dim, |i, j| a[i][j]);
    // The QR algorithm does not fail on a finite matrix; NaN (read as unstable) if it did.
    a.eigenvalues().map_or(f64::NAN, |eigenvalues| {
        eigenvalues
            .iter()
            .map(|s| (1.0 + h * s.re).hypot(h * s.im))
            .fold(0.0, f64::max)
    })
}

/// The spectral radius of the leading `dim`×`dim` block of `a` (1/s for a linear
/// dynamics), by bisection on the radius of [`inside`] (‖A‖∞ bounds it from above) until
/// the interval is 1e-9 relative; allocates nothing. The test [`inside`] itself rounds:
/// against faer's QR eigenvalues the result is within 2.3e-4 relative on random
/// non-normal 1–5 × 1–5 matrices (the unit test below), worst where the largest eigenvalue
/// is real and negative (M + r·I nearly singular at the radius). Its one use, the rubber
/// hand's stiffness, rounds Δt·ρ/θ up to whole sub-steps.
pub(crate) fn spectral_radius(a: &Matrix, dim: usize) -> f64 {
    let norm = (0..dim)
        .map(|i| (0..dim).map(|j| a[i][j].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    // The upper end (just above ‖A‖∞) is inside the radius, 0 is not.
    boundary(norm * (1.0 + 1e-9) + f64::MIN_POSITIVE, 0.0, |r| {
        inside(a, dim, 0.0, 1.0, r)
    })
}

/// Whether every eigenvalue of M = base·I + h·A lies strictly inside the circle of radius
/// r (base = 1: the Euler map of A; base = 0, h = 1: A itself).
///
/// The Cayley transform w = (μ − r)/(μ + r) maps that disk onto the left half-plane, so
/// the test is that W = (M − r·I)·(M + r·I)⁻¹ is Hurwitz: the Routh–Hurwitz test of its
/// characteristic polynomial. M − r·I = (base − r)·I + h·A is formed without I + h·A, whose
/// eigenvalues crowd at 1 for a small h (there the characteristic polynomial of M itself
/// loses every digit to cancellation; W's eigenvalues crowd at 0 instead, which floating
/// point keeps).
fn inside(a: &Matrix, dim: usize, base: f64, h: f64, r: f64) -> bool {
    let shifted = |shift: f64| -> Matrix {
        std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let identity = if i == j && i < dim { shift } else { 0.0 };
                identity + h * a[i][j]
            })
        })
    };
    let Some(q_inverse) = inverse(&shifted(base + r), dim) else {
        // M + r·I singular: an eigenvalue of M at −r, on the circle.
        return false;
    };
    let p = shifted(base - r);
    let mut w: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
    for i in 0..dim {
        for j in 0..dim {
            w[i][j] = (0..dim).map(|l| p[i][l] * q_inverse[l][j]).sum();
        }
    }
    hurwitz(&characteristic_polynomial(&w, dim)[..=dim])
}

/// The inverse of the leading `dim`×`dim` block by Gauss–Jordan elimination with partial
/// pivoting; `None` if it is singular (a pivot below 1e-300 or not finite).
fn inverse(m: &Matrix, dim: usize) -> Option<Matrix> {
    let mut a = *m;
    let mut inv: Matrix =
        std::array::from_fn(|i| std::array::from_fn(|j| f64::from(u8::from(i == j))));
    for col in 0..dim {
        let pivot_row = (col..dim).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        a.swap(col, pivot_row);
        inv.swap(col, pivot_row);
        let pivot = a[col][col];
        if !(pivot.is_finite() && pivot.abs() > 1e-300) {
            return None;
        }
        for j in 0..dim {
            a[col][j] /= pivot;
            inv[col][j] /= pivot;
        }
        for row in 0..dim {
            let factor = a[row][col];
            if row != col && factor != 0.0 {
                for j in 0..dim {
                    a[row][j] -= factor * a[col][j];
                    inv[row][j] -= factor * inv[col][j];
                }
            }
        }
    }
    Some(inv)
}

/// The coefficients c_0 … c_dim of det(z·I − M) = Σ c_i z^i (c_dim = 1), by the
/// Faddeev–LeVerrier recursion.
fn characteristic_polynomial(m: &Matrix, dim: usize) -> [f64; MAX_DIM + 1] {
    let mut c = [0.0; MAX_DIM + 1];
    c[dim] = 1.0;
    // N_k = M·N_{k−1} + c_{dim−k+1}·I, c_{dim−k} = −tr(M·N_k)/k, from N_0 = 0.
    let mut n: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
    for k in 1..=dim {
        let mut next: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
        for i in 0..dim {
            for j in 0..dim {
                next[i][j] = (0..dim).map(|l| m[i][l] * n[l][j]).sum::<f64>();
            }
            next[i][i] += c[dim + 1 - k];
        }
        n = next;
        let trace: f64 = (0..dim)
            .map(|i| (0..dim).map(|l| m[i][l] * n[l][i]).sum::<f64>())
            .sum();
        c[dim - k] = -trace / k as f64;
    }
    c
}

/// Whether every root of Σ c_i z^i (c_last > 0) has a negative real part: the Routh
/// array's first column is positive (a zero there, or any non-positive coefficient, means
/// a root on or right of the imaginary axis).
fn hurwitz(c: &[f64]) -> bool {
    let degree = c.len() - 1;
    if c.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
        return false;
    }
    // Rows of the Routh array, highest power first: c_n, c_{n−2}, … and c_{n−1}, c_{n−3}, …
    let mut upper = [0.0; MAX_DIM + 2];
    let mut lower = [0.0; MAX_DIM + 2];
    for (k, slot) in upper.iter_mut().enumerate().take(degree / 2 + 1) {
        *slot = c[degree - 2 * k];
    }
    for (k, slot) in lower.iter_mut().enumerate().take(degree.div_ceil(2)) {
        *slot = c[degree - 1 - 2 * k];
    }
    for _ in 0..degree {
        if lower[0].is_nan() || lower[0] <= 0.0 {
            return false;
        }
        let mut next = [0.0; MAX_DIM + 2];
        for k in 0..MAX_DIM + 1 {
            next[k] = upper[k + 1] - upper[0] * lower[k + 1] / lower[0];
        }
        upper = lower;
        lower = next;
    }
    true
}

/// Whether every eigenvalue of the Euler map of `lp` lies strictly inside radius `r`.
fn stable_within(config: &EstimatorConfig, lp: LinearLoop, r: f64) -> bool {
    dynamics(config, lp).is_none_or(|m| within(&m, config.dt_s, r))
}

/// Whether the Euler map I + `h`·A of the loop `m` (its matrix and size) has every
/// eigenvalue strictly inside radius `r` (not when the QR algorithm failed: NaN).
fn within(m: &(Matrix, usize), h: f64, r: f64) -> bool {
    euler_radius(&m.0, m.1, h) < r
}

/// A key that may be blamed for an unstable loop: its name, how to read and set it, the
/// value at the far end of its range where the loop may be stable, and whether the stable
/// side is below (`"<"`) or above (`">"`).
struct Candidate {
    name: &'static str,
    get: fn(&EstimatorConfig, usize) -> f64,
    set: fn(&mut EstimatorConfig, usize, f64),
    far: fn(&EstimatorConfig) -> f64,
    relation: &'static str,
}

fn candidates(lp: LinearLoop) -> &'static [Candidate] {
    const LAMBDA: Candidate = Candidate {
        name: "lambda",
        get: |c, _| c.lambda,
        set: |c, _, v| c.lambda = v,
        far: |_| 0.0,
        relation: "<",
    };
    const KAPPA: Candidate = Candidate {
        name: "slow.kappa",
        get: |c, _| c.slow.as_ref().map_or(0.0, |s| s.kappa),
        set: |c, _, v| {
            if let Some(s) = c.slow.as_mut() {
                s.kappa = v;
            }
        },
        far: |_| 0.0,
        relation: "<",
    };
    // A variance's far end: dt·σ = 1, where its error unit's own decay is exact in one step.
    const SIGMA_X: Candidate = Candidate {
        name: "sigma_x",
        get: |c, d| c.sigma_x[d],
        set: |c, d, v| c.sigma_x[d] = v,
        far: |c| 1.0 / c.dt_s,
        relation: ">",
    };
    const SIGMA_R: Candidate = Candidate {
        name: "rubber_hand.sigma_r",
        get: |c, _| c.rubber_hand.map_or(0.0, |r| r.sigma_r),
        set: |c, _, v| {
            if let Some(r) = c.rubber_hand.as_mut() {
                r.sigma_r = v;
            }
        },
        far: |c| 1.0 / c.dt_s,
        relation: ">",
    };
    const SIGMA_O: Candidate = Candidate {
        name: "rubber_hand.sigma_o",
        get: |c, _| c.rubber_hand.map_or(0.0, |r| r.sigma_o),
        set: |c, _, v| {
            if let Some(r) = c.rubber_hand.as_mut() {
                r.sigma_o = v;
            }
        },
        far: |c| 1.0 / c.dt_s,
        relation: ">",
    };
    // Δt: every loop here is stable in continuous time, so a small enough step is stable.
    const DT: Candidate = Candidate {
        name: "dt_s",
        get: |c, _| c.dt_s,
        set: |c, _, v| c.dt_s = v,
        far: |c| 1e-6 * c.dt_s,
        relation: "<",
    };
    match lp {
        LinearLoop::WithProprioception { .. } => &[LAMBDA, KAPPA, SIGMA_X, DT],
        LinearLoop::WithoutProprioception { .. } => &[LAMBDA, SIGMA_X, DT],
        LinearLoop::RubberHandSeen => &[SIGMA_R, SIGMA_O, DT],
        LinearLoop::RubberHandUnseen => &[SIGMA_R, DT],
    }
}

fn joint_of(lp: LinearLoop) -> usize {
    match lp {
        LinearLoop::WithProprioception { joint } | LinearLoop::WithoutProprioception { joint } => {
            joint
        }
        LinearLoop::RubberHandSeen | LinearLoop::RubberHandUnseen => 0,
    }
}

/// The error for the unstable loop `lp`: the first candidate key that makes the loop stable
/// alone (at the far end of its range), with the boundary between its value and that end
/// found by bisection (to 1e-9 relative, on the stable side).
fn unstable(config: &EstimatorConfig, lp: LinearLoop) -> CoreError {
    let joint = joint_of(lp);
    let spectral_radius = euler_map_spectral_radius(config, lp).unwrap_or(f64::NAN);
    let error = |name, value, bound, relation| CoreError::UnstableDynamics {
        name,
        value,
        bound,
        relation,
        dynamics: lp.dynamics(),
        keys: lp.keys(config),
        spectral_radius,
        dt_s: config.dt_s,
    };
    let with_radius = |candidate: &Candidate, value: f64, r: f64| {
        let mut trial = config.clone();
        (candidate.set)(&mut trial, joint, value);
        stable_within(&trial, lp, r)
    };
    let with = |candidate: &Candidate, value: f64| with_radius(candidate, value, 1.0);
    for candidate in candidates(lp) {
        let value = (candidate.get)(config, joint);
        let far = (candidate.far)(config);
        let towards_far = if candidate.relation == "<" {
            far < value
        } else {
            far > value
        };
        // The far end must be stable with a margin, or the bound found is the far end
        // itself (e.g. λ = 0 where the loop is only marginally stable).
        if !towards_far || !with_radius(candidate, far, 1.0 - 1e-9) {
            continue;
        }
        let good = boundary(far, value, |v| with(candidate, v));
        return error(candidate.name, value, good, candidate.relation);
    }
    // Not reached for positive variances (every loop is stable in continuous time, so a
    // small enough Δt is stable); reported against Δt without a bound.
    error("dt_s", config.dt_s, 0.0, "<")
}

/// The bisection of [`unstable`] and [`spectral_radius`]: from `good` (where `stable`
/// holds) towards `bad` (where it does not), the last value found on the stable side once
/// the two are 1e-9 relative apart, or once no value lies between them. The second end is
/// what makes it finish near 0 (a radius near 0, or a key whose boundary is 0). A loop can
/// be stable at λ = 0, where the prior is frozen (a loop of
/// one state fewer), and unstable at every λ > 0; its bisection goes towards 0 through
/// the subnormal numbers, where 1e-9 × max(good, bad) rounds to 0 and the midpoint of two
/// neighbours is one of them. At most about 2 100 halvings (from f64::MAX down to the
/// smallest subnormal).
fn boundary(mut good: f64, mut bad: f64, stable: impl Fn(f64) -> bool) -> f64 {
    while (good - bad).abs() > 1e-9 * good.abs().max(bad.abs()) {
        let mid = 0.5 * (good + bad);
        if mid == good || mid == bad {
            break;
        }
        if stable(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    good
}

/// Checks every linear loop of `config` (already checked for signs and shapes).
///
/// # Errors
/// [`CoreError::UnstableDynamics`] for the first loop whose Euler map has ρ ≥ 1.
pub(crate) fn check(config: &EstimatorConfig) -> Result<(), CoreError> {
    let joints = (0..config.n_joints).flat_map(|joint| {
        [
            LinearLoop::WithProprioception { joint },
            LinearLoop::WithoutProprioception { joint },
        ]
    });
    // Joints with the same variances form the same loop: a matrix already found stable
    // (the same bits) is not decomposed again, so that the usual configuration, one value
    // for every joint, costs two eigendecompositions instead of one per loop. The first
    // unstable loop is still the first reported: a repeat of a stable matrix is stable.
    let mut stable_seen: Vec<(Matrix, usize)> = Vec::new();
    let same = |x: &(Matrix, usize), y: &(Matrix, usize)| {
        x.1 == y.1
            && x.0
                .iter()
                .flatten()
                .zip(y.0.iter().flatten())
                .all(|(p, q)| p.to_bits() == q.to_bits())
    };
    for lp in joints.chain([LinearLoop::RubberHandSeen, LinearLoop::RubberHandUnseen]) {
        let Some(m) = dynamics(config, lp) else {
            continue;
        };
        if stable_seen.iter().any(|seen| same(seen, &m)) {
            continue;
        }
        if !within(&m, config.dt_s, 1.0) {
            return Err(unstable(config, lp));
        }
        stable_seen.push(m);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{MAX_DIM, Matrix, boundary, spectral_radius};

    /// The bisection's spectral radius against faer's eigenvalues (the QR algorithm, an
    /// independent method), on matrices whose ∞-norm is far above their radius (a
    /// returned bound would be caught) and on diagonal ones (the radius is the largest
    /// |a_ii|, a closed form). Within 1e-3 relative (measured: 2.3e-4 at worst; numpy's
    /// `eigvals` agrees with faer's where they differ): where the largest eigenvalue is
    /// real and negative, M + r·I is nearly singular at the radius and the Routh–Hurwitz
    /// test of W loses digits. A returned norm bound is off by a factor, not by 1e-3.
    #[test]
    fn the_bisection_finds_the_radius_not_the_norm_bound() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut worst = 0.0_f64;
        for dim in 1..=MAX_DIM {
            for trial in 0..20 {
                let mut a: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
                for (i, row) in a.iter_mut().enumerate().take(dim) {
                    for (j, v) in row.iter_mut().enumerate().take(dim) {
                        *v = next() * if trial % 2 == 0 && j > i { 30.0 } else { 1.0 };
                    }
                }
                let m = faer::Mat::<f64>::from_fn(dim, dim, |i, j| a[i][j]);
                let want = m
                    .eigenvalues()
                    .unwrap()
                    .iter()
                    .map(|z| z.re.hypot(z.im))
                    .fold(0.0, f64::max);
                let got = spectral_radius(&a, dim);
                worst = worst.max((got - want).abs() / want);
                assert!(
                    (got - want).abs() <= 1e-3 * want.max(1e-12),
                    "dim {dim}, trial {trial}: {got} vs {want}"
                );
            }
            let mut d: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
            for (i, row) in d.iter_mut().enumerate().take(dim) {
                row[i] = -(i as f64 + 1.0) * 0.7;
            }
            let want = dim as f64 * 0.7;
            assert!(
                (spectral_radius(&d, dim) - want).abs() <= 1e-8 * want,
                "dim {dim}"
            );
        }
        eprintln!("largest relative error {worst:.2e}");
    }

    /// The bisection's ends against boundaries known in closed form: a threshold inside
    /// the interval, searched from below and from above (found to 1e-9 relative, on the
    /// stable side), and a loop stable only at exactly 0, which bisects into the subnormal
    /// numbers and must still end (it used to spin there for ever), returning 0.
    #[test]
    fn the_boundary_bisection_ends_on_its_stable_side() {
        let calls = std::cell::Cell::new(0_usize);
        // A bisection that does not end fails here instead of hanging the test.
        let count = |pass: bool| {
            calls.set(calls.get() + 1);
            assert!(calls.get() < 10_000, "the bisection does not end");
            pass
        };
        let b = boundary(0.0, 1.0, |v| count(v < 0.3));
        assert!(b < 0.3 && (0.3 - b) <= 1e-9 * 0.3 * 1.0001, "{b}");
        let b = boundary(10.0, 0.5, |v| count(v > 2.0));
        assert!(b > 2.0 && (b - 2.0) <= 1e-9 * 2.0 * 1.0001, "{b}");
        calls.set(0);
        assert_eq!(boundary(0.0, 1.0, |v| count(v == 0.0)), 0.0);
        // 1 halved down to the smallest subnormal is 1 075 halvings.
        assert!(calls.get() <= 1_100, "{} calls", calls.get());
        calls.set(0);
        assert_eq!(boundary(0.0, f64::MAX, |v| count(v == 0.0)), 0.0);
        assert!(calls.get() <= 2_200, "{} calls", calls.get());
        // The radius of a nilpotent matrix and of 0 (both 0) ends near 0: the Cayley test
        // overflows below about 1e-154 for the nilpotent one (1/r² in (M + r·I)⁻¹).
        let mut nilpotent: Matrix = [[0.0; MAX_DIM]; MAX_DIM];
        nilpotent[0][1] = 1.0;
        let r = spectral_radius(&nilpotent, 2);
        assert!(r < 1e-150, "{r:e}");
        assert!(spectral_radius(&[[0.0; MAX_DIM]; MAX_DIM], 3) < 1e-300);
        // A stable end next to the unstable one: nothing between them to test.
        let next = f64::from_bits(1.0_f64.to_bits() + 1);
        assert_eq!(boundary(1.0, next, |_| count(true)), 1.0);
    }
}
