//! ES over MPI (`--features mpi`, Open MPI's `mpirun`): the same weights to
//! the bit as one process for K = 1, 2 and 3 ranks, resume across a change
//! of K, and a rank that dies failing the job with its name while the last
//! checkpoint stays resumable.
#![cfg(feature = "mpi")]

mod common;
use common::Scratch;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const NCAP: &str = env!("CARGO_BIN_EXE_ncap");

/// A small ES run: population 10 does not divide by 3 or 4.
const SMALL: &[&str] = &[
    "--population",
    "10",
    "--generations",
    "4",
    "--episode-steps",
    "120",
    "--eval-episodes",
    "3",
    "--policy",
    "mlp",
    "--hidden",
    "8,8",
    "--quiet",
];

/// Long enough per generation to be killed in the middle.
const LONGER: &[&str] = &[
    "--population",
    "14",
    "--generations",
    "12",
    "--episode-steps",
    "400",
    "--eval-episodes",
    "3",
    "--quiet",
];

fn mpirun(ranks: usize) -> Command {
    let mut c = Command::new("mpirun");
    // A process group of its own, so the test can kill the whole job (mpirun
    // and its ranks) as a batch scheduler would.
    c.process_group(0)
        .args(["--oversubscribe", "-np", &ranks.to_string(), NCAP])
        // Open MPI refuses root unless told; CI containers run as root.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    c
}

