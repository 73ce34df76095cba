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
    /// Train a controller offline.
    #[command(subcommand)]
    Train(TrainCommand),
    /// Emit Rust source with the weights as ncap-core constants, for firmware.
    Bake(BakeArgs),
    /// Firmware in the loop: MuJoCo here, every action computed by the firmware in QEMU.
    Hil(HilArgs),
    /// Plot the learning curves of training runs side by side.
    Curves(CurvesArgs),
}

/// Arguments of `ncap curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Run directories (each with metrics.csv and weights.json).
    #[arg(required = true, value_name = "RUN_DIR")]
    pub runs: Vec<PathBuf>,
    /// Output PNG.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Plot title.
    #[arg(long, default_value = "ES on the swimmer: mean-policy return")]
    pub title: String,
}

/// `(env_steps, eval_return)` from a run's metrics.csv.
fn read_curve(dir: &Path) -> Result<Vec<(f64, f64)>> {
    let path = dir.join("metrics.csv");
    let text = std::fs::read_to_string(&path).with_context(|| format!("{}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("{}: no `{name}` column", path.display()))
    };
    let (xs, ys) = (col("env_steps")?, col("eval_return")?);
    lines
        .enumerate()
        .map(|(k, l)| {
            let f: Vec<&str> = l.split(',').collect();
            let get = |i: usize| -> Result<f64> {
                f.get(i)
                    .and_then(|v| v.parse().ok())
                    .with_context(|| format!("{} line {}: bad number", path.display(), k + 2))
            };
            Ok((get(xs)?, get(ys)?))
        })
        .collect()
}

/// Arguments of `ncap hil`.
#[derive(Debug, Args)]
pub struct HilArgs {
    /// The firmware server ELF.
    #[arg(long, value_name = "ELF", default_value = crate::hil::DEFAULT_FIRMWARE)]
    pub firmware: PathBuf,
    /// The weights the firmware was baked from (for the host-only reference run).
    #[arg(
        long,
        value_name = "FILE",
        default_value = "firmware-example/weights.json"
    )]
    pub weights: PathBuf,
    /// Joints of the swimmer (default: the weights file's).
    #[arg(long, value_name = "N")]
    pub joints: Option<usize>,
    /// Reset seed.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Start from the zero state.
    #[arg(long)]
    pub zero_state: bool,
    /// Control steps.
    #[arg(long, default_value_t = EPISODE_STEPS)]
    pub steps: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Training algorithms.
#[derive(Debug, Subcommand)]
pub enum TrainCommand {
    /// OpenAI-ES as in the paper (population 256, σ 0.02, Adam lr 0.01, L2 0.005).
    Es(EsArgs),
}

/// Policy kinds for training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PolicyKind {
    /// The NCAP circuit.
    Ncap,
    /// An MLP on joint angles and body velocities.
    Mlp,
}

