//! Writing tables: CSV with a header (enums by serde name) and JSON arrays of objects,
//! each file written atomically ([`rhi_view::files::AtomicFile`]: streamed into a temporary in
//! the same folder, flushed and renamed into place), so a reader never sees half a table.

use crate::ExperimentError;
use rhi_view::files::AtomicFile;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

fn io_error(path: &Path, source: std::io::Error) -> ExperimentError {
    ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The bytes of `rows` as CSV with a header: the columns of the row type as serde writes
/// them ([`crate::rows::cells`]: enums by serde name, flattened parameters inline, a
/// `None` empty), the values formatted by the `csv` crate; no rows, no bytes. `path` only
/// names the file in errors.
///
/// # Errors
/// [`ExperimentError::Io`] naming `path` if a row cannot be laid out as cells or has
/// other columns than the first.
pub fn csv_bytes<T: Serialize>(rows: &[T], path: &Path) -> Result<Vec<u8>, ExperimentError> {
    csv_into(rows.iter().map(Ok), Vec::new(), path)
}

/// [`csv_bytes`] of the rows `rows` makes, written into `out` as they come (a table is
/// never held whole in memory), returning `out`; the first `Err` of `rows` stops it.
fn csv_into<T: Serialize, W: Write>(
    rows: impl Iterator<Item = Result<T, ExperimentError>>,
    out: W,
    path: &Path,
) -> Result<W, ExperimentError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(out);
    let mut header: Option<Vec<String>> = None;
    for (i, r) in rows.enumerate() {
        let cells =
            crate::rows::cells(&r?).map_err(|e| io_error(path, std::io::Error::other(e)))?;
        let (names, values): (Vec<String>, Vec<crate::rows::Cell>) = cells.into_iter().unzip();
        match &header {
            None => {
                w.write_record(&names)
                    .map_err(|e| io_error(path, e.into()))?;
                header = Some(names);
            }
            Some(h) if *h != names => {
                return Err(io_error(
                    path,
                    std::io::Error::other(format!(
                        "row {i} has the columns {names:?}, the first row {h:?}"
                    )),
                ));
            }
            Some(_) => {}
        }
        w.serialize(&values).map_err(|e| io_error(path, e.into()))?;
    }
    w.into_inner()
        .map_err(|e| io_error(path, std::io::Error::other(e.to_string())))
}

/// The bytes of `rows` as a pretty JSON array of objects, ending in a newline.
///
/// # Errors
/// [`ExperimentError::Io`] naming `path` if a row cannot be serialised.
pub fn json_bytes<T: Serialize>(rows: &[T], path: &Path) -> Result<Vec<u8>, ExperimentError> {
    json_into(rows.iter().map(Ok), Vec::new(), path)
}

/// Writes `rows` as CSV with a header ([`csv_bytes`]) to `path` atomically, streamed into
/// the temporary (a large table is not held in memory twice).
///
/// # Errors
/// [`ExperimentError::Io`] naming the file.
pub fn write_csv<T: Serialize>(rows: &[T], path: &Path) -> Result<(), ExperimentError> {
    write_csv_each(rows.iter().map(Ok), path)
}

/// [`write_csv`] of rows made one at a time (read back from a journal, say): each goes
/// into the file as it comes, and the first `Err` leaves the file as it was.
///
/// # Errors
/// The first `Err` of `rows`; [`ExperimentError::Io`] naming the file.
pub fn write_csv_each<T: Serialize>(
    rows: impl Iterator<Item = Result<T, ExperimentError>>,
    path: &Path,
) -> Result<(), ExperimentError> {
    let file = csv_into(rows, AtomicFile::create(path)?, path)?;
    file.commit()?;
    Ok(())
}

/// Writes `rows` as a JSON array of objects ([`json_bytes`]) to `path` atomically,
/// streamed into the temporary.
///
/// # Errors
/// [`ExperimentError::Io`] naming the file.
pub fn write_json<T: Serialize>(rows: &[T], path: &Path) -> Result<(), ExperimentError> {
    write_json_each(rows.iter().map(Ok), path)
}

/// [`write_json`] of rows made one at a time, each going into the file as it comes; the
/// first `Err` of `rows` leaves the file as it was.
///
/// # Errors
/// The first `Err` of `rows`; [`ExperimentError::Io`] naming the file.
pub fn write_json_each<T: Serialize>(
    rows: impl Iterator<Item = Result<T, ExperimentError>>,
    path: &Path,
) -> Result<(), ExperimentError> {
    let file = json_into(rows, AtomicFile::create(path)?, path)?;
    file.commit()?;
    Ok(())
}

/// [`json_bytes`] of the rows `rows` makes, written into `out` as they come (serde_json's
/// pretty array, ending in a newline), returning `out`; the first `Err` of `rows` stops
/// it.
fn json_into<T: Serialize, W: Write>(
    rows: impl Iterator<Item = Result<T, ExperimentError>>,
    mut out: W,
    path: &Path,
) -> Result<W, ExperimentError> {
    let seq = Each {
        rows: std::cell::RefCell::new(Some(rows)),
        failed: std::cell::RefCell::new(None),
    };
    let written = serde_json::to_writer_pretty(&mut out, &seq);
    if let Some(e) = seq.failed.into_inner() {
        return Err(e);
    }
    written.map_err(|e| io_error(path, e.into()))?;
    out.write_all(b"\n").map_err(|e| io_error(path, e))?;
    Ok(out)
}

/// A sequence serialised from an iterator of rows; the first `Err` of the iterator is kept
/// in `failed` and ends the serialisation.
struct Each<I> {
    rows: std::cell::RefCell<Option<I>>,
    failed: std::cell::RefCell<Option<ExperimentError>>,
}

impl<T: Serialize, I: Iterator<Item = Result<T, ExperimentError>>> Serialize for Each<I> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error, SerializeSeq};
        let Some(rows) = self.rows.borrow_mut().take() else {
            return Err(S::Error::custom("the rows were serialised already"));
        };
        let mut seq = s.serialize_seq(None)?;
        for row in rows {
            match row {
                Ok(row) => seq.serialize_element(&row)?,
                Err(e) => {
                    let message = e.to_string();
                    *self.failed.borrow_mut() = Some(e);
                    return Err(S::Error::custom(message));
                }
            }
        }
        seq.end()
    }
}
