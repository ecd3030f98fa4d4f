//! `rhi.bci.CausalInference`: Bayesian causal inference of body ownership
//! (rhi_core::bci; Körding et al. 2007 with the temporal dimension of Samad et al. 2015).
//!
//! Every method takes scalars or 1-D arrays (broadcast to one length) and returns floats
//! or arrays accordingly.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rhi_core::bci::{
    BciConfig, CausalInference, Cues, DecisionRule, Estimates, Stimulus, TouchTimes, simulate_trial,
};

use crate::conv;
use crate::errors::{self, Kind, RhiResult};

/// The causal-inference observer.
///
/// Immutable (`frozen`): any number of threads may call it at once.
#[pyclass(module = "rhi._rhi", name = "CausalInference", frozen)]
pub struct PyCausalInference {
    inner: CausalInference,
}

/// `touch` as (seen_s, felt_s) objects: a 2-tuple/list or a dict with those keys.
fn touch_parts<'py>(
    touch: Option<&Bound<'py, PyAny>>,
) -> PyResult<Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>> {
    let Some(t) = touch.filter(|t| !t.is_none()) else {
        return Ok(None);
    };
    if let Ok(d) = t.cast::<PyDict>() {
        let get = |k: &str| {
            d.get_item(k)?.ok_or_else(|| {
                errors::type_error(format!(
                    "`touch` dict needs keys \"seen_s\" and \"felt_s\" (missing {k:?})"
                ))
            })
        };
        return Ok(Some((get("seen_s")?, get("felt_s")?)));
    }
    let parts: Vec<Bound<'py, PyAny>> = t
        .try_iter()
        .and_then(|it| it.collect::<PyResult<Vec<_>>>())
        .map_err(|_| errors::type_error("`touch` must be None, (seen_s, felt_s) or a dict"))?;
    match <[Bound<'py, PyAny>; 2]>::try_from(parts) {
        Ok([seen, felt]) => Ok(Some((seen, felt))),
        Err(_) => Err(errors::type_error(
            "`touch` must be a pair (seen_s, felt_s): the seen and the felt touch onsets, s",
        )),
    }
}

/// The cues of every row, and the broadcast length.
fn cues(
    felt_cm: &Bound<'_, PyAny>,
    seen_cm: &Bound<'_, PyAny>,
    touch: Option<&Bound<'_, PyAny>>,
) -> PyResult<(Vec<Cues>, Option<usize>)> {
    let touch = touch_parts(touch)?;
    let mut columns: Vec<(&str, &Bound<'_, PyAny>)> =
        vec![("felt_cm", felt_cm), ("seen_cm", seen_cm)];
    if let Some((seen_s, felt_s)) = &touch {
        columns.push(("touch.seen_s", seen_s));
        columns.push(("touch.felt_s", felt_s));
    }
    let (cols, len) = conv::broadcast(&columns)?;
    let n = cols[0].len();
    let out = (0..n)
        .map(|i| Cues {
            felt_cm: cols[0][i],
            seen_cm: cols[1][i],
            touch: (cols.len() == 4).then(|| TouchTimes {
                seen_s: cols[2][i],
                felt_s: cols[3][i],
            }),
        })
        .collect();
    Ok((out, len))
}

fn estimates_dict<'py>(
    py: Python<'py>,
    e: &[Estimates],
    len: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: fn(&Estimates) -> f64| e.iter().map(f).collect::<Vec<f64>>();
    d.set_item("fused", conv::scalar_or_array(py, col(|e| e.fused), len)?)?;
    d.set_item(
        "separate_real",
        conv::scalar_or_array(py, col(|e| e.separate_real), len)?,
    )?;
    d.set_item(
        "separate_rubber",
        conv::scalar_or_array(py, col(|e| e.separate_rubber), len)?,
    )?;
    d.set_item(
        "p_common_posterior",
        conv::scalar_or_array(py, col(|e| e.p_common_posterior), len)?,
    )?;
    Ok(d)
}

