//! `ncap experiment` end to end on a tiny grid (two cells, two seeds, a
//! few generations and updates): sharding, resume of a half-done grid after
//! `kill -9`, results equal to direct training runs, and a report that
//! marks missing seeds.

mod common;
use common::Scratch;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use host_sim::experiment::{Experiment, RunConfig};
use host_sim::train::{self, RunOptions};
use host_sim::weights_file::WeightsFile;

const TINY: &str = r#"{
  "name": "tiny", "title": "a tiny grid", "seeds": 2, "joints": 5,
  "transfer": [4, 6], "final_episodes": 2,
  "budgets": {
    "quick": { "note": "a few generations and updates",
               "es": { "population": 4, "generations": 3, "env_steps": null, "episode_steps": 150, "eval_episodes": 1 },
               "ppo": { "env_steps": 2048, "segment": 256, "batch_iterations": 3, "episode_steps": 150,
                        "epoch_steps": 300, "test_episodes": 1, "critic_hidden": [8] } }
  },
  "cells": [
    { "name": "es-ncap", "label": "ES NCAP", "algorithm": "es" },
    { "name": "ppo-mlp", "label": "PPO MLP", "algorithm": "ppo",
      "config": { "policy": { "kind": "mlp", "hidden": [4], "activation": "tanh" } } }
  ]
}"#;

