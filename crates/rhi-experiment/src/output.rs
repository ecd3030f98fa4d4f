//! Writing tables: CSV with a header (enums by serde name) and JSON arrays of objects,
//! each file written atomically ([`rhi_view::files::write_atomic`]: a temporary in the same
//! folder, flushed and renamed into place), so a reader never sees half a table.

use crate::ExperimentError;
use rhi_view::files::write_atomic;
use serde::Serialize;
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
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let mut header: Option<Vec<String>> = None;
    for (i, r) in rows.iter().enumerate() {
        let cells = crate::rows::cells(r).map_err(|e| io_error(path, std::io::Error::other(e)))?;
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
    let text = serde_json::to_string_pretty(rows).map_err(|e| io_error(path, e.into()))?;
    Ok((text + "\n").into_bytes())
}

/// Writes rows as CSV with a header, atomically.
///
/// # Errors
/// [`ExperimentError::Io`] naming the file.
pub fn write_csv<T: Serialize>(rows: &[T], path: &Path) -> Result<(), ExperimentError> {
    Ok(write_atomic(path, &csv_bytes(rows, path)?)?)
}

/// Writes rows as a JSON array of objects, atomically.
///
/// # Errors
/// [`ExperimentError::Io`] naming the file.
pub fn write_json<T: Serialize>(rows: &[T], path: &Path) -> Result<(), ExperimentError> {
    Ok(write_atomic(path, &json_bytes(rows, path)?)?)
}
