//! The stated limits on every size a file or flag can set, in one place.
//! Each is checked before anything is allocated, with an error naming the
//! field and the limit; each is far above anything the paper or this
//! project runs, and low enough that no accepted value exhausts memory.
//!
//! File sizes are limited where files are read ([`crate::files`]: configs
//! 1 MiB, weights files 64 MiB, checkpoints 1 GiB, experiment files 1 MiB).

/// Widest hidden layer of any network (a 4096² layer is 16.8 M parameters).
pub const MAX_WIDTH: usize = 4096;
/// Most hidden layers of any network.
pub const MAX_DEPTH: usize = 8;
/// Largest ES population (the paper's is 256).
pub const MAX_POPULATION: usize = 1 << 16;
/// Longest episode in control steps (1e6 steps: 8.3 h of simulated time;
/// the task's is 1000).
pub const MAX_EPISODE_STEPS: usize = 1_000_000;
/// Most episodes one evaluation or transfer point runs.
pub const MAX_EPISODES: usize = 100_000;
/// Most test episodes a trainer runs per evaluation (ES's per-generation
/// evaluation, PPO's and DDPG's tests; the paper's is 5).
pub const MAX_TEST_EPISODES: usize = 1000;
/// Most steps a trace, render or firmware-in-the-loop run records (each
/// step is kept in memory with every unit's activity).
pub const MAX_RECORD_STEPS: usize = 100_000;
/// Most worker threads.
pub const MAX_THREADS: usize = 1024;

/// `value` if it lies in `1..=max`, else the message `= value must lie in
/// 1..=max` (for the caller to prefix with the field's name).
pub fn check(value: usize, max: usize) -> Result<usize, String> {
    if (1..=max).contains(&value) {
        Ok(value)
    } else {
        Err(format!("= {value} must lie in 1..={max}"))
    }
}
