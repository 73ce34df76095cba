//! The `ncap` command: parses arguments and calls the library; the only
//! logic here is turning flags into the library's validated configurations
//! and printing what the library returns.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// `println!` that returns an error instead of panicking when standard
/// output cannot be written (`> /dev/full`, a full disk); a closed pipe
/// still ends the process quietly (SIGPIPE, set in `main`).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*)
            .map_err(|e| anyhow::anyhow!("writing to standard output: {e}"))?;
    }};
}

/// `print!` that returns an error instead of panicking (see [`outln`]).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*)
            .and_then(|()| std::io::stdout().flush())
            .map_err(|e| anyhow::anyhow!("writing to standard output: {e}"))?;
    }};
}
use clap::{Args, Parser, Subcommand};
use ncap_core::{Init, Sharing, SignConstraint};
use serde::Serialize;
use serde_json::Value;

use crate::eval::{self, EvalConfig};
use crate::policy::{Activation, AnyPolicy, NcapPolicy};
use crate::recording;
use crate::render::{self, GifConfig};
use crate::swimmer::{Start, Task, EPISODE_STEPS};
use crate::train::{self, PolicyConfig, RunOptions};
use crate::weights_file::WeightsFile;

/// NCAP swimmer: simulate, evaluate, transfer, trace, render, train and bake.
#[derive(Debug, Parser)]
#[command(name = "ncap", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
// Parsed once per process: the size difference between variants is irrelevant.
#[allow(clippy::large_enum_variant)]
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
    /// Plot the learning curves of training runs (ES, PPO, DDPG) on one env-steps axis.
    Curves(CurvesArgs),
    /// Grids of training runs over seeds: run, report with confidence intervals, check claims.
    #[command(subcommand)]
    Experiment(ExperimentCommand),
}

/// `ncap experiment …`.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Train every (cell, seed) of the experiment not done yet (resumable, shardable).
    Run(ExperimentRunArgs),
    /// Aggregate what exists: CSV, Markdown and PNG/SVG plots with 95 % bootstrap intervals.
    Report(ExperimentReportArgs),
    /// Check the paper's claims against every experiment's results.
    Claims(ExperimentClaimsArgs),
    /// The navigate results table (fixed law, trained cells, published PPO) from the committed runs.
    NavigateTable(NavigateTableArgs),
}

/// Which results of an experiment.
#[derive(Debug, Args)]
pub struct ExperimentSelect {
    /// The experiment file (experiments/*.json).
    #[arg(value_name = "FILE.json")]
    pub file: PathBuf,
    /// Budget: a name from the file (quick, paper).
    #[arg(long, default_value = "quick")]
    pub budget: String,
    /// Seeds, e.g. 0..10 (end exclusive) or 0,3,7 (default: the file's).
    #[arg(long, value_name = "SEEDS")]
    pub seeds: Option<String>,
    /// Results directory (default results/experiments/NAME).
    #[arg(long, value_name = "DIR")]
    pub results: Option<PathBuf>,
}

/// Arguments of `ncap experiment run`.
#[derive(Debug, Args)]
pub struct ExperimentRunArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub select: ExperimentSelect,
    /// This process's share of the grid, i/k (under MPI each rank takes
    /// its share of that).
    #[arg(long, value_name = "i/k", default_value = "0/1")]
    pub shard: crate::experiment::runner::Shard,
    /// Spread the cells over the ranks of an MPI job (implied when started
    /// by `mpirun`/`srun`). Needs a build with `--features mpi`.
    #[arg(long)]
    pub mpi: bool,
    /// Only these cells, comma-separated (default: every cell).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub cells: Option<Vec<String>>,
    /// Runs at once.
    #[arg(long, value_name = "J", default_value_t = 1)]
    pub jobs: usize,
    /// Threads per run (default: cores ÷ jobs).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `ncap experiment report`.
#[derive(Debug, Args)]
pub struct ExperimentReportArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub select: ExperimentSelect,
    /// Output directory (default RESULTS/BUDGET/report).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Every experiment's results at one budget (`claims`, `navigate-table`).
#[derive(Debug, Args)]
pub struct ExperimentsAt {
    /// Directory of experiment files.
    #[arg(long, value_name = "DIR", default_value = "experiments")]
    pub experiments: PathBuf,
    /// Directory holding each experiment's results as NAME/.
    #[arg(long, value_name = "DIR", default_value = "results/experiments")]
    pub results_root: PathBuf,
    /// Budget.
    #[arg(long, default_value = "quick")]
    pub budget: String,
}

/// Arguments of `ncap experiment claims`.
#[derive(Debug, Args)]
pub struct ExperimentClaimsArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub all: ExperimentsAt,
    /// The registered measures (a claims file).
    #[arg(
        long,
        value_name = "FILE.json",
        default_value = "experiments/claims/paper.json"
    )]
    pub claims: PathBuf,
    /// Output Markdown (default RESULTS_ROOT/claims-BUDGET.md).
    #[arg(long, value_name = "FILE.md")]
    pub out: Option<PathBuf>,
}

/// Arguments of `ncap experiment navigate-table`.
#[derive(Debug, Args)]
pub struct NavigateTableArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub all: ExperimentsAt,
    /// Replace the table between the `navigate-table` markers of these
    /// Markdown files instead of printing it.
    #[arg(long, value_name = "FILE.md", value_delimiter = ',')]
    pub write: Vec<PathBuf>,
}

