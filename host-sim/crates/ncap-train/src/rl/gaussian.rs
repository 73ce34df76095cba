//! PPO's stochastic actor: a diagonal Gaussian around the actor network's
//! action (SWIMMER.md §5, §7).
//!
//! * NCAP: fixed σ (0.1) around the circuit's action — the reference's
//!   `Normal(ncap(x), action_noise)`.
//! * MLP: Tonic's `DetachedScaleGaussianPolicyHead` — the mean is the
//!   network's tanh output, σ = clamp(softplus(log_scale) + 1e-8, 1e-4, 1)
//!   with one learned `log_scale` per joint, independent of the
//!   observation, initialised to 0 (so σ₀ = ln 2 ≈ 0.693). The gradient
//!   flows through the softplus and through the clamp, bounds included, as
//!   PyTorch's does. The `log_scale`s are the last `N` actor parameters.
//!   [`ScaleHead::Exp`] keeps the head this project used before (σ =
//!   clamp(exp(log_scale), 1e-4, 1), σ₀ = 0.6), which trained the PPO MLP
//!   results committed before the correction, so they can be re-run.
//!
//! Sampled actions are not clipped here (the actuators clamp them), and
//! their log-probabilities are those of the unclipped sample, as in Tonic.

use candle_core::{Tensor, Var};

use super::actor::{ActorInput, ActorNet, Trainable};
use super::nn::{clamp, DEVICE};

/// `ln √(2π)`.
const LOG_SQRT_2PI: f64 = 0.918_938_533_204_672_7;
/// Tonic's bounds on a learned scale.
pub const SCALE_MIN: f32 = 1e-4;
/// Tonic's bounds on a learned scale.
pub const SCALE_MAX: f32 = 1.0;

/// Tonic's `DetachedScaleGaussianPolicyHead` adds this to the softplus, so
/// σ never reaches 0 before the clamp.
pub const SOFTPLUS_EPSILON: f32 = 1e-8;

/// How a learned `log_scale` becomes σ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ScaleHead {
    /// σ = clamp(softplus(log_scale) + 1e-8, 1e-4, 1): the reference's.
    #[default]
    Softplus,
    /// σ = clamp(exp(log_scale), 1e-4, 1): this project's head before the
    /// correction, kept to re-run the results it trained.
    Exp,
}

ncap_core::named!(ScaleHead, "scale head", {
    Softplus => "softplus",
    Exp => "exp",
});
ncap_core::named_serde!(ScaleHead);

impl ScaleHead {
    /// σ of one raw `log_scale`, in f32 as the forward pass computes it.
    pub fn sigma(self, log_scale: f32) -> f32 {
        match self {
            ScaleHead::Softplus => {
                ((log_scale.exp() + 1.0).ln() + SOFTPLUS_EPSILON).clamp(SCALE_MIN, SCALE_MAX)
            }
            ScaleHead::Exp => log_scale.exp().clamp(SCALE_MIN, SCALE_MAX),
        }
    }

    /// σ of a tensor of raw `log_scale`s, differentiable (the same f32
    /// operations as [`ScaleHead::sigma`]).
    fn sigma_tensor(self, log_scale: &Tensor) -> candle_core::Result<Tensor> {
        let unclamped = match self {
            ScaleHead::Softplus => log_scale
                .exp()?
                .affine(1.0, 1.0)?
                .log()?
                .affine(1.0, f64::from(SOFTPLUS_EPSILON))?,
            ScaleHead::Exp => log_scale.exp()?,
        };
        clamp(&unclamped, SCALE_MIN, SCALE_MAX)
    }
}

/// How σ is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// A constant σ for every joint.
    Fixed(f32),
    /// Learned `log_scale`s, the last `joints` parameters, mapped to σ by
    /// the head.
    Learned(ScaleHead),
}

/// The Gaussian actor.
#[derive(Debug, Clone)]
pub struct GaussianActor {
    /// The network giving the mean.
    pub net: ActorNet,
    /// σ.
    pub scale: Scale,
    /// Joints (action dimensions).
    pub joints: usize,
}

