//! The dense circuit's training switch: its sign constraint. It trains
//! under ES only (there is no differentiable form of it here).

use ncap_core::SignConstraint;
use serde::{Deserialize, Serialize};

use super::{Switches, TrainFamily};
use crate::policy::{DensePolicy, ObservationKind, PolicyError, TimeFeature};
use crate::rl::actor::{ActorNet, MlpActorInput};
use crate::run::TrainError;
use crate::swimmer::{Scenario, Task};

/// The circuit's shape densely connected (the sparsity ablation; ES only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DenseConfig {
    /// Sign constraints by cell type.
    pub signs: SignConstraint,
}

impl Default for DenseConfig {
    /// Signs constrained by cell type, as the circuit's.
    fn default() -> Self {
        DenseConfig {
            signs: SignConstraint::Constrained,
        }
    }
}

impl TrainFamily for DensePolicy {
    type Config = DenseConfig;
    const SWITCHES: &'static [&'static str] = &["signs"];
    const DIFFERENTIABLE: bool = false;

    fn with_switches(c: DenseConfig, s: &Switches) -> DenseConfig {
        DenseConfig {
            signs: s.signs.unwrap_or(c.signs),
        }
    }

    /// A few hundred at most (220 at five joints).
    fn param_estimate(_: &DenseConfig, _: Scenario, _: bool) -> u64 {
        1024
    }

    fn initial(
        c: &DenseConfig,
        scenario: Scenario,
        _: ObservationKind,
        seed: u64,
    ) -> Result<DensePolicy, PolicyError> {
        if scenario.task() != Task::Swim {
            return Err(PolicyError::Unsupported(
                "the dense circuit has no turn or speed inputs: it swims forward only",
            ));
        }
        DensePolicy::new(scenario.joints(), c.signs, seed)
    }

    fn actor(_: &DensePolicy, _: TimeFeature, _: MlpActorInput) -> Result<ActorNet, TrainError> {
        Err(TrainError::Config(super::es_only("dense")))
    }
}
