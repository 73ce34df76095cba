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

/// Who holds `dir`'s lock, as its file says (`host pid`), if anyone does.
fn holder(path: &Path) -> Option<(String, String)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut f = text.split_whitespace();
    Some((f.next()?.to_owned(), f.next().unwrap_or("").to_owned()))
}

fn alive(host: &str, pid: &str) -> bool {
    host != hostname() || (!pid.is_empty() && Path::new("/proc").join(pid).exists())
}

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
                match holder(&path) {
                    Some((host, pid)) if alive(&host, &pid) => {
                        return Ok(Err(format!("process {pid} on host {host}")));
                    }
                    // Being written this instant: treat as held.
                    None if path.exists() => return Ok(Err("another process".into())),
                    // Left by a process of this host that is gone.
                    _ => {
                        let _ = std::fs::remove_file(&path);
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
    if let Some((host, pid)) = holder(&path) {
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
}
