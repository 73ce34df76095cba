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

/// Bytes one saved number takes at most in the JSON a trainer writes (an
/// f32 or f64 written shortest-round-trip, a sign, an exponent, a comma
/// and the indentation of a pretty-printed file).
pub const SAVED_NUMBER_BYTES: u64 = 32;
/// Bytes one metrics row takes at most in a checkpoint.
pub const METRICS_ROW_BYTES: u64 = 1024;
/// Most memory a run's parameter- and replay-sized buffers may take (this
/// machine has 24 GiB; the paper's largest run needs a few hundred MB).
pub const MAX_TRAINING_MEMORY: u64 = 8 << 30;
/// Largest DDPG action log read back on resume (4 bytes per joint per step).
pub const ACTIONS_LIMIT: u64 = 16 << 30;

/// Check MLP hidden widths: 1..=[`MAX_DEPTH`] layers of 1..=[`MAX_WIDTH`]
/// units. The message follows the field's name (`= [0] needs …`).
pub fn check_widths(widths: &[usize]) -> Result<(), String> {
    if widths.is_empty()
        || widths.len() > MAX_DEPTH
        || widths.iter().any(|&w| w == 0 || w > MAX_WIDTH)
    {
        return Err(format!(
            "= {widths:?} needs 1..={MAX_DEPTH} widths in 1..={MAX_WIDTH}"
        ));
    }
    Ok(())
}

/// What a run will write and hold, estimated before it starts, so that a
/// configuration whose outputs the tools could not read back, or whose
/// buffers would not fit, is refused up front with the estimate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunFootprint {
    /// Numbers in the weights file (the delivered policy's parameters).
    pub weights_numbers: u64,
    /// Numbers in the checkpoint (networks, optimiser moments, episode in progress).
    pub checkpoint_numbers: u64,
    /// Metrics rows kept in the checkpoint.
    pub metrics_rows: u64,
    /// Bytes of parameter- and replay-sized buffers in memory.
    pub memory_bytes: u64,
    /// Bytes of DDPG's action log.
    pub action_log_bytes: u64,
}

impl RunFootprint {
    /// `Err((field, message))` naming the first limit the run would pass:
    /// the limits are the readers' own ([`crate::files`]), so whatever a
    /// trainer accepts, `eval` and `--resume` read back.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
        let weights = self.weights_numbers.saturating_mul(SAVED_NUMBER_BYTES);
        if weights > crate::files::WEIGHTS_LIMIT {
            return Err((
                "policy",
                format!(
                    "{} parameters write a weights file of about {:.0} MiB, above the {:.0} MiB the weights reader takes",
                    self.weights_numbers,
                    mib(weights),
                    mib(crate::files::WEIGHTS_LIMIT)
                ),
            ));
        }
        let checkpoint = self
            .checkpoint_numbers
            .saturating_mul(SAVED_NUMBER_BYTES)
            .saturating_add(self.metrics_rows.saturating_mul(METRICS_ROW_BYTES));
        if checkpoint > crate::files::CHECKPOINT_LIMIT {
            return Err((
                "policy",
                format!(
                    "the checkpoint would be about {:.0} MiB ({} numbers, {} metrics rows), above the {:.0} MiB that --resume reads",
                    mib(checkpoint),
                    self.checkpoint_numbers,
                    self.metrics_rows,
                    mib(crate::files::CHECKPOINT_LIMIT)
                ),
            ));
        }
        if self.memory_bytes > MAX_TRAINING_MEMORY {
            return Err((
                "policy",
                format!(
                    "the run would hold about {:.0} MiB of buffers, above the limit of {:.0} MiB",
                    mib(self.memory_bytes),
                    mib(MAX_TRAINING_MEMORY)
                ),
            ));
        }
        if self.action_log_bytes > ACTIONS_LIMIT {
            return Err((
                "env-steps",
                format!(
                    "the action log would be about {:.0} MiB, above the {:.0} MiB a resume reads back",
                    mib(self.action_log_bytes),
                    mib(ACTIONS_LIMIT)
                ),
            ));
        }
        Ok(())
    }
}

/// `value` if it lies in `1..=max`, else the message `= value must lie in
/// 1..=max` (for the caller to prefix with the field's name).
pub fn check(value: usize, max: usize) -> Result<usize, String> {
    if (1..=max).contains(&value) {
        Ok(value)
    } else {
        Err(format!("= {value} must lie in 1..={max}"))
    }
}
