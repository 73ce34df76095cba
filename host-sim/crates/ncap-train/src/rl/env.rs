//! The training environment of PPO and DDPG: one swimmer whose episodes run
//! back to back, as Tonic's Control Suite wrapper presents them
//! (SWIMMER.md §7): the observation is joint angles, (navigate) `to_target`,
//! body velocities and the time feature, in f32; reaching the time limit resets the episode but
//! is not a termination. A simulation that goes unstable ends its episode
//! as a termination with reward 0 (Tonic's wrapper does the same when
//! MuJoCo raises).
//!
//! Episode `e` starts from a seed derived from the run's seed and `e`, and
//! the actions of the episode in progress are kept, so the exact state can
//! be rebuilt after an interruption by replaying them ([`EpisodeCursor`]).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::mujoco::Model;
use crate::policy::{ObservationKind, TimeFeature};
use crate::run::{TrainError, CHECKPOINT};
use crate::swimmer::{EpisodeStarts, Scenario, SwimTask, TaskError};

/// Stream index of episode start seeds.
const EPISODE_STREAM: u64 = 0x4550_4953_4f44_4553;

/// Where the episode in progress stands: enough to rebuild the state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeCursor {
    /// Index of the episode in progress (its start seed derives from it).
    pub episode: u64,
    /// Every action applied so far in it, step-major.
    pub actions: Vec<f32>,
    /// Return so far.
    pub episode_return: f64,
}

/// One step's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Reward at the post-step state.
    pub reward: f64,
    /// The observation after the step (before any reset).
    pub next_observation: Vec<f32>,
    /// The episode ended after this step (time limit or failure).
    pub reset: bool,
    /// It ended in a failure: no value to bootstrap.
    pub terminal: bool,
    /// The return of the episode that just ended, if one did.
    pub finished_return: Option<f64>,
}

/// Back-to-back training episodes on one swimmer.
pub struct TrainEnv {
    task: SwimTask,
    /// Episode `e` starts from episode `e` of the run's episode stream.
    starts: EpisodeStarts,
    episode_steps: usize,
    time: TimeFeature,
    cursor: EpisodeCursor,
    observation: Vec<f32>,
    scratch: Vec<f64>,
}

impl std::fmt::Debug for TrainEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrainEnv")
            .field("episode", &self.cursor.episode)
            .field("step", &self.episode_step())
            .finish()
    }
}

impl TrainEnv {
    /// Episode 0 of a run with master seed `seed`.
    pub fn new(
        model: &Arc<Model>,
        scenario: Scenario,
        seed: u64,
        episode_steps: usize,
        time: TimeFeature,
    ) -> Result<TrainEnv, TrainError> {
        Self::restore(
            model,
            scenario,
            seed,
            episode_steps,
            time,
            &EpisodeCursor {
                episode: 0,
                actions: Vec::new(),
                episode_return: 0.0,
            },
        )
    }

    /// Rebuild the state `cursor` describes by replaying its actions from
    /// the episode's seeded start. The simulation is deterministic, so the
    /// state is the one that was left, bit for bit.
    pub fn restore(
        model: &Arc<Model>,
        scenario: Scenario,
        seed: u64,
        episode_steps: usize,
        time: TimeFeature,
        cursor: &EpisodeCursor,
    ) -> Result<TrainEnv, TrainError> {
        let joints = scenario.joints();
        let mut env = TrainEnv {
            task: SwimTask::with_model(model, scenario)?,
            starts: EpisodeStarts::Stream {
                seed,
                stream: EPISODE_STREAM,
            },
            episode_steps,
            time,
            cursor: EpisodeCursor {
                episode: cursor.episode,
                actions: Vec::new(),
                episode_return: 0.0,
            },
            observation: Vec::new(),
            scratch: Vec::new(),
        };
        env.start_episode(cursor.episode)?;
        if cursor.actions.len() % joints != 0 || cursor.actions.len() / joints >= episode_steps {
            return Err(TrainError::Inconsistent {
                path: CHECKPOINT.into(),
                what: format!(
                    "{} stored actions do not fit an episode of {episode_steps} steps at {joints} joints",
                    cursor.actions.len()
                ),
            });
        }
        for a in cursor.actions.chunks(joints) {
            let t = env.act(a)?;
            if t.reset {
                return Err(TrainError::Inconsistent {
                    path: CHECKPOINT.into(),
                    what: "replaying the episode in progress ended it early".into(),
                });
            }
        }
        if env.cursor.episode_return.to_bits() != cursor.episode_return.to_bits() {
            return Err(TrainError::Inconsistent {
                path: CHECKPOINT.into(),
                what: format!(
                    "replaying the episode in progress gave return {} instead of {}",
                    env.cursor.episode_return, cursor.episode_return
                ),
            });
        }
        Ok(env)
    }

    fn start_episode(&mut self, episode: u64) -> Result<(), TrainError> {
        let start = self.starts.start(episode);
        self.task.reset(start)?;
        self.cursor = EpisodeCursor {
            episode,
            actions: Vec::with_capacity(self.episode_steps * self.task.joints()),
            episode_return: 0.0,
        };
        self.observation = self.observe();
        Ok(())
    }

    fn observe(&mut self) -> Vec<f32> {
        let kind = ObservationKind::Full {
            time: Some(self.time),
        };
        kind.write(&self.task, self.episode_step(), &mut self.scratch);
        self.scratch.iter().map(|&x| x as f32).collect()
    }

    /// Control steps taken in the episode in progress.
    pub fn episode_step(&self) -> usize {
        self.cursor.actions.len() / self.task.joints()
    }

    /// The observation the next action acts on.
    pub fn observation(&self) -> &[f32] {
        &self.observation
    }

    /// The episode in progress.
    pub fn cursor(&self) -> &EpisodeCursor {
        &self.cursor
    }

    /// Apply `action` (clamped to [−1, 1] by the actuators) for one control step.
    pub fn act(&mut self, action: &[f32]) -> Result<Transition, TrainError> {
        self.advance(action)
    }

    fn advance(&mut self, action: &[f32]) -> Result<Transition, TrainError> {
        let a: Vec<f64> = action.iter().map(|&x| f64::from(x)).collect();
        self.cursor.actions.extend_from_slice(action);
        let (reward, terminal) = match self.task.step(&a) {
            Ok(r) => (r, false),
            Err(TaskError::Unstable { .. }) => (0.0, true),
            Err(e) => return Err(e.into()),
        };
        self.cursor.episode_return += reward;
        let next_observation = if terminal {
            vec![0.0; self.observation.len()]
        } else {
            self.observe()
        };
        let reset = terminal || self.episode_step() >= self.episode_steps;
        let finished_return = reset.then_some(self.cursor.episode_return);
        if reset {
            self.start_episode(self.cursor.episode + 1)?;
        } else {
            self.observation = next_observation.clone();
        }
        Ok(Transition {
            reward,
            next_observation,
            reset,
            terminal,
            finished_return,
        })
    }
}
