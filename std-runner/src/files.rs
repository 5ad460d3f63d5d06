//! Files that are never left half-written: write to a temporary file beside the target, then
//! rename (atomic on POSIX file systems).

use std::io::Write;
use std::path::Path;

/// The hidden file beside `path` that a write goes through first (`kind`: tmp or probe).
fn beside(path: &Path, kind: &str) -> std::io::Result<std::path::PathBuf> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("path has no file name"))?;
    Ok(dir.join(format!(
        ".{}.{kind}{}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = beside(path, "tmp")?;
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Make `dir` (and its parents) a folder, with a message that says what is in the way.
///
/// # Errors
///
/// The path and why it cannot be a folder (a file of that name, no permission).
pub fn make_dir(dir: &Path) -> Result<(), String> {
    if dir.exists() && !dir.is_dir() {
        return Err(format!("{}: is a file, not a folder", dir.display()));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("{}: cannot make the folder: {e}", dir.display()))
}

/// Check before a long run that [`write_atomic`] will be able to write `path` when it ends:
/// its folder exists and takes a file, and `path` is not a folder.
///
/// # Errors
///
/// The path and what is wrong with it.
pub fn check_writable(path: &Path) -> Result<(), String> {
    if path.is_dir() {
        return Err(format!("{}: is a folder, not a file", path.display()));
    }
    let probe = beside(path, "probe").map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::File::create(&probe).map_err(|e| {
        let dir = probe.parent().unwrap_or(Path::new("."));
        format!(
            "{}: cannot write into {}: {e}",
            path.display(),
            dir.display()
        )
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}
