//! A tiny seeded generator for weight initialisation without `std`.
//!
//! SplitMix64 (Steele, Lea & Flood 2014): 64-bit state, passes BigCrush, and
//! every seed (including 0) gives a full-period stream. Initialisation draws
//! a handful of numbers, so statistical quality beyond that is irrelevant;
//! what matters is that the same seed gives the same weights on every target.

/// SplitMix64 stream.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A stream determined by `seed`.
    pub const fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 24 random bits (every value exactly representable).
    pub fn next_unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// A fair coin: `+1.0` or `-1.0`.
    pub fn next_sign(&mut self) -> f32 {
        if self.next_u64() >> 63 == 0 {
            1.0
        } else {
            -1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        // First outputs of SplitMix64 for seed 0, from the published
        // reference implementation's definition.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn unit_range_and_signs() {
        let mut r = SplitMix64::new(42);
        let (mut plus, mut minus): (i32, i32) = (0, 0);
        for _ in 0..10_000 {
            let u = r.next_unit_f32();
            assert!((0.0..1.0).contains(&u));
            if r.next_sign() > 0.0 {
                plus += 1
            } else {
                minus += 1
            }
        }
        // Binomial(10000, 0.5): 5 sigma is 250.
        assert!((plus - minus).abs() < 500, "{plus} vs {minus}");
    }
}
