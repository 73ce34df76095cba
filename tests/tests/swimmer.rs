//! Host-side simulation tests: the swimmer, the swim task and NCAP in the loop.

use host_sim::episode::{episode_return, run_episode, EpisodeError};
use host_sim::eval::{evaluate, EvalConfig};
use host_sim::mujoco::{self, MjError, Model, Warning};
use host_sim::policy::{
    Activation, AnyPolicy, MlpPolicy, NcapPolicy, ObservationKind, Parametric, Policy, PolicyError,
};
use host_sim::swimmer::{mjcf, Scenario, Start, SwimTask, Task, TaskError, EPISODE_STEPS};
use ncap_core::rng::SplitMix64;

/// The swim task on `joints` joints.
fn swim(joints: usize) -> Scenario {
    Scenario::swim(joints).unwrap()
}

/// Uniformly random actions in [−1, 1]: the "random actions" baseline.
struct RandomPolicy {
    joints: usize,
    rng: SplitMix64,
}

impl Policy for RandomPolicy {
    fn joints(&self) -> usize {
        self.joints
    }
    fn observation_kind(&self) -> ObservationKind {
        ObservationKind::JointAngles
    }
    fn reset(&mut self) {}
    fn act(&mut self, _: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        for a in actions {
            *a = f64::from(self.rng.next_unit_f32()) * 2.0 - 1.0;
        }
        Ok(())
    }
}

/// Emits NaN at a chosen step, finite zeros before.
struct NanAt {
    joints: usize,
    at: usize,
    t: usize,
}

impl Policy for NanAt {
    fn joints(&self) -> usize {
        self.joints
    }
    fn observation_kind(&self) -> ObservationKind {
        ObservationKind::JointAngles
    }
    fn reset(&mut self) {
        self.t = 0;
    }
    fn act(&mut self, _: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        actions.fill(0.0);
        if self.t == self.at {
            actions[1] = f64::NAN;
        }
        self.t += 1;
        Ok(())
    }
}

fn ncap_return(joints: usize, start: Start) -> f64 {
    let mut task = SwimTask::new(swim(joints)).unwrap();
    let mut policy = NcapPolicy::swim(joints).unwrap();
    episode_return(&mut task, &mut policy, start, EPISODE_STEPS).unwrap()
}

#[test]
fn same_seed_same_return_to_the_bit() {
    let a = ncap_return(5, Start::Seed(42));
    let b = ncap_return(5, Start::Seed(42));
    assert_eq!(a.to_bits(), b.to_bits());
    let c = ncap_return(5, Start::Seed(43));
    assert_ne!(
        a.to_bits(),
        c.to_bits(),
        "different seeds start differently"
    );
    let z1 = ncap_return(5, Start::Zero);
    let z2 = ncap_return(5, Start::Zero);
    assert_eq!(z1.to_bits(), z2.to_bits());
}

#[test]
fn reset_is_seeded_and_within_limits() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    task.reset(Start::Seed(7)).unwrap();
    let first: Vec<f64> = task.joint_angles().to_vec();
    let heading = task.heading();
    task.reset(Start::Seed(7)).unwrap();
    assert_eq!(first, task.joint_angles());
    assert_eq!(heading, task.heading());
    let limit = 2.0 * std::f64::consts::PI / 6.0;
    for seed in 0..50 {
        task.reset(Start::Seed(seed)).unwrap();
        assert!(task.joint_angles().iter().all(|q| q.abs() <= limit));
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&task.heading()));
    }
    task.reset(Start::Zero).unwrap();
    assert!(task.joint_angles().iter().all(|&q| q == 0.0));
    assert!(task.qvel().iter().all(|&v| v == 0.0));
}

#[test]
fn initial_ncap_swims_at_n5_far_above_random_actions() {
    let ncap = ncap_return(5, Start::Seed(0));
    let mut task = SwimTask::new(swim(5)).unwrap();
    let mut random = RandomPolicy {
        joints: 5,
        rng: SplitMix64::new(1),
    };
    let rand_return =
        episode_return(&mut task, &mut random, Start::Seed(0), EPISODE_STEPS).unwrap();
    // Measured here: NCAP ≈ 796, uniformly random actions ≈ 98 (printed with --nocapture).
    println!(
        "N = 5, seed 0: NCAP initial weights {ncap:.3}, uniformly random actions {rand_return:.3}"
    );
    assert!(ncap > 700.0, "NCAP at initial weights: {ncap}");
    assert!(
        ncap > 4.0 * rand_return.max(1.0),
        "NCAP {ncap} vs random {rand_return}"
    );
}

#[test]
fn initial_ncap_swims_forward_at_every_n_from_3_to_13() {
    let config = EvalConfig {
        episodes: 2,
        ..EvalConfig::default()
    };
    let policy = AnyPolicy::Ncap(NcapPolicy::swim(5).unwrap());
    for n in 3..=13 {
        let r = evaluate(&policy, swim(n), &config).unwrap();
        // Measured here: 339 at N = 3 rising to 917 at N = 13.
        assert!(r.mean_return > 250.0, "N = {n}: {}", r.mean_return);
    }
}

