//! Each policy family's training side, and the one `PolicyConfig` over them.
//!
//! A family's policy type (declared in `ncap-sim`'s `policy` module)
//! implements [`TrainFamily`] here, in one module per family: its training
//! switches (the `policy` object of a trainer's configuration, beside
//! `kind`), how they are checked and how a fresh policy is made from them,
//! which command-line switches it takes, and its differentiable actor for
//! PPO and DDPG if it has one. [`PolicyConfig`] is generated from the same
//! list of families as `AnyPolicy` and `PolicySpec`
//! ([`ncap_sim::policy_families!`]), so a family is added by its two
//! modules (simulation and training) and one line of that list.

pub mod dense;
pub mod mlp;
pub mod ncap;

use ncap_core::{Init, Sharing, SignConstraint};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::config::ConfigError;
use crate::policy::{Activation, AnyPolicy, ObservationKind, PolicyError, PolicyFamily};
use crate::rl::actor::{ActorNet, MlpActorInput};
use crate::run::TrainError;
use crate::swimmer::Scenario;

pub use dense::DenseConfig;
pub use mlp::MlpConfig;
pub use ncap::NcapConfig;

/// The policy switches given on the command line (each `None` when not
/// given); a family reads the ones it names in [`TrainFamily::SWITCHES`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Switches {
    /// `--sharing`.
    pub sharing: Option<Sharing>,
    /// `--signs`.
    pub signs: Option<SignConstraint>,
    /// `--init`.
    pub init: Option<Init>,
    /// `--hidden`.
    pub hidden: Option<Vec<usize>>,
    /// `--activation`.
    pub activation: Option<Activation>,
}

impl Switches {
    /// The names of the switches that were given, in flag order.
    pub fn given(&self) -> Vec<&'static str> {
        [
            ("sharing", self.sharing.is_some()),
            ("signs", self.signs.is_some()),
            ("init", self.init.is_some()),
            ("hidden", self.hidden.is_some()),
            ("activation", self.activation.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }
}

/// A policy family as the trainers make and train it.
pub trait TrainFamily: PolicyFamily {
    /// Its training switches: the `policy` object of a trainer's
    /// configuration, without `kind`.
    type Config: Serialize + DeserializeOwned + Clone + PartialEq + std::fmt::Debug + Default;

    /// The command-line switches it takes (flag names without `--`).
    const SWITCHES: &'static [&'static str];

    /// `config` with the given switches applied (only those in
    /// [`Self::SWITCHES`] are ever given).
    fn with_switches(config: Self::Config, switches: &Switches) -> Self::Config;

    /// Check the switches.
    fn validate(_config: &Self::Config) -> Result<(), ConfigError> {
        Ok(())
    }

    /// Its parameter count in `scenario`, reading the full observation
    /// (with the time feature when `time`): what the run's memory estimate
    /// uses, an upper bound where it is not exact.
    fn param_estimate(config: &Self::Config, scenario: Scenario, time: bool) -> u64;

    /// The initial policy in `scenario`, reading `observation`, initialised
    /// from `seed`.
    fn initial(
        config: &Self::Config,
        scenario: Scenario,
        observation: ObservationKind,
        seed: u64,
    ) -> Result<Self, PolicyError>;

    /// Whether PPO and DDPG can train it ([`Self::actor`] gives its
    /// differentiable form); otherwise it trains with ES only.
    const DIFFERENTIABLE: bool;

    /// The differentiable actor PPO and DDPG train, for `initial` (the
    /// policy [`Self::initial`] made), reading the time feature `time`.
    fn actor(
        initial: &Self,
        time: crate::policy::TimeFeature,
        mlp_input: MlpActorInput,
    ) -> Result<ActorNet, TrainError>;
}

/// The message of a family without a differentiable form.
pub(crate) fn es_only(kind: &str) -> ConfigError {
    crate::config::bad(
        "policy",
        format!("{kind} trains with ES only (it has no differentiable form here)"),
    )
}

