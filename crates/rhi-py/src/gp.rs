//! `rhi.GaussianProcess`: the GP of SPEC.md §2 (rhi_core::gp::GaussianProcess).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rhi_core::faer::MatRef;
use rhi_core::gp::{GaussianProcess, Hyper, HyperFit, Hyperparameters, Mean};

use crate::conv::{self, Matrix};
use crate::errors::{self, Kind, RhiErr, RhiResult};
use crate::sync::Shared;

/// A Gaussian process with a squared-exponential kernel, one length scale per input
/// dimension, several outputs sharing the kernel, and a constant mean per output
/// (SPEC.md §2). Hyperparameters are given at construction; `fit` trains on data.
///
/// Shared by threads: the state is behind an `RwLock`, so predictions run in
/// parallel and `fit` / `fit_hyperparameters` train without the lock, then wait for the
/// running predictions before installing the new model.
#[pyclass(module = "rhi._rhi", name = "GaussianProcess", frozen)]
pub struct PyGaussianProcess {
    state: Shared<GpState>,
}

/// The hyperparameters as given, and the trained process.
struct GpState {
    /// As given: one value per input dimension, or one value for all (`broadcast`).
    length_scales: Vec<f64>,
    broadcast: bool,
    signal_variance: f64,
    noise_variance: f64,
    mean: Mean,
    fitted: Option<GaussianProcess>,
    report: Option<HyperFit>,
}

fn not_fitted() -> RhiErr {
    errors::error(
        Kind::Rhi,
        "the GaussianProcess is not fitted yet: call fit(X, Y) or fit_hyperparameters(X, Y) first",
    )
    .into()
}

impl GpState {
    /// The trained process, or `rhi.RhiError` before `fit`.
    fn fitted(&self) -> RhiResult<&GaussianProcess> {
        self.fitted.as_ref().ok_or_else(not_fitted)
    }

    fn hyperparameters(&self, d: usize) -> Hyperparameters {
        Hyperparameters {
            length_scales: if self.broadcast {
                vec![self.length_scales[0]; d]
            } else {
                self.length_scales.clone()
            },
            signal_variance: self.signal_variance,
            noise_variance: self.noise_variance,
        }
    }

    fn adopt(&mut self, gp: GaussianProcess, report: Option<HyperFit>) {
        let h = gp.hyperparameters();
        self.length_scales.clone_from(&h.length_scales);
        self.broadcast = false;
        self.signal_variance = h.signal_variance;
        self.noise_variance = h.noise_variance;
        self.fitted = Some(gp);
        self.report = report;
    }
}

impl PyGaussianProcess {
    fn of(state: GpState) -> Self {
        Self {
            state: Shared::new("GaussianProcess", state),
        }
    }

    /// A copy of the trained process (waiting for a running `fit` to install its model),
    /// or `rhi.RhiError` before `fit`.
    pub fn fitted_clone(&self, py: Python<'_>) -> RhiResult<GaussianProcess> {
        self.state.read(py, "fitted", |s| s.fitted().cloned())?
    }

    /// Wraps an already trained process (e.g. the g_v a simulated world learned).
    pub fn from_fitted(gp: GaussianProcess, report: Option<HyperFit>) -> Self {
        let h = gp.hyperparameters().clone();
        Self::of(GpState {
            length_scales: h.length_scales,
            broadcast: false,
            signal_variance: h.signal_variance,
            noise_variance: h.noise_variance,
            mean: gp.mean_kind(),
            fitted: Some(gp),
            report,
        })
    }

    /// The input dimension, checked before converting a query (waits for a writer).
    fn input_dim_of(&self, py: Python<'_>, method: &str) -> RhiResult<usize> {
        self.state
            .read(py, method, |s| s.fitted().map(GaussianProcess::input_dim))?
    }

    /// `f` on the state (waiting with the GIL released while a `fit` installs its model).
    fn read<R: Send>(
        &self,
        py: Python<'_>,
        what: &str,
        f: impl FnOnce(&GpState) -> R + Send,
    ) -> RhiResult<R> {
        self.state.read(py, what, f)
    }
}

/// Training data: X (N, D) and Y (N, O) or (N,), finite, with matching rows.
fn training(x: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>) -> RhiResult<(Matrix, Matrix)> {
    // The training set's size is checked on its shape, before anything is copied.
    if let Some(&n) = conv::shape_of(x, "X")?.first() {
        rhi_core::limits::check_gp_training_points(n)?;
    }
    let x = conv::matrix(x, "X", None, None)?;
    let yf = conv::float_array(y, "Y")?;
    let y = if yf.shape.len() == 1 {
        conv::vector(y, "Y", Some(x.rows)).map(|data| Matrix {
            rows: x.rows,
            cols: 1,
            data,
        })?
    } else {
        conv::matrix(y, "Y", Some(x.rows), None)?
    };
    Ok((x, y))
}

