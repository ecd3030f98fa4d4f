//! Every conversion between Python values and Rust values, and every check of an array's
//! dtype, shape and finiteness: done once, here.
//!
//! Arrays:
//! - anything `numpy.asarray` accepts (arrays, lists, tuples, scalars) is taken;
//! - the dtype must be real: float of any width, signed or unsigned integer, or bool; it is
//!   converted to float64 (integers are *converted*, not rejected). Complex, object and
//!   string arrays raise `TypeError` naming the argument and the dtype;
//! - any memory layout works (Fortran order, slices with strides, non-native byte order):
//!   the values are copied to a row-major `Vec<f64>` in logical order;
//! - a wrong number of dimensions or a wrong size raises `rhi.ShapeError` (a `ValueError`)
//!   naming the argument, the expected shape and the shape given;
//! - NaN or ±inf raises `rhi.NotFiniteError` naming the argument and the index, except
//!   where a NaN has a meaning (documented where it is read, e.g. "not seen").
//!
//! Configuration values go through JSON ([`to_json`], [`from_json`]) so that serde, and
//! the defaults of the Rust structs, do the work ([`deserialize_over`]).

use numpy::ndarray::ArrayView2;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyUntypedArray};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::errors::{self, Kind};

/// A real array as float64 values in row-major (C) order, with its shape.
#[derive(Debug, Clone)]
pub struct Float {
    /// The shape as numpy reports it.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f64>,
}

/// A 2-D float64 array, row-major.
#[derive(Debug, Clone)]
pub struct Matrix {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// The values, row-major: `data[r * cols + c]`.
    pub data: Vec<f64>,
}

impl Matrix {
    /// Row `r`.
    pub fn row(&self, r: usize) -> &[f64] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }
}

