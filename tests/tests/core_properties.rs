//! Properties of ncap-core over the whole input space (proptest).

use ncap_core::{
    Architecture, Controller, Init, Oscillator, Sharing, Sign, SignConstraint, Steering, Synapse,
    Waveform, Weights,
};
use proptest::prelude::*;

const CAP: usize = 16;

/// Any f32 at all, with the special values heavily represented.
fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(f32::MIN),
        Just(f32::MIN_POSITIVE),
        Just(-f32::MIN_POSITIVE),
        Just(1e-45),
        Just(-1e-45),
        Just(0.0),
        Just(-0.0),
        -10.0f32..10.0,
        any::<f32>(),
    ]
}

fn finite_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::MAX),
        Just(f32::MIN),
        Just(1e-45),
        Just(0.0),
        -1e30f32..1e30,
        -3.0f32..3.0,
    ]
}

/// Finite weights with the values that test the lean step's zero handling:
/// `-0.0`, subnormals, and magnitudes whose products underflow or exceed 1.
fn weight_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(1e-45),
        Just(-1e-45),
        Just(1e-30),
        Just(-1e-30),
        Just(f32::MAX),
        Just(f32::MIN),
        -3.0f32..3.0,
        -1e30f32..1e30,
    ]
}

fn any_arch() -> impl Strategy<Value = Architecture> {
    (any::<bool>(), any::<bool>(), any::<bool>(), any::<bool>()).prop_map(
        |(shared, constrained, turn, speed)| Architecture {
            sharing: if shared {
                Sharing::Shared
            } else {
                Sharing::Unshared
            },
            signs: if constrained {
                SignConstraint::Constrained
            } else {
                SignConstraint::Unconstrained
            },
            turn,
            speed,
        },
    )
}

