use super::{fault, IoError};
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
/// Temporary files of this name left by a killed process (`.{name}.tmp-{pid}-{n}` of a process
/// that no longer runs, or older than an hour) are removed first.
///
/// Replacing `path` replaces a symbolic link rather than the file it points to, and the new file
/// has default permissions. A `path` that exists and is not a regular file (a FIFO, a device, a
/// folder) is an error and is left alone.
///
/// # Errors
/// [`IoError::Io`] naming `path` when the directory is not writable, `path` has no file name, or
/// any write, sync or rename fails.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("downlink-doc-atomic-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("out.txt");
/// downlink_core::io::write_atomic(&path, b"first").unwrap();
/// downlink_core::io::write_atomic(&path, b"second").unwrap();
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
    // A FIFO, a device or a folder is never replaced by a regular file.
    if let Ok(m) = fs::symlink_metadata(path) {
        if !(m.is_file() || m.file_type().is_symlink()) {
            let e =
                io::Error::new(io::ErrorKind::InvalidInput, "it exists and is not a regular file");
            return Err(err("will not replace", e));
        }
    }
    remove_stale(&dir, &format!(".{}.tmp-", name.to_string_lossy()), false);
    let (tmp, mut file) = create_temp(&dir, &name.to_string_lossy())
        .map_err(|e| err("cannot create a temporary file next to it", e))?;
    let written = fault::step("the temporary file")
        .and_then(|()| file.write_all(bytes))
        .and_then(|()| file.sync_all())
        .map_err(|e| err("cannot write", e))
        .and_then(|()| {
            drop(file);
            fault::step("the rename")
                .and_then(|()| fs::rename(&tmp, path))
                .map_err(|e| err("cannot replace it with the new version", e))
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

/// Writes a set of files into the folder `dir` so that readers see either the whole old set or
/// the whole new one, whenever the process is stopped: `run` writes plan.csv, plan.json and
/// report.html this way, so a plan is never beside the report of another run.
///
/// The new files are written (and synced) into a fresh staging folder next to `dir`. The other
/// regular files already in `dir` are hard-linked into it, so they survive. Then, on Linux, the
/// staging folder and `dir` are exchanged in one atomic `renameat2(RENAME_EXCHANGE)` (a plain
/// rename when `dir` does not exist yet) and the old folder, now the staging one, is removed.
/// Where that cannot be done (another platform, a file system without the exchange, `dir`
/// holding sub-folders or special files, or other files that cannot be hard-linked) each file is
/// replaced with [`write_atomic`] in turn, which keeps every file whole but not the set.
/// Staging folders left by a killed process (`.{dir}.staging-{pid}-{n}` of a process that no
/// longer runs, or older than an hour) are removed on the next call. A `dir` that is or holds
/// the current directory (`--out .`) is never exchanged, since the process and its shell would
/// be left in a deleted folder: its files are replaced one by one with [`write_atomic`].
///
/// Each step can be made to fail for tests with [`fault::arm`](super::fault::arm).
///
/// # Errors
/// [`IoError::Io`] naming the folder or file that failed, also when `dir` exists and is not a
/// folder (a file, a FIFO, a device); on an error before the exchange `dir` is untouched.
///
/// ```
/// let root = std::env::temp_dir().join(format!("downlink-doc-set-{}", std::process::id()));
/// let out = root.join("out");
/// downlink_core::io::write_set(&out, &[("a.txt", b"1".as_slice()), ("b.txt", b"1")]).unwrap();
/// std::fs::write(out.join("notes.txt"), "mine").unwrap();
/// downlink_core::io::write_set(&out, &[("a.txt", b"2".as_slice()), ("b.txt", b"2")]).unwrap();
/// assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"2");
/// assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine"); // kept
/// assert_eq!(std::fs::read_dir(&root).unwrap().count(), 1); // no staging folder left
/// std::fs::remove_dir_all(&root).unwrap();
/// ```
pub fn write_set(dir: &Path, files: &[(&str, &[u8])]) -> Result<(), IoError> {
    let shown = dir.display().to_string();
    let err = |action, source| IoError::io(shown.clone(), action, source);
    // A file, a FIFO or a device is never taken for the output folder (nor moved aside).
    if let Ok(m) = fs::metadata(dir) {
        if !m.is_dir() {
            let e = io::Error::new(io::ErrorKind::InvalidInput, "it exists and is not a folder");
            return Err(err("will not write into", e));
        }
        // A folder made read-only is left as it is (replacing it would bypass the protection,
        // and its old set could not be removed afterwards).
        if m.permissions().readonly() {
            let e = io::Error::new(io::ErrorKind::PermissionDenied, "the folder is read-only");
            return Err(err("will not write into", e));
        }
    }
    if holds_current_dir(dir) {
        return files.iter().try_for_each(|(f, bytes)| write_atomic(&dir.join(f), bytes));
    }
    let (parent, name) = parent_and_name(dir).map_err(|e| err("cannot write into", e))?;
    fs::create_dir_all(&parent).map_err(|e| err("cannot create the folder above", e))?;
    // One writer at a time in this folder (the lock goes with its process).
    let _lock = lock_output(&parent).map_err(|e| err("cannot lock the folder above", e))?;
    remove_stale(&parent, &format!(".{name}.staging-"), true);
    let staging = staging_dir(&parent, &name)
        .map_err(|e| err("cannot create a staging folder next to", e))?;
    let staged = stage(&staging, dir, files);
    let swapped =
        staged.and_then(|linked_all| if linked_all { exchange(&staging, dir) } else { Ok(false) });
    match swapped {
        Ok(true) => {
            sync_dir(&parent);
            if fault::step("the removal of the old set").is_ok() {
                let _ = fs::remove_dir_all(&staging); // the old set
            }
            Ok(())
        }
        Ok(false) => {
            let _ = fs::remove_dir_all(&staging);
            fs::create_dir_all(dir).map_err(|e| err("cannot create", e))?;
            files.iter().try_for_each(|(f, bytes)| write_atomic(&dir.join(f), bytes))
        }
        Err(e) => {
            let _ = fs::remove_dir_all(&staging);
            Err(err("cannot write the new files of", e))
        }
    }
}

/// A fresh, empty staging folder `.{name}.staging-{pid}-{n}` next to the folder `dir`, for a
/// tree of outputs that [`commit_folder`] then puts in the place of `dir` as a whole. Staging
/// folders of `dir` left by killed processes are removed first (as [`write_set`] does).
///
/// # Errors
/// [`IoError::Io`] naming `dir` when its parent cannot be created or written.
pub fn stage_folder(dir: &Path) -> Result<PathBuf, IoError> {
    let shown = dir.display().to_string();
    let err = |action, source| IoError::io(shown.clone(), action, source);
    let (parent, name) = parent_and_name(dir).map_err(|e| err("cannot write into", e))?;
    fs::create_dir_all(&parent).map_err(|e| err("cannot create the folder above", e))?;
    remove_stale(&parent, &format!(".{name}.staging-"), true);
    staging_dir(&parent, &name).map_err(|e| err("cannot create a staging folder next to", e))
}

/// Puts the folder `staging` (from [`stage_folder`]) in the place of `dir`, so that readers see
/// the whole old tree or the whole new one: one `renameat2(RENAME_EXCHANGE)` on Linux (a plain
/// rename when `dir` does not exist), else `dir` is renamed aside and `staging` into its place
/// (a moment without `dir`, never a mix). The old tree is then removed. Nothing of the old
/// tree is carried over, so `dir` must be absent, empty, or hold the regular file `marker`
/// (the index an earlier commit wrote): any other folder is refused untouched, so that a
/// wrongly given folder is never replaced.
///
/// # Errors
/// [`IoError::Io`] naming `dir` when it is not a folder, holds other things and no `marker`,
/// is read-only, or a rename fails; `staging` is then removed and `dir` is untouched.
pub fn commit_folder(staging: &Path, dir: &Path, marker: &str) -> Result<(), IoError> {
    let shown = dir.display().to_string();
    let err = |action, source| IoError::io(shown.clone(), action, source);
    let done =
        check_replaceable(dir, marker).map_err(|e| err("will not replace", e)).and_then(|()| {
            let (parent, name) = parent_and_name(dir).map_err(|e| err("cannot write into", e))?;
            let _lock = lock_output(&parent).map_err(|e| err("cannot lock the folder above", e))?;
            sync_dir(staging);
            let swapped = exchange(staging, dir).map_err(|e| err("cannot replace", e))?;
            if !swapped {
                let aside = staging_dir(&parent, &name)
                    .and_then(|a| fs::remove_dir(&a).map(|()| a))
                    .map_err(|e| err("cannot move aside", e))?;
                fs::rename(dir, &aside).map_err(|e| err("cannot move aside", e))?;
                if let Err(e) = fs::rename(staging, dir) {
                    let _ = fs::rename(&aside, dir);
                    return Err(err("cannot replace", e));
                }
                let _ = fs::remove_dir_all(&aside); // the old tree
            }
            sync_dir(&parent);
            Ok(())
        });
    // After an exchange `staging` holds the old tree; after a failure, the new one.
    let _ = fs::remove_dir_all(staging);
    done
}

/// Refuses a `dir` that exists and is not a folder, is read-only, or holds something and no
/// regular file `marker`.
fn check_replaceable(dir: &Path, marker: &str) -> io::Result<()> {
    let Ok(m) = fs::symlink_metadata(dir) else { return Ok(()) };
    if !m.is_dir() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "it exists and is not a folder"));
    }
    if m.permissions().readonly() {
        return Err(io::Error::new(io::ErrorKind::PermissionDenied, "the folder is read-only"));
    }
    if holds_current_dir(dir) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "it holds the current directory; write elsewhere",
        ));
    }
    if fs::symlink_metadata(dir.join(marker)).is_ok_and(|m| m.is_file()) {
        return Ok(());
    }
    if fs::read_dir(dir)?.next().is_some() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is not empty and has no {marker} of an earlier write; give a new or empty folder"),
        ));
    }
    Ok(())
}

