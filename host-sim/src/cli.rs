//! The `ncap` command: parses and validates arguments, then calls the
//! library. No logic lives only here, so tests can call the same functions.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};

use crate::eval::{self, EvalConfig};
use crate::policy::NcapPolicy;
use crate::recording;
use crate::render::{self, GifConfig};
use crate::swimmer::mjcf::{MAX_JOINTS, MIN_JOINTS};
use crate::swimmer::{Start, EPISODE_STEPS};
use crate::weights_file::{LoadedPolicy, WeightsFile};

/// NCAP swimmer: simulate, evaluate, transfer, trace and render.
#[derive(Debug, Parser)]
#[command(name = "ncap", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run episodes and print each return with mean and std.
    Eval(EvalArgs),
    /// Zero-shot transfer of one controller to other body lengths (Figure 6).
    Transfer(TransferArgs),
    /// Write every step's time, joint angles, actions, reward and unit activities as CSV.
    Trace(TraceArgs),
    /// Draw a top-down GIF of the body and a PNG of unit activities.
    Render(RenderArgs),
    /// Print (or write) the swimmer's generated MJCF.
    Mjcf(MjcfArgs),
}

/// Arguments of `ncap mjcf`.
#[derive(Debug, Args)]
pub struct MjcfArgs {
    /// Joints of the swimmer.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub joints: usize,
    /// Write to this file instead of standard output.
    #[arg(long, value_name = "FILE.xml")]
    pub out: Option<PathBuf>,
}

/// Which controller to run.
#[derive(Debug, Args)]
pub struct PolicyArgs {
    /// Weights file (weights.json); without it, NCAP at its initial weights.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
}

/// Arguments of `ncap eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyArgs,
    /// Joints of the swimmer (default: the weights file's, or 5).
    #[arg(long, value_name = "N")]
    pub joints: Option<usize>,
    /// Episodes to run.
    #[arg(long, value_name = "K", default_value_t = 10)]
    pub episodes: usize,
    /// Seed of episode 0; episode k uses seed + k.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Start every episode with all angles 0 and at rest (deterministic).
    #[arg(long)]
    pub zero_state: bool,
    /// Control steps per episode.
    #[arg(long, default_value_t = EPISODE_STEPS)]
    pub steps: usize,
    /// Worker threads (default: every core available).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `ncap transfer`.
#[derive(Debug, Args)]
pub struct TransferArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyArgs,
    /// Body lengths: a range `3..13` (inclusive) or a list `3,5,8`.
    #[arg(long, value_name = "RANGE", default_value = "3..13")]
    pub joints: String,
    /// Episodes per body length.
    #[arg(long, value_name = "K", default_value_t = 10)]
    pub episodes: usize,
    /// Seed of episode 0.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Start every episode from the zero state.
    #[arg(long)]
    pub zero_state: bool,
    /// Worker threads (default: every core available).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Where to write the plot.
    #[arg(long, value_name = "FILE.png", default_value = "transfer.png")]
    pub plot: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One episode to record.
#[derive(Debug, Args)]
pub struct EpisodeArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyArgs,
    /// Joints of the swimmer (default: the weights file's, or 5).
    #[arg(long, value_name = "N")]
    pub joints: Option<usize>,
    /// Reset seed.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Start from the zero state instead of a seeded reset.
    #[arg(long)]
    pub zero_state: bool,
}

/// Arguments of `ncap trace`.
#[derive(Debug, Args)]
pub struct TraceArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub episode: EpisodeArgs,
    /// Control steps to record.
    #[arg(long, default_value_t = EPISODE_STEPS)]
    pub steps: usize,
    /// Output CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// Arguments of `ncap render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub episode: EpisodeArgs,
    /// Control steps to draw (333 = 10 s).
    #[arg(long, default_value_t = 333)]
    pub steps: usize,
    /// Output GIF file.
    #[arg(long, value_name = "FILE.gif")]
    pub out: PathBuf,
    /// Unit-activity plot (default: next to the GIF, `-activity.png`).
    #[arg(long, value_name = "FILE.png")]
    pub activity: Option<PathBuf>,
    /// Frame size in pixels.
    #[arg(long, default_value_t = 360)]
    pub size: u32,
}

/// Check a joint count for the generator, naming the argument.
pub fn check_joints(n: usize, arg: &str) -> Result<usize> {
    if !(MIN_JOINTS..=MAX_JOINTS).contains(&n) {
        bail!("{arg} {n}: the swimmer needs {MIN_JOINTS}..={MAX_JOINTS} joints");
    }
    Ok(n)
}

/// Parse `3..13`, `3..=13` (both inclusive) or `3,5,8`.
pub fn parse_joint_list(s: &str) -> Result<Vec<usize>> {
    let s = s.trim();
    let num = |t: &str| -> Result<usize> {
        let n = t
            .trim()
            .parse::<usize>()
            .with_context(|| format!("--joints {s:?}: {t:?} is not a joint count"))?;
        check_joints(n, "--joints")
    };
    let list = if let Some((a, b)) = s.split_once("..") {
        let (a, b) = (num(a)?, num(b.trim_start_matches('='))?);
        if a > b {
            bail!("--joints {s:?}: empty range");
        }
        (a..=b).collect()
    } else {
        s.split(',').map(num).collect::<Result<Vec<_>>>()?
    };
    if list.is_empty() {
        bail!("--joints {s:?}: no joint counts");
    }
    Ok(list)
}

