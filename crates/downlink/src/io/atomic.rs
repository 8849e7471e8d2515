use super::IoError;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes the temporary files of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically: readers see either the old file or the complete new one,
/// never a half-written output.
///
/// The bytes go to a new temporary file `.{name}.tmp-{pid}-{counter}` in the same directory
/// (so that the final rename does not cross file systems), which is flushed to disk (`fsync`)
/// and then renamed over `path`. On any error the temporary file is removed and the target is
/// left untouched. On Unix the directory is also synced after the rename (best effort), so the
/// rename itself survives a crash.
///
/// Replacing `path` replaces a symbolic link rather than the file it points to, and the new file
/// has default permissions.
///
/// # Errors
/// [`IoError::Io`] naming `path` when the directory is not writable, `path` has no file name, or
/// any write, sync or rename fails.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("downlink-doc-atomic-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("out.txt");
/// downlink::io::write_atomic(&path, b"first").unwrap();
/// downlink::io::write_atomic(&path, b"second").unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"second");
/// // Only the target is left in the directory.
/// assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let err = |action, source| IoError::io(path.display().to_string(), action, source);
    let name = path.file_name().ok_or_else(|| {
        let e = io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name");
        err("cannot write", e)
    })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (tmp, mut file) = create_temp(&dir, &name.to_string_lossy())
        .map_err(|e| err("cannot create a temporary file next to it", e))?;
    let written = file
        .write_all(bytes)
        .and_then(|()| file.sync_all())
        .map_err(|e| err("cannot write", e))
        .and_then(|()| {
            drop(file);
            fs::rename(&tmp, path).map_err(|e| err("cannot replace it with the new version", e))
        });
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    sync_dir(&dir);
    Ok(())
}

/// Creates a fresh temporary file next to the target (never reusing an existing one).
fn create_temp(dir: &Path, name: &str) -> io::Result<(PathBuf, File)> {
    let pid = std::process::id();
    let mut last = None;
    for _ in 0..1000 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.tmp-{pid}-{n}"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            // A stale file left by an earlier process with the same pid: try the next name.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("could not create a temporary file")))
}

/// Makes the rename durable where the platform allows it; failures are ignored because the
/// data itself is already on disk.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}
