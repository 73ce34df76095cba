//! The files a run leaves behind, as reports, claims and `--resume` read
//! them: `final.json` (parsed, then checked against its place), the same
//! bytes as a `metrics.csv`, and as a DDPG action log laid over a real
//! run's (its checkpoint's CRC-32 must refuse every change). Errors, never
//! a panic, a hang or an unbounded allocation.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use host_sim::experiment::runner::SeedResult;
use host_sim::train::rl::{ddpg, DdpgConfig};
use host_sim::train::RunOptions;
use libfuzzer_sys::fuzz_target;

fn quiet() -> RunOptions {
    RunOptions {
        threads: 1,
        progress: false,
        ranks: host_sim::ranks::Ranks::LOCAL,
        curve: None,
        sole_run: false,
    }
}

/// A finished tiny DDPG run, trained once per fuzzing process.
fn ddpg_run() -> &'static (PathBuf, Vec<u8>) {
    static RUN: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("ncap-fuzz-ddpg-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = DdpgConfig {
            env_steps: 240.0,
            replay_size: 500,
            batch_size: 8,
            batch_iterations: 1,
            steps_before_batches: 200,
            steps_between_batches: 20,
            random_steps: 220,
            critic_hidden: vec![8],
            episode_steps: 100,
            epoch_steps: 120,
            test_episodes: 1,
            ..DdpgConfig::default()
        };
        // Needs RAYON_NUM_THREADS=1 and CANDLE_NUM_THREADS=1 (scripts/fuzz.sh
        // sets them), as every trainer does.
        ddpg::train(config.validated().unwrap(), &dir, "fuzz".into(), &quiet()).unwrap();
        let log = std::fs::read(dir.join(ddpg::ACTIONS)).unwrap();
        (dir, log)
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(r) = serde_json::from_str::<SeedResult>(text) {
            let _ = r.check(&r.cell.clone(), r.seed, Some(r.env_steps as f64), 1000.0);
            let _ = r.check("other", r.seed.wrapping_add(1), None, 1000.0);
        }
        let dir = std::env::temp_dir().join(format!("ncap-fuzz-run-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let csv = dir.join("metrics.csv");
        if std::fs::write(&csv, text).is_ok() {
            if let Ok(points) = host_sim::curves::read_metrics(&csv) {
                assert!(points.iter().all(|p| p.0.is_finite() && p.1.is_finite()));
            }
        }
    }
    // The action log with the input XORed over its start: any change must
    // be refused by the checkpoint's CRC-32, the unchanged log resumed.
    let (dir, good) = ddpg_run();
    let mut log = good.clone();
    for (b, d) in log.iter_mut().zip(data) {
        *b ^= d;
    }
    if data.len() > log.len() {
        log.extend_from_slice(&data[good.len()..]);
    }
    std::fs::write(dir.join(ddpg::ACTIONS), &log).unwrap();
    let resumed = ddpg::resume(dir, &quiet());
    let changed = log[..good.len().min(log.len())] != good[..];
    assert!(
        !(changed && resumed.is_ok()),
        "a changed action log was resumed"
    );
    std::fs::write(dir.join(ddpg::ACTIONS), good).unwrap();
});
