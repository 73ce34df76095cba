//! The one joint-count type: how many joints (modules) a swimmer in this
//! project can have, checked once where a count enters (a flag, a config,
//! a weights file), and the sizes that follow from it.

//! It sits below everything that takes a count: the swimmer generator
//! (`swimmer::mjcf`) takes its range from here, and the host controller's
//! capacity (`policy::HOST_CAPACITY`) is [`MAX`], so neither can disagree
//! with this type.

/// Fewest joints.
pub const MIN: usize = 1;
/// Most joints: the swimmer generator writes bodies up to here, and the
/// host controller (`Controller<HOST_CAPACITY>`) holds that many modules.
pub const MAX: usize = 64;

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
