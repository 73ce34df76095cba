//! The circuit's shape trained densely: the sparsity ablation of the paper
//! (SWIMMER.md §6; Appendix B's MLP(12, 10, 10) at N = 5).
//!
//! The swim circuit is a sparse network (ncap-core's `embedding`): the
//! sensory features `q^d_j, q^v_j` of every joint and the oscillator's
//! `o^d, o^v` (2N + 2 = 12 values) feed 2N B-neurons, which feed 2N
//! muscles, and action `i` is `m^d_i − m^v_i`. NCAP wires each unit to two
//! or three others with shared weights. This policy keeps the units, the
//! activation `f(z) = clamp(z, 0, 1)`, the fixed sensory split and the fixed
//! output, but connects every layer densely with its own weight each:
//! (2N + 2)·2N + (2N)² = 220 weights at N = 5, no biases.
//!
//! With sign constraints, the signs follow the circuit's cell types: every
//! synapse onto a B-neuron is excitatory (NCAP's proprioceptive and
//! oscillator synapses are), and a B-neuron excites the muscles of its own
//! side and inhibits the other side's (NCAP's ipsilateral and
//! contralateral synapses, generalised to every pair). Without, weights are
//! used as they are. Initial magnitudes are uniform in `[0, 1/√fan_in)`
//! (PyTorch's `nn.Linear` bound) with the constrained sign, or a random
//! sign when unconstrained.

use ncap_core::observation::{joint_limit, proprioception};
use ncap_core::rng::SplitMix64;
use ncap_core::{Oscillator, SignConstraint};

use serde::{Deserialize, Serialize};

use super::family::{check_effective, FieldError, FileParts, PolicyFamily};
use super::{ObservationKind, Parametric, Policy, PolicyError};
use crate::joints::Joints;
use crate::swimmer::Task;

/// The dense circuit.
#[derive(Debug, Clone, PartialEq)]
pub struct DensePolicy {
    joints: usize,
    signs: SignConstraint,
    oscillator: Oscillator,
    /// Raw parameters: B-layer `[2N][2N + 2]` row-major, then muscle layer `[2N][2N]`.
    raw: Vec<f32>,
    /// Effective (constrained) parameters, same layout.
    effective: Vec<f32>,
}

/// Sensory feature `k` of `2N + 2`: `q^d_j` at `2j`, `q^v_j` at `2j + 1`, then `o^d`, `o^v`.
/// Unit `u` of `2N` in each hidden layer: `d` of module `i` at `2i`, `v` at `2i + 1`.
fn side(unit: usize) -> usize {
    unit % 2
}

impl DensePolicy {
    /// Parameters at `joints` joints.
    pub fn param_count_for(joints: usize) -> usize {
        let (f, u) = (2 * joints + 2, 2 * joints);
        u * f + u * u
    }

    /// A freshly initialised dense circuit (see the module docs).
    pub fn new(joints: usize, signs: SignConstraint, seed: u64) -> Result<Self, PolicyError> {
        crate::joints::Joints::new(joints).map_err(PolicyError::JointCount)?;
        let (f, u) = (2 * joints + 2, 2 * joints);
        let mut rng = SplitMix64::new(seed);
        let mut raw = Vec::with_capacity(Self::param_count_for(joints));
        for (fan_in, count) in [(f, u * f), (u, u * u)] {
            let bound = 1.0 / (fan_in as f32).sqrt();
            for _ in 0..count {
                let m = rng.next_unit_f32() * bound;
                raw.push(m);
            }
        }
        let mut p = DensePolicy {
            joints,
            signs,
            oscillator: Oscillator::SWIM,
            effective: vec![0.0; raw.len()],
            raw: Vec::new(),
        };
        // Give each magnitude its sign: the constrained one, or a random one.
        for (i, m) in raw.iter_mut().enumerate() {
            let s = match signs {
                SignConstraint::Constrained => p.sign_of(i),
                SignConstraint::Unconstrained => rng.next_sign(),
            };
            *m *= s;
        }
        p.set_params(&raw)?;
        Ok(p)
    }

    /// The constrained sign of parameter `i` (+1 excitatory, −1 inhibitory).
    fn sign_of(&self, i: usize) -> f32 {
        let (f, u) = (2 * self.joints + 2, 2 * self.joints);
        if i < u * f {
            1.0
        } else {
            let j = i - u * f;
            let (to, from) = (j / u, j % u);
            if side(to) == side(from) {
                1.0
            } else {
                -1.0
            }
        }
    }

    /// Joints it drives.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Its sign constraint.
    pub fn signs(&self) -> SignConstraint {
        self.signs
    }

    /// Effective weights, in the flat order.
    pub fn effective(&self) -> &[f32] {
        &self.effective
    }
}

impl Policy for DensePolicy {
    fn joints(&self) -> usize {
        self.joints
    }

    fn observation_kind(&self) -> ObservationKind {
        ObservationKind::JointAngles
    }