/// Training algorithms.
#[derive(Debug, Subcommand)]
pub enum TrainCommand {
    /// OpenAI-ES as in the paper (population 256, σ 0.02, Adam lr 0.01, L2 0.005).
    Es(EsArgs),
    /// PPO with Tonic's defaults (segments of 4096 steps, 80 iterations, KL stop 0.015).
    Ppo(PpoArgs),
    /// DDPG with Tonic's defaults (replay 1e6, 50 batches of 100 every 50 steps).
    Ddpg(DdpgArgs),
}

// ---------------------------------------------------------------------------
// Training flags. Every algorithm flag is `Option`al and named like its
// config field, so the flags that were given serialise to exactly the JSON
// object that is laid over the config file (train::config::overlay).

/// Policy choice and switches, shared by every trainer.
#[derive(Debug, Default, Args)]
pub struct PolicyFlags {
    /// Policy to train: ncap, mlp or dense (the circuit's shape densely connected; ES only).
    #[arg(long, value_name = "ncap|mlp|dense")]
    pub policy: Option<PolicyKind>,
    /// NCAP weight sharing.
    #[arg(long, value_name = "shared|unshared")]
    pub sharing: Option<Sharing>,
    /// Sign constraints (NCAP or dense).
    #[arg(long, value_name = "constrained|unconstrained")]
    pub signs: Option<SignConstraint>,
    /// NCAP initialisation.
    #[arg(long, value_name = "constant|uniform")]
    pub init: Option<Init>,
    /// MLP hidden widths, e.g. 64,64.
    #[arg(long, value_name = "W,W")]
    pub hidden: Option<Widths>,
    /// MLP hidden activation.
    #[arg(long, value_name = "tanh|relu")]
    pub activation: Option<Activation>,
}

/// The policy families.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyKind {
    /// The NCAP circuit.
    Ncap,
    /// An MLP.
    Mlp,
    /// The circuit's shape, densely connected (ES only).
    Dense,
}

ncap_core::named!(PolicyKind, "policy", {
    Ncap => "ncap",
    Mlp => "mlp",
    Dense => "dense",
});

/// A finite number (NaN and infinities are refused at the flag, with its name).
fn finite(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("{s} is not a finite number")),
        Err(e) => Err(e.to_string()),
    }
}

/// Layer widths on the command line, e.g. `64,64`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct Widths(pub Vec<usize>);

impl std::str::FromStr for Widths {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        s.split(',')
            .map(|w| {
                w.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("{w:?} is not a layer width"))
            })
            .collect::<Result<_, _>>()
            .map(Widths)
    }
}

impl PolicyFlags {
    fn given(&self) -> bool {
        self.policy.is_some()
            || self.sharing.is_some()
            || self.signs.is_some()
            || self.init.is_some()
            || self.hidden.is_some()
            || self.activation.is_some()
    }

    /// The policy config: `base` (from the config file or the algorithm's
    /// default) with these flags applied. Switching family starts from that
    /// family's defaults (`default_mlp` for MLPs: each algorithm has its own).
    pub fn apply(&self, base: PolicyConfig, default_mlp: PolicyConfig) -> Result<PolicyConfig> {
        let ncap_only = self.sharing.is_some() || self.init.is_some();
        let mlp_flags = self.hidden.is_some() || self.activation.is_some();
        let kind = self.policy.unwrap_or(match base {
            PolicyConfig::Ncap { .. } => PolicyKind::Ncap,
            PolicyConfig::Mlp { .. } => PolicyKind::Mlp,
            PolicyConfig::Dense { .. } => PolicyKind::Dense,
        });
        if kind != PolicyKind::Mlp && mlp_flags {
            bail!("--hidden/--activation apply to --policy mlp only");
        }
        if kind != PolicyKind::Ncap && ncap_only {
            bail!("--sharing/--init apply to --policy ncap only");
        }
        if kind == PolicyKind::Mlp && self.signs.is_some() {
            bail!("--signs applies to --policy ncap or dense only");
        }
        Ok(match kind {
            PolicyKind::Ncap => {
                let (sharing, signs, init) = match base {
                    PolicyConfig::Ncap {
                        sharing,
                        signs,
                        init,
                    } => (sharing, signs, init),
                    _ => (Sharing::Shared, SignConstraint::Constrained, Init::Constant),
                };
                PolicyConfig::Ncap {
                    sharing: self.sharing.unwrap_or(sharing),
                    signs: self.signs.unwrap_or(signs),
                    init: self.init.unwrap_or(init),
                }
            }
            PolicyKind::Dense => {
                let signs = match base {
                    PolicyConfig::Dense { signs } => signs,
                    _ => SignConstraint::Constrained,
                };
                PolicyConfig::Dense {
                    signs: self.signs.unwrap_or(signs),
                }
            }
            PolicyKind::Mlp => {
                let (hidden, activation) = match (base, default_mlp) {
                    (PolicyConfig::Mlp { hidden, activation }, _)
                    | (_, PolicyConfig::Mlp { hidden, activation }) => (hidden, activation),
                    _ => (vec![64, 64], Activation::Tanh),
                };
                PolicyConfig::Mlp {
                    hidden: self.hidden.clone().map_or(hidden, |w| w.0),
                    activation: self.activation.unwrap_or(activation),
                }
            }
        })
    }
}