/// "(3,)", "(46, 3)".
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// An expected shape with free dimensions: `None` prints as `name`'s letter.
fn expected_str(dims: &[Option<usize>], letters: &[&str]) -> String {
    let parts: Vec<String> = dims
        .iter()
        .enumerate()
        .map(|(i, d)| match d {
            Some(n) => n.to_string(),
            None => letters.get(i).copied().unwrap_or("n").to_owned(),
        })
        .collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

fn shape_error(name: &str, expected: String, got: &[usize]) -> PyErr {
    errors::error(
        Kind::Shape,
        format!(
            "`{name}`: expected an array of shape {expected}, got shape {}",
            shape_str(got)
        ),
    )
}

/// Any array-like as float64, row-major (see the module documentation for the rules).
/// Its logical size is checked against [`rhi_core::limits::MAX_ARGUMENT_BYTES`] before
/// anything is copied or converted.
pub fn float_array(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Float> {
    let array = as_array(obj, name)?;
    let untyped = array.cast::<PyUntypedArray>()?;
    check_argument_size(name, untyped.shape())?;
    let dtype = untyped.dtype();
    if !matches!(dtype.kind(), b'f' | b'i' | b'u' | b'b') {
        return Err(errors::type_error(format!(
            "`{name}`: expected an array of real numbers (float, int or bool), got dtype {}",
            dtype.str()?
        )));
    }
    // Exactly float64 in native byte order is read in place; anything else is converted
    // by numpy (integers, float32, byte-swapped data).
    let typed = match array.cast::<PyArrayDyn<f64>>() {
        Ok(t) => t.clone(),
        Err(_) => array
            .call_method1("astype", ("float64",))?
            .cast_into::<PyArrayDyn<f64>>()?,
    };
    let view = typed
        .try_readonly()
        .map_err(|e| errors::type_error(format!("`{name}`: {e}")))?;
    let a = view.as_array();
    let shape = a.shape().to_vec();
    // ndarray iterates in logical (row-major) order whatever the strides: Fortran order and
    // strided views come out right.
    let data = match a.as_slice() {
        Some(s) => s.to_vec(),
        None => a.iter().copied().collect(),
    };
    Ok(Float { shape, data })
}

/// `obj` as a numpy array (itself if it is one, else `numpy.asarray(obj)`).
fn as_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    if obj.cast::<PyUntypedArray>().is_ok() {
        return Ok(obj.clone());
    }
    let np = numpy::get_array_module(obj.py())?;
    np.call_method1("asarray", (obj,)).map_err(|e| {
        if e.is_instance_of::<pyo3::exceptions::PyMemoryError>(obj.py()) {
            return e;
        }
        errors::type_error(format!("`{name}`: expected an array of real numbers ({e})"))
    })
}

/// The shape of the array-like `obj` without copying its values (a non-array is made an
/// array first, as [`float_array`] would).
pub fn shape_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<usize>> {
    let array = as_array(obj, name)?;
    Ok(array.cast::<PyUntypedArray>()?.shape().to_vec())
}

/// `rhi.ResourceError` when an array of `shape` copied as f64 would exceed
/// [`rhi_core::limits::MAX_ARGUMENT_BYTES`], naming the argument, its shape, the bytes
/// and the limit.
pub fn check_argument_size(name: &str, shape: &[usize]) -> PyResult<()> {
    let limit = rhi_core::limits::MAX_ARGUMENT_BYTES;
    let elements = shape
        .iter()
        .try_fold(1_u128, |n, &d| n.checked_mul(d as u128))
        .unwrap_or(u128::MAX);
    let bytes = elements.saturating_mul(8);
    if bytes <= u128::from(limit) {
        return Ok(());
    }
    Err(errors::error(
        Kind::Resource,
        format!(
            "`{name}`: an array of shape {} ({elements} values, {} as float64) is more than \
             rhi's limit of {} per array argument (rhi_core::limits::MAX_ARGUMENT_BYTES)",
            shape_str(shape),
            rhi_core::limits::bytes_str(bytes),
            rhi_core::limits::bytes_str(u128::from(limit))
        ),
    ))
}

/// `rhi.ResourceError` when `rows` rows (of an argument `name`) would make a result above
/// [`rhi_core::limits::MAX_RESULT_BYTES`] at `row_bytes` bytes each.
pub fn check_rows(name: &str, rows: usize, row_bytes: u64) -> PyResult<()> {
    let bytes = (rows as u128).saturating_mul(u128::from(row_bytes.max(1)));
    let limit = rhi_core::limits::MAX_RESULT_BYTES;
    if bytes <= u128::from(limit) {
        return Ok(());
    }
    Err(errors::error(
        Kind::Resource,
        format!(
            "`{name}`: {rows} rows would make a result of {} ({row_bytes} B per row), more \
             than rhi's limit of {} (rhi_core::limits::MAX_RESULT_BYTES: at most {} rows)",
            rhi_core::limits::bytes_str(bytes),
            rhi_core::limits::bytes_str(u128::from(limit)),
            limit / row_bytes.max(1)
        ),
    ))
}

/// NotFiniteError for the first non-finite value, with its multi-index.
pub fn check_finite(name: &str, shape: &[usize], data: &[f64]) -> PyResult<()> {
    if let Some(flat) = data.iter().position(|v| !v.is_finite()) {
        let mut index = Vec::with_capacity(shape.len());
        let mut rest = flat;
        for (i, _) in shape.iter().enumerate() {
            let stride: usize = shape[i + 1..].iter().product();
            index.push(rest / stride.max(1));
            rest %= stride.max(1);
        }
        let at = if index.len() == 1 {
            format!("[{}]", index[0])
        } else {
            format!(
                "[{}]",
                index
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        return Err(errors::error(
            Kind::NotFinite,
            format!("`{name}`: non-finite value {} at index {at}", data[flat]),
        ));
    }
    Ok(())
}

/// A 1-D array of `len` values (any length if `None`), finite.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let v = vector_allow_nan(obj, name, len)?;
    check_finite(name, &[v.len()], &v)?;
    Ok(v)
}

/// A 1-D array of `len` values (any length if `None`); NaN allowed (the caller gives it a
/// meaning).
pub fn vector_allow_nan(
    obj: &Bound<'_, PyAny>,
    name: &str,
    len: Option<usize>,
) -> PyResult<Vec<f64>> {
    let a = float_array(obj, name)?;
    match (a.shape.as_slice(), len) {
        ([n], Some(l)) if *n == l => Ok(a.data),
        ([_], None) => Ok(a.data),
        _ => Err(shape_error(name, expected_str(&[len], &["n"]), &a.shape)),
    }
}

/// A 2-D array with `rows` rows and `cols` columns (`None`: any), finite.
pub fn matrix(
    obj: &Bound<'_, PyAny>,
    name: &str,
    rows: Option<usize>,
    cols: Option<usize>,
) -> PyResult<Matrix> {
    let m = matrix_allow_nan(obj, name, rows, cols)?;
    check_finite(name, &[m.rows, m.cols], &m.data)?;
    Ok(m)
}

/// [`matrix`] with NaN allowed (the caller gives it a meaning).
pub fn matrix_allow_nan(
    obj: &Bound<'_, PyAny>,
    name: &str,
    rows: Option<usize>,
    cols: Option<usize>,
) -> PyResult<Matrix> {
    let a = float_array(obj, name)?;
    let ok = |want: Option<usize>, got: usize| want.is_none_or(|w| w == got);
    match a.shape.as_slice() {
        [r, c] if ok(rows, *r) && ok(cols, *c) => Ok(Matrix {
            rows: *r,
            cols: *c,
            data: a.data,
        }),
        _ => Err(shape_error(
            name,
            expected_str(&[rows, cols], &["N", "D"]),
            &a.shape,
        )),
    }
}

/// An optional 2-vector (an image location); `None` stays `None`.
pub fn pair(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<[f64; 2]>> {
    match obj {
        None => Ok(None),
        Some(o) if o.is_none() => Ok(None),
        Some(o) => {
            let v = vector(o, name, Some(2))?;
            Ok(Some([v[0], v[1]]))
        }
    }
}

/// A real scalar (Python number, numpy scalar, 0-d array), finite.
pub fn scalar(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let a = float_array(obj, name)?;
    if !a.shape.is_empty() {
        return Err(errors::error(
            Kind::Shape,
            format!(
                "`{name}`: expected a scalar, got an array of shape {}",
                shape_str(&a.shape)
            ),
        ));
    }
    check_finite(name, &[], &a.data)?;
    Ok(a.data[0])
}

/// A non-negative integer below 2⁶⁴ named `name` (a seed, a number of seeds). Where pyo3's
/// own conversion raises a bare `OverflowError` for −1 or 2**64, this raises
/// `rhi.ConfigError` (a `ValueError`) naming the argument, its value and the range; a
/// value that is not an integer still raises `TypeError`.
pub fn unsigned(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    match obj.extract::<u64>() {
        Ok(v) => Ok(v),
        Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(obj.py()) => {
            Err(errors::error(
                Kind::Config,
                format!(
                    "`{name}` = {}: must be an integer in [0, 2**64 - 1] \
                     (0 … 18446744073709551615)",
                    obj.repr()
                        .map_or_else(|_| "?".to_owned(), |r| r.to_string())
                ),
            ))
        }
        Err(e) => Err(e),
    }
}

/// A non-negative integer named `name` of at most `max` (a count: ticks, repeats,
/// strokes). Where pyo3's own conversion raises a bare `OverflowError` for −1 or 2**64,
/// this raises `rhi.ConfigError` naming the argument, its value and the range; a value that
/// is not an integer still raises `TypeError` naming the argument.
pub fn bounded(obj: &Bound<'_, PyAny>, name: &str, max: u64) -> PyResult<u64> {
    let shown = || {
        obj.repr()
            .map_or_else(|_| "?".to_owned(), |r| r.to_string())
    };
    if !obj.is_instance_of::<PyInt>() && !obj.hasattr("__index__")? {
        return Err(errors::type_error(format!(
            "`{name}` = {}: expected an integer, got {}",
            shown(),
            obj.get_type().name()?
        )));
    }
    match obj.extract::<u64>() {
        Ok(v) if v <= max => Ok(v),
        Ok(_) | Err(_) => Err(errors::error(
            Kind::Config,
            format!("`{name}` = {}: must be an integer in [0, {max}]", shown()),
        )),
    }
}

/// `n` of `World.run(n)`: a count of ticks (its memory is checked by the world).
pub fn count_n(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    bounded(obj, "n", usize::MAX as u64).map(|v| v as usize)
}

/// `repeats` of the timing calls: at most [`rhi_core::limits::MAX_REPEATS`].
pub fn repeats(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    bounded(obj, "repeats", rhi_core::limits::MAX_REPEATS).map(|v| v as usize)
}

/// `strokes` of a simulated causal-inference trial (its memory is checked there).
pub fn strokes(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    bounded(obj, "strokes", usize::MAX as u64).map(|v| v as usize)
}

/// A TCP port (`port`): an integer in [0, 65535] (0: the system picks one).
pub fn port(obj: &Bound<'_, PyAny>) -> PyResult<u16> {
    bounded(obj, "port", u64::from(u16::MAX)).map(|v| v as u16)
}

/// A seed argument (`#[pyo3(from_py_with = conv::seed)] seed: u64`): [`unsigned`] named
/// `seed`.
pub fn seed(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    unsigned(obj, "seed")
}

/// An optional seed argument (`None` or a seed).
pub fn optional_seed(obj: &Bound<'_, PyAny>) -> PyResult<Option<u64>> {
    if obj.is_none() {
        Ok(None)
    } else {
        unsigned(obj, "seed").map(Some)
    }
}

/// An optional number-of-seeds argument (`None` or [`unsigned`] named `seeds`).
pub fn optional_seeds(obj: &Bound<'_, PyAny>) -> PyResult<Option<u64>> {
    if obj.is_none() {
        Ok(None)
    } else {
        unsigned(obj, "seeds").map(Some)
    }
}

/// A seed in a list (a `seed` column of conditions): [`unsigned`] named `seed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seed(pub u64);

impl<'a, 'py> FromPyObject<'a, 'py> for Seed {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        unsigned(&obj, "seed").map(Seed)
    }
}

/// A float64 numpy vector, a copy of `data` in numpy's own memory (no Rust-owned buffer
/// and no extra Python object to keep it alive: cheaper than handing over a `Vec`).
pub fn array1<'py>(py: Python<'py>, data: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, data)
}

