//! `ncap experiment report`: what an experiment's results show, from the
//! files alone (no simulation): per cell, the learning curve's mean and
//! 95 % bootstrap interval over seeds at every logged env step, the
//! initial and final returns, the area under the curve and zero-shot
//! transfer, as CSV, Markdown and PNG/SVG plots.
//!
//! A seed counts when its run is done (`final.json`); seeds still training
//! or never started are listed by number in every table, never averaged
//! over silently. A done run that trained for another length than the grid
//! now gives its cell (one finished before the cell was lengthened) is
//! refused by name, as the runner refuses it.

use ncap_core::Named;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::runner::{check_done_length, SeedResult, FINAL};
use super::stats::{bootstrap, label_seed, Estimate, RESAMPLES};
use super::{Experiment, ExperimentError};
use crate::plot::{band_plot, Band, BandStyle};

/// One seed's data.
#[derive(Debug, Clone)]
pub struct SeedData {
    /// The seed.
    pub seed: u64,
    /// Its `final.json`.
    pub result: SeedResult,
    /// `(env_steps, test return)` from `metrics.csv`.
    pub curve: Vec<(f64, f64)>,
}

/// One cell's data and aggregates.
#[derive(Debug, Clone)]
pub struct CellReport {
    /// Cell name.
    pub name: String,
    /// Legend label.
    pub label: String,
    /// Trainer.
    pub algorithm: super::Algorithm,
    /// Done seeds.
    pub seeds: Vec<SeedData>,
    /// Seeds with a run directory but no `final.json` (training or interrupted).
    pub partial: Vec<u64>,
    /// Seeds never started.
    pub missing: Vec<u64>,
    /// Trainable parameters (of the first done seed).
    pub params: Option<usize>,
    /// `(env_steps, estimate)` at every step logged by every done seed.
    pub curve: Vec<(f64, Estimate)>,
    /// The return at the initial weights, before any update, on the final
    /// evaluation's episodes (`final.json`'s `initial_mean_return`), for
    /// every algorithm alike; for results that predate that record, the
    /// first logged test return.
    pub initial: Estimate,
    /// Final return: episodes with seeds 0..10 of each delivered policy.
    pub final_return: Estimate,
    /// Mean test return over the logged curve (area under the curve ÷ steps).
    pub area: Estimate,
    /// Transfer: `(joints, estimate)`.
    pub transfer: Vec<(usize, Estimate)>,
}

/// A whole report.
#[derive(Debug, Clone)]
pub struct Report {
    /// The experiment.
    pub experiment: Experiment,
    /// The budget.
    pub budget: String,
    /// The seeds asked for.
    pub seeds: Vec<u64>,
    /// Per cell, in file order.
    pub cells: Vec<CellReport>,
}

impl Report {
    /// The cell called `name`.
    pub fn cell(&self, name: &str) -> Option<&CellReport> {
        self.cells.iter().find(|c| c.name == name)
    }
}

fn estimate(values: &[f64], label: &str) -> Estimate {
    bootstrap(values, RESAMPLES, label_seed(label))
}

