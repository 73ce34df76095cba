//! What a policy reads from the task, and the time feature of Tonic's
//! Control Suite wrapper (SWIMMER.md §7).

use serde::{Deserialize, Serialize};

use crate::swimmer::{Scenario, Task};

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

/// One named part of an observation, and where it lies in the vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segment {
    /// The part: `joint_angles`, `to_target`, `body_velocities` or `time`.
    pub name: &'static str,
    /// Its components' indices.
    pub range: std::ops::Range<usize>,
}

impl ObservationKind {
    /// The observation's parts in their order in `scenario`: the one
    /// statement of the layout, which [`ObservationKind::len`] and
    /// [`ObservationKind::write`] follow. The order is the Control Suite's
    /// (joints, then `to_target`, then body velocities), with Tonic's time
    /// feature last.
    pub fn layout(self, scenario: Scenario) -> Vec<Segment> {
        let (joints, task) = (scenario.joints(), scenario.task());
        let mut parts: Vec<(&'static str, usize)> = vec![("joint_angles", joints)];
        let to_target = match self {
            ObservationKind::JointAngles => false,
            ObservationKind::JointsToTarget => true,
            ObservationKind::Full { .. } => task == Task::Navigate,
        };
        if to_target {
            parts.push(("to_target", 2));
        }
        if let ObservationKind::Full { time } = self {
            parts.push((
                "body_velocities",
                crate::joints::body_velocities_len(joints),
            ));
            if time.is_some() {
                parts.push(("time", 1));
            }
        }
        let mut at = 0;
        parts
            .into_iter()
            .map(|(name, n)| {
                at += n;
                Segment {
                    name,
                    range: at - n..at,
                }
            })
            .collect()
    }

    /// Number of values in `scenario`.
    pub fn len(self, scenario: Scenario) -> usize {
        self.layout(scenario).last().map_or(0, |s| s.range.end)
    }

    /// The observation of `task` after `step` control steps of its episode,
    /// in the order of [`ObservationKind::layout`], into `out`.
    pub fn write(self, task: &crate::swimmer::SwimTask, step: usize, out: &mut Vec<f64>) {
        match self {
            ObservationKind::JointAngles => {
                out.clear();
                out.extend_from_slice(task.joint_angles());
            }
            ObservationKind::JointsToTarget => {
                out.clear();
                out.extend_from_slice(task.joint_angles());
                out.extend_from_slice(&task.to_target());
            }
            ObservationKind::Full { time } => {
                task.full_observation(out);
                if let Some(t) = time {
                    out.push(t.value(step));
                }
            }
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
    fn the_layout_names_every_part_in_order() {
        use crate::swimmer::Task::{Navigate, Swim};
        let spans = |k: ObservationKind, n, t| {
            k.layout(Scenario::checked(t, n).unwrap())
                .into_iter()
                .map(|s| (s.name, s.range))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            spans(
                ObservationKind::Full {
                    time: Some(TimeFeature::SWIM)
                },
                5,
                Navigate
            ),
            [
                ("joint_angles", 0..5),
                ("to_target", 5..7),
                ("body_velocities", 7..25),
                ("time", 25..26)
            ]
        );
        assert_eq!(
            spans(ObservationKind::Full { time: None }, 5, Swim),
            [("joint_angles", 0..5), ("body_velocities", 5..23)]
        );
        assert_eq!(
            spans(ObservationKind::JointsToTarget, 3, Navigate),
            [("joint_angles", 0..3), ("to_target", 3..5)]
        );
    }

    /// What `write` puts out follows the layout, part by part, on a real
    /// swimmer mid-episode.
    #[test]
    fn written_observations_follow_the_layout() {
        use crate::swimmer::{Start, SwimTask};
        let scenario = Scenario::checked(Task::Navigate, 4).unwrap();
        let mut task = SwimTask::new(scenario).unwrap();
        task.reset(Start::Seed(3)).unwrap();
        for _ in 0..5 {
            task.step(&[0.3, -0.2, 0.1, 0.5]).unwrap();
        }
        let kind = ObservationKind::Full {
            time: Some(TimeFeature::SWIM),
        };
        let mut out = Vec::new();
        kind.write(&task, 5, &mut out);
        assert_eq!(out.len(), kind.len(scenario));
        let mut vel = Vec::new();
        task.body_velocities(&mut vel);
        for s in kind.layout(scenario) {
            let expected: Vec<f64> = match s.name {
                "joint_angles" => task.joint_angles().to_vec(),
                "to_target" => task.to_target().to_vec(),
                "body_velocities" => vel.clone(),
                "time" => vec![TimeFeature::SWIM.value(5)],
                other => panic!("unknown part {other}"),
            };
            assert_eq!(out[s.range.clone()], expected[..], "{}", s.name);
        }
    }

    #[test]
    fn lengths() {
        use crate::swimmer::Task::{Navigate, Swim};
        let at = |task, n| Scenario::checked(task, n).unwrap();
        assert_eq!(ObservationKind::JointAngles.len(at(Swim, 5)), 5);
        assert_eq!(ObservationKind::JointsToTarget.len(at(Navigate, 5)), 7);
        assert_eq!(ObservationKind::Full { time: None }.len(at(Swim, 5)), 23);
        // joints, to_target, body velocities: 14 + 2 + 45 at swimmer15.
        assert_eq!(
            ObservationKind::Full { time: None }.len(at(Navigate, 5)),
            25
        );
        assert_eq!(
            ObservationKind::Full { time: None }.len(at(Navigate, 14)),
            61
        );
        assert_eq!(
            ObservationKind::Full {
                time: Some(TimeFeature::SWIM)
            }
            .len(at(Swim, 5)),
            24
        );
    }
}
