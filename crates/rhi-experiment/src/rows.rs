//! What every table row shares. A row is a serde struct, its columns what serde writes of it
//! (derived, never listed by hand): [`cells`] reads them (flattened parameters inline, a
//! vector as one column per component), [`same_row`] compares two rows cell by cell with a
//! NaN equal to a NaN, and the CSV writer (`crate::output`) writes them. The Python
//! bindings build their columns from the same cells.

use serde::Deserialize;
use serde::ser::{self, Impossible, Serialize};

/// `a == b`, or both NaN.
pub(crate) fn same_f64(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

/// NaN: a column's default when a journal's row lacks it.
pub(crate) fn nan() -> f64 {
    f64::NAN
}

/// JSON writes a NaN as `null`; read it back as NaN (a journal's row of a trial without a
/// felt touch).
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The largest |aᵢ − bᵢ|.
pub(crate) fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// One value of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// An absent value (`None`).
    Null,
    /// A boolean.
    Bool(bool),
    /// A signed integer.
    I64(i64),
    /// An unsigned integer.
    U64(u64),
    /// A number.
    F64(f64),
    /// A string (an enum's serde name).
    Str(String),
}

impl Cell {
    /// Equal, a NaN equal to a NaN.
    #[must_use]
    pub fn same(&self, other: &Cell) -> bool {
        match (self, other) {
            (Cell::F64(a), Cell::F64(b)) => same_f64(*a, *b),
            (a, b) => a == b,
        }
    }
}

impl Serialize for Cell {
    fn serialize<S: ser::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Cell::Null => s.serialize_none(),
            Cell::Bool(v) => s.serialize_bool(*v),
            Cell::I64(v) => s.serialize_i64(*v),
            Cell::U64(v) => s.serialize_u64(*v),
            Cell::F64(v) => s.serialize_f64(*v),
            Cell::Str(v) => s.serialize_str(v),
        }
    }
}

/// A row that serde cannot lay out as cells (a map key that is not a string, a nested
/// table).
#[derive(Debug, thiserror::Error)]
#[error("a table row: {0}")]
pub struct CellError(String);

impl ser::Error for CellError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        Self(msg.to_string())
    }
}

/// The columns of `row`, in serde's order, each with its value: a struct's fields (a
/// flattened struct's inline), an enum by its serde name, `None` as [`Cell::Null`], a
/// sequence or tuple as `name_0`, `name_1`, …
///
/// # Errors
/// [`CellError`] for what has no cells (a map key that is not a string).
pub fn cells<T: Serialize + ?Sized>(row: &T) -> Result<Vec<(String, Cell)>, CellError> {
    let mut out = Vec::new();
    row.serialize(CellSerializer {
        out: &mut out,
        name: String::new(),
    })?;
    Ok(out)
}

/// The column names of `row` ([`cells`]).
///
/// # Errors
/// As [`cells`].
pub fn column_names<T: Serialize + ?Sized>(row: &T) -> Result<Vec<String>, CellError> {
    Ok(cells(row)?.into_iter().map(|(name, _)| name).collect())
}

/// Whether two rows have the same columns with the same values, a NaN equal to a NaN: the
/// equality of every table row (two runs of the same trial compare equal although a value
/// that does not exist is NaN).
#[must_use]
pub fn same_row<T: Serialize + ?Sized>(a: &T, b: &T) -> bool {
    match (cells(a), cells(b)) {
        (Ok(a), Ok(b)) => {
            a.len() == b.len()
                && a.iter()
                    .zip(&b)
                    .all(|((na, va), (nb, vb))| na == nb && va.same(vb))
        }
        _ => false,
    }
}

struct CellSerializer<'a> {
    out: &'a mut Vec<(String, Cell)>,
    name: String,
}

impl CellSerializer<'_> {
    fn push(self, cell: Cell) -> Result<(), CellError> {
        self.out.push((self.name, cell));
        Ok(())
    }

    fn child(&mut self, key: &str) -> CellSerializer<'_> {
        let name = if self.name.is_empty() {
            key.to_owned()
        } else {
            format!("{}_{key}", self.name)
        };
        CellSerializer {
            out: self.out,
            name,
        }
    }
}

/// A struct, map, sequence or tuple being laid out as cells.
struct Compound<'a> {
    out: &'a mut Vec<(String, Cell)>,
    name: String,
    index: usize,
    key: Option<String>,
}

