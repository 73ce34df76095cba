//! Experiments: the paper's comparisons as grids of training runs over
//! seeds, run resumably, aggregated with bootstrap confidence intervals,
//! drawn, and checked against the paper's claims.
//!
//! An experiment is a JSON file (`experiments/*.json`):
//!
//! ```json
//! { "name": "ppo-architectures", "title": "PPO: NCAP against MLPs",
//!   "seeds": 10, "joints": 5, "transfer": [3, 13],
//!   "budgets": { "quick": { "note": "1e6 steps", "ppo": { "env_steps": 1e6 } },
//!                "paper": { "note": "5e6 steps", "ppo": { "env_steps": 5e6 } } },
//!   "cells": [ { "name": "ncap", "label": "NCAP", "algorithm": "ppo" },
//!              { "name": "mlp-64", "label": "MLP(64, 64)", "algorithm": "ppo",
//!                "config": { "policy": { "kind": "mlp", "hidden": [64, 64], "activation": "tanh" } } } ] }
//! ```
//!
//! A cell with `"runs_of": "<grid>"` reads its runs from that grid's
//! same-named cell, which must be configured identically
//! ([`Experiment::check_shared`]); only that grid's runner trains them.
//!
//! A budget with `"runs_of": "<budget>"` reads and trains its runs in that
//! budget's directories; every cell must be configured identically under
//! both (checked when the grid is read). ES's `paper` budget is its
//! `plateau` one, so one set of runs answers both.
//!
//! A cell's configuration is its trainer's defaults (the paper's), then the
//! budget's fields for that trainer, then the cell's own, then the cell's
//! fields under that budget (`"budgets": {"plateau": {"note": "…",
//! "config": {"env_steps": 1e6}}}`: how one cell whose curve still rises at
//! its budget's end is lengthened without changing the cells beside it),
//! then the seed.
//! Each (cell, seed) is an ordinary run directory
//! `<results>/<budget>/<cell>/seed-<s>/`, so it resumes with the trainer's
//! own `--resume`; when it finishes, `final.json` records its evaluation
//! (10 episodes, and zero-shot transfer if asked) and marks it done.
//!
//! * [`runner`] — `ncap experiment run`: missing cells, shards, locks, jobs.
//! * [`stats`] — the mean and 95 % percentile-bootstrap interval.
//! * [`report`] — `ncap experiment report`: aggregates, plots, tables.
//! * [`claims`] — `ncap experiment claims`: the paper's claims, verdicts computed.
//! * [`navigate_table`] — `ncap experiment navigate-table`: the navigate
//!   benchmark's results beside the published figures.

pub mod claims;
pub mod navigate_table;
pub mod report;
pub mod runner;
pub mod stats;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::train::config::{layered_json, typed, Valid};
use crate::train::trainer::Trainer;

/// Largest experiment file read.
const EXPERIMENT_LIMIT: u64 = 1 << 20;

