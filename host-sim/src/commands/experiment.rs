//! Grids of training runs and what is read from them: `experiment run`,
//! `report`, `claims` and `navigate-table`, and `curves` for any runs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};

use super::{command_line, say, threads, Out};

/// `ncap experiment …`.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Train every (cell, seed) of the experiment not done yet (resumable, shardable).
    Run(ExperimentRunArgs),
    /// Aggregate what exists: CSV, Markdown and PNG/SVG plots with 95 % bootstrap intervals.
    Report(ExperimentReportArgs),
    /// Check the paper's claims against every experiment's results.
    Claims(ExperimentClaimsArgs),
    /// The navigate results table (fixed law, trained cells, published PPO) from the committed runs.
    NavigateTable(NavigateTableArgs),
}

/// Which results of an experiment.
#[derive(Debug, Args)]
pub struct ExperimentSelect {
    /// The experiment file (experiments/*.json).
    #[arg(value_name = "FILE.json")]
    pub file: PathBuf,
    /// Budget: a name from the file (quick, paper).
    #[arg(long, default_value = "quick")]
    pub budget: String,
    /// Seeds, e.g. 0..10 (end exclusive) or 0,3,7 (default: the file's).
    #[arg(long, value_name = "SEEDS")]
    pub seeds: Option<String>,
    /// Results directory (default results/experiments/NAME).
    #[arg(long, value_name = "DIR")]
    pub results: Option<PathBuf>,
}

/// Arguments of `ncap experiment run`.
#[derive(Debug, Args)]
pub struct ExperimentRunArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub select: ExperimentSelect,
    /// This process's share of the grid, i/k (under MPI each rank takes
    /// its share of that).
    #[arg(long, value_name = "i/k", default_value = "0/1")]
    pub shard: crate::experiment::runner::Shard,
    /// Spread the cells over the ranks of an MPI job (implied when started
    /// by `mpirun`/`srun`). Needs a build with `--features mpi`.
    #[arg(long)]
    pub mpi: bool,
    /// Only these cells, comma-separated (default: every cell).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub cells: Option<Vec<String>>,
    /// Runs at once.
    #[arg(long, value_name = "J", default_value_t = 1)]
    pub jobs: usize,
    /// Threads per run (default: cores ÷ jobs).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `ncap experiment report`.
#[derive(Debug, Args)]
pub struct ExperimentReportArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub select: ExperimentSelect,
    /// Output directory (default RESULTS/BUDGET/report).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Every experiment's results at one budget (`claims`, `navigate-table`).
#[derive(Debug, Args)]
pub struct ExperimentsAt {
    /// Directory of experiment files.
    #[arg(long, value_name = "DIR", default_value = "experiments")]
    pub experiments: PathBuf,
    /// Directory holding each experiment's results as NAME/.
    #[arg(long, value_name = "DIR", default_value = "results/experiments")]
    pub results_root: PathBuf,
    /// Budget.
    #[arg(long, default_value = "quick")]
    pub budget: String,
}

/// Arguments of `ncap experiment claims`.
#[derive(Debug, Args)]
pub struct ExperimentClaimsArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub all: ExperimentsAt,
    /// The registered measures (a claims file).
    #[arg(
        long,
        value_name = "FILE.json",
        default_value = "experiments/claims/paper.json"
    )]
    pub claims: PathBuf,
    /// Output Markdown (default RESULTS_ROOT/claims-BUDGET.md).
    #[arg(long, value_name = "FILE.md")]
    pub out: Option<PathBuf>,
}

/// Arguments of `ncap experiment navigate-table`.
#[derive(Debug, Args)]
pub struct NavigateTableArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub all: ExperimentsAt,
    /// Replace the table between the `navigate-table` markers of these
    /// Markdown files instead of printing it.
    #[arg(long, value_name = "FILE.md", value_delimiter = ',')]
    pub write: Vec<PathBuf>,
}