/// Generates [`PolicyConfig`] and its dispatch to each family from the list.
macro_rules! policy_config {
    ($($(#[$doc:meta])* $family:ident($policy:ty) = $kind:literal,)+) => {
        /// Which policy to train, with its switches: each family's
        /// [`TrainFamily::Config`], tagged by `kind`.
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(tag = "kind")]
        pub enum PolicyConfig {
            $($(#[$doc])* #[serde(rename = $kind)] $family(<$policy as TrainFamily>::Config),)+
        }

        /// The names of the families, in the list's order (`ncap`, `mlp`, `dense`).
        pub const KINDS: &[&str] = &[$($kind,)+];

        impl PolicyConfig {
            /// Its family's name in files and flags.
            pub fn kind(&self) -> &'static str {
                match self { $(PolicyConfig::$family(_) => $kind,)+ }
            }

            /// The default switches of the family named `kind`.
            pub fn default_of(kind: &str) -> Option<PolicyConfig> {
                match kind {
                    $($kind => Some(PolicyConfig::$family(Default::default())),)+
                    _ => None,
                }
            }

            /// The switches the family named `kind` takes.
            pub fn switches_of(kind: &str) -> &'static [&'static str] {
                match kind {
                    $($kind => <$policy as TrainFamily>::SWITCHES,)+
                    _ => &[],
                }
            }

            /// These switches with `switches` applied.
            fn apply(self, switches: &Switches) -> PolicyConfig {
                match self {
                    $(PolicyConfig::$family(c) => PolicyConfig::$family(
                        <$policy as TrainFamily>::with_switches(c, switches),
                    ),)+
                }
            }

            /// Check the switches.
            pub fn validate(&self) -> Result<(), ConfigError> {
                match self { $(PolicyConfig::$family(c) => <$policy as TrainFamily>::validate(c),)+ }
            }

            /// Parameters of this policy in `scenario`, reading the full observation (with the time feature when
            /// `time`): exact for an MLP; the circuit's and the dense
            /// circuit's are a few hundred at most.
            pub fn param_estimate(&self, scenario: Scenario, time: bool) -> u64 {
                match self {
                    $(PolicyConfig::$family(c) => {
                        <$policy as TrainFamily>::param_estimate(c, scenario, time)
                    })+
                }
            }

            /// Whether PPO and DDPG can train it.
            pub fn differentiable(&self) -> bool {
                match self { $(PolicyConfig::$family(_) => <$policy as TrainFamily>::DIFFERENTIABLE,)+ }
            }

            /// The initial policy in `scenario`. NCAP reads joint angles (its oscillator counts steps itself)
            /// and, to navigate, `to_target` through the fixed steering law
            /// with its turn and speed inputs on; an MLP reads
            /// `observation` and is initialised like PyTorch's `nn.Linear`
            /// from `seed`.
            pub fn initial_policy(
                &self,
                scenario: Scenario,
                observation: ObservationKind,
                seed: u64,
            ) -> Result<AnyPolicy, PolicyError> {
                match self {
                    $(PolicyConfig::$family(c) => {
                        <$policy as TrainFamily>::initial(c, scenario, observation, seed)
                            .map(AnyPolicy::$family)
                    })+
                }
            }

            /// The differentiable actor for these switches and its initial
            /// raw parameters (see [`ActorNet::new`]).
            pub(crate) fn actor(
                &self,
                scenario: Scenario,
                time: crate::policy::TimeFeature,
                mlp_input: MlpActorInput,
                seed: u64,
            ) -> Result<(ActorNet, Vec<f32>), TrainError> {
                let observation = ObservationKind::Full { time: Some(time) };
                match self {
                    $(PolicyConfig::$family(c) => {
                        if !<$policy as TrainFamily>::DIFFERENTIABLE {
                            return Err(TrainError::Config(es_only($kind)));
                        }
                        let p = <$policy as TrainFamily>::initial(c, scenario, observation, seed)?;
                        let net = <$policy as TrainFamily>::actor(&p, time, mlp_input)?;
                        Ok((net, crate::policy::Parametric::params(&p)))
                    })+
                }
            }
        }
    };
}

ncap_sim::policy_families!(policy_config);

impl Default for PolicyConfig {
    /// The paper's NCAP: shared, sign-constrained, constant initialisation.
    fn default() -> Self {
        PolicyConfig::Ncap(NcapConfig::default())
    }
}

impl PolicyConfig {
    /// An MLP with these widths and activation.
    pub fn mlp(hidden: &[usize], activation: Activation) -> Self {
        PolicyConfig::Mlp(MlpConfig {
            hidden: hidden.to_vec(),
            activation,
        })
    }

    /// The command line's choice: the family `kind` (or `base`'s when not
    /// given) with `switches` applied. The switches start from `base` when
    /// it is of that family, else from the trainer's default for it in
    /// `defaults` (each algorithm has its own MLP), else from the family's
    /// own defaults. A switch the family does not take is refused, naming
    /// the families that do.
    pub fn choose(
        kind: Option<&str>,
        base: PolicyConfig,
        defaults: &[PolicyConfig],
        switches: &Switches,
    ) -> Result<PolicyConfig, String> {
        let kind = kind.unwrap_or(base.kind());
        let takes = Self::switches_of(kind);
        let refused: Vec<&str> = switches
            .given()
            .into_iter()
            .filter(|s| !takes.contains(s))
            .collect();
        if !refused.is_empty() {
            let clauses: Vec<String> = refused
                .iter()
                .map(|s| {
                    let families: Vec<&str> = KINDS
                        .iter()
                        .copied()
                        .filter(|k| Self::switches_of(k).contains(s))
                        .collect();
                    format!("--{s} applies to --policy {} only", families.join(" or "))
                })
                .collect();
            return Err(format!("{} (this is --policy {kind})", clauses.join("; ")));
        }
        let start = if base.kind() == kind {
            base
        } else if let Some(d) = defaults.iter().find(|d| d.kind() == kind) {
            d.clone()
        } else {
            Self::default_of(kind).ok_or_else(|| {
                format!("no policy family {kind:?} (there are {})", KINDS.join(", "))
            })?
        };
        Ok(start.apply(switches))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ncap(sharing: Sharing, signs: SignConstraint, init: Init) -> PolicyConfig {
        PolicyConfig::Ncap(NcapConfig {
            sharing,
            signs,
            init,
        })
    }

    #[test]
    fn the_json_form_is_the_family_tagged_by_kind() {
        let v = serde_json::to_value(PolicyConfig::default()).unwrap();
        assert_eq!(
            v,
            serde_json::json!({"kind": "ncap", "sharing": "shared", "signs": "constrained", "init": "constant"})
        );
        let v = serde_json::to_value(PolicyConfig::mlp(&[12, 10, 10], Activation::Relu)).unwrap();
        assert_eq!(
            v,
            serde_json::json!({"kind": "mlp", "hidden": [12, 10, 10], "activation": "relu"})
        );
        let bad: Result<PolicyConfig, _> = serde_json::from_value(
            serde_json::json!({"kind": "dense", "signs": "constrained", "hidden": [2]}),
        );
        assert!(bad.unwrap_err().to_string().contains("hidden"));
        let bad: Result<PolicyConfig, _> =
            serde_json::from_value(serde_json::json!({"kind": "cnn"}));
        assert!(bad.unwrap_err().to_string().contains("cnn"));
        assert_eq!(KINDS, ["ncap", "mlp", "dense"]);
    }

    #[test]
    fn switches_apply_to_the_chosen_family() {
        let base = ncap(Sharing::Shared, SignConstraint::Constrained, Init::Uniform);
        let ddpg_mlp = PolicyConfig::mlp(&[256, 256], Activation::Relu);
        // The base's family keeps what the switches do not say.
        let s = Switches {
            sharing: Some(Sharing::Unshared),
            ..Switches::default()
        };
        assert_eq!(
            PolicyConfig::choose(None, base.clone(), std::slice::from_ref(&ddpg_mlp), &s).unwrap(),
            ncap(
                Sharing::Unshared,
                SignConstraint::Constrained,
                Init::Uniform
            )
        );
        // Another family starts from the trainer's default for it ...
        let s = Switches {
            activation: Some(Activation::Tanh),
            ..Switches::default()
        };
        assert_eq!(
            PolicyConfig::choose(
                Some("mlp"),
                base.clone(),
                std::slice::from_ref(&ddpg_mlp),
                &s
            )
            .unwrap(),
            PolicyConfig::mlp(&[256, 256], Activation::Tanh)
        );
        // ... or from its own defaults.
        assert_eq!(
            PolicyConfig::choose(
                Some("dense"),
                base.clone(),
                &[ddpg_mlp],
                &Switches::default()
            )
            .unwrap(),
            PolicyConfig::Dense(DenseConfig::default())
        );
        assert_eq!(
            PolicyConfig::choose(Some("mlp"), base, &[], &Switches::default()).unwrap(),
            PolicyConfig::Mlp(MlpConfig::default())
        );
    }

    #[test]
    fn a_switch_of_another_family_is_refused_naming_the_families_that_take_it() {
        let s = Switches {
            hidden: Some(vec![8]),
            signs: Some(SignConstraint::Unconstrained),
            ..Switches::default()
        };
        let e = PolicyConfig::choose(Some("mlp"), PolicyConfig::default(), &[], &s).unwrap_err();
        assert_eq!(
            e,
            "--signs applies to --policy ncap or dense only (this is --policy mlp)"
        );
        let e = PolicyConfig::choose(None, PolicyConfig::default(), &[], &s).unwrap_err();
        assert_eq!(
            e,
            "--hidden applies to --policy mlp only (this is --policy ncap)"
        );
        let e = PolicyConfig::choose(
            Some("cnn"),
            PolicyConfig::default(),
            &[],
            &Switches::default(),
        )
        .unwrap_err();
        assert!(e.contains("ncap, mlp, dense"), "{e}");
    }

    #[test]
    fn only_the_dense_circuit_lacks_a_differentiable_form() {
        assert!(PolicyConfig::default().differentiable());
        assert!(PolicyConfig::mlp(&[4], Activation::Tanh).differentiable());
        let dense = PolicyConfig::Dense(DenseConfig::default());
        assert!(!dense.differentiable());
        let e = dense
            .actor(
                Scenario::swim(5).unwrap(),
                crate::policy::TimeFeature { horizon: 1000 },
                MlpActorInput::Raw,
                0,
            )
            .unwrap_err();
        assert!(e.to_string().contains("dense trains with ES only"), "{e}");
    }
}