/// Gather and aggregate what exists for `exp` under `budget` in `results`.
pub fn gather(
    exp: &Experiment,
    budget: &str,
    seeds: &[u64],
    results: &Path,
) -> Result<Report, ExperimentError> {
    if !exp.budgets.contains_key(budget) {
        return Err(ExperimentError::Invalid {
            experiment: exp.name.clone(),
            message: format!("no budget {budget:?}"),
        });
    }
    let mut cells = Vec::new();
    for cell in &exp.cells {
        let (mut done, mut partial, mut missing) = (Vec::new(), Vec::new(), Vec::new());
        for &seed in seeds {
            let dir = exp.run_dir(results, budget, &cell.name, seed);
            let final_path = dir.join(FINAL);
            // A run is done when its final.json exists; then that file and
            // its metrics must be sound, or the report refuses them by name
            // (a run still training has no final.json, and is partial).
            let done_run = std::fs::symlink_metadata(&final_path).is_ok();
            let read = |what: &Path, message: String| ExperimentError::File {
                path: what.display().to_string(),
                message,
            };
            let result = if done_run {
                let text = crate::files::read_run_text(&final_path, crate::files::RESULT_LIMIT)
                    .map_err(|e| read(&final_path, e.to_string()))?;
                let r: SeedResult =
                    serde_json::from_str(&text).map_err(|e| read(&final_path, e.to_string()))?;
                let metrics = dir.join(crate::train::run::METRICS);
                let curve = crate::curves::read_metrics(&metrics)
                    .map_err(|e| read(&metrics, e.to_string()))?;
                r.check(
                    &cell.name,
                    seed,
                    curve.last().map(|p| p.0),
                    crate::swimmer::EPISODE_STEPS as f64,
                )
                .map_err(|m| read(&final_path, m))?;
                // A run shorter or longer than the grid now gives it (its
                // cell lengthened since) would be averaged with runs of
                // another length: refused by name, as the runner does.
                let config = exp.run_config(cell, budget, seed).map_err(|message| {
                    ExperimentError::Invalid {
                        experiment: exp.name.clone(),
                        message: format!("cell {}: {message}", cell.name),
                    }
                })?;
                check_done_length(
                    &dir,
                    &config,
                    (&cell.name, seed),
                    "not reported beside the grid's other runs (move the directory away, \
                     or report it with the grid that ran it)",
                )?;
                Some((r, curve))
            } else {
                None
            };
            match result {
                Some((result, curve)) => done.push(SeedData {
                    seed,
                    result,
                    curve,
                }),
                _ if dir.exists() => partial.push(seed),
                _ => missing.push(seed),
            }
        }
        let key = |what: &str| format!("{}/{budget}/{}/{what}", exp.name, cell.name);
        // Steps every done seed logged (equal configs log the same steps).
        let mut curve = Vec::new();
        if let Some(first) = done.first() {
            for (i, &(x, _)) in first.curve.iter().enumerate() {
                let vals: Vec<f64> = done
                    .iter()
                    .filter_map(|s| s.curve.get(i).filter(|p| p.0 == x).map(|p| p.1))
                    .collect();
                if vals.len() == done.len() {
                    curve.push((x, estimate(&vals, &key(&format!("curve@{x}")))));
                }
            }
        }
        // The initial weights' own evaluation where every seed has it; the
        // cell never mixes it with first curve points (ES logs its first
        // row after one generation's update).
        let recorded: Option<Vec<f64>> =
            done.iter().map(|s| s.result.initial_mean_return).collect();
        let firsts: Vec<f64> = match recorded {
            Some(v) if !v.is_empty() => v,
            _ => done
                .iter()
                .filter_map(|s| s.curve.first().map(|p| p.1))
                .collect(),
        };
        let finals: Vec<f64> = done.iter().map(|s| s.result.mean_return).collect();
        let areas: Vec<f64> = done
            .iter()
            .filter(|s| !s.curve.is_empty())
            .map(|s| s.curve.iter().map(|p| p.1).sum::<f64>() / s.curve.len() as f64)
            .collect();
        let mut transfer = Vec::new();
        if let Some(first) = done.first() {
            for (k, &(joints, _)) in first.result.transfer.iter().enumerate() {
                let vals: Vec<f64> = done
                    .iter()
                    .filter_map(|s| {
                        s.result
                            .transfer
                            .get(k)
                            .filter(|t| t.0 == joints)
                            .map(|t| t.1)
                    })
                    .collect();
                if vals.len() == done.len() {
                    transfer.push((joints, estimate(&vals, &key(&format!("transfer@{joints}")))));
                }
            }
        }
        cells.push(CellReport {
            name: cell.name.clone(),
            label: cell.label.clone(),
            algorithm: cell.algorithm,
            params: done.first().map(|s| s.result.params),
            initial: estimate(&firsts, &key("initial")),
            final_return: estimate(&finals, &key("final")),
            area: estimate(&areas, &key("area")),
            curve,
            transfer,
            seeds: done,
            partial,
            missing,
        });
    }
    Ok(Report {
        experiment: exp.clone(),
        budget: budget.to_owned(),
        seeds: seeds.to_vec(),
        cells,
    })
}

/// A row of `aggregates.csv`.
#[derive(Debug, Serialize)]
struct AggregateRow<'a> {
    cell: &'a str,
    env_steps: f64,
    n: usize,
    mean: f64,
    ci_low: f64,
    ci_high: f64,
}

