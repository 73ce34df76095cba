//! NCAP's training switches: the paper's ablations (weight sharing, sign
//! constraints, initialisation); the circuit trains under ES, PPO and DDPG.

use ncap_core::{Architecture, Init, Oscillator, Sharing, SignConstraint, Steering, Weights};
use serde::{Deserialize, Serialize};

use super::{Switches, TrainFamily};
use crate::policy::{NcapPolicy, ObservationKind, PolicyError, TimeFeature, HOST_CAPACITY};
use crate::rl::actor::{ActorNet, MlpActorInput};
use crate::rl::ncap_actor::NcapActor;
use crate::run::TrainError;
use crate::swimmer::{Scenario, Task};

/// NCAP with its ablation switches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NcapConfig {
    /// Weight sharing.
    pub sharing: Sharing,
    /// Sign constraints.
    pub signs: SignConstraint,
    /// Initialisation.
    pub init: Init,
}

impl Default for NcapConfig {
    /// The paper's circuit: shared, sign-constrained, constant initialisation.
    fn default() -> Self {
        NcapConfig {
            sharing: Sharing::Shared,
            signs: SignConstraint::Constrained,
            init: Init::Constant,
        }
    }
}

impl TrainFamily for NcapPolicy {
    type Config = NcapConfig;
    const SWITCHES: &'static [&'static str] = &["sharing", "signs", "init"];
    const DIFFERENTIABLE: bool = true;

    fn with_switches(c: NcapConfig, s: &Switches) -> NcapConfig {
        NcapConfig {
            sharing: s.sharing.unwrap_or(c.sharing),
            signs: s.signs.unwrap_or(c.signs),
            init: s.init.unwrap_or(c.init),
        }
    }

    /// A few hundred at most (the unshared circuit at the largest body).
    fn param_estimate(_: &NcapConfig, _: Scenario, _: bool) -> u64 {
        1024
    }

    /// The circuit reads joint angles (its oscillator counts steps itself)
    /// and, to navigate, `to_target` through the fixed steering law with
    /// its turn and speed inputs on.
    fn initial(
        c: &NcapConfig,
        scenario: Scenario,
        _: ObservationKind,
        seed: u64,
    ) -> Result<NcapPolicy, PolicyError> {
        let steers = scenario.task() == Task::Navigate;
        let arch = Architecture {
            sharing: c.sharing,
            signs: c.signs,
            turn: steers,
            speed: steers,
        };
        let w = Weights::<HOST_CAPACITY>::new(arch, scenario.joints(), c.init, seed)?;
        let p = NcapPolicy::new(w, Oscillator::SWIM);
        if steers {
            p.with_steering(Steering::FIXED)
        } else {
            Ok(p)
        }
    }

    fn actor(p: &NcapPolicy, time: TimeFeature, _: MlpActorInput) -> Result<ActorNet, TrainError> {
        Ok(ActorNet::Ncap(NcapActor::new(p, time)?))
    }
}
