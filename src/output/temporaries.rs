//! The temporary files of atomic writes, and what becomes of them when a run is cut
//! short.
//!
//! Every output is first written to a hidden temporary, `.tracer-<pid>-XXXXXX.tmp`, in
//! the directory of the file it will replace, then renamed over it
//! ([`write_atomic`](super::write_atomic)). While it is being written:
//!
//! - its path is in a registry, so that on SIGINT or SIGTERM the program removes every
//!   temporary it has open and exits with 130 or 143 ([`install_signal_handlers`]);
//! - its writer holds an exclusive lock on it (`flock`), which the kernel releases
//!   when the process ends in any way, SIGKILL included.
//!
//! A later run into the same directory removes the temporaries that no living process
//! holds ([`remove_stale`]), so a killed run leaves nothing behind for long.
#![allow(unsafe_code)] // three libc calls, each with its SAFETY comment

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, SystemTime};

use tempfile::NamedTempFile;

/// Every name this program gives a temporary starts with this…
pub const PREFIX: &str = ".tracer-";
/// …and ends with this.
pub const SUFFIX: &str = ".tmp";

/// A temporary whose writer is alive by its PID but whose lock is free is removed only
/// once it is this old. The lock is free in two cases: for the microseconds between
/// creating the file and locking it (the file is then brand new), and when the PID has
/// been reused by another process after the writer died (the file is then as old as
/// the death). A minute separates the two by seven orders of magnitude.
const UNLOCKED_GRACE: Duration = Duration::from_secs(60);

/// The temporaries this process has open, by path.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Create a temporary in `dir`, locked and registered; [`forget`] it once it has been
/// renamed or deleted.
pub(super) fn create(dir: &Path) -> io::Result<NamedTempFile> {
    let mut builder = tempfile::Builder::new();
    let prefix = format!("{PREFIX}{}-", std::process::id());
    builder.prefix(&prefix).suffix(SUFFIX);
    // Temporary files are created private (0600); outputs are ordinary files.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    // Created and registered under the registry's lock: a signal handled meanwhile
    // waits for the registration, so no temporary can escape the cleanup.
    let mut live = LIVE.lock().unwrap_or_else(PoisonError::into_inner);
    let tmp = builder.tempfile_in(dir)?;
    // Blocking: a later run's `remove_stale` may hold the lock of this brand-new file for
    // the microseconds it takes to see that its writer (this process) is alive. A file
    // system without locks (some network mounts) still gets atomic writes; only the
    // stale-file detection falls back to the PID and the age.
    let _ = tmp.as_file().lock();
    live.push(tmp.path().to_path_buf());
    Ok(tmp)
}

/// The scratch directories this process has open ([`scratch_dir`]).
static LIVE_DIRS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A private directory under the system's temporary directory, removed with everything
/// in it when dropped — and, like the temporaries, on SIGINT and SIGTERM. Its owner
/// holds a lock on the file [`SCRATCH_LOCK`] in it, which the kernel releases when the
/// process ends in any way, so that a later run removes a killed run's directory
/// ([`remove_stale_scratch`]).
pub struct Scratch {
    dir: tempfile::TempDir,
    /// Held for the directory's life.
    _lock: File,
}

/// The file in a [`Scratch`] directory its owner keeps locked.
pub const SCRATCH_LOCK: &str = ".lock";

impl Scratch {
    /// The directory's path.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        // Unregistered first; the TempDir then removes the directory itself.
        let mut dirs = LIVE_DIRS.lock().unwrap_or_else(PoisonError::into_inner);
        dirs.retain(|d| d != self.dir.path());
    }
}

/// Create a [`Scratch`] directory, registered for removal on a signal.
pub fn scratch_dir() -> io::Result<Scratch> {
    // Under the registry's lock, as for files: a signal waits for the registration.
    let _live = LIVE.lock().unwrap_or_else(PoisonError::into_inner);
    let dir = tempfile::Builder::new()
        .prefix(&format!("{PREFIX}{}-", std::process::id()))
        .tempdir()?;
    let lock = File::create(dir.path().join(SCRATCH_LOCK))?;
    // A file system without locks still works; only age then tells a stale directory.
    let _ = lock.lock();
    LIVE_DIRS
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .push(dir.path().to_path_buf());
    Ok(Scratch { dir, _lock: lock })
}

