//! PPO and DDPG throughput against the bare-physics rate, in one run:
//! `cargo bench -p host-sim --bench rl_throughput [-- --rounds R]`.
//!
//! * **bare**: a bare `mj_step` loop on one thread (control steps/s, 15
//!   physics steps each) — PPO and DDPG step one environment, so this is
//!   the rate their physics alone would reach.
//! * **PPO**: `ncap train ppo` with the paper's settings (4096-step
//!   segments, 80 iterations) for 8 segments, everything included
//!   (rollouts, updates, test episodes every 2e4 steps, checkpoints and
//!   outputs), with NCAP and MLP(64, 64) actors, on every core and on one.
//! * **DDPG**: `ncap train ddpg` with the paper's settings except that
//!   updates start after 2000 steps (not 10 000), so the steady state is
//!   reached quickly; the rate is measured from the metrics between steps
//!   4000 and 10 000, i.e. with an update of 50 batches every 50 steps.
//!   Then where a batch's time goes (critic step, actor step, targets),
//!   and the batch's matrix work against candle's own matrix product at
//!   the critic's layer shape (a batch of 100 by 256 × 256), timed in the
//!   same run on the same thread: the share of the reachable rate a batch
//!   uses. `--batch-only` measures just this part.
//!
//! The ratios are medians of per-round ratios: these VMs drift by ±15 %
//! between rounds, so a ratio measured within one round is the figure to read.

use std::path::Path;
use std::time::Instant;

use host_sim::policy::Activation;
use host_sim::train::rl::{ddpg, ppo, DdpgConfig, PpoConfig};
use host_sim::train::{PolicyConfig, RunOptions};

mod common;
use common::{arg, bare, median};

fn opts(threads: usize) -> RunOptions {
    RunOptions {
        threads,
        progress: false,
        ranks: host_sim::ranks::Ranks::LOCAL,
        curve: None,
        sole_run: true,
    }
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ncap-rl-bench-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn ppo_rate(policy: PolicyConfig, threads: usize) -> f64 {
    let dir = scratch("ppo");
    let config = PpoConfig {
        env_steps: 8.0 * 4096.0,
        policy,
        ..PpoConfig::default()
    };
    let t = Instant::now();
    let s = ppo::train(
        config.validated().expect("valid"),
        &dir,
        "bench".into(),
        &opts(threads),
    )
    .expect("ppo");
    let rate = s.env_steps as f64 / t.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    rate
}

/// `(env_steps, wall_seconds)` of each metrics row.
fn wall_times(dir: &Path) -> Vec<(f64, f64)> {
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).expect("metrics");
    csv.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((f.first()?.parse().ok()?, f.get(1)?.parse().ok()?))
        })
        .collect()
}

fn ddpg_config(policy: PolicyConfig) -> DdpgConfig {
    DdpgConfig {
        env_steps: 10_000.0,
        steps_before_batches: 2000,
        random_steps: 2000,
        epoch_steps: 2000,
        policy,
        ..DdpgConfig::default()
    }
}

