//! The swimmer, one at a time ([`Swimmer`]) or many at once on Rust threads
//! ([`VecSwimmer`]). Both step the same `SwimTask` and write the same
//! observation as `ncap eval` and the trainers (`ObservationKind::write`),
//! so a seed gives the same episode everywhere.

use std::sync::{Arc, Mutex, PoisonError};

use ncap_sim::frame::{draw_task, Trail};
use ncap_sim::policy::{ObservationKind, TimeFeature};
use ncap_sim::swimmer::{Scenario, Start, SwimTask, Task, TaskError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::error::{bad, bytes_of, f64s, task as task_error, SimulationError};

/// The observation an environment gives: the Control Suite's (joint
/// angles, `to_target` when navigating, body velocities), with Tonic's
/// time feature last when asked for.
fn observation_kind(time_feature: bool) -> ObservationKind {
    ObservationKind::Full {
        time: time_feature.then_some(TimeFeature::SWIM),
    }
}

/// `task` on a swimmer of `joints` joints, both checked.
fn scenario(joints: usize, task: &str) -> PyResult<Scenario> {
    let task = task.parse::<Task>().map_err(bad)?;
    Scenario::checked(task, joints).map_err(bad)
}

fn layout(kind: ObservationKind, scenario: Scenario) -> Vec<(String, usize, usize)> {
    kind.layout(scenario)
        .into_iter()
        .map(|s| (s.name.to_owned(), s.range.start, s.range.end))
        .collect()
}

/// One swimmer: reset to a seeded (or resting) start, step with actions,
/// read the observation and the reward.
#[pyclass(module = "ncap._native")]
pub struct Swimmer {
    // Python objects must be shareable between threads; MuJoCo's data may
    // move between threads but not be used from two at once.
    task: Mutex<SwimTask>,
    kind: ObservationKind,
    observation: Vec<f64>,
    /// Set by a failed step: the state is no longer an episode's.
    broken: Option<String>,
    /// Whether `reset` has been called.
    started: bool,
    /// The head's trail, kept only when the swimmer renders (not on the
    /// stepping path otherwise).
    trail: Option<Trail>,
}

#[pymethods]
impl Swimmer {
    /// A swimmer of `joints` joints set the `task` (`swim` or `navigate`),
    /// observing with or without the time feature; with `trails`, it keeps
    /// the head's trail for `render`.
    #[new]
    #[pyo3(signature = (joints = 5, task = "swim", time_feature = false, trails = false))]
    fn new(joints: usize, task: &str, time_feature: bool, trails: bool) -> PyResult<Self> {
        let sim = SwimTask::new(scenario(joints, task)?).map_err(task_error)?;
        Ok(Swimmer {
            task: Mutex::new(sim),
            kind: observation_kind(time_feature),
            observation: Vec::new(),
            broken: None,
            started: false,
            trail: trails.then(Trail::default),
        })
    }

    /// Joints of the body (the action's length).
    #[getter]
    fn joints(&self) -> usize {
        self.sim().joints()
    }

    /// The task's name.
    #[getter]
    fn task(&self) -> String {
        self.sim().task().to_string()
    }

    /// Values in an observation.
    #[getter]
    fn observation_len(&self) -> usize {
        self.kind.len(self.sim().scenario())
    }

    /// The observation's parts as `(name, start, end)`.
    #[getter]
    fn layout(&self) -> Vec<(String, usize, usize)> {
        layout(self.kind, self.sim().scenario())
    }

    /// Control steps since the reset.
    #[getter]
    fn step_count(&self) -> usize {
        self.sim().step_count()
    }

    /// Simulation time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim().time()
    }

    /// The target's position (navigate), world frame.
    #[getter]
    fn target(&self) -> (f64, f64, f64) {
        let [x, y, z] = self.sim().target();
        (x, y, z)
    }

    /// Start an episode: the Control Suite's randomised start drawn from
    /// `seed`, or the resting, straight body without one. Returns the first
    /// observation (f64 bytes).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyBytes>> {
        let start = seed.map_or(Start::Zero, Start::Seed);
        let task = self.task.get_mut().unwrap_or_else(PoisonError::into_inner);
        task.reset(start).map_err(task_error)?;
        self.kind.write(task, 0, &mut self.observation);
        self.broken = None;
        self.started = true;
        if let Some(t) = &mut self.trail {
            t.restart(task);
        }
        Ok(PyBytes::new(py, &bytes_of(&self.observation)))
    }

    /// One control step with `action` (f64 bytes, one per joint; MuJoCo
    /// clamps each to [-1, 1]). Returns the next observation and the reward.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &[u8],
    ) -> PyResult<(Bound<'py, PyBytes>, f64)> {
        if !self.started {
            return Err(bad("step() before reset(): start an episode first"));
        }
        if let Some(why) = &self.broken {
            return Err(SimulationError::new_err(format!(
                "{why}; reset() the environment before stepping again"
            )));
        }
        let action = f64s(action, self.sim_mut().joints(), "action")?;
        let reward = match self.sim_mut().step(&action) {
            Ok(r) => r,
            Err(e) => {
                let e = task_error(e);
                if e.is_instance_of::<SimulationError>(py) {
                    self.broken = Some(e.to_string());
                }
                return Err(e);
            }
        };
        let task = self.task.get_mut().unwrap_or_else(PoisonError::into_inner);
        self.kind
            .write(task, task.step_count(), &mut self.observation);
        if let Some(t) = &mut self.trail {
            t.extend(task);
        }
        Ok((PyBytes::new(py, &bytes_of(&self.observation)), reward))
    }

    /// Joint positions and velocities of the whole body (`qpos`, `qvel`).
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let sim = self.sim();
        let d = sim.data();
        (d.qpos().to_vec(), d.qvel().to_vec())
    }

    /// The nose's position, world frame.
    fn nose(&self) -> (f64, f64, f64) {
        let [x, y, z] = self.sim().nose();
        (x, y, z)
    }

    /// The body from above as `size` × `size` RGB pixels, rows north to
    /// south (`ncap_sim::frame`: `ncap render`'s scene, the view following
    /// the body, widened to the target when navigating); the trail is drawn
    /// when the swimmer was made with `trails=True`.
    #[pyo3(signature = (size = 360))]
    fn render<'py>(&self, py: Python<'py>, size: usize) -> PyResult<Bound<'py, PyBytes>> {
        let none = Trail::default();
        let trail = self.trail.as_ref().unwrap_or(&none);
        let pixels = draw_task(&self.sim(), trail, size).map_err(bad)?;
        Ok(PyBytes::new(py, &pixels))
    }
}