/// The folder above `dir` (`.` for a bare name) and `dir`'s own name.
fn parent_and_name(dir: &Path) -> io::Result<(PathBuf, String)> {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "no folder name"))?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, name))
}

/// The advisory lock on the folder that holds an output set, held until dropped.
#[derive(Debug)]
pub struct OutputLock {
    _dir: Option<File>,
}

/// Waits for and takes the advisory lock (`flock`) on `parent`, the folder that holds an output
/// set: writers of sets in one folder take turns, so two `run`s into the same folder at once
/// leave one whole set or the other, never a mix. The lock goes with its process, so a killed
/// writer never leaves it held; nothing is written to take it. Elsewhere than on Linux it is a
/// no-op.
///
/// # Errors
/// The error of opening the folder or of `flock`.
pub fn lock_output(parent: &Path) -> io::Result<OutputLock> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::io::AsRawFd;
        let dir = File::open(parent)?;
        loop {
            // SAFETY: `dir` is an open descriptor for the whole call; flock has no other inputs.
            let r = unsafe { libc::flock(dir.as_raw_fd(), libc::LOCK_EX) };
            if r == 0 {
                return Ok(OutputLock { _dir: Some(dir) });
            }
            let e = io::Error::last_os_error();
            if e.kind() != io::ErrorKind::Interrupted {
                return Err(e);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = parent;
        Ok(OutputLock { _dir: None })
    }
}

