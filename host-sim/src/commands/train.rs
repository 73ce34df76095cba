//! Training: `train es`, `train ppo` and `train ddpg`. Each trainer's
//! settings are flags generated from its config's table
//! ([`crate::train::flags`]), so a setting's name is written once; the
//! config is the one layering of defaults, `--config` file and flags
//! ([`crate::train::config::layered`]) that the experiment runner uses too.

use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use ncap_core::{Init, Sharing, SignConstraint};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

use super::{command_line, say, threads, Out};
use crate::policy::Activation;
use crate::train::config::{layered, layered_json, typed};
use crate::train::family::Switches;
use crate::train::flags::{Flag, FlagValue};
use crate::train::trainer::{self, Trainer};
use crate::train::{self, PolicyConfig, RunOptions};

/// Generates [`TrainCommand`] (one subcommand per trainer) and its
/// dispatch from the list of trainers ([`ncap_train::trainers!`]).
macro_rules! train_commands {
    ($($(#[$doc:meta])* $name:ident($trainer:ty) = $kind:literal,)+) => {
        /// Training algorithms.
        #[derive(Debug, Subcommand)]
        pub enum TrainCommand {
            $(
                $(#[$doc])*
                #[command(name = $kind, about = <$trainer as Trainer>::ABOUT)]
                $name(TrainArgs<$trainer>),
            )+
        }

        /// `ncap train …`: resume `--resume DIR` (no settings allowed), or
        /// build the config from defaults, `--config` and flags, validate
        /// it, and train into `--out DIR`.
        pub fn train(c: &TrainCommand, ranks: crate::ranks::Ranks, out: Out) -> Result<()> {
            match c {
                $(TrainCommand::$name(a) => run_trainer::<$trainer>(a, ranks, out),)+
            }
        }

        /// Whether `--mpi` was given to this trainer.
        pub fn wants_mpi(c: &TrainCommand) -> bool {
            match c {
                $(TrainCommand::$name(a) => a.run.mpi,)+
            }
        }

        /// Whether this trainer spreads one run over MPI ranks.
        pub fn spreads_over_mpi(c: &TrainCommand) -> bool {
            match c {
                $(TrainCommand::$name(_) => <$trainer as Trainer>::MPI,)+
            }
        }

        /// The trainers that spread a run over MPI ranks, by name.
        pub fn mpi_trainers() -> Vec<&'static str> {
            let mut names = Vec::new();
            $(if <$trainer as Trainer>::MPI {
                names.push($kind);
            })+
            names
        }
    };
}

ncap_train::trainers!(train_commands);

/// Arguments of `ncap train …`: the trainer's settings, the policy, the run.
#[derive(Debug, Args)]
pub struct TrainArgs<T: Tables> {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub settings: Settings<T>,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub policy: PolicyFlags,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub run: RunFlags,
}

/// A trainer as the command takes it: its flags come from its
/// [`Trainer::FLAGS`] tables.
pub trait Tables: Trainer + std::fmt::Debug + Send + Sync + 'static {}

impl<T: Trainer + std::fmt::Debug + Send + Sync + 'static> Tables for T {}

/// The settings flags that were given, as the JSON object laid over the
/// config (field names, each flag's [`Flag::clears`] set to null).
#[derive(Debug)]
pub struct Settings<T> {
    /// The given fields.
    pub given: Map<String, Value>,
    _tables: PhantomData<T>,
}

fn flags_of<T: Tables>() -> impl Iterator<Item = &'static Flag> {
    T::FLAGS.iter().flat_map(|t| t.iter())
}

/// One table entry as a flag.
fn to_arg(f: &'static Flag, all: impl Iterator<Item = &'static Flag>) -> clap::Arg {
    let mut arg = clap::Arg::new(f.name)
        .long(f.name)
        .value_name(f.value_name)
        .help(f.help)
        .action(clap::ArgAction::Set)
        .value_parser(move |s: &str| f.parse(s));
    if matches!(f.value, FlagValue::SignedNumber) {
        arg = arg.allow_hyphen_values(true);
    }
    if let Some(other) = f
        .clears
        .and_then(|c| all.into_iter().find(|g| g.field() == c))
    {
        arg = arg.conflicts_with(other.name);
    }
    arg
}

impl<T: Tables> clap::Args for Settings<T> {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        flags_of::<T>().fold(cmd, |cmd, f| cmd.arg(to_arg(f, flags_of::<T>())))
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

impl<T: Tables> clap::FromArgMatches for Settings<T> {
    fn from_arg_matches(m: &clap::ArgMatches) -> Result<Self, clap::Error> {
        let mut s = Settings {
            given: Map::new(),
            _tables: PhantomData,
        };
        s.update_from_arg_matches(m)?;
        Ok(s)
    }
    fn update_from_arg_matches(&mut self, m: &clap::ArgMatches) -> Result<(), clap::Error> {
        let given =
            flags_of::<T>().filter_map(|f| m.get_one::<Value>(f.name).map(|v| (f, v.clone())));
        self.given.extend(Flag::given(given));
        Ok(())
    }
}

/// Policy choice and switches, shared by every trainer.
#[derive(Debug, Default, Args)]
pub struct PolicyFlags {
    /// Policy family to train (ES trains every family; PPO and DDPG those with a differentiable form).
    #[arg(long, value_name = <PolicyKind as ncap_core::Named>::names_str())]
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

/// Generates [`PolicyKind`] from the list of families.
macro_rules! policy_kind {
    ($($(#[$doc:meta])* $family:ident($policy:ty) = $kind:literal,)+) => {
        /// The policy families, as `--policy` names them.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum PolicyKind {
            $($(#[$doc])* $family,)+
        }

        ncap_core::named!(PolicyKind, "policy", { $($family => $kind,)+ });
    };
}

ncap_sim::policy_families!(policy_kind);

/// Layer widths on the command line, e.g. `64,64`.
#[derive(Debug, Clone, PartialEq, Eq)]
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
    /// Whether any policy flag was given.
    pub fn given(&self) -> bool {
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
        let switches = Switches {
            sharing: self.sharing,
            signs: self.signs,
            init: self.init,
            hidden: self.hidden.clone().map(|w| w.0),
            activation: self.activation,
        };
        let kind = self.policy.map(ncap_core::Named::name);
        PolicyConfig::choose(kind, base, &[default_mlp], &switches).map_err(anyhow::Error::msg)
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

fn run_trainer<T: Tables>(a: &TrainArgs<T>, ranks: crate::ranks::Ranks, out: Out) -> Result<()> {
    let opts = RunOptions {
        threads: threads(a.run.threads)?,
        progress: !a.run.quiet,
        ranks,
        curve: Some(crate::plot::learning_curve),
        // `ncap train` trains one run (over MPI ranks, the clock itself
        // stops counting CPU: the other ranks' time is not here).
        sole_run: true,
    };
    let summary = match &a.run.resume {
        Some(dir) => {
            refuse_settings_on_resume(dir, a)?;
            trainer::resume::<T>(dir, &opts)?
        }
        None => {
            let config: T::Config = config(a, T::default_mlp())?;
            let dir = a.run.out.clone().context("--out DIR is required")?;
            trainer::train::<T>(T::validated(config)?, &dir, command_line(), &opts)?
        }
    };
    if ranks.is_root() {
        print_summary(&summary, out)?;
    }
    Ok(())
}

/// The trainer's configuration: its defaults, the `--config` file, the
/// policy flags (switching family starts from that family's defaults;
/// `default_mlp` for MLPs), then the settings flags, later winning.
pub fn config<T: Tables, C>(a: &TrainArgs<T>, default_mlp: PolicyConfig) -> Result<C>
where
    C: Default + Serialize + DeserializeOwned,
{
    let mut layers = Vec::new();
    // The defaults with the file laid over them, if there is one.
    let mut base = None;
    if let Some(p) = &a.run.config {
        let label = || format!("--config {}", p.display());
        let text = crate::files::read_text(p, crate::files::CONFIG_LIMIT).with_context(label)?;
        let file: Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", label()))?;
        // The file's own mistakes are named as the file's.
        let named = |e: String| anyhow::anyhow!("{}: {e}", label());
        let merged = layered_json::<C>(&[&file]).map_err(named)?;
        typed::<C>(merged.clone()).map_err(named)?;
        base = Some(merged);
        layers.push(file);
    }
    if a.policy.given() {
        let mut value = match base {
            Some(v) => v,
            None => layered_json::<C>(&[]).map_err(|e| anyhow::anyhow!("{e}"))?,
        };
        let current: PolicyConfig =
            typed(value["policy"].take()).map_err(|e| anyhow::anyhow!("policy: {e}"))?;
        let policy = a.policy.apply(current, default_mlp)?;
        layers.push(serde_json::json!({ "policy": policy }));
    }
    layers.push(Value::Object(a.settings.given.clone()));
    layered(&layers.iter().collect::<Vec<_>>()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// `--resume DIR` takes its configuration from the checkpoint.
fn refuse_settings_on_resume<T: Tables>(dir: &Path, a: &TrainArgs<T>) -> Result<()> {
    let given = a.run.config.is_some()
        || a.run.out.is_some()
        || a.policy.given()
        || !a.settings.given.is_empty();
    if given {
        bail!(
            "--resume {}: the run's configuration is in its checkpoint; only --threads, --quiet and --mpi may be given",
            dir.display()
        );
    }
    Ok(())
}

fn print_summary(s: &train::TrainSummary, out: Out) -> Result<()> {
    if let Some(m) = &s.mpi {
        say!(
            out,
            "MPI: {} ranks, {:.4} s per generation, {:.0} env steps/s; per generation {:.4} s waiting for the slowest rank, {:.6} s exchanging returns",
            m.ranks,
            m.seconds_per_generation,
            m.env_steps_per_second,
            m.waiting_per_generation,
            m.exchanging_per_generation,
        );
    }
    say!(
        out,
        "trained {} ({} env steps): final test return {:.3}; outputs in {}",
        s.progress,
        s.env_steps,
        s.final_return,
        s.dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Line {
        #[command(subcommand)]
        train: TrainCommand,
    }

    fn parse(args: &str) -> TrainCommand {
        Line::try_parse_from(std::iter::once("train").chain(args.split_whitespace()))
            .unwrap_or_else(|e| panic!("{args}: {e}"))
            .train
    }

    fn ddpg(args: &str) -> train::rl::DdpgConfig {
        let TrainCommand::Ddpg(a) = parse(args) else {
            unreachable!()
        };
        config(&a, PolicyConfig::mlp(&[256, 256], Activation::Relu)).unwrap()
    }

    #[test]
    fn flags_win_over_the_file_and_the_file_over_the_defaults() {
        let dir = std::env::temp_dir().join(format!("ncap-train-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("c.json");
        std::fs::write(&file, r#"{"batch_size": 64, "discount": 0.9}"#).unwrap();
        let c = ddpg(&format!(
            "ddpg --out x --config {} --discount 0.95",
            file.display()
        ));
        let d = train::rl::DdpgConfig::default();
        assert_eq!((c.batch_size, c.discount, c.seed), (64, 0.95, d.seed));
        // `--policy mlp` starts from DDPG's own MLP, and the flags change it.
        let c = ddpg("ddpg --out x --policy mlp --hidden 32");
        assert_eq!(c.policy, PolicyConfig::mlp(&[32], Activation::Relu));
        // The file's mistakes are the file's.
        std::fs::write(&file, r#"{"batch_sise": 64}"#).unwrap();
        let TrainCommand::Ddpg(a) = parse(&format!("ddpg --out x --config {}", file.display()))
        else {
            unreachable!()
        };
        let err = config::<train::rl::ddpg::Ddpg, train::rl::DdpgConfig>(
            &a,
            PolicyConfig::mlp(&[2], Activation::Relu),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("--config") && err.contains("batch_sise"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_budget_in_generations_replaces_the_budget_in_steps() {
        let TrainCommand::Es(a) = parse("es --out x --generations 3") else {
            unreachable!()
        };
        let c: train::EsConfig = config(&a, PolicyConfig::mlp(&[2], Activation::Tanh)).unwrap();
        assert_eq!((c.generations, c.env_steps), (Some(3), None));
        let both =
            Line::try_parse_from(["train", "es", "--generations", "3", "--env-steps", "1e5"]);
        assert!(both.is_err(), "a budget in both units is refused");
    }

    #[test]
    fn bad_values_are_refused_at_the_flag() {
        for args in [
            "ppo --discount nan",
            "ppo --critic-hidden 64,x",
            "ddpg --test-protocol greedy",
            "es --task swimmer15",
            "ppo --segment 1.5",
        ] {
            let err = Line::try_parse_from(std::iter::once("train").chain(args.split_whitespace()))
                .unwrap_err()
                .to_string();
            let flag = args.split_whitespace().nth(1).unwrap();
            assert!(err.contains(flag), "{args}: {err}");
        }
        // A negative log-scale is a value, not a flag.
        let TrainCommand::Ppo(a) = parse("ppo --out x --mlp-log-scale-init -1") else {
            unreachable!()
        };
        assert_eq!(a.settings.given["mlp_log_scale_init"], Value::from(-1.0));
    }

    #[test]
    fn resuming_takes_no_settings() {
        let TrainCommand::Ppo(a) = parse("ppo --resume d --seed 4") else {
            unreachable!()
        };
        let err = refuse_settings_on_resume(Path::new("d"), &a).unwrap_err();
        assert!(err.to_string().contains("checkpoint"), "{err}");
        let TrainCommand::Ppo(a) = parse("ppo --resume d --threads 2") else {
            unreachable!()
        };
        refuse_settings_on_resume(Path::new("d"), &a).unwrap();
    }
}
