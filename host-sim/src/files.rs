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

/// Read `path` as UTF-8 text: it must be a regular file of at most `limit`
/// bytes. The error says which rule was broken.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    let bytes = read_bytes(path, limit)?;
    String::from_utf8(bytes)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// Read `path` as bytes: it must be a regular file of at most `limit` bytes.
pub fn read_bytes(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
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