#[test]
fn evaluation_is_identical_for_any_thread_count() {
    let policy = AnyPolicy::Ncap(NcapPolicy::swim(5).unwrap());
    let one = EvalConfig {
        episodes: 5,
        steps: 200,
        threads: 1,
        ..EvalConfig::default()
    };
    let two = EvalConfig { threads: 2, ..one };
    let three = EvalConfig { threads: 3, ..one };
    let a = evaluate(&policy, swim(5), &one).unwrap();
    assert_eq!(a, evaluate(&policy, swim(5), &two).unwrap());
    assert_eq!(a, evaluate(&policy, swim(5), &three).unwrap());
}

#[test]
fn joint_limits_compile_to_two_pi_over_bodies() {
    for n in [2, 3, 5, 8, 13, 21, 32] {
        let task = SwimTask::new(swim(n)).unwrap();
        let want = 2.0 * std::f64::consts::PI / (n + 1) as f64;
        for &(lo, hi) in task.joint_ranges() {
            assert!(
                (hi - want).abs() < 1e-12 && (lo + want).abs() < 1e-12,
                "N = {n}: ({lo}, {hi})"
            );
        }
        // ncap-core normalises with the same limit (in f32).
        assert!((f64::from(ncap_core::observation::joint_limit(n)) - want).abs() < 1e-6);
    }
}

#[test]
fn model_matches_the_control_suite_body() {
    let model = swim(5).model().unwrap();
    assert_eq!(model.timestep(), 0.002);
    assert_eq!(model.density(), 3000.0);
    assert_eq!((model.nq(), model.nv(), model.nu()), (8, 8, 5));
    // 6 bodies + the navigate task's target (a mocap body) + world;
    // velocimeter + gyro per body.
    assert_eq!(model.nbody(), 8);
    assert_eq!(model.nmocap(), 1);
    assert_eq!(model.nsensordata(), 6 * 6);
    let task = SwimTask::with_model(&model, swim(5)).unwrap();
    assert_eq!(task.full_observation_len(), 23);
    assert_eq!(task.target_size(), 0.1);
    let navigate = Scenario::checked(Task::Navigate, 5).unwrap();
    let task = SwimTask::with_model(&model, navigate).unwrap();
    // joints, to_target, body velocities.
    assert_eq!(task.full_observation_len(), 25);
}

#[test]
fn bad_mjcf_gives_mujocos_message() {
    let err = Model::from_xml("<mujoco><worldbody><body><joint type=\"hinge\"/><geom type=\"nonsense\"/></body></worldbody></mujoco>")
        .unwrap_err();
    match err {
        MjError::Load(msg) => {
            assert!(
                msg.contains("nonsense") || msg.to_lowercase().contains("invalid"),
                "{msg}"
            );
        }
        other => panic!("expected a load error, got {other:?}"),
    }
    assert!(matches!(
        Model::from_xml("not xml at all"),
        Err(MjError::Load(_))
    ));
    // A valid model that is not a swimmer is refused by the task.
    let other = Model::from_xml("<mujoco><worldbody><body><joint type=\"hinge\"/><geom size=\".1\"/></body></worldbody></mujoco>").unwrap();
    assert!(matches!(
        SwimTask::with_model(&other, swim(5)),
        Err(TaskError::NotASwimmer { .. })
    ));
    // Joint counts the generator does not build never become a scenario.
    assert!(Scenario::swim(0).is_err());
    assert!(Scenario::swim(mjcf::MAX_JOINTS + 1).is_err());
}

#[test]
fn fatal_mujoco_errors_become_rust_errors() {
    assert_eq!(
        mujoco::raise_fatal("boom"),
        Err(MjError::Fatal("boom".into()))
    );
    // And MuJoCo keeps working afterwards.
    assert!(ncap_return(3, Start::Zero) > 0.0);
    assert!(!std::path::Path::new("MUJOCO_LOG.TXT").exists());

    // A real one, raised deep inside `mj_step`: twenty spheres, apart when
    // the model compiles (its stack suffices then), piled up before the
    // step, whose contacts need more scratch than the stack holds. Each
    // thread gets its own error, the data is poisoned until reset, and
    // the process goes on.
    let spheres: String = (0..20)
        .map(|i| format!("<body pos=\"{i} 0 0\"><freejoint/><geom size=\".1\"/></body>"))
        .collect();
    let tiny = Model::from_xml(&format!(
        "<mujoco><size nstack=\"2000\"/><worldbody>{spheres}</worldbody></mujoco>"
    ))
    .unwrap();
    let pile = |d: &mut mujoco::Data| {
        let q = d.qpos_mut();
        for i in 0..20 {
            q[7 * i] = 0.01 * i as f64;
        }
    };
    let results: Vec<_> = (0..4)
        .map(|_| {
            let tiny = std::sync::Arc::clone(&tiny);
            std::thread::spawn(move || {
                let mut d = mujoco::Data::new(&tiny).unwrap();
                pile(&mut d);
                let first = d.step();
                let again = d.step();
                d.reset().unwrap();
                pile(&mut d);
                (first, again, d.step())
            })
        })
        .map(|t| t.join().unwrap())
        .collect();
    for (first, again, after_reset) in results {
        match first {
            Err(MjError::Fatal(m)) => assert_eq!(m, "Stack overflow"),
            other => panic!("expected a fatal stack error, got {other:?}"),
        }
        assert_eq!(again, Err(MjError::Poisoned));
        assert!(matches!(after_reset, Err(MjError::Fatal(_))));
    }
    assert!(ncap_return(3, Start::Zero) > 0.0);
}