/// Arguments of `ncap curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Run directories (each with metrics.csv and weights.json).
    #[arg(required = true, value_name = "RUN_DIR")]
    pub runs: Vec<PathBuf>,
    /// Output image (PNG, or SVG by the extension with --log-x).
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Plot title.
    #[arg(
        long,
        default_value = "swimmer: test return of the deterministic policy"
    )]
    pub title: String,
    /// Logarithmic env-steps axis (for budgets of different orders; step 0 is left out).
    #[arg(long)]
    pub log_x: bool,
}

/// The experiment, its seeds and its results directory.
fn experiment_selection(
    s: &ExperimentSelect,
) -> Result<(crate::experiment::Experiment, Vec<u64>, PathBuf)> {
    let exp = crate::experiment::Experiment::read(&s.file)?;
    if !exp.budgets.contains_key(&s.budget) {
        bail!(
            "--budget {}: {} has budgets {:?}",
            s.budget,
            s.file.display(),
            exp.budgets.keys().collect::<Vec<_>>()
        );
    }
    // A cell whose runs are another grid's is read only if that grid,
    // beside this file, configures it identically.
    exp.check_shared(s.file.parent().unwrap_or(Path::new("")), &s.budget)?;
    let seeds = match &s.seeds {
        Some(t) => crate::experiment::parse_seeds(t).map_err(|e| anyhow::anyhow!("--seeds {e}"))?,
        None => exp.seed_list(None),
    };
    let results = s
        .results
        .clone()
        .unwrap_or_else(|| Path::new("results/experiments").join(&exp.name));
    Ok((exp, seeds, results))
}

/// `ncap experiment …`: run the chosen command.
pub fn experiment(c: &ExperimentCommand, ranks: crate::ranks::Ranks, out: Out) -> Result<()> {
    match c {
        ExperimentCommand::Run(a) => run(a, ranks, out),
        ExperimentCommand::Report(a) => report(a, out),
        ExperimentCommand::Claims(a) => claims(a, out),
        ExperimentCommand::NavigateTable(a) => navigate_table(a, out),
    }
}

/// `ncap experiment run`: train every (cell, seed) of this shard not done yet.
pub fn run(a: &ExperimentRunArgs, ranks: crate::ranks::Ranks, out: Out) -> Result<()> {
    use crate::experiment::runner;
    let (exp, seeds, results) = experiment_selection(&a.select)?;
    if a.jobs == 0 {
        bail!("--jobs 0: need at least one");
    }
    let threads = match a.threads {
        Some(t) => threads(Some(t))?,
        None => (crate::parallel::available_threads() / a.jobs).max(1),
    };
    // Under MPI each rank is a shard of this process's shard.
    let shard = a
        .shard
        .split(ranks.rank(), ranks.size())
        .map_err(|e| anyhow::anyhow!("--shard: {e}"))?;
    let grid = runner::RunGrid {
        budget: a.select.budget.clone(),
        seeds,
        shard,
        jobs: a.jobs,
        threads,
        results: results.clone(),
        progress: !a.quiet,
        command: command_line(),
        cells: a.cells.clone(),
    };
    let s = runner::run(&exp, &grid)?;
    say!(out, "{}: {} runs in this shard: {} were done, {} trained now, {} held by another process; results in {}",
        exp.name,
        s.items,
        s.already_done,
        s.trained,
        s.busy,
        results.join(exp.runs_budget(&a.select.budget)).display()
    );
    Ok(())
}

/// `ncap experiment report`: the grid's tables and plots from what exists.
pub fn report(a: &ExperimentReportArgs, out: Out) -> Result<()> {
    use crate::experiment::report;
    let (exp, seeds, results) = experiment_selection(&a.select)?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| results.join(&a.select.budget).join("report"));
    let r = report::gather(&exp, &a.select.budget, &seeds, &results)?;
    let file = a.select.file.display();
    let commands = vec![
        format!("ncap experiment run {file} --budget {}", a.select.budget),
        format!("ncap experiment report {file} --budget {}", a.select.budget),
    ];
    let written = report::write(&r, &dir, &commands)?;
    for c in &r.cells {
        say!(
            out,
            "{:<24} {}/{} seeds done; final {}",
            c.label,
            c.seeds.len(),
            seeds.len(),
            c.final_return.show()
        );
    }
    say!(out, "{} files in {}", written.len(), dir.display());
    Ok(())
}

