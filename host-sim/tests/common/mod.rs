//! What the integration tests share: scratch directories.
//!
//! A scratch directory is removed when its test passes and kept, with its
//! path printed, when the test fails: a passing suite leaves nothing in the
//! temporary directory (CI machines run it hundreds of times), and a failure
//! leaves the run directory, checkpoint or firmware log that explains it.

// Each test file is its own crate and uses part of this module.
#![allow(dead_code)]

use std::ops::Deref;
use std::path::{Path, PathBuf};

/// A path under the temporary directory, unique to this test process and
/// name, cleaned up when dropped unless the test is panicking.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl Scratch {
    /// A fresh, empty directory.
    pub fn dir(name: &str) -> Scratch {
        let s = Scratch::path(name);
        std::fs::create_dir_all(&s.0).unwrap();
        s
    }

    /// A path that does not exist yet, for a command that must create it
    /// itself (a training run refuses a directory that is not its own).
    pub fn path(name: &str) -> Scratch {
        let p = std::env::temp_dir().join(format!(
            "ncap-{}-{}-{name}",
            env!("CARGO_CRATE_NAME"),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&p);
        Scratch(p)
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("scratch kept for the failed test: {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A run's `metrics.csv` text, line by line, without its clock columns
/// (`wall_seconds` and `cpu_seconds`, which must both be there): what two
/// runs of the same training must agree on to the byte.
pub fn without_clocks(csv: &str) -> Vec<String> {
    let header: Vec<&str> = csv.lines().next().unwrap_or_default().split(',').collect();
    let clock = |i: usize| matches!(header[i], "wall_seconds" | "cpu_seconds");
    assert_eq!(
        (0..header.len()).filter(|&i| clock(i)).count(),
        2,
        "{header:?}"
    );
    csv.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| !clock(*i))
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}
