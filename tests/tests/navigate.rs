//! The navigate task (the Control Suite's target reaching, SWIMMER.md §8):
//! observations and rewards against hand-computed values, the reset's
//! target draw, the figures `scripts/crosscheck_dm_control.py` measured
//! against dm_control as regression values, and NCAP's steering law in the
//! loop.

use host_sim::episode::{episode_return, EpisodeError};
use host_sim::eval::{evaluate, EvalConfig};
use host_sim::policy::{AnyPolicy, NcapPolicy, Parametric};
use host_sim::recording;
use host_sim::swimmer::{
    navigate as target, Scenario, Start, SwimTask, Task, TaskError, EPISODE_STEPS,
};

fn navigate(joints: usize) -> Scenario {
    Scenario::checked(Task::Navigate, joints).unwrap()
}

fn navigate_task(joints: usize) -> SwimTask {
    SwimTask::new(navigate(joints)).unwrap()
}

/// The long-tail reward by hand: `1 / ((x · 3)² + 1)` with
/// `x = (d − 0.1) / 0.5` (`√(1/0.1 − 1) = 3`).
fn long_tail(d: f64) -> f64 {
    if d <= 0.1 {
        1.0
    } else {
        let x = (d - 0.1) / 0.5 * 3.0;
        1.0 / (x * x + 1.0)
    }
}

#[test]
fn observations_and_reward_at_the_zero_state_by_hand() {
    let mut task = navigate_task(5);
    task.reset(Start::Zero).unwrap();
    // The head's origin is at (0, 0), its nose 6 cm along −y; the target
    // where the MJCF puts it, (1, 1). With heading 0 the head frame is the
    // world frame: to_target = (1, 1.06).
    assert_eq!(task.target(), [1.0, 1.0, 0.05]);
    let nose = task.nose();
    assert!(
        (nose[0]).abs() < 1e-15 && (nose[1] + 0.06).abs() < 1e-15,
        "{nose:?}"
    );
    let v = task.to_target();
    assert!(
        (v[0] - 1.0).abs() < 1e-15 && (v[1] - 1.06).abs() < 1e-15,
        "{v:?}"
    );
    let d = 1.0f64.hypot(1.06);
    assert!((task.reward() - long_tail(d)).abs() < 1e-15);
    // The observation in the Control Suite's order: joints, to_target,
    // body velocities.
    let mut obs = Vec::new();
    task.full_observation(&mut obs);
    assert_eq!(obs.len(), 5 + 2 + 18);
    assert_eq!(&obs[5..7], &v);
    // The swim task over the same state reads no target.
    let mut swim = SwimTask::new(Scenario::swim(5).unwrap()).unwrap();
    swim.reset(Start::Zero).unwrap();
    swim.full_observation(&mut obs);
    assert_eq!(obs.len(), 23);
}

#[test]
fn to_target_turns_with_the_head() {
    let mut task = navigate_task(5);
    task.reset(Start::Zero).unwrap();
    // Heading +90°: the head's x axis is world +y, its y axis world −x.
    let mut qpos = vec![0.0; 8];
    qpos[2] = std::f64::consts::FRAC_PI_2;
    task.set_state(&qpos, &[0.0; 8]).unwrap();
    task.set_target(-2.0, 0.0).unwrap();
    // The root hinge turns the head about its joint point (0, −0.05), so
    // the nose (0.01 m before it along the head's −y) lands at world
    // (0.01, −0.05). The target at (−2, 0) is then (−2.01, 0.05) away: in
    // the head frame 0.05 to its left (+x) and 2.01 behind it (+y).
    let v = task.to_target();
    assert!(
        (v[0] - 0.05).abs() < 1e-12 && (v[1] - 2.01).abs() < 1e-12,
        "{v:?}"
    );
    assert!((task.reward() - long_tail(0.05f64.hypot(2.01))).abs() < 1e-12);
    // A target on the nose: inside, reward 1.
    task.set_target(0.01, -0.05).unwrap();
    assert!(task.to_target()[0].hypot(task.to_target()[1]) < 1e-12);
    assert_eq!(task.reward(), 1.0);
    // Non-finite targets are refused.
    let before = task.target();
    for (x, y) in [(f64::NAN, 0.0), (0.0, f64::INFINITY)] {
        let e = task.set_target(x, y).unwrap_err();
        assert!(matches!(e, TaskError::Target { .. }), "{e}");
        assert_eq!(task.target(), before);
    }
}

#[test]
fn seeded_resets_draw_the_target_after_the_body_in_its_boxes() {
    let mut nav = navigate_task(5);
    let mut swim = SwimTask::new(Scenario::swim(5).unwrap()).unwrap();
    let (mut close, n) = (0, 500);
    for seed in 0..n {
        nav.reset(Start::Seed(seed)).unwrap();
        swim.reset(Start::Seed(seed)).unwrap();
        // The body's draws come first, so both tasks start the body alike.
        assert_eq!(nav.joint_angles(), swim.joint_angles());
        assert_eq!(nav.heading(), swim.heading());
        let [x, y, z] = nav.target();
        assert_eq!(z, target::TARGET_HEIGHT);
        assert!(x.abs() <= 2.0 && y.abs() <= 2.0, "{x} {y}");
        if x.abs() <= 0.3 && y.abs() <= 0.3 {
            close += 1;
        }
        // The same seed, the same target.
        let t = nav.target();
        nav.reset(Start::Seed(seed)).unwrap();
        assert_eq!(nav.target(), t);
    }
    // P(close box) = 0.2 + 0.8 · (0.3/2)² = 0.218; 500 draws: σ ≈ 0.018.
    let p = f64::from(close) / n as f64;
    assert!((0.15..0.29).contains(&p), "{p}");
    // The swim task leaves the target where the MJCF puts it.
    assert_eq!(swim.target(), [1.0, 1.0, 0.05]);
}

