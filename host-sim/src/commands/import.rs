//! `import tonic`: the reference's actors (its NCAP swimmer, its MLP
//! baselines), from a Tonic checkpoint (PyTorch, `.pt`) to our weights
//! file, so they can be evaluated, transferred, baked and run on the
//! firmware.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use ncap_core::SignConstraint;

use super::{command_line, joints_arg, say, Out};
use crate::reference::tonic::{self, ImportOptions};

/// `ncap import …`: files of other implementations.
#[derive(Debug, Subcommand)]
pub enum ImportCommand {
    /// A Tonic checkpoint of the reference's NCAP swimmer or MLP actor
    /// (`model.state_dict()` of its agent, or a `SwimmerModule`'s), read
    /// without PyTorch.
    Tonic(TonicArgs),
}

/// Arguments of `ncap import tonic`.
#[derive(Debug, Args)]
pub struct TonicArgs {
    /// The checkpoint (`.pt`).
    pub checkpoint: PathBuf,
    /// The weights file to write.
    #[arg(long, value_name = "FILE.json")]
    pub out: PathBuf,
    /// Joints of the body: needed for a shared circuit saved without its
    /// agent's observation normaliser; otherwise checked against the file.
    #[arg(long, value_name = "N")]
    pub joints: Option<usize>,
    /// Whether the module was built with `use_weight_constraints` (the
    /// reference's default); raw values cannot tell.
    #[arg(
        long,
        value_name = "constrained|unconstrained",
        default_value = "constrained"
    )]
    pub signs: SignConstraint,
    /// MLP: the hidden activation, which a state dict does not record
    /// (default: the reference's for the head: relu for DDPG's
    /// deterministic head, tanh for PPO's Gaussian one).
    #[arg(long, value_name = "tanh|relu")]
    pub activation: Option<crate::policy::Activation>,
    /// Replace `--out` if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Run an `import` command.
pub fn import(c: &ImportCommand, out: Out) -> Result<()> {
    match c {
        ImportCommand::Tonic(a) => import_tonic(a, out),
    }
}

fn import_tonic(a: &TonicArgs, out: Out) -> Result<()> {
    if a.out.exists() && !a.force {
        bail!("{} exists; give --force to replace it", a.out.display());
    }
    let joints = a.joints.map(|n| joints_arg(n, "--joints")).transpose()?;
    let mut weights = tonic::import(
        &a.checkpoint,
        ImportOptions {
            joints,
            signs: a.signs,
            activation: a.activation,
        },
    )?;
    weights.provenance.command = command_line();
    weights.provenance.git_revision = crate::train::run::git_revision();
    weights.write(&a.out)?;
    if let crate::weights_file::PolicySpec::Mlp(crate::weights_file::MlpSpec {
        inputs,
        hidden,
        activation,
        time_feature,
        ..
    }) = &weights.policy
    {
        say!(
            out,
            "imported an MLP actor: {inputs} inputs{}, hidden {hidden:?} {activation}, {} actions ({} parameters, task {}) from {} into {}",
            if time_feature.is_some() { " (with the time feature)" } else { "" },
            weights.joints,
            weights.params.len(),
            weights.task,
            a.checkpoint.display(),
            a.out.display()
        );
        return Ok(());
    }
    let named: Vec<String> = weights
        .param_names
        .iter()
        .zip(&weights.params)
        .take(6)
        .map(|(n, v)| format!("{n} {v}"))
        .collect();
    let more = weights.params.len().saturating_sub(named.len());
    say!(
        out,
        "imported {} parameters ({}{}) for {} joints from {} into {}",
        weights.params.len(),
        named.join(", "),
        if more > 0 {
            format!(", and {more} more")
        } else {
            String::new()
        },
        weights.joints,
        a.checkpoint.display(),
        a.out.display()
    );
    Ok(())
}
