//! ES training: determinism across thread counts, exact resume after
//! `kill -9`, and configuration validation before anything runs.

mod common;
use common::Scratch;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use host_sim::train::{self, EsConfig, RunOptions};
use host_sim::weights_file::WeightsFile;

/// A small but real configuration: NCAP, 8 candidates, short episodes.
fn small() -> EsConfig {
    EsConfig {
        population: 8,
        generations: Some(6),
        env_steps: None,
        episode_steps: 120,
        eval_episodes: 2,
        seed: 11,
        ..EsConfig::default()
    }
}

const SMALL_FLAGS: &[&str] = &[
    "train",
    "es",
    "--population",
    "8",
    "--generations",
    "6",
    "--episode-steps",
    "120",
    "--eval-episodes",
    "2",
    "--seed",
    "11",
];

fn quiet(threads: usize) -> RunOptions {
    RunOptions {
        threads,
        progress: false,
        ranks: host_sim::ranks::Ranks::LOCAL,
        curve: Some(host_sim::plot::learning_curve),
        sole_run: false,
    }
}

fn weights(dir: &Path) -> WeightsFile {
    WeightsFile::read(&dir.join("weights.json")).unwrap()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn result_is_bit_identical_for_any_thread_count() {
    let mut thetas = Vec::new();
    for threads in [1, 2, 3] {
        let dir = Scratch::path(&format!("threads{threads}"));
        let s = train::train(
            small().validated().unwrap(),
            &dir,
            "test".into(),
            &quiet(threads),
        )
        .unwrap();
        assert_eq!(s.generations, 6);
        thetas.push((
            bits(&s.theta),
            std::fs::read_to_string(dir.join("metrics.csv")).unwrap(),
        ));
    }
    assert_eq!(thetas[0].0, thetas[1].0);
    assert_eq!(thetas[0].0, thetas[2].0);
    // Metrics agree too, apart from the wall-clock column.
    let strip = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(i, _)| *i != 2)
                    .map(|(_, c)| c)
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(strip(&thetas[0].1), strip(&thetas[1].1));
}

#[test]
fn training_moves_the_weights_and_writes_every_output() {
    let dir = Scratch::path("outputs");
    let s = train::train(
        small().validated().unwrap(),
        &dir,
        "ncap train es (test)".into(),
        &quiet(2),
    )
    .unwrap();
    assert_ne!(s.theta, vec![1.0, 1.0, 1.0, -1.0], "ES changed nothing");
    for f in [
        "weights.json",
        "metrics.csv",
        "checkpoint.json",
        "learning_curve.png",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let w = weights(&dir);
    assert_eq!(w.joints, 5);
    assert_eq!(w.params, s.theta);
    assert_eq!(w.provenance.seed, Some(11));
    assert_eq!(w.provenance.command, "ncap train es (test)");
    assert_eq!(w.provenance.config["population"], 8);
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("generation,env_steps,wall_seconds,cpu_seconds,eval_return,population_mean,population_min,population_max"));
    // A second fresh run into the same directory is refused.
    assert!(matches!(
        train::train(
            small().validated().unwrap(),
            &dir,
            "again".into(),
            &quiet(1)
        ),
        Err(train::TrainError::Exists(_))
    ));
}

#[test]
fn mlp_trains_too() {
    let dir = Scratch::path("mlp");
    let config = EsConfig {
        policy: train::PolicyConfig::mlp(&[8, 8], host_sim::policy::Activation::Tanh),
        generations: Some(2),
        ..small()
    };
    let s = train::train(config.validated().unwrap(), &dir, "test".into(), &quiet(2)).unwrap();
    assert_eq!(s.theta.len(), 23 * 8 + 8 + 8 * 8 + 8 + 8 * 5 + 5);
    assert!(weights(&dir).policy().is_ok());
}

fn checkpoint_generation(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("checkpoint.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["generation"].as_u64())
        .unwrap_or(0) as usize
}

/// Start `ncap` and SIGKILL it once the checkpoint reaches `generation`
/// (or a little after, at an arbitrary moment inside the next generation).
fn run_and_kill(args: &[&str], dir: &Path, generation: usize, extra_delay: Duration) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while checkpoint_generation(dir) < generation && Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(extra_delay);
    let _ = child.kill(); // SIGKILL on Unix: no chance to clean up
    let _ = child.wait();
}

