//! What every trainer's run directory shares: the error type, options, the
//! summary, seeded streams, atomic checkpoints, `weights.json`,
//! `metrics.csv`, the learning-curve plot and the progress display.
//!
//! A run directory holds `checkpoint.json` (everything needed to continue
//! exactly), `weights.json` (the current policy in the one weights-file
//! format), `metrics.csv` and `learning_curve.png`. The checkpoint is written
//! atomically first; the other files are derived from it and rewritten on
//! resume, so a kill at any moment loses at most the work since the last
//! checkpoint and never corrupts a file.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::lock::RunLock;
use crate::config::ConfigError;
use crate::episode::EpisodeError;
use crate::policy::AnyPolicy;
use crate::weights_file::{Provenance, WeightsFile, WeightsFileError};

/// File names inside a run directory.
pub const CHECKPOINT: &str = "checkpoint.json";
/// Final (and, during the run, current) policy.
pub const WEIGHTS: &str = "weights.json";
/// One row per generation (ES) or evaluation (RL).
pub const METRICS: &str = "metrics.csv";
/// Learning curve.
pub const CURVE: &str = "learning_curve.png";

/// Seeds of evaluation episodes: far from any training start seed, and the
/// same for every algorithm, so all learning curves are measured alike
/// (`ncap eval --seed 4611686018427387904 --episodes 5` reproduces them).
pub const EVAL_SEED_BASE: u64 = 1 << 62;

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Invalid configuration (nothing was run).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The process is not set up for training ([`crate::process`]).
    #[error("{0}")]
    Process(String),
    /// The simulation failed outside a training episode.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// Reading or writing the run directory.
    #[error("{path}: {message}")]
    Io {
        /// File or directory.
        path: String,
        /// What failed.
        message: String,
    },
    /// Weights file problem.
    #[error(transparent)]
    Weights(#[from] WeightsFileError),
    /// A fresh run into a directory that already holds one.
    #[error("{0} already holds a training run (checkpoint.json); use --resume {0} to continue it, or choose another --out")]
    Exists(String),
    /// A fresh run into a directory that holds other files.
    #[error(
        "{dir} is not empty (it holds {entry}); a fresh run needs a new or empty --out directory"
    )]
    NotEmpty {
        /// The directory.
        dir: String,
        /// One of its entries.
        entry: String,
    },
    /// Another process is training in the directory.
    #[error("{dir} is being trained by {holder} (lock file {dir}/.lock); wait for it, or remove the lock if that process is gone")]
    Locked {
        /// The run directory.
        dir: String,
        /// Who holds the lock.
        holder: String,
    },
    /// The evaluation of the current policy went unstable: the run cannot be trusted.
    #[error("after {at}: the policy's evaluation failed: {source}")]
    Evaluation {
        /// Where in the run (generation or env steps).
        at: String,
        /// Why.
        source: EpisodeError,
    },
    /// Another MPI rank's share of the work failed (that rank reports why).
    #[error("{at}: MPI rank {rank} failed its share of the work (its own error says why)")]
    Rank {
        /// Where in the run.
        at: String,
        /// The rank that failed.
        rank: usize,
    },
    /// MPI was asked for where it cannot be used.
    #[error("{0}")]
    Mpi(String),
    /// The autodiff library failed (a shape or internal error: a bug).
    #[error("autodiff: {0}")]
    Autodiff(String),
    /// Training diverged: parameters, a loss or an action became non-finite.
    #[error("{at}: {what} became non-finite")]
    Diverged {
        /// Where in the run (`generation 12`, `update 3`, `step 4096`).
        at: String,
        /// What diverged.
        what: &'static str,
    },
    /// A checkpoint whose parts disagree with each other or with its run's
    /// configuration (nothing was changed).
    #[error("{path}: inconsistent checkpoint: {what}")]
    Inconsistent {
        /// The checkpoint.
        path: String,
        /// What disagrees.
        what: String,
    },
    /// A worker thread could not start, or panicked.
    #[error("{0}")]
    Worker(String),
}

impl From<candle_core::Error> for TrainError {
    fn from(e: candle_core::Error) -> Self {
        TrainError::Autodiff(e.to_string())
    }
}

impl From<crate::policy::PolicyError> for TrainError {
    fn from(e: crate::policy::PolicyError) -> Self {
        TrainError::Episode(EpisodeError::Policy(e))
    }
}

