//! What each `ncap` subcommand does, one module per group of commands, each
//! with its arguments beside the code that reads them. A command takes its
//! parsed arguments and the writer it prints to, so the tests here run it
//! on a buffer without starting the binary; [`crate::cli`] only chooses the
//! command.
//!
//! | module | commands |
//! |---|---|
//! | [`run`] | `eval`, `transfer`, `trace`, `render`, `mjcf` |
//! | [`train`] | `train es`, `train ppo`, `train ddpg` |
//! | [`firmware`] | `bake`, `hil` |
//! | [`import`] | `import tonic` |
//! | [`experiment`] | `experiment run`, `report`, `claims`, `navigate-table`; `curves` |

use std::io::Write;
use std::path::Path;

use anyhow::{bail, Context, Result};

use crate::policy::{AnyPolicy, NcapPolicy};
use crate::swimmer::{Scenario, Start, Task};
use crate::weights_file::WeightsFile;

pub mod experiment;
pub mod firmware;
pub mod import;
pub mod run;
pub mod train;

/// Where a command prints: standard output in `ncap`, a buffer in tests.
pub type Out<'a> = &'a mut dyn Write;

/// `writeln!` to a command's output that returns an error instead of
/// panicking when it cannot be written (`> /dev/full`, a full disk); a
/// closed pipe still ends `ncap` quietly (SIGPIPE, set in its `main`).
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {
        writeln!($out, $($arg)*).map_err($crate::commands::unwritable)?
    };
}
pub(crate) use say;

/// The error of output that cannot be written.
pub(crate) fn unwritable(e: std::io::Error) -> anyhow::Error {
    anyhow::anyhow!("writing to standard output: {e}")
}

/// Check a joint count for the generator, naming the argument.
pub fn check_joints(n: usize, arg: &str) -> Result<usize> {
    joints_arg(n, arg).map(crate::joints::Joints::get)
}

/// A joint count from argument `arg`, checked; the error names the argument.
pub fn joints_arg(n: usize, arg: &str) -> Result<crate::joints::Joints> {
    crate::joints::Joints::new(n).map_err(|e| anyhow::anyhow!("{arg} {n}: {e}"))
}

/// Parse `3..13`, `3..=13` (both inclusive) or `3,5,8`.
pub fn parse_joint_list(s: &str) -> Result<Vec<crate::joints::Joints>> {
    let s = s.trim();
    let num = |t: &str| -> Result<crate::joints::Joints> {
        let n = t
            .trim()
            .parse::<usize>()
            .with_context(|| format!("--joints {s:?}: {t:?} is not a joint count"))?;
        joints_arg(n, "--joints")
    };
    let list = if let Some((a, b)) = s.split_once("..") {
        let (a, b) = (num(a)?, num(b.trim_start_matches('='))?);
        if a > b {
            bail!("--joints {s:?}: empty range");
        }
        (a.get()..=b.get())
            .map(|n| joints_arg(n, "--joints"))
            .collect::<Result<_>>()?
    } else {
        s.split(',').map(num).collect::<Result<Vec<_>>>()?
    };
    if list.is_empty() {
        bail!("--joints {s:?}: no joint counts");
    }
    Ok(list)
}

/// Load the policy and the scenario it runs in: from a weights file (whose
/// task `task` must match if given; `joints` moves it to another body), or
/// NCAP's initial controller for `task` at `joints`.
pub fn load_policy(
    weights: Option<&Path>,
    joints: Option<usize>,
    task: Option<Task>,
) -> Result<(AnyPolicy, Scenario)> {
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
            let scenario = file.scenario()?;
            let scenario = match joints {
                Some(n) => scenario.with_body(joints_arg(n, "--joints")?),
                None => scenario,
            };
            Ok((policy, scenario))
        }
        None => {
            let n = joints_arg(joints.unwrap_or(5), "--joints")?;
            let scenario = Scenario::new(task.unwrap_or_default(), n);
            let policy = match scenario.task() {
                Task::Swim => NcapPolicy::swim(n.get())?,
                Task::Navigate => NcapPolicy::navigate(n.get())?,
            };
            Ok((AnyPolicy::Ncap(policy), scenario))
        }
    }
}

/// `--threads`: at least one, at most [`crate::limits::MAX_THREADS`],
/// every core available by default.
pub fn threads(t: Option<usize>) -> Result<usize> {
    match t {
        Some(0) => bail!("--threads 0: need at least one thread"),
        Some(t) if t > crate::limits::MAX_THREADS => {
            bail!("--threads {t}: at most {}", crate::limits::MAX_THREADS)
        }
        Some(t) => Ok(t),
        None => Ok(crate::parallel::available_threads()),
    }
}

/// A seeded reset, or the zero state with `--zero-state`.
pub fn start(seed: u64, zero: bool) -> Start {
    if zero {
        Start::Zero
    } else {
        Start::Seed(seed)
    }
}

/// The command line, for a run's provenance.
pub fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_lists_are_ranges_or_lists_of_buildable_bodies() {
        let counts = |s: &str| -> Vec<usize> {
            parse_joint_list(s)
                .unwrap()
                .into_iter()
                .map(crate::joints::Joints::get)
                .collect()
        };
        assert_eq!(counts("3..6"), vec![3, 4, 5, 6]);
        assert_eq!(counts("3..=4"), vec![3, 4]);
        assert_eq!(counts(" 5, 8 "), vec![5, 8]);
        assert!(parse_joint_list("6..3")
            .unwrap_err()
            .to_string()
            .contains("empty range"));
        assert!(parse_joint_list("3,x")
            .unwrap_err()
            .to_string()
            .contains("\"x\""));
        assert!(parse_joint_list("0..4").is_err());
    }

    #[test]
    fn threads_are_bounded() {
        assert!(threads(Some(0)).is_err());
        assert!(threads(Some(crate::limits::MAX_THREADS + 1)).is_err());
        assert_eq!(threads(Some(3)).unwrap(), 3);
        assert!(threads(None).unwrap() >= 1);
    }

    #[test]
    fn a_weights_file_of_another_task_is_refused() {
        let (_, s) = load_policy(None, None, None).unwrap();
        assert_eq!((s.joints(), s.task()), (5, Task::Swim));
        let weights = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../results/experiments/navigate-swimmer15/quick/ncap/seed-7/weights.json");
        let (_, s) = load_policy(Some(&weights), None, None).unwrap();
        assert_eq!((s.joints(), s.task()), (14, Task::Navigate));
        let err = load_policy(Some(&weights), None, Some(Task::Swim)).unwrap_err();
        assert!(err.to_string().contains("navigate task"), "{err}");
    }
}