/// Arguments of `ncap train es`. Flags override a `--config` file's fields.
#[derive(Debug, Args)]
pub struct EsArgs {
    /// JSON config file (fields as in weights.json's provenance.config).
    #[arg(long, value_name = "FILE.json")]
    pub config: Option<PathBuf>,
    /// Joints of the swimmer.
    #[arg(long, value_name = "N")]
    pub joints: Option<usize>,
    /// Candidates per generation (even).
    #[arg(long, value_name = "P")]
    pub population: Option<usize>,
    /// Noise standard deviation.
    #[arg(long, value_name = "S")]
    pub sigma: Option<f64>,
    /// Adam learning rate.
    #[arg(long, value_name = "L")]
    pub lr: Option<f64>,
    /// L2 weight decay.
    #[arg(long, value_name = "W")]
    pub l2: Option<f64>,
    /// Budget in generations.
    #[arg(long, value_name = "G", conflicts_with = "env_steps")]
    pub generations: Option<usize>,
    /// Budget in training environment steps, e.g. 5e7 (the paper's).
    #[arg(long, value_name = "E")]
    pub env_steps: Option<f64>,
    /// Master seed.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads (default: every core available; never changes the result).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Run directory (weights.json, metrics.csv, checkpoint.json, learning_curve.png).
    #[arg(long, value_name = "DIR", required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in DIR from its checkpoint (other flags but --threads are refused).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Policy to train.
    #[arg(long, value_enum)]
    pub policy: Option<PolicyKind>,
    /// NCAP weight sharing.
    #[arg(long, value_enum)]
    pub sharing: Option<SharingArg>,
    /// NCAP sign constraints.
    #[arg(long, value_enum)]
    pub signs: Option<SignsArg>,
    /// NCAP initialisation.
    #[arg(long, value_enum)]
    pub init: Option<crate::train::InitName>,
    /// MLP hidden widths, e.g. 64,64.
    #[arg(long, value_name = "W,W")]
    pub hidden: Option<String>,
    /// MLP hidden activation.
    #[arg(long, value_enum)]
    pub activation: Option<ActivationArg>,
    /// Control steps per training episode.
    #[arg(long, value_name = "K")]
    pub episode_steps: Option<usize>,
    /// Evaluation episodes of the mean policy per generation.
    #[arg(long, value_name = "K")]
    pub eval_episodes: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// `--sharing` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SharingArg {
    /// One weight per synapse type.
    Shared,
    /// A weight per module and side.
    Unshared,
}

/// `--signs` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SignsArg {
    /// Excitatory ≥ 0, inhibitory ≤ 0.
    Constrained,
    /// No sign constraints (ablation).
    Unconstrained,
}

/// `--activation` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ActivationArg {
    /// tanh.
    Tanh,
    /// ReLU.
    Relu,
}

/// Arguments of `ncap bake`.
#[derive(Debug, Args)]
pub struct BakeArgs {
    /// The weights file.
    pub weights: PathBuf,
    /// Output Rust file.
    #[arg(long, value_name = "FILE.rs")]
    pub out: PathBuf,
    /// Module capacity of the emitted `WEIGHTS` constant.
    #[arg(long, default_value_t = 16)]
    pub capacity: usize,
}