/// A float64 numpy matrix of `rows` × `cols`, a copy of the row-major `data`.
pub fn array2<'py>(
    py: Python<'py>,
    data: &[f64],
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = ArrayView2::from_shape((rows, cols), data)
        .map_err(|e| errors::error(Kind::Rhi, format!("internal shape error: {e}")))?;
    Ok(a.to_pyarray(py))
}

/// The deepest nesting of dicts and lists a configuration may have: 64 levels (rhi's own
/// configurations have at most 5). Deeper input, and input that contains itself, is
/// refused before the conversion's recursion could exhaust the stack.
pub const MAX_CONFIG_DEPTH: usize = 64;

/// A Python value as JSON, for serde. `path` names it in errors (e.g. `estimator.b1`).
/// Accepts None, bool, int, float (finite), str, os.PathLike (as str), dict with str keys,
/// list, tuple, numpy arrays and numpy scalars. A dict or list that contains itself, or
/// nesting deeper than [`MAX_CONFIG_DEPTH`], raises `rhi.ConfigError` naming the path.
pub fn to_json(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    to_json_within(obj, path, &mut Vec::new())
}

/// [`to_json`] with the containers being converted, outermost first (their addresses):
/// the cycle check and the depth bound.
fn to_json_within(obj: &Bound<'_, PyAny>, path: &str, open: &mut Vec<usize>) -> PyResult<Value> {
    let shown = |path: &str| {
        if path.is_empty() {
            "the configuration".to_owned()
        } else {
            format!("`{path}`")
        }
    };
    let container = |obj: &Bound<'_, PyAny>, open: &mut Vec<usize>| -> PyResult<()> {
        let address = obj.as_ptr() as usize;
        if open.contains(&address) {
            return Err(errors::error(
                Kind::Config,
                format!(
                    "{}: the value contains itself (a recursive dict or list cannot be a \
                     configuration)",
                    shown(path)
                ),
            ));
        }
        if open.len() >= MAX_CONFIG_DEPTH {
            return Err(errors::error(
                Kind::Config,
                format!(
                    "{}: nested more than {MAX_CONFIG_DEPTH} levels deep (rhi's \
                     configurations have at most 5)",
                    shown(path)
                ),
            ));
        }
        open.push(address);
        Ok(())
    };
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return Err(errors::error(
            Kind::Config,
            format!("`{path}`: integer {obj} is out of range"),
        ));
    }
    if obj.is_instance_of::<PyFloat>() {
        let f: f64 = obj.extract()?;
        return serde_json::Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| {
                errors::error(Kind::NotFinite, format!("`{path}`: non-finite value {f}"))
            });
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        container(obj, open)?;
        let mut map = Map::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                errors::type_error(format!("`{path}`: keys must be strings, got {k:?}"))
            })?;
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            map.insert(key, to_json_within(&v, &sub, open)?);
        }
        open.pop();
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        container(obj, open)?;
        let mut out = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            out.push(to_json_within(&item?, &format!("{path}[{i}]"), open)?);
        }
        open.pop();
        return Ok(Value::Array(out));
    }
    // numpy arrays and scalars (np.int64 is not an int): their Python equivalent. The
    // list `tolist` makes is new each time, so an object array holding itself is caught
    // by the depth bound, not the address check.
    if obj.hasattr("tolist")? && obj.hasattr("dtype")? {
        container(obj, open)?;
        let value = to_json_within(&obj.call_method0("tolist")?, path, open);
        open.pop();
        return value;
    }
    // pathlib.Path and other os.PathLike.
    if obj.hasattr("__fspath__")? {
        return to_json_within(&obj.call_method0("__fspath__")?, path, open);
    }
    Err(errors::type_error(format!(
        "`{path}`: cannot use a value of type {} in a configuration",
        obj.get_type().name()?
    )))
}

