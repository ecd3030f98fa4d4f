//! Gauss–Hermite quadrature for expectations over a normal distribution.
//!
//! For Z ~ N(0, 1), E\[f(Z)\] ≈ Σₖ wₖ f(zₖ) with the n nodes zₖ and weights wₖ of the
//! probabilists' Hermite polynomials Heₙ (weight function e^(−z²/2)/√(2π), so the weights
//! sum to 1). The rule is exact for polynomials of degree ≤ 2n − 1. Nodes and weights
//! come from the Golub–Welsch algorithm: the Jacobi matrix of the three-term recurrence
//! He_{k+1}(z) = z He_k(z) − k He_{k−1}(z) is symmetric tridiagonal with zero diagonal and
//! off-diagonal √k (k = 1 … n − 1); its eigenvalues are the nodes and the squared first
//! components of its unit eigenvectors the weights (faer's self-adjoint eigensolver).
//!
//! A deterministic rule makes a marginal likelihood smooth in the population's
//! hyperparameters and the same on every run (a Monte-Carlo integral is neither).

use faer::{Mat, Side};

use crate::CoreError;

/// The most nodes per dimension a rule may have (beyond ~100 the weights underflow).
pub const MAX_NODES: usize = 64;

/// The n-point Gauss–Hermite rule for the standard normal (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalRule {
    /// Nodes zₖ, ascending.
    pub nodes: Vec<f64>,
    /// Weights wₖ, summing to 1.
    pub weights: Vec<f64>,
}

impl NormalRule {
    /// The rule with `n` nodes.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming `nodes` unless 1 ≤ n ≤ [`MAX_NODES`];
    /// [`CoreError::Optimisation`] if the eigensolver fails (it does not for these
    /// matrices).
    pub fn new(n: usize) -> Result<Self, CoreError> {
        if !(1..=MAX_NODES).contains(&n) {
            return Err(CoreError::InvalidParameter {
                name: "nodes",
                value: n as f64,
                reason: "a Gauss–Hermite rule needs 1 to 64 nodes",
            });
        }
        let jacobi = Mat::<f64>::from_fn(n, n, |i, j| {
            if i + 1 == j || j + 1 == i {
                (i.max(j) as f64).sqrt()
            } else {
                0.0
            }
        });
        let eigen =
            jacobi
                .self_adjoint_eigen(Side::Lower)
                .map_err(|e| CoreError::Optimisation {
                    message: format!("Gauss–Hermite eigenvalues: {e:?}"),
                })?;
        let s = eigen.S().column_vector();
        let u = eigen.U();
        let mut pairs: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let v0 = u[(0, k)];
                (s[k], v0 * v0)
            })
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Symmetric about 0 in exact arithmetic: symmetrise, so that a rule of an odd n
        // has its middle node at 0 exactly and E[Z] = 0 to the last bit.
        for k in 0..n / 2 {
            let j = n - 1 - k;
            let z = 0.5 * (pairs[j].0 - pairs[k].0);
            let w = 0.5 * (pairs[j].1 + pairs[k].1);
            pairs[k] = (-z, w);
            pairs[j] = (z, w);
        }
        if n % 2 == 1 {
            pairs[n / 2].0 = 0.0;
        }
        let total: f64 = pairs.iter().map(|p| p.1).sum();
        Ok(Self {
            nodes: pairs.iter().map(|p| p.0).collect(),
            weights: pairs.iter().map(|p| p.1 / total).collect(),
        })
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the rule has no node (never: [`NormalRule::new`] needs one).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// E\[f(X)\] for X ~ N(mean, sd²) by the rule.
    pub fn expect(&self, mean: f64, sd: f64, f: impl Fn(f64) -> f64) -> f64 {
        self.nodes
            .iter()
            .zip(&self.weights)
            .map(|(z, w)| w * f(mean + sd * z))
            .sum()
    }
}

/// The tensor-product rule over `dims` independent standard normals, n nodes each: nᵈ
/// points with the products of the one-dimensional weights.
#[derive(Debug, Clone, PartialEq)]
pub struct ProductRule {
    dims: usize,
    /// The points, each `dims` standard-normal coordinates (the first coordinate varies
    /// slowest).
    pub points: Vec<Vec<f64>>,
    /// Their weights, summing to 1.
    pub weights: Vec<f64>,
}

impl ProductRule {
    /// The product of `dims` rules of `n` nodes.
    ///
    /// # Errors
    /// As [`NormalRule::new`]; [`CoreError::InvalidParameter`] naming `dims` unless
    /// 1 ≤ dims ≤ 6 and nᵈ ≤ 100 000.
    pub fn new(n: usize, dims: usize) -> Result<Self, CoreError> {
        let rule = NormalRule::new(n)?;
        let total = (n as f64).powi(dims as i32);
        if !(1..=6).contains(&dims) || total > 100_000.0 {
            return Err(CoreError::InvalidParameter {
                name: "dims",
                value: dims as f64,
                reason: "a product rule needs 1 to 6 dimensions and at most 100 000 points",
            });
        }
        let mut points = vec![Vec::new()];
        let mut weights = vec![1.0];
        for _ in 0..dims {
            let mut next_points = Vec::with_capacity(points.len() * n);
            let mut next_weights = Vec::with_capacity(points.len() * n);
            for (p, w) in points.iter().zip(&weights) {
                for (z, wz) in rule.nodes.iter().zip(&rule.weights) {
                    let mut q = p.clone();
                    q.push(*z);
                    next_points.push(q);
                    next_weights.push(w * wz);
                }
            }
            points = next_points;
            weights = next_weights;
        }
        Ok(Self {
            dims,
            points,
            weights,
        })
    }

    /// The number of dimensions.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// The points of the rule for X ~ N(mean, diag(sd²)): mean + sd ∘ z for every point z,
    /// with its weight.
    pub fn scaled<'a>(
        &'a self,
        mean: &'a [f64],
        sd: &'a [f64],
    ) -> impl Iterator<Item = (Vec<f64>, f64)> + 'a {
        self.points.iter().zip(&self.weights).map(move |(z, w)| {
            let x = z
                .iter()
                .zip(mean)
                .zip(sd)
                .map(|((z, m), s)| m + s * z)
                .collect();
            (x, *w)
        })
    }
}
