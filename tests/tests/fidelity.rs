//! What the cross-check against the Control Suite established
//! (`docs/fidelity.md`, `scripts/crosscheck_dm_control.py`, run outside CI)
//! pinned as regression tests on Debian's MuJoCo 2.2.2: a change that moves
//! the physics, the task or the controller fails here, loudly, instead of
//! silently making our numbers incomparable with the paper's.

use std::path::Path;

use host_sim::episode::episode_return;
use host_sim::policy::{AnyPolicy, NcapPolicy};
use host_sim::recording;
use host_sim::swimmer::{Start, SwimTask, EPISODE_STEPS};
use host_sim::trace;
use host_sim::weights_file::WeightsFile;

/// Relative tolerance of the pinned returns (the 1e-6; the
/// values below are reproduced to the bit on the development machine).
const RETURN_RTOL: f64 = 1e-6;

/// Zero-state returns of NCAP at its initial weights, N = 3..13, measured
/// here. The cross-check matched dm_control + NumPy at N = 3, 5 and 13
/// (344.125, 794.953, 910.689/910.690: see `CONTROL_SUITE`).
const INITIAL_ZERO_STATE: [(usize, f64); 11] = [
    (3, 344.1246178277488),
    (4, 590.6816417850995),
    (5, 794.9527655602318),
    (6, 878.4610993902461),
    (7, 898.5682452064543),
    (8, 902.8524085936721),
    (9, 903.83537975192),
    (10, 896.345962306716),
    (11, 898.1985378689983),
    (12, 901.4793485761915),
    (13, 910.6897070951045),
];

/// dm_control's own returns for the same episodes, as the cross-check
/// printed them (3 decimals), MuJoCo 4.0.1.
const CONTROL_SUITE: [(usize, f64); 3] = [(3, 344.125), (5, 794.953), (13, 910.6895)];

/// Zero-state returns at N = 5 of the committed trained weights.
const TRAINED_ZERO_STATE: [(&str, f64); 3] = [
    ("results/runs/ncap-es-n5/weights.json", 921.9779703207539),
    ("results/runs/ppo-ncap-n5/weights.json", 871.2832518235368),
    ("results/runs/ddpg-ncap-n5/weights.json", 868.5757503896172),
];

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn swim5() -> host_sim::swimmer::Scenario {
    host_sim::swimmer::Scenario::swim(5).unwrap()
}

fn zero_state_return(policy: &AnyPolicy, joints: usize) -> f64 {
    let scenario = host_sim::swimmer::Scenario::swim(joints).expect("joints");
    let mut policy = policy.adapt(scenario.body()).expect("adapts");
    let mut task = SwimTask::new(scenario).expect("task");
    episode_return(&mut task, policy.as_policy(), Start::Zero, EPISODE_STEPS).expect("episode")
}

fn assert_close(what: &str, got: f64, want: f64, rtol: f64) {
    assert!(
        (got - want).abs() <= rtol * want.abs(),
        "{what}: {got} against the pinned {want} (relative {:.2e}, allowed {rtol:.0e})",
        (got - want).abs() / want.abs()
    );
}

#[test]
fn initial_weights_zero_state_returns_are_pinned_for_n_3_to_13() {
    for (joints, want) in INITIAL_ZERO_STATE {
        let policy = AnyPolicy::Ncap(NcapPolicy::swim(joints).unwrap());
        let got = zero_state_return(&policy, joints);
        assert_close(&format!("N = {joints}"), got, want, RETURN_RTOL);
    }
}

#[test]
fn pinned_returns_agree_with_the_control_suite() {
    // The pins themselves against dm_control's printed figures: the pins
    // cannot drift from what the cross-check established.
    for (joints, dmc) in CONTROL_SUITE {
        let pinned = INITIAL_ZERO_STATE
            .iter()
            .find(|(n, _)| *n == joints)
            .map(|p| p.1)
            .unwrap();
        assert_close(&format!("N = {joints} vs dm_control"), pinned, dmc, 2e-6);
    }
}

#[test]
fn trained_weights_zero_state_returns_are_pinned() {
    for (file, want) in TRAINED_ZERO_STATE {
        let policy = WeightsFile::read(&repo(file)).unwrap().policy().unwrap();
        let got = zero_state_return(&policy, 5);
        assert_close(file, got, want, RETURN_RTOL);
    }
}

#[test]
fn first_50_steps_of_the_n5_zero_state_trace_are_pinned() {
    // The fixture is `ncap trace --zero-state --steps 50 --joints 5` as
    // committed; every number (time, reward, speed, angles, actions, every
    // unit) must agree to 1e-9 absolute + relative.
    let fixture =
        std::fs::read_to_string(repo("tests/tests/data/zero-state-n5-trace.csv")).unwrap();
    let policy = AnyPolicy::Ncap(NcapPolicy::swim(5).unwrap());
    let rec = recording::record(&policy, swim5(), Start::Zero, 50).unwrap();
    let fresh = trace::csv(&rec);
    let (mut want, mut got) = (fixture.lines(), fresh.lines());
    assert_eq!(want.next(), got.next(), "header");
    let header: Vec<&str> = fixture.lines().next().unwrap().split(',').collect();
    let mut rows = 0;
    for (w, g) in want.zip(got) {
        for ((name, w), g) in header.iter().zip(w.split(',')).zip(g.split(',')) {
            let (w, g): (f64, f64) = (w.parse().unwrap(), g.parse().unwrap());
            assert!(
                (w - g).abs() <= 1e-9 * (1.0 + w.abs()),
                "step {rows}, {name}: {g} against the pinned {w}"
            );
        }
        rows += 1;
    }
    assert_eq!(rows, 50, "fresh trace rows");
    assert_eq!(fresh.lines().count(), fixture.lines().count());
}