/// The ES configuration from a config file and flags (flags win).
pub fn es_config(a: &EsArgs) -> Result<crate::train::EsConfig> {
    use crate::train::{EsConfig, InitName, PolicyConfig};
    use crate::weights_file::{SharingName, SignsName};
    let mut c = match &a.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("--config {}", p.display()))?;
            serde_json::from_str::<EsConfig>(&text)
                .with_context(|| format!("--config {}: malformed ES config", p.display()))?
        }
        None => EsConfig::default(),
    };
    if let Some(v) = a.joints {
        c.joints = v;
    }
    if let Some(v) = a.population {
        c.population = v;
    }
    if let Some(v) = a.sigma {
        c.sigma = v;
    }
    if let Some(v) = a.lr {
        c.lr = v;
    }
    if let Some(v) = a.l2 {
        c.l2 = v;
    }
    if let Some(v) = a.seed {
        c.seed = v;
    }
    if let Some(v) = a.episode_steps {
        c.episode_steps = v;
    }
    if let Some(v) = a.eval_episodes {
        c.eval_episodes = v;
    }
    if let Some(g) = a.generations {
        c.generations = Some(g);
        c.env_steps = None;
    }
    if let Some(e) = a.env_steps {
        c.env_steps = Some(e);
        c.generations = None;
    }
    let kind = a.policy.unwrap_or(match c.policy {
        PolicyConfig::Ncap { .. } => PolicyKind::Ncap,
        PolicyConfig::Mlp { .. } => PolicyKind::Mlp,
    });
    match kind {
        PolicyKind::Ncap => {
            if a.hidden.is_some() || a.activation.is_some() {
                bail!("--hidden/--activation apply to --policy mlp only");
            }
            let (mut sharing, mut signs, mut init) = match c.policy {
                PolicyConfig::Ncap {
                    sharing,
                    signs,
                    init,
                } => (sharing, signs, init),
                PolicyConfig::Mlp { .. } => (
                    SharingName::Shared,
                    SignsName::Constrained,
                    InitName::Constant,
                ),
            };
            if let Some(s) = a.sharing {
                sharing = match s {
                    SharingArg::Shared => SharingName::Shared,
                    SharingArg::Unshared => SharingName::Unshared,
                };
            }
            if let Some(s) = a.signs {
                signs = match s {
                    SignsArg::Constrained => SignsName::Constrained,
                    SignsArg::Unconstrained => SignsName::Unconstrained,
                };
            }
            if let Some(i) = a.init {
                init = i;
            }
            c.policy = PolicyConfig::Ncap {
                sharing,
                signs,
                init,
            };
        }
        PolicyKind::Mlp => {
            if a.sharing.is_some() || a.signs.is_some() || a.init.is_some() {
                bail!("--sharing/--signs/--init apply to --policy ncap only");
            }
            let (mut hidden, mut activation) = match &c.policy {
                PolicyConfig::Mlp { hidden, activation } => (hidden.clone(), *activation),
                PolicyConfig::Ncap { .. } => (vec![64, 64], crate::policy::Activation::Tanh),
            };
            if let Some(h) = &a.hidden {
                hidden = h
                    .split(',')
                    .map(|w| {
                        w.trim()
                            .parse::<usize>()
                            .with_context(|| format!("--hidden {h:?}: {w:?} is not a width"))
                    })
                    .collect::<Result<_>>()?;
            }
            if let Some(act) = a.activation {
                activation = match act {
                    ActivationArg::Tanh => crate::policy::Activation::Tanh,
                    ActivationArg::Relu => crate::policy::Activation::Relu,
                };
            }
            c.policy = PolicyConfig::Mlp { hidden, activation };
        }
    }
    c.validate()?;
    Ok(c)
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
                    let mark = match (&a.policy.weights, r.joints == trained) {
                        (Some(_), true) => "  (trained on)",
                        (None, true) => "  (standard body)",
                        _ => "",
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
        Command::Train(TrainCommand::Es(a)) => {
            let opts = crate::train::RunOptions {
                threads: threads(a.threads)?,
                progress: !a.quiet,
            };
            let summary = match &a.resume {
                Some(dir) => {
                    let given_config = a.config.is_some()
                        || a.joints.is_some()
                        || a.population.is_some()
                        || a.sigma.is_some()
                        || a.lr.is_some()
                        || a.l2.is_some()
                        || a.generations.is_some()
                        || a.env_steps.is_some()
                        || a.seed.is_some()
                        || a.policy.is_some()
                        || a.sharing.is_some()
                        || a.signs.is_some()
                        || a.init.is_some()
                        || a.hidden.is_some()
                        || a.activation.is_some()
                        || a.episode_steps.is_some()
                        || a.eval_episodes.is_some()
                        || a.out.is_some();
                    if given_config {
                        bail!("--resume {}: the run's configuration is in its checkpoint; only --threads and --quiet may be given", dir.display());
                    }
                    crate::train::resume(dir, &opts)?
                }
                None => {
                    let config = es_config(&a)?;
                    let out = a.out.clone().context("--out DIR is required")?;
                    let command = std::env::args().collect::<Vec<_>>().join(" ");
                    crate::train::train(config, &out, command, &opts)?
                }
            };
            println!(
                "trained {} generations ({} env steps): final mean-policy return {:.3}; outputs in {}",
                summary.generations,
                summary.env_steps,
                summary.final_return,
                summary.dir.display()
            );
        }
        Command::Bake(a) => {
            let input = a.weights.display().to_string();
            let file = WeightsFile::read(&a.weights)?;
            let command = format!(
                "ncap bake {} --out {}{}",
                input,
                a.out.display(),
                if a.capacity == 16 {
                    String::new()
                } else {
                    format!(" --capacity {}", a.capacity)
                }
            );
            let source = crate::bake::bake(&file, &input, &command, a.capacity)?;
            crate::atomic::write(&a.out, source.as_bytes())
                .with_context(|| format!("--out {}", a.out.display()))?;
            println!(
                "baked {} ({} joints) into {}",
                input,
                file.joints,
                a.out.display()
            );
        }
        Command::Hil(a) => {
            let (policy, joints) = load_policy(Some(&a.weights), a.joints)?;
            let start = start(a.seed, a.zero_state);
            let host = recording::record(&policy, joints, start, a.steps)?;
            let firmware = crate::hil::Firmware::start(&a.firmware)?;
            let capacity = firmware.capacity();
            let mut fw = crate::hil::FirmwarePolicy::new(firmware, joints)?;
            let mut task = crate::swimmer::SwimTask::new(joints)?;
            let t = std::time::Instant::now();
            let mut fw_actions: Vec<Vec<f64>> = Vec::with_capacity(a.steps);
            let episode =
                crate::episode::run_episode(&mut task, &mut fw, start, a.steps, |v, _| {
                    fw_actions.push(v.actions.to_vec())
                })?;
            let secs = t.elapsed().as_secs_f64();
            let clean = fw.quit()?;
            let identical_actions = host.steps.iter().zip(&fw_actions).all(|(h, f)| {
                h.actions
                    .iter()
                    .zip(f)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            }) && host.steps.len() == fw_actions.len();
            let equal = episode.episode_return.to_bits() == host.episode_return.to_bits();
            if a.json {
                println!(
                    "{}",
                    serde_json::json!({
                        "joints": joints,
                        "steps": a.steps,
                        "firmware_return": episode.episode_return,
                        "host_return": host.episode_return,
                        "returns_equal": equal,
                        "actions_identical": identical_actions,
                        "firmware_capacity": capacity,
                        "seconds": secs,
                    })
                );
            } else {
                println!(
                    "firmware in the loop, N = {joints}, {} control steps ({secs:.2} s)",
                    a.steps
                );
                println!(
                    "  return, actions from the firmware in QEMU: {:.6}",
                    episode.episode_return
                );
                println!(
                    "  return, host-only ncap-core:               {:.6}",
                    host.episode_return
                );
                println!(
                    "  {}",
                    if equal && identical_actions {
                        "bit-identical: every action and the return"
                    } else {
                        "DIFFERENT"
                    }
                );
            }
            if !clean {
                bail!("the firmware did not exit cleanly");
            }
            if !(equal && identical_actions) {
                bail!("firmware and host disagree");
            }
        }
        Command::Curves(a) => {
            let mut series = Vec::new();
            for dir in &a.runs {
                let curve = read_curve(dir)?;
                let file = WeightsFile::read(&dir.join("weights.json"))?;
                let label = match &file.policy {
                    crate::weights_file::PolicySpec::Ncap { sharing, signs, .. } => {
                        format!("NCAP {sharing:?}/{signs:?} ({} params)", file.params.len())
                            .to_lowercase()
                            .replacen("ncap", "NCAP", 1)
                    }
                    crate::weights_file::PolicySpec::Mlp {
                        hidden, activation, ..
                    } => {
                        format!(
                            "MLP{hidden:?} {activation:?} ({} params)",
                            file.params.len()
                        )
                    }
                };
                series.push((label, curve));
            }
            let refs: Vec<(&str, Vec<(f64, f64)>)> = series
                .iter()
                .map(|(l, c)| (l.as_str(), c.clone()))
                .collect();
            crate::plot::curve_plot(
                &refs,
                &a.title,
                "environment steps",
                "episode return",
                &a.out,
            )?;
            println!("{} curves: {}", refs.len(), a.out.display());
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
