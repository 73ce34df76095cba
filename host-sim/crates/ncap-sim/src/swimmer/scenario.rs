//! What a policy is run in, as values that carry what was checked: a
//! [`Scenario`] is a task on a body whose joint count is in range, and
//! [`EpisodeStarts`] is the rule that turns an episode's index into its
//! reset (the seed stream).
//!
//! They are two values, not one, because one compiled scenario serves
//! several streams: ES trains on one stream of episodes and tests on
//! another over the same model, and PPO's test episodes come from a stream
//! of their own beside its training episodes.

use std::sync::Arc;

use crate::joints::{Joints, JointsError};
use crate::mujoco::Model;
use crate::swimmer::{Start, SwimTask, Task, TaskError};

/// A task on a swimmer with a checked joint count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Scenario {
    task: Task,
    joints: Joints,
}

impl Scenario {
    /// `task` on a `joints`-joint swimmer.
    pub const fn new(task: Task, joints: Joints) -> Scenario {
        Scenario { task, joints }
    }

    /// `task` on a swimmer of `joints` joints, if that count is in range.
    pub fn checked(task: Task, joints: usize) -> Result<Scenario, JointsError> {
        Ok(Scenario::new(task, Joints::new(joints)?))
    }

    /// The paper's task (swim forward) on `joints` joints, if in range.
    pub fn swim(joints: usize) -> Result<Scenario, JointsError> {
        Scenario::checked(Task::Swim, joints)
    }

    /// The task.
    pub fn task(self) -> Task {
        self.task
    }

    /// The joint count.
    pub fn joints(self) -> usize {
        self.joints.get()
    }

    /// The joint count, as the checked type.
    pub fn body(self) -> Joints {
        self.joints
    }

    /// The same task on another body (zero-shot transfer).
    pub fn with_body(self, joints: Joints) -> Scenario {
        Scenario { joints, ..self }
    }

    /// Length of the full observation learned policies read (joint angles,
    /// `to_target` in the navigate task, body velocities), before any time
    /// feature.
    pub fn full_observation_len(self) -> usize {
        crate::joints::full_observation_len(self.joints())
            + match self.task {
                Task::Swim => 0,
                Task::Navigate => 2,
            }
    }

    /// Compile the body (to share read-only between threads with
    /// [`SwimTask::with_model`]).
    pub fn model(self) -> Result<Arc<Model>, TaskError> {
        SwimTask::model(self.joints)
    }
}

impl std::fmt::Display for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} with {} joints", self.task, self.joints())
    }
}

/// How the episodes of a run start, episode by episode: the one place an
/// episode's index becomes its reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeStarts {
    /// Every episode from the zero state ([`Start::Zero`]).
    Zero,
    /// Episode `k` from seed `first + k`: the evaluation protocol, whose
    /// seeds a reader can name.
    Consecutive {
        /// The first episode's seed.
        first: u64,
    },
    /// Episode `k` from [`derive_seed`]`(seed, stream, k)`: training's
    /// streams, independent of each other and of the run's other
    /// randomness.
    Stream {
        /// The run's seed.
        seed: u64,
        /// The stream's tag.
        stream: u64,
    },
}

impl EpisodeStarts {
    /// The reset of episode `k`. Consecutive seeds wrap past `u64::MAX`
    /// here; [`EpisodeStarts::check`] refuses the runs that would.
    pub fn start(self, k: u64) -> Start {
        match self {
            EpisodeStarts::Zero => Start::Zero,
            EpisodeStarts::Consecutive { first } => Start::Seed(first.wrapping_add(k)),
            EpisodeStarts::Stream { seed, stream } => Start::Seed(derive_seed(seed, stream, k)),
        }
    }

    /// Whether `episodes` episodes have distinct, unwrapped starts (only
    /// consecutive seeds can run out), with the reason if not.
    pub fn check(self, episodes: usize) -> Result<(), String> {
        match self {
            EpisodeStarts::Consecutive { first }
                if episodes > 0 && first.checked_add(episodes as u64 - 1).is_none() =>
            {
                Err(format!(
                    "seed {first} + {episodes} episodes passes the largest seed ({}); episode seeds would wrap",
                    u64::MAX
                ))
            }
            _ => Ok(()),
        }
    }
}

/// Mix a seed with two indices into an independent stream seed (SplitMix64
/// twice, so neighbouring indices give unrelated seeds).
pub fn derive_seed(seed: u64, a: u64, b: u64) -> u64 {
    let mut r = ncap_core::rng::SplitMix64::new(seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let x = r.next_u64();
    let mut r = ncap_core::rng::SplitMix64::new(x ^ b.wrapping_mul(0xD1B5_4A32_D192_ED03));
    r.next_u64()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scenario_holds_a_checked_count() {
        let s = Scenario::checked(Task::Navigate, 5).unwrap();
        assert_eq!((s.task(), s.joints()), (Task::Navigate, 5));
        assert_eq!(s.full_observation_len(), 5 + 2 + 18);
        assert_eq!(s.to_string(), "navigate with 5 joints");
        assert!(Scenario::swim(0).is_err());
        assert!(Scenario::swim(crate::joints::MAX + 1).is_err());
        let longer = s.with_body(Joints::new(8).unwrap());
        assert_eq!((longer.task(), longer.joints()), (Task::Navigate, 8));
    }

    #[test]
    fn built_tasks_are_the_scenarios() {
        let s = Scenario::checked(Task::Navigate, 3).unwrap();
        let task = SwimTask::new(s).unwrap();
        assert_eq!((task.task(), task.joints()), (Task::Navigate, 3));
        assert_eq!(task.scenario(), s);
        let other = Scenario::swim(4).unwrap().model().unwrap();
        assert!(SwimTask::with_model(&other, s).is_err());
    }

    #[test]
    fn starts_follow_their_rule() {
        assert_eq!(EpisodeStarts::Zero.start(7), Start::Zero);
        let c = EpisodeStarts::Consecutive { first: 10 };
        assert_eq!(c.start(3), Start::Seed(13));
        assert!(c.check(5).is_ok());
        let near = EpisodeStarts::Consecutive {
            first: u64::MAX - 1,
        };
        assert!(near.check(2).is_ok());
        let e = near.check(3).unwrap_err();
        assert!(e.contains("would wrap"), "{e}");
        let s = EpisodeStarts::Stream { seed: 1, stream: 2 };
        assert_eq!(s.start(3), Start::Seed(derive_seed(1, 2, 3)));
        assert_ne!(s.start(3), s.start(4));
        // Pinned (SplitMix64 twice, computed by hand): training's episode
        // seeds, and so every committed training run, depend on these.
        assert_eq!(derive_seed(1, 2, 3), 0x71c2_ffe7_3db3_99e6);
        assert_eq!(derive_seed(0, 0, 0), 0xa706_dd2f_4d19_7e6f);
        assert_ne!(derive_seed(0, 1, 0), derive_seed(0, 0, 1));
    }
}