/// `scripts/crosscheck_dm_control.py`, check 4 (dev machine, dm_control
/// 1.0 with PyPI MuJoCo 4.0.1): NCAP's fixed steering law from the zero
/// state, target at (1, 1), 1000 steps; its controls replayed in
/// dm_control gave these returns from dm_control's own `Swimmer` task.
const CROSSCHECK: [(usize, f64, f64); 2] =
    [(5, 414.606844, 414.606891), (14, 278.562934, 278.562744)];

#[test]
fn the_zero_state_episode_reproduces_the_crosschecked_returns() {
    for (joints, ours, dm_control) in CROSSCHECK {
        let policy = AnyPolicy::Ncap(NcapPolicy::navigate(joints).unwrap());
        let rec = recording::record(&policy, navigate(joints), Start::Zero, EPISODE_STEPS).unwrap();
        let r = rec.episode_return;
        // Ours to the printed digits, and dm_control's within the two
        // engine versions' drift (the script's CLOSE verdict: 1e-5).
        assert!((r - ours).abs() < 1e-6, "N = {joints}: {r} != {ours}");
        assert!(
            ((r - dm_control) / dm_control).abs() < 1e-5,
            "N = {joints}: {r} vs dm_control {dm_control}"
        );
        // Every step's reward is the long tail of |to_target|.
        for s in &rec.steps {
            let v = s.to_target.unwrap();
            assert!((s.reward - long_tail(v[0].hypot(v[1]))).abs() < 1e-12);
        }
        assert_eq!(rec.target, Some([1.0, 1.0]));
    }
}

fn mean_return(policy: &AnyPolicy, joints: usize) -> f64 {
    let config = EvalConfig {
        episodes: 10,
        threads: 2,
        ..EvalConfig::default()
    };
    evaluate(policy, navigate(joints), &config)
        .unwrap()
        .mean_return
}

fn with_law(law: [f32; 3]) -> AnyPolicy {
    let mut p = NcapPolicy::navigate(5).unwrap();
    let mut params = p.params();
    params[6..].copy_from_slice(&law);
    p.set_params(&params).unwrap();
    AnyPolicy::Ncap(p)
}

#[test]
fn the_steering_law_turns_the_body_towards_the_target() {
    let fixed = mean_return(&with_law(ncap_core::Steering::FIXED.params()), 5);
    // The same law with its turn reversed swims away from the target, and
    // without turning it finds the target only by chance.
    let reversed = mean_return(&with_law([-2.0, 0.0, 10.0]), 5);
    let no_turn = mean_return(&with_law([0.0, 0.0, 10.0]), 5);
    assert!(fixed > 3.0 * reversed, "{fixed} vs reversed {reversed}");
    assert!(fixed > 2.0 * no_turn, "{fixed} vs no turn {no_turn}");
}

#[test]
fn a_steering_policy_refuses_the_swim_task() {
    let mut task = SwimTask::new(Scenario::swim(5).unwrap()).unwrap();
    let mut p = NcapPolicy::navigate(5).unwrap();
    match episode_return(&mut task, &mut p, Start::Zero, 10) {
        Err(EpisodeError::WrongTask { policy, task }) => {
            assert_eq!((policy, task), (Task::Navigate, Task::Swim));
        }
        other => panic!("expected a task mismatch, got {other:?}"),
    }
    // The law needs the circuit's command inputs.
    assert!(NcapPolicy::swim(5)
        .unwrap()
        .with_steering(ncap_core::Steering::FIXED)
        .is_err());
}

#[test]
fn the_steering_law_trains_with_the_circuit() {
    // Nine parameters: six of the circuit, three of the law; a non-finite
    // law parameter is refused naming its index and changes nothing.
    let mut p = NcapPolicy::navigate(5).unwrap();
    let before = p.params();
    assert_eq!(before.len(), 9);
    let mut bad = before.clone();
    bad[7] = f32::NAN;
    let e = p.set_params(&bad).unwrap_err();
    assert!(e.to_string().contains("parameter 7"), "{e}");
    assert_eq!(p.params(), before);
    assert!(p.set_params(&before[..8]).is_err());
}

/// What the README and docs/navigate.md show between their
/// `navigate-table` markers is the table the committed runs give: adding
/// runs without regenerating it, or editing a number by hand, fails here.
#[test]
fn the_published_navigate_table_regenerates_from_the_committed_runs() {
    use host_sim::experiment::navigate_table;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let table = navigate_table::table(
        &root.join("experiments"),
        &root.join("results/experiments"),
        "quick",
    )
    .unwrap();
    for doc in ["README.md", "docs/navigate.md"] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        let shown = navigate_table::shown(&text)
            .unwrap_or_else(|| panic!("{doc} has no navigate-table markers"));
        assert_eq!(
            shown, table,
            "{doc}: the navigate table is stale; rerun `ncap experiment navigate-table --write README.md,docs/navigate.md`"
        );
    }
}
