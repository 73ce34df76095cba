//! The run lifecycle every trainer shares, around an algorithm's own loop.
//!
//! A training algorithm ([`crate::es`], [`crate::rl::ppo`],
//! [`crate::rl::ddpg`]) implements [`Trainer`]: its checkpoint, the checks a
//! checkpoint read back must pass, and its loop of rollouts and updates.
//! Everything around the loop is here, written once:
//!
//! * a fresh start ([`train`]): every MPI rank agrees with rank 0 on the
//!   configuration, rank 0 creates and locks the run directory, refusing
//!   one that holds anything, and writes the first checkpoint;
//! * a resume ([`resume`]): the ranks agree it is a resume, rank 0 locks
//!   the directory, reads the checkpoint (its checksum and format checked)
//!   and hands its text to the other ranks, and the algorithm checks that
//!   it agrees with itself before a step is taken;
//! * the outputs derived from a checkpoint ([`write_outputs`]):
//!   `weights.json` with its provenance, `metrics.csv` from the
//!   algorithm's one row type ([`crate::metrics`]) and the learning curve.
//!
//! The loop itself (when to test, when to checkpoint) stays in the
//! algorithm's file, since that is where the algorithms differ: ES
//! checkpoints every generation, PPO after each update's critic joins,
//! DDPG every epoch with its action log. A new trainer is its algorithm
//! file, implementing this trait, plus the line that names it to the
//! command and the grids.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::config::Valid;
use crate::policy::AnyPolicy;
use crate::run::{self, io, CurvePlot, RunOptions, TrainError, TrainSummary};
use crate::swimmer::Task;

/// What a checkpoint records about its run, for the outputs.
#[derive(Debug)]
pub struct Record<'a, T: Trainer + ?Sized> {
    /// Its `format` field.
    pub format: &'a str,
    /// The command that started the run.
    pub command: &'a str,
    /// The git revision that started it.
    pub git_revision: &'a Option<String>,
    /// The configuration.
    pub config: &'a T::Config,
    /// The run's seed.
    pub seed: u64,
    /// The task trained.
    pub task: Task,
    /// The metrics rows so far.
    pub metrics: &'a [T::Row],
}

/// A learning curve's title and series, `(label, [(env steps, return)])`.
pub type Curves = (String, Vec<(&'static str, Vec<(f64, f64)>)>);

/// A training algorithm, as the shared lifecycle drives it.
pub trait Trainer {
    /// Its name in provenance, on the command line and in grids.
    const NAME: &'static str;
    /// The `format` field of its checkpoints.
    const CHECKPOINT_FORMAT: &'static str;
    /// Files it creates before its first checkpoint ([`run::create_fresh`]).
    const RUN_FILES: &'static [&'static str] = &[];
    /// Whether one run spreads over MPI ranks ([`RunOptions::ranks`]);
    /// a trainer that does not trains in one process.
    const MPI: bool = false;

    /// A line about it for the command's help.
    const ABOUT: &'static str;
    /// Its settings flags, table by table ([`crate::flags`]).
    const FLAGS: &'static [&'static [crate::flags::Flag]];

    /// Its configuration (validated before it gets here).
    type Config: Serialize
        + DeserializeOwned
        + Default
        + Clone
        + PartialEq
        + std::fmt::Debug
        + 'static;
    /// Everything needed to continue a run exactly.
    type Checkpoint: Serialize + DeserializeOwned + 'static;
    /// One row of `metrics.csv`.
    type Row: Serialize + DeserializeOwned + 'static;
    /// What the current policy is built with (networks, the base policy):
    /// made once from the configuration by the loop.
    type Nets;

    /// `config` if it passes its checks.
    fn validated(config: Self::Config) -> Result<Valid<Self::Config>, crate::config::ConfigError>;

    /// The MLP this algorithm's baseline trains when `--policy mlp` says
    /// no more (the paper's, which differ by algorithm).
    fn default_mlp() -> crate::config::PolicyConfig;

    /// The deterministic policy a run of `config` starts from, before any
    /// update (what a grid's `final.json` reports as the initial return).
    fn initial_policy(config: &Self::Config) -> Result<AnyPolicy, TrainError>;

    /// A configuration as a checkpoint or a weights file stored it (older
    /// runs' forms included), typed.
    fn read_config(stored: serde_json::Value) -> Result<Self::Config, serde_json::Error> {
        serde_json::from_value(stored)
    }

    /// How a run of `config` tests the policy that draws its curve.
    fn test_description(config: &Self::Config) -> String;

    /// Checks before anything is created (process-wide settings).
    fn preflight() -> Result<(), TrainError> {
        Ok(())
    }

    /// The checkpoint of a run of `config` before its first step.
    fn fresh(config: Self::Config, command: String) -> Result<Self::Checkpoint, TrainError>;

    /// Create the files named in [`Self::RUN_FILES`] (rank 0, fresh runs).
    fn create_run_files(_dir: &Path) -> Result<(), TrainError> {
        Ok(())
    }

    /// A checkpoint read back from `path` must agree with itself and with
    /// its configuration; the error says what does not.
    fn check(ckpt: &Self::Checkpoint, path: &Path) -> Result<(), TrainError>;

    /// The algorithm: rollouts and updates from `ckpt` to the end of the
    /// run, checkpointing as it goes (the same for a fresh and a resumed
    /// run, so a resume continues exactly).
    fn run(
        ckpt: Self::Checkpoint,
        dir: &Path,
        opts: &RunOptions,
    ) -> Result<TrainSummary, TrainError>;

    /// What the checkpoint records about the run.
    fn record(ckpt: &Self::Checkpoint) -> Record<'_, Self>;

    /// The checkpoint's current policy.
    fn policy(ckpt: &Self::Checkpoint, nets: &Self::Nets) -> Result<AnyPolicy, TrainError>;

    /// The learning curve of `ckpt`, whose policy is `policy`.
    fn curves(ckpt: &Self::Checkpoint, policy: &AnyPolicy) -> Curves;
}

