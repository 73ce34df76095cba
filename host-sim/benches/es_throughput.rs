//! ES training throughput against the bare-physics limit, in one run:
//! `cargo bench -p host-sim --bench es_throughput [-- --rounds R --population P --generations G]`.
//!
//! * **ES**: `ncap train es` (NCAP, N = 5, full 1000-step episodes, all
//!   cores), counting training environment steps per second of wall time,
//!   everything included (noise, ranking, Adam, the mean-policy evaluation,
//!   checkpoints and outputs after every generation).
//! * **limit**: a bare `mj_step` loop on the same model on one thread
//!   (control steps/s, 15 physics steps each) times the number of cores, as
//!   the issue defines it; and, since this VM's cores do not scale
//!   perfectly, the same loop actually run on every core at once.

use std::time::Instant;

use host_sim::swimmer::EPISODE_STEPS;
use host_sim::train::{self, EsConfig, RunOptions};

mod common;
use common::{arg, bare, median};

fn main() {
    // As the `ncap` binary does, before any thread: candle on one thread
    // and the allocator tuned, so the trainers run here as they run there.
    host_sim::train::process::configure();
    let rounds = arg("--rounds", 3);
    let population = arg("--population", 64);
    let generations = arg("--generations", 3);
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let model = host_sim::swimmer::Scenario::swim(5)
        .expect("joints")
        .model()
        .expect("model");
    println!(
        "ES throughput vs bare physics: N = 5, population {population}, {generations} generations x 1000-step episodes, {cores} cores, {rounds} rounds"
    );
    let (mut es_rates, mut single, mut parallel) = (vec![], vec![], vec![]);
    for r in 0..rounds {
        let dir = std::env::temp_dir().join(format!("ncap-es-bench-{}-{r}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = EsConfig {
            population,
            generations: Some(generations),
            env_steps: None,
            seed: r as u64,
            ..EsConfig::default()
        };
        let t = Instant::now();
        let s = train::train(
            config.validated().unwrap(),
            &dir,
            "bench".into(),
            &RunOptions {
                threads: cores,
                progress: false,
                ranks: host_sim::ranks::Ranks::LOCAL,
                curve: None,
                sole_run: true,
            },
        )
        .expect("training");
        es_rates.push(s.env_steps as f64 / t.elapsed().as_secs_f64());
        let _ = std::fs::remove_dir_all(&dir);
        single.push(bare(&model, 4 * EPISODE_STEPS));
        let t = Instant::now();
        std::thread::scope(|sc| {
            for _ in 0..cores {
                sc.spawn(|| bare(&model, 4 * EPISODE_STEPS));
            }
        });
        parallel.push((cores * 4 * EPISODE_STEPS) as f64 / t.elapsed().as_secs_f64());
    }
    let (es, one, all) = (median(es_rates), median(single), median(parallel));
    println!("ES training, env steps/s (all cores):          {es:>10.0}");
    println!("bare mj_step loop, 1 thread, ctrl steps/s:     {one:>10.0}");
    println!(
        "limit = {cores} cores x 1-thread bare:             {:>10.0}",
        one * cores as f64
    );
    println!("bare loop run on all {cores} cores at once:          {all:>10.0}");
    println!("ES / (cores x bare) = {:.3}", es / (one * cores as f64));
    println!("ES / (bare on all cores) = {:.3}", es / all);
    let budget = 5e7;
    println!(
        "the paper's 5e7-step ES budget at this rate: {:.0} s = {:.1} min",
        budget / es,
        budget / es / 60.0
    );
}