impl Swimmer {
    fn sim(&self) -> std::sync::MutexGuard<'_, SwimTask> {
        self.task.lock().unwrap_or_else(PoisonError::into_inner)
    }
    fn sim_mut(&mut self) -> &mut SwimTask {
        self.task.get_mut().unwrap_or_else(PoisonError::into_inner)
    }
}

/// One swimmer of a [`VecSwimmer`], with what its last step gave.
struct Slot {
    task: SwimTask,
    /// The seed of its current episode.
    seed: u64,
    /// Its episode ended at the last step: the next step starts the next one.
    ended: bool,
    observation: Vec<f64>,
    reward: f64,
    truncated: bool,
    /// The error of the last step, raised once the GIL is back.
    error: Option<TaskError>,
    /// The head's trail, kept only when the vector renders.
    trail: Option<Trail>,
}

impl Slot {
    fn reset(&mut self, kind: ObservationKind, seed: u64) -> Result<(), TaskError> {
        self.seed = seed;
        self.ended = false;
        self.task.reset(Start::Seed(seed))?;
        kind.write(&self.task, 0, &mut self.observation);
        if let Some(t) = &mut self.trail {
            t.restart(&self.task);
        }
        Ok(())
    }

    /// One step under Gymnasium's next-step autoreset: a swimmer whose
    /// episode ended at the previous step ignores its action and starts its
    /// next episode (reward 0, neither terminated nor truncated).
    fn advance(&mut self, kind: ObservationKind, action: &[f64], stride: u64, horizon: usize) {
        self.error = None;
        self.reward = 0.0;
        self.truncated = false;
        if self.ended {
            let next = self.seed.wrapping_add(stride);
            if let Err(e) = self.reset(kind, next) {
                self.error = Some(e);
            }
            return;
        }
        match self.task.step(action) {
            Ok(r) => {
                self.reward = r;
                let steps = self.task.step_count();
                kind.write(&self.task, steps, &mut self.observation);
                if let Some(t) = &mut self.trail {
                    t.extend(&self.task);
                }
                self.truncated = steps >= horizon;
                self.ended = self.truncated;
            }
            Err(e) => self.error = Some(e),
        }
    }
}