/// Where a run lives, and how to run it (none of it changes the result).
#[derive(Debug, Args)]
pub struct RunFlags {
    /// JSON config file (fields as in weights.json's provenance.config); flags override it.
    #[arg(long, value_name = "FILE.json")]
    pub config: Option<PathBuf>,
    /// Run directory (weights.json, metrics.csv, checkpoint, learning_curve.png).
    #[arg(long, value_name = "DIR", required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in DIR from its checkpoint (only --threads, --quiet and --mpi may be given).
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<PathBuf>,
    /// Worker threads (default: every core available; never changes the result).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Spread the run over the ranks of an MPI job (ES; implied when started
    /// by `mpirun`/`srun`). Needs a build with `--features mpi`.
    #[arg(long)]
    pub mpi: bool,
}

/// ES settings (`train::EsConfig`).
#[derive(Debug, Args, Serialize)]
pub struct EsFlags {
    /// Joints of the swimmer.
    #[arg(long, value_name = "N")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joints: Option<usize>,
    /// The task: `swim` (default) or `navigate` (NCAP then trains its
    /// steering law with the circuit).
    #[arg(long, value_name = "swim|navigate", value_parser = crate::swimmer::parse_task_flag)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<Task>,
    /// Candidates per generation (even).
    #[arg(long, value_name = "P")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub population: Option<usize>,
    /// Noise standard deviation.
    #[arg(long, value_name = "S", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    /// Adam learning rate.
    #[arg(long, value_name = "L", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lr: Option<f64>,
    /// L2 weight decay.
    #[arg(long, value_name = "W", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l2: Option<f64>,
    /// Budget in generations.
    #[arg(long, value_name = "G", conflicts_with = "env_steps")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generations: Option<usize>,
    /// Budget in training environment steps, e.g. 5e7 (the paper's).
    #[arg(long, value_name = "E", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub env_steps: Option<f64>,
    /// Master seed.
    #[arg(long, value_name = "S")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Control steps per training episode.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode_steps: Option<usize>,
    /// Evaluation episodes of the mean policy per generation.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_episodes: Option<usize>,
}

/// Arguments of `ncap train es`.
#[derive(Debug, Args)]
pub struct EsArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub settings: EsFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunFlags,
}

/// Settings PPO and DDPG share.
#[derive(Debug, Args, Serialize)]
pub struct RlFlags {
    /// Joints of the swimmer.
    #[arg(long, value_name = "N")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joints: Option<usize>,
    /// The task: `swim` (default) or `navigate` (NCAP then trains its
    /// steering law with the circuit).
    #[arg(long, value_name = "swim|navigate", value_parser = crate::swimmer::parse_task_flag)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<Task>,
    /// Budget in environment steps (default 5e6, the paper's).
    #[arg(long, value_name = "E", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub env_steps: Option<f64>,
    /// Master seed.
    #[arg(long, value_name = "S")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Discount factor γ.
    #[arg(long, value_name = "G", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discount: Option<f64>,
    /// Adam learning rate of the actor.
    #[arg(long, value_name = "L", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor_lr: Option<f64>,
    /// Adam learning rate of the critic.
    #[arg(long, value_name = "L", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub critic_lr: Option<f64>,
    /// Critic hidden widths, e.g. 64,64.
    #[arg(long, value_name = "W,W")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub critic_hidden: Option<Widths>,
    /// Critic hidden activation.
    #[arg(long, value_name = "tanh|relu")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub critic_activation: Option<Activation>,
    /// Control steps per episode (the time limit).
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode_steps: Option<usize>,
    /// Environment steps between test evaluations.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epoch_steps: Option<u64>,
    /// Test episodes per evaluation.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub test_episodes: Option<usize>,
    /// The test that draws the curve: tonic (the reference's: its own
    /// continuing episode stream; PPO samples its actions, DDPG is greedy)
    /// or fixed (the mean action on the fixed evaluation episodes).
    #[arg(long, value_name = "tonic|fixed")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub test_protocol: Option<crate::train::rl::TestProtocol>,
}

/// PPO-only settings (`train::rl::PpoConfig`).
#[derive(Debug, Args, Serialize)]
pub struct PpoFlags {
    /// Environment steps per segment (on-policy batch).
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segment: Option<usize>,
    /// Iterations over the full segment per update.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub batch_iterations: Option<usize>,
    /// GAE λ.
    #[arg(long, value_name = "L", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trace_decay: Option<f64>,
    /// Ratio clip ε.
    #[arg(long, value_name = "E", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_clip: Option<f64>,
    /// Approximate KL above which the actor stops for this update.
    #[arg(long, value_name = "K", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kl_threshold: Option<f64>,
    /// Fixed Gaussian action noise σ of the NCAP actor.
    #[arg(long, value_name = "S", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ncap_action_noise: Option<f64>,
    /// An MLP actor's σ head: softplus (Tonic's, σ₀ = ln 2) or exp (this
    /// project's before the correction, σ₀ = --mlp-scale-init).
    #[arg(long, value_name = "softplus|exp")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlp_scale_head: Option<crate::train::rl::gaussian::ScaleHead>,
    /// The exp head's initial σ.
    #[arg(long, value_name = "S", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlp_scale_init: Option<f64>,
    /// The softplus head's initial log_scale (Tonic's 0).
    #[arg(long, value_name = "L", value_parser = finite, allow_hyphen_values = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlp_log_scale_init: Option<f64>,
}