/// Log-probabilities and the pieces PPO logs, from one forward pass.
#[derive(Debug)]
pub struct LogProbs {
    /// `(B,)` summed over joints.
    pub log_prob: Tensor,
    /// Trainable network parameters (if built trainable).
    pub net: Option<Trainable>,
    /// The trainable `log_scale`s (MLP, if built trainable).
    pub log_scale: Option<Var>,
    /// σ per joint as used.
    pub sigma: Vec<f32>,
}

impl GaussianActor {
    /// Number of parameters (network, then `log_scale`s if learned).
    pub fn param_count(&self) -> usize {
        self.net.param_count()
            + match self.scale {
                Scale::Fixed(_) => 0,
                Scale::Learned(_) => self.joints,
            }
    }

    /// Initial parameters: the network's, then `log_scale_init` per joint.
    pub fn initial_params(&self, net: Vec<f32>, log_scale_init: f32) -> Vec<f32> {
        let mut p = net;
        if let Scale::Learned(_) = self.scale {
            p.extend(std::iter::repeat_n(log_scale_init, self.joints));
        }
        p
    }

    /// The network's share of `params`.
    pub fn net_params<'a>(&self, params: &'a [f32]) -> &'a [f32] {
        &params[..self.net.param_count()]
    }

    /// σ per joint, as the forward pass computes it (f32).
    pub fn sigma(&self, params: &[f32]) -> Vec<f32> {
        match self.scale {
            Scale::Fixed(s) => vec![s; self.joints],
            Scale::Learned(head) => params[self.net.param_count()..]
                .iter()
                .map(|&l| head.sigma(l))
                .collect(),
        }
    }

    /// Log-probabilities of `actions` `(B, N)` under the Gaussian at
    /// `params` for the prepared batch.
    pub fn log_probs(
        &self,
        params: &[f32],
        input: &ActorInput,
        actions: &Tensor,
        trainable: bool,
    ) -> candle_core::Result<LogProbs> {
        let net_params = self.net_params(params);
        let (mean, net) = if trainable {
            let (m, t) = self.net.forward_trainable(net_params, input)?;
            (m, Some(t))
        } else {
            (self.net.forward(net_params, input)?, None)
        };
        let n = self.joints;
        let (scale, log_scale_var) = match self.scale {
            Scale::Fixed(s) => (Tensor::full(s, (1, n), &DEVICE)?, None),
            Scale::Learned(head) => {
                let raw = &params[self.net.param_count()..];
                if trainable {
                    let v = Var::from_slice(raw, (1, n), &DEVICE)?;
                    (head.sigma_tensor(v.as_tensor())?, Some(v))
                } else {
                    let t = Tensor::from_slice(raw, (1, n), &DEVICE)?;
                    (head.sigma_tensor(&t)?, None)
                }
            }
        };
        // log N(a; μ, σ) = −(a − μ)²/(2σ²) − ln σ − ln √(2π), as torch's Normal.
        let var = scale.sqr()?;
        let each = actions
            .sub(&mean)?
            .sqr()?
            .broadcast_div(&(var * 2.0)?)?
            .neg()?
            .broadcast_sub(&scale.log()?)?
            .affine(1.0, -LOG_SQRT_2PI)?;
        Ok(LogProbs {
            log_prob: each.sum(1)?,
            net,
            log_scale: log_scale_var,
            sigma: self.sigma(params),
        })
    }

    /// The flat gradient of all parameters from a backward pass.
    pub fn flat_grad(
        &self,
        lp: &LogProbs,
        grads: &candle_core::backprop::GradStore,
    ) -> candle_core::Result<Vec<f32>> {
        let mut g = match &lp.net {
            Some(t) => t.flat_grad(grads)?,
            None => vec![0.0; self.net.param_count()],
        };
        if let Some(v) = &lp.log_scale {
            match grads.get(v.as_tensor()) {
                Some(gs) => g.extend(gs.flatten_all()?.to_vec1::<f32>()?),
                None => g.extend(std::iter::repeat_n(0.0, self.joints)),
            }
        }
        Ok(g)
    }

    /// Mean entropy per action dimension: `½ + ½ ln 2π + ln σ`.
    pub fn entropy(&self, params: &[f32]) -> f64 {
        let s = self.sigma(params);
        s.iter()
            .map(|&x| 0.5 + LOG_SQRT_2PI + f64::from(x).ln())
            .sum::<f64>()
            / s.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PolicyConfig;
    use crate::policy::{Activation, TimeFeature};
    use crate::rl::nn::matrix;

    /// A one-hidden-layer MLP actor on 2 joints with a learned scale.
    fn actor(head: ScaleHead) -> (GaussianActor, Vec<f32>) {
        crate::process::check().unwrap();
        let (net, p0) = PolicyConfig::mlp(&[4], Activation::Tanh)
            .actor(
                crate::swimmer::Scenario::swim(2).unwrap(),
                TimeFeature::SWIM,
                super::super::actor::MlpActorInput::Raw,
                1,
            )
            .unwrap();
        let g = GaussianActor {
            net,
            scale: Scale::Learned(head),
            joints: 2,
        };
        (g, p0)
    }

    /// Three observations and actions for the checks below.
    fn batch(g: &GaussianActor) -> (super::super::actor::ActorInput, Tensor, [f32; 6]) {
        let dim = 2 + 9 + 1;
        let obs: Vec<f32> = (0..3 * dim).map(|i| (i as f32 * 0.37).sin()).collect();
        let input = g.net.prepare(&obs, &obs, dim).unwrap();
        let acts = [0.1f32, -0.2, 0.5, 0.0, -0.9, 0.3];
        let at = matrix(&acts, 3, 2).unwrap();
        (input, at, acts)
    }

    /// Tonic's head at its initial `log_scale` of 0: σ = softplus(0) + 1e-8
    /// = ln 2 (the 1e-8 is below half an f32 ulp there, as in torch's f32),
    /// and not the exp head's 1 or the earlier 0.6.
    #[test]
    fn softplus_head_starts_at_ln_2() {
        let (g, p0) = actor(ScaleHead::Softplus);
        let params = g.initial_params(p0, 0.0);
        let sigma = g.sigma(&params);
        assert_eq!(sigma, vec![std::f32::consts::LN_2; 2]);
        // The forward pass's σ is the same number.
        let (input, at, _) = batch(&g);
        assert_eq!(
            g.log_probs(&params, &input, &at, false).unwrap().sigma,
            sigma
        );
    }

    /// Both clamp bounds: σ is held at 1e-4 and 1, and the gradient of the
    /// log-probability through the head is 0 beyond them, nonzero inside
    /// (softplus' slope is the logistic function, never 0).
    #[test]
    fn softplus_head_clamps_at_both_bounds() {
        let head = ScaleHead::Softplus;
        assert_eq!(head.sigma(5.0), SCALE_MAX);
        assert_eq!(head.sigma(-30.0), SCALE_MIN);
        // softplus(x) = 1 at x = ln(e − 1) ≈ 0.5413: just inside and outside.
        assert!(head.sigma(0.54) < 1.0);
        assert_eq!(head.sigma(0.55), 1.0);
        let (g, p0) = actor(head);
        let (input, at, _) = batch(&g);
        let n = g.param_count();
        for (raw, inside) in [(5.0f32, false), (-30.0, false), (0.0, true), (-3.0, true)] {
            let mut params = g.initial_params(p0.clone(), raw);
            params[n - 1] = 0.2;
            let lp = g.log_probs(&params, &input, &at, true).unwrap();
            let grads = lp.log_prob.sum_all().unwrap().backward().unwrap();
            let grad = g.flat_grad(&lp, &grads).unwrap();
            assert_eq!(
                grad[n - 2] != 0.0,
                inside,
                "log_scale {raw}: gradient {}",
                grad[n - 2]
            );
            // The other joint sits inside the bounds either way.
            assert!(grad[n - 1] != 0.0);
        }
    }

    /// The gradient at the clamp's bound itself passes (PyTorch 1.7's
    /// convention, bounds included): exactly at σ = 1 the log-scale still
    /// learns.
    #[test]
    fn gradient_passes_at_the_bound_itself() {
        // The largest f32 log_scale whose σ is not above 1 makes σ exactly 1
        // only if one exists; search the f32 values near ln(e − 1).
        let head = ScaleHead::Softplus;
        let mut x = 0.5413f32;
        let mut at_bound = None;
        for _ in 0..2000 {
            let unclamped = (x.exp() + 1.0).ln() + SOFTPLUS_EPSILON;
            if unclamped == SCALE_MAX {
                at_bound = Some(x);
                break;
            }
            x = f32::from_bits(x.to_bits() + 1);
        }
        let Some(x) = at_bound else {
            panic!("no f32 log_scale puts softplus + 1e-8 exactly on 1");
        };
        assert_eq!(head.sigma(x), 1.0);
        let (g, p0) = actor(head);
        let (input, at, _) = batch(&g);
        let params = g.initial_params(p0, x);
        let lp = g.log_probs(&params, &input, &at, true).unwrap();
        let grads = lp.log_prob.sum_all().unwrap().backward().unwrap();
        let grad = g.flat_grad(&lp, &grads).unwrap();
        let n = g.param_count();
        assert!(grad[n - 1] != 0.0 && grad[n - 2] != 0.0, "{grad:?}");
    }

    /// The log-density against a direct f64 evaluation of the formula, and
    /// the gradient of the learned log-scale against finite differences and
    /// against the chain rule written out by hand, for both heads.
    #[test]
    fn log_prob_and_scale_gradient() {
        for head in [ScaleHead::Softplus, ScaleHead::Exp] {
            let (g, p0) = actor(head);
            let mut params = g.initial_params(p0, (0.6f32).ln());
            let n = params.len();
            params[n - 1] = (0.3f32).ln();
            let (input, at, acts) = batch(&g);
            let lp = g.log_probs(&params, &input, &at, true).unwrap();
            let got = lp.log_prob.to_vec1::<f32>().unwrap();
            let mean = g
                .net
                .forward(g.net_params(&params), &input)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            // σ by hand, in f64, from the raw log-scales.
            let raw = [f64::from(params[n - 2]), f64::from(params[n - 1])];
            let sig = raw.map(|r| match head {
                ScaleHead::Softplus => r.exp().ln_1p() + 1e-8,
                ScaleHead::Exp => r.exp(),
            });
            let dsig = raw.map(|r| match head {
                ScaleHead::Softplus => 1.0 / (1.0 + (-r).exp()),
                ScaleHead::Exp => r.exp(),
            });
            let mut want_grad = [0.0f64; 2];
            for b in 0..3 {
                let want: f64 = (0..2)
                    .map(|j| {
                        let d = f64::from(acts[2 * b + j]) - f64::from(mean[2 * b + j]);
                        // d/dσ of −d²/(2σ²) − ln σ is d²/σ³ − 1/σ.
                        want_grad[j] += (d * d / sig[j].powi(3) - 1.0 / sig[j]) * dsig[j];
                        -d * d / (2.0 * sig[j] * sig[j]) - sig[j].ln() - LOG_SQRT_2PI
                    })
                    .sum();
                assert!(
                    (want - f64::from(got[b])).abs() < 1e-5,
                    "{head:?}: {want} vs {}",
                    got[b]
                );
            }
            let total = lp.log_prob.sum_all().unwrap();
            let grads = total.backward().unwrap();
            let grad = g.flat_grad(&lp, &grads).unwrap();
            for j in 0..2 {
                let got = f64::from(grad[n - 2 + j]);
                assert!(
                    (got - want_grad[j]).abs() < 1e-4 * (1.0 + want_grad[j].abs()),
                    "{head:?} joint {j}: {got} vs {}",
                    want_grad[j]
                );
            }
            let f = |p: &[f32]| -> f64 {
                let l = g.log_probs(p, &input, &at, false).unwrap();
                f64::from(l.log_prob.sum_all().unwrap().to_scalar::<f32>().unwrap())
            };
            for i in [n - 2, n - 1, 0, 5] {
                let (mut a, mut b) = (params.clone(), params.clone());
                a[i] += 1e-3;
                b[i] -= 1e-3;
                let fd = (f(&a) - f(&b)) / 2e-3;
                assert!(
                    (fd - f64::from(grad[i])).abs() < 2e-2 * (1.0 + fd.abs()),
                    "{head:?} param {i}: {fd} vs {}",
                    grad[i]
                );
            }
        }
    }
}
