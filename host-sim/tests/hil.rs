//! `ncap hil` against firmware that misbehaves: a firmware that hangs
//! times out, one that crashes reports QEMU's own words, and QEMU never
//! outlives `ncap`, `kill -9` included. (The working firmware's parity and
//! closed loop are tested in `tests/tests/firmware.rs`.)

mod common;
use common::Scratch;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use host_sim::hil::{Firmware, HilError, Timeouts};

/// A file under a name no other test or process uses, so the QEMU
/// processes running it can be found by their command line; it lives as
/// long as the returned scratch directory.
fn image(name: &str, bytes: &[u8]) -> (Scratch, PathBuf) {
    let dir = Scratch::dir(name);
    let p = dir.join(format!("{name}.bin"));
    std::fs::write(&p, bytes).unwrap();
    (dir, p)
}

/// A raw Cortex-M image that spins forever before printing anything:
/// stack pointer 0x2000_1000, reset vector 0x9 (Thumb), and `b .` at 0x8.
const HANGS: [u8; 12] = [
    0x00, 0x10, 0x00, 0x20, 0x09, 0x00, 0x00, 0x00, 0xfe, 0xe7, 0x00, 0x00,
];

/// PIDs of live processes whose command line mentions `path`.
fn processes_running(path: &Path) -> Vec<u32> {
    let needle = path.to_string_lossy().into_owned();
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let state = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        let zombie = state
            .rsplit(')')
            .next()
            .is_some_and(|s| s.trim_start().starts_with('Z'));
        if !zombie && String::from_utf8_lossy(&cmd).contains(&needle) {
            out.push(pid);
        }
    }
    out
}

fn wait_until(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let t = Instant::now();
    while t.elapsed() < limit {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    done()
}

#[test]
fn a_hanging_firmware_times_out_and_qemu_is_gone() {
    let (_dir, elf) = image("hangs", &HANGS);
    let t = Instant::now();
    let r = Firmware::start_with(
        &elf,
        Timeouts {
            startup: Duration::from_secs(2),
            reply: Duration::from_secs(1),
        },
    );
    let e = r.expect_err("a firmware that never says READY");
    assert!(matches!(e, HilError::Timeout { .. }), "{e}");
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    assert!(e.to_string().contains("READY"), "{e}");
    assert!(
        processes_running(&elf).is_empty(),
        "QEMU still running {elf:?}"
    );
}

#[test]
fn a_crashing_firmware_reports_qemus_stderr() {
    // Zeros: the reset vector is 0, the core locks up and QEMU exits,
    // saying why on stderr.
    let (_dir, elf) = image("crashes", &[0u8; 4096]);
    let e = Firmware::start(&elf).expect_err("a firmware that crashes");
    let msg = e.to_string();
    assert!(matches!(e, HilError::Link(_)), "{msg}");
    assert!(msg.contains("Lockup"), "QEMU's words missing: {msg}");
    assert!(processes_running(&elf).is_empty());
}

#[test]
fn qemu_does_not_outlive_ncap_killed_with_sigkill() {
    let (_dir, elf) = image("orphan", &HANGS);
    let mut ncap = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["hil", "--firmware"])
        .arg(&elf)
        .arg("--weights")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware-example/weights.json"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    assert!(
        wait_until(Duration::from_secs(20), || processes_running(&elf)
            .iter()
            .any(|&p| p != ncap.id())),
        "QEMU never started"
    );
    ncap.kill().unwrap(); // SIGKILL: no destructor runs in ncap
    let _ = ncap.wait();
    assert!(
        wait_until(Duration::from_secs(5), || processes_running(&elf)
            .is_empty()),
        "QEMU outlived ncap: {:?}",
        processes_running(&elf)
    );
}

#[test]
fn a_missing_or_non_regular_firmware_is_refused_before_qemu_starts() {
    let e = Firmware::start(Path::new("/nonexistent/server")).unwrap_err();
    assert!(matches!(e, HilError::Missing(_)), "{e}");
    let e = Firmware::start(Path::new("/dev/zero")).unwrap_err();
    assert!(matches!(e, HilError::Missing(_)), "{e}");
}