/// Arguments of `ncap train ppo`.
#[derive(Debug, Args)]
pub struct PpoArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub common: RlFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub settings: PpoFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunFlags,
}

/// DDPG-only settings (`train::rl::DdpgConfig`).
#[derive(Debug, Args, Serialize)]
pub struct DdpgFlags {
    /// Replay buffer capacity (transitions).
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay_size: Option<usize>,
    /// Transitions per batch.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub batch_size: Option<usize>,
    /// Batches per update.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub batch_iterations: Option<usize>,
    /// Environment steps before the first update.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps_before_batches: Option<u64>,
    /// Environment steps between updates.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps_between_batches: Option<u64>,
    /// Polyak coefficient τ of the target networks.
    #[arg(long, value_name = "T", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_coeff: Option<f64>,
    /// Gaussian exploration noise σ.
    #[arg(long, value_name = "S", value_parser = finite)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exploration_noise: Option<f64>,
    /// Uniformly random actions for this many steps first.
    #[arg(long, value_name = "K")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub random_steps: Option<u64>,
}

/// Arguments of `ncap train ddpg`.
#[derive(Debug, Args)]
pub struct DdpgArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub common: RlFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub settings: DdpgFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunFlags,
}

/// Serialise flag structs into one JSON object of the given fields.
fn flags_json(parts: &[Value]) -> Value {
    let mut out = serde_json::Map::new();
    for p in parts {
        if let Value::Object(m) = p {
            out.extend(m.clone());
        }
    }
    Value::Object(out)
}

/// A trainer's configuration from its defaults, the `--config` file and the
/// given flags (flags win); `default_mlp` is what `--policy mlp` starts from.
fn build_config<C>(
    run: &RunFlags,
    flags: Value,
    policy: &PolicyFlags,
    default_mlp: PolicyConfig,
) -> Result<C>
where
    C: Default + Serialize + serde::de::DeserializeOwned,
{
    // A config file may omit fields: every config type fills them with
    // its defaults (`#[serde(default)]`).
    let base: C = match &run.config {
        Some(p) => {
            let text = crate::files::read_text(p, crate::files::CONFIG_LIMIT)
                .with_context(|| format!("--config {}", p.display()))?;
            train::config::overlay(
                serde_json::from_str::<Value>(&text)
                    .with_context(|| format!("--config {}: not JSON", p.display()))?,
                Value::Object(Default::default()),
            )
            .map_err(|e| anyhow::anyhow!("--config {}: {e}", p.display()))?
        }
        None => C::default(),
    };
    let mut value = serde_json::to_value(&base)?;
    if policy.given() {
        let current: PolicyConfig = serde_json::from_value(value["policy"].take())?;
        value["policy"] = serde_json::to_value(policy.apply(current, default_mlp)?)?;
    }
    train::config::overlay(value, flags).map_err(|e| anyhow::anyhow!("{e}"))
}

fn run_options(run: &RunFlags) -> Result<RunOptions> {
    Ok(RunOptions {
        threads: threads(run.threads)?,
        progress: !run.quiet,
        ranks: crate::ranks::Ranks::LOCAL,
        curve: Some(crate::plot::learning_curve),
    })
}

/// `--resume DIR` takes its configuration from the checkpoint.
fn refuse_settings_on_resume(
    dir: &Path,
    run: &RunFlags,
    flags: &Value,
    policy: &PolicyFlags,
) -> Result<()> {
    let given = run.config.is_some()
        || run.out.is_some()
        || policy.given()
        || flags.as_object().is_some_and(|m| !m.is_empty());
    if given {
        bail!(
            "--resume {}: the run's configuration is in its checkpoint; only --threads, --quiet and --mpi may be given",
            dir.display()
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Running policies.

/// Arguments of `ncap curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Run directories (each with metrics.csv and weights.json).
    #[arg(required = true, value_name = "RUN_DIR")]
    pub runs: Vec<PathBuf>,
    /// Output image (PNG, or SVG by the extension with --log-x).
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Plot title.
    #[arg(
        long,
        default_value = "swimmer: test return of the deterministic policy"
    )]
    pub title: String,
    /// Logarithmic env-steps axis (for budgets of different orders; step 0 is left out).
    #[arg(long)]
    pub log_x: bool,
}

