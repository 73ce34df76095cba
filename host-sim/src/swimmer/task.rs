//! The swim task (SWIMMER.md §3): seeded reset, 15 physics steps per control
//! step, the linear forward-speed reward, observations, and instability
//! detection.

use std::sync::Arc;

use crate::mujoco::{Data, MjError, Model, ObjKind, Warning};
use crate::swimmer::mjcf;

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
    joints: usize,
    data: Data,
    /// qpos address of the root hinge (heading).
    root_hinge: usize,
    /// qpos address of joint 0; joints follow contiguously.
    joint0: usize,
    joint_ranges: Vec<(f64, f64)>,
    /// sensordata addresses of (velocimeter, gyro), head first.
    body_sensors: Vec<(usize, usize)>,
    step: usize,
}

impl std::fmt::Debug for SwimTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SwimTask")
            .field("joints", &self.joints)
            .field("step", &self.step)
            .finish()
    }
}

impl SwimTask {
    /// Compile the `joints`-joint swimmer and set up the task.
    pub fn new(joints: usize) -> Result<SwimTask, TaskError> {
        Self::with_model(&Self::model(joints)?, joints)
    }

    /// Compile just the model (to share between threads with [`SwimTask::with_model`]).
    pub fn model(joints: usize) -> Result<Arc<Model>, TaskError> {
        let xml = mjcf::swimmer_xml(joints).ok_or(TaskError::Joints(joints))?;
        Ok(Model::from_xml(&xml)?)
    }

    /// A task over an already-compiled swimmer model (e.g. one shared read-only
    /// across rollout threads). Checks that the model is a `joints`-joint swimmer.
    pub fn with_model(model: &Arc<Model>, joints: usize) -> Result<SwimTask, TaskError> {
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
        let data = Data::new(model)?;
        let mut task = SwimTask {
            joints,
            data,
            root_hinge,
            joint0,
            joint_ranges,
            body_sensors,
            step: 0,
        };
        task.reset(Start::Zero)?;
        Ok(task)
    }

    /// Number of joints (actuators).
    pub fn joints(&self) -> usize {
        self.joints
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
    /// seeded by the seed (same seed, same episode, on every machine).
    pub fn reset(&mut self, start: Start) -> Result<(), TaskError> {
        self.data.reset()?;
        if let Start::Seed(seed) = start {
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
            let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * crate::random::unit_f64(&mut rng);
            let heading = uniform(-std::f64::consts::PI, std::f64::consts::PI);
            let angles: Vec<f64> = self
                .joint_ranges
                .iter()
                .map(|&(lo, hi)| uniform(lo, hi))
                .collect();
            let (root, j0) = (self.root_hinge, self.joint0);
            let qpos = self.data.qpos_mut();
            qpos[root] = heading;
            qpos[j0..j0 + angles.len()].copy_from_slice(&angles);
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
        if action.len() != self.joints {
            return Err(TaskError::ActionLength {
                expected: self.joints,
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

    /// The head's forward speed `−head_vel.y` (local frame; forward is −y).
    pub fn forward_speed(&self) -> f64 {
        let (vel, _) = self.body_sensors[0];
        -self.data.sensordata()[vel + 1]
    }

    /// `clamp(v / 0.1, 0, 1)`: the Control Suite's linear tolerance ramp.
    pub fn reward(&self) -> f64 {
        (self.forward_speed() / DESIRED_SPEED).clamp(0.0, 1.0)
    }

    /// The joint angles in radians, joint 0 nearest the head.
    pub fn joint_angles(&self) -> &[f64] {
        &self.data.qpos()[self.joint0..self.joint0 + self.joints]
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

    /// Observation length for learned (MLP) policies: N + 3(N + 1)
    /// ([`crate::joints::full_observation_len`]).
    pub fn full_observation_len(&self) -> usize {
        crate::joints::full_observation_len(self.joints)
    }

    /// The MLP observation: joint angles, then body velocities.
    pub fn full_observation(&self, out: &mut Vec<f64>) {
        let mut vel = Vec::with_capacity(crate::joints::body_velocities_len(self.joints));
        self.body_velocities(&mut vel);
        out.clear();
        out.extend_from_slice(self.joint_angles());
        out.extend_from_slice(&vel);
    }

    /// Write qpos and qvel directly, then recompute the derived quantities.
    /// For tests and cross-checks that need an exact state.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<(), TaskError> {
        let (nq, nv) = (self.data.qpos().len(), self.data.qvel().len());
        if qpos.len() != nq || qvel.len() != nv {
            return Err(TaskError::NotASwimmer {
                joints: self.joints,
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
