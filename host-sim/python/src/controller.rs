//! The controller from Python: a weights file's policy (NCAP through
//! ncap-core, so its actions are the firmware's to the bit; or an MLP), the
//! weights file's read and write, and `bake`, which is `ncap bake`.

use std::path::PathBuf;

use ncap_sim::policy::{AnyPolicy, NcapPolicy, ObservationKind, TimeFeature};
use ncap_sim::swimmer::{Scenario, Task};
use ncap_sim::weights_file::{Provenance, WeightsFile};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::error::{bad, bytes_of, f64s, io};

/// A controller: reset it at an episode's start, then map each observation
/// to actions.
#[pyclass(module = "ncap._native")]
pub struct Controller {
    policy: AnyPolicy,
    task: Task,
    /// The file it came from, for `save` to keep its provenance.
    provenance: Provenance,
    actions: Vec<f64>,
}

fn weights_error(e: ncap_sim::weights_file::WeightsFileError) -> PyErr {
    match e {
        ncap_sim::weights_file::WeightsFileError::Io { .. } => io(e),
        other => bad(other),
    }
}

#[pymethods]
impl Controller {
    /// The controller in a weights file (`weights.json`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let (file, policy) = WeightsFile::load(&path).map_err(weights_error)?;
        Ok(Controller::new(policy, file.task, file.provenance))
    }

    /// The reference's NCAP swimmer or MLP actor from a Tonic checkpoint
    /// (`.pt`, read without PyTorch), as `ncap import tonic` reads it;
    /// `save` then writes it as a weights file.
    #[staticmethod]
    #[pyo3(signature = (path, joints = None, signs = "constrained", activation = None))]
    fn from_tonic(
        path: PathBuf,
        joints: Option<usize>,
        signs: &str,
        activation: Option<&str>,
    ) -> PyResult<Self> {
        use ncap_sim::reference::tonic::{self, ImportOptions, TonicError};
        let joints = joints
            .map(ncap_sim::joints::Joints::new)
            .transpose()
            .map_err(bad)?;
        let signs = signs.parse().map_err(bad)?;
        let activation = activation.map(str::parse).transpose().map_err(bad)?;
        let options = ImportOptions {
            joints,
            signs,
            activation,
        };
        let file = tonic::import(&path, options).map_err(|e| match e {
            TonicError::File(ref f) if !path.is_file() => io(f),
            other => bad(other),
        })?;
        let policy = file.policy().map_err(weights_error)?;
        Ok(Controller::new(policy, file.task, file.provenance))
    }

    /// NCAP at its initial weights for `joints` joints on `task` (to
    /// navigate: with its turn and speed inputs and the fixed steering law).
    #[staticmethod]
    #[pyo3(signature = (joints = 5, task = "swim"))]
    fn initial(joints: usize, task: &str) -> PyResult<Self> {
        let task: Task = task.parse().map_err(bad)?;
        let policy = match task {
            Task::Swim => NcapPolicy::swim(joints),
            Task::Navigate => NcapPolicy::navigate(joints),
        }
        .map_err(bad)?;
        Ok(Controller::new(
            AnyPolicy::Ncap(policy),
            task,
            Provenance::default(),
        ))
    }

    /// Joints it drives.
    #[getter]
    fn joints(&self) -> usize {
        self.policy.joints()
    }

    /// The task it was made for.
    #[getter]
    fn task(&self) -> String {
        self.task.to_string()
    }

    /// The family: `ncap`, `mlp` or `dense`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.policy.kind()
    }

    /// A short description, e.g. `NCAP shared/constrained (4 params)`.
    #[getter]
    fn label(&self) -> String {
        self.policy.label()
    }

    /// The raw parameters.
    #[getter]
    fn params(&self) -> Vec<f32> {
        self.policy.params()
    }

    /// Whether it reads the time feature (then the environment must give it).
    #[getter]
    fn time_feature(&self) -> bool {
        matches!(self.own_kind(), ObservationKind::Full { time: Some(_) })
    }

    /// Values of the observation it reads itself (NCAP: the joint angles,
    /// and `to_target` when navigating; an MLP: the full observation).
    #[getter]
    fn observation_len(&self) -> PyResult<usize> {
        Ok(self.own_kind().len(self.scenario()?))
    }

    /// Start of an episode (NCAP's oscillator back to step 0).
    fn reset(&mut self) {
        self.policy.as_policy().reset();
    }

    /// Actions in [-1, 1] for `observation` (f64 bytes): the environment's
    /// observation, with or without the time feature, or only what this
    /// controller reads ([`Controller::observation_len`]). NCAP reads the
    /// leading joint angles (and `to_target`) of it, which is where the
    /// Control Suite puts them.
    fn act<'py>(&mut self, py: Python<'py>, observation: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
        let scenario = self.scenario()?;
        let joints = scenario.joints();
        let own = self.own_kind();
        let need = own.len(scenario);
        let found = observation.len() / 8;
        let full = |time| ObservationKind::Full { time }.len(scenario);
        let accepted = match own {
            ObservationKind::Full { .. } => vec![need],
            _ => vec![need, full(None), full(Some(TimeFeature::SWIM))],
        };
        if observation.len() % 8 != 0 || !accepted.contains(&found) {
            return Err(bad(format!(
                "observation: expected {} values for this {}-joint {} controller, got {}{}",
                accepted
                    .iter()
                    .map(|n| n.to_string())
                    .collect::<Vec<_>>()
                    .join(" or "),
                joints,
                self.kind(),
                found,
                if self.time_feature() {
                    " (it reads the time feature: make the environment with time_feature=True)"
                } else {
                    ""
                }
            )));
        }
        let values = f64s(observation, found, "observation")?;
        if let Some(i) = values[..need].iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "observation {i} is not finite ({})",
                values[i]
            )));
        }
        self.actions.resize(joints, 0.0);
        self.policy
            .as_policy()
            .act(&values[..need], &mut self.actions)
            .map_err(bad)?;
        Ok(PyBytes::new(py, &bytes_of(&self.actions)))
    }

    /// The same controller for a body of `joints` joints (NCAP adds or
    /// removes modules; an MLP's or the dense circuit's sizes are fixed).
    fn adapt(&self, joints: usize) -> PyResult<Controller> {
        let joints = ncap_sim::joints::Joints::new(joints).map_err(bad)?;
        let policy = self.policy.adapt(joints).map_err(bad)?;
        Ok(Controller::new(policy, self.task, self.provenance.clone()))
    }

    /// Write it as a weights file, atomically (its provenance kept).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        WeightsFile::from_policy(&self.policy, self.task, self.provenance.clone())
            .write(&path)
            .map_err(weights_error)
    }
}