fn seeds_text(v: &[u64]) -> String {
    if v.is_empty() {
        "—".into()
    } else {
        v.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
    }
}

/// Text made safe for a Markdown table cell: a `|` would split the cell
/// and a line break end the row, so a label holding either cannot break
/// the table.
pub fn table_text(s: &str) -> String {
    s.replace('|', "\\|").replace(['\n', '\r'], " ")
}

/// Which test drew each cell's curve, e.g. `NCAP: tonic (PPO samples its
/// actions)`.
fn protocols(r: &Report) -> String {
    let mut out: Vec<String> = Vec::new();
    for c in &r.cells {
        let Some(cell) = r.experiment.cell(&c.name) else {
            continue;
        };
        let what = match r.experiment.run_config(cell, &r.budget, 0) {
            Ok(config) => config.test_description(),
            Err(e) => format!("(configuration unreadable: {e})"),
        };
        out.push(format!("{} — {what}", table_text(&c.label)));
    }
    out.join("; ")
}

/// The Markdown report.
pub fn markdown(r: &Report, commands: &[String]) -> String {
    let e = &r.experiment;
    let mut s = String::new();
    let _ = writeln!(s, "# {} (`{}`, budget `{}`)\n", e.title, e.name, r.budget);
    if !e.description.is_empty() {
        let _ = writeln!(s, "{}\n", e.description);
    }
    if let Some(b) = e.budgets.get(&r.budget) {
        if !b.note.is_empty() {
            let _ = writeln!(s, "Budget `{}`: {}.\n", r.budget, b.note);
        }
    }
    for c in &e.cells {
        if let Some(own) = c.budgets.get(&r.budget) {
            let _ = writeln!(
                s,
                "Cell {} under `{}`, unlike the budget: {}.\n",
                table_text(&c.label),
                r.budget,
                own.note
            );
        }
    }
    let _ = writeln!(
        s,
        "Mean over training seeds with its 95 % percentile-bootstrap interval ({RESAMPLES} resamples, seeded). \
         *Initial*: the return at the initial weights, before any update, on the final evaluation's episodes \
         (results from before stop 19 that lack it: the first logged test return); \
         *final*: the delivered policy's mean return on episodes with seeds 0–{}; \
         *area*: the mean test return over the logged curve. Training seeds {}.\n",
        e.final_episodes.saturating_sub(1),
        seeds_text(&r.seeds)
    );
    let _ = writeln!(s, "Curves drawn by: {}.\n", protocols(r));
    let _ = writeln!(
        s,
        "| cell | algorithm | params | seeds done | still running | not started | initial | final | area |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for c in &r.cells {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}/{} | {} | {} | {} | {} | {} |",
            table_text(&c.label),
            c.algorithm.name().to_uppercase(),
            c.params.map_or("—".into(), |p| p.to_string()),
            c.seeds.len(),
            r.seeds.len(),
            seeds_text(&c.partial),
            seeds_text(&c.missing),
            c.initial.show(),
            c.final_return.show(),
            c.area.show()
        );
    }
    if r.cells.iter().any(|c| !c.transfer.is_empty()) {
        let joints: Vec<usize> = r
            .cells
            .iter()
            .find(|c| !c.transfer.is_empty())
            .map(|c| c.transfer.iter().map(|t| t.0).collect())
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "\nZero-shot transfer of each trained NCAP (the final evaluation's episodes at each length):\n"
        );
        let _ = write!(s, "| cell |");
        for j in &joints {
            let _ = write!(s, " N = {j} |");
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "|---|{}", "---|".repeat(joints.len()));
        for c in r.cells.iter().filter(|c| !c.transfer.is_empty()) {
            let _ = write!(s, "| {} |", table_text(&c.label));
            for (_, est) in &c.transfer {
                let _ = write!(s, " {} |", est.show());
            }
            let _ = writeln!(s);
        }
    }
    let _ = writeln!(s, "\n![learning curves](curves.png)\n");
    let _ = writeln!(
        s,
        "![final return against parameters](final-vs-params.png)\n"
    );
    if r.cells.iter().any(|c| !c.transfer.is_empty()) {
        let _ = writeln!(s, "![zero-shot transfer](transfer.png)\n");
    }
    let _ = writeln!(s, "Reproduce:\n\n```sh");
    for c in commands {
        let _ = writeln!(s, "{c}");
    }
    let _ = writeln!(s, "```");
    s
}