    fn reset(&mut self) {
        self.oscillator.reset();
    }

    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        let n = self.joints;
        if observation.len() != n || actions.len() != n {
            return Err(PolicyError::Length {
                what: "observations and actions",
                expected: n,
                found: observation.len().min(actions.len()),
            });
        }
        let (f, u) = (2 * n + 2, 2 * n);
        let limit = joint_limit(n);
        let mut features = vec![0.0f32; f];
        for (j, &q) in observation.iter().enumerate() {
            let (qd, qv) = proprioception(q as f32, limit);
            features[2 * j] = qd;
            features[2 * j + 1] = qv;
        }
        let (od, ov) = self.oscillator.output();
        features[2 * n] = od;
        features[2 * n + 1] = ov;
        let clamp = ncap_core::synapse::activation;
        let (wb, wm) = self.effective.split_at(u * f);
        let b: Vec<f32> = wb
            .chunks_exact(f)
            .map(|row| clamp(row.iter().zip(&features).fold(0.0, |a, (w, x)| a + w * x)))
            .collect();
        let m: Vec<f32> = wm
            .chunks_exact(u)
            .map(|row| clamp(row.iter().zip(&b).fold(0.0, |a, (w, x)| a + w * x)))
            .collect();
        for (i, a) in actions.iter_mut().enumerate() {
            *a = f64::from(m[2 * i] - m[2 * i + 1]);
        }
        self.oscillator.advance();
        Ok(())
    }
}

impl Parametric for DensePolicy {
    fn params(&self) -> Vec<f32> {
        self.raw.clone()
    }

    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError> {
        let need = Self::param_count_for(self.joints);
        if params.len() != need {
            return Err(PolicyError::ParamCount {
                policy: format!("a dense circuit at {} joints", self.joints),
                expected: need,
                found: params.len(),
            });
        }
        if let Some(i) = params.iter().position(|p| !p.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "parameter",
                index: i,
            });
        }
        self.effective = params
            .iter()
            .enumerate()
            .map(|(i, &w)| match self.signs {
                SignConstraint::Unconstrained => w,
                SignConstraint::Constrained => {
                    if self.sign_of(i) > 0.0 {
                        ncap_core::Sign::Excitatory.constrain(w)
                    } else {
                        ncap_core::Sign::Inhibitory.constrain(w)
                    }
                }
            })
            .collect();
        self.raw = params.to_vec();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_signs_and_bounds() {
        assert_eq!(DensePolicy::param_count_for(5), 220);
        let p = DensePolicy::new(5, SignConstraint::Constrained, 3).unwrap();
        let e = p.effective();
        // Onto B-neurons: excitatory; muscle layer: + same side, − other side.
        assert!(e[..120].iter().all(|&w| w >= 0.0));
        let wm = &e[120..];
        for to in 0..10 {
            for from in 0..10 {
                let w = wm[to * 10 + from];
                if to % 2 == from % 2 {
                    assert!(w >= 0.0);
                } else {
                    assert!(w <= 0.0);
                }
            }
        }
        // Every action lies in [−1, 1] whatever the angles.
        let mut p = p;
        let mut a = [0.0; 5];
        for q in [0.0, 0.3, -2.0, 1e9, f64::NAN] {
            p.act(&[q; 5], &mut a).unwrap();
            assert!(a.iter().all(|x| x.is_finite() && x.abs() <= 1.0));
        }
        // A wrong-signed raw weight acts as 0 when constrained.
        let mut raw = p.params();
        raw[0] = -3.0;
        p.set_params(&raw).unwrap();
        assert_eq!(p.effective()[0], 0.0);
        assert!(p.set_params(&raw[..10]).is_err());
        // Unconstrained: both signs appear among the initial weights.
        let u = DensePolicy::new(5, SignConstraint::Unconstrained, 3).unwrap();
        assert!(
            u.effective().iter().any(|&w| w < 0.0) && u.effective()[..120].iter().any(|&w| w < 0.0)
        );
    }
}

/// The dense circuit in a weights file: its sign constraint; `params` hold
/// its two layers as [`DensePolicy`] orders them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DenseSpec {
    /// `"constrained"` or `"unconstrained"`.
    pub signs: SignConstraint,
}

impl PolicyFamily for DensePolicy {
    type Spec = DenseSpec;

    fn spec(&self) -> DenseSpec {
        DenseSpec { signs: self.signs }
    }

    fn effective(&self) -> Vec<f32> {
        self.effective.clone()
    }

    fn from_file(file: FileParts<'_, DenseSpec>) -> Result<Self, FieldError> {
        if file.scenario.task() != Task::Swim {
            return Err(FieldError::new(
                "task",
                "the dense circuit swims forward only",
            ));
        }
        let mut p = DensePolicy::new(file.scenario.joints(), file.spec.signs, 0)
            .map_err(|e| FieldError::new("joints", e.to_string()))?;
        p.set_params(file.params)
            .map_err(|e| FieldError::new("params", e.to_string()))?;
        check_effective(&p.effective, file.effective)?;
        Ok(p)
    }

    fn label(&self) -> String {
        format!("dense circuit {} ({} params)", self.signs, self.raw.len())
    }

    /// Its layers are sized for the body.
    fn adapt(&self, joints: Joints) -> Result<Self, PolicyError> {
        let joints = joints.get();
        if self.joints == joints {
            Ok(self.clone())
        } else {
            Err(PolicyError::Joints {
                policy: "a dense circuit",
                trained: self.joints,
                asked: joints,
                why: "its layers are sized for the body",
            })
        }
    }
}
