//! `rhi.GaussianProcess`: the GP of SPEC.md §2 (rhi_core::gp::GaussianProcess).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rhi_core::faer::MatRef;
use rhi_core::gp::{GaussianProcess, Hyper, HyperFit, Hyperparameters, Mean};

use crate::conv::{self, Matrix};
use crate::errors::{self, Kind, RhiResult};

/// A Gaussian process with a squared-exponential kernel, one length scale per input
/// dimension, several outputs sharing the kernel, and a constant mean per output
/// (SPEC.md §2). Hyperparameters are given at construction; `fit` trains on data.
#[pyclass(module = "rhi._rhi", name = "GaussianProcess")]
pub struct PyGaussianProcess {
    /// As given: one value per input dimension, or one value for all (`broadcast`).
    length_scales: Vec<f64>,
    broadcast: bool,
    signal_variance: f64,
    noise_variance: f64,
    mean: Mean,
    fitted: Option<GaussianProcess>,
    report: Option<HyperFit>,
}

impl PyGaussianProcess {
    /// The trained process, or `rhi.RhiError` before `fit`.
    pub fn fitted(&self) -> PyResult<&GaussianProcess> {
        self.fitted.as_ref().ok_or_else(|| {
            errors::error(
                Kind::Rhi,
                "the GaussianProcess is not fitted yet: call fit(X, Y) or fit_hyperparameters(X, Y) first",
            )
        })
    }

    /// Wraps an already trained process (e.g. the g_v a simulated world learned).
    pub fn from_fitted(gp: GaussianProcess, report: Option<HyperFit>) -> Self {
        let h = gp.hyperparameters().clone();
        Self {
            length_scales: h.length_scales,
            broadcast: false,
            signal_variance: h.signal_variance,
            noise_variance: h.noise_variance,
            mean: gp.mean_kind(),
            fitted: Some(gp),
            report,
        }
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

    fn query(&self, x: &Bound<'_, PyAny>, name: &str) -> PyResult<(&GaussianProcess, Matrix)> {
        let gp = self.fitted()?;
        let m = conv::matrix(x, name, None, Some(gp.input_dim()))?;
        Ok((gp, m))
    }
}

/// Training data: X (N, D) and Y (N, O) or (N,), finite, with matching rows.
fn training(x: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>) -> PyResult<(Matrix, Matrix)> {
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
        Ok(Self {
            length_scales: ls.data,
            broadcast,
            signal_variance: conv::scalar(signal_variance, "signal_variance")?,
            noise_variance: conv::scalar(noise_variance, "noise_variance")?,
            mean: conv::enum_from_name(mean, "mean")?,
            fitted: None,
            report: None,
        })
    }