/// JSON as the equivalent Python value (dict, list, str, int, float, bool, None).
pub fn from_json<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_json(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, from_json(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A serialisable Rust value (a config) as a Python dict.
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(value)
        .map_err(|e| errors::error(Kind::Rhi, format!("internal serialisation error: {e}")))?;
    from_json(py, &v)
}

/// Lays `over` onto `base` key by key, recursing into objects (arrays and scalars are
/// replaced whole, and an object replaces a `null` (an unset option)). A key that `base`
/// lacks is laid on when `refusal(its path below the base, value)` is `None`: a key
/// serialised only away from its default (`skip_serializing_if`) is missing from a
/// serialised default, yet its type takes it; a table is laid on empty and merged into, so
/// that its own keys are checked the same way. Otherwise (`Some(reason)`) it raises
/// `TypeError` naming the key and what the table takes: serde's list of its fields
/// (`reason`), or where the struct does not refuse unknown keys, the keys `base` has.
fn merge_with(
    base: &mut Value,
    over: Value,
    path: &str,
    below: &mut Vec<String>,
    refusal: &mut dyn FnMut(&[String], &Value) -> Option<String>,
) -> PyResult<()> {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (key, value) in o {
                let sub = if path.is_empty() {
                    key.clone()
                } else {
                    format!("{path}.{key}")
                };
                below.push(key.clone());
                let mut refused = None;
                if !b.contains_key(&key) {
                    let laid = if value.is_object() {
                        Value::Object(Map::new())
                    } else {
                        value.clone()
                    };
                    match refusal(below, &laid) {
                        None => {
                            b.insert(key.clone(), laid);
                        }
                        Some(reason) => refused = Some(reason),
                    }
                }
                let result = match (b.get_mut(&key), refused) {
                    (Some(slot), _) => merge_with(slot, value, &sub, below, refusal),
                    (None, reason) => {
                        // serde's message lists every key, those the default leaves out too.
                        let takes = match reason.filter(|r| !r.is_empty()) {
                            Some(serde) => serde,
                            None => format!(
                                "known keys{}: {}",
                                if path.is_empty() {
                                    String::new()
                                } else {
                                    format!(" of `{path}`")
                                },
                                b.keys().map(String::as_str).collect::<Vec<_>>().join(", ")
                            ),
                        };
                        Err(errors::type_error(format!(
                            "unknown configuration key `{sub}`; {takes}"
                        )))
                    }
                };
                below.pop();
                result?;
            }
            Ok(())
        }
        (slot, value) => {
            *slot = value;
            Ok(())
        }
    }
}

