//! Predictions: mean, latent variance, Jacobian of the mean and gradient of the variance, for
//! one point and for a batch (SPEC.md §2).
//!
//! The single-point paths run in the estimator's inner loop and must not allocate. They walk
//! the training points in chunks of [`CHUNK`]: first the scaled squared distances (a loop over
//! points per input dimension, on the dimension-major copy of X), then the kernel values
//! (a vectorisable exp), then the sums over points as dot products with four partial sums.
//! Each stage is a plain loop over contiguous memory, which the compiler vectorises.
//!
//! The single-point paths run under [`pulp::Arch::dispatch`]: pulp detects the CPU's vector
//! extensions once at run time (AVX2 + FMA, or AVX-512 where pulp's `x86-v4` feature is on)
//! and runs the inlined loops in a function compiled for them, so a portable binary (the
//! release build targets baseline x86-64, SSE2 only) computes the kernel's exponentials and
//! the dot products four doubles at a time. The arithmetic is the same operations in the
//! same order on every path (no fused multiply-adds: Rust never contracts `a * b + c`), so
//! every path returns the same bits as the baseline scalar reference
//! ([`GaussianProcess::predict_jacobian_reference`]). The Jacobian's sums are accumulated
//! in one pass over the training points (all D + 1 sums of an output at once, each with
//! the four partial sums of [`dot`]) instead of one pass per sum, so that independent
//! additions overlap instead of waiting on one another.

use super::kernel::exp_nonpositive;
use super::{GaussianProcess, check_finite, parallelism};
use crate::CoreError;
use crate::simd::arch;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, MatRef};
use pulp::{Simd, WithSimd};

/// Training points per chunk: stack buffers of this size hold the kernel values.
const CHUNK: usize = 64;

