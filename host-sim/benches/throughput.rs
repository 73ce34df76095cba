//! Closed-loop throughput against the physical limit, measured in one run:
//! `cargo bench -p host-sim --bench throughput [-- --joints N --episodes K]`.
//!
//! * **bare**: a loop of `mj_step` calls on the same swimmer model, 15 per
//!   control step, replaying the controls NCAP chose from the same initial
//!   states — what MuJoCo alone costs for the same trajectories.
//! * **ncap**: full episodes through the one episode loop (reset, NCAP
//!   policy, task step with its sensor refresh, reward) — what `ncap eval`
//!   and training pay.
//!
//! Both run single-threaded and on every core (one mjData per thread over a
//! shared model). Measurements alternate bare/ncap over several rounds and
//! report medians, so drift on a shared machine hits both alike.

use std::sync::Arc;
use std::time::Instant;

use host_sim::episode::{episode_return, run_episode};
use host_sim::mujoco::{Data, Model};
use host_sim::policy::NcapPolicy;
use host_sim::swimmer::{Scenario, Start, SwimTask, EPISODE_STEPS, PHYSICS_STEPS_PER_CONTROL};

struct Opts {
    joints: usize,
    episodes: usize,
    rounds: usize,
    /// `--only bare|ncap`: run just that loop once, single-threaded (for
    /// instruction counting under callgrind, see scripts/bench-instructions.sh).
    only: Option<String>,
}

fn opts() -> Opts {
    let mut o = Opts {
        joints: 5,
        episodes: 4,
        rounds: 5,
        only: None,
    };
    let args: Vec<String> = std::env::args().collect();
    let mut i = 1;
    while i < args.len() {
        let next = args.get(i + 1).and_then(|v| v.parse().ok());
        match (args[i].as_str(), next) {
            ("--joints", Some(v)) => o.joints = v,
            ("--episodes", Some(v)) => o.episodes = v,
            ("--rounds", Some(v)) => o.rounds = v,
            ("--only", _) => o.only = args.get(i + 1).cloned(),
            _ => {}
        }
        i += 1;
    }
    o
}

/// What the bare loop replays: each episode's initial qpos and the NCAP
/// actions of that episode, so both loops simulate the same trajectories
/// (joint-limit contacts, which cost solver time, happen alike in both).
struct Replay {
    qpos0: Vec<Vec<f64>>,
    actions: Vec<Vec<Vec<f64>>>,
}

fn record(model: &Arc<Model>, scenario: Scenario, episodes: usize) -> Replay {
    let mut task = SwimTask::with_model(model, scenario).expect("task");
    let mut policy = NcapPolicy::swim(scenario.joints()).expect("policy");
    let mut replay = Replay {
        qpos0: vec![],
        actions: vec![],
    };
    for k in 0..episodes {
        task.reset(Start::Seed(k as u64)).expect("reset");
        replay.qpos0.push(task.data().qpos().to_vec());
        let mut acts = Vec::with_capacity(EPISODE_STEPS);
        run_episode(
            &mut task,
            &mut policy,
            Start::Seed(k as u64),
            EPISODE_STEPS,
            |v, _| acts.push(v.actions.to_vec()),
        )
        .expect("episode");
        replay.actions.push(acts);
    }
    replay
}

/// Control steps per second of a bare mj_step loop replaying `replay`.
#[inline(never)]
fn bare(model: &Arc<Model>, replay: &Replay) -> f64 {
    let mut d = Data::new(model).expect("data");
    let t = Instant::now();
    for (qpos0, actions) in replay.qpos0.iter().zip(&replay.actions) {
        d.reset().expect("reset");
        d.qpos_mut().copy_from_slice(qpos0);
        for a in actions {
            d.ctrl_mut().copy_from_slice(a);
            for _ in 0..PHYSICS_STEPS_PER_CONTROL {
                d.step().expect("step");
            }
        }
    }
    (replay.actions.len() * EPISODE_STEPS) as f64 / t.elapsed().as_secs_f64()
}

/// Control steps per second of full NCAP episodes.
#[inline(never)]
fn ncap(model: &Arc<Model>, scenario: Scenario, episodes: usize) -> f64 {
    let mut task = SwimTask::with_model(model, scenario).expect("task");
    let mut policy = NcapPolicy::swim(scenario.joints()).expect("policy");
    let t = Instant::now();
    let mut total = 0.0;
    for k in 0..episodes {
        total += episode_return(&mut task, &mut policy, Start::Seed(k as u64), EPISODE_STEPS)
            .expect("episode");
    }
    std::hint::black_box(total);
    (episodes * EPISODE_STEPS) as f64 / t.elapsed().as_secs_f64()
}

/// Aggregate control steps per second of `threads` copies of `f` run at
/// once: total steps over the wall time of the whole batch.
fn parallel(threads: usize, episodes: usize, f: impl Fn() -> f64 + Sync) -> f64 {
    let t = Instant::now();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads).map(|_| s.spawn(&f)).collect();
        for h in handles {
            h.join().expect("worker");
        }
    });
    (threads * episodes * EPISODE_STEPS) as f64 / t.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // As the `ncap` binary does, before any thread: candle on one thread
    // and the allocator tuned, so the trainers run here as they run there.
    host_sim::train::process::configure();
    let o = opts();
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let scenario = Scenario::swim(o.joints).expect("--joints");
    let model = scenario.model().expect("model");
    println!(
        "closed-loop throughput, N = {}, {} episodes x {} control steps per measurement, {} rounds, {} cores",
        o.joints, o.episodes, EPISODE_STEPS, o.rounds, threads
    );
    let replay = record(&model, scenario, o.episodes);
    if let Some(only) = &o.only {
        // Start and stop markers for instruction counting are the calls below.
        let rate = match only.as_str() {
            "bare" => bare(&model, &replay),
            "ncap" => ncap(&model, scenario, o.episodes),
            other => {
                eprintln!("--only {other}: expected bare or ncap");
                std::process::exit(2);
            }
        };
        println!("{only}: {rate:.0} control steps/s");
        return;
    }
    let (mut b1, mut n1, mut bt, mut nt) = (vec![], vec![], vec![], vec![]);
    let (mut r1, mut rt) = (vec![], vec![]);
    for _ in 0..o.rounds {
        let b = bare(&model, &replay);
        let n = ncap(&model, scenario, o.episodes);
        let bp = parallel(threads, o.episodes, || bare(&model, &replay));
        let np = parallel(threads, o.episodes, || ncap(&model, scenario, o.episodes));
        r1.push(n / b);
        rt.push(np / bp);
        b1.push(b);
        n1.push(n);
        bt.push(bp);
        nt.push(np);
    }
    let (b1, n1, bt, nt) = (median(b1), median(n1), median(bt), median(nt));
    println!(
        "{:<34} {:>14} {:>14}",
        "",
        "1 thread",
        format!("{threads} threads")
    );
    println!(
        "{:<34} {:>14.0} {:>14.0}",
        "bare mj_step loop (ctrl steps/s)", b1, bt
    );
    println!(
        "{:<34} {:>14.0} {:>14.0}",
        "ncap closed loop (ctrl steps/s)", n1, nt
    );
    println!(
        "ncap / bare (median of per-round ratios): {:.3} on 1 thread, {:.3} on {threads}",
        median(r1),
        median(rt)
    );
    println!(
        "scaling 1 -> {threads} threads: ncap {:.2}x, bare {:.2}x",
        nt / n1,
        bt / b1
    );
    println!(
        "one physics step: {:.2} us (bare, 1 thread)",
        1e6 / (b1 * PHYSICS_STEPS_PER_CONTROL as f64)
    );
}
