//! The swimmer's tasks: swimming forward (SWIMMER.md §3, the paper's) and
//! the Control Suite's target reaching (`navigate`, §8): seeded reset, 15
//! physics steps per control step, the rewards, observations, and
//! instability detection.

use std::sync::Arc;

use crate::joints::Joints;
use crate::mujoco::{Data, MjError, Model, ObjKind, Warning};
use crate::swimmer::{mjcf, navigate, Scenario};

/// Physics steps per control step: 0.03 s at the 0.002 s timestep.
pub const PHYSICS_STEPS_PER_CONTROL: usize = 15;
/// Control steps per episode: 30 s.
pub const EPISODE_STEPS: usize = 1000;
/// Forward speed at which the reward saturates, m/s.
pub const DESIRED_SPEED: f64 = 0.1;

/// What can go wrong in the task.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// From the MuJoCo layer (load, fatal error, …).
    #[error(transparent)]
    Mujoco(#[from] MjError),
    /// A joint count the generator does not produce.
    #[error("joint count {0} is outside {min}..={max}", min = mjcf::MIN_JOINTS, max = mjcf::MAX_JOINTS)]
    Joints(usize),
    /// The model does not look like a swimmer with this many joints.
    #[error("model is not a {joints}-joint swimmer: {why}")]
    NotASwimmer {
        /// Expected joints.
        joints: usize,
        /// What is missing or different.
        why: String,
    },
    /// A target position that is not a finite point. Nothing was moved.
    #[error("target ({x}, {y}) is not a finite position")]
    Target {
        /// The x given.
        x: f64,
        /// The y given.
        y: f64,
    },
    /// The action vector had the wrong length.
    #[error("action has {found} values for {expected} actuators")]
    ActionLength {
        /// Actuators.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A policy produced a NaN or infinite action. Nothing was simulated.
    #[error("action {index} is not finite ({value}) at control step {step}")]
    NonFiniteAction {
        /// Actuator index.
        index: usize,
        /// The value.
        value: f64,
        /// Control step of the episode.
        step: usize,
    },
    /// MuJoCo flagged bad numbers (and, for qpos/qvel/qacc, silently reset
    /// the state). The episode is invalid from here on.
    #[error("simulation went unstable at control step {step} (t = {time:.3} s): {warning:?}{}", message.as_ref().map(|m| format!(" — MuJoCo: {m}")).unwrap_or_default())]
    Unstable {
        /// Which warning fired.
        warning: Warning,
        /// Control step of the episode.
        step: usize,
        /// Simulation time before the failed step.
        time: f64,
        /// MuJoCo's warning text, if it sent one.
        message: Option<String>,
    },
}

/// Which task the swimmer is set: the paper's or the Control Suite's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Task {
    /// Swim forward: reward `clamp(v / 0.1, 0, 1)` of the head's forward
    /// speed (the paper's task, SWIMMER.md §3).
    #[default]
    Swim,
    /// Reach a target drawn at every reset (dm_control `swimmer6`,
    /// `swimmer15`; SWIMMER.md §8); the observations gain `to_target`.
    Navigate,
}

ncap_core::named!(Task, "task", {
    Swim => "swim",
    Navigate => "navigate",
});
ncap_core::named_serde!(Task);

/// `--task`: a task's name, with a hint for the Control Suite's names
/// `swimmer6` and `swimmer15`, which fix a body length as well as the task
/// (a task alone cannot hold it, so they are refused with the flags that
/// say both).
pub fn parse_task_flag(s: &str) -> Result<Task, String> {
    match s {
        "swimmer6" => Err("swimmer6 is the navigate task with 5 joints: give `navigate` and 5 joints (--task navigate --joints 5)".into()),
        "swimmer15" => Err("swimmer15 is the navigate task with 14 joints: give `navigate` and 14 joints (--task navigate --joints 14)".into()),
        _ => s.parse().map_err(|e: ncap_core::UnknownName| e.to_string()),
    }
}

/// How an episode starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// The Control Suite's randomised reset, drawn from this seed.
    Seed(u64),
    /// Every angle 0, at rest: a deterministic case any implementation can
    /// reproduce exactly.
    Zero,
}