#[test]
fn resume_after_kill_9_gives_exactly_the_uninterrupted_weights() {
    let reference = Scratch::path("reference");
    train::train(
        small().validated().unwrap(),
        &reference,
        "test".into(),
        &quiet(2),
    )
    .unwrap();
    let want = weights(&reference);

    let dir = Scratch::path("killed");
    let d = dir.to_str().unwrap();
    let mut fresh: Vec<&str> = SMALL_FLAGS.to_vec();
    fresh.extend(["--out", d, "--quiet"]);
    run_and_kill(&fresh, &dir, 1, Duration::from_millis(37));
    let after_first = checkpoint_generation(&dir);
    assert!(
        after_first < 6,
        "the run finished before it could be killed"
    );
    // Kill the resumed run too, mid-generation, then let it finish.
    run_and_kill(
        &["train", "es", "--resume", d, "--quiet", "--threads", "1"],
        &dir,
        after_first + 1,
        Duration::from_millis(53),
    );
    let status = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["train", "es", "--resume", d, "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
    let got = weights(&dir);
    assert_eq!(bits(&got.params), bits(&want.params));
    assert_eq!(bits(&got.effective), bits(&want.effective));
    assert_eq!(checkpoint_generation(&dir), 6);
    // Every other output equals the uninterrupted run's: the metrics to the
    // byte but for the clocks, and the recorded configuration.
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert_eq!(
        common::without_clocks(&csv),
        common::without_clocks(&std::fs::read_to_string(reference.join("metrics.csv")).unwrap())
    );
    // `ncap train` is one run per process, so each killed session counted
    // its CPU time up to its last checkpoint, and the resumed one went on
    // from there: known on every row, never falling.
    let cpu = column(&csv, "cpu_seconds");
    assert!(cpu.iter().all(|c| c.is_finite()), "{cpu:?}");
    assert!(cpu.windows(2).all(|w| w[0] <= w[1]), "{cpu:?}");
    assert!(cpu[cpu.len() - 1] > 0.0, "{cpu:?}");
    assert_eq!(got.provenance.config, want.provenance.config);
    assert_eq!(got.provenance.seed, want.provenance.seed);
    // The kills left no temporary file behind (atomic writes use hidden
    // temporaries beside their target), and no lock.
    let hidden: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "left behind: {hidden:?}");
}

/// One column of a metrics CSV, as numbers.
fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn bad_configurations_are_refused_before_anything_runs() {
    let dir = Scratch::path("badconfig");
    let d = dir.to_str().unwrap();
    for (flags, needle) in [
        (vec!["--population", "7"], "population"),
        (vec!["--sigma", "0"], "sigma"),
        (vec!["--lr=-0.1"], "lr"),
        (vec!["--l2", "nan"], "l2"),
        (vec!["--joints", "0"], "joints"),
        (vec!["--generations", "0"], "generations"),
        (vec!["--env-steps", "100"], "env-steps"),
        (vec!["--policy", "mlp", "--hidden", "64,x"], "--hidden"),
        (vec!["--policy", "ncap", "--hidden", "8"], "--hidden"),
    ] {
        let mut args = vec!["train", "es", "--out", d];
        args.extend(flags.iter());
        let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{flags:?} was accepted");
        assert!(err.contains(needle), "{flags:?}: {err}");
        assert!(
            !dir.join("checkpoint.json").exists(),
            "{flags:?} started a run"
        );
    }
    // A config file with an unknown field is refused, naming the file.
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("es.json");
    std::fs::write(&cfg, r#"{"population": 8, "sigmaa": 0.1}"#).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["train", "es", "--out", d, "--config", cfg.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("es.json"));
    // --resume refuses configuration flags (the checkpoint holds the config).
    let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["train", "es", "--resume", d, "--sigma", "0.1"])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--resume"));
}

/// A finished small run of `generations` generations in a fresh scratch
/// directory.
fn finished_run(name: &str, generations: usize) -> Scratch {
    let dir = Scratch::path(name);
    let config = EsConfig {
        generations: Some(generations),
        ..small()
    };
    train::train(config.validated().unwrap(), &dir, "t".into(), &quiet(1)).unwrap();
    dir
}

/// The files of a directory with their contents.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap_or_default(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_fresh_run_refuses_a_directory_holding_anything() {
    let dir = Scratch::dir("not-empty");
    std::fs::write(dir.join("notes.txt"), b"my notes").unwrap();
    let before = snapshot(&dir);
    let e = train::train(small().validated().unwrap(), &dir, "t".into(), &quiet(1)).unwrap_err();
    assert!(matches!(e, train::TrainError::NotEmpty { .. }), "{e}");
    assert!(e.to_string().contains("notes.txt"), "{e}");
    assert_eq!(snapshot(&dir), before, "nothing written, nothing removed");
    // --out naming a regular file says so, not only "File exists".
    let file = dir.join("notes.txt");
    let e = train::train(small().validated().unwrap(), &file, "t".into(), &quiet(1)).unwrap_err();
    assert!(e.to_string().contains("is not a directory"), "{e}");
    assert_eq!(std::fs::read(&file).unwrap(), b"my notes");
}

