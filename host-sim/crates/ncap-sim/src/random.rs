//! Seeded randomness helpers shared by reset, initialisation and training.
//! Randomness enters the project only through explicit seeds.

use rand::Rng;

/// Uniform in [0, 1) with 53 random bits, from any generator.
pub fn unit_f64(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}
