//! The head oscillator: two anti-phase waves `o^d`, `o^v` driven by a step
//! counter (paper §3.3, "muscle wave initiation"; Appendix A.3).
//!
//! The state is the *phase* `t mod period`, advanced with its own wrap at
//! `period`, not a raw counter reduced modulo `period` on every call. A raw
//! `u32` counter at 33 Hz wraps after 4.1 years, and `2^32` is not a multiple
//! of 60, so `t mod 60` would jump at the wrap; the phase here never does.
//! [`Oscillator::steps`] is a separate `u64` counter, kept for telemetry only
//! (it wraps after 1.8e10 years at 33 Hz, and its wrap cannot affect the phase).

use crate::error::Error;

/// The periodic function of the oscillator unit (paper Fig. 2B).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Waveform {
    /// `o^d = 1, o^v = 0` while `phase < width`, else `o^d = 0, o^v = 1`.
    /// The paper's choice.
    Square,
    /// Half-wave rectified sines in anti-phase: with `x = sin(2π·phase/period)`,
    /// `o^d = max(x, 0)` and `o^v = max(-x, 0)`. `width` is ignored; `o^d` is
    /// non-zero in the first half period, like the square wave with
    /// `width = period / 2`. See [`sine_of_phase`] for how `x` is computed.
    Sine,
}

crate::named!(Waveform, "waveform", {
    Square => "square",
    Sine => "sine",
});
#[cfg(feature = "serde")]
crate::named_serde!(Waveform);

/// The oscillator unit: phase state plus its configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Oscillator {
    waveform: Waveform,
    period: u32,
    width: u32,
    phase: u32,
    steps: u64,
}

impl Oscillator {
    /// The paper's swimmer oscillator: square wave, period 60, width 30.
    pub const SWIM: Oscillator = Oscillator {
        waveform: Waveform::Square,
        period: 60,
        width: 30,
        phase: 0,
        steps: 0,
    };

    /// A new oscillator at phase 0.
    ///
    /// Square waves need `0 < width < period` (otherwise one side never
    /// fires); sine waves need `2 <= period <= MAX_SINE_PERIOD`. `width` is
    /// stored either way.
    pub const fn new(waveform: Waveform, period: u32, width: u32) -> Result<Self, Error> {
        let ok = match waveform {
            Waveform::Square => width > 0 && width < period,
            Waveform::Sine => period >= 2 && period <= MAX_SINE_PERIOD,
        };
        if !ok {
            return Err(Error::Oscillator { period, width });
        }
        Ok(Oscillator {
            waveform,
            period,
            width,
            phase: 0,
            steps: 0,
        })
    }

    /// The waveform.
    pub const fn waveform(&self) -> Waveform {
        self.waveform
    }

    /// Period in control steps.
    pub const fn period(&self) -> u32 {
        self.period
    }

    /// Width of the dorsal half in control steps (square wave).
    pub const fn width(&self) -> u32 {
        self.width
    }

    /// The current phase, `t mod period`, where `t` counts steps since reset.
    pub const fn phase(&self) -> u32 {
        self.phase
    }

    /// Control steps since the last reset (wrapping at `2^64`; telemetry only).
    pub const fn steps(&self) -> u64 {
        self.steps
    }

    /// Back to step 0 (phase 0).
    pub fn reset(&mut self) {
        self.phase = 0;
        self.steps = 0;
    }

    /// Jump to step `t`, as if `t` steps had passed since reset.
    pub fn seek(&mut self, t: u64) {
        // period >= 1 by construction, so the remainder cannot panic; it is
        // below period, so it fits in u32.
        self.phase = (t % u64::from(self.period.max(1))) as u32;
        self.steps = t;
    }

    /// Advance by one control step.
    #[inline]
    pub fn advance(&mut self) {
        self.phase += 1;
        if self.phase >= self.period {
            self.phase = 0;
        }
        self.steps = self.steps.wrapping_add(1);
    }

    /// The outputs `(o^d, o^v)` at the current phase, each in `[0, 1]`, at
    /// most one of them non-zero (the two sides fire in turn; the lean step,
    /// `Controller::step_lean`, relies on it).
    #[inline]
    pub fn output(&self) -> (f32, f32) {
        match self.waveform {
            Waveform::Square => {
                if self.phase < self.width {
                    (1.0, 0.0)
                } else {
                    (0.0, 1.0)
                }
            }
            // Half-wave rectification into the two sides is the same split
            // that turns a joint angle into dorsal and ventral bending.
            Waveform::Sine => crate::observation::split(sine_of_phase(self.phase, self.period)),
        }
    }
}

/// Longest sine period, in control steps (2³⁰: 1 year at 33 Hz is 2³⁰ steps).
pub const MAX_SINE_PERIOD: u32 = 1 << 30;

