//! What a policy reads from the task, and the time feature of Tonic's
//! Control Suite wrapper (SWIMMER.md §7).

use serde::{Deserialize, Serialize};

/// Tonic's time feature: one extra observation component that rises
/// linearly from −1 at reset to +1 after `horizon` control steps,
/// `−1 + 2·t/horizon`. With it, reaching the time limit is a reset but not a
/// termination, and the state stays Markovian.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeFeature {
    /// Episode length the feature spans, in control steps (1000 for the swim task).
    pub horizon: usize,
}

impl TimeFeature {
    /// The swim task's: 1000 control steps.
    pub const SWIM: TimeFeature = TimeFeature { horizon: 1000 };

    /// The feature after `step` control steps: `low + (high − low)·step/horizon`
    /// with `low = −1`, `high = 1`, evaluated as Tonic does (in f64).
    pub fn value(self, step: usize) -> f64 {
        let prop = step as f64 / self.horizon as f64;
        -1.0 + 2.0 * prop
    }

    /// The step the reference NCAP actor recovers from the feature `x` (as
    /// stored in an f32 observation): `round((x + 1)/2 · horizon)`, in f32
    /// like PyTorch. The tests below prove it is the step for every step of an
    /// episode, so NCAP's own counter gives the same oscillator phase.
    pub fn recovered_step(self, x: f32) -> f32 {
        ((x + 1.0) / 2.0 * self.horizon as f32).round_ties_even()
    }
}

/// What a policy reads from the task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationKind {
    /// The N joint angles only (NCAP: it has its own oscillator counter).
    JointAngles,
    /// The N joint angles, then `to_target` (x, y in the head frame): NCAP
    /// steering to a target (the navigate task only).
    JointsToTarget,
    /// Joint angles, (navigate) `to_target`, then each body's local
    /// (vx, vy, ωz): N [+ 2] + 3(N + 1) values, then the time feature if
    /// there is one (RL policies).
    Full {
        /// Tonic's time feature, appended last.
        time: Option<TimeFeature>,
    },
}

impl ObservationKind {
    /// Number of values at `joints` joints in `task`.
    pub fn len(self, joints: usize, task: crate::swimmer::Task) -> usize {
        match self {
            ObservationKind::JointAngles => joints,
            ObservationKind::JointsToTarget => joints + 2,
            ObservationKind::Full { time } => task.observation_len(joints) + time.map_or(0, |_| 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feature_spans_minus_one_to_one() {
        let t = TimeFeature::SWIM;
        assert_eq!(t.value(0), -1.0);
        assert_eq!(t.value(500), 0.0);
        assert_eq!(t.value(1000), 1.0);
    }

    /// The reference NCAP actor maps the (f32) time feature back to a step
    /// and takes it mod 60; NCAP here counts steps itself. They agree at
    /// every step of an episode, for the swim task's horizon and others.
    #[test]
    fn recovered_step_is_the_step_for_every_step() {
        for horizon in [1000, 200, 999, 1, 7, 4096] {
            let t = TimeFeature { horizon };
            for step in 0..=horizon {
                let x = t.value(step) as f32;
                assert_eq!(
                    t.recovered_step(x),
                    step as f32,
                    "horizon {horizon}, step {step}"
                );
            }
        }
    }

    #[test]
    fn lengths() {
        use crate::swimmer::Task::{Navigate, Swim};
        assert_eq!(ObservationKind::JointAngles.len(5, Swim), 5);
        assert_eq!(ObservationKind::JointsToTarget.len(5, Navigate), 7);
        assert_eq!(ObservationKind::Full { time: None }.len(5, Swim), 23);
        // joints, to_target, body velocities: 14 + 2 + 45 at swimmer15.
        assert_eq!(ObservationKind::Full { time: None }.len(5, Navigate), 25);
        assert_eq!(ObservationKind::Full { time: None }.len(14, Navigate), 61);
        assert_eq!(
            ObservationKind::Full {
                time: Some(TimeFeature::SWIM)
            }
            .len(5, Swim),
            24
        );
    }
}
