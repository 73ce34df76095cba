//! `ncap experiment run`: train every (cell, seed) of an experiment that is
//! not done yet.
//!
//! * A run directory with `final.json` is done and never rerun; one with a
//!   checkpoint is resumed by its trainer (so `kill -9` loses at most the
//!   work since the trainer's last checkpoint); others start fresh.
//! * `--shard i/k` takes the items whose index in the grid (cells in file
//!   order, seeds in order within each cell) is `i` mod `k`, so k processes
//!   or machines split a grid without talking to each other.
//! * Each run directory is held by a lock file (`.lock`, created
//!   exclusively, holding host and pid) while it trains, so two processes
//!   given overlapping work never train the same run; a lock left by a
//!   dead process on this host is taken over. Every file is written
//!   atomically, so shards sharing a results directory never corrupt it.
//! * `--jobs J` trains J runs at once, each with `--threads T`; results do
//!   not depend on either (the trainers are deterministic for any thread
//!   count).
//! * When a run finishes, its policy is evaluated on episodes with seeds
//!   0..10 (and at the transfer joint counts, for NCAP), `final.json` is
//!   written, and the checkpoint (and DDPG's action log) is removed: the
//!   report needs only `metrics.csv`, `weights.json` and `final.json`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{Experiment, ExperimentError, RunConfig};
use crate::eval::{self, EvalConfig};
use crate::policy::AnyPolicy;
use crate::swimmer::EPISODE_STEPS;
use crate::train::{self, RunOptions, TrainError};
use crate::weights_file::WeightsFile;

/// The file that marks a run done.
pub const FINAL: &str = "final.json";

/// What a finished run records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedResult {
    /// The cell.
    pub cell: String,
    /// The seed.
    pub seed: u64,
    /// The trainer.
    pub algorithm: super::Algorithm,
    /// Trainable parameters of the delivered policy.
    pub params: usize,
    /// Training environment steps.
    pub env_steps: u64,
    /// Wall time of the training, s (summed over resumed sessions).
    pub wall_seconds: f64,
    /// CPU time of the training, s, where every session counted it (one
    /// run per process: `--jobs 1`; absent otherwise and in results written
    /// before stop 27). The core-seconds the compute table adds up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// Returns of the final evaluation's episodes (seeds 0, 1, …) at the trained joint count.
    pub returns: Vec<f64>,
    /// Their mean.
    pub mean_return: f64,
    /// Zero-shot transfer: `(joints, mean return over the same episodes)`.
    #[serde(default)]
    pub transfer: Vec<(usize, f64)>,
    /// Returns of the same episodes at the run's initial weights, before
    /// any update (absent in results written before stop 19; `ncap
    /// experiment run` adds them to a done run that lacks them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_returns: Option<Vec<f64>>,
    /// Their mean.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_mean_return: Option<f64>,
}

impl SeedResult {
    /// Check that this is the `final.json` of `cell`'s seed `seed` whose
    /// curve ends at `last_steps`: the names match, every return is a
    /// finite episode return (0 to `max_return`), each mean is the mean of
    /// its returns, the CPU time (if any) is a time, and the steps are the
    /// curve's. A hand-edited or
    /// misplaced file is refused, naming what disagrees, before it enters
    /// any statistic.
    pub fn check(
        &self,
        cell: &str,
        seed: u64,
        last_steps: Option<f64>,
        max_return: f64,
    ) -> Result<(), String> {
        if self.cell != cell || self.seed != seed {
            return Err(format!(
                "records cell {:?} seed {}, but lies in cell {cell:?} seed {seed}",
                self.cell, self.seed
            ));
        }
        let check_mean = |what: &str, returns: &[f64], mean: f64| -> Result<(), String> {
            if returns.is_empty()
                || returns
                    .iter()
                    .any(|r| !r.is_finite() || *r < 0.0 || *r > max_return)
            {
                return Err(format!(
                    "{what}: every return must be finite and in [0, {max_return}]"
                ));
            }
            let m = returns.iter().sum::<f64>() / returns.len() as f64;
            if !mean.is_finite() || (m - mean).abs() > 1e-9 * m.abs().max(1.0) {
                return Err(format!(
                    "{what}: the recorded mean {mean} is not the mean of its returns ({m})"
                ));
            }
            Ok(())
        };
        check_mean("returns", &self.returns, self.mean_return)?;
        match (&self.initial_returns, self.initial_mean_return) {
            (Some(r), Some(m)) => check_mean("initial_returns", r, m)?,
            (None, None) => {}
            _ => return Err("initial_returns and initial_mean_return come together".into()),
        }
        if self.transfer.iter().any(|t| !t.1.is_finite()) {
            return Err("transfer: a mean return is not finite".into());
        }
        if self
            .cpu_seconds
            .is_some_and(|c| !(c.is_finite() && c >= 0.0))
        {
            return Err("cpu_seconds must be a finite, non-negative time".into());
        }
        if let Some(x) = last_steps {
            if x != self.env_steps as f64 {
                return Err(format!(
                    "records {} env steps, its metrics.csv ends at {x}",
                    self.env_steps
                ));
            }
        }
        Ok(())
    }
}