/// A key no configuration struct has, to ask whether the struct at a path refuses unknown
/// keys.
const PROBE_KEY: &str = "__rhi_unknown_key_probe__";

/// Whether `T`, deserialised from `pristine` with `value` at `at` (a path below it), takes
/// that key: `None` if it does; `Some` if it refuses it as unknown (serde's message), or
/// if the struct there takes any key at all (it would not say a misspelt one is unknown,
/// so a key the serialised default lacks stays refused there, `Some("")`).
fn refusal_of<T: DeserializeOwned>(
    pristine: &Value,
    at: &[String],
    value: &Value,
) -> Option<String> {
    let unknown = |at: &[String], value: Value| -> Option<String> {
        let mut one = pristine.clone();
        let mut slot = &mut one;
        for key in at {
            let Value::Object(map) = slot else {
                return Some(String::new());
            };
            slot = map.entry(key.clone()).or_insert(Value::Object(Map::new()));
        }
        *slot = value;
        match serde_json::from_value::<T>(one) {
            Err(e) if e.to_string().contains("unknown field") => Some(e.to_string()),
            _ => None,
        }
    };
    let mut probe = at.to_vec();
    *probe.last_mut()? = PROBE_KEY.to_owned();
    unknown(&probe, Value::Null)?;
    unknown(at, value.clone())
}