/// The swimmer body plus the swim task, ready to step.
pub struct SwimTask {
    joints: Joints,
    data: Data,
    /// qpos address of the root hinge (heading).
    root_hinge: usize,
    /// qpos address of joint 0; joints follow contiguously.
    joint0: usize,
    joint_ranges: Vec<(f64, f64)>,
    /// sensordata addresses of (velocimeter, gyro), head first.
    body_sensors: Vec<(usize, usize)>,
    step: usize,
    task: Task,
    /// The navigate task's parts: geoms `nose`, `target`, body `head`, the
    /// target's mocap index and radius.
    nose: usize,
    target_geom: usize,
    head: usize,
    target_mocap: usize,
    target_size: f64,
}

impl std::fmt::Debug for SwimTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SwimTask")
            .field("joints", &self.joints())
            .field("step", &self.step)
            .field("task", &self.task)
            .finish()
    }
}

impl SwimTask {
    /// Compile the scenario's swimmer and set up its task.
    pub fn new(scenario: Scenario) -> Result<SwimTask, TaskError> {
        Self::with_model(&Self::model(scenario.body())?, scenario)
    }

    /// Compile just the model of a `joints`-joint swimmer (to share between
    /// threads with [`SwimTask::with_model`]).
    pub fn model(joints: Joints) -> Result<Arc<Model>, TaskError> {
        let xml = mjcf::swimmer_xml(joints.get()).ok_or(TaskError::Joints(joints.get()))?;
        Ok(Model::from_xml(&xml)?)
    }

    /// The scenario's task over an already-compiled swimmer model (e.g. one
    /// shared read-only across rollout threads). Checks that the model is a
    /// swimmer with the scenario's joint count.
    pub fn with_model(model: &Arc<Model>, scenario: Scenario) -> Result<SwimTask, TaskError> {
        let (joints, task) = (scenario.joints(), scenario.task());
        let bad = |why: String| TaskError::NotASwimmer { joints, why };
        let id = |kind, name: &str| model.id(kind, name).map_err(|e| bad(e.to_string()));
        if model.nu() != joints || model.nq() != joints + 3 {
            return Err(bad(format!("nu = {}, nq = {}", model.nu(), model.nq())));
        }
        let root = id(ObjKind::Joint, "rootz")?;
        let root_hinge = model
            .joint_qpos_adr(root)
            .ok_or_else(|| bad("rootz".into()))?;
        let mut joint0 = 0;
        let mut joint_ranges = Vec::with_capacity(joints);
        for k in 0..joints {
            let j = id(ObjKind::Joint, &format!("joint_{k}"))?;
            let adr = model
                .joint_qpos_adr(j)
                .ok_or_else(|| bad(format!("joint_{k}")))?;
            if k == 0 {
                joint0 = adr;
            } else if adr != joint0 + k {
                return Err(bad(format!("joint_{k} is not contiguous in qpos")));
            }
            let range = model
                .joint_range(j)
                .ok_or_else(|| bad(format!("joint_{k} is unlimited")))?;
            joint_ranges.push(range);
        }
        let sensor = |name: &str| -> Result<usize, TaskError> {
            let s = id(ObjKind::Sensor, name)?;
            model.sensor_adr(s).ok_or_else(|| bad(name.to_owned()))
        };
        let mut body_sensors = vec![(sensor("head_vel")?, sensor("head_gyro")?)];
        for k in 0..joints {
            body_sensors.push((
                sensor(&format!("velocimeter_{k}"))?,
                sensor(&format!("gyro_{k}"))?,
            ));
        }
        let nose = id(ObjKind::Geom, "nose")?;
        let target_geom = id(ObjKind::Geom, "target")?;
        let head = id(ObjKind::Body, "head")?;
        let target_body = id(ObjKind::Body, "target")?;
        let target_mocap = model
            .body_mocap(target_body)
            .ok_or_else(|| bad("body `target` is not a mocap body".into()))?;
        let target_size = model
            .geom_radius(target_geom)
            .ok_or_else(|| bad("geom `target`".into()))?;
        let data = Data::new(model)?;
        let mut task = SwimTask {
            joints: scenario.body(),
            data,
            root_hinge,
            joint0,
            joint_ranges,
            body_sensors,
            step: 0,
            task,
            nose,
            target_geom,
            head,
            target_mocap,
            target_size,
        };
        task.reset(Start::Zero)?;
        Ok(task)
    }