fn check(o: Output, what: &str) -> Output {
    assert!(
        o.status.success(),
        "{what}: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// One process.
fn train_local(dir: &Path, args: &[&str], threads: usize) {
    let o = Command::new(NCAP)
        .args(["train", "es", "--threads", &threads.to_string(), "--out"])
        .arg(dir)
        .args(args)
        .output()
        .unwrap();
    check(o, "local ES");
}

/// K ranks.
fn train_mpi(dir: &Path, args: &[&str], ranks: usize) {
    let o = mpirun(ranks)
        .args(["train", "es", "--mpi", "--threads", "1", "--out"])
        .arg(dir)
        .args(args)
        .output()
        .unwrap();
    check(o, &format!("ES on {ranks} ranks"));
}

/// What the run computed: parameters, optimiser state, the metrics without
/// their clocks (wall and CPU time).
fn result(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("checkpoint.json")).unwrap();
    let mut c: Value = serde_json::from_str(&text).unwrap();
    let mut metrics = c["metrics"].take();
    for m in metrics.as_array_mut().unwrap() {
        let m = m.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("cpu_seconds");
    }
    serde_json::json!({
        "theta": c["theta"].take(),
        "adam": c["adam"].take(),
        "generation": c["generation"].take(),
        "metrics": metrics,
    })
}

fn generation(dir: &Path) -> u64 {
    std::fs::read_to_string(dir.join("checkpoint.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .and_then(|c| c["generation"].as_u64())
        .unwrap_or(0)
}

fn wait_for_generation(dir: &Path, at_least: u64, child: &mut Child) {
    let t = Instant::now();
    while generation(dir) < at_least {
        assert!(child.try_wait().unwrap().is_none(), "ended too early");
        assert!(t.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait_with_timeout(child: &mut Child, limit: Duration) -> std::process::ExitStatus {
    let t = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("mpirun still running after {limit:?}: it hangs");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Wait (at most 30 s) until none of `pids` runs.
fn wait_gone(pids: &[u32]) {
    let t = Instant::now();
    while pids
        .iter()
        .any(|p| Path::new(&format!("/proc/{p}")).exists())
    {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "a rank outlived its job: {pids:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn one_process_and_any_number_of_ranks_give_the_same_weights_to_the_bit() {
    let base = Scratch::path("equal-local");
    train_local(&base, SMALL, 1);
    let want = result(&base);
    let threads = Scratch::path("equal-threads");
    train_local(&threads, SMALL, 2);
    assert_eq!(result(&threads), want, "2 threads");
    for k in [1, 2, 3] {
        let dir = Scratch::path(&format!("equal-{k}"));
        train_mpi(&dir, SMALL, k);
        assert_eq!(result(&dir), want, "{k} ranks");
        // Rank 0 alone wrote the run directory: one weights file, no strays.
        assert!(dir.join("weights.json").is_file());
    }
}

#[test]
fn a_run_checkpointed_on_two_ranks_resumes_on_three_to_the_same_end() {
    let whole = Scratch::path("resume-whole");
    train_local(&whole, LONGER, 2);
    let dir = Scratch::path("resume-k");
    let mut job = mpirun(2)
        .args(["train", "es", "--mpi", "--threads", "1", "--out"])
        .arg(&dir)
        .args(LONGER)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_generation(&dir, 3, &mut job);
    // Kill the whole job mid-run, as a scheduler would.
    let ranks: Vec<u32> = (0..2).filter_map(|r| rank_pid(job.id(), r)).collect();
    // SAFETY: kill(2) on the process group we created; no memory involved.
    assert_eq!(unsafe { libc::kill(-(job.id() as i32), libc::SIGKILL) }, 0);
    job.wait().unwrap();
    wait_gone(&ranks);
    let done = generation(&dir);
    assert!((3..12).contains(&done), "killed at generation {done}");
    let o = mpirun(3)
        .args(["train", "es", "--mpi", "--threads", "1", "--resume"])
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    check(o, "resume on 3 ranks");
    assert_eq!(result(&dir), result(&whole));
}

/// The PID of rank `rank` among `mpirun`'s children (Open MPI sets
/// OMPI_COMM_WORLD_RANK in each rank's environment).
fn rank_pid(mpirun_pid: u32, rank: usize) -> Option<u32> {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    for entry in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // Field 4 (after the parenthesised name) is the parent PID.
        let parent = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if parent != Some(mpirun_pid) {
            continue;
        }
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        if env.split(|&b| b == 0).any(|v| v == want.as_bytes()) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn a_rank_that_dies_fails_the_job_naming_it_and_the_checkpoint_resumes() {
    let whole = Scratch::path("death-whole");
    train_local(&whole, LONGER, 2);
    let dir = Scratch::path("death");
    let mut job = mpirun(2)
        .args(["train", "es", "--mpi", "--threads", "1", "--out"])
        .arg(&dir)
        .args(LONGER)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_generation(&dir, 2, &mut job);
    let victim = rank_pid(job.id(), 1).expect("rank 1 among mpirun's children");
    let survivor = rank_pid(job.id(), 0).expect("rank 0 among mpirun's children");
    // SAFETY: kill(2) on a PID we just found as our child's child; no memory
    // is involved.
    let r = unsafe { libc::kill(victim as i32, libc::SIGKILL) };
    assert_eq!(r, 0);
    let status = wait_with_timeout(&mut job, Duration::from_secs(60));
    assert!(!status.success(), "the job must fail when a rank dies");
    let out = job.wait_with_output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("rank 1"),
        "the message names the rank: {text}"
    );
    // And the other rank does not linger.
    wait_gone(&[survivor]);
    // The last checkpoint is intact and resumes (here on one process).
    let o = Command::new(NCAP)
        .args(["train", "es", "--threads", "2", "--resume"])
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    check(o, "resume after a rank died");
    assert_eq!(result(&dir), result(&whole));
}

const GRID: &str = r#"{
  "name": "mpi-grid", "title": "a tiny grid over ranks", "seeds": 2, "joints": 5,
  "transfer": [4, 6], "final_episodes": 2,
  "budgets": {
    "quick": { "note": "a few generations",
               "es": { "population": 4, "generations": 2, "env_steps": null, "episode_steps": 100, "eval_episodes": 1 } }
  },
  "cells": [
    { "name": "ncap", "label": "NCAP", "algorithm": "es" },
    { "name": "mlp", "label": "MLP", "algorithm": "es",
      "config": { "policy": { "kind": "mlp", "hidden": [4], "activation": "tanh" } } }
  ]
}"#;

#[test]
fn experiment_cells_are_shared_out_over_ranks_with_the_same_results() {
    let root = Scratch::dir("grid");
    let file = root.join("grid.json");
    std::fs::write(&file, GRID).unwrap();
    let (one, many) = (root.join("one"), root.join("many"));
    let args = |results: &Path| -> Vec<String> {
        vec![
            "experiment".into(),
            "run".into(),
            file.display().to_string(),
            "--results".into(),
            results.display().to_string(),
            "--jobs".into(),
            "1".into(),
            "--threads".into(),
            "1".into(),
            "--quiet".into(),
        ]
    };
    check(
        Command::new(NCAP).args(args(&one)).output().unwrap(),
        "grid in one process",
    );
    let o = mpirun(3).args(args(&many)).arg("--mpi").output().unwrap();
    let o = check(o, "grid on 3 ranks");
    // Every rank reports its share; together they trained all 4 runs once.
    let text = String::from_utf8_lossy(&o.stdout);
    let trained: usize = text
        .lines()
        .filter_map(|l| l.split(" were done, ").nth(1))
        .filter_map(|r| r.split(" trained").next()?.parse::<usize>().ok())
        .sum();
    assert_eq!(trained, 4, "{text}");
    for cell in ["ncap", "mlp"] {
        for seed in 0..2 {
            let run = |r: &Path| r.join("quick").join(cell).join(format!("seed-{seed}"));
            // A finished cell keeps its weights, not its checkpoint.
            let params = |dir: PathBuf| -> Value {
                let text = std::fs::read_to_string(dir.join("weights.json")).unwrap();
                serde_json::from_str::<Value>(&text).unwrap()["params"].take()
            };
            assert_eq!(params(run(&many)), params(run(&one)), "{cell} seed {seed}");
        }
    }
}

/// Ranks started with different settings, or one resuming beside one
/// starting afresh, fail the job at once (no hang, no raw MPI error) with
/// the first differing field named; the run directory is not trained.
#[test]
fn ranks_that_disagree_fail_the_job_naming_what_differs() {
    let job = |first: &[&str], second: &[&str]| -> (bool, String) {
        let mut c = Command::new("mpirun");
        c.process_group(0)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .args(["--oversubscribe", "-np", "1", NCAP])
            .args(first)
            .args([":", "-np", "1", NCAP])
            .args(second)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = c.spawn().unwrap();
        let status = wait_with_timeout(&mut child, Duration::from_secs(120));
        let mut err = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        (status.success(), err)
    };
    let dir = Scratch::path("disagree");
    let d = dir.to_str().unwrap();
    let base = ["train", "es", "--mpi", "--threads", "1", "--out", d];
    // SMALL with `extra`'s flag set to its value (replaced, or added).
    let with = |extra: &[&'static str]| -> Vec<&str> {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(SMALL);
        if let [flag, value] = extra {
            match v.iter().position(|a| a == flag) {
                Some(i) => v[i + 1] = value,
                None => v.extend_from_slice(extra),
            }
        }
        v
    };
    for (field, other) in [
        ("generations", vec!["--generations", "5"]),
        ("seed", vec!["--seed", "7"]),
        ("sigma", vec!["--sigma", "0.05"]),
        ("population", vec!["--population", "12"]),
    ] {
        let _ = std::fs::remove_dir_all(&dir);
        let (ok, err) = job(&with(&[]), &with(&other));
        assert!(!ok, "{field}: the job succeeded");
        assert!(
            err.contains(field) && err.contains("rank 0's run"),
            "{field}: {err}"
        );
        assert!(
            !dir.join("weights.json").exists(),
            "{field}: trained anyway"
        );
    }
    // A fresh run on rank 0, a resume on rank 1.
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, err) = job(
        &with(&[]),
        &["train", "es", "--mpi", "--threads", "1", "--resume", d],
    );
    assert!(
        !ok && err.contains("resume") && err.contains("fresh"),
        "{err}"
    );
}