/// `i/k`: this process takes grid items `i`, `i + k`, ….
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Index, `0 ≤ index < count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let (a, b) = s
            .split_once('/')
            .ok_or_else(|| format!("{s:?}: write the shard as i/k"))?;
        let (index, count): (usize, usize) = (
            a.trim()
                .parse()
                .map_err(|_| format!("{s:?}: bad shard index"))?,
            b.trim()
                .parse()
                .map_err(|_| format!("{s:?}: bad shard count"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("{s:?}: need 0 <= i < k"));
        }
        if count > MAX_SHARDS {
            return Err(format!("{s:?}: at most {MAX_SHARDS} shards"));
        }
        Ok(Shard { index, count })
    }
}

/// The most shards a grid is split into (a grid holds far fewer items).
pub const MAX_SHARDS: usize = 1 << 20;

impl Shard {
    /// Part `part` of `parts` of this shard (MPI ranks within a process's
    /// shard): the items `index + count·part` modulo `count·parts`, so the
    /// parts together take exactly this shard's items. Checked: a count
    /// that would overflow is an error, never a wrapped, wrong split.
    pub fn split(self, part: usize, parts: usize) -> Result<Shard, String> {
        let count = self
            .count
            .checked_mul(parts)
            .filter(|&c| c <= MAX_SHARDS && part < parts)
            .ok_or_else(|| {
                format!(
                    "shard {}/{} over {parts} ranks: more than {MAX_SHARDS} shards",
                    self.index, self.count
                )
            })?;
        let index = self
            .count
            .checked_mul(part)
            .and_then(|x| x.checked_add(self.index))
            .ok_or_else(|| "shard index overflows".to_string())?;
        Ok(Shard { index, count })
    }
}

/// How to run a grid.
#[derive(Debug, Clone)]
pub struct RunGrid {
    /// The budget's name.
    pub budget: String,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// This process's share.
    pub shard: Shard,
    /// Runs at once.
    pub jobs: usize,
    /// Threads per run.
    pub threads: usize,
    /// Results directory (holding `<budget>/<cell>/seed-<s>/`).
    pub results: PathBuf,
    /// Print a line per finished run.
    pub progress: bool,
    /// The command line, recorded in each run's provenance.
    pub command: String,
    /// Only these cells (all when `None`); the shard split is over the
    /// whole grid, so it is the same whichever cells are selected.
    pub cells: Option<Vec<String>>,
}

/// What a grid run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GridSummary {
    /// Items in this shard.
    pub items: usize,
    /// Already done before this call.
    pub already_done: usize,
    /// Trained now.
    pub trained: usize,
    /// Held by another live process (skipped).
    pub busy: usize,
}

/// One (cell, seed) of the grid.
#[derive(Debug, Clone)]
struct Item {
    cell: String,
    seed: u64,
    dir: PathBuf,
    config: RunConfig,
}

/// The grid items of this shard, in grid order.
fn items(exp: &Experiment, grid: &RunGrid) -> Result<Vec<Item>, ExperimentError> {
    if let Some(cells) = &grid.cells {
        if let Some(unknown) = cells.iter().find(|c| exp.cell(c).is_none()) {
            return Err(ExperimentError::Invalid {
                experiment: exp.name.clone(),
                message: format!(
                    "--cells: no cell {unknown:?} (cells: {})",
                    exp.cells
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
    }
    let shared = grid.cells.iter().flatten().find_map(|name| {
        exp.cell(name)
            .and_then(|c| c.runs_of.as_ref().map(|other| (name, other)))
    });
    if let Some((name, other)) = shared {
        return Err(ExperimentError::Invalid {
            experiment: exp.name.clone(),
            message: format!("--cells {name}: its runs are grid {other}'s; run them there"),
        });
    }
    let mut all = Vec::new();
    // A cell whose runs are another grid's is that grid's runner's work;
    // it keeps its place in the index order, so shards split the rest as
    // before the cell was shared.
    for cell in &exp.cells {
        for &seed in &grid.seeds {
            let config = exp
                .run_config(cell, &grid.budget, seed)
                .map_err(|message| ExperimentError::Invalid {
                    experiment: exp.name.clone(),
                    message: format!("cell {}: {message}", cell.name),
                })?;
            all.push(Item {
                cell: cell.name.clone(),
                seed,
                dir: exp.run_dir(&grid.results, &grid.budget, &cell.name, seed),
                config,
            });
        }
    }
    Ok(all
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % grid.shard.count == grid.shard.index)
        .map(|(_, it)| it)
        .filter(|it| exp.cell(&it.cell).is_some_and(|c| c.runs_of.is_none()))
        .filter(|it| {
            grid.cells
                .as_ref()
                .is_none_or(|cells| cells.contains(&it.cell))
        })
        .collect())
}

/// Whether a run is done.
pub fn is_done(dir: &Path) -> bool {
    dir.join(FINAL).is_file()
}

/// The files of a run directory that the runner and the trainers write,
/// by name: the only ones the runner ever removes.
const RUN_FILES: [&str; 6] = [
    train::run::CHECKPOINT,
    train::run::METRICS,
    train::run::WEIGHTS,
    train::run::CURVE,
    train::rl::ddpg::ACTIONS,
    FINAL,
];

/// Whether `name` is one of [`RUN_FILES`] or an atomic write's temporary
/// of one ([`crate::atomic`]).
fn is_run_file(name: &str) -> bool {
    RUN_FILES.contains(&name)
        || RUN_FILES
            .iter()
            .any(|f| crate::atomic::is_temporary_of(name, f))
}

/// Refuse a seed directory the runner must not write into: one that is a
/// symbolic link (whatever it points to is not this grid's), or that is not
/// a directory.
fn check_run_dir(dir: &Path) -> Result<(), ExperimentError> {
    let refuse = |message: &str| ExperimentError::File {
        path: dir.display().to_string(),
        message: message.into(),
    };
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() => Err(refuse(
            "is a symbolic link: the runner never writes or deletes through one (make it a plain directory)",
        )),
        Ok(m) if !m.is_dir() => Err(refuse("is not a directory")),
        _ => Ok(()),
    }
}

/// Before a fresh start, remove what an earlier attempt of this run left
/// (a run killed before its first checkpoint), by name: the files of
/// [`RUN_FILES`] and their temporaries, never following a link. Anything
/// else in the directory (a user's notes, a link, a subdirectory) is
/// refused, naming it, before anything is removed.
fn clear_run_files(dir: &Path) -> Result<(), ExperimentError> {
    check_run_dir(dir)?;
    let file_err = |path: &Path, message: String| ExperimentError::File {
        path: path.display().to_string(),
        message,
    };
    let mut remove = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| file_err(dir, e.to_string()))?;
    for entry in entries {
        let entry = entry.map_err(|e| file_err(dir, e.to_string()))?;
        let name = entry.file_name();
        if name == train::lock::LOCK {
            continue;
        }
        let path = entry.path();
        // `file_type` of a directory entry does not follow links.
        let kind = entry
            .file_type()
            .map_err(|e| file_err(&path, e.to_string()))?;
        let ours = name.to_str().is_some_and(is_run_file);
        if !(ours && kind.is_file()) {
            return Err(file_err(
                &path,
                "is not a file this grid writes; the run directory must hold only the \
                 runner's and trainer's files, so nothing was removed (move it elsewhere)"
                    .into(),
            ));
        }
        remove.push(path);
    }
    for path in remove {
        std::fs::remove_file(&path).map_err(|e| file_err(&path, e.to_string()))?;
    }
    Ok(())
}

/// The configuration stored at `pointer` in the run file `name` of the
/// run directory `dir`, beside `config`, the one the grid gives that run
/// now, both read as its trainer reads them (`(grid's, stored)`), with the
/// error that names the file for whatever the caller finds between them.
fn stored_beside_grid(
    dir: &Path,
    config: &RunConfig,
    name: &str,
    limit: u64,
    pointer: &str,
) -> Result<(Value, Value, impl Fn(String) -> ExperimentError), ExperimentError> {
    let file = dir.join(name);
    let path = file.display().to_string();
    let refuse = move |message: String| ExperimentError::File {
        path: path.clone(),
        message,
    };
    let text = crate::files::read_run_text(&file, limit).map_err(|e| refuse(e.to_string()))?;
    let value: Value = serde_json::from_str(&text).map_err(|e| refuse(format!("not JSON: {e}")))?;
    let field = pointer.trim_start_matches('/').replace('/', ".");
    let Some(stored) = value.pointer(pointer).cloned() else {
        return Err(refuse(format!("has no `{field}`")));
    };
    let (want, found) = config
        .beside_stored(stored)
        .map_err(|e| refuse(format!("its `{field}` cannot be read: {e}")))?;
    Ok((want, found, refuse))
}

/// Before resuming an item, check that its checkpoint was started with the
/// configuration the grid gives this cell and seed now (its budget, the
/// cell's fields, the seed): a checkpoint from another budget or cell, or
/// one edited between a kill and the rerun, is refused with the first
/// differing field named, instead of being trained on under this label.
/// A checkpoint from before stop 19 is read as its trainer reads it
/// (missing fields mean what that binary ran).
fn check_resume_config(item: &Item) -> Result<(), ExperimentError> {
    let (want, found, refuse) = stored_beside_grid(
        &item.dir,
        &item.config,
        train::run::CHECKPOINT,
        crate::files::CHECKPOINT_LIMIT,
        "/config",
    )?;
    match train::config::first_difference(&want, &found, "") {
        None => Ok(()),
        Some((field, w, f)) => Err(refuse(format!(
            "was started with {field} = {f}, but the grid's cell {} seed {} has {field} = {w}: \
             not resumed (move the directory away to train it afresh)",
            item.cell, item.seed
        ))),
    }
}

/// The configuration fields that set how long a run trains.
const RUN_LENGTH_FIELDS: [&str; 2] = ["env_steps", "generations"];

/// A done run must have trained as long as the grid now gives its cell
/// and seed: one finished before its cell was lengthened (a curve still
/// rising at its budget's end) is not this grid's run, so it is refused,
/// the field named and `then` said (what the caller does not do with it),
/// instead of being counted as done and reported beside the longer runs.
/// Only the length is compared: the other fields of older runs are read
/// through their trainers' legacy conversions when resumed, and the
/// committed runs are held to their whole configurations by the tests.
/// The runner checks every done run of its shard; the report, every run
/// it reads.
pub(super) fn check_done_length(
    dir: &Path,
    config: &RunConfig,
    (cell, seed): (&str, u64),
    then: &str,
) -> Result<(), ExperimentError> {
    let (want, found, refuse) = stored_beside_grid(
        dir,
        config,
        train::run::WEIGHTS,
        crate::files::WEIGHTS_LIMIT,
        "/provenance/config",
    )?;
    match RUN_LENGTH_FIELDS
        .iter()
        .find(|field| want[**field] != found[**field])
    {
        None => Ok(()),
        Some(field) => Err(refuse(format!(
            "the run is done with {field} = {}, but the grid now gives cell {cell} seed {seed} \
             {field} = {} (a cell lengthened after it finished?): {then}",
            found[*field], want[*field]
        ))),
    }
}

/// Train one item (fresh or resumed) and write its `final.json`;
/// `sole_run` when no other item trains in this process meanwhile.
fn run_item(
    exp: &Experiment,
    item: &Item,
    threads: usize,
    sole_run: bool,
    command: &str,
) -> Result<SeedResult, ExperimentError> {
    let opts = RunOptions {
        threads,
        progress: false,
        ranks: crate::ranks::Ranks::LOCAL,
        curve: Some(crate::plot::learning_curve),
        sole_run,
    };
    let resuming = item.dir.join(train::run::CHECKPOINT).exists();
    if resuming {
        check_resume_config(item)?;
    } else {
        // A run killed before its first checkpoint left files a fresh run
        // would refuse to overwrite; they are this grid's own, so clear them.
        clear_run_files(&item.dir)?;
    }
    let command = format!("{command} [cell {}, seed {}]", item.cell, item.seed);
    let train_err = |source: TrainError| ExperimentError::Train {
        cell: item.cell.clone(),
        seed: item.seed,
        source,
    };
    let summary = if resuming {
        item.config.resume(&item.dir, &opts)
    } else {
        item.config.train(&item.dir, command, &opts)
    }
    .map_err(train_err)?;
    let (_, policy) = WeightsFile::load(&item.dir.join(train::run::WEIGHTS))
        .map_err(|e| train_err(TrainError::Weights(e)))?;
    let eval_err = |source| ExperimentError::Eval {
        cell: item.cell.clone(),
        seed: item.seed,
        source,
    };
    let config = final_eval_config(exp, threads);
    let scenario = exp.scenario()?;
    let report = eval::evaluate(&policy, scenario, &config).map_err(eval_err)?;
    let initial = initial_evaluation(item, scenario, &config)?;
    let transfer = match (exp.transfer, &policy) {
        (Some(_), AnyPolicy::Ncap(_)) => {
            eval::transfer(&policy, scenario.task(), exp.transfer_bodies()?, &config)
                .map_err(eval_err)?
                .into_iter()
                .map(|r| (r.joints, r.mean_return))
                .collect()
        }
        _ => Vec::new(),
    };
    let algorithm = exp
        .cell(&item.cell)
        .map(|c| c.algorithm)
        .unwrap_or(super::Algorithm::Es);
    let [wall, cpu] = read_last_times(&item.dir, ["wall_seconds", "cpu_seconds"]);
    let wall = wall.unwrap_or(f64::NAN);
    let cpu = cpu.filter(|c| c.is_finite());
    let result = SeedResult {
        cell: item.cell.clone(),
        seed: item.seed,
        algorithm,
        params: policy.params().len(),
        env_steps: summary.env_steps,
        wall_seconds: wall,
        cpu_seconds: cpu,
        mean_return: report.mean_return,
        returns: report.returns,
        transfer,
        initial_mean_return: Some(initial.mean_return),
        initial_returns: Some(initial.returns),
    };
    write_final(&item.dir, &result)?;
    // The report reads metrics.csv, weights.json and final.json only.
    for f in [
        train::run::CHECKPOINT,
        train::rl::ddpg::ACTIONS,
        train::run::CURVE,
    ] {
        let _ = std::fs::remove_file(item.dir.join(f));
    }
    Ok(result)
}

/// The final evaluation's episodes (seeds 0, 1, …, the grid's count), for
/// the trained and the initial weights alike.
fn final_eval_config(exp: &Experiment, threads: usize) -> EvalConfig {
    EvalConfig {
        episodes: exp.final_episodes,
        seed: 0,
        zero_state: false,
        steps: EPISODE_STEPS,
        threads,
    }
}

/// The run's initial policy on the final evaluation's episodes.
fn initial_evaluation(
    item: &Item,
    scenario: crate::swimmer::Scenario,
    config: &EvalConfig,
) -> Result<eval::EvalReport, ExperimentError> {
    let policy = item
        .config
        .initial_policy()
        .map_err(|source| ExperimentError::Train {
            cell: item.cell.clone(),
            seed: item.seed,
            source,
        })?;
    eval::evaluate(&policy, scenario, config).map_err(|source| ExperimentError::Eval {
        cell: item.cell.clone(),
        seed: item.seed,
        source,
    })
}

/// Write `final.json` atomically.
fn write_final(dir: &Path, result: &SeedResult) -> Result<(), ExperimentError> {
    let path = dir.join(FINAL);
    let file_err = |message: String| ExperimentError::File {
        path: path.display().to_string(),
        message,
    };
    let text = serde_json::to_string_pretty(result).map_err(|e| file_err(e.to_string()))?;
    crate::atomic::write(&path, text.as_bytes()).map_err(|e| file_err(e.to_string()))
}

/// A done run whose `final.json` predates the initial evaluation gets it:
/// it depends only on the run's configuration and seed, so it is the
/// number a fresh run records. Returns whether the file changed.
fn add_initial(exp: &Experiment, item: &Item, threads: usize) -> Result<bool, ExperimentError> {
    let path = item.dir.join(FINAL);
    let file_err = |message: String| ExperimentError::File {
        path: path.display().to_string(),
        message,
    };
    let text = crate::files::read_run_text(&path, crate::files::RESULT_LIMIT)
        .map_err(|e| file_err(e.to_string()))?;
    let mut result: SeedResult =
        serde_json::from_str(&text).map_err(|e| file_err(e.to_string()))?;
    if result.initial_returns.is_some() {
        return Ok(false);
    }
    let config = final_eval_config(exp, threads);
    let initial = initial_evaluation(item, exp.scenario()?, &config)?;
    result.initial_mean_return = Some(initial.mean_return);
    result.initial_returns = Some(initial.returns);
    write_final(&item.dir, &result)?;
    Ok(true)
}

/// The columns `names` of the last metrics row (each `None` if missing),
/// from one read of `metrics.csv`.
fn read_last_times<const N: usize>(dir: &Path, names: [&str; N]) -> [Option<f64>; N] {
    let text =
        crate::files::read_run_text(&dir.join(train::run::METRICS), crate::files::RESULT_LIMIT)
            .unwrap_or_default();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let last: Vec<&str> = lines.last().unwrap_or_default().split(',').collect();
    names.map(|name| {
        let col = header.iter().position(|h| *h == name)?;
        last.get(col)?.parse().ok()
    })
}

/// Run every item of this shard that is not done.
pub fn run(exp: &Experiment, grid: &RunGrid) -> Result<GridSummary, ExperimentError> {
    let work = items(exp, grid)?;
    let total = work.len();
    for item in &work {
        check_run_dir(&item.dir)?;
    }
    for item in work.iter().filter(|i| is_done(&i.dir)) {
        check_done_length(
            &item.dir,
            &item.config,
            (&item.cell, item.seed),
            "not counted as done (move the directory away to train it afresh)",
        )?;
        // Under the run's lock, so a shard finishing it now is not raced.
        if let Ok(Ok(_held)) = crate::train::lock::try_lock(&item.dir) {
            add_initial(exp, item, grid.threads)?;
        }
    }
    let pending: Vec<&Item> = work.iter().filter(|i| !is_done(&i.dir)).collect();
    let summary = Mutex::new(GridSummary {
        items: total,
        already_done: total - pending.len(),
        ..GridSummary::default()
    });
    let next = AtomicUsize::new(0);
    let first_error: Mutex<Option<ExperimentError>> = Mutex::new(None);
    let start = Instant::now();
    let jobs = grid.jobs.clamp(1, pending.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                if first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    return;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = pending.get(k) else { return };
                let held = match crate::train::lock::try_lock(&item.dir) {
                    Ok(Ok(l)) => l,
                    Ok(Err(_holder)) => {
                        if let Ok(mut s) = summary.lock() {
                            s.busy += 1;
                        }
                        continue;
                    }
                    Err(e) => {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(ExperimentError::File {
                                path: item.dir.display().to_string(),
                                message: e.to_string(),
                            });
                        }
                        return;
                    }
                };
                // Another process may have finished it since we listed.
                if is_done(&item.dir) {
                    drop(held);
                    continue;
                }
                let t = Instant::now();
                let result = run_item(exp, item, grid.threads, jobs == 1, &grid.command);
                drop(held);
                match result {
                    Ok(r) => {
                        let Ok(mut s) = summary.lock() else { return };
                        s.trained += 1;
                        if grid.progress {
                            let done = s.already_done + s.trained + s.busy;
                            let per = start.elapsed().as_secs_f64() / s.trained as f64;
                            let left = total.saturating_sub(done) as f64 * per / jobs as f64;
                            eprintln!(
                                "[{done}/{total}] {} seed {}: return {:.1} ({:.0} s); ETA {:.0} min",
                                item.cell,
                                item.seed,
                                r.mean_return,
                                t.elapsed().as_secs_f64(),
                                left / 60.0
                            );
                        }
                    }
                    Err(e) => {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(e);
                        }
                        return;
                    }
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(summary.into_inner().unwrap_or_else(|p| p.into_inner()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch directory removed when the test ends.
    struct Scratch(PathBuf);
    impl Scratch {
        fn new(tag: &str) -> Scratch {
            let p = std::env::temp_dir().join(format!("ncap-runner-{tag}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Scratch(p)
        }
    }
    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// Only the grid's own files (and their temporaries) are removed; a
    /// user's file is refused by name and nothing is removed.
    #[test]
    fn clearing_removes_only_the_runs_own_files() {
        let s = Scratch::new("clear");
        let dir = s.0.join("seed-0");
        std::fs::create_dir_all(&dir).unwrap();
        for f in [
            "metrics.csv",
            "weights.json",
            ".checkpoint.json.a1B2c3",
            ".lock",
        ] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        clear_run_files(&dir).unwrap();
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(left, vec![".lock".to_string()]);

        std::fs::write(dir.join("metrics.csv"), "x").unwrap();
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let e = clear_run_files(&dir).unwrap_err().to_string();
        assert!(e.contains("notes.txt"), "{e}");
        assert!(dir.join("notes.txt").exists() && dir.join("metrics.csv").exists());
        // Near misses of the names are not the grid's either.
        assert!(!is_run_file("metrics.csv.bak") && !is_run_file(".metrics.csv"));
        assert!(is_run_file(".final.json.XyZ"));
    }

    /// A symlinked seed directory (or a link inside one) is refused and
    /// nothing behind it is touched.
    #[cfg(unix)]
    #[test]
    fn links_are_never_followed() {
        let s = Scratch::new("links");
        let elsewhere = s.0.join("elsewhere");
        std::fs::create_dir_all(&elsewhere).unwrap();
        std::fs::write(elsewhere.join("metrics.csv"), "precious").unwrap();
        let seed = s.0.join("seed-0");
        std::os::unix::fs::symlink(&elsewhere, &seed).unwrap();
        let e = clear_run_files(&seed).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert!(elsewhere.join("metrics.csv").exists());

        let plain = s.0.join("seed-1");
        std::fs::create_dir_all(&plain).unwrap();
        std::os::unix::fs::symlink(elsewhere.join("metrics.csv"), plain.join("metrics.csv"))
            .unwrap();
        let e = clear_run_files(&plain).unwrap_err().to_string();
        assert!(e.contains("metrics.csv"), "{e}");
        assert_eq!(
            std::fs::read_to_string(elsewhere.join("metrics.csv")).unwrap(),
            "precious"
        );
    }

    /// Ranks split a shard into parts that take exactly its items, and a
    /// split that would overflow is refused (it used to divide by zero).
    #[test]
    fn ranks_split_a_shard_exactly() {
        let items = 0..97usize;
        for (i, k) in [(0, 1), (0, 2), (1, 2), (2, 3)] {
            let s = Shard { index: i, count: k };
            let mine: Vec<usize> = items.clone().filter(|x| x % k == i).collect();
            for ranks in 1..=4 {
                let mut got: Vec<usize> = (0..ranks)
                    .flat_map(|r| {
                        let p = s.split(r, ranks).unwrap();
                        items.clone().filter(move |x| x % p.count == p.index)
                    })
                    .collect();
                got.sort_unstable();
                assert_eq!(got, mine, "shard {i}/{k} over {ranks} ranks");
            }
        }
        assert!("0/9223372036854775808".parse::<Shard>().is_err());
        let big = Shard {
            index: 0,
            count: MAX_SHARDS,
        };
        assert!(big.split(1, 3).is_err());
        assert!(Shard { index: 0, count: 2 }.split(2, 2).is_err());
    }

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(
            "1/3".parse::<Shard>().unwrap(),
            Shard { index: 1, count: 3 }
        );
        assert!("3/3".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
    }
}