/// Generates, from the list of trainers ([`ncap_train::trainers!`]),
/// [`Algorithm`] and [`RunConfig`] and the calls that hand a run to its
/// trainer.
macro_rules! grid_trainers {
    ($($(#[$doc:meta])* $name:ident($trainer:ty) = $kind:literal,)+) => {
        /// A training algorithm.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Algorithm {
            $($(#[$doc])* $name,)+
        }

        ncap_core::named!(Algorithm, "algorithm", { $($name => $kind,)+ });
        ncap_core::named_serde!(Algorithm);

        /// A trainer's configuration for one run.
        #[derive(Debug, Clone, PartialEq)]
        pub enum RunConfig {
            $($(#[$doc])* $name(Valid<<$trainer as Trainer>::Config>),)+
        }

        impl RunConfig {
            /// The trainer's defaults with `layers` laid over them (JSON).
            fn layered(algorithm: Algorithm, layers: &[&Value]) -> Result<Value, String> {
                match algorithm {
                    $(Algorithm::$name => layered_json::<<$trainer as Trainer>::Config>(layers),)+
                }
            }

            /// `value` typed and validated as `algorithm`'s configuration.
            fn typed(algorithm: Algorithm, value: Value) -> Result<RunConfig, String> {
                let valid = |e: crate::train::ConfigError| e.to_string();
                Ok(match algorithm {
                    $(Algorithm::$name => RunConfig::$name(
                        <$trainer as Trainer>::validated(
                            typed::<<$trainer as Trainer>::Config>(value)?,
                        )
                        .map_err(valid)?,
                    ),)+
                })
            }

            /// Its algorithm.
            pub fn algorithm(&self) -> Algorithm {
                match self { $(RunConfig::$name(_) => Algorithm::$name,)+ }
            }

            /// The deterministic policy the run starts from, before any update
            /// (what its `final.json` evaluates as the initial return).
            pub fn initial_policy(
                &self,
            ) -> Result<crate::policy::AnyPolicy, crate::train::TrainError> {
                match self { $(RunConfig::$name(c) => <$trainer as Trainer>::initial_policy(c),)+ }
            }

            /// Start the run in `dir`.
            pub fn train(
                &self,
                dir: &Path,
                command: String,
                opts: &crate::train::RunOptions,
            ) -> Result<crate::train::TrainSummary, crate::train::TrainError> {
                match self {
                    $(RunConfig::$name(c) => {
                        crate::train::trainer::train::<$trainer>(c.clone(), dir, command, opts)
                    })+
                }
            }

            /// Continue the run in `dir` (its checkpoint holds the configuration).
            pub fn resume(
                &self,
                dir: &Path,
                opts: &crate::train::RunOptions,
            ) -> Result<crate::train::TrainSummary, crate::train::TrainError> {
                match self {
                    $(RunConfig::$name(_) => crate::train::trainer::resume::<$trainer>(dir, opts),)+
                }
            }

            /// Its JSON form beside the configuration `stored` (a
            /// checkpoint's or a weights file's, read as its trainer reads
            /// it): `(this, stored)`, to compare field by field.
            pub fn beside_stored(&self, stored: Value) -> Result<(Value, Value), String> {
                let text = |e: serde_json::Error| e.to_string();
                match self {
                    $(RunConfig::$name(c) => Ok((
                        serde_json::to_value(&**c).map_err(text)?,
                        serde_json::to_value(
                            <$trainer as Trainer>::read_config(stored).map_err(text)?,
                        )
                        .map_err(text)?,
                    )),)+
                }
            }

            /// How the run tests the policy that draws its curve.
            pub fn test_description(&self) -> String {
                match self { $(RunConfig::$name(c) => <$trainer as Trainer>::test_description(c),)+ }
            }
        }
    };
}

ncap_train::trainers!(grid_trainers);

/// One budget: per-trainer config fields laid over the defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// What the budget is, for reports (e.g. `1e6 env steps per run`).
    #[serde(default)]
    pub note: String,
    /// The budget of the same grid whose runs are this budget's: every
    /// cell is configured identically under both for every seed (checked
    /// when the grid is read), so its runs are read from, and trained
    /// into, `<results>/<runs_of>/`. ES's `paper` budget is its `plateau`
    /// one: training the same deterministic runs twice would repeat the
    /// same bits at the cost of a second grid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs_of: Option<String>,
    /// Fields for each trainer's cells, by its name (`"es": {…}`); any
    /// other key is refused, as it is not an algorithm's name.
    #[serde(flatten)]
    pub trainers: BTreeMap<Algorithm, Value>,
}

/// One configuration of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    /// Directory name: lower case, digits and `-`.
    pub name: String,
    /// Legend label.
    pub label: String,
    /// The trainer.
    pub algorithm: Algorithm,
    /// Config fields of this cell (`policy` replaces the whole policy).
    #[serde(default)]
    pub config: Option<Value>,
    /// The grid whose same-named cell trains this cell's runs: its runs are
    /// read from `<results>/../<grid>/<budget>/<cell>/`, and this grid's
    /// runner leaves them to that grid's. The two cells must have identical
    /// configurations under the budget used ([`Experiment::check_shared`]):
    /// the runs are deterministic, so training them twice would only repeat
    /// the same bits at the cost of a second run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs_of: Option<String>,
    /// This cell's own fields under some budgets, by budget name, laid over
    /// the budget's and the cell's: a cell whose curve is still rising at
    /// its budget's end is lengthened here, and its report says why.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub budgets: BTreeMap<String, CellBudget>,
}

/// A cell's own fields under one budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellBudget {
    /// Why this cell departs from its budget (its report prints it): a
    /// cell that trains differently from the cells beside it must say so.
    pub note: String,
    /// Config fields laid over the budget's and the cell's.
    pub config: Value,
}

/// An experiment file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// Directory name: lower case, digits and `-`.
    pub name: String,
    /// Title of its figures.
    pub title: String,
    /// What it shows (for the report).
    #[serde(default)]
    pub description: String,
    /// Seeds `0..seeds` unless `--seeds` says otherwise.
    pub seeds: u64,
    /// Joints trained on.
    #[serde(default = "default_joints")]
    pub joints: usize,
    /// The task every cell trains for and is evaluated on (`swim`, or
    /// `navigate`: the Control Suite's target reaching, ES cells only).
    #[serde(default)]
    pub task: crate::swimmer::Task,
    /// Zero-shot transfer of every trained NCAP to these joint counts
    /// (inclusive range), evaluated when a run finishes.
    #[serde(default)]
    pub transfer: Option<[usize; 2]>,
    /// Episodes (seeds 0, 1, …) of each finished run's final evaluation.
    #[serde(default = "default_final_episodes")]
    pub final_episodes: usize,
    /// The budgets, by name (`quick`, `paper`).
    pub budgets: BTreeMap<String, Budget>,
    /// The cells.
    pub cells: Vec<Cell>,
}

fn default_joints() -> usize {
    5
}

fn default_final_episodes() -> usize {
    10
}

/// Why an experiment cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// Reading a file.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// A value that cannot be used.
    #[error("{experiment}: {message}")]
    Invalid {
        /// The experiment (file or name).
        experiment: String,
        /// What is wrong.
        message: String,
    },
    /// Training failed.
    #[error("{cell} seed {seed}: {source}")]
    Train {
        /// The cell.
        cell: String,
        /// The seed.
        seed: u64,
        /// Why.
        source: crate::train::TrainError,
    },
    /// An evaluation failed.
    #[error("{cell} seed {seed}: evaluation: {source}")]
    Eval {
        /// The cell.
        cell: String,
        /// The seed.
        seed: u64,
        /// Why.
        source: crate::episode::EpisodeError,
    },
    /// Plotting.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
}

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 64
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
}

