//! PPO's stochastic actor: a diagonal Gaussian around the actor network's
//! action (SWIMMER.md §5, §7).
//!
//! * NCAP: fixed σ (0.1) around the circuit's action — the reference's
//!   `Normal(ncap(x), action_noise)`.
//! * MLP: Tonic's `DetachedScaleGaussianPolicyHead` — the mean is the
//!   network's tanh output, σ = clamp(exp(log_scale), 1e-4, 1) with one
//!   learned `log_scale` per joint (initially log 0.6), independent of the
//!   observation. The `log_scale`s are the last `N` actor parameters.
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

/// How σ is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// A constant σ for every joint.
    Fixed(f32),
    /// Learned `log_scale`s, the last `joints` parameters.
    Learned,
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
                Scale::Learned => self.joints,
            }
    }

    /// Initial parameters: the network's, then `log(scale_init)` per joint.
    pub fn initial_params(&self, net: Vec<f32>, scale_init: f64) -> Vec<f32> {
        let mut p = net;
        if self.scale == Scale::Learned {
            p.extend(std::iter::repeat_n((scale_init as f32).ln(), self.joints));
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
            Scale::Learned => params[self.net.param_count()..]
                .iter()
                .map(|l| l.exp().clamp(SCALE_MIN, SCALE_MAX))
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
            Scale::Learned => {
                let raw = &params[self.net.param_count()..];
                if trainable {
                    let v = Var::from_slice(raw, (1, n), &DEVICE)?;
                    (clamp(&v.as_tensor().exp()?, SCALE_MIN, SCALE_MAX)?, Some(v))
                } else {
                    let t = Tensor::from_slice(raw, (1, n), &DEVICE)?;
                    (clamp(&t.exp()?, SCALE_MIN, SCALE_MAX)?, None)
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
    use crate::policy::{Activation, TimeFeature};
    use crate::train::config::PolicyConfig;
    use crate::train::rl::nn::{matrix, single_threaded};

    /// The log-density against a direct f64 evaluation of the formula, and
    /// the gradient of the learned log-scale against finite differences.
    #[test]
    fn log_prob_and_scale_gradient() {
        single_threaded();
        let (net, p0) = ActorNet::new(
            &PolicyConfig::mlp(&[4], Activation::Tanh),
            2,
            crate::swimmer::Task::Swim,
            TimeFeature::SWIM,
            1,
        )
        .unwrap();
        let g = GaussianActor {
            net,
            scale: Scale::Learned,
            joints: 2,
        };
        let mut params = g.initial_params(p0, 0.6);
        let n = params.len();
        params[n - 1] = (0.3f32).ln();
        let dim = 2 + 9 + 1;
        let obs: Vec<f32> = (0..3 * dim).map(|i| (i as f32 * 0.37).sin()).collect();
        let input = g.net.prepare(&obs, &obs, dim).unwrap();
        let acts = [0.1f32, -0.2, 0.5, 0.0, -0.9, 0.3];
        let at = matrix(&acts, 3, 2).unwrap();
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
        let sig = [0.6f64, 0.3];
        for b in 0..3 {
            let want: f64 = (0..2)
                .map(|j| {
                    let d = f64::from(acts[2 * b + j]) - f64::from(mean[2 * b + j]);
                    -d * d / (2.0 * sig[j] * sig[j]) - sig[j].ln() - LOG_SQRT_2PI
                })
                .sum();
            assert!(
                (want - f64::from(got[b])).abs() < 1e-5,
                "{want} vs {}",
                got[b]
            );
        }
        let total = lp.log_prob.sum_all().unwrap();
        let grads = total.backward().unwrap();
        let grad = g.flat_grad(&lp, &grads).unwrap();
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
                "param {i}: {fd} vs {}",
                grad[i]
            );
        }
    }
}
