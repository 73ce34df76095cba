//! Firmware in the loop: the controller runs on the firmware under QEMU, on
//! any board of `scripts/boards.tsv` (the Cortex-M4F by default), MuJoCo runs here, and every observation and action crosses
//! the semihosting console as exact f32 bits (the firmware's line protocol,
//! `firmware-example/src/protocol.rs`).

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Duration;

use crate::board::{Board, BoardError};
use crate::policy::{ObservationKind, Policy, PolicyError};

/// Where `make`/`cargo build --release` in `firmware-example/` puts the
/// M4F server (other boards: [`Board::release_dir`]).
pub const DEFAULT_FIRMWARE: &str = "firmware-example/target/thumbv7em-none-eabihf/release/server";

/// QEMU command line for `board` running `elf`, semihosting on stdio.
pub fn qemu_command(board: &Board, elf: &Path) -> Command {
    let mut c = Command::new("qemu-system-arm");
    c.args(board.qemu_args()).arg(elf);
    die_with_parent(&mut c);
    c
}

/// Make QEMU die with us, however we end (`kill -9` included): the kernel
/// sends it SIGKILL when the thread that started it exits. A `Firmware`
/// therefore lives on the thread that started it (it is not `Send`).
#[cfg(target_os = "linux")]
fn die_with_parent(c: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: the closure runs in the forked child before exec and calls
    // only prctl(2) and getppid(2), which are async-signal-safe; it touches
    // no memory shared with the parent.
    unsafe {
        c.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The parent may have died between fork and prctl.
            if libc::getppid() == 1 {
                return Err(std::io::Error::other("parent exited"));
            }
            Ok(())
        });
    }
}

#[cfg(not(target_os = "linux"))]
fn die_with_parent(_: &mut Command) {}

/// How long to wait for the firmware.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// From starting QEMU to the firmware's `READY` and identification.
    pub startup: Duration,
    /// For each reply after that.
    pub reply: Duration,
}

impl Default for Timeouts {
    /// 30 s to start (QEMU boots in well under a second here), 10 s per
    /// reply (a step takes microseconds): generous for a loaded machine,
    /// finite for a firmware that hangs.
    fn default() -> Self {
        Timeouts {
            startup: Duration::from_secs(30),
            reply: Duration::from_secs(10),
        }
    }
}

/// QEMU's stderr, read on a thread that keeps the last bytes (bounded) for
/// error messages.
#[derive(Debug)]
struct StderrTail(Option<std::thread::JoinHandle<Vec<u8>>>);

impl StderrTail {
    const KEEP: usize = 4096;

    fn collect(mut from: impl Read + Send + 'static) -> Self {
        StderrTail(Some(std::thread::spawn(move || {
            let mut tail = Vec::new();
            let mut buf = [0u8; 1024];
            while let Ok(n) = from.read(&mut buf) {
                if n == 0 {
                    break;
                }
                tail.extend_from_slice(&buf[..n]);
                let excess = tail.len().saturating_sub(Self::KEEP);
                tail.drain(..excess);
            }
            tail
        })))
    }

    /// Everything QEMU wrote, once it has exited (its end of the pipe is
    /// then closed, so the reader has seen all of it).
    fn text(&mut self) -> String {
        let t = self
            .0
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        let s = String::from_utf8_lossy(&t).trim().to_owned();
        if s.is_empty() {
            "(QEMU wrote nothing to stderr)".into()
        } else {
            format!("QEMU's stderr: {s}")
        }
    }
}

/// Errors talking to the firmware.
#[derive(Debug, thiserror::Error)]
pub enum HilError {
    /// The ELF is missing.
    #[error(
        "firmware {0} not found: build it with `scripts/firmware.sh BOARD build --release` (the M4F: `cd firmware-example && cargo build --release`)"
    )]
    Missing(PathBuf),
    /// The board is not in `scripts/boards.tsv`.
    #[error(transparent)]
    Board(#[from] BoardError),
    /// QEMU could not be started.
    #[error("cannot start qemu-system-arm (apt-get install qemu-system-arm): {0}")]
    Spawn(std::io::Error),
    /// The pipe to or from QEMU failed, or QEMU exited.
    #[error("firmware link broken: {0}")]
    Link(String),
    /// No reply within the timeout; QEMU was killed.
    #[error("firmware did not answer {request:?} within {seconds} s (QEMU killed); {stderr}")]
    Timeout {
        /// What we waited on.
        request: String,
        /// The timeout.
        seconds: f64,
        /// QEMU's stderr so far.
        stderr: String,
    },
    /// The firmware answered with an error or garbage.
    #[error("firmware replied {reply:?} to {request:?}")]
    Protocol {
        /// What we sent.
        request: String,
        /// What came back.
        reply: String,
    },
}