impl Experiment {
    /// Read and validate an experiment file.
    pub fn read(path: &Path) -> Result<Experiment, ExperimentError> {
        let p = path.display().to_string();
        let text =
            crate::files::read_text(path, EXPERIMENT_LIMIT).map_err(|e| ExperimentError::File {
                path: p.clone(),
                message: e.to_string(),
            })?;
        Self::parse(&text, &p)
    }

    /// Parse and validate experiment-file text (`label` names it in errors).
    pub fn parse(text: &str, label: &str) -> Result<Experiment, ExperimentError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let exp: Experiment =
            serde_path_to_error::deserialize(de).map_err(|e| ExperimentError::File {
                path: label.to_owned(),
                message: json_error(&e),
            })?;
        exp.validate(label)?;
        Ok(exp)
    }

    /// The task and body every cell trains in and is evaluated on.
    pub fn scenario(&self) -> Result<crate::swimmer::Scenario, ExperimentError> {
        self.scenario_of(&self.name)
    }

    /// [`Experiment::scenario`], its error naming the grid `experiment`.
    fn scenario_of(&self, experiment: &str) -> Result<crate::swimmer::Scenario, ExperimentError> {
        crate::swimmer::Scenario::checked(self.task, self.joints).map_err(|e| {
            ExperimentError::Invalid {
                experiment: experiment.to_owned(),
                message: format!("joints: {e}"),
            }
        })
    }

    /// The bodies of the zero-shot transfer, if the grid has one.
    pub fn transfer_bodies(&self) -> Result<Vec<crate::joints::Joints>, ExperimentError> {
        let Some([a, b]) = self.transfer else {
            return Ok(Vec::new());
        };
        (a..=b)
            .map(crate::joints::Joints::new)
            .collect::<Result<_, _>>()
            .map_err(|e| ExperimentError::Invalid {
                experiment: self.name.clone(),
                message: format!("transfer: {e}"),
            })
    }

    /// Check names, seeds and every cell's configuration under every budget.
    pub fn validate(&self, label: &str) -> Result<(), ExperimentError> {
        let bad = |message: String| ExperimentError::Invalid {
            experiment: label.to_owned(),
            message,
        };
        self.scenario_of(label)?;
        if !valid_name(&self.name) {
            return Err(bad(format!("name {:?}: use a-z, 0-9 and -", self.name)));
        }
        if !(1..=1000).contains(&self.final_episodes) {
            return Err(bad(format!(
                "final_episodes = {} must lie in 1..=1000",
                self.final_episodes
            )));
        }
        if !(1..=1000).contains(&self.seeds) {
            return Err(bad(format!("seeds = {} must lie in 1..=1000", self.seeds)));
        }
        if self.cells.is_empty() {
            return Err(bad("no cells".into()));
        }
        if self.budgets.is_empty() {
            return Err(bad("no budgets".into()));
        }
        if let Some([a, b]) = self.transfer {
            if a > b
                || crate::joints::Joints::new(a).is_err()
                || crate::joints::Joints::new(b).is_err()
            {
                return Err(bad(format!(
                    "transfer {a}..{b} is not a range of joint counts"
                )));
            }
        }
        let mut seen = std::collections::BTreeSet::new();
        for c in &self.cells {
            if !valid_name(&c.name) {
                return Err(bad(format!("cell name {:?}: use a-z, 0-9 and -", c.name)));
            }
            if !seen.insert(&c.name) {
                return Err(bad(format!("cell {:?} appears twice", c.name)));
            }
            if let Some(g) = &c.runs_of {
                if !valid_name(g) || *g == self.name {
                    return Err(bad(format!(
                        "cell {}: runs_of {g:?} must name another grid (a-z, 0-9 and -)",
                        c.name
                    )));
                }
            }
            for (b, own) in &c.budgets {
                if !self.budgets.contains_key(b) {
                    return Err(bad(format!(
                        "cell {}: budgets names {b:?}, which is not a budget of this grid (have: {:?})",
                        c.name,
                        self.budgets.keys().collect::<Vec<_>>()
                    )));
                }
                if own.note.trim().is_empty() {
                    return Err(bad(format!(
                        "cell {} under budget {b}: a note must say why this cell departs from its budget",
                        c.name
                    )));
                }
            }
        }
        for b in self.budgets.keys() {
            if !valid_name(b) {
                return Err(bad(format!("budget name {b:?}: use a-z, 0-9 and -")));
            }
            for c in &self.cells {
                self.run_config(c, b, 0)
                    .map_err(|e| bad(format!("cell {} under budget {b}: {e}", c.name)))?;
            }
        }
        for (b, budget) in &self.budgets {
            if let Some(other) = &budget.runs_of {
                self.check_budget_shared(b, other)
                    .map_err(|m| bad(format!("budget {b} (runs_of {other}): {m}")))?;
            }
        }
        Ok(())
    }

    /// A budget whose runs are budget `other`'s: `other` is another budget
    /// of this grid that trains its own runs, and every cell's configuration
    /// is the same under both for every seed, so the runs in `other`'s
    /// directories are exactly the ones this budget would train.
    fn check_budget_shared(&self, budget: &str, other: &str) -> Result<(), String> {
        let theirs = match self.budgets.get(other) {
            Some(_) if other == budget => return Err("names its own budget".into()),
            Some(t) => t,
            None => {
                return Err(format!(
                    "no budget {other:?} (have: {:?})",
                    self.budgets.keys().collect::<Vec<_>>()
                ))
            }
        };
        if theirs.runs_of.is_some() {
            return Err(format!(
                "budget {other}'s runs are themselves another budget's: name the budget that trains them"
            ));
        }
        for cell in &self.cells {
            for seed in self.seed_list(None) {
                if self.run_config(cell, budget, seed)? != self.run_config(cell, other, seed)? {
                    return Err(format!(
                        "cell {} seed {seed} is configured differently under {budget} and {other}: give {budget} its own runs (drop runs_of) or the same configuration",
                        cell.name
                    ));
                }
            }
        }
        Ok(())
    }

    /// The budget whose directories hold `budget`'s runs: its `runs_of`,
    /// or itself.
    pub fn runs_budget<'a>(&'a self, budget: &'a str) -> &'a str {
        self.budgets
            .get(budget)
            .and_then(|b| b.runs_of.as_deref())
            .unwrap_or(budget)
    }

    /// The cell called `name`.
    pub fn cell(&self, name: &str) -> Option<&Cell> {
        self.cells.iter().find(|c| c.name == name)
    }

    /// The trainer configuration of `cell` under `budget` for `seed`, validated.
    pub fn run_config(&self, cell: &Cell, budget: &str, seed: u64) -> Result<RunConfig, String> {
        let b = self.budgets.get(budget).ok_or_else(|| {
            format!(
                "no budget {budget:?} (have: {:?})",
                self.budgets.keys().collect::<Vec<_>>()
            )
        })?;
        // One layering for every trainer (`ncap_train::config::layered`):
        // the defaults, the budget, the cell, the cell under this budget,
        // then what the grid fixes.
        let empty = Value::Object(Default::default());
        let budget_fields = b.trainers.get(&cell.algorithm);
        let cell_budget_fields = cell.budgets.get(budget).map(|own| &own.config);
        let fixed = serde_json::json!({"seed": seed, "joints": self.joints});
        // Every trainer's config has a task (its validation refuses what it
        // cannot train, e.g. NCAP navigating under PPO); swim is every
        // default, so swim grids' configs stay as they were.
        let task = match self.task {
            crate::swimmer::Task::Swim => empty.clone(),
            t => serde_json::json!({ "task": t }),
        };
        let layers = [
            budget_fields.unwrap_or(&empty),
            cell.config.as_ref().unwrap_or(&empty),
            cell_budget_fields.unwrap_or(&empty),
            &fixed,
            &task,
        ];
        let v = RunConfig::layered(cell.algorithm, &layers)?;
        // Every run is evaluated on the grid's task: a cell or budget that
        // trains another could never finish, so it is refused up front.
        let grid_task = serde_json::to_value(self.task).map_err(|e| e.to_string())?;
        if let Some(t) = v.get("task").filter(|t| **t != grid_task) {
            return Err(format!(
                "task {t}: every cell trains and is evaluated on the grid's task ({grid_task})"
            ));
        }
        RunConfig::typed(cell.algorithm, v)
    }

    /// The run directory of `cell`, `seed` under `budget` in `results`
    /// (for a cell whose runs are another grid's, in that grid's results
    /// beside `results`; for a budget whose runs are another budget's, in
    /// that budget's directory).
    pub fn run_dir(&self, results: &Path, budget: &str, cell: &str, seed: u64) -> PathBuf {
        let grid = match self.cell(cell).and_then(|c| c.runs_of.as_deref()) {
            Some(other) => results.parent().unwrap_or(Path::new("")).join(other),
            None => results.to_path_buf(),
        };
        grid.join(self.runs_budget(budget))
            .join(cell)
            .join(format!("seed-{seed}"))
    }

    /// Check each cell whose runs are another grid's against that grid,
    /// read from `dir/<grid>.json`: it must exist, be named so, and hold a
    /// cell of the same name, trained by itself, whose configuration under
    /// `budget` equals this cell's for every seed of this grid. A cell that
    /// differs in anything (a budget's step count, a test protocol) would
    /// read runs that are not its own, so it is refused, naming the first
    /// seed whose configuration differs.
    pub fn check_shared(&self, dir: &Path, budget: &str) -> Result<(), ExperimentError> {
        for cell in &self.cells {
            let Some(other_name) = &cell.runs_of else {
                continue;
            };
            let bad = |message: String| ExperimentError::Invalid {
                experiment: self.name.clone(),
                message: format!("cell {} (runs_of {other_name}): {message}", cell.name),
            };
            let other = Experiment::read(&dir.join(format!("{other_name}.json")))?;
            if other.name != *other_name {
                return Err(bad(format!(
                    "{other_name}.json names grid {:?}",
                    other.name
                )));
            }
            let theirs = other
                .cell(&cell.name)
                .ok_or_else(|| bad(format!("{other_name} has no cell {:?}", cell.name)))?;
            if theirs.runs_of.is_some() {
                return Err(bad(format!(
                    "{other_name}'s cell {} is itself another grid's: name the grid that trains it",
                    cell.name
                )));
            }
            if (other.joints, other.task, other.final_episodes)
                != (self.joints, self.task, self.final_episodes)
            {
                return Err(bad(format!(
                    "{other_name} trains on {} joints ({:?}) and evaluates {} episodes, this grid {} ({:?}) and {}",
                    other.joints,
                    other.task,
                    other.final_episodes,
                    self.joints,
                    self.task,
                    self.final_episodes
                )));
            }
            // The runs read are in the other grid's directory of the budget
            // that holds this budget's runs (`runs_budget`), so that is the
            // budget their configuration is taken under.
            let held = self.runs_budget(budget);
            for seed in self.seed_list(None) {
                let mine = self.run_config(cell, budget, seed).map_err(&bad)?;
                let their = other.run_config(theirs, held, seed).map_err(&bad)?;
                if mine != their {
                    return Err(bad(format!(
                        "under budget {held} seed {seed} its configuration differs from {other_name}'s: give the cell its own runs (drop runs_of) or the same configuration"
                    )));
                }
            }
        }
        Ok(())
    }

    /// The seeds to use: `requested` or `0..seeds`.
    pub fn seed_list(&self, requested: Option<&[u64]>) -> Vec<u64> {
        requested.map_or_else(|| (0..self.seeds).collect(), <[u64]>::to_vec)
    }
}

