//! The one episode loop: evaluation, training, tracing, rendering and the
//! firmware in the loop all step the task through here, so a fix lands
//! everywhere.

use crate::policy::{ObservationKind, Policy, PolicyError};
use crate::swimmer::{Start, SwimTask, Task, TaskError};

/// Why an episode could not be completed.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The simulation failed (unstable, non-finite action, MuJoCo error).
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The policy failed.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A requested size is past its stated limit ([`crate::limits`]).
    #[error("{0}")]
    Limit(String),
    /// A policy made for one task asked to run another.
    #[error("the policy was made for the {policy} task, the swimmer is set the {task} task (choose it with --task)")]
    WrongTask {
        /// The policy's task.
        policy: Task,
        /// The swimmer's.
        task: Task,
    },
    /// Policy and task disagree on the number of joints.
    #[error("policy drives {policy} joints, the swimmer has {task}")]
    Joints {
        /// Policy joints.
        policy: usize,
        /// Task joints.
        task: usize,
    },
}

/// One control step as seen by an observer (trace, render).
#[derive(Debug)]
pub struct StepView<'a> {
    /// Control step index, from 0.
    pub step: usize,
    /// Simulation time after the step, s.
    pub time: f64,
    /// The observation the policy acted on.
    pub observation: &'a [f64],
    /// The actions it chose.
    pub actions: &'a [f64],
    /// Reward at the post-step state.
    pub reward: f64,
    /// The task after the step.
    pub task: &'a SwimTask,
}

/// A finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// Sum of rewards (at most the number of steps).
    pub episode_return: f64,
    /// Control steps taken.
    pub steps: usize,
}

/// Run one episode of `steps` control steps from `start`, calling `observe`
/// after every step.
pub fn run_episode<P: Policy + ?Sized>(
    task: &mut SwimTask,
    policy: &mut P,
    start: Start,
    steps: usize,
    mut observe: impl FnMut(&StepView<'_>, &P),
) -> Result<Episode, EpisodeError> {
    if policy.joints() != task.joints() {
        return Err(EpisodeError::Joints {
            policy: policy.joints(),
            task: task.joints(),
        });
    }
    task.reset(start)?;
    policy.reset();
    let kind = policy.observation_kind();
    if kind == ObservationKind::JointsToTarget && task.task() != Task::Navigate {
        return Err(EpisodeError::WrongTask {
            policy: Task::Navigate,
            task: task.task(),
        });
    }
    let mut observation = Vec::with_capacity(kind.len(task.scenario()));
    let mut actions = vec![0.0; task.joints()];
    let mut episode_return = 0.0;
    for step in 0..steps {
        kind.write(task, step, &mut observation);
        policy.act(&observation, &mut actions)?;
        let reward = task.step(&actions)?;
        episode_return += reward;
        observe(
            &StepView {
                step,
                time: task.time(),
                observation: &observation,
                actions: &actions,
                reward,
                task,
            },
            policy,
        );
    }
    Ok(Episode {
        episode_return,
        steps,
    })
}

/// [`run_episode`] without an observer.
pub fn episode_return<P: Policy + ?Sized>(
    task: &mut SwimTask,
    policy: &mut P,
    start: Start,
    steps: usize,
) -> Result<f64, EpisodeError> {
    Ok(run_episode(task, policy, start, steps, |_, _| {})?.episode_return)
}