    /// The task and body this is.
    pub fn scenario(&self) -> Scenario {
        // The count was checked when the scenario that built this was.
        Scenario::new(self.task, self.joints)
    }

    /// The task the swimmer is set.
    pub fn task(&self) -> Task {
        self.task
    }

    /// Number of joints (actuators).
    pub fn joints(&self) -> usize {
        self.joints.get()
    }

    /// Control steps taken since the last reset.
    pub fn step_count(&self) -> usize {
        self.step
    }

    /// Simulation time in seconds.
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// The joint ranges as compiled, radians (±2π/(N+1)).
    pub fn joint_ranges(&self) -> &[(f64, f64)] {
        &self.joint_ranges
    }

    /// The underlying MuJoCo state (read-only, e.g. for rendering).
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// Start an episode. `Start::Seed` draws every limited hinge uniformly in
    /// its range and the heading uniformly in [−π, π) from a ChaCha8 stream
    /// seeded by the seed (same seed, same episode, on every machine); the
    /// navigate task then draws its target from the same stream, in the
    /// Control Suite's order ([`navigate::target_position`]). `Start::Zero`
    /// leaves the target where the MJCF puts it, at (1, 1).
    pub fn reset(&mut self, start: Start) -> Result<(), TaskError> {
        self.data.reset()?;
        if let Start::Seed(seed) = start {
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
            let mut unit = || crate::random::unit_f64(&mut rng);
            let pi = std::f64::consts::PI;
            let heading = -pi + 2.0 * pi * unit();
            let angles: Vec<f64> = self
                .joint_ranges
                .iter()
                .map(|&(lo, hi)| lo + (hi - lo) * unit())
                .collect();
            let target = (self.task == Task::Navigate).then(|| {
                let close = unit();
                let (ux, uy) = (unit(), unit());
                navigate::target_position(close, ux, uy)
            });
            let (root, j0) = (self.root_hinge, self.joint0);
            let qpos = self.data.qpos_mut();
            qpos[root] = heading;
            qpos[j0..j0 + angles.len()].copy_from_slice(&angles);
            if let Some((x, y)) = target {
                self.place_target(x, y);
            }
        }
        // Positions, velocities and sensors at the initial state; also the
        // stage that the first control step's mj_step2 continues from.
        self.data.forward()?;
        self.step = 0;
        Ok(())
    }