#[pymethods]
impl PyCausalInference {
    /// An observer with `config` laid over the defaults of rhi_core::bci::BciConfig (see
    /// `config`): {"space": {"sigma_felt_cm", "sigma_seen_cm", "prior_mean_cm",
    /// "prior_sd_cm"}, "time": {"sigma_seen_s", "sigma_felt_s", "prior_mean_s",
    /// "prior_sd_s"} or None (spatial only), "p_common"}.
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&Bound<'_, PyAny>>) -> RhiResult<Self> {
        let config: BciConfig =
            conv::dict_over(config, "config", &BciConfig::default(), "bci config", "")?;
        Ok(Self {
            inner: CausalInference::new(config)?,
        })
    }

    /// P(C = 1 | cues), the posterior probability of a common cause, for the felt position
    /// of the real hand `felt_cm` (x₁), the seen position of the rubber hand `seen_cm`
    /// (x₂) and optionally the touch onsets `touch` = (seen_s, felt_s) (τ_v, τ_t).
    #[pyo3(signature = (felt_cm, seen_cm, touch = None))]
    fn posterior_common<'py>(
        &self,
        py: Python<'py>,
        felt_cm: &Bound<'py, PyAny>,
        seen_cm: &Bound<'py, PyAny>,
        touch: Option<&Bound<'py, PyAny>>,
    ) -> RhiResult<Bound<'py, PyAny>> {
        let (cues, len) = cues(felt_cm, seen_cm, touch)?;
        let p = cues
            .iter()
            .map(|c| self.inner.posterior_common(c))
            .collect::<Result<Vec<f64>, _>>()?;
        Ok(conv::scalar_or_array(py, p, len)?)
    }

    /// ln p(cues | C = 1) and ln p(cues | C = 2): {"common", "separate"}.
    #[pyo3(signature = (felt_cm, seen_cm, touch = None))]
    fn log_likelihoods<'py>(
        &self,
        py: Python<'py>,
        felt_cm: &Bound<'py, PyAny>,
        seen_cm: &Bound<'py, PyAny>,
        touch: Option<&Bound<'py, PyAny>>,
    ) -> RhiResult<Bound<'py, PyDict>> {
        let (cues, len) = cues(felt_cm, seen_cm, touch)?;
        let ll = cues
            .iter()
            .map(|c| self.inner.log_likelihoods(c))
            .collect::<Result<Vec<_>, _>>()?;
        let d = PyDict::new(py);
        d.set_item(
            "common",
            conv::scalar_or_array(py, ll.iter().map(|l| l.common).collect(), len)?,
        )?;
        d.set_item(
            "separate",
            conv::scalar_or_array(py, ll.iter().map(|l| l.separate).collect(), len)?,
        )?;
        Ok(d)
    }

    /// The fused estimate ŝ_{C=1}, the separate estimates ŝ_{1,C=2} (real hand) and
    /// ŝ_{2,C=2} (rubber hand), cm, and P(C = 1 | cues): {"fused", "separate_real",
    /// "separate_rubber", "p_common_posterior"}.
    #[pyo3(signature = (felt_cm, seen_cm, touch = None))]
    fn estimates<'py>(
        &self,
        py: Python<'py>,
        felt_cm: &Bound<'py, PyAny>,
        seen_cm: &Bound<'py, PyAny>,
        touch: Option<&Bound<'py, PyAny>>,
    ) -> RhiResult<Bound<'py, PyDict>> {
        let (cues, len) = cues(felt_cm, seen_cm, touch)?;
        let e = cues
            .iter()
            .map(|c| self.inner.estimates(c))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(estimates_dict(py, &e, len)?)
    }

    /// The reported positions of both hands under read-out `readout` ("selection",
    /// "averaging" or "matching"), cm: {"real_cm", "rubber_cm"}. Probability matching
    /// needs the uniform draw(s) `u` ∈ [0, 1] (fused iff u < P(C = 1 | cues)); its
    /// expectation is the averaging read-out.
    #[pyo3(signature = (readout, felt_cm, seen_cm, touch = None, *, u = None))]
    fn readout<'py>(
        &self,
        py: Python<'py>,
        readout: &str,
        felt_cm: &Bound<'py, PyAny>,
        seen_cm: &Bound<'py, PyAny>,
        touch: Option<&Bound<'py, PyAny>>,
        u: Option<&Bound<'py, PyAny>>,
    ) -> RhiResult<Bound<'py, PyDict>> {
        let kind: DecisionRule = conv::enum_from_name(readout, "readout")?;
        let (cues, len) = cues(felt_cm, seen_cm, touch)?;
        let u = match (kind, u.filter(|u| !u.is_none())) {
            (DecisionRule::Matching, None) => {
                return Err(errors::error(
                    Kind::Config,
                    "readout \"matching\" needs the uniform draw(s) `u` (its expectation is readout \"averaging\")",
                )
                .into());
            }
            (DecisionRule::Matching, Some(u)) => {
                let (mut v, ulen) = conv::broadcast(&[("u", u)])?;
                let v = v.remove(0);
                match ulen {
                    None => vec![v[0]; cues.len()],
                    Some(n) if n == cues.len() => v,
                    Some(n) => {
                        return Err(errors::error(
                            Kind::Shape,
                            format!(
                                "`u`: expected a scalar or an array of shape ({},), got shape ({n},)",
                                cues.len()
                            ),
                        )
                        .into());
                    }
                }
            }
            (_, Some(_)) => {
                return Err(errors::type_error(format!(
                    "`u` is only used by readout \"matching\", not {readout:?}"
                ))
                .into());
            }
            (_, None) => Vec::new(),
        };
        let len = match (len, u.len()) {
            (None, n) if n > 1 => Some(n),
            (l, _) => l,
        };
        let mut real = Vec::with_capacity(cues.len());
        let mut rubber = Vec::with_capacity(cues.len());
        for (i, c) in cues.iter().enumerate() {
            let e = self.inner.estimates(c)?;
            let h = match kind {
                DecisionRule::Matching => e.matched(u[i])?,
                _ => e.expected(kind),
            };
            real.push(h.real_cm);
            rubber.push(h.rubber_cm);
        }
        let d = PyDict::new(py);
        d.set_item("real_cm", conv::scalar_or_array(py, real, len)?)?;
        d.set_item("rubber_cm", conv::scalar_or_array(py, rubber, len)?)?;
        Ok(d)
    }

    /// One simulated trial of `strokes` strokes (rhi_core::bci::simulate_trial): the cues
    /// of each stroke drawn with the model's noise around the true hand positions
    /// `real_hand_cm`, `rubber_hand_cm` and, if given, the true touch onsets
    /// `touch` = (seen_s, felt_s) (scalars or arrays of one value per stroke); the
    /// evidence accumulated over strokes; seeded by `seed`. Returns a dict of arrays, one
    /// value per stroke: "stroke", "p_common_posterior", "fused", "separate_real",
    /// "separate_rubber", "real_hand_cm" (the read-out's report), "drift_cm",
    /// "expected_drift_cm" (positive toward the rubber hand).
    #[pyo3(signature = (readout, real_hand_cm, rubber_hand_cm, strokes, *, touch = None, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn simulate_trial<'py>(
        &self,
        py: Python<'py>,
        readout: &str,
        real_hand_cm: f64,
        rubber_hand_cm: f64,
        #[pyo3(from_py_with = conv::strokes)] strokes: usize,
        touch: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = conv::seed)] seed: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let kind: DecisionRule = conv::enum_from_name(readout, "readout")?;
        conv::check_finite("real_hand_cm", &[1], &[real_hand_cm])?;
        conv::check_finite("rubber_hand_cm", &[1], &[rubber_hand_cm])?;
        let touch = match touch_parts(touch)? {
            None => None,
            Some((seen, felt)) => {
                let (cols, len) =
                    conv::broadcast(&[("touch.seen_s", &seen), ("touch.felt_s", &felt)])?;
                if let Some(n) = len.filter(|n| *n != strokes) {
                    return Err(errors::error(
                        Kind::Shape,
                        format!(
                            "`touch`: expected scalars or arrays of shape ({strokes},) (one per stroke), got ({n},)"
                        ),
                    ));
                }
                Some(cols)
            }
        };
        // The stimuli and the read-outs are held in memory: refused before allocating.
        rhi_core::limits::check_result(
            "CausalInference.simulate_trial(strokes): the strokes",
            strokes as u64,
            (std::mem::size_of::<Stimulus>() + std::mem::size_of::<rhi_core::bci::StrokeReadout>())
                as u64,
        )
        .map_err(errors::core)?;
        let stimuli: Vec<Stimulus> = (0..strokes)
            .map(|k| Stimulus {
                real_hand_cm,
                rubber_hand_cm,
                touch: touch.as_ref().map(|c| TouchTimes {
                    seen_s: if c[0].len() == 1 { c[0][0] } else { c[0][k] },
                    felt_s: if c[1].len() == 1 { c[1][0] } else { c[1][k] },
                }),
            })
            .collect();
        let model = &self.inner;
        let out = errors::guard("CausalInference.simulate_trial", || {
            py.detach(|| simulate_trial(model, kind, &stimuli, seed))
        })?;
        let d = PyDict::new(py);
        let col = |f: &dyn Fn(&rhi_core::bci::StrokeReadout) -> f64| {
            conv::array1(py, &out.iter().map(f).collect::<Vec<f64>>())
        };
        let strokes: Vec<i64> = out
            .iter()
            .map(|r| i64::try_from(r.stroke).unwrap_or(i64::MAX))
            .collect();
        d.set_item("stroke", numpy::PyArray1::from_vec(py, strokes))?;
        d.set_item(
            "p_common_posterior",
            col(&|r| r.estimates.p_common_posterior),
        )?;
        d.set_item("fused", col(&|r| r.estimates.fused))?;
        d.set_item("separate_real", col(&|r| r.estimates.separate_real))?;
        d.set_item("separate_rubber", col(&|r| r.estimates.separate_rubber))?;
        d.set_item("real_hand_cm", col(&|r| r.real_hand_cm))?;
        d.set_item("drift_cm", col(&|r| r.drift_cm))?;
        d.set_item("expected_drift_cm", col(&|r| r.expected_drift_cm))?;
        Ok(d)
    }

    /// The configuration (validated) as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, self.inner.config())
    }

    fn __repr__(&self) -> PyResult<String> {
        let c = conv::json_of(self.inner.config())?;
        Ok(format!("CausalInference({c})"))
    }
}

/// The read-out names ("selection", "averaging", "matching").
#[pyfunction]
pub fn readouts<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, DecisionRule::ALL.iter().map(|r| r.name()))
}