/// Every leaf path of `over` with the value at it (objects are descended into).
fn leaves(over: &Value, path: &str, out: &mut Vec<(String, Value)>) {
    match over {
        Value::Object(o) if !o.is_empty() => {
            for (k, v) in o {
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                leaves(v, &sub, out);
            }
        }
        _ => out.push((path.to_owned(), over.clone())),
    }
}

/// The one-leaf override `{a: {b: value}}` of the path `a.b`.
fn nest(path: &str, value: Value) -> Value {
    path.rsplit('.').fold(value, |acc, key| {
        let mut m = Map::new();
        m.insert(key.to_owned(), acc);
        Value::Object(m)
    })
}

/// The optional dict argument `arg` (None = empty) laid onto `base` ([`optional_dict`],
/// then [`deserialize_over`] with `what` and `root`).
pub fn dict_over<T: Serialize + DeserializeOwned>(
    obj: Option<&Bound<'_, PyAny>>,
    arg: &str,
    base: &T,
    what: &str,
    root: &str,
) -> PyResult<T> {
    deserialize_over(json_of(base)?, optional_dict(obj, arg)?, what, root)
}

/// Deserialises `over` laid onto `base` (a serialised default config) into `T`, so that
/// every default comes from Rust. A key the serialised default leaves out at its default
/// is taken where `T`'s struct refuses unknown keys and takes this one
/// ([`refusal_of`]). A wrong key raises `TypeError`, a wrong value
/// `rhi.ConfigError` naming the key (found by trying the overrides one at a time); `root`
/// prefixes the keys in messages (e.g. `grid`).
pub fn deserialize_over<T: DeserializeOwned>(
    mut base: Value,
    over: Value,
    what: &str,
    root: &str,
) -> PyResult<T> {
    let pristine = base.clone();
    let mut refusal = |at: &[String], value: &Value| refusal_of::<T>(&pristine, at, value);
    merge_with(&mut base, over.clone(), root, &mut Vec::new(), &mut refusal)?;
    match serde_json::from_value::<T>(base) {
        Ok(v) => Ok(v),
        Err(e) => {
            let mut all = Vec::new();
            leaves(&over, "", &mut all);
            for (path, value) in all {
                let mut one = pristine.clone();
                let nested = nest(&path, value.clone());
                merge_with(&mut one, nested, root, &mut Vec::new(), &mut refusal)?;
                if let Err(e1) = serde_json::from_value::<T>(one) {
                    let key = if root.is_empty() {
                        path
                    } else {
                        format!("{root}.{path}")
                    };
                    return Err(errors::error(
                        Kind::Config,
                        format!("{what} `{key}` = {value}: {e1}"),
                    ));
                }
            }
            Err(errors::error(Kind::Config, format!("{what}: {e}")))
        }
    }
}

