//! Appendix B: at N = 5 the swim circuit equals a (12, 10, 10) MLP with
//! most weights zero, on many random inputs and weights.

use ncap_core::{
    Architecture, Controller, Init, Oscillator, Sharing, SignConstraint, SwimMlp5, Weights,
};
use proptest::prelude::*;

fn swim_arch(shared: bool, constrained: bool) -> Architecture {
    Architecture {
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
        turn: false,
        speed: false,
    }
}

#[test]
fn embedding_is_sparse_with_the_papers_widths() {
    let w = Weights::<8>::swim(5).unwrap();
    let mlp = SwimMlp5::from_weights(&w).unwrap();
    let (nonzero, total) = mlp.sparsity();
    // 7→12: 12 nonzero; 12→10: 10; 10→10: 20; 10→5: 10.
    assert_eq!(nonzero, 52);
    assert_eq!(total, 12 * 8 + 10 * 13 + 10 * 11 + 5 * 11);
    assert!(nonzero * 5 < total, "most weights are zero");
}

#[test]
fn embedding_rejects_other_shapes() {
    let w = Weights::<8>::swim(4).unwrap();
    assert!(SwimMlp5::from_weights(&w).is_err());
    let mut a = Architecture::SWIM;
    a.turn = true;
    let w = Weights::<8>::constant(a, 5).unwrap();
    assert!(SwimMlp5::from_weights(&w).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Circuit and MLP agree within 1e-5 on random weights and joint angles
    /// (including angles beyond the joint limit), over several steps so both
    /// oscillator phases are covered. The only difference is q·(1/limit)
    /// against q/limit in the first layer, a rounding of about 1e-7.
    #[test]
    fn circuit_equals_mlp(
        shared in any::<bool>(),
        constrained in any::<bool>(),
        seed in any::<u64>(),
        scale in 0.1f32..4.0,
        angles in proptest::collection::vec(-2.0f32..2.0, 5 * 8),
        phase in 0u64..60,
    ) {
        let arch = swim_arch(shared, constrained);
        let mut w = Weights::<8>::new(arch, 5, Init::Uniform, seed).unwrap();
        // Spread weights beyond [0, 1] so the clamps are exercised.
        let mut raw = vec![0.0; w.param_count()];
        w.read_params(&mut raw).unwrap();
        for r in &mut raw {
            *r *= scale;
        }
        w.write_params(&raw).unwrap();
        let mlp = SwimMlp5::from_weights(&w).unwrap();
        // Start both at oscillator step `phase`.
        let mut c = Controller::new(w, Oscillator::SWIM);
        for _ in 0..phase {
            c.step(&[0.0; 5], &mut [0.0; 5]).unwrap();
        }
        let mut osc = Oscillator::SWIM;
        osc.seek(phase);
        for q in angles.chunks(5) {
            let (od, ov) = osc.output();
            let input = [q[0], q[1], q[2], q[3], q[4], od, ov];
            let want = mlp.forward(&input);
            let mut got = [0.0; 5];
            c.step(q, &mut got).unwrap();
            for k in 0..5 {
                prop_assert!((got[k] - want[k]).abs() <= 1e-5,
                    "module {k}: circuit {} vs mlp {}", got[k], want[k]);
            }
            osc.advance();
        }
    }
}
