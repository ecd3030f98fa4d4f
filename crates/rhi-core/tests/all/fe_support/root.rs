//! Test support: Newton's method for a root of a gradient, with a finite-difference
//! Jacobian and Gaussian elimination. It knows nothing of the estimator: the caller passes
//! ∂F/∂x̂ of the free energy it wrote from docs/SPEC.md. Shared by
//! `crates/rhi-core/tests/all/fe_equilibrium.rs` and the root package's `tests/invariants.rs`.

#![allow(dead_code)]
#![allow(clippy::needless_range_loop, clippy::panic)]

/// A root of `gradient` (n values → n values) by Newton's method from `start`: stops when
/// every component is below `tolerance`; panics after 60 iterations or on a singular
/// Jacobian. Each step is halved until the gradient's norm falls (damped Newton), so a
/// start on the slope of a steep likelihood does not jump to a far root.
pub fn newton_root(
    gradient: impl Fn(&[f64]) -> Vec<f64>,
    start: &[f64],
    tolerance: f64,
) -> Vec<f64> {
    let n = start.len();
    let norm = |g: &[f64]| g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut x = start.to_vec();
    let mut g = gradient(&x);
    for _ in 0..60 {
        if g.iter().all(|v| v.abs() < tolerance) {
            return x;
        }
        let h = 1e-5;
        let mut jac = vec![vec![0.0; n]; n];
        for j in 0..n {
            let mut plus = x.clone();
            let mut minus = x.clone();
            plus[j] += h;
            minus[j] -= h;
            let (gp, gm) = (gradient(&plus), gradient(&minus));
            for i in 0..n {
                jac[i][j] = (gp[i] - gm[i]) / (2.0 * h);
            }
        }
        let step = solve(jac, g.iter().map(|v| -v).collect());
        let mut scale = 1.0;
        loop {
            let y: Vec<f64> = (0..n).map(|d| x[d] + scale * step[d]).collect();
            let gy = gradient(&y);
            if norm(&gy) < norm(&g) || scale < 1e-3 {
                x = y;
                g = gy;
                break;
            }
            scale *= 0.5;
        }
    }
    panic!("Newton did not converge: x = {x:?}, gradient {g:?}");
}

/// Solves `a·x = b` by Gaussian elimination with partial pivoting.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        assert!(a[c][c].abs() > 1e-14, "singular Jacobian");
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}