/// Start a fresh run of `T` in `dir` (which must not already hold one).
pub fn train<T: Trainer>(
    config: Valid<T::Config>,
    dir: &Path,
    command: String,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    let config = config.into_inner();
    T::preflight()?;
    agree_with_root(
        opts,
        &RankStart {
            mode: "fresh".into(),
            config: Some(
                serde_json::to_value(&config).map_err(|e| TrainError::Mpi(e.to_string()))?,
            ),
        },
    )?;
    // Rank 0 alone owns the run directory; the others hold everything in
    // memory (on a cluster they may not even see the directory).
    let root = opts.ranks.is_root();
    let _lock = if root {
        Some(run::create_fresh(dir, T::RUN_FILES)?)
    } else {
        None
    };
    let ckpt = T::fresh(config, command)?;
    if root {
        T::create_run_files(dir)?;
        run::write_checkpoint(dir, &ckpt)?;
    }
    T::run(ckpt, dir, opts)
}

/// Continue the run of `T` in `dir` from its last checkpoint.
pub fn resume<T: Trainer>(dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    T::preflight()?;
    agree_with_root(
        opts,
        &RankStart {
            mode: "resume".into(),
            config: None,
        },
    )?;
    let path = dir.join(run::CHECKPOINT);
    // Rank 0 reads the checkpoint and sends its text to the others, so a
    // resume works with any number of ranks, whatever wrote it.
    let (_lock, text) = if opts.ranks.is_root() {
        let lock = run::lock(dir)?;
        let text = crate::files::read_run_text(&path, crate::files::CHECKPOINT_LIMIT)
            .map_err(|e| io(&path, e))?;
        (Some(lock), opts.ranks.broadcast(text.into_bytes()))
    } else {
        (None, opts.ranks.broadcast(Vec::new()))
    };
    let text = String::from_utf8(text).map_err(|_| io(&path, "checkpoint is not UTF-8"))?;
    let ckpt: T::Checkpoint =
        run::parse_checkpoint(&text, &path, T::CHECKPOINT_FORMAT, format_of::<T>)?;
    T::check(&ckpt, &path)?;
    T::run(ckpt, dir, opts)
}

/// The `format` field `ckpt` holds.
fn format_of<T: Trainer>(ckpt: &T::Checkpoint) -> &str {
    T::record(ckpt).format
}

/// Write the outputs derived from `ckpt`: `weights.json`, `metrics.csv`
/// and, given a plotter, `learning_curve.png`. The checkpoint is written
/// first, so a kill in between only means these are rewritten on resume.
pub fn write_outputs<T: Trainer>(
    dir: &Path,
    ckpt: &T::Checkpoint,
    nets: &T::Nets,
    plot: Option<CurvePlot>,
) -> Result<(), TrainError> {
    let r = T::record(ckpt);
    let policy = T::policy(ckpt, nets)?;
    let provenance = run::provenance(T::NAME, r.command, r.seed, r.git_revision, r.config);
    run::write_weights(dir, &policy, r.task, provenance)?;
    let path = dir.join(run::METRICS);
    let text = crate::metrics::csv(r.metrics).map_err(|e| io(&path, e))?;
    crate::atomic::write(&path, text.as_bytes()).map_err(|e| io(&path, e))?;
    if let Some(plot) = plot {
        let (title, series) = T::curves(ckpt, &policy);
        run::write_curve(plot, dir, &title, &series)?;
    }
    Ok(())
}

/// How a rank was started: what every rank must share with rank 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RankStart {
    /// `fresh` or `resume`.
    mode: String,
    /// The validated configuration of a fresh run (a resumed one takes
    /// rank 0's checkpoint).
    config: Option<serde_json::Value>,
}

/// Before any other collective, every rank checks that it runs rank 0's
/// run: the same kind of start and, for a fresh run, the same validated
/// configuration. A rank started otherwise (another `--generations`,
/// `--seed` or `--sigma`, a fresh run beside a resume, another population)
/// would hang a collective or train weights under another run's label; the
/// whole job fails instead. Every rank learns why, so whichever rank
/// reports first (and ends the job) names the first differing field.
fn agree_with_root(opts: &RunOptions, mine: &RankStart) -> Result<(), TrainError> {
    let ranks = &opts.ranks;
    if ranks.size() == 1 {
        return Ok(());
    }
    let rank = ranks.rank();
    let text = serde_json::to_vec(mine).map_err(|e| TrainError::Mpi(e.to_string()))?;
    let root: Option<RankStart> = serde_json::from_slice(&ranks.broadcast(text)).ok();
    let here = match &root {
        None => Some("rank 0's start could not be read".to_string()),
        Some(r) if r.mode != mine.mode => Some(format!(
            "rank {rank} was started to {} the run, rank 0 to {} it",
            mine.mode, r.mode
        )),
        Some(r) => match (&r.config, &mine.config) {
            (Some(a), Some(b)) => {
                crate::config::first_difference(a, b, "").map(|(field, root_value, mine_value)| {
                    format!("{field} is {mine_value} on rank {rank} and {root_value} on rank 0")
                })
            }
            _ => None,
        },
    };
    let reasons = ranks.all_gather_text(here.as_deref().unwrap_or(""));
    match reasons.iter().enumerate().find(|(_, why)| !why.is_empty()) {
        Some((other, why)) => Err(TrainError::Mpi(format!(
            "MPI rank {other} does not run rank 0's run: {why}"
        ))),
        None => Ok(()),
    }
}
