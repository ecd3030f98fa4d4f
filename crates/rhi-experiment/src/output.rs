//! Writing tables: CSV with a header (enums by serde name) and JSON arrays of objects.

use rhi_sim::SimError;
use serde::Serialize;
use std::path::Path;

/// Writes rows as CSV with a header (the columns of [`TrialRow`], enums by serde name).
///
/// # Errors
/// [`SimError::Io`] naming the file.
pub fn write_csv<T: Serialize>(rows: &[T], path: &Path) -> Result<(), SimError> {
    let io = |e: std::io::Error| SimError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut w = csv::Writer::from_path(path).map_err(|e| io(e.into()))?;
    for r in rows {
        w.serialize(r).map_err(|e| io(e.into()))?;
    }
    w.flush().map_err(io)
}

/// Writes rows as a JSON array of objects.
///
/// # Errors
/// [`SimError::Io`] naming the file.
pub fn write_json<T: Serialize>(rows: &[T], path: &Path) -> Result<(), SimError> {
    let text = serde_json::to_string_pretty(rows).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    std::fs::write(path, text + "\n").map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}