/// Arguments of `ncap hil`.
#[derive(Debug, Args)]
pub struct HilArgs {
    /// The board (scripts/boards.tsv: m0, m3, m4f, m7, m33, m55): its QEMU
    /// machine runs the firmware.
    #[arg(long, value_name = "BOARD", default_value = "m4f")]
    pub board: String,
    /// The firmware server ELF (default: the board's `server`, or
    /// `server_nav` for the navigate task, built by `scripts/firmware.sh
    /// BOARD build --release`).
    #[arg(long, value_name = "ELF")]
    pub firmware: Option<PathBuf>,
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
    /// The task (default: the weights file's); `navigate` sends `to_target`
    /// to the firmware every step.
    #[arg(long, value_name = "swim|navigate", value_parser = crate::swimmer::parse_task_flag)]
    pub task: Option<Task>,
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

/// Arguments of `ncap bake`.
#[derive(Debug, Args)]
pub struct BakeArgs {
    /// The weights file.
    pub weights: PathBuf,
    /// Output Rust file.
    #[arg(long, value_name = "FILE.rs")]
    pub out: PathBuf,
    /// Module capacity of the emitted `WEIGHTS` constant.
    #[arg(long, default_value_t = crate::bake::DEFAULT_CAPACITY)]
    pub capacity: usize,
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

/// Which controller to run, on which task.
#[derive(Debug, Args)]
pub struct PolicyArgs {
    /// Weights file (weights.json); without it, NCAP at its initial weights
    /// (to navigate: with its turn and speed inputs and the fixed steering law).
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// The task: `swim` (the paper's) or `navigate` (the Control Suite's
    /// target reaching: `swimmer6` is `--task navigate --joints 5`,
    /// `swimmer15` is `--joints 14`). Default: the weights file's, or swim.
    #[arg(long, value_name = "swim|navigate", value_parser = crate::swimmer::parse_task_flag)]
    pub task: Option<Task>,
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
    crate::joints::Joints::new(n)
        .map(crate::joints::Joints::get)
        .map_err(|e| anyhow::anyhow!("{arg} {n}: {e}"))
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

/// Load the policy and its task: from a weights file (whose task `task`
/// must match if given), or NCAP's initial controller for `task` at `joints`.
pub fn load_policy(
    weights: Option<&Path>,
    joints: Option<usize>,
    task: Option<Task>,
) -> Result<(AnyPolicy, usize, Task)> {
    match weights {
        Some(path) => {
            let (file, policy) = WeightsFile::load(path)?;
            if let Some(t) = task.filter(|t| *t != file.task) {
                bail!(
                    "--task {t}: {} was made for the {} task",
                    path.display(),
                    file.task
                );
            }
            let joints = match joints {
                Some(n) => check_joints(n, "--joints")?,
                None => file.joints,
            };
            Ok((policy, joints, file.task))
        }
        None => {
            let n = check_joints(joints.unwrap_or(5), "--joints")?;
            let task = task.unwrap_or_default();
            let policy = match task {
                Task::Swim => NcapPolicy::swim(n)?,
                Task::Navigate => NcapPolicy::navigate(n)?,
            };
            Ok((AnyPolicy::Ncap(policy), n, task))
        }
    }
}

fn threads(t: Option<usize>) -> Result<usize> {
    match t {
        Some(0) => bail!("--threads 0: need at least one thread"),
        Some(t) if t > crate::limits::MAX_THREADS => {
            bail!("--threads {t}: at most {}", crate::limits::MAX_THREADS)
        }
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

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

fn print_summary(s: &train::TrainSummary) -> Result<()> {
    outln!(
        "trained {} ({} env steps): final test return {:.3}; outputs in {}",
        s.progress,
        s.env_steps,
        s.final_return,
        s.dir.display()
    );
    Ok(())
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    let session = mpi_session(&cli.command)?;
    let ranks = session
        .as_ref()
        .map_or(crate::ranks::Ranks::LOCAL, |s| s.ranks());
    let result = dispatch(cli, ranks);
    if let (Err(e), Some(s)) = (&result, &session) {
        if ranks.size() > 1 {
            // The other ranks may be waiting for this one in a collective:
            // end the whole job rather than let them wait forever.
            eprintln!(
                "error (MPI rank {} of {}): {e:#}",
                ranks.rank(),
                ranks.size()
            );
            s.abort(1);
        }
    }
    result
}

/// Join an MPI job for the commands that can be spread over one (`train
/// es`, `experiment run`) when `--mpi` is given or an MPI launcher started
/// us; refuse the trainers that cannot.
fn mpi_session(command: &Command) -> Result<Option<crate::ranks::Session>> {
    let launched = crate::ranks::launched_by_mpi();
    let (wants, allowed) = match command {
        Command::Train(TrainCommand::Es(a)) => (a.run.mpi, true),
        Command::Train(TrainCommand::Ppo(a)) => (a.run.mpi, false),
        Command::Train(TrainCommand::Ddpg(a)) => (a.run.mpi, false),
        Command::Experiment(ExperimentCommand::Run(a)) => (a.mpi, true),
        _ => (false, true),
    };
    if !allowed && (wants || launched) {
        bail!("PPO and DDPG train in one process; MPI spreads ES runs (`train es`) and experiment grids (`experiment run`)");
    }
    if !(wants || launched) || !allowed {
        return Ok(None);
    }
    Ok(Some(crate::ranks::Session::start()?))
}

fn dispatch(cli: Cli, ranks: crate::ranks::Ranks) -> Result<()> {
    match cli.command {
        Command::Eval(a) => eval_cmd(a),
        Command::Transfer(a) => transfer_cmd(a),
        Command::Trace(a) => {
            let e = &a.episode;
            let (policy, joints, task) =
                load_policy(e.policy.weights.as_deref(), e.joints, e.policy.task)?;
            let rec =
                recording::record(&policy, joints, task, start(e.seed, e.zero_state), a.steps)?;
            crate::atomic::write(&a.out, crate::trace::csv(&rec).as_bytes())
                .with_context(|| format!("--out {}", a.out.display()))?;
            outln!(
                "{} steps, return {:.3}: {}",
                rec.steps.len(),
                rec.episode_return,
                a.out.display()
            );
            Ok(())
        }
        Command::Render(a) => render_cmd(a),
        Command::Train(TrainCommand::Es(a)) => train_cmd(
            es_budget(&a.settings)?,
            &a.policy,
            &a.run,
            ranks,
            PolicyConfig::mlp(&[64, 64], Activation::Tanh),
            train::EsConfig::validated,
            train::train,
            train::resume,
        ),
        Command::Train(TrainCommand::Ppo(a)) => train_cmd(
            flags_json(&[
                serde_json::to_value(&a.common)?,
                serde_json::to_value(&a.settings)?,
            ]),
            &a.policy,
            &a.run,
            ranks,
            PolicyConfig::mlp(&[64, 64], Activation::Tanh),
            train::rl::PpoConfig::validated,
            train::rl::ppo::train,
            train::rl::ppo::resume,
        ),
        Command::Train(TrainCommand::Ddpg(a)) => train_cmd(
            flags_json(&[
                serde_json::to_value(&a.common)?,
                serde_json::to_value(&a.settings)?,
            ]),
            &a.policy,
            &a.run,
            ranks,
            PolicyConfig::mlp(&[256, 256], Activation::Relu),
            train::rl::DdpgConfig::validated,
            train::rl::ddpg::train,
            train::rl::ddpg::resume,
        ),
        Command::Bake(a) => {
            let baked = crate::bake::bake_file(&a.weights, &a.out, a.capacity)?;
            outln!(
                "baked {} ({} joints) into {}",
                a.weights.display(),
                baked.joints,
                a.out.display()
            );
            Ok(())
        }
        Command::Hil(a) => hil_cmd(a),
        Command::Curves(a) => {
            let runs = a
                .runs
                .iter()
                .map(|d| crate::curves::load(d))
                .collect::<Result<Vec<_>, _>>()?;
            crate::curves::plot(&runs, &a.title, a.log_x, &a.out)?;
            outln!("{} curves: {}", runs.len(), a.out.display());
            Ok(())
        }
        Command::Experiment(c) => experiment_cmd(c, ranks),
        Command::Mjcf(a) => {
            let n = check_joints(a.joints, "--joints")?;
            let xml = crate::swimmer::mjcf::swimmer_xml(n)
                .with_context(|| format!("--joints {n}: no swimmer of that size"))?;
            // Compile it, so a file we hand out is one MuJoCo accepts.
            crate::mujoco::Model::from_xml(&xml)?;
            match &a.out {
                Some(p) => crate::atomic::write(p, xml.as_bytes())
                    .with_context(|| format!("--out {}", p.display()))?,
                None => out!("{xml}"),
            }
            Ok(())
        }
    }
}

/// A trainer's command: resume `--resume DIR` (no settings allowed), or
/// build the config from defaults, `--config` and flags (`flags`,
/// `policy`; `--policy mlp` starts from `default_mlp`), validate it, and
/// train into `--out DIR`.
#[allow(clippy::too_many_arguments)]
fn train_cmd<C>(
    flags: Value,
    policy: &PolicyFlags,
    run: &RunFlags,
    ranks: crate::ranks::Ranks,
    default_mlp: PolicyConfig,
    validated: fn(C) -> Result<train::config::Valid<C>, train::ConfigError>,
    fresh: fn(
        train::config::Valid<C>,
        &Path,
        String,
        &RunOptions,
    ) -> Result<train::TrainSummary, train::TrainError>,
    resume: fn(&Path, &RunOptions) -> Result<train::TrainSummary, train::TrainError>,
) -> Result<()>
where
    C: Default + Serialize + serde::de::DeserializeOwned,
{
    let opts = RunOptions {
        ranks,
        curve: Some(crate::plot::learning_curve),
        ..run_options(run)?
    };
    let summary = match &run.resume {
        Some(dir) => {
            refuse_settings_on_resume(dir, run, &flags, policy)?;
            resume(dir, &opts)?
        }
        None => {
            let config = validated(build_config(run, flags, policy, default_mlp)?)?;
            let out = run.out.clone().context("--out DIR is required")?;
            fresh(config, &out, command_line(), &opts)?
        }
    };
    if ranks.is_root() {
        print_summary(&summary)?;
    }
    Ok(())
}

/// ES budget flags: `--generations` and `--env-steps` each clear the other.
fn es_budget(f: &EsFlags) -> Result<Value> {
    let mut v = serde_json::to_value(f)?;
    if f.generations.is_some() {
        v["env_steps"] = Value::Null;
    }
    if f.env_steps.is_some() {
        v["generations"] = Value::Null;
    }
    Ok(v)
}

fn eval_cmd(a: EvalArgs) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes 0: need at least one episode");
    }
    let (policy, joints, task) = load_policy(a.policy.weights.as_deref(), a.joints, a.policy.task)?;
    let config = EvalConfig {
        episodes: a.episodes,
        seed: a.seed,
        zero_state: a.zero_state,
        steps: a.steps,
        threads: threads(a.threads)?,
        task,
    };
    let report = eval::evaluate(&policy, joints, &config)?;
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    for (k, r) in report.returns.iter().enumerate() {
        let label = if a.zero_state {
            "zero".to_string()
        } else {
            format!("seed {}", a.seed + k as u64)
        };
        outln!("episode {k:>3} ({label}): return {r:.3}");
    }
    outln!(
        "N = {joints}, {task}: mean return {:.3} ± {:.3} (std) over {} episodes",
        report.mean_return,
        report.std_return,
        a.episodes
    );
    Ok(())
}

fn transfer_cmd(a: TransferArgs) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes 0: need at least one episode");
    }
    let list = parse_joint_list(&a.joints)?;
    let (policy, trained, task) = load_policy(a.policy.weights.as_deref(), None, a.policy.task)?;
    let config = EvalConfig {
        episodes: a.episodes,
        seed: a.seed,
        zero_state: a.zero_state,
        steps: EPISODE_STEPS,
        threads: threads(a.threads)?,
        task,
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
        outln!("{out}");
        return Ok(());
    }
    outln!("{:>6} {:>12} {:>10}", "joints", "mean return", "std");
    for r in &rows {
        let mark = match (&a.policy.weights, r.joints == trained) {
            (Some(_), true) => "  (trained on)",
            (None, true) => "  (standard body)",
            _ => "",
        };
        outln!(
            "{:>6} {:>12.3} {:>10.3}{mark}",
            r.joints,
            r.mean_return,
            r.std_return
        );
    }
    outln!("plot: {}", a.plot.display());
    Ok(())
}

fn render_cmd(a: RenderArgs) -> Result<()> {
    let e = &a.episode;
    if a.size < 64 {
        bail!("--size {}: frames need at least 64 pixels", a.size);
    }
    let (policy, joints, task) = load_policy(e.policy.weights.as_deref(), e.joints, e.policy.task)?;
    let rec = recording::record(&policy, joints, task, start(e.seed, e.zero_state), a.steps)?;
    let config = GifConfig {
        size: a.size,
        ..GifConfig::default()
    };
    render::gif(&rec, &config, &a.out)?;
    let stem = a
        .out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let activity = a
        .activity
        .clone()
        .unwrap_or_else(|| a.out.with_file_name(format!("{stem}-activity.png")));
    render::activity_png(&rec, &activity)?;
    outln!(
        "{} steps, return {:.3}: {} and {}",
        rec.steps.len(),
        rec.episode_return,
        a.out.display(),
        activity.display()
    );
    if rec.target.is_some() && rec.steps.iter().any(|s| s.commands.is_some()) {
        let steering = a.out.with_file_name(format!("{stem}-steering.png"));
        render::steering_png(&rec, &steering)?;
        outln!(
            "steering (bearing, distance, commands): {}",
            steering.display()
        );
    }
    Ok(())
}

fn hil_cmd(a: HilArgs) -> Result<()> {
    let board = crate::board::Board::named(&a.board)?;
    let (policy, joints, task) = load_policy(Some(&a.weights), a.joints, a.task)?;
    // The navigate task needs a firmware with a steering law: by default
    // the board's `server_nav` (the baked navigator).
    let server = match task {
        Task::Swim => "server",
        Task::Navigate => "server_nav",
    };
    let elf = a
        .firmware
        .unwrap_or_else(|| board.release_dir().join(server));
    let report = crate::hil::compare(
        board,
        &elf,
        &policy,
        joints,
        task,
        start(a.seed, a.zero_state),
        a.steps,
    )
    .map_err(|e| {
        // A firmware without a steering law starts and then fails the first
        // navigate step: only that failure gets the hint, not a missing
        // file or a refused weights file.
        let stepping = matches!(e, crate::hil::HilRunError::Episode(_));
        if task == Task::Navigate && stepping {
            anyhow::Error::new(e).context(format!(
                "{}: navigating needs a firmware with a steering law (server_nav, baked from the navigator's weights)",
                elf.display()
            ))
        } else {
            anyhow::Error::new(e).context(elf.display().to_string())
        }
    })?;
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
    } else {
        outln!(
            "firmware in the loop on {} ({}), N = {joints}, {} control steps ({:.2} s)",
            board.name,
            board.machine,
            a.steps,
            report.seconds
        );
        outln!(
            "  return, actions from the firmware in QEMU: {:.6}",
            report.firmware_return
        );
        outln!(
            "  return, host-only ncap-core:               {:.6}",
            report.host_return
        );
        outln!(
            "  {}",
            if report.returns_equal && report.actions_identical {
                "bit-identical: every action and the return"
            } else {
                "DIFFERENT"
            }
        );
    }
    if !report.clean_exit {
        bail!("the firmware did not exit cleanly");
    }
    if !(report.returns_equal && report.actions_identical) {
        bail!("firmware and host disagree");
    }
    Ok(())
}

