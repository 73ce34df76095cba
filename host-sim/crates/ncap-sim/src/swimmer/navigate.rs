//! The Control Suite's own swimmer task, target reaching (`swimmer6`,
//! `swimmer15`; SWIMMER.md §8), as the pure functions it is made of: where
//! the target goes at a reset, what the swimmer sees of it, and the reward.
//! [`crate::swimmer::SwimTask`] wires them into the episode.

/// The target geom's radius in the Control Suite's MJCF.
pub const TARGET_SIZE: f64 = 0.1;
/// The target's height (its geom's z in the Control Suite's MJCF), m.
pub const TARGET_HEIGHT: f64 = 0.05;
/// The chance of a "close" target at a reset.
pub const CLOSE_PROBABILITY: f64 = 0.2;
/// Half-size of the box a close target is drawn in, metres.
pub const CLOSE_BOX: f64 = 0.3;
/// Half-size of the box any other target is drawn in, metres.
pub const FAR_BOX: f64 = 2.0;

/// The target's `(x, y)` from three uniform draws in `[0, 1)`, taken in the
/// Control Suite's order after the joints: whether it is close, then x and
/// y uniform in `[-box, box)`.
pub fn target_position(close: f64, ux: f64, uy: f64) -> (f64, f64) {
    let half = if close < CLOSE_PROBABILITY {
        CLOSE_BOX
    } else {
        FAR_BOX
    };
    (-half + 2.0 * half * ux, -half + 2.0 * half * uy)
}

/// `to_target`: the nose-to-target vector in the head frame, x and y only
/// (`(target − nose) · head_xmat`, the rows of `head_xmat` as MuJoCo stores
/// the 3 × 3 orientation, row-major, its columns the head's axes).
pub fn to_target(target: [f64; 3], nose: [f64; 3], head_xmat: &[f64; 9]) -> [f64; 2] {
    let v = [
        target[0] - nose[0],
        target[1] - nose[1],
        target[2] - nose[2],
    ];
    let axis = |j: usize| v[0] * head_xmat[j] + v[1] * head_xmat[3 + j] + v[2] * head_xmat[6 + j];
    [axis(0), axis(1)]
}

/// The reward: `tolerance(d, bounds = (0, size), margin = 5 · size,
/// sigmoid = 'long_tail')` of the distance `d = |to_target|` (the head-frame
/// x-y distance, as the Control Suite measures it): 1 inside the target,
/// `1 / ((x · s)² + 1)` outside, `x = (d − size) / margin`, `s = √(1/0.1 − 1)`,
/// so 0.1 at one margin. NaN gives 0.
pub fn reward(to_target: [f64; 2], size: f64) -> f64 {
    let d = to_target[0].hypot(to_target[1]);
    if d <= size {
        return 1.0;
    }
    let margin = 5.0 * size;
    let x = (d - size) / margin;
    let scale = (1.0 / 0.1 - 1.0f64).sqrt();
    let r = 1.0 / ((x * scale).powi(2) + 1.0);
    if r.is_nan() {
        0.0
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_by_hand() {
        assert_eq!(reward([0.0, 0.0], TARGET_SIZE), 1.0);
        assert_eq!(reward([0.06, 0.08], TARGET_SIZE), 1.0); // d = 0.1 exactly
                                                            // One margin outside (d = 0.1 + 0.5): 0.1.
        let r = reward([0.6, 0.0], TARGET_SIZE);
        assert!((r - 0.1).abs() < 1e-12, "{r}");
        // Half a margin: 1 / (0.25 · 9 + 1) = 1 / 3.25.
        let r = reward([0.0, -0.35], TARGET_SIZE);
        assert!((r - 1.0 / 3.25).abs() < 1e-12, "{r}");
        assert_eq!(reward([f64::NAN, 0.0], TARGET_SIZE), 0.0);
        assert_eq!(reward([f64::INFINITY, 0.0], TARGET_SIZE), 0.0);
    }

    #[test]
    fn to_target_in_the_head_frame() {
        let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(
            to_target([1.0, 2.0, 0.05], [0.0, 0.5, 0.05], &identity),
            [1.0, 1.5]
        );
        // The head turned 90° about z: its x axis is world y, its y axis
        // world −x (columns of xmat). A target at world +x lies along the
        // head's −y, i.e. straight ahead of a swimmer that swims to −y.
        let turned = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(
            to_target([2.0, 0.0, 0.0], [0.0, 0.0, 0.0], &turned),
            [0.0, -2.0]
        );
    }

    #[test]
    fn targets_land_in_their_boxes() {
        assert_eq!(target_position(0.1, 0.0, 0.5), (-0.3, 0.0));
        assert_eq!(target_position(0.5, 0.0, 0.75), (-2.0, 1.0));
        let (x, y) = target_position(0.19999, 0.999_999, 0.999_999);
        assert!(x < 0.3 && y < 0.3 && x > 0.29);
    }
}