impl From<HilError> for PolicyError {
    fn from(e: HilError) -> Self {
        PolicyError::Device(e.to_string())
    }
}

/// A running firmware server in QEMU.
pub struct Firmware {
    child: Child,
    stdin: ChildStdin,
    /// Lines of QEMU's stdout, read on a thread so that waits can time out.
    lines: Receiver<std::io::Result<String>>,
    stderr: StderrTail,
    timeouts: Timeouts,
    capacity: usize,
    modules: usize,
    /// QEMU's death signal is tied to the starting thread: keep it there.
    _not_send: std::marker::PhantomData<*const ()>,
}

impl std::fmt::Debug for Firmware {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Firmware")
            .field("capacity", &self.capacity)
            .field("modules", &self.modules)
            .finish()
    }
}

/// Encode a float as the protocol's 8 hex digits.
pub fn hex(v: f32) -> String {
    format!("{:08x}", v.to_bits())
}

/// Longest line the firmware may send: the longest reply (a step's
/// actions and activities at capacity) is a few hundred bytes.
pub const MAX_LINE: usize = 64 << 10;
/// Most output a firmware session may send: far above the longest HIL
/// session (transfer over eleven lengths, ten 1000-step episodes each).
pub const MAX_OUTPUT: u64 = 1 << 30;

/// One line of `r` without its line ending, `None` at the end of the
/// stream. A line longer than [`MAX_LINE`] (a firmware that never sends a
/// newline) or output past [`MAX_OUTPUT`] in all (`total` counts it) is an
/// error, so a runaway firmware cannot exhaust the host's memory.
fn read_bounded_line(r: &mut impl BufRead, total: &mut u64) -> std::io::Result<Option<String>> {
    let mut buf = Vec::new();
    let n = r
        .by_ref()
        .take(MAX_LINE as u64 + 1)
        .read_until(b'\n', &mut buf)?;
    if n == 0 {
        return Ok(None);
    }
    *total += n as u64;
    if *total > MAX_OUTPUT {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("the firmware sent more than {MAX_OUTPUT} bytes in one session"),
        ));
    }
    if buf.last() != Some(&b'\n') && buf.len() > MAX_LINE {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("the firmware sent a line longer than {MAX_LINE} bytes"),
        ));
    }
    Ok(Some(String::from_utf8_lossy(&buf).trim_end().to_owned()))
}

impl Firmware {
    /// Start the server ELF on the Cortex-M4F under QEMU and wait for
    /// `READY`, with the default [`Timeouts`].
    pub fn start(elf: &Path) -> Result<Firmware, HilError> {
        Self::start_with(elf, Timeouts::default())
    }

    /// Start the server ELF on the Cortex-M4F with the given timeouts.
    pub fn start_with(elf: &Path, timeouts: Timeouts) -> Result<Firmware, HilError> {
        Self::start_on(Board::m4f()?, elf, timeouts)
    }