/// Remove the scratch directories under `parent` (the system's temporary directory)
/// that killed runs left: named `.tracer-<pid>-XXXXXX`, their lock free, their owner
/// dead (or a minute old: a reused PID). A directory whose owner still runs is never
/// touched; nothing else is ever removed. Returns how many were removed.
pub fn remove_stale_scratch(parent: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(core) = name.strip_prefix(PREFIX) else {
            continue;
        };
        let ours = core.split_once('-').is_some_and(|(pid, rest)| {
            !pid.is_empty()
                && pid.bytes().all(|b| b.is_ascii_digit())
                && rest.len() == 6
                && rest.bytes().all(|b| b.is_ascii_alphanumeric())
        });
        let path = entry.path();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if !ours || !meta.is_dir() {
            continue;
        }
        let Ok(lock) = File::open(path.join(SCRATCH_LOCK)) else {
            continue;
        };
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => continue,
            Err(std::fs::TryLockError::Error(_)) => {}
        }
        let old = meta
            .modified()
            .ok()
            .and_then(|m| SystemTime::now().duration_since(m).ok())
            .is_some_and(|age| age >= UNLOCKED_GRACE);
        if (old || writer_pid(name).is_some_and(|pid| !process_alive(pid)))
            && std::fs::remove_dir_all(&path).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Take `path` out of the registry (it was renamed into place or deleted).
pub(super) fn forget(path: &Path) {
    let mut live = LIVE.lock().unwrap_or_else(PoisonError::into_inner);
    live.retain(|p| p != path);
}

/// Remove every registered temporary; returns how many were removed. Used on SIGINT
/// and SIGTERM; holds the registry's lock until the process exits, so that no new
/// temporary is created meanwhile.
fn remove_live() -> (std::sync::MutexGuard<'static, Vec<PathBuf>>, usize) {
    let live = LIVE.lock().unwrap_or_else(PoisonError::into_inner);
    let removed = live
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count();
    for dir in LIVE_DIRS
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .iter()
    {
        let _ = std::fs::remove_dir_all(dir);
    }
    (live, removed)
}

/// What [`remove_stale`] removed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Removed {
    /// Files removed.
    pub files: usize,
    /// Their total size in bytes.
    pub bytes: u64,
}

impl Removed {
    /// For the summary line: empty when nothing was removed, else
    /// ` · removed 2 stale temporary files (418.2 MB) of interrupted runs`.
    pub fn note(&self) -> String {
        if self.files == 0 {
            return String::new();
        }
        let files = if self.files == 1 { "file" } else { "files" };
        format!(
            " · removed {} stale temporary {files} ({:.1} MB) of interrupted runs",
            self.files,
            self.bytes as f64 / 1e6
        )
    }
}

/// Remove the temporaries in `dir` that runs of this program left behind when they
/// were killed: files named `.tracer-…tmp` whose lock is free and whose writer is
/// dead (or that are older than a minute: a reused PID). A temporary of a run still
/// writing is never touched. Errors (an unreadable directory) remove nothing.
pub fn remove_stale(dir: &Path) -> Removed {
    let mut removed = Removed::default();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return removed;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if !is_ours(name) {
            continue;
        }
        let path = entry.path();
        // Never follow a link, never touch a directory.
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if !meta.is_file() {
            continue;
        }
        let Ok(file) = File::open(&path) else {
            continue;
        };
        match file.try_lock() {
            Ok(()) => {}
            // Held: its writer is alive and writing.
            Err(std::fs::TryLockError::WouldBlock) => continue,
            // No locks here: judge by the PID and the age alone.
            Err(std::fs::TryLockError::Error(_)) => {}
        }
        let old = meta
            .modified()
            .ok()
            .and_then(|m| SystemTime::now().duration_since(m).ok())
            .is_some_and(|age| age >= UNLOCKED_GRACE);
        if old || writer_pid(name).is_some_and(|pid| !process_alive(pid)) {
            // Removed while we hold its lock, so no writer can be mid-way.
            if std::fs::remove_file(&path).is_ok() {
                removed.files += 1;
                removed.bytes += meta.len();
            }
        }
    }
    removed
}

/// Whether `name` is a temporary this program made: `.tracer-<pid>-XXXXXX.tmp`, or
/// `.tracer-XXXXXX.tmp` as earlier versions named them (six random letters and digits,
/// as `tempfile` draws them). Nothing else is ever removed, whatever its age.
fn is_ours(name: &str) -> bool {
    let Some(core) = name
        .strip_prefix(PREFIX)
        .and_then(|n| n.strip_suffix(SUFFIX))
    else {
        return false;
    };
    let random = |s: &str| s.len() == 6 && s.bytes().all(|b| b.is_ascii_alphanumeric());
    match core.split_once('-') {
        Some((pid, rest)) => {
            !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && random(rest)
        }
        None => random(core),
    }
}

