//! Settings that belong to the whole process, not to one run: made once by
//! a program's `main` ([`configure`]) before it starts any thread, and only
//! checked by the trainers ([`check`]).
//!
//! * candle's CPU kernels split matrix products over a thread pool sized
//!   from `RAYON_NUM_THREADS` / `CANDLE_NUM_THREADS` (default: every core).
//!   On this project's 2-core machines that is slower than one thread,
//!   competes with the rollout threads, and could change the bits of a
//!   product with the core count. Trainers parallelise whole computations
//!   themselves, so results do not depend on the number of threads; candle
//!   must run on one. Setting an environment variable is sound only while
//!   no other thread reads the environment, hence `main`, first thing.
//! * Every candle operation allocates its result. A PPO update's tensors
//!   are ~1 MB (4096 × 64 f32), above glibc's threshold for serving an
//!   allocation with its own `mmap`, so each one was mapped, page-faulted in
//!   and unmapped again: 40 % of a PPO run's wall time went to the kernel
//!   (measured: 8.4 s of system time in a 21.6 s run; 0.3 s with this). The
//!   allocator is told to keep such blocks, and freed memory, in the heap.
//!
//! Test processes get the variables from the workspace's
//! `.cargo/config.toml`; they run without the allocator tuning, which
//! changes speed, never results.

/// The environment variables that size candle's thread pool.
pub const THREAD_VARIABLES: [&str; 2] = ["RAYON_NUM_THREADS", "CANDLE_NUM_THREADS"];

/// Make the process-wide settings: candle on one thread, the allocator
/// tuned. Call it first thing in `main`, before any thread exists (the
/// environment may not be written while another thread could read it).
pub fn configure() {
    for var in THREAD_VARIABLES {
        if std::env::var(var).as_deref() != Ok("1") {
            std::env::set_var(var, "1");
        }
    }
    keep_freed_memory();
}

/// Refuse to train unless candle will run on one thread.
pub fn check() -> Result<(), crate::TrainError> {
    match THREAD_VARIABLES
        .into_iter()
        .find(|var| std::env::var(var).as_deref() != Ok("1"))
    {
        None => Ok(()),
        Some(var) => Err(crate::TrainError::Process(format!(
            "{var} is not 1, so candle would split matrix products over threads and results could depend on the core count: call ncap_train::process::configure() first in main, or set {} to 1",
            THREAD_VARIABLES.join(" and ")
        ))),
    }
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // glibc's `mallopt` parameters (malloc.h).
    const M_TRIM_THRESHOLD: std::os::raw::c_int = -1;
    const M_TOP_PAD: std::os::raw::c_int = -2;
    const M_MMAP_THRESHOLD: std::os::raw::c_int = -3;
    extern "C" {
        fn mallopt(param: std::os::raw::c_int, value: std::os::raw::c_int) -> std::os::raw::c_int;
    }
    for (param, value) in [
        (M_MMAP_THRESHOLD, 256 << 20),
        (M_TRIM_THRESHOLD, 1 << 30),
        (M_TOP_PAD, 64 << 20),
    ] {
        // SAFETY: `mallopt` only changes allocator tuning parameters; glibc
        // serialises it against concurrent allocations. A refusal (return 0)
        // leaves the defaults, which are correct, only slower.
        unsafe {
            mallopt(param, value);
        }
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

#[cfg(test)]
mod tests {
    /// The workspace's `.cargo/config.toml` gives test processes the
    /// variables; without them every trainer refuses to start.
    #[test]
    fn test_processes_run_candle_on_one_thread() {
        super::check().unwrap();
    }
}