    /// Start the server ELF, built for `board`, on that board's QEMU machine.
    pub fn start_on(board: &Board, elf: &Path, timeouts: Timeouts) -> Result<Firmware, HilError> {
        if !elf.is_file() {
            return Err(HilError::Missing(elf.to_path_buf()));
        }
        let mut child = qemu_command(board, elf)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(HilError::Spawn)?;
        let (Some(stdin), Some(stdout), Some(err)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(HilError::Link("QEMU's pipes are missing".into()));
        };
        let stderr = StderrTail::collect(err);
        let (tx, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut stdout = BufReader::new(stdout);
            let mut total: u64 = 0;
            loop {
                match read_bounded_line(&mut stdout, &mut total) {
                    Ok(None) => break,
                    Ok(Some(line)) => {
                        if tx.send(Ok(line)).is_err() {
                            break;
                        }
                    }
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        break;
                    }
                }
            }
        });
        let mut fw = Firmware {
            child,
            stdin,
            lines,
            stderr,
            timeouts,
            capacity: 0,
            modules: 0,
            _not_send: std::marker::PhantomData,
        };
        let ready = fw.read_line("(start: READY)", timeouts.startup)?;
        if ready != "READY" {
            return Err(HilError::Protocol {
                request: "(start)".into(),
                reply: ready,
            });
        }
        let id = fw.request_within("I", timeouts.startup)?;
        let f: Vec<&str> = id.split(' ').collect();
        match f.as_slice() {
            ["NCAP", cap, _joints, modules] => {
                fw.capacity = cap.parse().map_err(|_| HilError::Protocol {
                    request: "I".into(),
                    reply: id.clone(),
                })?;
                fw.modules = modules.parse().map_err(|_| HilError::Protocol {
                    request: "I".into(),
                    reply: id.clone(),
                })?;
            }
            _ => {
                return Err(HilError::Protocol {
                    request: "I".into(),
                    reply: id,
                })
            }
        }
        Ok(fw)
    }

    /// The next line of QEMU's output within `timeout`; on a timeout or a
    /// closed link QEMU is killed and the error carries its stderr.
    fn read_line(&mut self, request: &str, timeout: Duration) -> Result<String, HilError> {
        match self.lines.recv_timeout(timeout) {
            Ok(Ok(line)) => Ok(line),
            Ok(Err(e)) => Err(self.broken(&e.to_string())),
            Err(RecvTimeoutError::Disconnected) => {
                Err(self.broken("QEMU closed its output (firmware exited?)"))
            }
            Err(RecvTimeoutError::Timeout) => {
                self.kill();
                Err(HilError::Timeout {
                    request: request.to_owned(),
                    seconds: timeout.as_secs_f64(),
                    stderr: self.stderr.text(),
                })
            }
        }
    }

    /// A link error naming what QEMU said, after making sure it is gone.
    fn broken(&mut self, what: &str) -> HilError {
        self.kill();
        HilError::Link(format!("{what}; {}", self.stderr.text()))
    }

    fn kill(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }

    /// Send one request line, return the reply line.
    pub fn request(&mut self, line: &str) -> Result<String, HilError> {
        self.request_within(line, self.timeouts.reply)
    }

    fn request_within(&mut self, line: &str, timeout: Duration) -> Result<String, HilError> {
        if let Err(e) = writeln!(self.stdin, "{line}").and_then(|()| self.stdin.flush()) {
            return Err(self.broken(&e.to_string()));
        }
        self.read_line(line, timeout)
    }

    fn expect_ok(&mut self, line: &str) -> Result<(), HilError> {
        let r = self.request(line)?;
        if r == "OK" {
            Ok(())
        } else {
            Err(HilError::Protocol {
                request: line.into(),
                reply: r,
            })
        }
    }

    /// The firmware controller's capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The current module count.
    pub fn modules(&self) -> usize {
        self.modules
    }

    /// Change the module count (the firmware also resets).
    pub fn set_modules(&mut self, n: usize) -> Result<(), HilError> {
        self.expect_ok(&format!("N {n}"))?;
        self.modules = n;
        Ok(())
    }

    /// Reset the controller (oscillator to step 0).
    pub fn reset(&mut self) -> Result<(), HilError> {
        self.expect_ok("R")
    }

    /// Set turn inputs.
    pub fn set_turn(&mut self, r: f32, l: f32) -> Result<(), HilError> {
        self.expect_ok(&format!("T {} {}", hex(r), hex(l)))
    }

    /// Set the speed input.
    pub fn set_speed(&mut self, s: f32) -> Result<(), HilError> {
        self.expect_ok(&format!("V {}", hex(s)))
    }

    /// One controller step on the firmware (`Controller::step`).
    pub fn step(&mut self, joint_angles: &[f32]) -> Result<Vec<f32>, HilError> {
        self.step_with('S', joint_angles)
    }

    /// One step through the firmware's `Controller::step_lean` (no activity
    /// record): the same actions as [`Firmware::step`] by contract, which
    /// the parity tests check on every board.
    pub fn step_lean(&mut self, joint_angles: &[f32]) -> Result<Vec<f32>, HilError> {
        self.step_with('L', joint_angles)
    }

    /// One navigate step (`G`): the firmware's baked steering law sets the
    /// turn and speed commands from `to_target`, then the controller steps.
    pub fn navigate_step(
        &mut self,
        to_target: [f32; 2],
        joint_angles: &[f32],
    ) -> Result<Vec<f32>, HilError> {
        let prefix = format!("G {} {}", hex(to_target[0]), hex(to_target[1]));
        self.step_line(prefix, joint_angles)
    }

    fn step_with(&mut self, command: char, joint_angles: &[f32]) -> Result<Vec<f32>, HilError> {
        self.step_line(command.to_string(), joint_angles)
    }

    fn step_line(&mut self, mut line: String, joint_angles: &[f32]) -> Result<Vec<f32>, HilError> {
        line.reserve(9 * joint_angles.len());
        for q in joint_angles {
            line.push(' ');
            line.push_str(&hex(*q));
        }
        let reply = self.request(&line)?;
        let bad = || HilError::Protocol {
            request: line.clone(),
            reply: reply.clone(),
        };
        let mut f = reply.split(' ');
        if f.next() != Some("A") {
            return Err(bad());
        }
        let actions: Vec<f32> = f
            .map(|h| u32::from_str_radix(h, 16).map(f32::from_bits))
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        if actions.len() != joint_angles.len() {
            return Err(bad());
        }
        Ok(actions)
    }

    /// Ask the firmware to exit and wait for QEMU; returns whether it exited cleanly.
    pub fn quit(mut self) -> Result<bool, HilError> {
        let _ = writeln!(self.stdin, "Q");
        let _ = self.stdin.flush();
        // Wait for the exit as long as for a reply, then kill.
        let deadline = std::time::Instant::now() + self.timeouts.reply;
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => return Ok(status.success()),
                Ok(None) if std::time::Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Ok(None) => {
                    self.kill();
                    return Ok(false);
                }
                Err(e) => return Err(HilError::Link(e.to_string())),
            }
        }
    }
}

