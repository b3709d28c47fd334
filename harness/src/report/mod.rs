//! Reports: CSV histories, SVG plots and a text summary, written atomically.

pub mod csv;
pub mod heatmap;
pub mod plot;
pub mod summary;

use crate::error::HarnessError;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Creates `dir` (and its parents) if missing and checks it is a directory.
pub fn ensure_dir(dir: &Path) -> Result<(), HarnessError> {
    let fail = |reason: String| HarnessError::OutputDir {
        path: dir.to_path_buf(),
        reason,
    };
    fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    if !dir.is_dir() {
        return Err(fail("exists but is not a directory".to_string()));
    }
    Ok(())
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_string());
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes `bytes` to `path` atomically: to a temporary file in the same directory, flushed to
/// disk, then renamed over `path`. A reader never sees a half-written file; on failure the
/// temporary file is removed and `path` is left as it was. The parent directory is created if
/// missing.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), HarnessError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        ensure_dir(parent)?;
    }
    let tmp = temp_path(path);
    let fail = |what: &str, e: std::io::Error| HarnessError::Write {
        path: path.to_path_buf(),
        reason: format!("{what}: {e}"),
    };
    let result = (|| {
        let mut f = fs::File::create(&tmp).map_err(|e| fail("creating temporary file", e))?;
        f.write_all(bytes).map_err(|e| fail("writing", e))?;
        f.sync_all().map_err(|e| fail("flushing", e))?;
        drop(f);
        fs::rename(&tmp, path).map_err(|e| fail("renaming temporary file", e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}
