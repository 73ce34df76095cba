//! Integrator-unit activation and synaptic sign constraints (paper §3.1, Fig. 2A).

/// The integrator unit's activation `f(z) = clamp(z, 0, 1)` (SWIMMER.md §1).
///
/// Written with two comparisons instead of `max`/`min` because (a) a NaN
/// input must have a defined output — it gives `0`, "no activity" — and
/// (b) Cortex-M4F has no `vmaxnm`, so `f32::max` would become a library call.
/// This equals `min(relu(z), 1) = relu(z) - relu(z - 1)`, the form used by the
/// MLP embedding ([`crate::embedding`]).
#[inline(always)]
pub fn activation(z: f32) -> f32 {
    if z > 0.0 {
        if z < 1.0 {
            z
        } else {
            1.0
        }
    } else {
        // Also reached for NaN: every comparison with NaN is false.
        0.0
    }
}

/// Whether a synapse excites (weight ≥ 0) or inhibits (weight ≤ 0) its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Sign {
    /// Effective weight is `max(w, 0)`.
    Excitatory,
    /// Effective weight is `min(w, 0)`.
    Inhibitory,
}

impl Sign {
    /// `+1.0` for excitatory, `-1.0` for inhibitory: the sign of a
    /// magnitude-1 initial weight.
    pub const fn unit(self) -> f32 {
        match self {
            Sign::Excitatory => 1.0,
            Sign::Inhibitory => -1.0,
        }
    }

    /// The sign constraint `c(w)`: excitatory `max(w, 0)`, inhibitory `min(w, 0)`.
    ///
    /// Total on all of `f32`: infinities keep their value when the sign is
    /// allowed and become `0` otherwise; **NaN maps to `0`** (no synapse),
    /// so the constrained value is never NaN. (The weight setters reject
    /// non-finite raw weights anyway; this makes the function safe on its own.)
    /// Zero of either sign maps to `+0.0`, so results compare equal bit for bit
    /// on every target.
    #[inline]
    pub const fn constrain(self, w: f32) -> f32 {
        match self {
            Sign::Excitatory => {
                if w > 0.0 {
                    w
                } else {
                    0.0
                }
            }
            Sign::Inhibitory => {
                if w < 0.0 {
                    w
                } else {
                    0.0
                }
            }
        }
    }

    /// Whether `w` has this sign (zero has both).
    pub const fn admits(self, w: f32) -> bool {
        match self {
            Sign::Excitatory => w >= 0.0,
            Sign::Inhibitory => w <= 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Hand-worked vectors; exact (tolerance 0): clamping returns inputs or constants.
    #[test]
    fn activation_vectors() {
        let cases: [(f32, f32); 10] = [
            (-2.0, 0.0),
            (-0.0, 0.0),
            (0.0, 0.0),
            (0.25, 0.25),
            (0.999, 0.999),
            (1.0, 1.0),
            (7.5, 1.0),
            (f32::INFINITY, 1.0),
            (f32::NEG_INFINITY, 0.0),
            (f32::NAN, 0.0),
        ];
        for (z, want) in cases {
            assert_eq!(activation(z).to_bits(), want.to_bits(), "f({z})");
        }
    }

    #[test]
    fn activation_is_two_relus() {
        let relu = |x: f32| if x > 0.0 { x } else { 0.0 };
        for k in -400..=400 {
            let z = k as f32 / 100.0;
            assert_eq!(activation(z), relu(z) - relu(z - 1.0), "z = {z}");
        }
    }

    #[test]
    fn constraint_vectors() {
        let e = Sign::Excitatory;
        let i = Sign::Inhibitory;
        assert_eq!(e.constrain(0.7), 0.7);
        assert_eq!(e.constrain(-0.7).to_bits(), 0.0f32.to_bits());
        assert_eq!(i.constrain(-0.7), -0.7);
        assert_eq!(i.constrain(0.7).to_bits(), 0.0f32.to_bits());
        assert_eq!(e.constrain(f32::INFINITY), f32::INFINITY);
        assert_eq!(e.constrain(f32::NEG_INFINITY), 0.0);
        assert_eq!(i.constrain(f32::NEG_INFINITY), f32::NEG_INFINITY);
        assert_eq!(e.constrain(f32::NAN).to_bits(), 0.0f32.to_bits());
        assert_eq!(i.constrain(f32::NAN).to_bits(), 0.0f32.to_bits());
        assert_eq!(i.constrain(-0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(e.unit(), 1.0);
        assert_eq!(i.unit(), -1.0);
    }
}