impl Drop for Firmware {
    fn drop(&mut self) {
        // If still running (e.g. after an error), do not leave QEMU behind.
        self.kill();
    }
}

/// The firmware as a [`Policy`]: observations go to QEMU, actions come back.
#[derive(Debug)]
pub struct FirmwarePolicy {
    firmware: Firmware,
    /// Navigate: send `to_target` with every step (`G`), for the
    /// firmware's steering law.
    steers: bool,
}

impl FirmwarePolicy {
    /// Drive a `joints`-joint body with the firmware's controller.
    pub fn new(mut firmware: Firmware, joints: usize) -> Result<Self, HilError> {
        if firmware.modules() != joints {
            firmware.set_modules(joints)?;
        }
        Ok(FirmwarePolicy {
            firmware,
            steers: false,
        })
    }

    /// Steer to the navigate task's target with the firmware's baked
    /// steering law: every step sends `to_target` with the joint angles.
    pub fn steering(mut self) -> Self {
        self.steers = true;
        self
    }

    /// Stop the firmware.
    pub fn quit(self) -> Result<bool, HilError> {
        self.firmware.quit()
    }
}

impl Policy for FirmwarePolicy {
    fn joints(&self) -> usize {
        self.firmware.modules()
    }

    fn observation_kind(&self) -> ObservationKind {
        if self.steers {
            ObservationKind::JointsToTarget
        } else {
            ObservationKind::JointAngles
        }
    }

    fn reset(&mut self) {
        // A failed reset surfaces at the next step as a broken link.
        let _ = self.firmware.reset();
    }

    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        // The same f64 → f32 conversion as NcapPolicy, so both see equal inputs.
        let q: Vec<f32> = observation.iter().map(|&x| x as f32).collect();
        let n = self.firmware.modules();
        let a = match (self.steers, q.get(n..)) {
            (true, Some(&[x, y])) => self.firmware.navigate_step([x, y], &q[..n])?,
            (true, _) => {
                return Err(PolicyError::Length {
                    what: "observations",
                    expected: n + 2,
                    found: q.len(),
                })
            }
            (false, _) => self.firmware.step(&q)?,
        };
        if a.len() != actions.len() {
            return Err(PolicyError::Length {
                what: "actions",
                expected: actions.len(),
                found: a.len(),
            });
        }
        for (out, v) in actions.iter_mut().zip(a) {
            *out = f64::from(v);
        }
        Ok(())
    }
}