impl From<crate::swimmer::TaskError> for TrainError {
    fn from(e: crate::swimmer::TaskError) -> Self {
        TrainError::Episode(EpisodeError::Task(e))
    }
}

/// A [`TrainError::Inconsistent`] for the checkpoint at `path`.
pub fn inconsistent(path: &Path, what: impl std::fmt::Display) -> TrainError {
    TrainError::Inconsistent {
        path: path.display().to_string(),
        what: what.to_string(),
    }
}

/// A [`TrainError::Io`] for `path`.
pub fn io(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// How to run (none of this changes the result).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads.
    pub threads: usize,
    /// Print a progress bar (terminal) or log lines.
    pub progress: bool,
    /// The processes the run is spread over (ES only;
    /// [`Ranks::LOCAL`](crate::ranks::Ranks::LOCAL) for one process). Rank 0 alone writes the run directory.
    pub ranks: crate::ranks::Ranks,
    /// What draws `learning_curve.png` as the run goes (none: no plot).
    /// Training does not draw: the caller, which has a plotting layer,
    /// passes one in (the CLI and the experiment runner pass
    /// `plot::learning_curve`).
    pub curve: Option<CurvePlot>,
    /// This process trains this run and no other at the same time, so the
    /// process's CPU time is the run's and the run records it
    /// ([`crate::clock`]). The experiment runner sets it for `--jobs 1`.
    pub sole_run: bool,
}

/// Draws a learning curve to a file: `(path, title, [(label, [(steps, return)])])`.
pub type CurvePlot = fn(&Path, &str, &[(&str, Vec<(f64, f64)>)]) -> Result<(), String>;

/// A finished run.
#[derive(Debug, Clone)]
pub struct TrainSummary {
    /// The run directory.
    pub dir: PathBuf,
    /// What was done, e.g. `195 generations` or `1220 updates`.
    pub progress: String,
    /// Generations (ES) or updates (RL) completed.
    pub generations: usize,
    /// Training environment steps.
    pub env_steps: u64,
    /// Final evaluation return.
    pub final_return: f64,
    /// The trained raw parameters.
    pub theta: Vec<f32>,
    /// ES under an MPI launcher, on the root rank and without `--quiet`:
    /// what the generations cost (the command prints it for
    /// `scripts/bench-mpi.sh` and the scaling model).
    pub mpi: Option<MpiTiming>,
}

/// The cost of an ES run's generations over MPI ranks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpiTiming {
    /// Ranks in the job.
    pub ranks: usize,
    /// Wall seconds per generation.
    pub seconds_per_generation: f64,
    /// Environment steps per wall second.
    pub env_steps_per_second: f64,
    /// Seconds per generation spent waiting for the slowest rank.
    pub waiting_per_generation: f64,
    /// Seconds per generation spent exchanging returns.
    pub exchanging_per_generation: f64,
}

/// Mix a seed with two indices into an independent stream seed (the
/// simulator's, which the episode streams also use).
pub use crate::swimmer::derive_seed;

/// The git revision this binary was built from (`-dirty` if the tree had
/// uncommitted changes), recorded by the build script; `None` outside git.
pub fn git_revision() -> Option<String> {
    let rev = env!("NCAP_GIT_REVISION");
    (!rev.is_empty()).then(|| rev.to_owned())
}

/// Lock `dir` for training (see [`super::lock`]); fails at once, naming the
/// holder, if another process trains there.
pub fn lock(dir: &Path) -> Result<RunLock, TrainError> {
    if !dir.is_dir() {
        return Err(io(dir, "no such run directory"));
    }
    match super::lock::lock_for_training(dir) {
        Ok(Ok(l)) => {
            remove_stale_temporaries(dir);
            Ok(l)
        }
        Ok(Err(holder)) => Err(TrainError::Locked {
            dir: dir.display().to_string(),
            holder,
        }),
        Err(e) => Err(io(dir, e)),
    }
}

