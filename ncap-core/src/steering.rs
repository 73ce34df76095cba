//! A steering law for target reaching: the target's position in the head
//! frame becomes the circuit's turn and speed commands (the high-level
//! controller above NCAP in the Control Suite's `swimmer` task, SWIMMER.md
//! §8; the reference code wires a fixed one the same way).
//!
//! The Control Suite's `to_target` is the nose-to-target vector in the head
//! frame. The swimmer swims towards its head's −y, and its right is −x, so
//! the law reads `right = −x` and `ahead = −y`, and:
//!
//! * turns in proportion to the target's **bearing** `β`, clamped:
//!   `r = f(g_turn · β)`, `l = f(−g_turn · β)`;
//! * sets the speed from how far the target lies along the body axis:
//!   `s = f(b_speed + g_speed · |ahead|)`: full speed while it is far ahead
//!   (or behind), slower as the head comes level with it,
//!
//! with `f = clamp(·, 0, 1)` the circuit's own activation
//! ([`crate::synapse::activation`]). Three parameters, trainable like the
//! circuit's weights.
//!
//! The bearing is measured without trigonometry, in quarter turns along
//! the diamond `|right| + |ahead| = 1` (the "diamond angle", monotone in the
//! true angle): 0 straight ahead, ±1 abeam (+ right), ±2 straight behind.
//! Behind the head the turn therefore stays strong instead of fading (a law
//! proportional to `right` alone loses a target the body has swum past: it
//! lies at `right ≈ 0` again, and the head's undulation flips the turn's
//! sign every half stroke). Straight behind turns right.
//!
//! **Any input gives commands in `[0, 1]`**: a target at the nose gives no
//! turn and `s = f(b_speed)`; coordinates beyond ±[`Steering::FAR`] count as
//! that far, so ±∞ saturates; a NaN coordinate (a failed sensor) gives no
//! turn and speed 0, the body stops.

use crate::commands::Commands;
use crate::error::Error;
use crate::synapse::activation as f;

/// The steering law's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Steering {
    turn_gain: f32,
    speed_bias: f32,
    speed_gain: f32,
}

impl Steering {
    /// Number of parameters.
    pub const PARAMS: usize = 3;

    /// Coordinates are clamped to ±`FAR` metres before use, so every
    /// product stays finite (a target 1000 km away steers like one at 1000 km).
    pub const FAR: f32 = 1e6;

    /// The fixed law: a full turn once the target is half a quarter turn
    /// (45°) off the body axis, and full speed once it is 0.1 m ahead or
    /// behind (the range at which the reference code's fixed controller
    /// switches speed, 0.1–0.12 m).
    pub const FIXED: Steering = Steering {
        turn_gain: 2.0,
        speed_bias: 0.0,
        speed_gain: 10.0,
    };

    /// A law from `[turn_gain, speed_bias, speed_gain]`; every value finite.
    /// `const`, so baked firmware checks its law at compile time.
    pub const fn new(params: [f32; 3]) -> Result<Self, Error> {
        let mut index = 0;
        while index < params.len() {
            if !params[index].is_finite() {
                return Err(Error::NonFiniteWeight { index });
            }
            index += 1;
        }
        let [turn_gain, speed_bias, speed_gain] = params;
        Ok(Steering {
            turn_gain,
            speed_bias,
            speed_gain,
        })
    }

    /// `[turn_gain, speed_bias, speed_gain]`.
    pub const fn params(&self) -> [f32; 3] {
        [self.turn_gain, self.speed_bias, self.speed_gain]
    }

    /// The target's bearing from `to_target` (nose to target in the head
    /// frame), in quarter turns on the diamond: in `[−2, 2]`, 0 ahead,
    /// positive to the right; NaN if a coordinate is NaN.
    pub fn bearing(to_target: [f32; 2]) -> f32 {
        Self::signals(to_target).map_or(f32::NAN, |(bearing, _)| bearing)
    }

    /// What the law reads of `to_target`: the bearing ([`Steering::bearing`])
    /// and the distance along the body axis, `|ahead|` (coordinates clamped
    /// to ±[`Steering::FAR`]); `None` if a coordinate is NaN. The parameters
    /// act on these two only, which is what lets a trainer differentiate
    /// the law.
    pub fn signals(to_target: [f32; 2]) -> Option<(f32, f32)> {
        if to_target[0].is_nan() || to_target[1].is_nan() {
            return None;
        }
        let right = (-to_target[0]).clamp(-Self::FAR, Self::FAR);
        let ahead = (-to_target[1]).clamp(-Self::FAR, Self::FAR);
        let l1 = right.abs() + ahead.abs();
        // At the nose (l1 = 0) there is no bearing to turn to.
        let front = if l1 > 0.0 { right / l1 } else { 0.0 };
        let bearing = if ahead < 0.0 {
            if front >= 0.0 {
                2.0 - front
            } else {
                -2.0 - front
            }
        } else {
            front
        };
        Some((bearing, ahead.abs()))
    }

