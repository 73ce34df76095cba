//! A steering law for target reaching: the target's position in the head
//! frame becomes the circuit's turn and speed commands (the high-level
//! controller above NCAP in the Control Suite's `swimmer` task, SWIMMER.md
//! §8; the reference code wires a fixed one the same way).
//!
//! The Control Suite's `to_target` is the nose-to-target vector in the head
//! frame. The swimmer swims towards its head's −y, and its right is −x, so
//! the law reads `right = −x` and `ahead = −y`:
//!
//! * turn `r = f(g_turn · right)`, `l = f(−g_turn · right)`: turning in
//!   proportion to how far the target lies to the side, saturating;
//! * speed `s = f(b_speed + g_speed · |ahead|)`: full speed while the target
//!   is far along the body axis, slower as the head comes level with it,
//!
//! with `f = clamp(·, 0, 1)` the circuit's own activation
//! ([`crate::synapse::activation`]). Three parameters, trainable like the
//! circuit's weights. **Any input gives commands in `[0, 1]`**: a target at
//! the nose gives no turn and `s = f(b_speed)`; ±∞ saturates; NaN (a failed
//! sensor) gives `0` for each product it enters, so no turn and speed
//! `f(NaN) = 0`, the body stops.

use crate::controller::Commands;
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

    /// The fixed law: full turn once the target is 0.1 m to the side and
    /// full speed once it is 0.1 m ahead or behind, the ranges at which the
    /// reference code's fixed controller switches (0.1 m and 0.12 m).
    pub const FIXED: Steering = Steering {
        turn_gain: 10.0,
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

    /// The commands for the target at `to_target` (nose to target in the
    /// head frame, metres): each in `[0, 1]` for any input.
    pub fn commands(&self, to_target: [f32; 2]) -> Commands {
        let right = -to_target[0];
        let ahead = -to_target[1];
        Commands {
            turn_right: f(self.turn_gain * right),
            turn_left: f(-(self.turn_gain * right)),
            speed: f(self.speed_bias + self.speed_gain * ahead.abs()),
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
    fn by_hand() {
        let s = Steering::FIXED;
        // 5 cm to the right (x = −0.05), 1 m ahead (y = −1): half a right
        // turn, full speed.
        let c = s.commands([-0.05, -1.0]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (0.5, 0.0, 1.0));
        // 0.2 m to the left: a full left turn; 3 cm behind: speed 0.3
        // (10 · 0.03 within an ulp).
        let c = s.commands([0.2, 0.03]);
        assert_eq!((c.turn_right, c.turn_left), (0.0, 1.0));
        assert!((c.speed - 0.3).abs() < 1e-6, "{}", c.speed);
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
        let c = Steering::FIXED.commands([f32::NAN, f32::NAN]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (0.0, 0.0, 0.0));
        // ±∞ saturates; a zero gain times ∞ is NaN, which gives 0.
        let c = Steering::FIXED.commands([f32::NEG_INFINITY, f32::INFINITY]);
        assert_eq!((c.turn_right, c.turn_left, c.speed), (1.0, 0.0, 1.0));
        let c = Steering::new([0.0; 3])
            .unwrap()
            .commands([f32::INFINITY, 1.0]);
        assert_eq!((c.turn_right, c.turn_left), (0.0, 0.0));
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
        assert_eq!(Steering::new([10.0, 0.0, 10.0]), Ok(Steering::FIXED));
        assert_eq!(Steering::FIXED.params(), [10.0, 0.0, 10.0]);
    }
}
