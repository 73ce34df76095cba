//! The one joint-count type: how many joints (modules) a swimmer in this
//! project can have, checked once where a count enters (a flag, a config,
//! a weights file), and the sizes that follow from it.

use crate::policy::HOST_CAPACITY;

/// Fewest joints.
pub const MIN: usize = 1;
/// Most joints: the swimmer generator writes bodies up to here, and the
/// host controller (`Controller<HOST_CAPACITY>`) holds that many modules.
pub const MAX: usize = 64;

// The generator's range and the host controller's capacity must cover
// every count this type admits.
const _: () = assert!(MAX <= HOST_CAPACITY, "raise HOST_CAPACITY to MAX joints");
const _: () = assert!(
    MIN == crate::swimmer::mjcf::MIN_JOINTS && MAX == crate::swimmer::mjcf::MAX_JOINTS,
    "the swimmer generator's range is this type's"
);

/// A joint count in `MIN..=MAX`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Joints(usize);

/// A joint count outside `MIN..=MAX`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{found} joints is outside {MIN}..={MAX} (the swimmer generator's and the host controller's range)")]
pub struct JointsError {
    /// The count given.
    pub found: usize,
}

impl Joints {
    /// `n` joints, if in range.
    pub fn new(n: usize) -> Result<Joints, JointsError> {
        if (MIN..=MAX).contains(&n) {
            Ok(Joints(n))
        } else {
            Err(JointsError { found: n })
        }
    }

    /// The count.
    pub fn get(self) -> usize {
        self.0
    }
}

/// Length of the body velocities at `joints` joints: `(vx, vy, ωz)` for
/// each of the `joints + 1` bodies.
pub fn body_velocities_len(joints: usize) -> usize {
    3 * (joints + 1)
}

/// Length of the full observation (joint angles, then body velocities)
/// that learned policies read, before any time feature.
pub fn full_observation_len(joints: usize) -> usize {
    joints + body_velocities_len(joints)
}

/// Length of the full observation of `task`: [`full_observation_len`],
/// plus the two components of `to_target` in the navigate task.
pub fn task_observation_len(joints: usize, task: crate::swimmer::Task) -> usize {
    full_observation_len(joints)
        + match task {
            crate::swimmer::Task::Swim => 0,
            crate::swimmer::Task::Navigate => 2,
        }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_and_sizes() {
        assert_eq!(Joints::new(5).unwrap().get(), 5);
        assert!(Joints::new(0).is_err());
        assert!(Joints::new(MAX).is_ok());
        let e = Joints::new(MAX + 1).unwrap_err();
        assert!(e.to_string().contains("65 joints is outside 1..=64"), "{e}");
        assert_eq!(full_observation_len(5), 5 + 18);
    }
}
