//! The time a run has taken, summed over the sessions that trained it: its
//! wall time, and its CPU time where the process can tell it.
//!
//! Wall time is what a user waits for, but on a shared machine it
//! overstates the work: a niced runner waits while builds and tests run,
//! and a runner paused for a CI run ages all the same (a plateau PPO NCAP
//! run showed 105 minutes of wall time; the same cell's runs need about 12
//! minutes of CPU). The core-hours a compute table adds up are CPU time:
//! user plus system time of every thread of the process, the kernel's
//! `CLOCK_PROCESS_CPUTIME_ID`. That is
//! the run's own only while the process trains nothing else
//! ([`RunOptions::sole_run`]) and no other rank works on it; otherwise, and
//! for a run resumed from a checkpoint that did not count it, the CPU time
//! is NaN (`null` in the checkpoint, `NaN` in `metrics.csv`): unknown, never
//! a part passed off as the whole.

use std::time::Instant;

use crate::run::RunOptions;

/// A run's time so far, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunTime {
    /// Wall time.
    pub wall_seconds: f64,
    /// CPU time of the process while it trained the run; NaN if unknown.
    pub cpu_seconds: f64,
}

impl RunTime {
    /// A run before its first session.
    pub const ZERO: RunTime = RunTime {
        wall_seconds: 0.0,
        cpu_seconds: 0.0,
    };
}

/// The serde default of a `cpu_seconds` field: files written before the
/// field existed did not count CPU time.
pub fn unmeasured() -> f64 {
    f64::NAN
}

/// This session's clock: the time of the sessions before it, plus what has
/// passed since it started.
#[derive(Debug, Clone)]
pub struct SessionClock {
    before: RunTime,
    started: Instant,
    /// The process's CPU time at the start, when this session counts it.
    cpu_started: Option<f64>,
}

impl SessionClock {
    /// Start a session of a run that has taken `before` so far.
    pub fn start(before: RunTime, opts: &RunOptions) -> SessionClock {
        let counts = opts.sole_run && opts.ranks.size() == 1 && !before.cpu_seconds.is_nan();
        SessionClock {
            before,
            started: Instant::now(),
            cpu_started: counts.then(process_cpu_seconds).flatten(),
        }
    }

    /// The run's time when the session started.
    pub fn at_start(&self) -> RunTime {
        RunTime {
            cpu_seconds: if self.cpu_started.is_some() {
                self.before.cpu_seconds
            } else {
                f64::NAN
            },
            ..self.before
        }
    }

    /// The run's time now.
    pub fn now(&self) -> RunTime {
        let cpu = match (self.cpu_started, process_cpu_seconds()) {
            (Some(start), Some(now)) => self.before.cpu_seconds + (now - start),
            _ => f64::NAN,
        };
        RunTime {
            wall_seconds: self.before.wall_seconds + self.session_seconds(),
            cpu_seconds: cpu,
        }
    }

    /// Wall time of this session alone.
    pub fn session_seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// User plus system CPU time of every thread of this process so far, s
/// (`None` where the platform gives no such clock).
pub fn process_cpu_seconds() -> Option<f64> {
    cpu::process_seconds()
}

#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
mod cpu {
    /// `struct timespec` on 64-bit Linux: `time_t` and `long` are 64 bits.
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }

    /// `CLOCK_PROCESS_CPUTIME_ID` (linux/time.h).
    const CLOCK_PROCESS_CPUTIME_ID: std::os::raw::c_int = 2;

    extern "C" {
        fn clock_gettime(clock: std::os::raw::c_int, tp: *mut Timespec) -> std::os::raw::c_int;
    }

    pub(super) fn process_seconds() -> Option<f64> {
        let mut t = Timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `clock_gettime` writes one `struct timespec`, whose layout
        // `Timespec` matches on 64-bit Linux, through a pointer to a live
        // local; it keeps no reference to it.
        let rc = unsafe { clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &mut t) };
        (rc == 0).then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
    }
}

#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
mod cpu {
    pub(super) fn process_seconds() -> Option<f64> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(sole_run: bool) -> RunOptions {
        RunOptions {
            threads: 1,
            progress: false,
            ranks: crate::ranks::Ranks::LOCAL,
            curve: None,
            sole_run,
        }
    }

    /// Spin until the process has used `seconds` more CPU time.
    fn burn(seconds: f64) {
        let start = process_cpu_seconds().unwrap();
        let mut x = 0u64;
        while process_cpu_seconds().unwrap() - start < seconds {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
    }

    #[test]
    fn the_process_cpu_clock_advances_with_work() {
        let a = process_cpu_seconds().expect("a CPU clock on Linux");
        burn(0.05);
        let b = process_cpu_seconds().unwrap();
        assert!(b - a >= 0.05, "{a} → {b}");
    }

    #[test]
    fn a_sole_run_adds_this_session_to_the_sessions_before() {
        let before = RunTime {
            wall_seconds: 100.0,
            cpu_seconds: 40.0,
        };
        let clock = SessionClock::start(before, &opts(true));
        assert_eq!(clock.at_start(), before);
        burn(0.05);
        let now = clock.now();
        assert!(now.cpu_seconds >= 40.05, "{now:?}");
        assert!(now.wall_seconds >= 100.0, "{now:?}");
    }

    #[test]
    fn cpu_time_is_unknown_beside_other_runs_or_after_an_uncounted_session() {
        let clock = SessionClock::start(RunTime::ZERO, &opts(false));
        assert!(clock.at_start().cpu_seconds.is_nan());
        assert!(clock.now().cpu_seconds.is_nan());
        assert_eq!(clock.at_start().wall_seconds, 0.0);
        let resumed = RunTime {
            wall_seconds: 5.0,
            cpu_seconds: unmeasured(),
        };
        let clock = SessionClock::start(resumed, &opts(true));
        assert!(clock.now().cpu_seconds.is_nan());
        assert!(clock.now().wall_seconds >= 5.0);
    }
}