fn constrained(mut a: Architecture) -> Architecture {
    a.signs = SignConstraint::Constrained;
    a
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// c⁺(w) ≥ 0 and c⁻(w) ≤ 0 for every raw f32; NaN maps to 0.
    #[test]
    fn sign_constraint_is_total(w in any_f32()) {
        let e = Sign::Excitatory.constrain(w);
        let i = Sign::Inhibitory.constrain(w);
        prop_assert!(e >= 0.0 && !e.is_nan());
        prop_assert!(i <= 0.0 && !i.is_nan());
        if w.is_nan() {
            prop_assert_eq!(e.to_bits(), 0);
            prop_assert_eq!(i.to_bits(), 0);
        }
    }

    /// Through the weight setters: finite raw weights become effective weights
    /// with the synapse's sign; non-finite ones are rejected and change nothing.
    #[test]
    fn effective_weights_keep_their_sign(
        arch in any_arch().prop_map(constrained),
        modules in 1usize..=CAP,
        raw in proptest::collection::vec(any_f32(), 1..200),
    ) {
        let mut w = Weights::<CAP>::constant(arch, modules).unwrap();
        let count = w.param_count();
        for (k, &v) in raw.iter().enumerate() {
            let index = k % count;
            let before = w;
            match w.set_param(index, v) {
                Ok(()) => prop_assert!(v.is_finite()),
                Err(_) => {
                    prop_assert!(!v.is_finite());
                    prop_assert_eq!(w, before);
                }
            }
        }
        for index in 0..count {
            let eff = w.effective(index).unwrap();
            match w.param_info(index).unwrap().synapse.sign() {
                Sign::Excitatory => prop_assert!(eff >= 0.0, "{index}: {eff}"),
                Sign::Inhibitory => prop_assert!(eff <= 0.0, "{index}: {eff}"),
            }
        }
    }

    /// Every activation in [0, 1], every action finite in [−1, 1], for any
    /// joint angles and any finite weights of any architecture.
    #[test]
    fn activity_and_actions_are_bounded(
        arch in any_arch(),
        modules in 1usize..=CAP,
        weights in proptest::collection::vec(finite_f32(), 200),
        angles in proptest::collection::vec(any_f32(), CAP * 6),
        commands in (0.0f32..=1.0, 0.0f32..=1.0, 0.0f32..=1.0),
        sine in any::<bool>(),
    ) {
        let mut w = Weights::<CAP>::constant(arch, modules).unwrap();
        let count = w.param_count();
        w.write_params(&weights[..count]).unwrap();
        let osc = if sine {
            Oscillator::new(Waveform::Sine, 37, 0).unwrap()
        } else {
            Oscillator::SWIM
        };
        let mut c = Controller::new(w, osc);
        if arch.turn {
            c.set_turn(commands.0, commands.1).unwrap();
        }
        if arch.speed {
            c.set_speed(commands.2).unwrap();
        }
        let mut actions = [0.0f32; CAP];
        for chunk in angles.chunks(CAP).take(6) {
            c.step(&chunk[..modules], &mut actions[..modules]).unwrap();
            let unit = |x: f32| (0.0..=1.0).contains(&x);
            let (od, ov) = c.activity().oscillator();
            prop_assert!(unit(od) && unit(ov));
            for m in c.activity().modules_iter() {
                for x in [m.qd, m.qv, m.bd, m.bv, m.md, m.mv] {
                    prop_assert!(unit(x), "activity {x} outside [0, 1]");
                }
            }
            for &a in &actions[..modules] {
                prop_assert!(a.is_finite() && (-1.0..=1.0).contains(&a), "action {a}");
            }
        }
    }

    /// The lean step (no activity record) gives the recording step's actions
    /// bit for bit, for any architecture, any finite weights (zeros of both
    /// signs and underflowing products included, set raw or as effective
    /// values), any joint angles, commands and waveform, over several steps.
    #[test]
    fn lean_step_equals_step_bit_for_bit(
        arch in any_arch(),
        modules in 1usize..=CAP,
        weights in proptest::collection::vec(weight_f32(), 200),
        as_effective in any::<bool>(),
        angles in proptest::collection::vec(any_f32(), CAP * 8),
        commands in (0.0f32..=1.0, 0.0f32..=1.0, 0.0f32..=1.0),
        sine in any::<bool>(),
        start in 0u64..200,
    ) {
        let count = arch.param_count(modules);
        let w = if as_effective {
            // from_effective admits only the right signs when constrained:
            // give every value its synapse's sign (zeros keep theirs).
            let probe = Weights::<CAP>::constant(arch, modules).unwrap();
            let values: Vec<f32> = (0..count)
                .map(|i| {
                    let v = weights[i];
                    match (arch.signs, probe.param_info(i).unwrap().synapse.sign()) {
                        (SignConstraint::Unconstrained, _) => v,
                        (_, Sign::Excitatory) => if v < 0.0 { -v } else { v },
                        (_, Sign::Inhibitory) => if v > 0.0 { -v } else { v },
                    }
                })
                .collect();
            Weights::<CAP>::from_effective(arch, modules, &values).unwrap()
        } else {
            let mut w = Weights::<CAP>::constant(arch, modules).unwrap();
            w.write_params(&weights[..count]).unwrap();
            w
        };
        let osc = if sine {
            Oscillator::new(Waveform::Sine, 37, 0).unwrap()
        } else {
            Oscillator::SWIM
        };
        let mut full = Controller::new(w, osc);
        if arch.turn {
            full.set_turn(commands.0, commands.1).unwrap();
        }
        if arch.speed {
            full.set_speed(commands.2).unwrap();
        }
        full.seek(start);
        let mut lean = full;
        let (mut a, mut b) = ([0.0f32; CAP], [0.0f32; CAP]);
        for chunk in angles.chunks(CAP) {
            full.step(&chunk[..modules], &mut a[..modules]).unwrap();
            lean.step_lean(&chunk[..modules], &mut b[..modules]).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a[..modules]), bits(&b[..modules]), "input {:?}", &chunk[..modules]);
            prop_assert_eq!(full.oscillator(), lean.oscillator());
        }
        // Wrong lengths: the same errors, and nothing changes.
        let before = lean;
        prop_assert_eq!(
            lean.step_lean(&angles[..modules + 1], &mut b[..modules]),
            full.step(&angles[..modules + 1], &mut a[..modules])
        );
        prop_assert_eq!(lean, before);
    }

    /// Steering from any target position (NaN and ±∞ included) with any
    /// finite law gives commands in [0, 1] and a controller that still
    /// acts finitely in [−1, 1]; without both inputs it is refused and
    /// nothing changes.
    #[test]
    fn steering_from_any_target_keeps_the_controller_bounded(
        law in proptest::array::uniform3(finite_f32()),
        targets in proptest::collection::vec((any_f32(), any_f32()), 1..40),
        modules in 1usize..=CAP,
    ) {
        let law = Steering::new(law).unwrap();
        let arch = Architecture { turn: true, speed: true, ..Architecture::SWIM };
        let mut c = Controller::new(Weights::<CAP>::constant(arch, modules).unwrap(), Oscillator::SWIM);
        let mut a = [0.0f32; CAP];
        for (x, y) in targets {
            let cmd = c.steer(&law, [x, y]).unwrap();
            for v in [cmd.turn_right, cmd.turn_left, cmd.speed] {
                prop_assert!((0.0..=1.0).contains(&v), "{x} {y}: {v}");
            }
            prop_assert_eq!(c.commands(), cmd);
            c.step(&[0.1; CAP][..modules], &mut a[..modules]).unwrap();
            prop_assert!(a[..modules].iter().all(|v| v.is_finite() && v.abs() <= 1.0));
        }
        let mut swim = Controller::<CAP>::swim(modules).unwrap();
        let before = swim;
        prop_assert!(swim.steer(&law, [0.0, 1.0]).is_err());
        prop_assert_eq!(swim, before);
    }

    /// The oscillator drives one side at a time: both outputs in [0, 1] and
    /// at most one non-zero, for either waveform at any period and phase.
    #[test]
    fn oscillator_sides_fire_in_turn(period in 2u32..400, width in 1u32..400, t in any::<u64>()) {
        for waveform in [Waveform::Square, Waveform::Sine] {
            let Ok(mut osc) = Oscillator::new(waveform, period, width) else { continue };
            osc.seek(t);
            for _ in 0..8 {
                let (od, ov) = osc.output();
                prop_assert!((0.0..=1.0).contains(&od) && (0.0..=1.0).contains(&ov));
                prop_assert!(od == 0.0 || ov == 0.0, "{waveform:?} {od} {ov}");
                osc.advance();
            }
        }
    }

    /// Shared and unshared layouts holding equal values give identical outputs.
    #[test]
    fn shared_equals_unshared_with_equal_values(
        arch in any_arch(),
        modules in 1usize..=CAP,
        values in proptest::collection::vec(-2.0f32..2.0, 6),
        angles in proptest::collection::vec(any_f32(), CAP * 4),
        commands in (0.0f32..=1.0, 0.0f32..=1.0, 0.0f32..=1.0),
    ) {
        let shared_arch = Architecture { sharing: Sharing::Shared, ..arch };
        let unshared_arch = Architecture { sharing: Sharing::Unshared, ..arch };
        let mut shared = Weights::<CAP>::constant(shared_arch, modules).unwrap();
        let mut unshared = Weights::<CAP>::constant(unshared_arch, modules).unwrap();
        // The shared parameters in flat order, then every unshared parameter
        // takes the value of its synapse type.
        let value_of = |s: Synapse| values[Synapse::ALL.iter().position(|&x| x == s).unwrap()];
        for i in 0..shared.param_count() {
            let s = shared.param_info(i).unwrap().synapse;
            shared.set_param(i, value_of(s)).unwrap();
        }
        for i in 0..unshared.param_count() {
            let s = unshared.param_info(i).unwrap().synapse;
            unshared.set_param(i, value_of(s)).unwrap();
        }
        let mut a = Controller::new(shared, Oscillator::SWIM);
        let mut b = Controller::new(unshared, Oscillator::SWIM);
        if arch.turn {
            a.set_turn(commands.0, commands.1).unwrap();
            b.set_turn(commands.0, commands.1).unwrap();
        }
        if arch.speed {
            a.set_speed(commands.2).unwrap();
            b.set_speed(commands.2).unwrap();
        }
        let (mut xa, mut xb) = ([0.0f32; CAP], [0.0f32; CAP]);
        for chunk in angles.chunks(CAP) {
            a.step(&chunk[..modules], &mut xa[..modules]).unwrap();
            b.step(&chunk[..modules], &mut xb[..modules]).unwrap();
            for k in 0..modules {
                prop_assert_eq!(xa[k].to_bits(), xb[k].to_bits());
            }
        }
    }

    /// Changing N up and down never fails within capacity, always fails
    /// outside it, and a failed change leaves the controller as it was.
    #[test]
    fn module_count_changes(
        arch in any_arch(),
        start in 1usize..=CAP,
        seed in any::<u64>(),
        targets in proptest::collection::vec(0usize..=CAP + 3, 1..40),
    ) {
        let w = Weights::<CAP>::new(arch, start, Init::Uniform, seed).unwrap();
        let mut c = Controller::new(w, Oscillator::SWIM);
        let mut actions = [0.0f32; CAP];
        for n in targets {
            let before = c;
            match c.set_modules(n) {
                Ok(()) => {
                    prop_assert!((1..=CAP).contains(&n));
                    prop_assert_eq!(c.modules(), n);
                    prop_assert_eq!(c.weights().param_count(), arch.param_count(n));
                    c.step(&[0.1; CAP][..n], &mut actions[..n]).unwrap();
                }
                Err(_) => {
                    prop_assert!(n == 0 || n > CAP);
                    prop_assert_eq!(c, before);
                }
            }
        }
    }

    /// Shared weights are unchanged by any change of N.
    #[test]
    fn shared_weights_survive_transfer(
        seed in any::<u64>(),
        targets in proptest::collection::vec(1usize..=CAP, 1..10),
    ) {
        let w = Weights::<CAP>::new(Architecture::SWIM, 5, Init::Uniform, seed).unwrap();
        let mut c = Controller::new(w, Oscillator::SWIM);
        let mut before = [0.0f32; 4];
        w.read_params(&mut before).unwrap();
        for n in targets {
            c.set_modules(n).unwrap();
        }
        let mut after = [0.0f32; 4];
        c.weights().read_params(&mut after).unwrap();
        prop_assert_eq!(before, after);
    }

    /// The oscillator's phase sequence is exact over long runs starting
    /// anywhere, including across the u32 and u64 wrap points of a counter.
    #[test]
    fn oscillator_phase_is_exact_across_wraps(
        period in 2u32..500,
        width_frac in 0.01f64..0.99,
        start in prop_oneof![
            Just(0u64),
            Just(u32::MAX as u64 - 5_000),
            Just(u64::MAX - 5_000),
            any::<u64>(),
        ],
    ) {
        let width = ((period as f64 * width_frac) as u32).clamp(1, period - 1);
        let mut osc = Oscillator::new(Waveform::Square, period, width).unwrap();
        osc.seek(start);
        // The true step index is unbounded: start + k, computed in u128.
        for k in 0..20_000u128 {
            let t = start as u128 + k;
            let phase = (t % period as u128) as u32;
            prop_assert_eq!(osc.phase(), phase);
            let want = if phase < width { (1.0, 0.0) } else { (0.0, 1.0) };
            prop_assert_eq!(osc.output(), want);
            osc.advance();
        }
    }
}

/// The paper's rate: 33 Hz for ten years is ~1.04e10 steps, past 2^32.
/// Jump the oscillator there and check the wave is continuous at the point
/// where a u32 counter would have wrapped.
#[test]
fn no_glitch_where_a_u32_counter_wraps() {
    let mut osc = Oscillator::SWIM;
    let wrap = 1u64 << 32;
    osc.seek(wrap - 100);
    let mut run = 0u32; // length of the current constant stretch
    let mut last = osc.output();
    let mut stretches = 0; // complete stretches seen (the first is partial)
    for _ in 0..200 {
        osc.advance();
        let now = osc.output();
        if now == last {
            run += 1;
        } else {
            if stretches > 0 {
                assert_eq!(run + 1, 30, "a half period of {} steps", run + 1);
            }
            stretches += 1;
            run = 0;
        }
        assert!(run < 30, "a half period lasted more than 30 steps");
        last = now;
    }
    assert!(
        stretches >= 6,
        "200 steps cross the wrap in whole half periods"
    );
}