#[test]
fn unstable_simulation_is_reported_not_scored() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    task.reset(Start::Zero).unwrap();
    let qpos = task.data().qpos().to_vec();
    let mut qvel = vec![0.0; qpos.len()];
    qvel[3] = 1e12; // beyond MuJoCo's mjMAXVAL: flagged as a bad qvel
    task.set_state(&qpos, &qvel).unwrap();
    match task.step(&[0.0; 5]) {
        Err(TaskError::Unstable { warning, step, .. }) => {
            assert!(
                matches!(warning, Warning::BadQvel | Warning::BadQacc),
                "{warning:?}"
            );
            assert_eq!(step, 0);
        }
        other => panic!("expected instability, got {other:?}"),
    }
}

#[test]
fn non_finite_actions_are_errors() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    let mut p = NanAt {
        joints: 5,
        at: 10,
        t: 0,
    };
    match run_episode(&mut task, &mut p, Start::Seed(0), 100, |_, _| {}) {
        Err(EpisodeError::Task(TaskError::NonFiniteAction { index, step, .. })) => {
            assert_eq!((index, step), (1, 10));
        }
        other => panic!("expected a non-finite action error, got {other:?}"),
    }
    assert!(matches!(
        task.step(&[0.0; 4]),
        Err(TaskError::ActionLength {
            expected: 5,
            found: 4
        })
    ));
    assert!(matches!(
        task.step(&[0.0, f64::INFINITY, 0.0, 0.0, 0.0]),
        Err(TaskError::NonFiniteAction { .. })
    ));
}

/// The reward and observations must be read at the state after the 15
/// physics steps. If sensors were read as `mj_step` leaves them (one step
/// stale), they would differ from a fresh `mj_forward` at the same state.
#[test]
fn sensors_are_read_at_the_post_step_state() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    task.reset(Start::Seed(3)).unwrap();
    let mut policy = NcapPolicy::swim(5).unwrap();
    let mut actions = [0.0; 5];
    for _ in 0..50 {
        policy.act(task.joint_angles(), &mut actions).unwrap();
        let reward = task.step(&actions).unwrap();
        let stepped = task.sensordata().to_vec();
        let speed = task.forward_speed();
        let fresh = task.fresh_sensordata().unwrap();
        assert_eq!(stepped, fresh, "sensordata after a control step is stale");
        assert_eq!(speed, task.forward_speed());
        assert_eq!(reward, task.reward());
    }
    // Time advanced exactly 15 physics steps per control step.
    assert!((task.time() - 50.0 * 0.03).abs() < 1e-9);
}

#[test]
fn reward_is_the_linear_ramp() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    let mut policy = NcapPolicy::swim(5).unwrap();
    run_episode(&mut task, &mut policy, Start::Seed(0), 300, |v, _| {
        let speed = v.task.forward_speed();
        let want = (speed / 0.1).clamp(0.0, 1.0);
        assert_eq!(v.reward, want);
        assert!((0.0..=1.0).contains(&v.reward));
    })
    .unwrap();
}

#[test]
fn mlp_policy_reads_full_observations() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    let mut mlp = MlpPolicy::new(23, &[8, 8], 5, Activation::Tanh, 1).unwrap();
    assert_eq!(
        mlp.params().len(),
        MlpPolicy::param_count_for(&[23, 8, 8, 5])
    );
    let r = episode_return(&mut task, &mut mlp, Start::Seed(0), 100).unwrap();
    assert!(r.is_finite());
    let mut relu = MlpPolicy::new(23, &[4], 5, Activation::Relu, 1).unwrap();
    let mut bad = relu.params();
    bad[3] = f32::NAN;
    assert!(relu.set_params(&bad).is_err());
    assert!(relu.set_params(&bad[..10]).is_err());
    assert!(MlpPolicy::new(23, &[0], 5, Activation::Relu, 1).is_err());
}

#[test]
fn policy_and_task_must_agree_on_joints() {
    let mut task = SwimTask::new(swim(5)).unwrap();
    let mut p = NcapPolicy::swim(4).unwrap();
    assert!(matches!(
        episode_return(&mut task, &mut p, Start::Zero, 10),
        Err(EpisodeError::Joints { policy: 4, task: 5 })
    ));
}