fn ncap(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The `cpu_seconds` of a run's `final.json`.
fn cpu_seconds(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("final.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.get("cpu_seconds").map(|c| c.as_f64().unwrap())
}

fn params(dir: &Path) -> Vec<u32> {
    WeightsFile::read(&dir.join("weights.json"))
        .unwrap()
        .params
        .iter()
        .map(|p| p.to_bits())
        .collect()
}

/// A scratch directory holding the tiny grid's file, and where its results go.
fn tiny_grid(name: &str) -> (Scratch, PathBuf, PathBuf) {
    let root = Scratch::dir(name);
    let file = root.join("tiny.json");
    std::fs::write(&file, TINY).unwrap();
    let results = root.join("results");
    (root, file, results)
}

#[test]
fn a_tiny_grid_runs_resumes_and_reports() {
    let (root, file, results) = tiny_grid("grid");
    let (f, r) = (file.to_str().unwrap(), results.to_str().unwrap());

    // Shard 0 of 2 takes grid items 0 and 2: seed 0 of each cell.
    let (ok, out, err) = ncap(&[
        "experiment",
        "run",
        f,
        "--results",
        r,
        "--shard",
        "0/2",
        "--quiet",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("2 runs in this shard: 0 were done, 2 trained now"),
        "{out}"
    );
    let seed0 = results.join("quick/es-ncap/seed-0");
    assert!(seed0.join("final.json").exists());
    // One run at a time (`--jobs 1`): the process's CPU time is the run's,
    // and it is recorded beside the wall time.
    let cpu = cpu_seconds(&seed0).expect("CPU time of a run trained alone");
    assert!(cpu > 0.0 && cpu.is_finite(), "{cpu}");
    assert!(
        !seed0.join("checkpoint.json").exists(),
        "checkpoints are removed when done"
    );

    // Half done: the report counts seed 1 as not started, and says so.
    let (ok, out, err) = ncap(&["experiment", "report", f, "--results", r]);
    assert!(ok, "{err}");
    assert!(out.contains("1/2 seeds done"), "{out}");
    let md = std::fs::read_to_string(results.join("quick/report/report.md")).unwrap();
    assert!(md.contains("| ES NCAP | ES | 4 | 1/2 | — | 1 |"), "{md}");

    // Kill the other shard while it trains seed 1 of the ES cell.
    let mut child = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args([
            "experiment",
            "run",
            f,
            "--results",
            r,
            "--shard",
            "1/2",
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let es1 = results.join("quick/es-ncap/seed-1");
    let deadline = Instant::now() + Duration::from_secs(120);
    while !es1.join("checkpoint.json").exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(30));
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        !es1.join("final.json").exists(),
        "the shard finished before it was killed"
    );
    // The grid changed since the kill (another budget's steps): the
    // checkpoint is not resumed under the new label, and the field is named.
    let changed = root.join("tiny-changed.json");
    std::fs::write(
        &changed,
        TINY.replace(r#""generations": 3"#, r#""generations": 4"#),
    )
    .unwrap();
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        changed.to_str().unwrap(),
        "--results",
        r,
        "--shard",
        "1/2",
        "--quiet",
    ]);
    assert!(
        !ok && err.contains("generations") && err.contains("not resumed"),
        "{err}"
    );
    assert!(
        es1.join("checkpoint.json").exists(),
        "the checkpoint is kept"
    );
    // The stale lock of the killed process does not block the rerun.
    let (ok, out, err) = ncap(&[
        "experiment",
        "run",
        f,
        "--results",
        r,
        "--jobs",
        "2",
        "--quiet",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("4 runs in this shard: 2 were done, 2 trained now, 0 held"),
        "{out}"
    );
    // Two runs at once share the process's CPU time, so neither claims it.
    for cell in ["es-ncap", "ppo-mlp"] {
        let dir = results.join(format!("quick/{cell}/seed-1"));
        assert_eq!(cpu_seconds(&dir), None, "{cell}");
    }
    // Nothing is rerun.
    let (_, out, _) = ncap(&["experiment", "run", f, "--results", r, "--quiet"]);
    assert!(out.contains("4 were done, 0 trained now"), "{out}");

    // The interrupted-and-resumed run equals a direct, uninterrupted one.
    let exp = Experiment::read(&file).unwrap();
    let RunConfig::Es(config) = exp.run_config(&exp.cells[0], "quick", 1).unwrap() else {
        panic!("ES cell")
    };
    let direct = root.join("direct");
    train::train(
        config,
        &direct,
        "direct".into(),
        &RunOptions {
            threads: 1,
            progress: false,
            ranks: host_sim::ranks::Ranks::LOCAL,
            curve: None,
            sole_run: false,
        },
    )
    .unwrap();
    assert_eq!(params(&es1), params(&direct));

    // The full report: every figure in PNG and SVG, aggregates with n = 2.
    let (ok, out, err) = ncap(&["experiment", "report", f, "--results", r]);
    assert!(ok, "{err}");
    assert!(out.contains("2/2 seeds done"), "{out}");
    let rep = results.join("quick/report");
    for name in [
        "report.md",
        "aggregates.csv",
        "summary.json",
        "curves.png",
        "curves.svg",
        "final-vs-params.png",
        "final-vs-params.svg",
        "transfer.png",
        "transfer.svg",
    ] {
        assert!(rep.join(name).exists(), "{name} missing");
    }
    let csv = std::fs::read_to_string(rep.join("aggregates.csv")).unwrap();
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(2) == Some("2")),
        "{csv}"
    );
    // Asking for a seed that was never run shows it as not started.
    let (ok, _, err) = ncap(&["experiment", "report", f, "--results", r, "--seeds", "0..3"]);
    assert!(ok, "{err}");
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.contains("| 2/3 | — | 2 |"), "{md}");
    // Two identical reports are identical files (seeded bootstrap).
    let a = std::fs::read(rep.join("aggregates.csv")).unwrap();
    ncap(&["experiment", "report", f, "--results", r, "--seeds", "0..3"]);
    assert_eq!(a, std::fs::read(rep.join("aggregates.csv")).unwrap());

    // Every final.json records the initial weights' return on the same
    // episodes; a hand-edited or misplaced one is refused by name.
    let final0 = seed0.join("final.json");
    let good = std::fs::read_to_string(&final0).unwrap();
    let v: serde_json::Value = serde_json::from_str(&good).unwrap();
    assert_eq!(v["initial_returns"].as_array().unwrap().len(), 2, "{v}");
    for (field, value, says) in [
        ("mean_return", serde_json::json!(99999.0), "not the mean"),
        ("seed", serde_json::json!(1), "seed 1"),
        ("env_steps", serde_json::json!(7), "env steps"),
        ("cpu_seconds", serde_json::json!(-1.0), "cpu_seconds"),
    ] {
        let mut bad = v.clone();
        bad[field] = value;
        std::fs::write(&final0, bad.to_string()).unwrap();
        let (ok, _, err) = ncap(&["experiment", "report", f, "--results", r]);
        assert!(
            !ok && err.contains("final.json") && err.contains(says),
            "{field}: {err}"
        );
    }
    std::fs::write(&final0, &good).unwrap();
    let (ok, _, err) = ncap(&["experiment", "report", f, "--results", r]);
    assert!(ok, "{err}");
}