/// One chunk of training points for the fused passes: its kernel values `e` at the query
/// point, its inputs `dims` (dimension-major), and the four-wide blocks of both, each cut
/// to the kernel values' number of blocks so that indexing a block needs no bounds check.
struct Chunk<'a, const DIM: usize> {
    start: usize,
    e: &'a [f64],
    dims: [&'a [f64]; DIM],
    e_blocks: &'a [[f64; 4]],
    dim_blocks: [&'a [[f64; 4]]; DIM],
}

impl<'a, const DIM: usize> Chunk<'a, DIM> {
    /// α·σ_f² of output `o` over the chunk's points, and its four-wide blocks (cut as the
    /// kernel values' blocks are).
    #[inline(always)]
    fn alpha(&self, gp: &'a GaussianProcess, o: usize) -> (&'a [f64], &'a [[f64; 4]]) {
        let a = gp.alpha_chunk(o, self.start, self.e.len());
        (a, &a.as_chunks::<4>().0[..self.e_blocks.len()])
    }

    /// Adds the chunk's sums of one output (its α·σ_f² `a`) to the output's mean `mo` and
    /// Jacobian row `row`: the blocks' four partial sums `acc_mean`, `acc_jac` reduced as
    /// (s0 + s1) + (s2 + s3), plus the points after the last block.
    #[inline(always)]
    fn add_into(
        &self,
        a: &[f64],
        x: &[f64; DIM],
        acc_mean: &[f64; 4],
        acc_jac: &[[f64; 4]; DIM],
        mo: &mut f64,
        row: &mut [f64],
    ) {
        // The points after the last block.
        let (e, tail) = (self.e, 4 * self.e_blocks.len());
        let reduce = |acc: &[f64; 4], tail: f64| (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
        let tail_mean: f64 = e[tail..].iter().zip(&a[tail..]).map(|(x, y)| x * y).sum();
        *mo += reduce(acc_mean, tail_mean);
        for (k, j) in row.iter_mut().enumerate() {
            let q = x[k];
            let tail_k: f64 = e[tail..]
                .iter()
                .zip(&a[tail..])
                .zip(&self.dims[k][tail..])
                .map(|((x, y), z)| x * y * (q - z))
                .sum();
            *j += reduce(&acc_jac[k], tail_k);
        }
    }
}

/// ∂g/∂x from the sums Σ_i k_i α_io (x − X_i): each row times −1/l².
#[inline(always)]
fn scale_jacobian<const DIM: usize>(jac_out: &mut [f64], inv_l2: &[f64; DIM]) {
    for row in jac_out.chunks_exact_mut(DIM) {
        for (j, &il) in row.iter_mut().zip(inv_l2) {
            *j *= -il;
        }
    }
}

/// Σ a_i b_i with four partial sums, so that the compiler may vectorise the reduction.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ac, bc) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ac.zip(bc) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Σ a_i b_i (q − c_i) with four partial sums.
#[inline(always)]
fn dot_shifted(a: &[f64], b: &[f64], q: f64, c: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ac, bc, cc) = (a.chunks_exact(4), b.chunks_exact(4), c.chunks_exact(4));
    let tail: f64 = ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .zip(cc.remainder())
        .map(|((x, y), z)| x * y * (q - z))
        .sum();
    for ((x, y), z) in ac.zip(bc).zip(cc) {
        for l in 0..4 {
            acc[l] += x[l] * y[l] * (q - z[l]);
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

impl GaussianProcess {
    /// Predictive mean g(x) = m + k(x, X) α, written into `mean_out` (length O).
    ///
    /// Does not allocate. Errors: [`CoreError::ShapeMismatch`] for a wrong length of `x`
    /// (D) or `mean_out` (O), [`CoreError::NonFinite`] for a NaN or infinity in `x`.
    pub fn predict(&self, x: &[f64], mean_out: &mut [f64]) -> Result<(), CoreError> {
        self.check_query(x)?;
        Self::check_out("mean_out", mean_out.len(), self.o)?;
        self.mean_into(x, mean_out);
        Ok(())
    }

    /// Predictive mean and its Jacobian with respect to the input,
    /// ∂g/∂x = −Λ⁻¹ (x − X)ᵀ (k(x, X)ᵀ ∘ α), Λ = diag(l²) (SPEC.md §2).
    /// `jac_out` is row-major O×D: `jac_out[o * D + d]` = ∂g_o/∂x_d.
    ///
    /// Does not allocate: the sums over training points are accumulated on the fly.
    /// Errors as [`GaussianProcess::predict`], and a [`CoreError::ShapeMismatch`] when
    /// `jac_out` is not O·D long.
    pub fn predict_jacobian(
        &self,
        x: &[f64],
        mean_out: &mut [f64],
        jac_out: &mut [f64],
    ) -> Result<(), CoreError> {
        self.check_query(x)?;
        Self::check_out("mean_out", mean_out.len(), self.o)?;
        Self::check_out("jac_out (O·D)", jac_out.len(), self.o * self.d)?;
        self.mean_jacobian_into(x, mean_out, jac_out);
        Ok(())
    }

    /// Predictive means at the M rows of `x` (M×D); returns M×O.
    pub fn predict_batch(&self, x: MatRef<'_, f64>) -> Result<Mat<f64>, CoreError> {
        let rows = self.batch_rows(x)?;
        let m = x.nrows();
        let mut out = Mat::<f64>::zeros(m, self.o);
        let mut mean = vec![0.0; self.o];
        for (r, q) in rows.chunks_exact(self.d).enumerate() {
            self.mean_into(q, &mut mean);
            for (k, &v) in mean.iter().enumerate() {
                out[(r, k)] = v;
            }
        }
        Ok(out)
    }

    /// Latent predictive variance at `x`, without the noise term:
    /// σ²(x) = σ_f² − k(x, X) K⁻¹ k(X, x), computed as σ_f² − ‖L⁻¹k‖² and clamped at 0
    /// (rounding can push it a hair below zero at a training input when σ_n² is tiny).
    /// The same for every output, since they share one kernel.
    pub fn predict_var(&self, x: &[f64]) -> Result<f64, CoreError> {
        self.check_query(x)?;
        let mut w = Mat::<f64>::zeros(self.n, 1);
        self.cross_kernel_into(x, w.col_as_slice_mut(0));
        self.solve_lower(w.as_mut());
        Ok(self.variance_from_whitened(w.col_as_slice(0)))
    }

    /// Latent predictive variances at the M rows of `x` (M×D).
    ///
    /// The queries are processed in blocks of [`crate::limits::gp_batch_block`] columns (an
    /// N × block scratch of at most [`crate::limits::GP_BATCH_BLOCK_BYTES`]), so that a
    /// large M needs no N×M matrix (2 000 training points and 2 000 000 queries would
    /// need 32 GB at once).
    pub fn predict_var_batch(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>, CoreError> {
        let rows = self.batch_rows(x)?;
        let m = x.nrows();
        let block = crate::limits::gp_batch_block(self.n).min(m.max(1));
        let mut w = Mat::<f64>::zeros(self.n, block);
        let mut out = Vec::with_capacity(m);
        for queries in rows.chunks(block * self.d) {
            let cols = queries.len() / self.d;
            for (r, q) in queries.chunks_exact(self.d).enumerate() {
                self.cross_kernel_into(q, w.col_as_slice_mut(r));
            }
            // One blocked triangular solve per block of queries.
            self.solve_lower(w.as_mut().subcols_mut(0, cols));
            out.extend((0..cols).map(|r| self.variance_from_whitened(w.col_as_slice(r))));
        }
        Ok(out)
    }

    /// Latent predictive variance at `x` (as [`GaussianProcess::predict_var`]) and its
    /// gradient with respect to x, written into `grad_out` (length D):
    /// ∂σ²/∂x_d = 2/l_d² Σ_i β_i k_i (x_d − X_id), β = K⁻¹ k(X, x).
    pub fn predict_var_gradient(&self, x: &[f64], grad_out: &mut [f64]) -> Result<f64, CoreError> {
        self.check_query(x)?;
        Self::check_out("grad_out", grad_out.len(), self.d)?;
        let mut w = Mat::<f64>::zeros(self.n, 1);
        self.cross_kernel_into(x, w.col_as_slice_mut(0));
        let k = w.col_as_slice(0).to_vec();
        self.solve_lower(w.as_mut());
        let variance = self.variance_from_whitened(w.col_as_slice(0));
        // β = L⁻ᵀ (L⁻¹ k).
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            self.cholesky_factor().transpose(),
            w.as_mut(),
            faer::Par::Seq,
        );
        let kb: Vec<f64> = k
            .iter()
            .zip(w.col_as_slice(0))
            .map(|(ki, bi)| ki * bi)
            .collect();
        for (kk, (g, &q)) in grad_out.iter_mut().zip(x).enumerate() {
            let xs = &self.inputs.dims[kk * self.n..(kk + 1) * self.n];
            *g = kb.iter().zip(xs).map(|(v, xi)| v * (q - xi)).sum::<f64>();
        }
        for (g, &il) in grad_out.iter_mut().zip(&self.inv_l2) {
            *g *= 2.0 * il;
        }
        Ok(variance)
    }

    /// The rows of a batch, validated and laid out row-major.
    fn batch_rows(&self, x: MatRef<'_, f64>) -> Result<Vec<f64>, CoreError> {
        if x.ncols() != self.d {
            return Err(CoreError::ShapeMismatch {
                what: "query points x",
                expected: format!("(M, {})", self.d),
                got: format!("({}, {})", x.nrows(), x.ncols()),
            });
        }
        let mut rows = Vec::with_capacity(x.nrows() * self.d);
        for r in 0..x.nrows() {
            rows.extend((0..self.d).map(|k| x[(r, k)]));
        }
        check_finite("query points x", rows.iter().copied())?;
        Ok(rows)
    }

    /// Writes e[i] = exp(−½ Σ_d (x_d − X_{start+i,d})² / l_d²) (the kernel without σ_f²)
    /// for the training points `start..start + e.len()` into `e`.
    #[inline(always)]
    fn kernel_chunk(&self, x: &[f64], start: usize, e: &mut [f64]) {
        let (n, m) = (self.n, e.len());
        e.fill(0.0);
        for (k, (&q, &il)) in x.iter().zip(&self.inv_l2).enumerate() {
            let xs = &self.inputs.dims[k * n + start..k * n + start + m];
            for (s, &xi) in e.iter_mut().zip(xs) {
                let r = q - xi;
                *s += r * r * il;
            }
        }
        for v in e.iter_mut() {
            *v = exp_nonpositive(-0.5 * *v);
        }
    }

    /// The training points `start..` (at most [`CHUNK`]) as a fused pass reads them: their
    /// kernel values at `x`, written into `buf`, and their inputs, with the blocks of both.
    #[inline(always)]
    fn chunk<'a, const DIM: usize>(
        &'a self,
        x: &[f64; DIM],
        start: usize,
        buf: &'a mut [f64; CHUNK],
    ) -> Chunk<'a, DIM> {
        let n = self.n;
        let m = CHUNK.min(n - start);
        let e = &mut buf[..m];
        self.kernel_chunk(x, start, e);
        let e = &*e;
        let dims: [&[f64]; DIM] =
            std::array::from_fn(|k| &self.inputs.dims[k * n + start..k * n + start + m]);
        let e_blocks = e.as_chunks::<4>().0;
        let blocks = e_blocks.len();
        Chunk {
            start,
            e,
            dims,
            e_blocks,
            dim_blocks: std::array::from_fn(|k| &dims[k].as_chunks::<4>().0[..blocks]),
        }
    }

    /// k(X, x), length N.
    fn cross_kernel_into(&self, x: &[f64], out: &mut [f64]) {
        let sf2 = self.hyper.signal_variance;
        for (c, chunk) in out.chunks_mut(CHUNK).enumerate() {
            self.kernel_chunk(x, c * CHUNK, chunk);
            for v in chunk.iter_mut() {
                *v *= sf2;
            }
        }
    }

    fn solve_lower(&self, rhs: faer::MatMut<'_, f64>) {
        // A single right-hand side is a matrix-vector sweep: threads would only add overhead.
        let par = if rhs.ncols() > 1 {
            parallelism(self.n)
        } else {
            faer::Par::Seq
        };
        solve_lower_triangular_in_place(self.cholesky_factor(), rhs, par);
    }

    fn variance_from_whitened(&self, w: &[f64]) -> f64 {
        let explained: f64 = w.iter().map(|v| v * v).sum();
        (self.hyper.signal_variance - explained).max(0.0)
    }

    /// α_o·σ_f² for the training points `start..start + m`.
    #[inline(always)]
    fn alpha_chunk(&self, o: usize, start: usize, m: usize) -> &[f64] {
        &self.alpha_sf2[o * self.n + start..o * self.n + start + m]
    }

    /// m + k(x, X) α for a validated x, on the CPU's widest vector extension.
    fn mean_into(&self, x: &[f64], mean_out: &mut [f64]) {
        struct Op<'a> {
            gp: &'a GaussianProcess,
            x: &'a [f64],
            mean_out: &'a mut [f64],
        }
        impl WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: Simd>(self, _simd: S) {
                self.gp.mean_inline(self.x, self.mean_out);
            }
        }
        arch().dispatch(Op {
            gp: self,
            x,
            mean_out,
        });
    }

    /// m + k(x, X) α for a validated x (inlined into the dispatched function).
    #[inline(always)]
    fn mean_inline(&self, x: &[f64], mean_out: &mut [f64]) {
        mean_out.copy_from_slice(&self.mean);
        let mut buf = [0.0; CHUNK];
        for start in (0..self.n).step_by(CHUNK) {
            let e = &mut buf[..CHUNK.min(self.n - start)];
            self.kernel_chunk(x, start, e);
            for (o, m) in mean_out.iter_mut().enumerate() {
                *m += dot(e, self.alpha_chunk(o, start, e.len()));
            }
        }
    }

    /// Mean and Jacobian for a validated x, on the CPU's widest vector extension, the sums
    /// fused into one pass for D ≤ 8 (the number of inputs a constant of the pass).
    fn mean_jacobian_into(&self, x: &[f64], mean_out: &mut [f64], jac_out: &mut [f64]) {
        struct Op<'a> {
            gp: &'a GaussianProcess,
            x: &'a [f64],
            mean_out: &'a mut [f64],
            jac_out: &'a mut [f64],
        }
        impl WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: Simd>(self, _simd: S) {
                let Op {
                    gp,
                    x,
                    mean_out,
                    jac_out,
                } = self;
                // The fused pass with the number of inputs a constant: every loop over
                // inputs unrolled, the accumulators in registers.
                match (gp.d, gp.o) {
                    // The visual model's sizes (D = 3 joints, O = 2 image coordinates)
                    // and their neighbours: every output's sums in one pass.
                    (1, 2) => gp.mean_jacobian_fused_outputs::<1, 2>(x, mean_out, jac_out),
                    (2, 2) => gp.mean_jacobian_fused_outputs::<2, 2>(x, mean_out, jac_out),
                    (3, 2) => gp.mean_jacobian_fused_outputs::<3, 2>(x, mean_out, jac_out),
                    (4, 2) => gp.mean_jacobian_fused_outputs::<4, 2>(x, mean_out, jac_out),
                    _ => gp.mean_jacobian_fused_any(x, mean_out, jac_out),
                }
            }
        }
        arch().dispatch(Op {
            gp: self,
            x,
            mean_out,
            jac_out,
        });
    }

    /// The fused pass for any number of outputs: [`GaussianProcess::mean_jacobian_fused`]
    /// with D a constant for D ≤ 8, one pass per sum above.
    #[inline(always)]
    fn mean_jacobian_fused_any(&self, x: &[f64], mean_out: &mut [f64], jac_out: &mut [f64]) {
        match self.d {
            1 => self.mean_jacobian_fused::<1>(x, mean_out, jac_out),
            2 => self.mean_jacobian_fused::<2>(x, mean_out, jac_out),
            3 => self.mean_jacobian_fused::<3>(x, mean_out, jac_out),
            4 => self.mean_jacobian_fused::<4>(x, mean_out, jac_out),
            5 => self.mean_jacobian_fused::<5>(x, mean_out, jac_out),
            6 => self.mean_jacobian_fused::<6>(x, mean_out, jac_out),
            7 => self.mean_jacobian_fused::<7>(x, mean_out, jac_out),
            8 => self.mean_jacobian_fused::<8>(x, mean_out, jac_out),
            _ => self.mean_jacobian_per_sum(x, mean_out, jac_out),
        }
    }

    /// [`GaussianProcess::mean_jacobian_fused`] with the number of outputs a constant too:
    /// one pass over each chunk's points does every output's sums, each point's kernel
    /// value and its differences x − X_i loaded or computed once for all outputs. Every
    /// accumulator receives the same additions in the same order as in the pass per
    /// output, so the results are the same bits.
    #[inline(always)]
    fn mean_jacobian_fused_outputs<const DIM: usize, const OUT: usize>(
        &self,
        x: &[f64],
        mean_out: &mut [f64],
        jac_out: &mut [f64],
    ) {
        let x: [f64; DIM] = std::array::from_fn(|k| x[k]);
        let inv_l2: [f64; DIM] = std::array::from_fn(|k| self.inv_l2[k]);
        mean_out.copy_from_slice(&self.mean);
        jac_out.fill(0.0);
        let mut buf = [0.0; CHUNK];
        for start in (0..self.n).step_by(CHUNK) {
            let chunk = self.chunk(&x, start, &mut buf);
            let alphas: [(&[f64], &[[f64; 4]]); OUT] =
                std::array::from_fn(|o| chunk.alpha(self, o));
            let mut acc_mean = [[0.0_f64; 4]; OUT];
            let mut acc_jac = [[[0.0_f64; 4]; DIM]; OUT];
            for (b, eb) in chunk.e_blocks.iter().enumerate() {
                let diff: [[f64; 4]; DIM] = std::array::from_fn(|k| {
                    std::array::from_fn(|l| x[k] - chunk.dim_blocks[k][b][l])
                });
                for o in 0..OUT {
                    let w: [f64; 4] = std::array::from_fn(|l| eb[l] * alphas[o].1[b][l]);
                    for l in 0..4 {
                        acc_mean[o][l] += w[l];
                    }
                    for k in 0..DIM {
                        for l in 0..4 {
                            acc_jac[o][k][l] += w[l] * diff[k][l];
                        }
                    }
                }
            }
            for (o, (mo, row)) in mean_out
                .iter_mut()
                .zip(jac_out.chunks_exact_mut(DIM))
                .enumerate()
            {
                chunk.add_into(alphas[o].0, &x, &acc_mean[o], &acc_jac[o], mo, row);
            }
        }
        scale_jacobian(jac_out, &inv_l2);
    }

    /// The scalar reference of [`GaussianProcess::predict_jacobian`]: the same validation,
    /// then one pass over the training points per sum, compiled for the baseline target
    /// (no runtime dispatch). Kept to test and benchmark the dispatched path against; it
    /// returns the same bits.
    #[doc(hidden)]
    pub fn predict_jacobian_reference(
        &self,
        x: &[f64],
        mean_out: &mut [f64],
        jac_out: &mut [f64],
    ) -> Result<(), CoreError> {
        self.check_query(x)?;
        Self::check_out("mean_out", mean_out.len(), self.o)?;
        Self::check_out("jac_out (O·D)", jac_out.len(), self.o * self.d)?;
        self.mean_jacobian_per_sum(x, mean_out, jac_out);
        Ok(())
    }

    /// Mean and Jacobian as [`GaussianProcess::mean_jacobian_per_sum`], with the D + 1 sums
    /// of each output accumulated in one pass over the training points: the same
    /// operations, in the same order, on the same four partial sums per sum as [`dot`] and
    /// [`dot_shifted`], so the same bits. `DIM` is D (the caller checks it), a constant so
    /// that every loop over inputs has a constant length.
    #[inline(always)]
    fn mean_jacobian_fused<const DIM: usize>(
        &self,
        x: &[f64],
        mean_out: &mut [f64],
        jac_out: &mut [f64],
    ) {
        let x: [f64; DIM] = std::array::from_fn(|k| x[k]);
        let inv_l2: [f64; DIM] = std::array::from_fn(|k| self.inv_l2[k]);
        mean_out.copy_from_slice(&self.mean);
        jac_out.fill(0.0);
        let mut buf = [0.0; CHUNK];
        for start in (0..self.n).step_by(CHUNK) {
            let chunk = self.chunk(&x, start, &mut buf);
            for (o, (mo, row)) in mean_out
                .iter_mut()
                .zip(jac_out.chunks_exact_mut(DIM))
                .enumerate()
            {
                let (a, alpha_blocks) = chunk.alpha(self, o);
                let mut acc_mean = [0.0_f64; 4];
                let mut acc_jac = [[0.0_f64; 4]; DIM];
                for (b, (eb, ab)) in chunk.e_blocks.iter().zip(alpha_blocks).enumerate() {
                    let w: [f64; 4] = std::array::from_fn(|l| eb[l] * ab[l]);
                    for l in 0..4 {
                        acc_mean[l] += w[l];
                    }
                    for k in 0..DIM {
                        let xs = &chunk.dim_blocks[k][b];
                        for l in 0..4 {
                            acc_jac[k][l] += w[l] * (x[k] - xs[l]);
                        }
                    }
                }
                chunk.add_into(a, &x, &acc_mean, &acc_jac, mo, row);
            }
        }
        scale_jacobian(jac_out, &inv_l2);
    }

    /// Mean and Jacobian −Λ⁻¹ Σ_i k_i α_io (x − X_i) for a validated x, one pass over the
    /// training points per sum.
    #[inline(always)]
    fn mean_jacobian_per_sum(&self, x: &[f64], mean_out: &mut [f64], jac_out: &mut [f64]) {
        let (n, d) = (self.n, self.d);
        mean_out.copy_from_slice(&self.mean);
        jac_out.fill(0.0);
        let mut buf = [0.0; CHUNK];
        for start in (0..n).step_by(CHUNK) {
            let e = &mut buf[..CHUNK.min(n - start)];
            self.kernel_chunk(x, start, e);
            let e = &*e;
            let m = e.len();
            for (o, (mo, row)) in mean_out
                .iter_mut()
                .zip(jac_out.chunks_exact_mut(d))
                .enumerate()
            {
                let a = self.alpha_chunk(o, start, m);
                *mo += dot(e, a);
                for (k, (j, &q)) in row.iter_mut().zip(x).enumerate() {
                    let xs = &self.inputs.dims[k * n + start..k * n + start + m];
                    *j += dot_shifted(e, a, q, xs);
                }
            }
        }
        for row in jac_out.chunks_exact_mut(d) {
            for (j, &il) in row.iter_mut().zip(&self.inv_l2) {
                *j *= -il;
            }
        }
    }
}
