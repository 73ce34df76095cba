//! The actor network PPO and DDPG differentiate: the NCAP circuit or an
//! MLP, as a function of one flat raw-parameter vector, plus the rollout
//! policy ([`AnyPolicy`]) with the same parameters.
//!
//! As in the reference (SWIMMER.md §7): the NCAP actor reads the raw joint
//! angles (and its step, from the time feature); an MLP actor reads the raw
//! observation too ([`MlpActorInput::Raw`]), while the critics read it
//! normalised. Both end in actions in [−1, 1].

use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};

use super::ncap_actor::{NcapActor, NcapInputs};
use super::nn::{matrix, MlpLayout, MlpTensors};
use crate::policy::{AnyPolicy, MlpPolicy, Normaliser, TimeFeature};
use crate::run::TrainError;

/// What an MLP actor reads.
///
/// The reference's actor reads the raw observation: Tonic's
/// `Actor.initialize` hands the observation normaliser to its encoder as the
/// second positional argument, which `ObservationEncoder.initialize` takes
/// as `action_space`, so the actor's encoder holds no normaliser and only the
/// critics (whose `Critic.initialize` passes it by name) normalise. This
/// holds for PPO and DDPG alike, and for the target actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MlpActorInput {
    /// The raw observation: the reference's.
    #[default]
    Raw,
    /// The observation through the run's normaliser: what this project's
    /// MLP actors read before stop 23, kept to re-run the results they
    /// trained.
    Normalised,
}

ncap_core::named!(MlpActorInput, "MLP actor input", {
    Raw => "raw",
    Normalised => "normalised",
});
ncap_core::named_serde!(MlpActorInput);

/// The differentiable actor.
// Built once per run; the NCAP variant's size (its fixed-capacity template
// controller) costs nothing there.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ActorNet {
    /// The NCAP circuit.
    Ncap(NcapActor),
    /// An MLP with a tanh output.
    Mlp {
        /// Its layout.
        layout: MlpLayout,
        /// The time feature it reads last.
        time: TimeFeature,
        /// Whether it reads the observation raw or normalised.
        input: MlpActorInput,
    },
}

/// A batch prepared for the actor.
#[derive(Debug, Clone)]
pub enum ActorInput {
    /// NCAP's gradient-free inputs.
    Ncap(NcapInputs),
    /// The observations `(B, D)`, raw or normalised as the actor reads them.
    Mlp(Tensor),
}

/// The trainable parameters of one forward pass, to read the gradient from.
#[derive(Debug)]
pub enum Trainable {
    /// NCAP's raw weights.
    Ncap(Var),
    /// An MLP's layers.
    Mlp(MlpTensors),
}

impl Trainable {
    /// The flat gradient.
    pub fn flat_grad(&self, grads: &GradStore) -> candle_core::Result<Vec<f32>> {
        match self {
            Trainable::Ncap(v) => match grads.get(v.as_tensor()) {
                Some(g) => g.to_vec1::<f32>(),
                None => Ok(vec![0.0; v.as_tensor().elem_count()]),
            },
            Trainable::Mlp(t) => t.flat_grad(grads),
        }
    }
}

impl ActorNet {
    /// Number of raw parameters.
    pub fn param_count(&self) -> usize {
        match self {
            ActorNet::Ncap(a) => a.param_count(),
            ActorNet::Mlp { layout, .. } => layout.param_count(),
        }
    }

    /// Prepare a row-major batch of `dim` values each: the `raw`
    /// observations (NCAP, and an MLP reading them raw) or their
    /// `normalised` form (an MLP reading them normalised).
    pub fn prepare(
        &self,
        raw: &[f32],
        normalised: &[f32],
        dim: usize,
    ) -> candle_core::Result<ActorInput> {
        Ok(match self {
            ActorNet::Ncap(a) => ActorInput::Ncap(a.inputs(raw, dim)),
            ActorNet::Mlp { input, .. } => {
                let x = match input {
                    MlpActorInput::Raw => raw,
                    MlpActorInput::Normalised => normalised,
                };
                ActorInput::Mlp(matrix(x, x.len() / dim, dim)?)
            }
        })
    }

    /// Actions `(B, N)` with constant parameters.
    pub fn forward(&self, params: &[f32], input: &ActorInput) -> candle_core::Result<Tensor> {
        match (self, input) {
            (ActorNet::Ncap(a), ActorInput::Ncap(x)) => a.forward_constant(params, x),
            (ActorNet::Mlp { layout, .. }, ActorInput::Mlp(x)) => {
                layout.forward(&layout.tensors(params, false)?, x)
            }
            _ => candle_core::bail!("actor and batch disagree"),
        }
    }

    /// Actions `(B, N)` with trainable parameters.
    pub fn forward_trainable(
        &self,
        params: &[f32],
        input: &ActorInput,
    ) -> candle_core::Result<(Tensor, Trainable)> {
        match (self, input) {
            (ActorNet::Ncap(a), ActorInput::Ncap(x)) => {
                let (y, v) = a.forward_trainable(params, x)?;
                Ok((y, Trainable::Ncap(v)))
            }
            (ActorNet::Mlp { layout, .. }, ActorInput::Mlp(x)) => {
                let t = layout.tensors(params, true)?;
                Ok((layout.forward(&t, x)?, Trainable::Mlp(t)))
            }
            _ => candle_core::bail!("actor and batch disagree"),
        }
    }

    /// The rollout policy with these parameters: ncap-core for NCAP (its
    /// own step counter), the hand-written MLP with the time feature
    /// otherwise, and the frozen normaliser if the MLP reads its input
    /// normalised.
    pub fn policy(&self, params: &[f32], normaliser: &Normaliser) -> Result<AnyPolicy, TrainError> {
        Ok(match self {
            ActorNet::Ncap(a) => AnyPolicy::Ncap(a.policy(params)?),
            ActorNet::Mlp {
                layout,
                time,
                input,
            } => {
                let s = &layout.sizes;
                let mut p = MlpPolicy::new(
                    s[0],
                    &s[1..s.len() - 1],
                    s[s.len() - 1],
                    layout.activation,
                    0,
                )?
                .with_time_feature(Some(*time))
                .with_normaliser(match input {
                    MlpActorInput::Raw => None,
                    MlpActorInput::Normalised => Some(normaliser.clone()),
                })?;
                crate::policy::Parametric::set_params(&mut p, params)?;
                AnyPolicy::Mlp(p)
            }
        })
    }
}
