//! Reading input files safely: only regular files, and never more than a
//! stated size, so a FIFO, `/dev/zero` or a huge file cannot hang the
//! process or exhaust its memory.

use std::io::Read;
use std::path::Path;

/// Largest configuration file read (`--config`): 1 MiB.
pub const CONFIG_LIMIT: u64 = 1 << 20;
/// Largest weights file read: 64 MiB (an MLP(256, 256) file is ~2 MB).
pub const WEIGHTS_LIMIT: u64 = 64 << 20;
/// Largest checkpoint read: 1 GiB (DDPG networks and Adam moments are ~10 MB).
pub const CHECKPOINT_LIMIT: u64 = 1 << 30;
/// Largest result file an experiment report reads (`final.json`,
/// `metrics.csv`): 64 MiB (a paper-budget ES run's metrics are ~100 KB).
pub const RESULT_LIMIT: u64 = 64 << 20;

/// Read `path` as UTF-8 text: it must be a regular file of at most `limit`
/// bytes. The error says which rule was broken.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    let bytes = read_bytes(path, limit)?;
    String::from_utf8(bytes)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// Read a file of a run directory (checkpoint, lock, metrics, action log,
/// `final.json`) as bytes: as [`read_bytes`], and never through a symbolic
/// link, since a link planted in a run directory points at what the run
/// does not own.
pub fn read_run_bytes(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    if std::fs::symlink_metadata(path)?.file_type().is_symlink() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "is a symbolic link (a run directory's files are never read or written through one)",
        ));
    }
    read_opened(path, limit, true)
}

/// How [`open_run_file`] opens a run directory's file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunFileMode {
    /// Create it; it must not exist yet.
    CreateNew,
    /// Read and write an existing one.
    ReadWrite,
    /// Append to an existing one.
    Append,
}

/// Open a file of a run directory for writing without ever following a
/// symbolic link (`O_NOFOLLOW`; a new file is created exclusively), and
/// only if it is a regular file: a link planted in a run directory cannot
/// redirect a write onto what the run does not own.
pub fn open_run_file(path: &Path, mode: RunFileMode) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    match mode {
        RunFileMode::CreateNew => options.write(true).create_new(true),
        RunFileMode::ReadWrite => options.read(true).write(true),
        RunFileMode::Append => options.append(true),
    };
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| {
        if e.raw_os_error() == Some(libc::ELOOP) {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "is a symbolic link (a run directory's files are never read or written through one)",
            )
        } else {
            e
        }
    })?;
    if !file.metadata()?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    Ok(file)
}

/// [`read_run_bytes`] as UTF-8 text.
pub fn read_run_text(path: &Path, limit: u64) -> std::io::Result<String> {
    String::from_utf8(read_run_bytes(path, limit)?)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// Read `path` as bytes: it must be a regular file of at most `limit` bytes.
pub fn read_bytes(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    read_opened(path, limit, false)
}

fn read_opened(path: &Path, limit: u64, no_follow: bool) -> std::io::Result<Vec<u8>> {
    // Look before opening: opening a FIFO for reading blocks until a writer
    // appears. The open is non-blocking as well, for a path swapped for a
    // FIFO in between, and the opened file is checked again.
    if !std::fs::metadata(path)?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        let nofollow = if no_follow { libc::O_NOFOLLOW } else { 0 };
        options.custom_flags(libc::O_NONBLOCK | nofollow);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = no_follow;
    let file = options.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    if meta.len() > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{} bytes is over the limit of {limit} bytes", meta.len()),
        ));
    }
    // The file may grow while we read it: never take more than the limit.
    let mut out = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut out)?;
    if out.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("over the limit of {limit} bytes"),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn a_fifo_or_device_is_refused_without_blocking() {
        let dir = std::env::temp_dir().join(format!("ncap-files-fifo-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("weights.json");
        let status = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(status.success());
        // No writer ever opens it: a blocking open would hang here.
        let e = read_text(&fifo, CONFIG_LIMIT).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = read_text(Path::new("/dev/zero"), CONFIG_LIMIT).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn refuses_devices_and_oversized_files() {
        assert!(read_text(Path::new("/dev/zero"), 10).is_err());
        let dir = std::env::temp_dir().join(format!("ncap-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("big.txt");
        std::fs::write(&p, "x".repeat(100)).unwrap();
        assert!(read_text(&p, 99).is_err());
        assert_eq!(read_text(&p, 100).unwrap().len(), 100);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