/// `sin(2π · phase / period)` in f32, from the integer phase.
///
/// The quadrant and the offset within it come from exact integer
/// arithmetic, so the polynomial only sees angles in `[0, π/2]`, where the
/// odd Taylor series to `x¹¹` is accurate to 6e-8 (below f32 rounding). Only
/// `+ − ×  ÷` on f32: the same bits on every target, no f64 soft-float or
/// range-reduction tables in the firmware (libm's `sinf` costs ~4 KB of flash
/// on a Cortex-M4F).
pub fn sine_of_phase(phase: u32, period: u32) -> f32 {
    // u32 arithmetic (no 64-bit division routine on the MCU): periods are
    // limited to MAX_SINE_PERIOD, so 4 · phase cannot overflow.
    let period = period.clamp(1, MAX_SINE_PERIOD);
    let four = 4 * phase.min(period - 1);
    let quadrant = four / period;
    let offset = four - quadrant * period; // in [0, period)
                                           // Quadrants 1 and 3 run the quarter wave backwards.
    let num = if quadrant % 2 == 0 {
        offset
    } else {
        period - offset
    };
    let a = (num as f32 / period as f32) * core::f32::consts::FRAC_PI_2;
    let a2 = a * a;
    let s = a
        * (1.0
            + a2 * (-1.0 / 6.0
                + a2 * (1.0 / 120.0
                    + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0 - a2 / 39_916_800.0)))));
    if quadrant >= 2 {
        -s
    } else {
        s
    }
}

impl Default for Oscillator {
    fn default() -> Self {
        Oscillator::SWIM
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_wave_matches_spec() {
        // SWIMMER.md §1: od = 1 while t mod 60 < 30, else ov = 1.
        let mut osc = Oscillator::SWIM;
        for t in 0..600u32 {
            let want = if t % 60 < 30 { (1.0, 0.0) } else { (0.0, 1.0) };
            assert_eq!(osc.output(), want, "t = {t}");
            assert_eq!(osc.phase(), t % 60);
            osc.advance();
        }
        assert_eq!(osc.steps(), 600);
        osc.reset();
        assert_eq!((osc.phase(), osc.steps()), (0, 0));
    }

    #[test]
    fn sine_wave_vectors() {
        let mut osc = Oscillator::new(Waveform::Sine, 4, 0).unwrap();
        // Phase 0: sin 0 = 0; phase 1: sin(pi/2) = 1; phase 3: sin(3pi/2) = -1.
        assert_eq!(osc.output(), (0.0, 0.0));
        osc.advance();
        assert!((osc.output().0 - 1.0).abs() < 1e-6 && osc.output().1 == 0.0);
        osc.advance();
        let (d, v) = osc.output();
        assert!(d.abs() < 1e-6 && v.abs() < 1e-6, "phase 2: ({d}, {v})");
        osc.advance();
        assert!(osc.output().0 == 0.0 && (osc.output().1 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn sine_of_phase_matches_f64_sin() {
        for period in [2u32, 3, 4, 7, 60, 61, 1000, 65_537, MAX_SINE_PERIOD] {
            for phase in (0..period).step_by((period as usize / 200).max(1)) {
                let want = (core::f64::consts::TAU * phase as f64 / period as f64).sin();
                let got = sine_of_phase(phase, period) as f64;
                // f32 rounding of the angle and the polynomial: a few 1e-7.
                assert!(
                    (got - want).abs() < 4e-7,
                    "{phase}/{period}: {got} vs {want}"
                );
            }
        }
        assert_eq!(sine_of_phase(0, 60), 0.0);
        assert_eq!(sine_of_phase(30, 60), 0.0);
        assert!((sine_of_phase(15, 60) - 1.0).abs() < 2e-7);
    }

    #[test]
    fn invalid_configurations_are_rejected() {
        for (p, w) in [(60, 0), (60, 60), (60, 61), (0, 0)] {
            assert_eq!(
                Oscillator::new(Waveform::Square, p, w),
                Err(Error::Oscillator {
                    period: p,
                    width: w
                })
            );
        }
        assert!(Oscillator::new(Waveform::Sine, 1, 0).is_err());
        assert!(Oscillator::new(Waveform::Sine, 2, 0).is_ok());
        assert!(Oscillator::new(Waveform::Sine, MAX_SINE_PERIOD, 0).is_ok());
        assert!(Oscillator::new(Waveform::Sine, MAX_SINE_PERIOD + 1, 0).is_err());
    }

    #[test]
    fn seek_is_counter_mod_period() {
        let mut osc = Oscillator::SWIM;
        osc.seek(u64::MAX);
        assert_eq!(osc.phase(), (u64::MAX % 60) as u32);
        osc.advance();
        // The telemetry counter wraps to 0, the phase simply continues.
        assert_eq!(osc.steps(), 0);
        assert_eq!(osc.phase(), ((u64::MAX % 60) as u32 + 1) % 60);
    }
}