/// The PID in `.tracer-<pid>-XXXXXX.tmp`.
fn writer_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix(PREFIX)?;
    let (pid, _) = rest.split_once('-')?;
    pid.parse().ok()
}

/// Whether a process with this PID exists (signal 0 checks without sending anything).
#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    if pid == 0 {
        return false;
    }
    // SAFETY: kill with signal 0 sends nothing; it only reports whether `pid` exists
    // (0, or EPERM for another user's process).
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Without a way to ask, every writer is presumed alive: only age removes a file.
#[cfg(not(unix))]
fn process_alive(_pid: u32) -> bool {
    true
}

/// Handle SIGINT and SIGTERM by removing this process's temporaries and exiting with
/// 128 + the signal (130, 143); ignore SIGXFSZ, so that a write over `ulimit -f` fails
/// with an error (exit 1, temporary removed) instead of killing the process. Call it
/// first thing in `main`, before any thread starts: the two signals are blocked in the
/// calling thread, every thread started later inherits that, and one thread waits for
/// them with `sigwait`, where anything may be done safely (a handler could do almost
/// nothing). Files already renamed into place are complete and stay.
///
/// `libc` is already a dependency (for `madvise`); the few calls here do not justify a
/// signal crate.
#[cfg(unix)]
pub fn install_signal_handlers() {
    // SAFETY: plain libc calls on a local, initialised signal set; `signal` with SIG_IGN
    // installs no Rust code as a handler.
    let set = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
        set
    };
    let spawned = std::thread::Builder::new()
        .name("tracer-signals".into())
        .spawn(move || {
            let mut sig: libc::c_int = 0;
            // SAFETY: `set` is a valid signal set and `sig` a valid out-pointer.
            while unsafe { libc::sigwait(&set, &mut sig) } != 0 {}
            let (_live, removed) = remove_live();
            let name = if sig == libc::SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            let files = if removed == 1 { "file" } else { "files" };
            use std::io::Write;
            let _ = writeln!(
                io::stderr(),
                "\ntracer: interrupted by {name}; removed {removed} temporary {files}; \
                 every output file is complete (the new one, or the one that was there)"
            );
            // SAFETY: `_exit` ends the process at once, without running destructors or
            // atexit handlers that other threads' state could make unsafe; the registry
            // stays locked until then, so no temporary is created after the cleanup.
            unsafe { libc::_exit(128 + sig) }
        });
    if spawned.is_err() {
        // No thread: take the default actions back rather than leave signals blocked.
        // SAFETY: as above.
        unsafe {
            libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
        }
    }
}

/// Elsewhere there are no such signals to handle.
#[cfg(not(unix))]
pub fn install_signal_handlers() {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pid_is_read_from_the_name() {
        assert_eq!(writer_pid(".tracer-1234-aB3xYz.tmp"), Some(1234));
        assert!(is_ours(".tracer-1234-aB3xYz.tmp") && is_ours(".tracer-aB3xYz.tmp"));
        for name in [
            ".tracer-notes.tmp",
            ".tracer-12-abc.tmp",
            ".tracer-x1-abcdef.tmp",
            "a.tmp",
        ] {
            assert!(!is_ours(name), "{name}");
        }
        assert_eq!(writer_pid(".tracer-aB3xYz.tmp"), None);
        assert_eq!(writer_pid("render.png"), None);
    }

    #[test]
    fn stale_temporaries_go_and_live_ones_stay() {
        let dir = tempfile::tempdir().unwrap();
        // A live one of this process: locked and registered.
        let live = create(dir.path()).unwrap();
        // A dead writer's: a PID that cannot exist (above the kernel's pid_max, 2^22).
        let dead = dir.path().join(".tracer-99999999-abcdef.tmp");
        let users = dir.path().join(".tracer-notes.tmp");
        std::fs::write(&users, b"not ours").unwrap();
        std::fs::write(&dead, b"left by a killed run").unwrap();
        // Not ours: kept whatever its age.
        let other = dir.path().join("notes.tmp");
        std::fs::write(&other, b"a user's file").unwrap();
        let removed = remove_stale(dir.path());
        assert_eq!(
            removed,
            Removed {
                files: 1,
                bytes: 20
            }
        );
        assert!(!dead.exists() && other.exists() && users.exists() && live.path().exists());
        forget(live.path());
    }
}
