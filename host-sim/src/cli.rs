//! The `ncap` command: which subcommand to run. Each subcommand's
//! arguments and what it does are in [`crate::commands`]; this only
//! chooses, joins an MPI job where a command can use one, and prints to
//! standard output.

use anyhow::{bail, Result};
use clap::{Parser, Subcommand};

use crate::commands::experiment::{CurvesArgs, ExperimentCommand};
use crate::commands::firmware::{BakeArgs, HilArgs};
use crate::commands::import::ImportCommand;
use crate::commands::run::{EvalArgs, MjcfArgs, RenderArgs, TraceArgs, TransferArgs};
use crate::commands::train::TrainCommand;
use crate::commands::{experiment, firmware, import, run, train};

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
    /// Read another implementation's file into a weights file (the reference's Tonic checkpoints).
    #[command(subcommand)]
    Import(ImportCommand),
    /// Firmware in the loop: MuJoCo here, every action computed by the firmware in QEMU.
    Hil(HilArgs),
    /// Plot the learning curves of training runs (ES, PPO, DDPG) on one env-steps axis.
    Curves(CurvesArgs),
    /// Grids of training runs over seeds: run, report with confidence intervals, check claims.
    #[command(subcommand)]
    Experiment(ExperimentCommand),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    let session = mpi_session(&cli.command)?;
    let ranks = session
        .as_ref()
        .map_or(crate::ranks::Ranks::LOCAL, |s| s.ranks());
    let result = dispatch(&cli.command, ranks, &mut std::io::stdout());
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
        Command::Train(t) => (train::wants_mpi(t), train::spreads_over_mpi(t)),
        Command::Experiment(ExperimentCommand::Run(a)) => (a.mpi, true),
        _ => (false, true),
    };
    if !allowed && (wants || launched) {
        let spread: Vec<String> = train::mpi_trainers()
            .iter()
            .map(|t| format!("`train {t}`"))
            .collect();
        bail!(
            "this trainer trains in one process; MPI spreads the runs of {} and experiment grids (`experiment run`)",
            spread.join(", ")
        );
    }
    if !(wants || launched) || !allowed {
        return Ok(None);
    }
    Ok(Some(crate::ranks::Session::start()?))
}

/// Run `command`, printing to `out`.
pub fn dispatch(
    command: &Command,
    ranks: crate::ranks::Ranks,
    out: &mut dyn std::io::Write,
) -> Result<()> {
    match command {
        Command::Eval(a) => run::eval(a, out),
        Command::Transfer(a) => run::transfer(a, out),
        Command::Trace(a) => run::trace(a, out),
        Command::Render(a) => run::render(a, out),
        Command::Mjcf(a) => run::mjcf(a, out),
        Command::Train(t) => train::train(t, ranks, out),
        Command::Bake(a) => firmware::bake(a, out),
        Command::Hil(a) => firmware::hil(a, out),
        Command::Import(c) => import::import(c, out),
        Command::Curves(a) => experiment::curves(a, out),
        Command::Experiment(c) => experiment::experiment(c, ranks, out),
    }
}