/// Writes the new files into `staging` and hard-links the other regular files of `dir`;
/// `Ok(false)` when `dir` holds something that cannot be carried over that way.
fn stage(staging: &Path, dir: &Path, files: &[(&str, &[u8])]) -> io::Result<bool> {
    for (f, bytes) in files {
        fault::step(f)?;
        let mut file = OpenOptions::new().write(true).create_new(true).open(staging.join(f))?;
        file.write_all(bytes)?;
        file.sync_all()?;
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return Ok(true); // no folder yet: nothing to carry over
    };
    for entry in entries {
        let entry = entry?;
        let fname = entry.file_name();
        let stale_temp = fname.to_str().is_some_and(|f| f.starts_with('.') && f.contains(".tmp-"));
        if stale_temp || files.iter().any(|(f, _)| fname == std::ffi::OsStr::new(f)) {
            continue; // replaced, or a temporary file of a killed write: not carried over
        }
        if !entry.file_type()?.is_file() {
            return Ok(false);
        }
        fault::step("a hard link")?;
        if fs::hard_link(entry.path(), staging.join(&fname)).is_err() {
            return Ok(false);
        }
    }
    sync_dir(staging);
    Ok(true)
}

/// Atomically puts `staging` in the place of `dir` (swapping them when `dir` exists);
/// `Ok(false)` when the platform or file system cannot.
fn exchange(staging: &Path, dir: &Path) -> io::Result<bool> {
    fault::step("the exchange")?;
    if fs::symlink_metadata(dir).is_err() {
        fs::rename(staging, dir)?;
        return Ok(true);
    }
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_bytes());
        let (a, b) = (c(staging)?, c(dir)?);
        const RENAME_EXCHANGE: libc::c_uint = 2;
        // SAFETY: both paths are valid NUL-terminated strings that outlive the call.
        let r = unsafe {
            libc::syscall(
                libc::SYS_renameat2,
                libc::AT_FDCWD,
                a.as_ptr(),
                libc::AT_FDCWD,
                b.as_ptr(),
                RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            return Ok(true);
        }
        Ok(false)
    }
    #[cfg(not(target_os = "linux"))]
    Ok(false)
}