impl Compound<'_> {
    fn field<T: Serialize + ?Sized>(&mut self, key: &str, value: &T) -> Result<(), CellError> {
        let mut parent = CellSerializer {
            out: self.out,
            name: self.name.clone(),
        };
        value.serialize(parent.child(key))
    }

    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        let key = self.index.to_string();
        self.index += 1;
        self.field(&key, value)
    }
}

impl<'a> ser::Serializer for CellSerializer<'a> {
    type Ok = ();
    type Error = CellError;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Impossible<(), CellError>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Impossible<(), CellError>;

    fn serialize_bool(self, v: bool) -> Result<(), CellError> {
        self.push(Cell::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<(), CellError> {
        self.push(Cell::I64(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<(), CellError> {
        self.push(Cell::I64(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<(), CellError> {
        self.push(Cell::I64(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<(), CellError> {
        self.push(Cell::I64(v))
    }
    fn serialize_u8(self, v: u8) -> Result<(), CellError> {
        self.push(Cell::U64(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<(), CellError> {
        self.push(Cell::U64(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<(), CellError> {
        self.push(Cell::U64(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<(), CellError> {
        self.push(Cell::U64(v))
    }
    fn serialize_f32(self, v: f32) -> Result<(), CellError> {
        self.push(Cell::F64(v.into()))
    }
    fn serialize_f64(self, v: f64) -> Result<(), CellError> {
        self.push(Cell::F64(v))
    }
    fn serialize_char(self, v: char) -> Result<(), CellError> {
        self.push(Cell::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<(), CellError> {
        self.push(Cell::Str(v.to_owned()))
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), CellError> {
        self.push(Cell::Str(String::from_utf8_lossy(v).into_owned()))
    }
    fn serialize_none(self) -> Result<(), CellError> {
        self.push(Cell::Null)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), CellError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), CellError> {
        self.push(Cell::Null)
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), CellError> {
        self.push(Cell::Null)
    }
    fn serialize_unit_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
    ) -> Result<(), CellError> {
        self.push(Cell::Str(variant.to_owned()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<(), CellError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), CellError> {
        let mut this = self;
        value.serialize(this.child(variant))
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<Compound<'a>, CellError> {
        Ok(Compound {
            out: self.out,
            name: self.name,
            index: 0,
            key: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Compound<'a>, CellError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(
        self,
        _name: &'static str,
        len: usize,
    ) -> Result<Compound<'a>, CellError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        _index: u32,
        variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeTupleVariant, CellError> {
        Err(CellError(format!(
            "{name}::{variant}: a tuple variant has no cells"
        )))
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Compound<'a>, CellError> {
        self.serialize_seq(None)
    }
    fn serialize_struct(self, _name: &'static str, len: usize) -> Result<Compound<'a>, CellError> {
        self.serialize_seq(Some(len))
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        _index: u32,
        variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeStructVariant, CellError> {
        Err(CellError(format!(
            "{name}::{variant}: a struct variant has no cells"
        )))
    }
}

impl ser::SerializeSeq for Compound<'_> {
    type Ok = ();
    type Error = CellError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        self.element(value)
    }
    fn end(self) -> Result<(), CellError> {
        Ok(())
    }
}

impl ser::SerializeTuple for Compound<'_> {
    type Ok = ();
    type Error = CellError;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        self.element(value)
    }
    fn end(self) -> Result<(), CellError> {
        Ok(())
    }
}

impl ser::SerializeTupleStruct for Compound<'_> {
    type Ok = ();
    type Error = CellError;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        self.element(value)
    }
    fn end(self) -> Result<(), CellError> {
        Ok(())
    }
}

impl ser::SerializeStruct for Compound<'_> {
    type Ok = ();
    type Error = CellError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), CellError> {
        self.field(key, value)
    }
    fn end(self) -> Result<(), CellError> {
        Ok(())
    }
}

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = CellError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), CellError> {
        let mut keys = Vec::new();
        key.serialize(CellSerializer {
            out: &mut keys,
            name: String::new(),
        })?;
        match keys.as_slice() {
            [(_, Cell::Str(k))] => {
                self.key = Some(k.clone());
                Ok(())
            }
            _ => Err(CellError("a map key that is not a string".to_owned())),
        }
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        let key = self
            .key
            .take()
            .ok_or_else(|| CellError("a map value without its key".to_owned()))?;
        self.field(&key, value)
    }
    fn end(self) -> Result<(), CellError> {
        Ok(())
    }
}
