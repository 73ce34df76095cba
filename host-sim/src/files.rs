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

/// Read `path` as bytes: it must be a regular file of at most `limit` bytes.
pub fn read_bytes(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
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
        options.custom_flags(libc::O_NONBLOCK);
    }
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
