//! The chip: `bake` writes a weights file as the firmware's constants, and
//! `hil` runs the firmware in QEMU with MuJoCo closing the loop here.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use super::{load_policy, say, start, Out};
use crate::swimmer::{Task, EPISODE_STEPS};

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

/// `ncap bake`: the weights as ncap-core constants, in Rust source for firmware.
pub fn bake(a: &BakeArgs, out: Out) -> Result<()> {
    let baked = crate::bake::bake_file(&a.weights, &a.out, a.capacity)?;
    say!(
        out,
        "baked {} ({} joints) into {}",
        a.weights.display(),
        baked.joints,
        a.out.display()
    );
    Ok(())
}

/// `ncap hil`: one episode with every action from the firmware, against
/// the host's ncap-core; an error unless the two agree to the bit.
pub fn hil(a: &HilArgs, out: Out) -> Result<()> {
    let board = crate::board::Board::named(&a.board)?;
    let (policy, scenario) = load_policy(Some(&a.weights), a.joints, a.task)?;
    let task = scenario.task();
    // The navigate task needs a firmware with a steering law: by default
    // the board's `server_nav` (the baked navigator).
    let server = match task {
        Task::Swim => "server",
        Task::Navigate => "server_nav",
    };
    let elf = a
        .firmware
        .clone()
        .unwrap_or_else(|| board.release_dir().join(server));
    let report = crate::hil::compare(
        board,
        &elf,
        &policy,
        scenario,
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
        say!(out, "{}", serde_json::to_string(&report)?);
    } else {
        say!(
            out,
            "firmware in the loop on {} ({}), N = {}, {} control steps ({:.2} s)",
            board.name,
            board.machine,
            scenario.joints(),
            a.steps,
            report.seconds
        );
        say!(
            out,
            "  return, actions from the firmware in QEMU: {:.6}",
            report.firmware_return
        );
        say!(
            out,
            "  return, host-only ncap-core:               {:.6}",
            report.host_return
        );
        say!(
            out,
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