/// The outcome of one episode with the firmware in the loop, beside the same
/// episode run by ncap-core on the host.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HilReport {
    /// Joints of the body.
    pub joints: usize,
    /// Control steps.
    pub steps: usize,
    /// Return with every action from the firmware.
    pub firmware_return: f64,
    /// Return with ncap-core on the host.
    pub host_return: f64,
    /// The two returns are equal to the bit.
    pub returns_equal: bool,
    /// Every action is equal to the bit.
    pub actions_identical: bool,
    /// The firmware's module capacity.
    pub firmware_capacity: usize,
    /// QEMU exited with status 0 after `Q`.
    pub clean_exit: bool,
    /// Wall time of the firmware episode, s.
    pub seconds: f64,
}

/// Errors of [`compare`].
#[derive(Debug, thiserror::Error)]
pub enum HilRunError {
    /// The firmware link.
    #[error(transparent)]
    Hil(#[from] HilError),
    /// The simulation or a policy.
    #[error(transparent)]
    Episode(#[from] crate::episode::EpisodeError),
    /// The firmware runs ncap-core's circuit: only an NCAP weights file can
    /// be compared with it.
    #[error("the firmware runs the NCAP circuit; the weights hold {0}, which no firmware here runs (train or load an NCAP policy)")]
    NotNcap(String),
}

/// Run one episode with the firmware `elf` computing every action, and the
/// same episode with `policy` on the host, and compare them bit for bit.
pub fn compare(
    board: &Board,
    elf: &Path,
    policy: &crate::policy::AnyPolicy,
    scenario: crate::swimmer::Scenario,
    start: crate::swimmer::Start,
    steps: usize,
) -> Result<HilReport, HilRunError> {
    // Refused before QEMU starts: an MLP would only show up later as a
    // disagreement of every action.
    if !matches!(policy, crate::policy::AnyPolicy::Ncap(_)) {
        return Err(HilRunError::NotNcap(policy.label()));
    }
    let host = crate::recording::record(policy, scenario, start, steps)?;
    let firmware = Firmware::start_on(board, elf, Timeouts::default())?;
    let capacity = firmware.capacity();
    let mut fw = FirmwarePolicy::new(firmware, scenario.joints())?;
    if scenario.task() == crate::swimmer::Task::Navigate {
        fw = fw.steering();
    }
    let mut task =
        crate::swimmer::SwimTask::new(scenario).map_err(crate::episode::EpisodeError::from)?;
    let t = std::time::Instant::now();
    let mut fw_actions: Vec<Vec<f64>> = Vec::with_capacity(steps);
    let episode = crate::episode::run_episode(&mut task, &mut fw, start, steps, |v, _| {
        fw_actions.push(v.actions.to_vec())
    })?;
    let seconds = t.elapsed().as_secs_f64();
    let clean_exit = fw.quit()?;
    let actions_identical = host.steps.len() == fw_actions.len()
        && host.steps.iter().zip(&fw_actions).all(|(h, f)| {
            h.actions
                .iter()
                .zip(f)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        });
    Ok(HilReport {
        joints: scenario.joints(),
        steps,
        firmware_return: episode.episode_return,
        host_return: host.episode_return,
        returns_equal: episode.episode_return.to_bits() == host.episode_return.to_bits(),
        actions_identical,
        firmware_capacity: capacity,
        clean_exit,
        seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A firmware that never ends its line, or talks without end, is cut
    /// off with an error; ordinary lines come through as they were.
    #[test]
    fn firmware_output_is_bounded() {
        let mut total = 0;
        let mut ok = std::io::Cursor::new(b"READY\r\nNCAP 16 5 5\n".to_vec());
        assert_eq!(
            read_bounded_line(&mut ok, &mut total).unwrap().as_deref(),
            Some("READY")
        );
        assert_eq!(
            read_bounded_line(&mut ok, &mut total).unwrap().as_deref(),
            Some("NCAP 16 5 5")
        );
        assert_eq!(read_bounded_line(&mut ok, &mut total).unwrap(), None);
        let mut endless = BufReader::new(std::io::repeat(b'x'));
        let e = read_bounded_line(&mut endless, &mut total).unwrap_err();
        assert!(e.to_string().contains("longer than"), "{e}");
        let mut chatty = BufReader::new(std::io::repeat(b'\n'));
        let mut total = MAX_OUTPUT - 1;
        assert!(read_bounded_line(&mut chatty, &mut total).is_ok());
        let e = read_bounded_line(&mut chatty, &mut total).unwrap_err();
        assert!(e.to_string().contains("more than"), "{e}");
    }
}