fn ddpg_rate(policy: PolicyConfig) -> f64 {
    let dir = scratch("ddpg");
    ddpg::train(
        ddpg_config(policy).validated().unwrap(),
        &dir,
        "bench".into(),
        &opts(1),
    )
    .expect("ddpg");
    let rows = wall_times(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    let at = |steps: f64| {
        rows.iter()
            .find(|r| r.0 == steps)
            .map(|r| r.1)
            .expect("metrics row")
    };
    6000.0 / (at(10_000.0) - at(4000.0))
}

/// A named measurement.
type Case<'a> = (&'a str, Box<dyn Fn() -> f64 + 'a>);

/// Where a DDPG batch's time goes, and how much of candle's matrix-product
/// rate at the critic's layer shape the batch's own products reach.
fn ddpg_batches(ncap: PolicyConfig, mlp: PolicyConfig) {
    println!("DDPG: where a batch of 100 goes (mean of 300 batches), and its matrix work");
    println!("against candle's matrix product at 100 × 256 by 256 × 256, same thread, same run:");
    for (name, policy) in [("NCAP actor", ncap), ("MLP(256, 256) actor", mlp)] {
        let config = ddpg_config(policy);
        let t = ddpg::profile_batches(&config, 300).expect("profile");
        let gemm = host_sim::train::rl::nn::matmul_rate(100, 256, 256, 2000).expect("matmul");
        let total = t.critic + t.actor + t.targets;
        let flops = 2.0 * ddpg::batch_multiply_adds(&config).expect("model") / total;
        println!(
            "  {name:<20} {:.2} ms: critic step {:.0} %, actor step {:.0} %, target update {:.0} %",
            total * 1e3,
            100.0 * t.critic / total,
            100.0 * t.actor / total,
            100.0 * t.targets / total
        );
        println!(
            "  {:<20} batch {:.1} GFLOP/s, matrix product {:.1} GFLOP/s: ratio {:.2}",
            "",
            flops / 1e9,
            gemm / 1e9,
            flops / gemm
        );
    }
}

fn main() {
    // As the `ncap` binary does, before any thread: candle on one thread
    // and the allocator tuned, so the trainers run here as they run there.
    host_sim::train::process::configure();
    let rounds = arg("--rounds", 3);
    let ncap = PolicyConfig::default;
    let ddpg_mlp = || PolicyConfig::mlp(&[256, 256], Activation::Relu);
    if std::env::args().any(|a| a == "--batch-only") {
        ddpg_batches(ncap(), ddpg_mlp());
        return;
    }
    let model = host_sim::swimmer::Scenario::swim(5)
        .expect("joints")
        .model()
        .expect("model");
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let ppo_mlp = || PolicyConfig::mlp(&[64, 64], Activation::Tanh);
    println!(
        "PPO and DDPG throughput vs a bare mj_step loop: N = 5, {cores} cores, {rounds} rounds"
    );
    let cases: [Case; 6] = [
        (
            "PPO, NCAP actor, all cores",
            Box::new(|| ppo_rate(ncap(), cores)),
        ),
        (
            "PPO, NCAP actor, 1 thread",
            Box::new(|| ppo_rate(ncap(), 1)),
        ),
        (
            "PPO, MLP(64, 64) actor, all cores",
            Box::new(|| ppo_rate(ppo_mlp(), cores)),
        ),
        (
            "PPO, MLP(64, 64) actor, 1 thread",
            Box::new(|| ppo_rate(ppo_mlp(), 1)),
        ),
        ("DDPG, NCAP actor", Box::new(|| ddpg_rate(ncap()))),
        (
            "DDPG, MLP(256, 256) actor",
            Box::new(|| ddpg_rate(ddpg_mlp())),
        ),
    ];
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    let mut bares = Vec::new();
    for _ in 0..rounds {
        for (i, (_, run)) in cases.iter().enumerate() {
            // The baseline beside each case, so both see the same machine.
            let b = bare(&model, 4000);
            let r = run();
            bares.push(b);
            rates[i].push(r);
            ratios[i].push(r / b);
        }
    }
    println!("{:<36} {:>12} {:>14}", "", "env steps/s", "÷ bare (1 thr)");
    println!(
        "{:<36} {:>12.0} {:>14}",
        "bare mj_step loop, 1 thread",
        median(bares.clone()),
        "1"
    );
    for (i, (name, _)) in cases.iter().enumerate() {
        println!(
            "{name:<36} {:>12.0} {:>14.3}",
            median(rates[i].clone()),
            median(ratios[i].clone())
        );
    }
    println!();
    println!("wall time of the paper's 5e6-step budget at these rates:");
    for (i, (name, _)) in cases.iter().enumerate() {
        let r = median(rates[i].clone());
        println!("  {name:<34} {:>7.1} min", 5e6 / r / 60.0);
    }
    println!();
    ddpg_batches(ncap(), ddpg_mlp());
}