fn mat(m: &Matrix) -> MatRef<'_, f64> {
    MatRef::from_row_major_slice(&m.data, m.rows, m.cols)
}

/// The names `fixed` accepts: "length_scale" (every length scale), "length_scale_<d>",
/// "signal_variance", "noise_variance".
fn parse_fixed(fixed: &Bound<'_, PyAny>, d: usize) -> PyResult<Vec<Hyper>> {
    if fixed.is_instance_of::<PyString>() {
        return Err(errors::type_error(
            "`fixed` must be a sequence of names, e.g. (\"noise_variance\",), not a string",
        ));
    }
    let mut out = Vec::new();
    for item in fixed.try_iter()? {
        let name: String = item?.extract()?;
        match name.as_str() {
            "length_scale" | "length_scales" => out.extend((0..d).map(Hyper::LengthScale)),
            "signal_variance" => out.push(Hyper::SignalVariance),
            "noise_variance" => out.push(Hyper::NoiseVariance),
            other => match other
                .strip_prefix("length_scale_")
                .and_then(|k| k.parse::<usize>().ok())
            {
                Some(k) => out.push(Hyper::LengthScale(k)),
                None => {
                    return Err(errors::error(
                        Kind::Config,
                        format!(
                            "`fixed`: unknown hyperparameter {other:?}; known: \"length_scale\", \
                             \"length_scale_0\" … \"length_scale_{}\", \"signal_variance\", \
                             \"noise_variance\"",
                            d.saturating_sub(1)
                        ),
                    ));
                }
            },
        }
    }
    Ok(out)
}

fn report_dict<'py>(py: Python<'py>, r: &HyperFit) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("iterations", r.iterations)?;
    d.set_item("starts", r.starts)?;
    d.set_item("failed_starts", r.failed_starts)?;
    d.set_item("lml_initial", r.lml_initial)?;
    d.set_item("lml_final", r.lml_final)?;
    Ok(d)
}

#[pymethods]
impl PyGaussianProcess {
    /// `length_scales`: l_d, one per input dimension, or one float for every dimension (rad
    /// for joint angles); `signal_variance`: σ_f²; `noise_variance`: σ_n² (added to the
    /// diagonal of K); `mean`: "data" (the training mean of each output) or "zero".
    #[new]
    #[pyo3(signature = (*, length_scales, signal_variance, noise_variance, mean = "data"))]
    fn new(
        length_scales: &Bound<'_, PyAny>,
        signal_variance: &Bound<'_, PyAny>,
        noise_variance: &Bound<'_, PyAny>,
        mean: &str,
    ) -> PyResult<Self> {
        let ls = conv::float_array(length_scales, "length_scales")?;
        let broadcast = match ls.shape.len() {
            0 => true,
            1 => false,
            _ => {
                return Err(errors::error(
                    Kind::Shape,
                    format!(
                        "`length_scales`: expected a float or an array of shape (D,), got shape {}",
                        conv::shape_str(&ls.shape)
                    ),
                ));
            }
        };
        conv::check_finite("length_scales", &ls.shape, &ls.data)?;
        let given = Hyperparameters {
            length_scales: ls.data,
            signal_variance: conv::scalar(signal_variance, "signal_variance")?,
            noise_variance: conv::scalar(noise_variance, "noise_variance")?,
        };
        // The values now, not at the first `fit` (a negative noise variance, a length
        // scale whose 1/l² overflows): rhi.ConfigError naming the hyperparameter.
        given.validate_values().map_err(errors::core)?;
        Ok(Self::of(GpState {
            length_scales: given.length_scales,
            broadcast,
            signal_variance: given.signal_variance,
            noise_variance: given.noise_variance,
            mean: conv::enum_from_name(mean, "mean")?,
            fitted: None,
            report: None,
        }))
    }