    /// Apply `action` (one value per joint, clamped by MuJoCo to [−1, 1]) for
    /// one control step and return the reward at the new state.
    ///
    /// The stepping mirrors the Control Suite: `mj_step2` (finishing the
    /// previous state's `mj_step1`), 14 × `mj_step`, then `mj_step1`, so the
    /// sensors are evaluated at the post-step state (SWIMMER.md §3) for the
    /// cost of exactly 15 physics steps.
    pub fn step(&mut self, action: &[f64]) -> Result<f64, TaskError> {
        if action.len() != self.joints() {
            return Err(TaskError::ActionLength {
                expected: self.joints(),
                found: action.len(),
            });
        }
        if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            return Err(TaskError::NonFiniteAction {
                index,
                value,
                step: self.step,
            });
        }
        let before = Warning::ALL.map(|w| self.data.warning_count(w));
        let time = self.data.time();
        self.data.ctrl_mut().copy_from_slice(action);
        self.data.step2()?;
        for _ in 1..PHYSICS_STEPS_PER_CONTROL {
            self.data.step()?;
        }
        self.data.step1()?;
        for (w, n) in Warning::ALL.iter().zip(before) {
            if self.data.warning_count(*w) > n {
                return Err(TaskError::Unstable {
                    warning: *w,
                    step: self.step,
                    time,
                    message: crate::mujoco::last_warning(),
                });
            }
        }
        self.step += 1;
        Ok(self.reward())
    }

    fn place_target(&mut self, x: f64, y: f64) {
        // The mocap index was checked when the task was built.
        let placed = self
            .data
            .set_mocap_pos(self.target_mocap, [x, y, navigate::TARGET_HEIGHT]);
        debug_assert!(placed);
    }

    /// Move the target to `(x, y)` (world frame, at the target's height)
    /// and recompute positions and sensors: for cross-checks that need an
    /// exact target. Non-finite coordinates are refused.
    pub fn set_target(&mut self, x: f64, y: f64) -> Result<(), TaskError> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(TaskError::Target { x, y });
        }
        self.place_target(x, y);
        self.data.forward()?;
        Ok(())
    }

    /// The target's world position (x, y, z), as of the last step.
    pub fn target(&self) -> [f64; 3] {
        self.data.geom_xpos(self.target_geom).unwrap_or([0.0; 3])
    }

    /// The nose's world position (x, y, z), as of the last step.
    pub fn nose(&self) -> [f64; 3] {
        self.data.geom_xpos(self.nose).unwrap_or([0.0; 3])
    }

    /// The target geom's radius, m (0.1).
    pub fn target_size(&self) -> f64 {
        self.target_size
    }

    /// `to_target`: the nose-to-target vector in the head frame, x and y.
    pub fn to_target(&self) -> [f64; 2] {
        let xmat = self.data.body_xmat(self.head).unwrap_or([0.0; 9]);
        navigate::to_target(self.target(), self.nose(), &xmat)
    }

    /// The head's forward speed `−head_vel.y` (local frame; forward is −y).
    pub fn forward_speed(&self) -> f64 {
        let (vel, _) = self.body_sensors[0];
        -self.data.sensordata()[vel + 1]
    }

    /// The reward at the current state: swim, `clamp(v / 0.1, 0, 1)` (the
    /// Control Suite's linear tolerance ramp); navigate, the long-tail
    /// tolerance of the nose-to-target distance ([`navigate::reward`]).
    pub fn reward(&self) -> f64 {
        match self.task {
            Task::Swim => (self.forward_speed() / DESIRED_SPEED).clamp(0.0, 1.0),
            Task::Navigate => navigate::reward(self.to_target(), self.target_size),
        }
    }

    /// The joint angles in radians, joint 0 nearest the head.
    pub fn joint_angles(&self) -> &[f64] {
        &self.data.qpos()[self.joint0..self.joint0 + self.joints()]
    }

    /// The heading (root hinge angle), radians.
    pub fn heading(&self) -> f64 {
        self.data.qpos()[self.root_hinge]
    }

    /// Each body's local `(vx, vy, ωz)`, head first (3 × (N + 1) values).
    pub fn body_velocities(&self, out: &mut Vec<f64>) {
        out.clear();
        let s = self.data.sensordata();
        for &(vel, gyro) in &self.body_sensors {
            out.extend_from_slice(&[s[vel], s[vel + 1], s[gyro + 2]]);
        }
    }

    /// Observation length for learned (MLP) policies: N + 3(N + 1), plus 2
    /// for `to_target` in the navigate task
    /// ([`crate::joints::full_observation_len`]).
    pub fn full_observation_len(&self) -> usize {
        self.scenario().full_observation_len()
    }

    /// The MLP observation in the Control Suite's order: joint angles, then
    /// (navigate) `to_target`, then body velocities.
    pub fn full_observation(&self, out: &mut Vec<f64>) {
        let mut vel = Vec::with_capacity(crate::joints::body_velocities_len(self.joints()));
        self.body_velocities(&mut vel);
        out.clear();
        out.extend_from_slice(self.joint_angles());
        if self.task == Task::Navigate {
            out.extend_from_slice(&self.to_target());
        }
        out.extend_from_slice(&vel);
    }

    /// Write qpos and qvel directly, then recompute the derived quantities.
    /// For tests and cross-checks that need an exact state.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), TaskError> {
        let (nq, nv) = (self.data.qpos().len(), self.data.qvel().len());
        if qpos.len() != nq || qvel.len() != nv {
            return Err(TaskError::NotASwimmer {
                joints: self.joints(),
                why: format!("state needs {nq} positions and {nv} velocities"),
            });
        }
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward()?;
        Ok(())
    }

    /// Generalised velocities.
    pub fn qvel(&self) -> &[f64] {
        self.data.qvel()
    }

    /// Recompute sensors at the current state with `mj_forward`, returning
    /// sensordata. Used by the sensor-timing test.
    pub fn fresh_sensordata(&mut self) -> Result<Vec<f64>, TaskError> {
        self.data.forward()?;
        Ok(self.data.sensordata().to_vec())
    }

    /// The sensordata as left by the last step.
    pub fn sensordata(&self) -> &[f64] {
        self.data.sensordata()
    }
}