/// A cell lengthened under one budget after its seeds finished: the
/// finished runs are not the grid's any more, so the runner refuses them by
/// name and keeps them, trains the cell afresh once they are moved away,
/// and its report says why the cell departs from its budget.
#[test]
fn a_lengthened_cell_refuses_its_shorter_runs_and_says_why() {
    let (root, file, results) = tiny_grid("lengthened");
    let (f, r) = (file.to_str().unwrap(), results.to_str().unwrap());
    let only_es = ["--cells", "es-ncap", "--seeds", "0..1", "--quiet"];
    let run = |grid: &str| {
        let mut args = vec!["experiment", "run", grid, "--results", r];
        args.extend(only_es);
        ncap(&args)
    };
    let (ok, _, err) = run(f);
    assert!(ok, "{err}");
    let seed0 = results.join("quick/es-ncap/seed-0");
    let short = std::fs::read(seed0.join("final.json")).unwrap();

    let longer = root.join("tiny-longer.json");
    let cell = r#"{ "name": "es-ncap", "label": "ES NCAP", "algorithm": "es" }"#;
    assert!(TINY.contains(cell));
    std::fs::write(
        &longer,
        TINY.replace(
            cell,
            r#"{ "name": "es-ncap", "label": "ES NCAP", "algorithm": "es",
                 "budgets": { "quick": { "note": "still rising after 3 generations",
                                         "config": { "generations": 4 } } } }"#,
        ),
    )
    .unwrap();
    let l = longer.to_str().unwrap();
    let (ok, _, err) = run(l);
    assert!(
        !ok && err.contains("generations = 3")
            && err.contains("generations = 4")
            && err.contains("not counted as done"),
        "{err}"
    );
    // Nor does the report (and so the claims table) average it with runs
    // of the new length.
    let report = ["experiment", "report", l, "--results", r, "--seeds", "0..1"];
    let (ok, _, err) = ncap(&report);
    assert!(
        !ok && err.contains("weights.json")
            && err.contains("generations = 3")
            && err.contains("not reported"),
        "{err}"
    );
    assert!(!results.join("quick/report").exists(), "nothing written");
    assert_eq!(
        std::fs::read(seed0.join("final.json")).unwrap(),
        short,
        "kept"
    );
    // The unlengthened grid still counts it as done.
    let (ok, out, err) = run(f);
    assert!(
        ok && out.contains("1 were done, 0 trained now"),
        "{out}{err}"
    );

    std::fs::rename(&seed0, root.join("seed-0-short")).unwrap();
    let (ok, out, err) = run(l);
    assert!(
        ok && out.contains("0 were done, 1 trained now"),
        "{out}{err}"
    );
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(seed0.join("weights.json")).unwrap())
            .unwrap();
    assert_eq!(w["provenance"]["config"]["generations"], 4);
    let (ok, _, err) = ncap(&report);
    assert!(ok, "{err}");
    let md = std::fs::read_to_string(results.join("quick/report/report.md")).unwrap();
    assert!(
        md.contains(
            "Cell ES NCAP under `quick`, unlike the budget: still rising after 3 generations."
        ),
        "{md}"
    );
}