/// Load the policy: from a weights file, or NCAP's initial weights at `joints`.
pub fn load_policy(weights: Option<&Path>, joints: Option<usize>) -> Result<(LoadedPolicy, usize)> {
    match weights {
        Some(path) => {
            let file = WeightsFile::read(path)?;
            let policy = file.policy()?;
            let joints = match joints {
                Some(n) => check_joints(n, "--joints")?,
                None => file.joints,
            };
            Ok((policy, joints))
        }
        None => {
            let n = check_joints(joints.unwrap_or(5), "--joints")?;
            Ok((LoadedPolicy::Ncap(NcapPolicy::swim(n)?), n))
        }
    }
}

fn threads(t: Option<usize>) -> Result<usize> {
    match t {
        Some(0) => bail!("--threads 0: need at least one thread"),
        Some(t) => Ok(t),
        None => Ok(crate::parallel::available_threads()),
    }
}

fn start(seed: u64, zero: bool) -> Start {
    if zero {
        Start::Zero
    } else {
        Start::Seed(seed)
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(a) => {
            if a.episodes == 0 {
                bail!("--episodes 0: need at least one episode");
            }
            let (policy, joints) = load_policy(a.policy.weights.as_deref(), a.joints)?;
            let config = EvalConfig {
                episodes: a.episodes,
                seed: a.seed,
                zero_state: a.zero_state,
                steps: a.steps,
                threads: threads(a.threads)?,
            };
            let report = eval::evaluate(&policy, joints, &config)?;
            if a.json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                for (k, r) in report.returns.iter().enumerate() {
                    let label = if a.zero_state {
                        "zero".to_string()
                    } else {
                        format!("seed {}", a.seed + k as u64)
                    };
                    println!("episode {k:>3} ({label}): return {r:.3}");
                }
                println!(
                    "N = {joints}: mean return {:.3} ± {:.3} (std) over {} episodes",
                    report.mean_return, report.std_return, a.episodes
                );
            }
        }
        Command::Transfer(a) => {
            if a.episodes == 0 {
                bail!("--episodes 0: need at least one episode");
            }
            let list = parse_joint_list(&a.joints)?;
            let (policy, trained) = load_policy(a.policy.weights.as_deref(), None)?;
            let config = EvalConfig {
                episodes: a.episodes,
                seed: a.seed,
                zero_state: a.zero_state,
                steps: EPISODE_STEPS,
                threads: threads(a.threads)?,
            };
            let rows = eval::transfer(&policy, list, &config)?;
            let title = match &a.policy.weights {
                Some(w) => format!(
                    "zero-shot transfer of {} (trained N = {trained})",
                    w.display()
                ),
                None => format!("zero-shot transfer, NCAP initial weights (N = {trained} marked)"),
            };
            crate::plot::transfer_plot(&rows, trained, &title, &a.plot)?;
            if a.json {
                let out = serde_json::json!({
                    "trained_joints": trained,
                    "episodes": a.episodes,
                    "seed": a.seed,
                    "zero_state": a.zero_state,
                    "rows": rows,
                    "plot": a.plot,
                });
                println!("{out}");
            } else {
                println!("{:>6} {:>12} {:>10}", "joints", "mean return", "std");
                for r in &rows {
                    let mark = if r.joints == trained {
                        "  (trained)"
                    } else {
                        ""
                    };
                    println!(
                        "{:>6} {:>12.3} {:>10.3}{mark}",
                        r.joints, r.mean_return, r.std_return
                    );
                }
                println!("plot: {}", a.plot.display());
            }
        }
        Command::Trace(a) => {
            let e = &a.episode;
            let (policy, joints) = load_policy(e.policy.weights.as_deref(), e.joints)?;
            let rec = recording::record(&policy, joints, start(e.seed, e.zero_state), a.steps)?;
            crate::atomic::write(&a.out, crate::trace::csv(&rec).as_bytes())
                .with_context(|| format!("--out {}", a.out.display()))?;
            println!(
                "{} steps, return {:.3}: {}",
                rec.steps.len(),
                rec.episode_return,
                a.out.display()
            );
        }
        Command::Render(a) => {
            let e = &a.episode;
            if a.size < 64 {
                bail!("--size {}: frames need at least 64 pixels", a.size);
            }
            let (policy, joints) = load_policy(e.policy.weights.as_deref(), e.joints)?;
            let rec = recording::record(&policy, joints, start(e.seed, e.zero_state), a.steps)?;
            let config = GifConfig {
                size: a.size,
                ..GifConfig::default()
            };
            render::gif(&rec, &config, &a.out)?;
            let activity = a.activity.clone().unwrap_or_else(|| {
                let stem = a
                    .out
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                a.out.with_file_name(format!("{stem}-activity.png"))
            });
            render::activity_png(&rec, &activity)?;
            println!(
                "{} steps, return {:.3}: {} and {}",
                rec.steps.len(),
                rec.episode_return,
                a.out.display(),
                activity.display()
            );
        }
        Command::Mjcf(a) => {
            let n = check_joints(a.joints, "--joints")?;
            let xml = crate::swimmer::mjcf::swimmer_xml(n)
                .with_context(|| format!("--joints {n}: no swimmer of that size"))?;
            // Compile it, so a file we hand out is one MuJoCo accepts.
            crate::mujoco::Model::from_xml(&xml)?;
            match &a.out {
                Some(p) => crate::atomic::write(p, xml.as_bytes())
                    .with_context(|| format!("--out {}", p.display()))?,
                None => print!("{xml}"),
            }
        }
    }
    Ok(())
}