impl Controller {
    fn new(policy: AnyPolicy, task: Task, provenance: Provenance) -> Controller {
        Controller {
            policy,
            task,
            provenance,
            actions: Vec::new(),
        }
    }

    fn own_kind(&self) -> ObservationKind {
        self.policy.observation_kind()
    }

    /// Its task on the body it drives (a policy's joint count is always
    /// in range; the check turns a broken invariant into an error).
    fn scenario(&self) -> PyResult<Scenario> {
        Scenario::checked(self.task, self.policy.joints()).map_err(bad)
    }
}

/// `ncap bake`: the weights file at `weights` as ncap-core constants, in
/// Rust source written to `out` (the same bytes `ncap bake` writes).
/// Returns the joint count.
#[pyfunction]
#[pyo3(signature = (weights, out, capacity = ncap_hil::bake::DEFAULT_CAPACITY))]
pub fn bake(weights: PathBuf, out: PathBuf, capacity: usize) -> PyResult<usize> {
    ncap_hil::bake::bake_file(&weights, &out, capacity)
        .map(|f| f.joints)
        .map_err(|e| match e {
            ncap_hil::bake::BakeError::Write { .. } => io(e),
            other => bad(other),
        })
}

/// A weights file, validated, as JSON text.
#[pyfunction]
pub fn read_weights(path: PathBuf) -> PyResult<String> {
    let file = WeightsFile::read(&path).map_err(weights_error)?;
    serde_json::to_string(&file).map_err(bad)
}

/// Write JSON text as a weights file at `path`, atomically, after
/// validating it as `ncap` would on reading it back.
#[pyfunction]
pub fn write_weights(path: PathBuf, text: &str) -> PyResult<()> {
    let label = path.display().to_string();
    let file = WeightsFile::parse(text, &label).map_err(weights_error)?;
    file.write(&path).map_err(weights_error)
}