/// Write the report's files into `out`: `aggregates.csv`, `summary.json`,
/// `report.md`, and `curves`, `final-vs-params`, `transfer` as PNG and SVG.
pub fn write(r: &Report, out: &Path, commands: &[String]) -> Result<Vec<PathBuf>, ExperimentError> {
    let io = |p: &Path, e: std::io::Error| ExperimentError::File {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    let mut written = Vec::new();
    let mut csv = String::from("cell,env_steps,n,mean,ci_low,ci_high\n");
    for c in &r.cells {
        for (x, est) in &c.curve {
            let row = AggregateRow {
                cell: &c.name,
                env_steps: *x,
                n: est.n,
                mean: est.mean,
                ci_low: est.lo,
                ci_high: est.hi,
            };
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{}",
                row.cell, row.env_steps, row.n, row.mean, row.ci_low, row.ci_high
            );
        }
    }
    let path = out.join("aggregates.csv");
    crate::atomic::write(&path, csv.as_bytes()).map_err(|e| io(&path, e))?;
    written.push(path);
    let summary: Vec<serde_json::Value> = r
        .cells
        .iter()
        .map(|c| {
            serde_json::json!({
                "cell": c.name, "label": c.label, "algorithm": c.algorithm,
                "params": c.params, "seeds_done": c.seeds.iter().map(|s| s.seed).collect::<Vec<_>>(),
                "seeds_running": c.partial, "seeds_missing": c.missing,
                "initial": c.initial, "final": c.final_return, "area": c.area,
                "transfer": c.transfer,
            })
        })
        .collect();
    let path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    crate::atomic::write(&path, text.as_bytes()).map_err(|e| io(&path, e))?;
    written.push(path);
    let path = out.join("report.md");
    crate::atomic::write(&path, markdown(r, commands).as_bytes()).map_err(|e| io(&path, e))?;
    written.push(path);
    let title = format!("{} ({} budget)", r.experiment.title, r.budget);
    let curves: Vec<Band> = r
        .cells
        .iter()
        .filter(|c| !c.curve.is_empty())
        .map(|c| Band {
            label: format!("{} (n = {})", c.label, c.seeds.len()),
            points: c
                .curve
                .iter()
                .map(|(x, e)| (*x, e.mean, e.lo, e.hi))
                .collect(),
        })
        .collect();
    let finals: Vec<Band> = r
        .cells
        .iter()
        .filter(|c| c.final_return.n > 0)
        .map(|c| Band {
            label: format!("{} (n = {})", c.label, c.final_return.n),
            points: vec![(
                c.params.unwrap_or(1) as f64,
                c.final_return.mean,
                c.final_return.lo,
                c.final_return.hi,
            )],
        })
        .collect();
    let transfer: Vec<Band> = r
        .cells
        .iter()
        .filter(|c| !c.transfer.is_empty())
        .map(|c| Band {
            label: format!("{} (n = {})", c.label, c.seeds.len()),
            points: c
                .transfer
                .iter()
                .map(|(j, e)| (*j as f64, e.mean, e.lo, e.hi))
                .collect(),
        })
        .collect();
    for ext in ["png", "svg"] {
        let p = out.join(format!("curves.{ext}"));
        band_plot(
            &curves,
            &title,
            "environment steps",
            "test return",
            BandStyle::Curves,
            &p,
        )?;
        written.push(p);
        let p = out.join(format!("final-vs-params.{ext}"));
        band_plot(
            &finals,
            &title,
            "trainable parameters (log scale)",
            "final return",
            BandStyle::LogPoints,
            &p,
        )?;
        written.push(p);
        if !transfer.is_empty() {
            let p = out.join(format!("transfer.{ext}"));
            band_plot(
                &transfer,
                &title,
                "joints",
                "return (zero-shot)",
                BandStyle::Points,
                &p,
            )?;
            written.push(p);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A label with a `|` or a line break cannot split a cell or end a row.
    #[test]
    fn labels_cannot_break_a_table() {
        assert_eq!(table_text("a | b\nc\r"), "a \\| b c ");
        assert!(!table_text("x|y").contains(" | "));
    }
}