/// Remove the temporaries a killed writer left beside the run's outputs.
/// Called with the lock held, so no live writer owns them.
fn remove_stale_temporaries(dir: &Path) {
    const OUTPUTS: [&str; 5] = [CHECKPOINT, WEIGHTS, METRICS, CURVE, "final.json"];
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if OUTPUTS
            .iter()
            .any(|t| crate::atomic::is_temporary_of(&name, t))
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Create and lock `dir` for a fresh run; refuse one that already holds a
/// run or anything else, so a fresh run never overwrites files.
///
/// `before_first_checkpoint` names the files the trainer creates before
/// its first checkpoint (DDPG's empty action log). A run killed in that
/// window left a directory that no command accepted (no checkpoint to
/// resume, and not empty); such a file, when it is an empty regular file
/// (not a link), is removed and the fresh run goes ahead. Anything else
/// is still refused by name.
pub fn create_fresh(dir: &Path, before_first_checkpoint: &[&str]) -> Result<RunLock, TrainError> {
    // A regular file (or anything but a directory) there would only get
    // the OS's "File exists" from create_dir_all.
    if std::fs::metadata(dir).is_ok_and(|m| !m.is_dir()) {
        return Err(io(
            dir,
            "exists and is not a directory: --out names the directory a run writes into",
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let held = lock(dir)?;
    if dir.join(CHECKPOINT).exists() {
        return Err(TrainError::Exists(dir.display().to_string()));
    }
    for name in before_first_checkpoint {
        let path = dir.join(name);
        let empty_file =
            std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file() && m.len() == 0);
        if empty_file {
            std::fs::remove_file(&path).map_err(|e| io(&path, e))?;
        }
    }
    let entries = std::fs::read_dir(dir).map_err(|e| io(dir, e))?;
    for entry in entries {
        let name = entry.map_err(|e| io(dir, e))?.file_name();
        if name != super::lock::LOCK {
            return Err(TrainError::NotEmpty {
                dir: dir.display().to_string(),
                entry: name.to_string_lossy().into_owned(),
            });
        }
    }
    Ok(held)
}

/// The checkpoint field holding [`checksum`] of the rest.
const CHECKSUM: &str = "checksum";

/// CRC-32 of a checkpoint's content: its JSON without the checksum field,
/// written canonically (object keys sorted, floats in shortest round-trip
/// form), so the value does not depend on how the file was formatted. It
/// catches truncation, flipped bits and hand edits; it is not a signature.
fn checksum(content: &serde_json::Value) -> String {
    format!(
        "crc32:{:08x}",
        crc32fast::hash(content.to_string().as_bytes())
    )
}

/// Write the checkpoint atomically, with its checksum.
pub fn write_checkpoint<T: Serialize>(dir: &Path, ckpt: &T) -> Result<(), TrainError> {
    let path = dir.join(CHECKPOINT);
    let mut value = serde_json::to_value(ckpt).map_err(|e| io(&path, e))?;
    let sum = checksum(&value);
    let serde_json::Value::Object(fields) = &mut value else {
        return Err(io(&path, "a checkpoint must serialise as an object"));
    };
    fields.insert(CHECKSUM.into(), sum.into());
    crate::atomic::write(&path, value.to_string().as_bytes()).map_err(|e| io(&path, e))
}

/// Read a checkpoint and check its `format` field is `format`.
pub fn read_checkpoint<T: DeserializeOwned>(
    dir: &Path,
    format: &str,
    found_format: impl Fn(&T) -> &str,
) -> Result<T, TrainError> {
    let path = dir.join(CHECKPOINT);
    let text = crate::files::read_run_text(&path, crate::files::CHECKPOINT_LIMIT)
        .map_err(|e| io(&path, e))?;
    parse_checkpoint(&text, &path, format, found_format)
}

/// Parse checkpoint text read from `path` (named in errors): its checksum,
/// its `format`, then its fields.
pub fn parse_checkpoint<T: DeserializeOwned>(
    text: &str,
    path: &Path,
    format: &str,
    found_format: impl Fn(&T) -> &str,
) -> Result<T, TrainError> {
    let path = path.to_path_buf();
    // Name the format first: resuming a PPO run with `train ddpg` should
    // say so, not complain about a missing field.
    let mut probe: serde_json::Value =
        serde_json::from_str(text).map_err(|e| io(&path, format!("malformed checkpoint: {e}")))?;
    // Checkpoints written before checksums existed have none and are
    // accepted; one that has a checksum must match it.
    if let Some(recorded) = probe.as_object_mut().and_then(|o| o.remove(CHECKSUM)) {
        let actual = checksum(&probe);
        if recorded.as_str() != Some(actual.as_str()) {
            return Err(io(
                &path,
                format!(
                    "checkpoint is corrupt or was edited: checksum {recorded} recorded, {actual} computed; nothing was changed"
                ),
            ));
        }
    }
    let found = probe.get("format").and_then(|f| f.as_str()).unwrap_or("");
    if found != format {
        return Err(io(
            &path,
            format!("not a {format} checkpoint (format {found:?})"),
        ));
    }
    let ckpt: T = serde_path_to_error::deserialize(probe).map_err(|e| {
        io(
            &path,
            format!("malformed checkpoint: field `{}`: {}", e.path(), e.inner()),
        )
    })?;
    debug_assert_eq!(found_format(&ckpt), format);
    Ok(ckpt)
}

/// The provenance recorded in a run's weights file.
pub fn provenance(
    algorithm: &str,
    command: &str,
    seed: u64,
    git_revision: &Option<String>,
    config: &impl Serialize,
) -> Provenance {
    Provenance {
        algorithm: Some(algorithm.into()),
        command: command.to_owned(),
        seed: Some(seed),
        git_revision: git_revision.clone(),
        config: serde_json::to_value(config).unwrap_or_default(),
    }
}

/// Write `weights.json` for a policy trained on `task`.
pub fn write_weights(
    dir: &Path,
    policy: &AnyPolicy,
    task: crate::swimmer::Task,
    provenance: Provenance,
) -> Result<(), TrainError> {
    WeightsFile::from_policy(policy, task, provenance).write(&dir.join(WEIGHTS))?;
    Ok(())
}

/// Draw `learning_curve.png` with `plot` (a trainer calls this only when
/// its caller gave one, so it builds the series only then).
pub fn write_curve(
    plot: CurvePlot,
    dir: &Path,
    title: &str,
    series: &[(&str, Vec<(f64, f64)>)],
) -> Result<(), TrainError> {
    let path = dir.join(CURVE);
    plot(&path, title, series).map_err(|e| io(&path, e))
}

/// Serde for an `f64` that may be NaN (a metric with nothing to average):
/// JSON has no NaN, so it is written as `null` and read back as NaN, and a
/// checkpoint holding it still resumes.
pub mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Write NaN as `null`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_nan() {
            s.serialize_none()
        } else {
            s.serialize_f64(*v)
        }
    }

    /// Read `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// A progress bar on a terminal, plain log lines otherwise (both on stderr).
pub struct Progress {
    enabled: bool,
    tty: bool,
    unit: &'static str,
    total: u64,
    start_done: u64,
    start: Instant,
}

impl Progress {
    /// Progress over `total` units (generations, env steps), `done` already.
    pub fn new(enabled: bool, unit: &'static str, total: u64, done: u64) -> Self {
        Progress {
            enabled,
            tty: std::io::stderr().is_terminal(),
            unit,
            total,
            start_done: done,
            start: Instant::now(),
        }
    }

    /// Report `done` units, `env_steps` training steps so far in this
    /// session (for the rate), the latest test return and extra fields.
    pub fn update(&mut self, done: u64, session_env_steps: u64, eval_return: f64, extra: &str) {
        if !self.enabled {
            return;
        }
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = session_env_steps as f64 / secs;
        let advanced = done.saturating_sub(self.start_done).max(1) as f64;
        let eta = self.total.saturating_sub(done) as f64 * secs / advanced;
        if self.tty {
            let width = 30;
            let filled = (width as u64 * done / self.total.max(1)).min(width as u64) as usize;
            eprint!(
                "\r[{}{}] {} {done}/{} | return {eval_return:7.2} | {rate:6.0} steps/s | ETA {eta:5.0} s {extra}",
                "#".repeat(filled),
                "-".repeat(width - filled),
                self.unit,
                self.total,
            );
        } else {
            eprintln!(
                "{} {done}/{} eval_return {eval_return:.3} steps/s {rate:.0} eta_s {eta:.0} {extra}",
                self.unit, self.total
            );
        }
    }

    /// End the bar's line.
    pub fn finish(&self) {
        if self.enabled && self.tty {
            eprintln!();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ() {
        let a = derive_seed(0, 1, 0);
        assert_ne!(a, derive_seed(0, 1, 1));
        assert_ne!(a, derive_seed(0, 2, 0));
        assert_ne!(a, derive_seed(1, 1, 0));
        assert_eq!(a, derive_seed(0, 1, 0));
    }
}