/// `num_envs` swimmers stepped together on Rust threads, without the GIL.
///
/// Seeds: `reset(seed)` starts swimmer `i` at episode `seed + i`, and each
/// swimmer's next episode is `num_envs` further on, so no two episodes of
/// one vector share a seed, and swimmer `i`'s first episode is the single
/// environment's `reset(seed=seed + i)`. Autoreset is Gymnasium's
/// next-step mode. The result does not depend on the thread count.
#[pyclass(module = "ncap._native")]
pub struct VecSwimmer {
    // Shareable between threads as Python requires (see `Swimmer`).
    slots: Mutex<Vec<Slot>>,
    kind: ObservationKind,
    threads: usize,
    horizon: usize,
    started: bool,
    broken: Option<String>,
}

#[pymethods]
impl VecSwimmer {
    /// `num_envs` swimmers of `joints` joints on `task`, stepped on
    /// `threads` threads (default: every core available).
    #[new]
    #[pyo3(signature = (num_envs, joints = 5, task = "swim", time_feature = false, threads = None, trails = false))]
    fn new(
        num_envs: usize,
        joints: usize,
        task: &str,
        time_feature: bool,
        threads: Option<usize>,
        trails: bool,
    ) -> PyResult<Self> {
        if !(1..=ncap_sim::limits::MAX_THREADS * 64).contains(&num_envs) {
            return Err(bad(format!(
                "num_envs {num_envs}: must lie in 1..={}",
                ncap_sim::limits::MAX_THREADS * 64
            )));
        }
        let threads = match threads {
            Some(0) => return Err(bad("threads 0: need at least one")),
            Some(t) if t > ncap_sim::limits::MAX_THREADS => {
                return Err(bad(format!(
                    "threads {t}: at most {}",
                    ncap_sim::limits::MAX_THREADS
                )))
            }
            Some(t) => t,
            None => ncap_sim::parallel::available_threads(),
        };
        let scenario = scenario(joints, task)?;
        let model: Arc<_> = scenario.model().map_err(task_error)?;
        let slots = (0..num_envs)
            .map(|_| {
                Ok(Slot {
                    task: SwimTask::with_model(&model, scenario).map_err(task_error)?,
                    seed: 0,
                    ended: false,
                    observation: Vec::new(),
                    reward: 0.0,
                    truncated: false,
                    error: None,
                    trail: trails.then(Trail::default),
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(VecSwimmer {
            slots: Mutex::new(slots),
            kind: observation_kind(time_feature),
            threads,
            horizon: ncap_sim::swimmer::EPISODE_STEPS,
            started: false,
            broken: None,
        })
    }

    /// Swimmers in the vector.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots().len()
    }

    /// Joints of each body.
    #[getter]
    fn joints(&self) -> usize {
        self.slots()[0].task.joints()
    }

    /// Values in one swimmer's observation.
    #[getter]
    fn observation_len(&self) -> usize {
        self.kind.len(self.slots()[0].task.scenario())
    }

    /// The observation's parts as `(name, start, end)`.
    #[getter]
    fn layout(&self) -> Vec<(String, usize, usize)> {
        layout(self.kind, self.slots()[0].task.scenario())
    }

    /// Each swimmer's current episode seed.
    #[getter]
    fn seeds(&self) -> Vec<u64> {
        self.slots().iter().map(|s| s.seed).collect()
    }

    /// Start every swimmer: swimmer `i` at episode `seed + i`. Returns the
    /// observations, swimmer after swimmer (f64 bytes).
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyBytes>> {
        let kind = self.kind;
        for (i, slot) in self.slots_mut().iter_mut().enumerate() {
            slot.reset(kind, seed.wrapping_add(i as u64))
                .map_err(|e| crate::error::task_in(&format!("swimmer {i}: "), &e))?;
        }
        self.started = true;
        self.broken = None;
        Ok(PyBytes::new(py, &self.observations()))
    }

    /// Every swimmer's frame (as `Swimmer.render`), swimmer after swimmer:
    /// `num_envs` × `size` × `size` × 3 bytes. Trails are drawn when the
    /// vector was made with `trails=True`.
    #[pyo3(signature = (size = 360))]
    fn render<'py>(&self, py: Python<'py>, size: usize) -> PyResult<Bound<'py, PyBytes>> {
        let slots = self.slots();
        const LIMIT: usize = 1 << 30;
        let bytes = slots
            .len()
            .checked_mul(size)
            .and_then(|b| b.checked_mul(size))
            .and_then(|b| b.checked_mul(3))
            .filter(|&b| b <= LIMIT)
            .ok_or_else(|| {
                bad(format!(
                    "frames of {} swimmers at {size} pixels exceed {LIMIT} bytes: render fewer or smaller",
                    slots.len()
                ))
            })?;
        let mut pixels = Vec::with_capacity(bytes);
        let none = Trail::default();
        for s in slots.iter() {
            let trail = s.trail.as_ref().unwrap_or(&none);
            pixels.extend(draw_task(&s.task, trail, size).map_err(bad)?);
        }
        Ok(PyBytes::new(py, &pixels))
    }

    /// One step of every swimmer with `actions` (f64 bytes, `num_envs` ×
    /// `joints`, swimmer after swimmer). Returns the observations, the
    /// rewards (f64 bytes) and, per swimmer, whether its episode was
    /// truncated at the time limit (one byte each). A swimmer never
    /// terminates: the swimmer has no terminal state.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &[u8],
    ) -> PyResult<(
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
    )> {
        if !self.started {
            return Err(bad("step() before reset(): start the episodes first"));
        }
        if let Some(why) = &self.broken {
            return Err(SimulationError::new_err(format!(
                "{why}; reset() the environments before stepping again"
            )));
        }
        let joints = self.joints();
        let n = self.slots().len();
        let actions = f64s(actions, n * joints, "actions")?;
        if let Some(i) = actions.iter().position(|a| !a.is_finite()) {
            return Err(bad(format!(
                "action {} of swimmer {} is not finite ({})",
                i % joints,
                i / joints,
                actions[i]
            )));
        }
        let (kind, stride, horizon) = (self.kind, n as u64, self.horizon);
        let threads = self.threads.min(n);
        let slots = self.slots.get_mut().unwrap_or_else(PoisonError::into_inner);
        py.detach(|| {
            // Swimmers are handed out one at a time, not in fixed shares: on
            // a shared machine one core is often taken away for a while, and
            // with fixed halves the whole step would wait for that core's
            // half. Each swimmer's step is the same on any thread, so the
            // result does not depend on who took it.
            let queue = Mutex::new(slots.iter_mut().zip(actions.chunks(joints)));
            let run = || loop {
                let next = queue.lock().unwrap_or_else(PoisonError::into_inner).next();
                match next {
                    Some((slot, a)) => slot.advance(kind, a, stride, horizon),
                    None => break,
                }
            };
            // This thread steps too: one thread fewer to start per step.
            std::thread::scope(|scope| {
                for _ in 1..threads {
                    scope.spawn(run);
                }
                run();
            });
        });
        let slots = self.slots.get_mut().unwrap_or_else(PoisonError::into_inner);
        if let Some((i, e)) = slots
            .iter()
            .enumerate()
            .find_map(|(i, s)| s.error.as_ref().map(|e| (i, e)))
        {
            let context = format!("swimmer {i}: ");
            if crate::error::is_simulation(e) {
                self.broken = Some(format!("{context}{e}"));
            }
            return Err(crate::error::task_in(&context, e));
        }
        let rewards: Vec<f64> = self.slots().iter().map(|s| s.reward).collect();
        let truncated: Vec<u8> = self.slots().iter().map(|s| u8::from(s.truncated)).collect();
        Ok((
            PyBytes::new(py, &self.observations()),
            PyBytes::new(py, &bytes_of(&rewards)),
            PyBytes::new(py, &truncated),
        ))
    }
}

impl VecSwimmer {
    fn slots(&self) -> std::sync::MutexGuard<'_, Vec<Slot>> {
        self.slots.lock().unwrap_or_else(PoisonError::into_inner)
    }
    fn slots_mut(&mut self) -> &mut Vec<Slot> {
        self.slots.get_mut().unwrap_or_else(PoisonError::into_inner)
    }

    fn observations(&self) -> Vec<u8> {
        self.slots()
            .iter()
            .flat_map(|s| s.observation.iter().flat_map(|v| v.to_le_bytes()))
            .collect()
    }
}