    /// The commands for the target at `to_target` (nose to target in the
    /// head frame, metres): each in `[0, 1]` for any input.
    pub fn commands(&self, to_target: [f32; 2]) -> Commands {
        let Some((bearing, along)) = Self::signals(to_target) else {
            return Commands {
                turn_right: 0.0,
                turn_left: 0.0,
                speed: 0.0,
            };
        };
        let turn = self.turn_gain * bearing;
        Commands {
            turn_right: f(turn),
            turn_left: f(-turn),
            speed: f(self.speed_bias + self.speed_gain * along),
        }
    }
}

impl Default for Steering {
    fn default() -> Self {
        Steering::FIXED
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearing_by_hand() {
        // Ahead, abeam right and left, behind; the diagonals at ±0.5, ±1.5.
        assert_eq!(Steering::bearing([0.0, -1.0]), 0.0);
        assert_eq!(Steering::bearing([-1.0, 0.0]), 1.0);
        assert_eq!(Steering::bearing([1.0, 0.0]), -1.0);
        assert_eq!(Steering::bearing([0.0, 1.0]), 2.0);
        assert_eq!(Steering::bearing([-1.0, -1.0]), 0.5);
        assert_eq!(Steering::bearing([1.0, -1.0]), -0.5);
        assert_eq!(Steering::bearing([-1.0, 1.0]), 1.5);
        assert_eq!(Steering::bearing([1.0, 1.0]), -1.5);
        // Monotone in the true angle, all the way round.
        let mut last = -2.0f32;
        for k in 1..360 {
            let a = (k as f32 - 180.0).to_radians();
            // right = sin a, ahead = cos a.
            let b = Steering::bearing([-a.sin(), -a.cos()]);
            assert!(b >= last, "{k}: {b} < {last}");
            last = b;
        }
        assert!(Steering::bearing([f32::NAN, 1.0]).is_nan());
        assert!(Steering::bearing([0.0, f32::NAN]).is_nan());
        assert_eq!(Steering::bearing([0.0, 0.0]), 0.0);
    }

    #[test]
    fn by_hand() {
        let s = Steering::FIXED;
        // 1 m to the right, 3 m ahead: a quarter of a quarter turn
        // (right / (right + ahead) = 0.25), half a right turn, full speed.
        let c = s.commands([-1.0, -3.0]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (0.5, 0.0, 1.0));
        // Abeam to the left: a full left turn; 3 cm behind: speed 0.3.
        let c = s.commands([0.2, 0.03]);
        assert_eq!((c.turn_right, c.turn_left), (0.0, 1.0));
        assert!((c.speed - 0.3).abs() < 1e-6, "{}", c.speed);
        // Behind and barely to the right: still a full right turn (a law
        // proportional to the lateral offset would barely turn).
        let c = s.commands([-0.01, 1.0]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (1.0, 0.0, 1.0));
        // The target at the nose: no turn, speed f(bias) = 0.
        let c = s.commands([0.0, 0.0]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (0.0, 0.0, 0.0));
        let c = Steering::new([1.0, 0.25, 0.0])
            .unwrap()
            .commands([0.0, 0.0]);
        assert_eq!(c.speed, 0.25);
    }

    #[test]
    fn every_input_gives_commands_in_range() {
        let s = Steering::new([3.0, -0.5, 2.0]).unwrap();
        let specials = [
            0.0,
            -0.0,
            1e-45,
            1.0,
            -1.0,
            1e30,
            -1e30,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for &x in &specials {
            for &y in &specials {
                for law in [s, Steering::FIXED, Steering::new([0.0; 3]).unwrap()] {
                    let c = law.commands([x, y]);
                    for v in [c.turn_right, c.turn_left, c.speed] {
                        assert!((0.0..=1.0).contains(&v), "{x} {y}: {v}");
                    }
                    assert!(
                        c.turn_right == 0.0 || c.turn_left == 0.0,
                        "one side at a time"
                    );
                }
            }
        }
        // NaN: no turn, and the body stops.
        for t in [[f32::NAN, f32::NAN], [f32::NAN, -1.0], [-1.0, f32::NAN]] {
            let c = Steering::FIXED.commands(t);
            assert_eq!((c.turn_right, c.turn_left, c.speed), (0.0, 0.0, 0.0));
        }
        // ±∞ counts as far: ahead and to the right, a full right turn.
        let c = Steering::FIXED.commands([f32::NEG_INFINITY, f32::NEG_INFINITY]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (1.0, 0.0, 1.0));
        let c = Steering::FIXED.commands([0.0, f32::NEG_INFINITY]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (0.0, 0.0, 1.0));
    }

    #[test]
    fn parameters_must_be_finite() {
        assert_eq!(
            Steering::new([1.0, f32::NAN, 0.0]),
            Err(Error::NonFiniteWeight { index: 1 })
        );
        assert_eq!(
            Steering::new([1.0, 0.0, f32::INFINITY]),
            Err(Error::NonFiniteWeight { index: 2 })
        );
        assert_eq!(Steering::new([2.0, 0.0, 10.0]), Ok(Steering::FIXED));
        assert_eq!(Steering::FIXED.params(), [2.0, 0.0, 10.0]);
    }
}
