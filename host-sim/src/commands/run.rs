//! Running a controller: `eval`, `transfer`, `trace`, `render`, and the
//! body itself, `mjcf`.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;

use super::{check_joints, load_policy, parse_joint_list, say, start, threads, Out};
use crate::eval::{self, EvalConfig};
use crate::recording;
use crate::render::{self, GifConfig};
use crate::swimmer::{Task, EPISODE_STEPS};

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

/// `ncap eval`: every episode's return, then their mean and std.
pub fn eval(a: &EvalArgs, out: Out) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes 0: need at least one episode");
    }
    let (policy, scenario) = load_policy(a.policy.weights.as_deref(), a.joints, a.policy.task)?;
    let config = EvalConfig {
        episodes: a.episodes,
        seed: a.seed,
        zero_state: a.zero_state,
        steps: a.steps,
        threads: threads(a.threads)?,
    };
    let report = eval::evaluate(&policy, scenario, &config)?;
    let (joints, task) = (scenario.joints(), scenario.task());
    if a.json {
        say!(out, "{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    for (k, r) in report.returns.iter().enumerate() {
        let label = if a.zero_state {
            "zero".to_string()
        } else {
            format!("seed {}", a.seed + k as u64)
        };
        say!(out, "episode {k:>3} ({label}): return {r:.3}");
    }
    say!(
        out,
        "N = {joints}, {task}: mean return {:.3} ± {:.3} (std) over {} episodes",
        report.mean_return,
        report.std_return,
        a.episodes
    );
    Ok(())
}

/// `ncap transfer`: one controller on other body lengths, as a table and a plot.
pub fn transfer(a: &TransferArgs, out: Out) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes 0: need at least one episode");
    }
    let list = parse_joint_list(&a.joints)?;
    let (policy, scenario) = load_policy(a.policy.weights.as_deref(), None, a.policy.task)?;
    let trained = scenario.joints();
    let config = EvalConfig {
        episodes: a.episodes,
        seed: a.seed,
        zero_state: a.zero_state,
        steps: EPISODE_STEPS,
        threads: threads(a.threads)?,
    };
    let rows = eval::transfer(&policy, scenario.task(), list, &config)?;
    let title = match &a.policy.weights {
        Some(w) => format!(
            "zero-shot transfer of {} (trained N = {trained})",
            w.display()
        ),
        None => format!("zero-shot transfer, NCAP initial weights (N = {trained} marked)"),
    };
    crate::plot::transfer_plot(&rows, trained, &title, &a.plot)?;
    if a.json {
        let json = serde_json::json!({
            "trained_joints": trained,
            "episodes": a.episodes,
            "seed": a.seed,
            "zero_state": a.zero_state,
            "rows": rows,
            "plot": a.plot,
        });
        say!(out, "{json}");
        return Ok(());
    }
    say!(out, "{:>6} {:>12} {:>10}", "joints", "mean return", "std");
    for r in &rows {
        let mark = match (&a.policy.weights, r.joints == trained) {
            (Some(_), true) => "  (trained on)",
            (None, true) => "  (standard body)",
            _ => "",
        };
        say!(
            out,
            "{:>6} {:>12.3} {:>10.3}{mark}",
            r.joints,
            r.mean_return,
            r.std_return
        );
    }
    say!(out, "plot: {}", a.plot.display());
    Ok(())
}

/// `ncap render`: the episode as a GIF, its unit activities (and, navigating, its steering) as PNGs.
pub fn render(a: &RenderArgs, out: Out) -> Result<()> {
    let e = &a.episode;
    if a.size < 64 {
        bail!("--size {}: frames need at least 64 pixels", a.size);
    }
    let (policy, scenario) = load_policy(e.policy.weights.as_deref(), e.joints, e.policy.task)?;
    let rec = recording::record(&policy, scenario, start(e.seed, e.zero_state), a.steps)?;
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
    say!(
        out,
        "{} steps, return {:.3}: {} and {}",
        rec.steps.len(),
        rec.episode_return,
        a.out.display(),
        activity.display()
    );
    if rec.target.is_some() && rec.steps.iter().any(|s| s.commands.is_some()) {
        let steering = a.out.with_file_name(format!("{stem}-steering.png"));
        render::steering_png(&rec, &steering)?;
        say!(
            out,
            "steering (bearing, distance, commands): {}",
            steering.display()
        );
    }
    Ok(())
}

/// `ncap trace`: every step of one episode as CSV.
pub fn trace(a: &TraceArgs, out: Out) -> Result<()> {
    let e = &a.episode;
    let (policy, scenario) = load_policy(e.policy.weights.as_deref(), e.joints, e.policy.task)?;
    let rec = recording::record(&policy, scenario, start(e.seed, e.zero_state), a.steps)?;
    crate::atomic::write(&a.out, crate::trace::csv(&rec).as_bytes())
        .with_context(|| format!("--out {}", a.out.display()))?;
    say!(
        out,
        "{} steps, return {:.3}: {}",
        rec.steps.len(),
        rec.episode_return,
        a.out.display()
    );
    Ok(())
}

/// `ncap mjcf`: the generated body, compiled by MuJoCo before it is handed out.
pub fn mjcf(a: &MjcfArgs, out: Out) -> Result<()> {
    let n = check_joints(a.joints, "--joints")?;
    let xml = crate::swimmer::mjcf::swimmer_xml(n)
        .with_context(|| format!("--joints {n}: no swimmer of that size"))?;
    // Compile it, so a file we hand out is one MuJoCo accepts.
    crate::mujoco::Model::from_xml(&xml)?;
    match &a.out {
        Some(p) => crate::atomic::write(p, xml.as_bytes())
            .with_context(|| format!("--out {}", p.display()))?,
        None => write!(out, "{xml}")
            .and_then(|()| out.flush())
            .map_err(super::unwritable)?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Line<A: Args> {
        #[command(flatten)]
        args: A,
    }

    fn parse<A: Args>(args: &[&str]) -> A {
        Line::<A>::try_parse_from(std::iter::once("ncap").chain(args.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn eval_prints_each_return_and_their_mean() {
        let a: EvalArgs = parse(&["--episodes", "2", "--steps", "40", "--threads", "1"]);
        let mut out = Vec::new();
        eval(&a, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("episode   0 (seed 0)"), "{text}");
        assert!(text.contains("episode   1 (seed 1)"), "{text}");
        assert!(text.contains("N = 5, swim: mean return"), "{text}");
        let a: EvalArgs = parse(&["--episodes", "0"]);
        assert!(eval(&a, &mut Vec::new()).is_err());
    }

    #[test]
    fn mjcf_prints_a_body_mujoco_compiled() {
        let a: MjcfArgs = parse(&["--joints", "3"]);
        let mut out = Vec::new();
        mjcf(&a, &mut out).unwrap();
        let xml = String::from_utf8(out).unwrap();
        assert!(xml.contains("<mujoco") && xml.contains("joint_2"), "{xml}");
        let a: MjcfArgs = parse(&["--joints", "0"]);
        assert!(mjcf(&a, &mut Vec::new())
            .unwrap_err()
            .to_string()
            .contains("--joints 0"));
    }
}