    /// Trains on inputs `X` (N, D) and targets `Y` (N, O) (a 1-D `Y` is one output) with
    /// the hyperparameters as they are; returns self. Thread-safe: trains without the GIL
    /// and without locking the process, then waits for predictions running in other
    /// threads (which use the previous model) before installing the new one; of two
    /// concurrent fits, the one finishing last wins.
    fn fit<'py>(
        slf: Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> RhiResult<Bound<'py, Self>> {
        let py = slf.py();
        let (x, y) = training(x, y)?;
        let me = slf.get();
        let (hyper, mean) = me.read(py, "fit", |s| (s.hyperparameters(x.cols), s.mean))?;
        // One factorisation, which cannot poll: Ctrl-C raises at once and the result is
        // dropped (the model is unchanged).
        let gp = errors::interruptible_owned(py, "GaussianProcess.fit", move |_| {
            GaussianProcess::fit(mat(&x), mat(&y), hyper, mean)
        })?;
        me.state.write_wait(py, "fit", |s| s.adopt(gp, None))?;
        Ok(slf)
    }

    /// Fits the hyperparameters by maximum marginal likelihood (analytic gradient,
    /// L-BFGS), starting from the current ones, holding those named in `fixed`
    /// ("length_scale" for all of them, "length_scale_0", …, "signal_variance",
    /// "noise_variance"); trains on the data and returns self. The report is in
    /// `fit_report`. Thread-safe as `fit`: waits for running predictions before
    /// installing the result.
    #[pyo3(signature = (x, y, fixed = None))]
    fn fit_hyperparameters<'py>(
        slf: Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        fixed: Option<&Bound<'py, PyAny>>,
    ) -> RhiResult<Bound<'py, Self>> {
        let py = slf.py();
        let (x, y) = training(x, y)?;
        let fixed = match fixed {
            Some(f) if !f.is_none() => parse_fixed(f, x.cols)?,
            _ => Vec::new(),
        };
        let me = slf.get();
        let (hyper, mean) = me.read(py, "fit_hyperparameters", |s| {
            (s.hyperparameters(x.cols), s.mean)
        })?;
        // Ctrl-C raises at once; the search stops before its next factorisation and the
        // model is unchanged.
        let (gp, report) = errors::interruptible_owned(
            py,
            "GaussianProcess.fit_hyperparameters",
            move |cancel| {
                GaussianProcess::fit_hyperparameters_until(
                    mat(&x),
                    mat(&y),
                    hyper,
                    &fixed,
                    mean,
                    &rhi_core::gp::FitOptions::default(),
                    &|| cancel.is_cancelled(),
                )
            },
        )?;
        me.state
            .write_wait(py, "fit_hyperparameters", |s| s.adopt(gp, Some(report)))?;
        Ok(slf)
    }

    /// Posterior mean at the rows of `X` (M, D): an (M, O) array. Runs without the GIL,
    /// in parallel with predictions in other threads.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = self.input_dim_of(py, "predict")?;
        let x = conv::matrix(x, "X", None, Some(d))?;
        let out = errors::guard("GaussianProcess.predict", || {
            self.state.read_detached(py, "predict", |s| {
                let gp = s.fitted()?;
                if gp.input_dim() != d {
                    return Err(refitted("predict"));
                }
                let out = gp.predict_batch(mat(&x))?;
                let (m, o) = (out.nrows(), out.ncols());
                let mut data = Vec::with_capacity(m * o);
                for i in 0..m {
                    data.extend((0..o).map(|k| out[(i, k)]));
                }
                Ok::<_, RhiErr>((data, m, o))
            })?
        })?;
        let (data, m, o) = out;
        conv::array2(py, &data, m, o)
    }

    /// Variance of the latent function (without the noise σ_n²) at the rows of `X` (M, D):
    /// an (M,) array. Runs without the GIL, in parallel with other predictions.
    fn predict_var<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let d = self.input_dim_of(py, "predict_var")?;
        let x = conv::matrix(x, "X", None, Some(d))?;
        let out = errors::guard("GaussianProcess.predict_var", || {
            self.state.read_detached(py, "predict_var", |s| {
                let gp = s.fitted()?;
                if gp.input_dim() != d {
                    return Err(refitted("predict_var"));
                }
                Ok::<_, RhiErr>(gp.predict_var_batch(mat(&x))?)
            })?
        })?;
        Ok(conv::array1(py, &out))
    }

    /// Jacobian of the posterior mean at one point `x` (D,): an (O, D) array,
    /// `J[o, d]` = ∂g_o/∂x_d (analytic, SPEC.md §2).
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> RhiResult<Bound<'py, PyArray2<f64>>> {
        let d = self.input_dim_of(py, "jacobian")?;
        let x = conv::vector(x, "x", Some(d))?;
        let (jac, o) = self.read(py, "jacobian", |s| {
            let gp = s.fitted()?;
            if gp.input_dim() != d {
                return Err(refitted("jacobian"));
            }
            let o = gp.output_dim();
            let mut mean = vec![0.0; o];
            let mut jac = vec![0.0; o * d];
            gp.predict_jacobian(&x, &mut mean, &mut jac)?;
            Ok::<_, RhiErr>((jac, o))
        })??;
        Ok(conv::array2(py, &jac, o, d)?)
    }

    /// Gradient of the latent variance at one point `x` (D,): a (D,) array.
    fn predict_var_gradient<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> RhiResult<Bound<'py, PyArray1<f64>>> {
        let d = self.input_dim_of(py, "predict_var_gradient")?;
        let x = conv::vector(x, "x", Some(d))?;
        let grad = self.read(py, "predict_var_gradient", |s| {
            let gp = s.fitted()?;
            if gp.input_dim() != d {
                return Err(refitted("predict_var_gradient"));
            }
            let mut grad = vec![0.0; d];
            gp.predict_var_gradient(&x, &mut grad)?;
            Ok::<_, RhiErr>(grad)
        })??;
        Ok(conv::array1(py, &grad))
    }

    /// Log marginal likelihood of the training data, summed over outputs, nats.
    fn log_marginal_likelihood(&self, py: Python<'_>) -> RhiResult<f64> {
        self.read(py, "log_marginal_likelihood", |s| {
            s.fitted().map(GaussianProcess::log_marginal_likelihood)
        })?
    }

    /// Length scales l_d (the fitted ones after `fit_hyperparameters`).
    #[getter]
    fn length_scales<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, PyArray1<f64>>> {
        let ls = self.read(py, "length_scales", |s| s.length_scales.clone())?;
        Ok(conv::array1(py, &ls))
    }

    /// Signal variance σ_f².
    #[getter]
    fn signal_variance(&self, py: Python<'_>) -> RhiResult<f64> {
        self.read(py, "signal_variance", |s| s.signal_variance)
    }

    /// Noise variance σ_n².
    #[getter]
    fn noise_variance(&self, py: Python<'_>) -> RhiResult<f64> {
        self.read(py, "noise_variance", |s| s.noise_variance)
    }

    /// "data" or "zero".
    #[getter]
    fn mean(&self, py: Python<'_>) -> RhiResult<String> {
        self.read(py, "mean", |s| conv::enum_name(&s.mean))
    }

    /// Whether `fit` or `fit_hyperparameters` has run.
    #[getter]
    fn is_fitted(&self, py: Python<'_>) -> RhiResult<bool> {
        self.read(py, "is_fitted", |s| s.fitted.is_some())
    }

    /// Input dimension D.
    #[getter]
    fn input_dim(&self, py: Python<'_>) -> RhiResult<usize> {
        self.input_dim_of(py, "input_dim")
    }

    /// Output dimension O.
    #[getter]
    fn output_dim(&self, py: Python<'_>) -> RhiResult<usize> {
        self.read(py, "output_dim", |s| {
            s.fitted().map(GaussianProcess::output_dim)
        })?
    }

    /// Number N of training points.
    #[getter]
    fn n_train(&self, py: Python<'_>) -> RhiResult<usize> {
        self.read(py, "n_train", |s| s.fitted().map(GaussianProcess::n_train))?
    }

    /// The constant mean m_o of each output: (O,).
    #[getter]
    fn mean_constants<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, PyArray1<f64>>> {
        let m = self.read(py, "mean_constants", |s| {
            s.fitted().map(|gp| gp.mean_constants().to_vec())
        })??;
        Ok(conv::array1(py, &m))
    }

    /// The absolute diagonal jitter that had to be added to K (0 when none).
    #[getter]
    fn jitter(&self, py: Python<'_>) -> RhiResult<f64> {
        self.read(py, "jitter", |s| s.fitted().map(GaussianProcess::jitter))?
    }

    /// The report of the last `fit_hyperparameters` (iterations, starts, failed_starts,
    /// lml_initial, lml_final), or None.
    #[getter]
    fn fit_report<'py>(&self, py: Python<'py>) -> RhiResult<Option<Bound<'py, PyDict>>> {
        let report = self.read(py, "fit_report", |s| s.report.clone())?;
        Ok(report.as_ref().map(|r| report_dict(py, r)).transpose()?)
    }

    fn __repr__(&self, py: Python<'_>) -> RhiResult<String> {
        self.read(py, "__repr__", |s| {
            let ls = if s.broadcast {
                format!("{}", s.length_scales[0])
            } else {
                format!("{:?}", s.length_scales)
            };
            let fitted = match &s.fitted {
                Some(gp) => format!(
                    ", fitted on {} points, {} -> {}",
                    gp.n_train(),
                    gp.input_dim(),
                    gp.output_dim()
                ),
                None => String::new(),
            };
            format!(
                "GaussianProcess(length_scales={ls}, signal_variance={}, noise_variance={}, mean={:?}{fitted})",
                s.signal_variance,
                s.noise_variance,
                conv::enum_name(&s.mean)
            )
        })
    }
}

/// A `fit` in another thread changed the input dimension between the check of a query
/// and the prediction.
fn refitted(method: &str) -> RhiErr {
    errors::error(
        Kind::Shape,
        format!(
            "GaussianProcess.{method}: the process was refitted with another input dimension \
             by another thread during the call; call it again"
        ),
    )
    .into()
}