#[test]
fn bad_experiment_files_are_refused_with_the_field_named() {
    let root = Scratch::dir("bad");
    let file = root.join("bad.json");
    std::fs::write(
        &file,
        TINY.replace("\"batch_iterations\": 3", "\"batch_iteratons\": 3"),
    )
    .unwrap();
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        file.to_str().unwrap(),
        "--results",
        root.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("batch_iteratons"), "{err}");
    std::fs::write(&file, TINY).unwrap();
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        file.to_str().unwrap(),
        "--budget",
        "paper",
    ]);
    assert!(!ok && err.contains("--budget paper"), "{err}");
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        file.to_str().unwrap(),
        "--shard",
        "2/2",
    ]);
    assert!(!ok && err.contains("shard"), "{err}");
    // A cell that trains another task than the grid's could never finish:
    // refused before anything runs.
    std::fs::write(
        &file,
        TINY.replace(
            r#""algorithm": "es" }"#,
            r#""algorithm": "es", "config": { "task": "navigate" } }"#,
        ),
    )
    .unwrap();
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        file.to_str().unwrap(),
        "--results",
        root.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("grid's task"), "{err}");
}

/// Every committed grid file reads and validates (each cell under each
/// budget), its name is its file name, and it carries both budgets: a typo
/// in a figure's file fails here, not hours into a run.
#[test]
fn committed_experiment_files_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let e = Experiment::read(&path).unwrap_or_else(|err| panic!("{}: {err}", path.display()));
        assert_eq!(
            Some(e.name.as_str()),
            path.file_stem().and_then(|s| s.to_str())
        );
        for budget in e.budgets.keys() {
            for cell in &e.cells {
                e.run_config(cell, budget, 0)
                    .unwrap_or_else(|err| panic!("{} {budget} {}: {err}", e.name, cell.name));
            }
            // A shared cell's grid configures it identically at every budget.
            e.check_shared(&dir, budget)
                .unwrap_or_else(|err| panic!("{} {budget}: {err}", e.name));
        }
        assert!(e.budgets.contains_key("quick") && e.budgets.contains_key("paper"));
        seen += 1;
    }
    assert!(seen >= 5, "found {seen} experiment files");
}

/// A PPO config without the MLP σ-head fields when its policy is not an
/// MLP: no other actor reads them. (PPO's NCAP runs at the paper budget,
/// seeds 0-5, were started before the σ head was corrected, and record the
/// old head; their training is the one the grid gives today.)
fn unread_removed(mut config: serde_json::Value) -> serde_json::Value {
    if config["policy"]["kind"] != "mlp" {
        if let Some(m) = config.as_object_mut() {
            m.retain(|k, _| !k.starts_with("mlp_"));
        }
    }
    config
}

/// Every committed run was trained with the configuration its grid gives it
/// today (the runner refuses to resume a run whose checkpoint differs, so a
/// change to the config layering that moved any field would fail here, not
/// only when the next runner resumes). Older PPO and DDPG configs are read
/// through the same legacy conversions the runner uses.
#[test]
fn committed_runs_were_trained_with_their_grids_configs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (mut checked, mut differ) = (0, Vec::<String>::new());
    for entry in std::fs::read_dir(root.join("experiments")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let e = Experiment::read(&path).unwrap();
        for budget in e.budgets.keys() {
            for cell in e.cells.iter().filter(|c| c.runs_of.is_none()) {
                for seed in 0..e.seeds {
                    let dir = root
                        .join("results/experiments")
                        .join(&e.name)
                        .join(budget)
                        .join(&cell.name)
                        .join(format!("seed-{seed}"));
                    let Ok(text) = std::fs::read_to_string(dir.join("weights.json")) else {
                        continue;
                    };
                    let stored: serde_json::Value = serde_json::from_str(&text).unwrap();
                    let stored = stored["provenance"]["config"].clone();
                    let (want, found) = e
                        .run_config(cell, budget, seed)
                        .unwrap()
                        .beside_stored(stored)
                        .unwrap();
                    let (want, found) = (unread_removed(want), unread_removed(found));
                    if let Some(d) = train::config::first_difference(&want, &found, "") {
                        differ.push(format!("{}: {d:?}", dir.display()));
                    }
                    checked += 1;
                }
            }
        }
    }
    assert!(differ.is_empty(), "{}", differ.join("\n"));
    assert!(checked >= 100, "checked {checked} runs");
}

/// The table rows (`| …` lines) of a Markdown file.
fn table_rows(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with('|'))
        .map(str::to_owned)
        .collect()
}