/// `ncap experiment claims`: every registered claim's verdict, as Markdown.
pub fn claims(a: &ExperimentClaimsArgs, out: Out) -> Result<()> {
    use crate::experiment::{claims, report};
    let mut reports = claims::Reports::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&a.all.experiments)
        .with_context(|| format!("--experiments {}", a.all.experiments.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    for f in &files {
        let exp = crate::experiment::Experiment::read(f)?;
        if !exp.budgets.contains_key(&a.all.budget) {
            continue;
        }
        exp.check_shared(&a.all.experiments, &a.all.budget)?;
        let seeds = exp.seed_list(None);
        let r = report::gather(
            &exp,
            &a.all.budget,
            &seeds,
            &a.all.results_root.join(&exp.name),
        )?;
        if reports.insert(exp.name.clone(), r).is_some() {
            bail!(
                "{}: another grid file in {} is also named {:?}; a claim could read either",
                f.display(),
                a.all.experiments.display(),
                exp.name
            );
        }
    }
    let registered = claims::Registered::read(&a.claims)?;
    if !a.all.results_root.is_dir() {
        anyhow::bail!(
            "--results-root {}: not a directory",
            a.all.results_root.display()
        );
    }
    let checked = claims::check(&registered, &reports);
    let path = a.out.clone().unwrap_or_else(|| {
        a.all
            .results_root
            .join(format!("claims-{}.md", a.all.budget))
    });
    let commands = vec![format!(
        "ncap experiment claims --budget {} --claims {} --out {}",
        a.all.budget,
        a.claims.display(),
        path.display()
    )];
    crate::atomic::write(
        &path,
        claims::markdown(&registered, &checked, &a.all.budget, &commands).as_bytes(),
    )
    .with_context(|| format!("--out {}", path.display()))?;
    for c in &checked {
        say!(out, "{} {:?}: {}", c.id, c.verdict, c.claim);
    }
    say!(out, "claims: {}", path.display());
    Ok(())
}

/// `ncap experiment navigate-table`: print the navigate table, or write it
/// between the markers of every `--write` file as one change.
pub fn navigate_table(a: &NavigateTableArgs, out: Out) -> Result<()> {
    use crate::experiment::navigate_table;
    let table = navigate_table::table(&a.all.experiments, &a.all.results_root, &a.all.budget)?;
    if a.write.is_empty() {
        say!(out, "{table}");
    }
    // Every file is checked before any is written, and all are
    // written as one change, so a file without the markers (or one
    // that cannot be written) leaves all of them as they were.
    let mut updated = Vec::new();
    for doc in &a.write {
        let text = crate::files::read_text(doc, crate::files::RESULT_LIMIT)
            .with_context(|| format!("--write {}", doc.display()))?;
        let new = navigate_table::replace(&text, &table).with_context(|| {
            format!(
                "--write {}: no `{}` … `{}` markers, each on a line of its own",
                doc.display(),
                navigate_table::START,
                navigate_table::END
            )
        })?;
        updated.push((doc.as_path(), new));
    }
    let files: Vec<(&std::path::Path, &[u8])> =
        updated.iter().map(|(d, t)| (*d, t.as_bytes())).collect();
    crate::atomic::write_all(&files).context("--write")?;
    for (doc, _) in &updated {
        say!(out, "updated {}", doc.display());
    }
    Ok(())
}

/// `ncap curves`: the runs' learning curves on one env-steps axis.
pub fn curves(a: &CurvesArgs, out: Out) -> Result<()> {
    let runs = a
        .runs
        .iter()
        .map(|d| crate::curves::load(d))
        .collect::<Result<Vec<_>, _>>()?;
    crate::curves::plot(&runs, &a.title, a.log_x, &a.out)?;
    say!(out, "{} curves: {}", runs.len(), a.out.display());
    Ok(())
}
