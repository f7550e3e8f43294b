//! Atomic output helpers.
//!
//! Every file is first written in full to a temporary sibling (`name.tmp` in the same folder), flushed
//! to disk and then renamed over the final name. A rename within one folder is atomic, so a run that
//! is interrupted or fails never leaves a file under the final name that looks complete but is not:
//! either the old file (if any) is still there, or the new one is, whole. On failure the temporary
//! file is removed.
//!
//! Values are serialised in memory before anything touches the disk, so a serialisation error writes
//! nothing at all.
//!
//! One exception to the naming: PNGs are encoded by a library that picks the format from the file's
//! extension, so `figure.png` is written as `figure.tmp.png` first (then renamed the same way).

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::ReportError;

/// The temporary sibling that [`write_atomic`] writes before renaming: `name` + `.tmp`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// A temporary sibling that keeps the final extension (`figure.png` → `figure.tmp.png`), for
/// writers such as the PNG encoder that choose the format from the extension.
pub(crate) fn tmp_path_keep_ext(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_os_string())
        .unwrap_or_default();
    let mut name = stem;
    name.push(".tmp");
    if let Some(ext) = path.extension() {
        name.push(".");
        name.push(ext);
    }
    path.with_file_name(name)
}

fn io_err(path: &Path, source: std::io::Error) -> ReportError {
    ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn check_file_name(path: &Path) -> Result<(), ReportError> {
    if path.file_name().is_none() {
        return Err(io_err(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
        ));
    }
    Ok(())
}

/// Renames a fully written temporary file over `path` (removing the temporary on failure) and makes
/// the rename durable on a best-effort basis.
pub(crate) fn commit(tmp: &Path, path: &Path) -> Result<(), ReportError> {
    if let Err(e) = fs::rename(tmp, path) {
        let _ = fs::remove_file(tmp);
        return Err(io_err(path, e));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Best effort: persist the directory entry. Not every platform allows opening a folder.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Runs `produce` to create the file at the temporary path `tmp`, then renames it over `path`; on
/// any failure the temporary is removed and `path` is left untouched.
pub(crate) fn write_via_tmp_path<F>(path: &Path, tmp: &Path, produce: F) -> Result<(), ReportError>
where
    F: FnOnce(&Path) -> Result<(), ReportError>,
{
    check_file_name(path)?;
    if let Err(e) = produce(tmp) {
        let _ = fs::remove_file(tmp);
        return Err(e);
    }
    // Make sure the content is on disk before the rename makes it visible.
    let synced = File::open(tmp).and_then(|f| f.sync_all());
    if let Err(e) = synced {
        let _ = fs::remove_file(tmp);
        return Err(io_err(path, e));
    }
    commit(tmp, path)
}

/// Writes a file atomically: `write` streams the content into `name.tmp`, which is then flushed,
/// synced and renamed over `path`.
///
/// If `write` (or any I/O step) fails, the temporary file is removed and `path` keeps its previous
/// content (or stays absent).
pub fn write_atomic<F>(path: &Path, write: F) -> Result<(), ReportError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let tmp = tmp_path(path);
    write_via_tmp_path(path, &tmp, |tmp| {
        let file = File::create(tmp).map_err(|e| io_err(path, e))?;
        let mut out = BufWriter::new(file);
        write(&mut out).map_err(|e| io_err(path, e))?;
        let file = out.into_inner().map_err(|e| io_err(path, e.into_error()))?;
        file.sync_all().map_err(|e| io_err(path, e))
    })
}

/// Writes `bytes` to `path` atomically (see [`write_atomic`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Serialises `value` as pretty-printed JSON (with a trailing newline) and writes it atomically.
///
/// Serialisation happens in memory first: if it fails (e.g. a map with non-string keys), nothing is
/// written. Note that `serde_json` writes non-finite floats as `null`.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), ReportError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    write_bytes(path, &bytes)
}

fn csv_err(path: &Path, source: csv::Error) -> ReportError {
    ReportError::Csv {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes a CSV file atomically: the `header` line, then one record per row.
///
/// A row is anything `csv` can serialise as one record without a header: a tuple, an array, a
/// `Vec` of numbers or strings, or a struct (its field values, in order). Every row must have as
/// many fields as `header`; otherwise an error is returned and nothing is written.
pub fn write_csv<I, R>(path: &Path, header: &[&str], rows: I) -> Result<(), ReportError>
where
    I: IntoIterator<Item = R>,
    R: Serialize,
{
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(header).map_err(|e| csv_err(path, e))?;
    for row in rows {
        w.serialize(row).map_err(|e| csv_err(path, e))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| csv_err(path, csv::Error::from(e.into_error())))?;
    write_bytes(path, &bytes)
}

/// Writes a slice of structs as CSV atomically, the header taken from the field names.
///
/// An empty slice writes an empty file (there is no header to take the names from).
pub fn write_csv_records<T: Serialize>(path: &Path, records: &[T]) -> Result<(), ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in records {
        w.serialize(r).map_err(|e| csv_err(path, e))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| csv_err(path, csv::Error::from(e.into_error())))?;
    write_bytes(path, &bytes)
}

/// Creates the output folder `path` (and its parents) and checks that a file can be written in it.
///
/// The error names the folder, e.g. `cannot use output folder out/x: Permission denied`.
pub fn create_output_dir(path: &Path) -> Result<(), ReportError> {
    let err = |source| ReportError::OutputDir {
        path: path.to_path_buf(),
        source,
    };
    fs::create_dir_all(path).map_err(err)?;
    if !path.is_dir() {
        return Err(err(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            "exists and is not a folder",
        )));
    }
    let probe = path.join(format!(".slipmpc-write-probe-{}", std::process::id()));
    File::create(&probe).map_err(err)?;
    fs::remove_file(&probe).map_err(err)?;
    Ok(())
}
