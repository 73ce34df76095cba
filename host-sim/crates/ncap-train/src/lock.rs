//! Run-directory locks: one process trains a run directory at a time.
//!
//! The lock is a file `.lock` in the run directory, created exclusively
//! (`O_EXCL`) and holding `host pid`. A lock whose process is gone (same
//! host, no such pid) is stale and taken over; a lock of another host is
//! always respected, since its process cannot be checked from here.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The lock file's name inside a run directory.
pub const LOCK: &str = ".lock";

/// A held lock; the file is removed when it drops (if this guard took it).
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    owned: bool,
}

impl Drop for RunLock {
    fn drop(&mut self) {
        if self.owned {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// This machine's host name, as written into lock files.
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_owned())
        .unwrap_or_default()
}

/// Largest lock file read (`host pid` is a few dozen bytes).
const LOCK_LIMIT: u64 = 4096;

/// Who holds a lock, as its file says (`host pid`); `Ok(None)` for an
/// empty file (one being written this instant). A lock that is not a
/// regular file (a FIFO, a link to `/dev/zero`), too large, or not of the
/// form `host pid` is an error: it was not written by a run.
fn read_holder(path: &Path) -> std::io::Result<Option<(String, String)>> {
    let bytes = crate::files::read_run_bytes(path, LOCK_LIMIT)?;
    let text = String::from_utf8_lossy(&bytes);
    let mut f = text.split_whitespace();
    match (f.next(), f.next(), f.next()) {
        (None, _, _) => Ok(None),
        (Some(host), Some(pid), None)
            if !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) =>
        {
            Ok(Some((host.to_owned(), pid.to_owned())))
        }
        _ => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "does not hold `host pid`",
        )),
    }
}

/// A lock error that names the file and says what to do.
fn lock_error(path: &Path, e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(format!(
        "run lock {}: {e}; remove it if no run is training there",
        path.display()
    ))
}

/// Whether the process `pid` of `host` may still hold a lock: another
/// host's is assumed alive (it cannot be checked from here); on this host
/// a process that is gone, or a zombie that has exited but not been
/// reaped, holds nothing.
fn alive(host: &str, pid: &str) -> bool {
    if host != hostname() {
        return true;
    }
    let Ok(stat) = std::fs::read_to_string(Path::new("/proc").join(pid).join("stat")) else {
        return false;
    };
    // `pid (comm) S ...`: the state follows the last `)` (comm may hold one).
    let state = stat
        .rsplit_once(')')
        .and_then(|(_, rest)| rest.trim_start().chars().next());
    !matches!(state, Some('Z' | 'X') | None)
}

/// How long an empty lock may stay empty before it is an error: its
/// writer writes `host pid` right after creating it.
const EMPTY_LOCK_WAIT: std::time::Duration = std::time::Duration::from_secs(1);

/// Take `dir`'s lock (creating `dir`), or `Ok(Err(holder))` naming the
/// live process that holds it — this process included.
pub fn try_lock(dir: &Path) -> std::io::Result<Result<RunLock, String>> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(LOCK);
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                writeln!(f, "{} {}", hostname(), std::process::id())?;
                f.sync_all()?;
                return Ok(Ok(RunLock { path, owned: true }));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let since = std::time::Instant::now();
                loop {
                    match read_holder(&path) {
                        Ok(Some((host, pid))) if alive(&host, &pid) => {
                            return Ok(Err(format!("process {pid} on host {host}")));
                        }
                        // Left by a process of this host that is gone.
                        Ok(Some(_)) => {
                            let _ = std::fs::remove_file(&path);
                            break;
                        }
                        // Being written this instant: wait for its writer.
                        Ok(None) if since.elapsed() < EMPTY_LOCK_WAIT => {
                            std::thread::sleep(std::time::Duration::from_millis(10));
                        }
                        Ok(None) => return Err(lock_error(&path, "is empty")),
                        // Removed meanwhile: try to create it again.
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => break,
                        Err(e) => return Err(lock_error(&path, e)),
                    }
                }
            }
            Err(e) => return Err(e),
        }
    }
    Ok(Err("another process (the lock keeps reappearing)".into()))
}

/// The lock a trainer holds while it writes `dir`: taken as [`try_lock`]
/// does, except that a lock this process already holds (`ncap experiment`
/// locks a run before handing it to its trainer) is accepted as is.
pub fn lock_for_training(dir: &Path) -> std::io::Result<Result<RunLock, String>> {
    let path = dir.join(LOCK);
    if let Ok(Some((host, pid))) = read_holder(&path) {
        if host == hostname() && pid == std::process::id().to_string() {
            return Ok(Ok(RunLock { path, owned: false }));
        }
    }
    try_lock(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_lock_is_respected_and_a_dead_one_taken_over() {
        let dir = std::env::temp_dir().join(format!("ncap-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let held = try_lock(&dir).unwrap().expect("free");
        let busy = try_lock(&dir)
            .unwrap()
            .expect_err("held by this live process");
        assert!(busy.contains(&std::process::id().to_string()), "{busy}");
        // A trainer in the same process runs under the held lock, and
        // dropping its guard leaves the lock in place.
        drop(lock_for_training(&dir).unwrap().expect("re-entrant"));
        assert!(dir.join(LOCK).exists());
        drop(held);
        assert!(!dir.join(LOCK).exists());
        // A lock of a process that no longer exists (pid beyond pid_max).
        std::fs::write(dir.join(LOCK), format!("{} 4294967294\n", hostname())).unwrap();
        assert!(try_lock(&dir).unwrap().is_ok(), "stale lock taken over");
        // Another host's lock is never taken over.
        std::fs::write(dir.join(LOCK), "some-other-host 1\n").unwrap();
        assert!(lock_for_training(&dir).unwrap().is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Locks that no run wrote are errors naming the file, never a hang or
    /// an unbounded read: a FIFO, a link to `/dev/zero`, an empty file,
    /// garbage. A zombie's lock is free.
    #[cfg(target_os = "linux")]
    #[test]
    fn foreign_locks_are_refused_and_zombies_hold_nothing() {
        let dir = std::env::temp_dir().join(format!("ncap-lock-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let lock = dir.join(LOCK);
        let refused = |what: &str| {
            let e = try_lock(&dir).unwrap_err().to_string();
            assert!(e.contains(".lock") && e.contains(what), "{e}");
        };
        assert!(std::process::Command::new("mkfifo")
            .arg(&lock)
            .status()
            .unwrap()
            .success());
        refused("not a regular file");
        std::fs::remove_file(&lock).unwrap();
        std::os::unix::fs::symlink("/dev/zero", &lock).unwrap();
        refused("symbolic link");
        std::fs::remove_file(&lock).unwrap();
        std::fs::write(&lock, "").unwrap();
        refused("is empty");
        std::fs::write(&lock, "host 12x\n").unwrap();
        refused("host pid");
        // A child that has exited but is not reaped yet: a zombie.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        std::thread::sleep(std::time::Duration::from_millis(200));
        std::fs::write(&lock, format!("{} {pid}\n", hostname())).unwrap();
        assert!(try_lock(&dir).unwrap().is_ok(), "a zombie's lock is free");
        child.wait().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
