//! PPO and DDPG end to end: the same weights to the bit for any thread
//! count, exact resume after `kill -9`, every output written, trained
//! policies that `ncap eval` runs exactly as they were trained, and
//! configurations refused before anything runs.

mod common;
use common::Scratch;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use host_sim::policy::Activation;
use host_sim::train::rl::{ddpg, ppo, DdpgConfig, MlpActorInput, PpoConfig, TestProtocol};
use host_sim::train::{PolicyConfig, RunOptions};
use host_sim::weights_file::WeightsFile;

fn quiet(threads: usize) -> RunOptions {
    RunOptions {
        threads,
        progress: false,
        ranks: host_sim::ranks::Ranks::LOCAL,
        curve: Some(host_sim::plot::learning_curve),
        sole_run: false,
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn weights(dir: &Path) -> WeightsFile {
    WeightsFile::read(&dir.join("weights.json")).unwrap()
}

/// metrics.csv without the clock columns (wall and CPU time).
fn metrics(dir: &Path) -> Vec<String> {
    common::without_clocks(&std::fs::read_to_string(dir.join("metrics.csv")).unwrap())
}

/// A small but real PPO run: 512-step segments over 200-step episodes, so
/// segments end mid-episode. Tested on the fixed episodes, so the logged
/// test is what `ncap eval` of the weights gives.
fn small_ppo(policy: PolicyConfig) -> PpoConfig {
    PpoConfig {
        test_protocol: TestProtocol::Fixed,
        env_steps: 2048.0,
        segment: 512,
        batch_iterations: 8,
        episode_steps: 200,
        epoch_steps: 300,
        test_episodes: 2,
        critic_hidden: vec![16, 16],
        seed: 3,
        policy,
        ..PpoConfig::default()
    }
}

const SMALL_PPO_FLAGS: &[&str] = &[
    "train",
    "ppo",
    "--env-steps",
    "6144",
    "--segment",
    "512",
    "--batch-iterations",
    "8",
    "--episode-steps",
    "200",
    "--epoch-steps",
    "300",
    "--test-episodes",
    "2",
    "--critic-hidden",
    "16,16",
    "--seed",
    "3",
];

fn small_ddpg(policy: PolicyConfig) -> DdpgConfig {
    DdpgConfig {
        test_protocol: TestProtocol::Fixed,
        env_steps: 1500.0,
        replay_size: 1000,
        batch_size: 32,
        batch_iterations: 4,
        steps_before_batches: 300,
        steps_between_batches: 50,
        random_steps: 400,
        critic_hidden: vec![32, 32],
        episode_steps: 200,
        epoch_steps: 250,
        test_episodes: 2,
        seed: 5,
        policy,
        ..DdpgConfig::default()
    }
}

const SMALL_DDPG_FLAGS: &[&str] = &[
    "train",
    "ddpg",
    "--env-steps",
    "2500",
    "--replay-size",
    "1000",
    "--batch-size",
    "32",
    "--batch-iterations",
    "4",
    "--steps-before-batches",
    "300",
    "--steps-between-batches",
    "50",
    "--random-steps",
    "400",
    "--critic-hidden",
    "32,32",
    "--episode-steps",
    "200",
    "--epoch-steps",
    "250",
    "--test-episodes",
    "2",
    "--seed",
    "5",
];

/// The last logged test return, and `ncap eval` of the run's weights on
/// the same evaluation episodes (2 episodes of 200 steps from the fixed
/// evaluation seed).
fn logged_and_evaluated(dir: &Path, rows: &[String]) -> (f64, serde_json::Value) {
    let last_logged: f64 = rows
        .last()
        .and_then(|r| r.split(',').nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args([
            "eval",
            "--weights",
            dir.join("weights.json").to_str().unwrap(),
            "--episodes",
            "2",
            "--steps",
            "200",
            "--seed",
            "4611686018427387904",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (last_logged, serde_json::from_slice(&out.stdout).unwrap())
}

fn mlp(hidden: &[usize], activation: Activation) -> PolicyConfig {
    PolicyConfig::mlp(hidden, activation)
}

#[test]
fn ppo_is_bit_identical_for_any_thread_count() {
    for policy in [PolicyConfig::default(), mlp(&[8, 8], Activation::Tanh)] {
        let mut runs = Vec::new();
        for threads in [1, 2, 3] {
            let dir = Scratch::path(&format!("ppo-threads{threads}"));
            let s = ppo::train(
                small_ppo(policy.clone()).validated().unwrap(),
                &dir,
                "test".into(),
                &quiet(threads),
            )
            .unwrap();
            assert_eq!(s.env_steps, 2048);
            runs.push((bits(&s.theta), metrics(&dir), weights(&dir)));
        }
        for r in &runs[1..] {
            assert_eq!(r.0, runs[0].0, "{policy:?}: weights differ");
            assert_eq!(r.1, runs[0].1, "{policy:?}: metrics differ");
            assert_eq!(
                r.2.policy, runs[0].2.policy,
                "{policy:?}: normaliser differs"
            );
        }
    }
}

#[test]
fn ddpg_is_bit_identical_for_any_thread_count() {
    for policy in [PolicyConfig::default(), mlp(&[16, 16], Activation::Relu)] {
        let mut runs = Vec::new();
        for threads in [1, 2] {
            let dir = Scratch::path(&format!("ddpg-threads{threads}"));
            let s = ddpg::train(
                small_ddpg(policy.clone()).validated().unwrap(),
                &dir,
                "test".into(),
                &quiet(threads),
            )
            .unwrap();
            assert_eq!(s.env_steps, 1500);
            runs.push((bits(&s.theta), metrics(&dir)));
        }
        assert_eq!(runs[0], runs[1], "{policy:?}");
    }
}

/// The test protocol draws the curve and nothing else: PPO (NCAP and an
/// MLP) and DDPG give the same weights to the bit under `tonic` and
/// `fixed`, while the logged test returns differ (sampled actions, other
/// episodes).
#[test]
fn weights_are_the_same_under_either_test_protocol() {
    let eval_column = |dir: &Path| -> Vec<String> {
        metrics(dir)
            .iter()
            .skip(1)
            .map(|r| r.split(',').nth(1).unwrap().to_owned())
            .collect()
    };
    for policy in [PolicyConfig::default(), mlp(&[8, 8], Activation::Tanh)] {
        let mut runs = Vec::new();
        for protocol in [TestProtocol::Tonic, TestProtocol::Fixed] {
            let dir = Scratch::path(&format!("ppo-protocol-{protocol}"));
            let config = PpoConfig {
                test_protocol: protocol,
                ..small_ppo(policy.clone())
            };
            let s = ppo::train(config.validated().unwrap(), &dir, "t".into(), &quiet(2)).unwrap();
            runs.push((bits(&s.theta), weights(&dir).policy, eval_column(&dir)));
        }
        assert_eq!(runs[0].0, runs[1].0, "{policy:?}: weights differ");
        assert_eq!(runs[0].1, runs[1].1, "{policy:?}: normaliser differs");
        assert!(
            runs[0].2.iter().zip(&runs[1].2).all(|(a, b)| a != b),
            "{policy:?}: the protocols logged the same test: {:?}",
            runs[0].2
        );
    }
    let mut runs = Vec::new();
    for protocol in [TestProtocol::Tonic, TestProtocol::Fixed] {
        let dir = Scratch::path(&format!("ddpg-protocol-{protocol}"));
        let config = DdpgConfig {
            test_protocol: protocol,
            ..small_ddpg(PolicyConfig::default())
        };
        let s = ddpg::train(config.validated().unwrap(), &dir, "t".into(), &quiet(1)).unwrap();
        runs.push((bits(&s.theta), eval_column(&dir)));
    }
    assert_eq!(runs[0].0, runs[1].0, "DDPG: weights differ");
    assert_ne!(
        runs[0].1, runs[1].1,
        "DDPG: the protocols logged the same test"
    );
}

#[test]
fn ppo_learns_writes_every_output_and_evaluates_as_trained() {
    for (name, policy, input) in [
        ("ncap", PolicyConfig::default(), MlpActorInput::Raw),
        ("mlp", mlp(&[8, 8], Activation::Tanh), MlpActorInput::Raw),
        (
            "mlp-normalised",
            mlp(&[8, 8], Activation::Tanh),
            MlpActorInput::Normalised,
        ),
    ] {
        let dir = Scratch::path(&format!("ppo-outputs-{name}"));
        let config = PpoConfig {
            mlp_actor_input: input,
            ..small_ppo(policy)
        };
        let s = ppo::train(
            config.clone().validated().unwrap(),
            &dir,
            "ncap train ppo (test)".into(),
            &quiet(2),
        )
        .unwrap();
        for f in [
            "weights.json",
            "metrics.csv",
            "checkpoint.json",
            "learning_curve.png",
        ] {
            assert!(dir.join(f).exists(), "{name}: {f} missing");
        }
        let w = weights(&dir);
        assert_eq!(w.params, s.theta[..w.params.len()].to_vec());
        assert_eq!(w.provenance.algorithm.as_deref(), Some("ppo"));
        assert_eq!(w.provenance.config["segment"], 512);
        let rows = metrics(&dir);
        // Header, step 0, a test every 300 steps up to 2048, the final actor's.
        assert_eq!(rows.len(), 3 + 2048 / 300, "{rows:?}");
        // The weights file runs the policy exactly as the trainer tested it
        // (the MLP's time feature included, and its normaliser if it reads
        // normalised observations).
        let (last_logged, report) = logged_and_evaluated(&dir, &rows);
        assert_eq!(
            report["mean_return"].as_f64().unwrap().to_bits(),
            last_logged.to_bits(),
            "{name}: ncap eval {report} vs logged {last_logged}"
        );
        if name != "ncap" {
            let host_sim::weights_file::PolicySpec::Mlp(host_sim::weights_file::MlpSpec {
                inputs,
                time_feature,
                normaliser,
                ..
            }) = &w.policy
            else {
                panic!("MLP expected")
            };
            assert_eq!(*inputs, 24);
            assert_eq!(time_feature.unwrap().horizon, 200);
            match input {
                // The reference's actor reads the raw observation.
                MlpActorInput::Raw => assert!(normaliser.is_none(), "{name}"),
                MlpActorInput::Normalised => {
                    assert!(normaliser.as_ref().unwrap().std.iter().any(|&s| s != 1.0))
                }
            }
        }
    }
}

#[test]
fn ddpg_writes_every_output_and_evaluates_as_trained() {
    let dir = Scratch::path("ddpg-outputs");
    let s = ddpg::train(
        small_ddpg(mlp(&[16, 16], Activation::Relu))
            .validated()
            .unwrap(),
        &dir,
        "t".into(),
        &quiet(2),
    )
    .unwrap();
    for f in [
        "weights.json",
        "metrics.csv",
        "checkpoint.json",
        "learning_curve.png",
        "actions.bin",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    // One f32 per joint per step in the action log.
    assert_eq!(
        std::fs::metadata(dir.join("actions.bin")).unwrap().len(),
        1500 * 5 * 4
    );
    assert_eq!(weights(&dir).params, s.theta);
    let rows = metrics(&dir);
    let (last_logged, report) = logged_and_evaluated(&dir, &rows);
    assert_eq!(
        report["mean_return"].as_f64().unwrap().to_bits(),
        last_logged.to_bits()
    );
}

fn checkpoint_field(dir: &Path, field: &str) -> u64 {
    std::fs::read_to_string(dir.join("checkpoint.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v[field].as_u64())
        .unwrap_or(0)
}

/// Start `ncap` and SIGKILL it once the checkpoint's `field` reaches `at`,
/// then after `extra_delay` (an arbitrary moment of the next stretch).
fn run_and_kill(args: &[&str], dir: &Path, field: &str, at: u64, extra_delay: Duration) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    while checkpoint_field(dir, field) < at && Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(extra_delay);
    let _ = child.kill(); // SIGKILL: no chance to clean up
    let _ = child.wait();
}

/// Kill a fresh run, kill its resumed run, resume again to the end: the
/// weights and metrics equal an uninterrupted run's.
fn kill_resume_finish(
    algorithm: &str,
    flags: &[&str],
    field: &str,
    total: u64,
    delays: [u64; 2],
) -> (Scratch, Scratch) {
    let reference = Scratch::path(&format!("{algorithm}-reference"));
    let r = reference.to_str().unwrap();
    let mut args: Vec<&str> = flags.to_vec();
    args.extend(["--out", r, "--quiet"]);
    let status = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(&args)
        .status()
        .unwrap();
    assert!(status.success());

    let dir = Scratch::path(&format!("{algorithm}-killed"));
    let d = dir.to_str().unwrap();
    let mut args: Vec<&str> = flags.to_vec();
    args.extend(["--out", d, "--quiet"]);
    run_and_kill(&args, &dir, field, 1, Duration::from_millis(delays[0]));
    let first = checkpoint_field(&dir, field);
    assert!(
        first < total,
        "{algorithm}: the run finished before it could be killed"
    );
    run_and_kill(
        &[
            "train",
            algorithm,
            "--resume",
            d,
            "--quiet",
            "--threads",
            "1",
        ],
        &dir,
        field,
        first + 1,
        Duration::from_millis(delays[1]),
    );
    let status = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["train", algorithm, "--resume", d, "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(checkpoint_field(&dir, field), total);
    let (got, want) = (weights(&dir), weights(&reference));
    assert_eq!(
        bits(&got.params),
        bits(&want.params),
        "{algorithm}: weights differ"
    );
    assert_eq!(got.policy, want.policy);
    assert_eq!(
        metrics(&dir),
        metrics(&reference),
        "{algorithm}: metrics differ"
    );
    (dir, reference)
}

#[test]
fn ppo_resume_after_kill_9_gives_exactly_the_uninterrupted_run() {
    for policy in [&[][..], &["--policy", "mlp", "--hidden", "8,8"][..]] {
        let mut flags = SMALL_PPO_FLAGS.to_vec();
        flags.extend(policy);
        kill_resume_finish("ppo", &flags, "updates", 12, [41, 67]);
    }
}

#[test]
fn ddpg_resume_after_kill_9_gives_exactly_the_uninterrupted_run() {
    let mut flags = SMALL_DDPG_FLAGS.to_vec();
    flags.extend(["--policy", "mlp", "--hidden", "16,16"]);
    let (dir, reference) = kill_resume_finish("ddpg", &flags, "env_steps", 2500, [29, 83]);
    // The action log was cut back to the checkpoint and continued.
    assert_eq!(
        std::fs::read(dir.join("actions.bin")).unwrap(),
        std::fs::read(reference.join("actions.bin")).unwrap()
    );
}

/// A DDPG run killed before its first checkpoint leaves its empty action
/// log (and the dead process's lock): a fresh run into that directory goes
/// ahead, where it used to be refused as "not empty" with nothing to
/// resume. A log that holds anything is still refused, as is any other file.
#[test]
fn ddpg_restarts_a_run_killed_before_its_first_checkpoint() {
    let dir = Scratch::path("ddpg-before-first-checkpoint");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("actions.bin"), b"").unwrap();
    let config = || small_ddpg(PolicyConfig::default()).validated().unwrap();
    ddpg::train(config(), &dir, "t".into(), &quiet(1)).unwrap();
    assert!(dir.join("weights.json").exists());

    let dir = Scratch::path("ddpg-before-first-checkpoint-full");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("actions.bin"), [0u8; 8]).unwrap();
    let err = ddpg::train(config(), &dir, "t".into(), &quiet(1)).unwrap_err();
    assert!(err.to_string().contains("actions.bin"), "{err}");
    assert_eq!(std::fs::read(dir.join("actions.bin")).unwrap(), [0u8; 8]);
}

#[test]
fn ddpg_resume_refuses_a_foreign_action_log() {
    let dir = Scratch::path("ddpg-foreign");
    ddpg::train(
        small_ddpg(PolicyConfig::default()).validated().unwrap(),
        &dir,
        "t".into(),
        &quiet(1),
    )
    .unwrap();
    let log = dir.join("actions.bin");
    let good = std::fs::read(&log).unwrap();
    // One flipped byte: the checkpoint's CRC-32 of the log refuses it.
    let mut flipped = good.clone();
    flipped[100] ^= 0x01;
    std::fs::write(&log, &flipped).unwrap();
    let err = ddpg::resume(&dir, &quiet(1)).unwrap_err().to_string();
    assert!(
        err.contains("actions.bin") && err.contains("CRC-32"),
        "{err}"
    );
    // A log that is a link to a file elsewhere is neither read nor cut
    // back through the link (a longer target would have been truncated).
    let elsewhere = Scratch::path("ddpg-log-elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let target = elsewhere.join("precious.bin");
    let mut longer = good.clone();
    longer.extend_from_slice(&[7u8; 64]);
    std::fs::write(&target, &longer).unwrap();
    std::fs::remove_file(&log).unwrap();
    std::os::unix::fs::symlink(&target, &log).unwrap();
    let err = ddpg::resume(&dir, &quiet(1)).unwrap_err().to_string();
    assert!(err.contains("symbolic link"), "{err}");
    assert_eq!(std::fs::read(&target).unwrap(), longer);
    std::fs::remove_file(&log).unwrap();
    std::fs::write(&log, &good).unwrap();
    ddpg::resume(&dir, &quiet(1)).unwrap();
    std::fs::write(&log, [0u8; 12]).unwrap();
    let err = ddpg::resume(&dir, &quiet(1)).unwrap_err().to_string();
    assert!(err.contains("actions.bin"), "{err}");
    // A PPO checkpoint is not a DDPG one, and the message says so.
    let p = Scratch::path("ppo-for-ddpg");
    ppo::train(
        small_ppo(PolicyConfig::default()).validated().unwrap(),
        &p,
        "t".into(),
        &quiet(1),
    )
    .unwrap();
    let err = ddpg::resume(&p, &quiet(1)).unwrap_err().to_string();
    assert!(err.contains("not a ncap-ddpg-checkpoint"), "{err}");
}

#[test]
fn bad_configurations_are_refused_before_anything_runs() {
    let dir = Scratch::path("rl-badconfig");
    let d = dir.to_str().unwrap();
    for (algorithm, flags, needle) in [
        ("ppo", vec!["--segment", "1"], "segment"),
        ("ppo", vec!["--discount", "1.5"], "discount"),
        ("ppo", vec!["--trace-decay", "nan"], "trace-decay"),
        ("ppo", vec!["--kl-threshold", "0"], "kl-threshold"),
        ("ppo", vec!["--env-steps", "100"], "env-steps"),
        ("ppo", vec!["--critic-hidden", "64,x"], "--critic-hidden"),
        ("ppo", vec!["--critic-hidden", "100000"], "critic-hidden"),
        ("ppo", vec!["--policy", "mlp", "--hidden", "0"], "hidden"),
        ("ppo", vec!["--policy", "ncap", "--hidden", "8"], "--hidden"),
        ("ppo", vec!["--sharing", "sideways"], "--sharing"),
        ("ddpg", vec!["--replay-size", "0"], "replay-size"),
        ("ddpg", vec!["--target-coeff", "2"], "target-coeff"),
        ("ddpg", vec!["--batch-size", "0"], "batch-size"),
        (
            "ddpg",
            vec!["--policy", "mlp", "--signs", "unconstrained"],
            "--signs",
        ),
    ] {
        let mut args = vec!["train", algorithm, "--out", d];
        args.extend(flags.iter());
        let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{algorithm} {flags:?} was accepted");
        assert!(err.contains(needle), "{algorithm} {flags:?}: {err}");
        assert!(
            !dir.join("checkpoint.json").exists(),
            "{flags:?} started a run"
        );
    }
    // A config file fills the config; flags override it; unknown fields are named.
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("ppo.json");
    std::fs::write(&cfg, r#"{"segment": 512, "segmnt": 3}"#).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args([
            "train",
            "ppo",
            "--out",
            d,
            "--config",
            cfg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("ppo.json") && err.contains("segmnt"),
        "{err}"
    );
    // --resume refuses settings (the checkpoint holds the configuration).
    let o = Command::new(env!("CARGO_BIN_EXE_ncap"))
        .args(["train", "ddpg", "--resume", d, "--batch-size", "4"])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--resume"));
}

/// Edit one field of a finished run's checkpoint (removing its checksum, as
/// older checkpoints were written, so only the consistency checks can
/// catch it) and expect the resume to refuse it, changing nothing.
fn refuses_edits(
    dir: &Path,
    resume: fn(
        &Path,
        &RunOptions,
    ) -> Result<host_sim::train::TrainSummary, host_sim::train::TrainError>,
    edits: &[(&str, serde_json::Value)],
) {
    let path = dir.join("checkpoint.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("checksum");
    for (pointer, value) in edits {
        let mut bad = v.clone();
        *bad.pointer_mut(pointer)
            .unwrap_or_else(|| panic!("{pointer}")) = value.clone();
        let text = bad.to_string();
        std::fs::write(&path, &text).unwrap();
        let e = resume(dir, &quiet(1)).unwrap_err().to_string();
        assert!(
            e.contains("inconsistent checkpoint"),
            "{pointer} = {value}: {e}"
        );
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            text,
            "{pointer}: unchanged"
        );
    }
    std::fs::write(&path, v.to_string()).unwrap();
    resume(dir, &quiet(1)).unwrap();
}

#[test]
fn ppo_and_ddpg_checkpoints_that_disagree_with_themselves_are_refused() {
    // Each optimiser: another learning rate or beta, moments of the wrong
    // size, a moment out of f32's range; then the metrics and counts.
    let edits = |steps_past_the_end: u64, more: &[(&str, serde_json::Value)]| {
        let mut e: Vec<(String, serde_json::Value)> = Vec::new();
        for adam in ["actor_adam", "critic_adam"] {
            e.push((format!("/{adam}/lr"), 0.5.into()));
            e.push((format!("/{adam}/beta1"), 0.5.into()));
            e.push((format!("/{adam}/v"), serde_json::json!([1.0])));
            e.push((format!("/{adam}/m/0"), serde_json::json!(-1e39)));
        }
        e.push(("/metrics/0/env_steps".into(), steps_past_the_end.into()));
        e.extend(more.iter().map(|(p, v)| (p.to_string(), v.clone())));
        e
    };
    let dir = Scratch::path("ppo-inconsistent");
    ppo::train(
        small_ppo(PolicyConfig::default()).validated().unwrap(),
        &dir,
        "test".into(),
        &quiet(1),
    )
    .unwrap();
    let e = edits(999_999, &[("/updates", 1.into())]);
    let e: Vec<(&str, serde_json::Value)> =
        e.iter().map(|(p, v)| (p.as_str(), v.clone())).collect();
    refuses_edits(&dir, ppo::resume, &e);

    let dir = Scratch::path("ddpg-inconsistent");
    ddpg::train(
        small_ddpg(PolicyConfig::default()).validated().unwrap(),
        &dir,
        "test".into(),
        &quiet(1),
    )
    .unwrap();
    let e = edits(999_999_999, &[]);
    let e: Vec<(&str, serde_json::Value)> =
        e.iter().map(|(p, v)| (p.as_str(), v.clone())).collect();
    refuses_edits(&dir, ddpg::resume, &e);
}

/// The navigate task under PPO and DDPG: an MLP actor reads `to_target`
/// (two more inputs), NCAP trains its steering law with the circuit, the
/// weights file records the task, and `ncap eval` (which takes the task
/// from the file) scores the policy exactly as the trainer's last test did.
#[test]
fn every_actor_trains_on_the_navigate_task_and_evaluates_as_trained() {
    use host_sim::swimmer::Task;
    // A PPO run on the navigate task, checked to evaluate as it was tested.
    let ppo_navigate = |name: &str, policy: PolicyConfig| {
        let dir = Scratch::path(name);
        let config = PpoConfig {
            task: Task::Navigate,
            ..small_ppo(policy)
        };
        let s = ppo::train(
            config.validated().unwrap(),
            &dir,
            "ncap train ppo --task navigate (test)".into(),
            &quiet(2),
        )
        .unwrap();
        let rows = metrics(&dir);
        let (last_logged, report) = logged_and_evaluated(&dir, &rows);
        assert_eq!(report["task"], "navigate");
        assert_eq!(
            report["mean_return"].as_f64().unwrap().to_bits(),
            last_logged.to_bits(),
            "{name}: ncap eval {report} vs logged {last_logged}"
        );
        (dir, s)
    };

    let (dir, _) = ppo_navigate("ppo-navigate", mlp(&[8], Activation::Tanh));
    let w = weights(&dir);
    assert_eq!(w.task, Task::Navigate);
    let host_sim::weights_file::PolicySpec::Mlp(host_sim::weights_file::MlpSpec { inputs, .. }) =
        &w.policy
    else {
        panic!("MLP expected")
    };
    // joints 5, to_target 2, body velocities 18, time feature 1.
    assert_eq!(*inputs, 26);

    let dir = Scratch::path("ddpg-navigate");
    let config = DdpgConfig {
        task: Task::Navigate,
        ..small_ddpg(mlp(&[8], Activation::Relu))
    };
    ddpg::train(
        config.validated().unwrap(),
        &dir,
        "ncap train ddpg --task navigate (test)".into(),
        &quiet(2),
    )
    .unwrap();
    assert_eq!(weights(&dir).task, Task::Navigate);

    // NCAP with its steering law: nine raw parameters, the law's last, and
    // the law moves under PPO.
    let (dir, s) = ppo_navigate("ppo-navigate-ncap", PolicyConfig::default());
    let w = weights(&dir);
    assert_eq!((w.task, w.params.len()), (Task::Navigate, 9));
    assert_eq!(
        &w.param_names[6..],
        ["steer.turn_gain", "steer.speed_bias", "steer.speed_gain"]
    );
    assert_ne!(&s.theta[6..9], ncap_core::Steering::FIXED.params());
}