/// A fresh `.{name}.staging-{pid}-{n}` folder in `parent`.
fn staging_dir(parent: &Path, name: &str) -> io::Result<PathBuf> {
    let pid = std::process::id();
    for _ in 0..1000 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let p = parent.join(format!(".{name}.staging-{pid}-{n}"));
        match fs::create_dir(&p) {
            Ok(()) => return Ok(p),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other("could not create a staging folder"))
}

/// Age after which a temporary file or staging folder is stale whatever its process id (a
/// killed process's id may have been given to another process since).
const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(3600);

/// Removes the entries of `dir` named `{prefix}{pid}-{n}` that a killed process left: those of
/// a process that no longer runs (Linux: no `/proc/PID`) or older than [`STALE_AFTER`]. Folders
/// when `folders`, else files; failures are ignored (the next call tries again).
fn remove_stale(dir: &Path, prefix: &str, folders: bool) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let fname = entry.file_name();
        let Some(rest) = fname.to_str().and_then(|f| f.strip_prefix(prefix)) else { continue };
        let Ok(meta) = entry.metadata() else { continue };
        if meta.is_dir() != folders {
            continue;
        }
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        let dead = cfg!(target_os = "linux")
            && pid.is_some_and(|p| {
                p != std::process::id() && !Path::new(&format!("/proc/{p}")).exists()
            });
        let old =
            meta.modified().ok().and_then(|m| m.elapsed().ok()).is_some_and(|a| a > STALE_AFTER);
        if dead || old {
            let _ = if folders {
                fs::remove_dir_all(entry.path())
            } else {
                fs::remove_file(entry.path())
            };
        }
    }
}

/// Whether `dir` is the current directory or holds it.
fn holds_current_dir(dir: &Path) -> bool {
    let (Ok(cwd), Ok(d)) = (std::env::current_dir(), fs::canonicalize(dir)) else {
        return false;
    };
    cwd.starts_with(d)
}