/// The committed results and what is shown from them agree: every
/// committed report and claims table regenerates from the committed run
/// directories to the same rows, and the README's claims table is the
/// generated one. Adding results without regenerating, or editing a number
/// or verdict by hand, fails here.
#[test]
fn committed_reports_and_claims_regenerate_from_committed_results() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let results = root.join("results/experiments");
    let scratch = Scratch::dir("committed");
    let mut checked = 0;
    for entry in std::fs::read_dir(root.join("experiments")).unwrap() {
        let file = entry.unwrap().path();
        if file.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let exp = Experiment::read(&file).unwrap();
        for budget in exp.budgets.keys() {
            let committed = results
                .join(&exp.name)
                .join(budget)
                .join("report/report.md");
            let Ok(committed) = std::fs::read_to_string(&committed) else {
                continue;
            };
            let out = scratch.join(&exp.name).join(budget);
            let (ok, _, err) = ncap(&[
                "experiment",
                "report",
                file.to_str().unwrap(),
                "--budget",
                budget,
                "--results",
                results.join(&exp.name).to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(ok, "{err}");
            let fresh = std::fs::read_to_string(out.join("report.md")).unwrap();
            assert_eq!(
                table_rows(&fresh),
                table_rows(&committed),
                "{} {budget}: the committed report is stale; rerun `ncap experiment report`",
                exp.name
            );
            checked += 1;
        }
    }
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let experiments_doc = std::fs::read_to_string(root.join("docs/experiments.md")).unwrap();
    for budget in ["quick", "plateau", "paper"] {
        let committed = results.join(format!("claims-{budget}.md"));
        let Ok(committed) = std::fs::read_to_string(&committed) else {
            continue;
        };
        let out = scratch.join(format!("claims-{budget}.md"));
        let (ok, _, err) = ncap(&[
            "experiment",
            "claims",
            "--budget",
            budget,
            "--claims",
            root.join("experiments/claims/paper.json").to_str().unwrap(),
            "--experiments",
            root.join("experiments").to_str().unwrap(),
            "--results-root",
            results.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let fresh = table_rows(&std::fs::read_to_string(&out).unwrap());
        assert_eq!(
            fresh,
            table_rows(&committed),
            "claims-{budget}.md is stale; rerun `ncap experiment claims --budget {budget}`"
        );
        // The README shows the quick and plateau budgets' verdicts,
        // docs/experiments.md the paper budget's (still partial).
        let (doc, text) = match budget {
            "quick" | "plateau" => ("README.md", &readme),
            _ => ("docs/experiments.md", &experiments_doc),
        };
        for row in fresh.iter().filter(|r| r.starts_with("| C")) {
            assert!(
                text.contains(row.as_str()),
                "{doc} lacks the {budget} claims row {row}"
            );
        }
        checked += 1;
    }
    assert!(checked > 0, "no committed report or claims found");
}

#[test]
fn cells_can_be_selected_and_unknown_ones_are_named() {
    let (_root, file, results) = tiny_grid("cells");
    let (f, r) = (file.to_str().unwrap(), results.to_str().unwrap());
    let (ok, _, err) = ncap(&["experiment", "run", f, "--results", r, "--cells", "nope"]);
    assert!(!ok);
    assert!(
        err.contains("no cell \"nope\"") && err.contains("es-ncap, ppo-mlp"),
        "{err}"
    );
    let (ok, out, err) = ncap(&[
        "experiment",
        "run",
        f,
        "--results",
        r,
        "--cells",
        "es-ncap",
        "--seeds",
        "1..2",
        "--quiet",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("1 runs in this shard"), "{out}");
    assert!(results.join("quick/es-ncap/seed-1/final.json").exists());
    assert!(!results.join("quick/ppo-mlp").exists());
}

/// A cell whose runs are another grid's: its runner leaves them to that
/// grid, its report reads them from beside it, and a configuration that
/// differs in anything is refused by `run` and `report` alike.
#[test]
fn a_shared_cell_reads_the_other_grids_runs() {
    let (root, file, _) = tiny_grid("shared");
    let results = root.join("results");
    let shared_text = TINY
        .replace("\"name\": \"tiny\"", "\"name\": \"tiny-shared\"")
        .replace(
            "\"label\": \"PPO MLP\", \"algorithm\": \"ppo\",",
            "\"label\": \"PPO MLP\", \"algorithm\": \"ppo\", \"runs_of\": \"tiny\",",
        );
    assert!(shared_text.contains("runs_of"));
    let shared = root.join("tiny-shared.json");
    std::fs::write(&shared, &shared_text).unwrap();
    let (f, s) = (file.to_str().unwrap(), shared.to_str().unwrap());
    let (r_tiny, r_shared) = (results.join("tiny"), results.join("tiny-shared"));
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        f,
        "--results",
        r_tiny.to_str().unwrap(),
        "--cells",
        "ppo-mlp",
        "--seeds",
        "0..1",
        "--quiet",
    ]);
    assert!(ok, "{err}");

    // The shared grid trains only its own cell, and refuses to be asked
    // for the other's.
    let rs = r_shared.to_str().unwrap();
    let (ok, out, err) = ncap(&[
        "experiment",
        "run",
        s,
        "--results",
        rs,
        "--seeds",
        "0..1",
        "--quiet",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("1 runs in this shard"), "{out}");
    assert!(!r_shared.join("quick/ppo-mlp").exists());
    let (ok, _, err) = ncap(&[
        "experiment",
        "run",
        s,
        "--results",
        rs,
        "--cells",
        "ppo-mlp",
    ]);
    assert!(!ok && err.contains("its runs are grid tiny's"), "{err}");

    // Its report reads the other grid's run: both cells have seed 0.
    let (ok, out, err) = ncap(&[
        "experiment",
        "report",
        s,
        "--results",
        rs,
        "--seeds",
        "0..1",
    ]);
    assert!(ok, "{err}");
    assert_eq!(out.matches("1/1 seeds done").count(), 2, "{out}");

    // One field different (the PPO budget's steps, in the sharing grid
    // only) and both commands refuse, naming the seed and the other grid.
    std::fs::write(
        &shared,
        shared_text.replace("\"env_steps\": 2048", "\"env_steps\": 4096"),
    )
    .unwrap();
    for cmd in ["run", "report"] {
        let (ok, _, err) = ncap(&["experiment", cmd, s, "--results", rs]);
        assert!(
            !ok && err.contains("seed 0 its configuration differs from tiny's"),
            "{cmd}: {err}"
        );
    }
    // A grid file that names no such grid beside it is refused too.
    std::fs::remove_file(&file).unwrap();
    std::fs::write(&shared, &shared_text).unwrap();
    let (ok, _, err) = ncap(&["experiment", "report", s, "--results", rs]);
    assert!(!ok && err.contains("tiny.json"), "{err}");
}

/// A budget whose runs are another budget's trains into that budget's
/// directory, so the runs exist once and both budgets' runners and reports
/// see them; a budget configured otherwise is refused when the grid is read.
#[test]
fn a_shared_budget_trains_and_reads_the_other_budgets_runs() {
    let (_root, file, results) = tiny_grid("shared-budget");
    let quick = r#""quick": { "note": "a few generations and updates","#;
    assert!(TINY.contains(quick));
    let alias = TINY.replacen(
        r#""budgets": {"#,
        r#""budgets": {
    "again": { "note": "the quick numbers", "runs_of": "quick",
               "es": { "population": 4, "generations": 3, "env_steps": null, "episode_steps": 150, "eval_episodes": 1 },
               "ppo": { "env_steps": 2048, "segment": 256, "batch_iterations": 3, "episode_steps": 150,
                        "epoch_steps": 300, "test_episodes": 1, "critic_hidden": [8] } },"#,
        1,
    );
    std::fs::write(&file, &alias).unwrap();
    let (f, r) = (file.to_str().unwrap(), results.to_str().unwrap());
    let args = |budget: &'static str, cmd: &'static str| {
        vec![
            "experiment",
            cmd,
            f,
            "--results",
            r,
            "--budget",
            budget,
            "--cells",
            "es-ncap",
            "--seeds",
            "0..1",
            "--quiet",
        ]
    };
    let (ok, out, err) = ncap(&args("again", "run"));
    assert!(ok, "{err}");
    assert!(out.contains(&format!("results in {r}/quick")), "{out}");
    assert!(results.join("quick/es-ncap/seed-0/final.json").is_file());
    assert!(!results.join("again").exists());
    // The quick budget's runner finds the run done.
    let (ok, out, err) = ncap(&args("quick", "run"));
    assert!(
        ok && out.contains("1 were done, 0 trained now"),
        "{out}{err}"
    );
    let report = |budget| {
        let mut a = args(budget, "report");
        a.retain(|a| !matches!(*a, "--cells" | "es-ncap" | "--quiet"));
        a
    };
    let (ok, out, err) = ncap(&report("again"));
    assert!(ok, "{err}");
    assert!(
        out.contains("ES NCAP") && out.contains("1/1 seeds done"),
        "{out}"
    );
    // One step count different and the grid is refused, naming the cell.
    std::fs::write(
        &file,
        alias.replacen(r#""env_steps": 2048"#, r#""env_steps": 4096"#, 1),
    )
    .unwrap();
    let (ok, _, err) = ncap(&report("quick"));
    assert!(
        !ok && err.contains("budget again (runs_of quick)") && err.contains("cell ppo-mlp seed 0"),
        "{err}"
    );
}

/// Committed results are finished runs only: every run directory under
/// `results/experiments/<name>/<budget>/<cell>/seed-*` has its `final.json`.
/// A directory without one is a run that was still training when it was
/// committed: its report row would read "still running" in a clean clone
/// and its checkpoint would be stale for anyone resuming it. (In a working
/// tree with grids running this test skips the directories git does not
/// track.)
#[test]
fn committed_run_directories_are_finished_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let tracked = std::process::Command::new("git")
        .args(["ls-files", "results/experiments"])
        .current_dir(&root)
        .output();
    let Some(out) = tracked.ok().filter(|o| o.status.success()) else {
        return; // not a git checkout (e.g. a source tarball): nothing to check
    };
    let mut dirs: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|f| {
            let (dir, _) = f.rsplit_once('/')?;
            dir.rsplit('/')
                .next()?
                .starts_with("seed-")
                .then(|| dir.to_owned())
        })
        .collect();
    dirs.sort();
    dirs.dedup();
    let unfinished: Vec<&String> = dirs
        .iter()
        .filter(|d| !root.join(d).join("final.json").is_file())
        .collect();
    assert!(
        unfinished.is_empty(),
        "committed run directories without final.json (still training when committed; `git rm -r --cached` them): {unfinished:?}"
    );
}

/// `claims` refuses a results root that does not exist (it used to report
/// every claim "not measured" and exit 0) and two grid files of one name
/// (one of them was silently dropped).
#[test]
fn claims_refuse_what_they_cannot_read() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let claims_file = root.join("experiments/claims/paper.json");
    let scratch = Scratch::dir("claims-bad");
    let (ok, _, err) = ncap(&[
        "experiment",
        "claims",
        "--claims",
        claims_file.to_str().unwrap(),
        "--experiments",
        root.join("experiments").to_str().unwrap(),
        "--results-root",
        "/nonexistent/results",
        "--out",
        scratch.join("c.md").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("not a directory"), "{err}");
    assert!(!scratch.join("c.md").exists());
    let grids = scratch.join("grids");
    std::fs::create_dir_all(&grids).unwrap();
    std::fs::write(grids.join("a.json"), TINY).unwrap();
    std::fs::write(grids.join("b.json"), TINY).unwrap();
    let (ok, _, err) = ncap(&[
        "experiment",
        "claims",
        "--claims",
        claims_file.to_str().unwrap(),
        "--experiments",
        grids.to_str().unwrap(),
        "--results-root",
        scratch.to_str().unwrap(),
        "--out",
        scratch.join("c.md").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("also named"), "{err}");
}