#[test]
fn a_run_directory_held_by_another_process_is_refused_naming_it() {
    // A run, then a lock as a live process of this host (pid 1) holds it:
    // both a resume and a fresh run fail at once and change nothing.
    let dir = finished_run("locked", 2);
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    std::fs::write(dir.join(".lock"), format!("{} 1\n", host.trim())).unwrap();
    let before = snapshot(&dir);
    let t = Instant::now();
    for e in [
        train::resume(&dir, &quiet(1)).unwrap_err(),
        train::train(small().validated().unwrap(), &dir, "t".into(), &quiet(1)).unwrap_err(),
    ] {
        assert!(matches!(e, train::TrainError::Locked { .. }), "{e}");
        assert!(e.to_string().contains("process 1 on host"), "{e}");
    }
    assert!(t.elapsed() < Duration::from_secs(5), "fails at once");
    assert_eq!(snapshot(&dir), before);
    // A stale lock (no such process) is taken over: the resume goes on.
    std::fs::write(dir.join(".lock"), format!("{} 4294967294\n", host.trim())).unwrap();
    let r = train::resume(&dir, &quiet(1));
    assert!(!matches!(r, Err(train::TrainError::Locked { .. })), "{r:?}");
    assert!(
        !dir.join(".lock").exists(),
        "the resumed run released its lock"
    );
}

#[test]
fn a_corrupt_or_edited_checkpoint_is_refused_and_nothing_changes() {
    let dir = finished_run("corrupt", 2);
    let path = dir.join("checkpoint.json");
    let good = std::fs::read_to_string(&path).unwrap();
    assert!(good.contains("\"checksum\":\"crc32:"), "checksum recorded");
    // An edit that keeps the JSON valid (one digit of the parameters), a
    // truncation, and the generation moved by hand.
    let digit = good.find("\"theta\":[").unwrap() + 12;
    let mut edited = good.clone().into_bytes();
    edited[digit] = if edited[digit] == b'7' { b'3' } else { b'7' };
    let cases = [
        String::from_utf8(edited).unwrap(),
        good[..good.len() / 2].to_owned(),
        good.replacen("\"generation\":2", "\"generation\":1", 1),
    ];
    for (i, bad) in cases.iter().enumerate() {
        assert_ne!(bad, &good, "case {i} changes the file");
        std::fs::write(&path, bad).unwrap();
        let before = snapshot(&dir);
        let e = train::resume(&dir, &quiet(1)).unwrap_err();
        assert!(
            e.to_string().contains("corrupt") || e.to_string().contains("malformed"),
            "case {i}: {e}"
        );
        assert_eq!(snapshot(&dir), before, "case {i}: nothing changed");
    }
}

#[test]
fn a_checkpoint_that_disagrees_with_itself_is_refused() {
    // Without a checksum (as older checkpoints were written), content that
    // does not add up is still caught by the consistency checks.
    let dir = finished_run("inconsistent", 3);
    let path = dir.join("checkpoint.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("checksum");
    let edits: [(&str, serde_json::Value); 3] = [
        ("generation", 2.into()),
        ("generation", 99.into()),
        ("theta", serde_json::json!([1.0, 1.0, 1.0])),
    ];
    for (field, value) in edits {
        let mut bad = v.clone();
        bad[field] = value.clone();
        std::fs::write(&path, bad.to_string()).unwrap();
        let e = train::resume(&dir, &quiet(1)).unwrap_err().to_string();
        assert!(
            e.contains("inconsistent") || e.contains("do not fit"),
            "{field} = {value}: {e}"
        );
    }
    // Unedited and without its checksum, it is accepted (finished: 3 of 3).
    std::fs::write(&path, v.to_string()).unwrap();
    train::resume(&dir, &quiet(1)).unwrap();
}

/// Weights provenance names the code: built in a git checkout, the binary
/// records that checkout's revision (the build script once asked a path
/// compiled into it, a since-deleted clone sharing the target directory,
/// and runs recorded no revision at all).
#[test]
fn the_build_records_this_checkouts_git_revision() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let head = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(root)
        .output();
    let Some(head) = head
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    else {
        eprintln!("not a git checkout: nothing to compare");
        return;
    };
    let recorded = train::run::git_revision().expect("a git checkout's build records its revision");
    assert!(
        recorded.starts_with(&head),
        "recorded {recorded}, HEAD {head}"
    );
}