/// A serde enum value from its name, e.g. `"both"` → `Modality::Both`; a wrong name raises
/// `rhi.ConfigError` listing serde's expected names.
pub fn enum_from_name<T: DeserializeOwned>(name: &str, what: &str) -> PyResult<T> {
    serde_json::from_value(Value::String(name.to_owned()))
        .map_err(|e| errors::error(Kind::Config, format!("`{what}` = {name:?}: {e}")))
}

/// The serde name of an enum value.
pub fn enum_name<T: Serialize>(value: &T) -> String {
    rhi_experiment::serde_name(value)
}

/// A serialisable value as JSON, mapping a (never expected) failure to `rhi.RhiError`.
pub fn json_of<T: Serialize>(value: &T) -> PyResult<Value> {
    serde_json::to_value(value)
        .map_err(|e| errors::error(Kind::Rhi, format!("internal serialisation error: {e}")))
}

/// An optional dict argument (None = empty) as JSON.
pub fn optional_dict(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Value> {
    match obj {
        None => Ok(Value::Object(Map::new())),
        Some(o) if o.is_none() => Ok(Value::Object(Map::new())),
        Some(o) => {
            if !o.is_instance_of::<PyDict>() {
                return Err(errors::type_error(format!(
                    "`{what}` must be a dict, got {}",
                    o.get_type().name()?
                )));
            }
            to_json(o, "")
        }
    }
}

/// Scalars and 1-D arrays broadcast to one length: each column's values (length `len`), and
/// `len` (`None` when every argument was a scalar, so the caller returns scalars).
/// Arrays of different lengths raise `rhi.ShapeError` naming both; values must be finite.
pub fn broadcast(
    columns: &[(&str, &Bound<'_, PyAny>)],
) -> PyResult<(Vec<Vec<f64>>, Option<usize>)> {
    let mut arrays = Vec::with_capacity(columns.len());
    let mut len: Option<(usize, &str)> = None;
    for (name, obj) in columns {
        let a = float_array(obj, name)?;
        match a.shape.as_slice() {
            [] => {}
            [n] => match len {
                None => len = Some((*n, name)),
                Some((m, first)) if m != *n => {
                    return Err(errors::error(
                        Kind::Shape,
                        format!(
                            "`{name}`: expected a scalar or an array of shape ({m},) like `{first}`, got shape ({n},)"
                        ),
                    ));
                }
                Some(_) => {}
            },
            _ => {
                return Err(errors::error(
                    Kind::Shape,
                    format!(
                        "`{name}`: expected a scalar or a 1-D array, got shape {}",
                        shape_str(&a.shape)
                    ),
                ));
            }
        }
        check_finite(name, &a.shape, &a.data)?;
        arrays.push(a);
    }
    let n = len.map_or(1, |(n, _)| n);
    let out = arrays
        .into_iter()
        .map(|a| {
            if a.shape.is_empty() {
                vec![a.data[0]; n]
            } else {
                a.data
            }
        })
        .collect();
    Ok((out, len.map(|(n, _)| n)))
}

/// A float, or a numpy vector when the inputs were arrays ([`broadcast`]'s `len`).
pub fn scalar_or_array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    len: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    match len {
        None => Ok(values
            .first()
            .copied()
            .unwrap_or(f64::NAN)
            .into_pyobject(py)?
            .into_any()),
        Some(_) => Ok(array1(py, &values).into_any()),
    }
}