/// The experiment, its seeds and its results directory.
fn experiment_selection(
    s: &ExperimentSelect,
) -> Result<(crate::experiment::Experiment, Vec<u64>, PathBuf)> {
    let exp = crate::experiment::Experiment::read(&s.file)?;
    if !exp.budgets.contains_key(&s.budget) {
        bail!(
            "--budget {}: {} has budgets {:?}",
            s.budget,
            s.file.display(),
            exp.budgets.keys().collect::<Vec<_>>()
        );
    }
    // A cell whose runs are another grid's is read only if that grid,
    // beside this file, configures it identically.
    exp.check_shared(s.file.parent().unwrap_or(Path::new("")), &s.budget)?;
    let seeds = match &s.seeds {
        Some(t) => crate::experiment::parse_seeds(t).map_err(|e| anyhow::anyhow!("--seeds {e}"))?,
        None => exp.seed_list(None),
    };
    let results = s
        .results
        .clone()
        .unwrap_or_else(|| Path::new("results/experiments").join(&exp.name));
    Ok((exp, seeds, results))
}

fn experiment_cmd(c: ExperimentCommand, ranks: crate::ranks::Ranks) -> Result<()> {
    use crate::experiment::{claims, navigate_table, report, runner};
    match c {
        ExperimentCommand::Run(a) => {
            let (exp, seeds, results) = experiment_selection(&a.select)?;
            if a.jobs == 0 {
                bail!("--jobs 0: need at least one");
            }
            let threads = match a.threads {
                Some(t) => threads(Some(t))?,
                None => (crate::parallel::available_threads() / a.jobs).max(1),
            };
            // Under MPI each rank is a shard of this process's shard.
            let shard = a
                .shard
                .split(ranks.rank(), ranks.size())
                .map_err(|e| anyhow::anyhow!("--shard: {e}"))?;
            let grid = runner::RunGrid {
                budget: a.select.budget.clone(),
                seeds,
                shard,
                jobs: a.jobs,
                threads,
                results: results.clone(),
                progress: !a.quiet,
                command: command_line(),
                cells: a.cells.clone(),
            };
            let s = runner::run(&exp, &grid)?;
            outln!(
                "{}: {} runs in this shard: {} were done, {} trained now, {} held by another process; results in {}",
                exp.name,
                s.items,
                s.already_done,
                s.trained,
                s.busy,
                results.join(&a.select.budget).display()
            );
        }
        ExperimentCommand::Report(a) => {
            let (exp, seeds, results) = experiment_selection(&a.select)?;
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| results.join(&a.select.budget).join("report"));
            let r = report::gather(&exp, &a.select.budget, &seeds, &results)?;
            let file = a.select.file.display();
            let commands = vec![
                format!("ncap experiment run {file} --budget {}", a.select.budget),
                format!("ncap experiment report {file} --budget {}", a.select.budget),
            ];
            let written = report::write(&r, &out, &commands)?;
            for c in &r.cells {
                outln!(
                    "{:<24} {}/{} seeds done; final {}",
                    c.label,
                    c.seeds.len(),
                    seeds.len(),
                    c.final_return.show()
                );
            }
            outln!("{} files in {}", written.len(), out.display());
        }
        ExperimentCommand::Claims(a) => {
            let mut reports = claims::Reports::new();
            let mut files: Vec<PathBuf> = std::fs::read_dir(&a.all.experiments)
                .with_context(|| format!("--experiments {}", a.all.experiments.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect();
            files.sort();
            for f in &files {
                let exp = crate::experiment::Experiment::read(f)?;
                if !exp.budgets.contains_key(&a.all.budget) {
                    continue;
                }
                exp.check_shared(&a.all.experiments, &a.all.budget)?;
                let seeds = exp.seed_list(None);
                let r = report::gather(
                    &exp,
                    &a.all.budget,
                    &seeds,
                    &a.all.results_root.join(&exp.name),
                )?;
                if reports.insert(exp.name.clone(), r).is_some() {
                    bail!(
                        "{}: another grid file in {} is also named {:?}; a claim could read either",
                        f.display(),
                        a.all.experiments.display(),
                        exp.name
                    );
                }
            }
            let registered = claims::Registered::read(&a.claims)?;
            if !a.all.results_root.is_dir() {
                anyhow::bail!(
                    "--results-root {}: not a directory",
                    a.all.results_root.display()
                );
            }
            let checked = claims::check(&registered, &reports);
            let out = a.out.clone().unwrap_or_else(|| {
                a.all
                    .results_root
                    .join(format!("claims-{}.md", a.all.budget))
            });
            let commands = vec![format!(
                "ncap experiment claims --budget {} --claims {} --out {}",
                a.all.budget,
                a.claims.display(),
                out.display()
            )];
            crate::atomic::write(
                &out,
                claims::markdown(&registered, &checked, &a.all.budget, &commands).as_bytes(),
            )
            .with_context(|| format!("--out {}", out.display()))?;
            for c in &checked {
                outln!("{} {:?}: {}", c.id, c.verdict, c.claim);
            }
            outln!("claims: {}", out.display());
        }
        ExperimentCommand::NavigateTable(a) => {
            let table =
                navigate_table::table(&a.all.experiments, &a.all.results_root, &a.all.budget)?;
            if a.write.is_empty() {
                outln!("{table}");
            }
            // Every file is checked before any is written, and all are
            // written as one change, so a file without the markers (or one
            // that cannot be written) leaves all of them as they were.
            let mut updated = Vec::new();
            for doc in &a.write {
                let text = crate::files::read_text(doc, crate::files::RESULT_LIMIT)
                    .with_context(|| format!("--write {}", doc.display()))?;
                let new = navigate_table::replace(&text, &table).with_context(|| {
                    format!(
                        "--write {}: no `{}` … `{}` markers, each on a line of its own",
                        doc.display(),
                        navigate_table::START,
                        navigate_table::END
                    )
                })?;
                updated.push((doc.as_path(), new));
            }
            let files: Vec<(&std::path::Path, &[u8])> =
                updated.iter().map(|(d, t)| (*d, t.as_bytes())).collect();
            crate::atomic::write_all(&files).context("--write")?;
            for (doc, _) in &updated {
                outln!("updated {}", doc.display());
            }
        }
    }
    Ok(())
}