/// A JSON error as a reader wants it: the field where one is known, else
/// (a syntax error, a file that is not an object) where in the text.
pub fn json_error(e: &serde_path_to_error::Error<serde_json::Error>) -> String {
    let path = e.path().to_string();
    if path.is_empty() || path == "?" || path == "." {
        let inner = e.inner();
        format!("line {} column {}: {}", inner.line(), inner.column(), inner)
    } else {
        format!("field `{path}`: {}", e.inner())
    }
}

/// Parse a seed list: `0..10` (exclusive end, as Rust ranges) or `1,4,7`.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let s = s.trim();
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("{t:?} is not a seed"))
    };
    let list: Vec<u64> = if let Some((a, b)) = s.split_once("..") {
        let (a, b) = (num(a)?, num(b)?);
        if a >= b || b - a > 1000 {
            return Err(format!(
                "{s:?}: need a non-empty range of at most 1000 seeds"
            ));
        }
        (a..b).collect()
    } else {
        s.split(',').map(num).collect::<Result<_, _>>()?
    };
    if list.is_empty() {
        return Err(format!("{s:?}: no seeds"));
    }
    // A list is held to the range's limit too.
    if list.len() > 1000 {
        return Err(format!("{} seeds listed: at most 1000", list.len()));
    }
    Ok(list)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The host's enums are named by ncap-core's one mechanism: the name is
    /// the file spelling and the flag spelling, and serde reads back only
    /// those names.
    #[test]
    fn host_enums_use_the_one_naming_mechanism() {
        use crate::policy::Activation;
        use crate::swimmer::Task;
        use ncap_core::Named;
        fn check<T>()
        where
            T: Named + PartialEq + std::fmt::Debug + std::str::FromStr + Serialize,
            T: for<'de> Deserialize<'de>,
        {
            for &v in T::ALL {
                assert_eq!(v.name().parse::<T>().ok(), Some(v));
                let json = serde_json::to_string(&v).unwrap();
                assert_eq!(json, format!("\"{}\"", v.name()));
                assert_eq!(serde_json::from_str::<T>(&json).unwrap(), v);
            }
            let err = serde_json::from_str::<T>("\"nonsense\"").unwrap_err();
            assert!(err.to_string().contains(T::WHAT), "{err}");
        }
        check::<Algorithm>();
        check::<Task>();
        check::<Activation>();
        assert_eq!(
            Algorithm::ALL,
            [Algorithm::Es, Algorithm::Ppo, Algorithm::Ddpg]
        );
        assert_eq!(
            crate::swimmer::parse_task_flag("swimmer15").unwrap_err(),
            "swimmer15 is the navigate task with 14 joints: give `navigate` and 14 joints (--task navigate --joints 14)"
        );
    }

    fn exp() -> Experiment {
        serde_json::from_value(serde_json::json!({
            "name": "demo", "title": "t", "seeds": 3,
            "budgets": {"quick": {"ppo": {"env_steps": 8192.0, "segment": 512}, "es": {"population": 8, "generations": 2, "env_steps": null}}},
            "cells": [
                {"name": "ncap", "label": "NCAP", "algorithm": "ppo"},
                {"name": "mlp", "label": "MLP", "algorithm": "ppo",
                 "config": {"policy": {"kind": "mlp", "hidden": [4], "activation": "tanh"}, "segment": 256}},
                {"name": "es", "label": "ES", "algorithm": "es", "config": {"policy": {"kind": "ncap", "sharing": "unshared", "signs": "constrained", "init": "constant"}}}
            ]
        }))
        .unwrap()
    }

    #[test]
    fn configs_layer_defaults_budget_cell_seed() {
        let e = exp();
        e.validate("demo").unwrap();
        let RunConfig::Ppo(c) = e.run_config(&e.cells[1], "quick", 7).unwrap() else {
            panic!()
        };
        assert_eq!((c.env_steps, c.segment, c.seed), (8192.0, 256, 7));
        assert_eq!(c.batch_iterations, 80, "the paper's default stays");
        assert!(matches!(c.policy, crate::train::PolicyConfig::Mlp(_)));
        let RunConfig::Es(c) = e.run_config(&e.cells[2], "quick", 1).unwrap() else {
            panic!()
        };
        assert_eq!(
            (c.population, c.generations, c.env_steps),
            (8, Some(2), None)
        );
        assert!(e.run_config(&e.cells[0], "paper", 0).is_err());
    }

    #[test]
    fn a_cell_is_lengthened_under_one_budget_only() {
        let mut e = exp();
        e.budgets.insert("long".into(), e.budgets["quick"].clone());
        e.cells[1].budgets.insert(
            "long".into(),
            CellBudget {
                note: "still rising at 8192 steps".into(),
                config: serde_json::json!({"env_steps": 16384.0}),
            },
        );
        e.validate("demo").unwrap();
        let steps = |cell: usize, budget: &str| match e.run_config(&e.cells[cell], budget, 0) {
            Ok(RunConfig::Ppo(c)) => (c.env_steps, c.segment),
            other => panic!("{other:?}"),
        };
        // Over the budget and the cell's own fields, under that budget only.
        assert_eq!(steps(1, "long"), (16384.0, 256));
        assert_eq!(steps(1, "quick"), (8192.0, 256));
        assert_eq!(steps(0, "long"), (8192.0, 512), "the cell beside it stays");
        // The file form round-trips, and a cell without any is written as before.
        let text = serde_json::to_string(&e).unwrap();
        assert_eq!(serde_json::from_str::<Experiment>(&text).unwrap(), e);
        assert!(!serde_json::to_string(&e.cells[0])
            .unwrap()
            .contains("budgets"));

        let refused = |e: &Experiment| e.validate("x").unwrap_err().to_string();
        let mut bad = e.clone();
        bad.cells[1].budgets.get_mut("long").unwrap().note = " ".into();
        assert!(
            refused(&bad).contains("a note must say why"),
            "{}",
            refused(&bad)
        );
        let mut bad = e.clone();
        let own = bad.cells[1].budgets.remove("long").unwrap();
        bad.cells[1].budgets.insert("lng".into(), own);
        assert!(
            refused(&bad).contains("\"lng\", which is not a budget"),
            "{}",
            refused(&bad)
        );
        let mut bad = e.clone();
        bad.cells[1].budgets.get_mut("long").unwrap().config = serde_json::json!({"env_step": 1.0});
        assert!(refused(&bad).contains("env_step"), "{}", refused(&bad));
        // A budget sharing another's runs must configure every cell alike.
        let mut bad = e.clone();
        bad.budgets.get_mut("long").unwrap().runs_of = Some("quick".into());
        assert!(
            refused(&bad).contains("cell mlp seed 0 is configured differently"),
            "{}",
            refused(&bad)
        );
        assert!(serde_json::from_value::<CellBudget>(serde_json::json!({"config": {}})).is_err());
    }

    #[test]
    fn bad_experiments_are_refused() {
        let mut e = exp();
        e.cells[1].name = "ncap".into();
        assert!(e.validate("x").unwrap_err().to_string().contains("twice"));
        let mut e = exp();
        e.cells[0].config = Some(serde_json::json!({"segmnt": 3}));
        assert!(e.validate("x").unwrap_err().to_string().contains("segmnt"));
        let mut e = exp();
        e.name = "../up".into();
        assert!(e.validate("x").is_err());
        assert_eq!(parse_seeds("0..3").unwrap(), vec![0, 1, 2]);
        assert_eq!(parse_seeds("4,1").unwrap(), vec![4, 1]);
        assert!(parse_seeds("3..3").is_err());
        // A comma list is held to the 1000-seed limit as a range is.
        let many: Vec<String> = (0..1001).map(|i| i.to_string()).collect();
        assert!(parse_seeds(&many.join(","))
            .unwrap_err()
            .contains("at most 1000"));
        assert_eq!(parse_seeds(&many[..1000].join(",")).unwrap().len(), 1000);
        // A cell's runs are another grid's, never its own grid's.
        let mut e = exp();
        e.cells[0].runs_of = Some("demo".into());
        assert!(e
            .validate("x")
            .unwrap_err()
            .to_string()
            .contains("another grid"));
        e.cells[0].runs_of = Some("other".into());
        e.validate("x").unwrap();
        assert_eq!(
            e.run_dir(Path::new("r/demo"), "quick", "ncap", 2),
            Path::new("r/other/quick/ncap/seed-2")
        );
        assert_eq!(
            e.run_dir(Path::new("r/demo"), "quick", "mlp", 2),
            Path::new("r/demo/quick/mlp/seed-2")
        );
        // A broken file names where it breaks, not "field `?`".
        let e = Experiment::parse("{\"name\": ", "broken.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1 column") && !e.contains('?'), "{e}");
    }

    /// A budget whose runs are another budget's reads and trains them in
    /// that budget's directory, and only when every cell and seed is
    /// configured identically under both; anything else is refused, naming
    /// what differs.
    #[test]
    fn a_budget_shares_runs_only_with_an_identical_budget() {
        let mut e = exp();
        let quick = e.budgets["quick"].clone();
        let same = Budget {
            note: "the quick numbers".into(),
            runs_of: Some("quick".into()),
            ..quick.clone()
        };
        e.budgets.insert("also".into(), same.clone());
        e.validate("x").unwrap();
        assert_eq!(e.runs_budget("also"), "quick");
        assert_eq!(e.runs_budget("quick"), "quick");
        assert_eq!(
            e.run_dir(Path::new("r/demo"), "also", "mlp", 2),
            Path::new("r/demo/quick/mlp/seed-2")
        );
        // With a cell that is another grid's too, the other grid's directory
        // of the budget holding the runs.
        e.cells[0].runs_of = Some("other".into());
        assert_eq!(
            e.run_dir(Path::new("r/demo"), "also", "ncap", 0),
            Path::new("r/other/quick/ncap/seed-0")
        );
        let refused = |e: &Experiment| e.validate("x").unwrap_err().to_string();
        let mut differs = exp();
        let mut fewer = same.clone();
        fewer.trainers.insert(
            Algorithm::Ppo,
            serde_json::json!({"env_steps": 4096.0, "segment": 512}),
        );
        differs.budgets.insert("also".into(), fewer);
        let m = refused(&differs);
        assert!(
            m.contains("budget also (runs_of quick)") && m.contains("cell ncap seed 0"),
            "{m}"
        );
        let mut unknown = exp();
        let mut to_nowhere = same.clone();
        to_nowhere.runs_of = Some("paper".into());
        unknown.budgets.insert("also".into(), to_nowhere);
        assert!(refused(&unknown).contains("no budget \"paper\""));
        let mut own = exp();
        let mut to_itself = same.clone();
        to_itself.runs_of = Some("also".into());
        own.budgets.insert("also".into(), to_itself);
        assert!(refused(&own).contains("its own budget"));
        let mut chained = exp();
        chained.budgets.insert("also".into(), same.clone());
        let mut twice = same;
        twice.runs_of = Some("also".into());
        chained.budgets.insert("again".into(), twice);
        assert!(refused(&chained).contains("themselves another budget's"));
    }

    /// A budget's keys are its note and the trainers' names, generated from
    /// the list of trainers; anything else is refused by name.
    #[test]
    fn a_budget_holds_fields_per_trainer_and_nothing_else() {
        let b: Budget = serde_json::from_value(serde_json::json!({
            "note": "1e5 steps",
            "ppo": {"env_steps": 1e5},
            "es": {"generations": 3}
        }))
        .unwrap();
        assert_eq!(b.note, "1e5 steps");
        assert_eq!(
            b.trainers.keys().copied().collect::<Vec<_>>(),
            [Algorithm::Es, Algorithm::Ppo]
        );
        assert_eq!(
            b.trainers[&Algorithm::Ppo],
            serde_json::json!({"env_steps": 1e5})
        );
        let bad = serde_json::from_value::<Budget>(serde_json::json!({"sac": {}})).unwrap_err();
        assert!(bad.to_string().contains("sac"), "{bad}");
        let back = serde_json::to_value(&b).unwrap();
        assert_eq!(
            back,
            serde_json::json!({"note": "1e5 steps", "es": {"generations": 3}, "ppo": {"env_steps": 1e5}})
        );
    }
}