    /// Trains on inputs `X` (N, D) and targets `Y` (N, O) (a 1-D `Y` is one output) with
    /// the hyperparameters as they are; returns self.
    fn fit<'py>(
        slf: Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let (x, y) = training(x, y)?;
        let (hyper, mean) = {
            let me = slf.borrow();
            (me.hyperparameters(x.cols), me.mean)
        };
        let gp = errors::guard("GaussianProcess.fit", || {
            py.detach(|| GaussianProcess::fit(mat(&x), mat(&y), hyper, mean))
        })?;
        slf.borrow_mut().adopt(gp, None);
        Ok(slf)
    }

    /// Fits the hyperparameters by maximum marginal likelihood (analytic gradient,
    /// L-BFGS), starting from the current ones, holding those named in `fixed`
    /// ("length_scale" for all of them, "length_scale_0", …, "signal_variance",
    /// "noise_variance"); trains on the data and returns self. The report is in
    /// `fit_report`.
    #[pyo3(signature = (x, y, fixed = None))]
    fn fit_hyperparameters<'py>(
        slf: Bound<'py, Self>,
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        fixed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let (x, y) = training(x, y)?;
        let fixed = match fixed {
            Some(f) if !f.is_none() => parse_fixed(f, x.cols)?,
            _ => Vec::new(),
        };
        let (hyper, mean) = {
            let me = slf.borrow();
            (me.hyperparameters(x.cols), me.mean)
        };
        let (gp, report) = errors::guard("GaussianProcess.fit_hyperparameters", || {
            py.detach(|| {
                GaussianProcess::fit_hyperparameters(mat(&x), mat(&y), hyper, &fixed, mean)
            })
        })?;
        slf.borrow_mut().adopt(gp, Some(report));
        Ok(slf)
    }

    /// Posterior mean at the rows of `X` (M, D): an (M, O) array.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (gp, x) = self.query(x, "X")?;
        let out = errors::guard("GaussianProcess.predict", || {
            py.detach(|| gp.predict_batch(mat(&x)))
        })?;
        let (m, o) = (out.nrows(), out.ncols());
        let mut data = Vec::with_capacity(m * o);
        for i in 0..m {
            data.extend((0..o).map(|k| out[(i, k)]));
        }
        conv::array2(py, &data, m, o)
    }

    /// Variance of the latent function (without the noise σ_n²) at the rows of `X` (M, D):
    /// an (M,) array.
    fn predict_var<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (gp, x) = self.query(x, "X")?;
        let out = errors::guard("GaussianProcess.predict_var", || {
            py.detach(|| gp.predict_var_batch(mat(&x)))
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
        let gp = self.fitted()?;
        let (d, o) = (gp.input_dim(), gp.output_dim());
        let x = conv::vector(x, "x", Some(d))?;
        let mut mean = vec![0.0; o];
        let mut jac = vec![0.0; o * d];
        gp.predict_jacobian(&x, &mut mean, &mut jac)?;
        Ok(conv::array2(py, &jac, o, d)?)
    }

    /// Gradient of the latent variance at one point `x` (D,): a (D,) array.
    fn predict_var_gradient<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> RhiResult<Bound<'py, PyArray1<f64>>> {
        let gp = self.fitted()?;
        let x = conv::vector(x, "x", Some(gp.input_dim()))?;
        let mut grad = vec![0.0; gp.input_dim()];
        gp.predict_var_gradient(&x, &mut grad)?;
        Ok(conv::array1(py, &grad))
    }

    /// Log marginal likelihood of the training data, summed over outputs, nats.
    fn log_marginal_likelihood(&self) -> PyResult<f64> {
        Ok(self.fitted()?.log_marginal_likelihood())
    }

    /// Length scales l_d (the fitted ones after `fit_hyperparameters`).
    #[getter]
    fn length_scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        conv::array1(py, &self.length_scales)
    }

    /// Signal variance σ_f².
    #[getter]
    fn signal_variance(&self) -> f64 {
        self.signal_variance
    }

    /// Noise variance σ_n².
    #[getter]
    fn noise_variance(&self) -> f64 {
        self.noise_variance
    }

    /// "data" or "zero".
    #[getter]
    fn mean(&self) -> String {
        conv::enum_name(&self.mean)
    }

    /// Whether `fit` or `fit_hyperparameters` has run.
    #[getter]
    fn is_fitted(&self) -> bool {
        self.fitted.is_some()
    }

    /// Input dimension D.
    #[getter]
    fn input_dim(&self) -> PyResult<usize> {
        Ok(self.fitted()?.input_dim())
    }

    /// Output dimension O.
    #[getter]
    fn output_dim(&self) -> PyResult<usize> {
        Ok(self.fitted()?.output_dim())
    }

    /// Number N of training points.
    #[getter]
    fn n_train(&self) -> PyResult<usize> {
        Ok(self.fitted()?.n_train())
    }

    /// The constant mean m_o of each output: (O,).
    #[getter]
    fn mean_constants<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(conv::array1(py, self.fitted()?.mean_constants()))
    }

    /// The absolute diagonal jitter that had to be added to K (0 when none).
    #[getter]
    fn jitter(&self) -> PyResult<f64> {
        Ok(self.fitted()?.jitter())
    }

    /// The report of the last `fit_hyperparameters` (iterations, starts, failed_starts,
    /// lml_initial, lml_final), or None.
    #[getter]
    fn fit_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.report.as_ref().map(|r| report_dict(py, r)).transpose()
    }

    fn __repr__(&self) -> String {
        let ls = if self.broadcast {
            format!("{}", self.length_scales[0])
        } else {
            format!("{:?}", self.length_scales)
        };
        let fitted = match &self.fitted {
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
            self.signal_variance,
            self.noise_variance,
            conv::enum_name(&self.mean)
        )
    }
}
