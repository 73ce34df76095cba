//! The NCAP circuit as a differentiable function of its raw weights, for a
//! batch of observations, on the autodiff library.
//!
//! It computes exactly what ncap-core's `Controller::step` computes — the
//! same f32 operations on the same values, vectorised over modules — so its
//! actions equal the controller's **bit for bit** (tested), and the policy a
//! trainer rolls out (ncap-core itself) is the policy it differentiates.
//!
//! Gradients follow the reference's PyTorch 1.7 implementation:
//! * sign constraints `c⁺(w) = max(w, 0)` and `c⁻(w) = min(w, 0)` are
//!   `w.clamp(min=0)` / `w.clamp(max=0)`: the gradient passes where
//!   `w ≥ 0` (resp. `w ≤ 0`), **zero included**;
//! * the activation `f(z) = clamp(z, 0, 1)` passes the gradient on
//!   `0 ≤ z ≤ 1`, **both bounds included** ([`super::nn::clamp`]). At the
//!   initial weights many pre-activations sit exactly on 0 or 1, so this
//!   convention decides, e.g., whether the oscillator weight learns at all.
//!
//! Inputs that carry no gradient — the proprioceptive signals `q^d`, `q^v`
//! and the oscillator outputs — are computed on the host with ncap-core's
//! own functions. The oscillator's step comes from the observation's time
//! feature, as in the reference actor ([`TimeFeature::recovered_step`]); it
//! equals the step counter ncap-core uses in rollouts.
//!
//! A navigating NCAP (turn and speed inputs on, behind its steering law)
//! reads `to_target` after the joint angles; what the law reads of it (the
//! bearing and the distance along the body, [`Steering::signals`]) is
//! gradient-free too, and the commands `r = f(g·β)`, `l = f(−g·β)`,
//! `s = f(b + g_s·|ahead|)` are computed here from the law's three trainable
//! parameters, which follow the circuit's in the flat vector — so the
//! gradient reaches the law as well as the circuit.

use candle_core::{Tensor, Var};
use ncap_core::{observation, Oscillator, Sign, SignConstraint, Steering, Synapse};

use super::nn::{clamp, DEVICE};
use crate::policy::{NcapPolicy, Parametric, PolicyError, TimeFeature};

/// Where each synapse of each module reads its weight in the flat raw
/// parameter vector; `None` means no synapse (module 0 has no
/// proprioception, modules > 0 no oscillator).
#[derive(Debug, Clone)]
struct Wiring {
    prop: [Vec<Option<u32>>; 2],
    osc: [Vec<Option<u32>>; 2],
    ipsi: [Vec<Option<u32>>; 2],
    contra: [Vec<Option<u32>>; 2],
    /// The turn inputs onto the head B-neurons (module 0 only).
    turn: [Vec<Option<u32>>; 2],
    /// The speed input (`1 − s`) onto every B-neuron.
    speed: [Vec<Option<u32>>; 2],
}

/// The differentiable NCAP actor for one architecture and module count.
#[derive(Debug, Clone)]
pub struct NcapActor {
    template: NcapPolicy,
    joints: usize,
    signs: Vec<Sign>,
    constrained: bool,
    wiring: Wiring,
    time: TimeFeature,
    /// Navigating: the steering law's parameters follow the circuit's.
    steers: bool,
}

/// The inputs of a batch that carry no gradient, each `(B, N)` row-major.
#[derive(Debug, Clone)]
pub struct NcapInputs {
    batch: usize,
    /// `q^d` of the joint each module senses (module i senses joint i − 1; 0 for module 0).
    prop_d: Vec<f32>,
    /// `q^v`, likewise.
    prop_v: Vec<f32>,
    /// `o^d` in module 0's column, 0 elsewhere.
    osc_d: Vec<f32>,
    /// `o^v` in module 0's column, 0 elsewhere.
    osc_v: Vec<f32>,
    /// Navigating, `(B, 1)` each: the target's bearing and distance along
    /// the body, and 1 where the target was seen (0 where it was NaN: no
    /// turn, speed 0).
    bearing: Vec<f32>,
    along: Vec<f32>,
    seen: Vec<f32>,
}

impl NcapActor {
    /// The actor for `policy`'s architecture, module count and oscillator,
    /// reading observations whose last component is `time`.
    pub fn new(policy: &NcapPolicy, time: TimeFeature) -> Result<Self, PolicyError> {
        let c = policy.controller();
        let w = c.weights();
        let arch = w.architecture();
        let steers = policy.steering().is_some();
        if (arch.turn || arch.speed) && !steers {
            return Err(PolicyError::Unsupported(
                "the differentiable NCAP actor drives the turn and speed inputs from its steering law only",
            ));
        }
        let n = w.modules();
        let empty = || [vec![None; n], vec![None; n]];
        let mut wiring = Wiring {
            prop: empty(),
            osc: empty(),
            ipsi: empty(),
            contra: empty(),
            turn: empty(),
            speed: empty(),
        };
        let mut signs = Vec::with_capacity(w.param_count());
        for i in 0..w.param_count() {
            let info = w.param_info(i)?;
            signs.push(info.synapse.sign());
            let table = match info.synapse {
                Synapse::Prop => &mut wiring.prop,
                Synapse::Osc => &mut wiring.osc,
                Synapse::Ipsi => &mut wiring.ipsi,
                Synapse::Contra => &mut wiring.contra,
                Synapse::Turn => &mut wiring.turn,
                Synapse::Speed => &mut wiring.speed,
            };
            let modules: Vec<usize> = match (info.synapse, info.module) {
                (_, Some(m)) => vec![m],
                (Synapse::Osc | Synapse::Turn, None) => vec![0],
                (Synapse::Prop, None) => (1..n).collect(),
                (_, None) => (0..n).collect(),
            };
            let sides: Vec<usize> = match info.side {
                Some(ncap_core::Side::Dorsal) => vec![0],
                Some(ncap_core::Side::Ventral) => vec![1],
                None => vec![0, 1],
            };
            for &m in &modules {
                for &s in &sides {
                    table[s][m] = Some(i as u32);
                }
            }
        }
        Ok(NcapActor {
            template: policy.clone(),
            joints: n,
            signs,
            constrained: arch.signs == SignConstraint::Constrained,
            wiring,
            time,
            steers,
        })
    }

    /// Number of raw parameters: the circuit's, then (navigating) the
    /// steering law's three.
    pub fn param_count(&self) -> usize {
        self.signs.len() + if self.steers { Steering::PARAMS } else { 0 }
    }

    /// The rollout policy (ncap-core) with these raw parameters.
    pub fn policy(&self, raw: &[f32]) -> Result<NcapPolicy, PolicyError> {
        let mut p = self.template.clone();
        p.set_params(raw)?;
        Ok(p)
    }

    /// The gradient-free inputs of a row-major batch of observations
    /// (`dim` values each: joint angles first, then (navigating)
    /// `to_target`, the time feature last).
    pub fn inputs(&self, observations: &[f32], dim: usize) -> NcapInputs {
        let n = self.joints;
        let batch = observations.len() / dim;
        let limit = self.template.controller().joint_limit();
        let mut osc: Oscillator = *self.template.controller().oscillator();
        let mut inputs = NcapInputs {
            batch,
            prop_d: vec![0.0; batch * n],
            prop_v: vec![0.0; batch * n],
            osc_d: vec![0.0; batch * n],
            osc_v: vec![0.0; batch * n],
            bearing: Vec::new(),
            along: Vec::new(),
            seen: Vec::new(),
        };
        for (b, row) in observations.chunks_exact(dim).enumerate() {
            for m in 1..n {
                let (qd, qv) = observation::proprioception(row[m - 1], limit);
                inputs.prop_d[b * n + m] = qd;
                inputs.prop_v[b * n + m] = qv;
            }
            let step = self.time.recovered_step(row[dim - 1]);
            osc.seek(if step > 0.0 { step as u64 } else { 0 });
            let (od, ov) = osc.output();
            inputs.osc_d[b * n] = od;
            inputs.osc_v[b * n] = ov;
            if self.steers {
                let signals = row
                    .get(n..n + 2)
                    .and_then(|t| Steering::signals([t[0], t[1]]));
                let (bearing, along) = signals.unwrap_or((0.0, 0.0));
                inputs.bearing.push(bearing);
                inputs.along.push(along);
                inputs.seen.push(if signals.is_some() { 1.0 } else { 0.0 });
            }
        }
        inputs
    }

    /// The effective weights `c(w)` of the raw parameters `raw` (a `(P,)`
    /// tensor), with PyTorch's clamp gradient; then a zero appended, where
    /// absent synapses point.
    fn effective(&self, raw: &Tensor) -> candle_core::Result<Tensor> {
        let raw = &raw.narrow(0, 0, self.signs.len())?;
        let eff = if self.constrained {
            // Mask of where the constraint passes its input (and gradient):
            // excitatory w ≥ 0, inhibitory w ≤ 0. Elsewhere the value is 0.
            let values = raw.to_vec1::<f32>()?;
            let pass: Vec<u8> = values
                .iter()
                .zip(&self.signs)
                .map(|(&w, s)| match s {
                    Sign::Excitatory => u8::from(w >= 0.0),
                    Sign::Inhibitory => u8::from(w <= 0.0),
                })
                .collect();
            let mask = Tensor::from_slice(&pass, values.len(), &DEVICE)?;
            mask.where_cond(raw, &raw.zeros_like()?)?
        } else {
            raw.clone()
        };
        Tensor::cat(&[&eff, &Tensor::zeros(1, eff.dtype(), &DEVICE)?], 0)
    }

    /// A `(1, N)` row of effective weights following `slots`.
    fn row(&self, eff: &Tensor, slots: &[Option<u32>]) -> candle_core::Result<Tensor> {
        let zero = self.signs.len() as u32;
        let idx: Vec<u32> = slots.iter().map(|s| s.unwrap_or(zero)).collect();
        let idx = Tensor::from_slice(&idx, idx.len(), &DEVICE)?;
        eff.index_select(&idx, 0)?.reshape((1, slots.len()))
    }

    /// Actions `(B, N)` for the batch, as a function of the raw weights `raw`.
    pub fn forward(&self, raw: &Tensor, x: &NcapInputs) -> candle_core::Result<Tensor> {
        let (b, n) = (x.batch, self.joints);
        let t = |v: &[f32]| Tensor::from_slice(v, (b, n), &DEVICE);
        let (prop_d, prop_v, osc_d, osc_v) =
            (t(&x.prop_d)?, t(&x.prop_v)?, t(&x.osc_d)?, t(&x.osc_v)?);
        let eff = self.effective(raw)?;
        let w = &self.wiring;
        let row = |slots: &[Option<u32>]| self.row(&eff, slots);
        // B-neurons: proprioception from the previous joint, the oscillator on
        // the head module; each term is exactly 0 where the synapse is absent,
        // so every module gets ncap-core's value.
        let mut drive_d = prop_d
            .broadcast_mul(&row(&w.prop[0])?)?
            .add(&osc_d.broadcast_mul(&row(&w.osc[0])?)?)?;
        let mut drive_v = prop_v
            .broadcast_mul(&row(&w.prop[1])?)?
            .add(&osc_v.broadcast_mul(&row(&w.osc[1])?)?)?;
        if self.steers {
            // The steering law's commands, then the turn terms (head only)
            // and the speed term, added in ncap-core's order.
            let (r, l, stop) = self.commands(raw, x)?;
            drive_d = drive_d.add(&r.broadcast_mul(&row(&w.turn[0])?)?)?;
            drive_v = drive_v.add(&l.broadcast_mul(&row(&w.turn[1])?)?)?;
            drive_d = drive_d.add(&stop.broadcast_mul(&row(&w.speed[0])?)?)?;
            drive_v = drive_v.add(&stop.broadcast_mul(&row(&w.speed[1])?)?)?;
        }
        let bd = clamp(&drive_d, 0.0, 1.0)?;
        let bv = clamp(&drive_v, 0.0, 1.0)?;
        // Muscles: ipsilateral excitation, contralateral inhibition.
        let md = clamp(
            &bd.broadcast_mul(&row(&w.ipsi[0])?)?
                .add(&bv.broadcast_mul(&row(&w.contra[0])?)?)?,
            0.0,
            1.0,
        )?;
        let mv = clamp(
            &bv.broadcast_mul(&row(&w.ipsi[1])?)?
                .add(&bd.broadcast_mul(&row(&w.contra[1])?)?)?,
            0.0,
            1.0,
        )?;
        md.sub(&mv)
    }

    /// The steering law's commands `(r, l, 1 − s)`, each `(B, 1)`, from the
    /// law's raw parameters (the last three of `raw`) and the batch's
    /// bearings: the same f32 operations as [`Steering::commands`].
    fn commands(
        &self,
        raw: &Tensor,
        x: &NcapInputs,
    ) -> candle_core::Result<(Tensor, Tensor, Tensor)> {
        let law = raw.narrow(0, self.signs.len(), Steering::PARAMS)?;
        let gain = |i: usize| law.narrow(0, i, 1)?.reshape((1, 1));
        let column = |v: &[f32]| Tensor::from_slice(v, (x.batch, 1), &DEVICE);
        let (bearing, along, seen) = (column(&x.bearing)?, column(&x.along)?, column(&x.seen)?);
        let turn = bearing.broadcast_mul(&gain(0)?)?;
        let r = clamp(&turn, 0.0, 1.0)?;
        let l = clamp(&turn.neg()?, 0.0, 1.0)?;
        let drive = along.broadcast_mul(&gain(2)?)?.broadcast_add(&gain(1)?)?;
        // A target lost to NaN stops the body: s = 0 there.
        let s = clamp(&drive, 0.0, 1.0)?.mul(&seen)?;
        let stop = s.neg()?.affine(1.0, 1.0)?;
        Ok((r, l, stop))
    }

    /// [`NcapActor::forward`] with trainable raw weights: the actions and
    /// the `Var` whose gradient is the flat raw-parameter gradient.
    pub fn forward_trainable(
        &self,
        raw: &[f32],
        x: &NcapInputs,
    ) -> candle_core::Result<(Tensor, Var)> {
        let var = Var::from_slice(raw, raw.len(), &DEVICE)?;
        let y = self.forward(var.as_tensor(), x)?;
        Ok((y, var))
    }

    /// [`NcapActor::forward`] with constant raw weights.
    pub fn forward_constant(&self, raw: &[f32], x: &NcapInputs) -> candle_core::Result<Tensor> {
        self.forward(&Tensor::from_slice(raw, raw.len(), &DEVICE)?, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Policy, PolicyFamily};
    use ncap_core::{Architecture, Init, Sharing, Weights};

    fn policy(sharing: Sharing, signs: SignConstraint, joints: usize, seed: u64) -> NcapPolicy {
        let arch = Architecture {
            sharing,
            signs,
            turn: false,
            speed: false,
        };
        let init = if seed == 0 {
            Init::Constant
        } else {
            Init::Uniform
        };
        NcapPolicy::new(
            Weights::new(arch, joints, init, seed).unwrap(),
            Oscillator::SWIM,
        )
    }

    /// Observations as the RL loop builds them: angles, 3(N+1) velocities,
    /// the time feature of step `t`.
    fn observation(joints: usize, t: usize, seed: u64) -> Vec<f32> {
        let mut rng = ncap_core::rng::SplitMix64::new(seed.wrapping_add(t as u64));
        let limit = ncap_core::observation::joint_limit(joints);
        let mut obs: Vec<f32> = (0..joints)
            .map(|_| (rng.next_unit_f32() * 2.4 - 1.2) * limit)
            .collect();
        obs.extend((0..ncap_sim::joints::body_velocities_len(joints)).map(|_| rng.next_unit_f32()));
        obs.push(TimeFeature::SWIM.value(t) as f32);
        obs
    }

    /// The differentiable actor gives ncap-core's actions bit for bit, along
    /// an episode's worth of steps (the oscillator from the time feature,
    /// ncap-core's from its own counter), for every layout and sign switch.
    #[test]
    fn forward_equals_ncap_core_bit_for_bit() {
        crate::process::check().unwrap();
        for (sharing, signs, joints, seed) in [
            (Sharing::Shared, SignConstraint::Constrained, 5, 0),
            (Sharing::Unshared, SignConstraint::Constrained, 5, 3),
            (Sharing::Shared, SignConstraint::Unconstrained, 8, 4),
            (Sharing::Unshared, SignConstraint::Unconstrained, 3, 5),
        ] {
            let mut p = policy(sharing, signs, joints, seed);
            // Move the weights off their initial values, past zero for some.
            let mut raw = p.params();
            for (i, r) in raw.iter_mut().enumerate() {
                *r = *r * 1.3 - 0.2 * (i % 3) as f32;
            }
            p.set_params(&raw).unwrap();
            let actor = NcapActor::new(&p, TimeFeature::SWIM).unwrap();
            let dim = ncap_sim::joints::full_observation_len(joints) + 1;
            let steps = 1000;
            let obs: Vec<f32> = (0..steps)
                .flat_map(|t| observation(joints, t, seed))
                .collect();
            let label = format!("{sharing:?}/{signs:?} N={joints}");
            assert_actions_equal(&actor, &mut p, &raw, &obs, dim, joints, &label);
        }
    }

    /// Central differences in f64 agree with the gradient where the function
    /// is smooth (no pre-activation within `h` of a kink).
    #[test]
    fn gradient_matches_finite_differences() {
        crate::process::check().unwrap();
        for (sharing, signs) in [
            (Sharing::Shared, SignConstraint::Constrained),
            (Sharing::Unshared, SignConstraint::Unconstrained),
        ] {
            let p = policy(sharing, signs, 4, 7);
            let actor = NcapActor::new(&p, TimeFeature::SWIM).unwrap();
            // Raw weights of moderate size and the right sign.
            let raw: Vec<f32> = (0..actor.param_count())
                .map(|i| {
                    let m = 0.35 + 0.05 * (i % 4) as f32;
                    match actor.signs[i] {
                        Sign::Excitatory => m,
                        Sign::Inhibitory => -m,
                    }
                })
                .collect();
            let dim = 4 + 15 + 1;
            let obs: Vec<f32> = (0..64).flat_map(|t| observation(4, t * 7, 1)).collect();
            check_gradient(&actor, &raw, &obs, dim, &format!("{sharing:?}/{signs:?}"));
        }
    }

    /// The actor's actions for the batch `obs` (`dim` values a row) equal,
    /// bit for bit, ncap-core's stepping `policy` through the rows in order
    /// from a reset; `policy` reads the first `reads` values of each row.
    fn assert_actions_equal(
        actor: &NcapActor,
        policy: &mut NcapPolicy,
        raw: &[f32],
        obs: &[f32],
        dim: usize,
        reads: usize,
        label: &str,
    ) {
        let joints = actor.joints;
        let x = actor.inputs(obs, dim);
        let y = actor
            .forward_constant(raw, &x)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        policy.reset();
        for (t, row) in obs.chunks(dim).enumerate() {
            let seen: Vec<f64> = row[..reads].iter().map(|&q| f64::from(q)).collect();
            let mut a = vec![0.0f64; joints];
            policy.act(&seen, &mut a).unwrap();
            for (j, (&want, &got)) in a.iter().zip(&y[t * joints..(t + 1) * joints]).enumerate() {
                assert_eq!(
                    (want as f32).to_bits(),
                    got.to_bits(),
                    "{label} step {t} joint {j}: {want} vs {got}"
                );
            }
        }
    }

    /// Central differences in f64 of a smooth scalar loss of the actions
    /// (64 observations of 4 joints) against autodiff, for every raw
    /// parameter; returns the gradient.
    fn check_gradient(
        actor: &NcapActor,
        raw: &[f32],
        obs: &[f32],
        dim: usize,
        label: &str,
    ) -> Vec<f32> {
        let x = actor.inputs(obs, dim);
        let weights: Vec<f32> = (0..64 * 4).map(|i| ((i % 7) as f32 - 3.0) * 0.1).collect();
        let wt = Tensor::from_slice(&weights, (64, 4), &DEVICE).unwrap();
        let loss = |r: &[f32]| -> f64 {
            let y = actor.forward_constant(r, &x).unwrap();
            f64::from(
                y.mul(&wt)
                    .unwrap()
                    .sum_all()
                    .unwrap()
                    .to_scalar::<f32>()
                    .unwrap(),
            )
        };
        let (y, var) = actor.forward_trainable(raw, &x).unwrap();
        let g = y.mul(&wt).unwrap().sum_all().unwrap().backward().unwrap();
        let grad = g.get(var.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        let h = 1e-3f32;
        for i in 0..raw.len() {
            let (mut a, mut b) = (raw.to_vec(), raw.to_vec());
            a[i] += h;
            b[i] -= h;
            let fd = (loss(&a) - loss(&b)) / f64::from(2.0 * h);
            assert!(
                (fd - f64::from(grad[i])).abs() < 1e-2 * (1.0 + fd.abs()),
                "{label} param {i}: fd {fd}, autodiff {}",
                grad[i]
            );
        }
        grad
    }

    /// At the initial weights (±1) the oscillator drives the head B-neuron to
    /// exactly 1, the bound of its clamp. PyTorch 1.7 passes the gradient
    /// there, so the oscillator weight learns; with a gradient of 0 at the
    /// bound it would receive none. Checked by hand: for one observation at
    /// t = 0 (od = 1), every joint at 0, the head action is
    /// `a0 = f(ipsi·f(osc·1)) − f(contra·f(osc·1))`, so
    /// `∂a0/∂osc = ipsi·1·1 = 1` through both clamps at their upper bound.
    #[test]
    fn gradient_passes_at_the_clamp_bounds() {
        crate::process::check().unwrap();
        let p = policy(Sharing::Shared, SignConstraint::Constrained, 5, 0);
        let actor = NcapActor::new(&p, TimeFeature::SWIM).unwrap();
        let mut obs = vec![0.0f32; 5 + 18];
        obs.push(TimeFeature::SWIM.value(0) as f32);
        let x = actor.inputs(&obs, obs.len());
        let raw = p.params(); // prop, osc, ipsi, contra = 1, 1, 1, -1
        let (y, var) = actor.forward_trainable(&raw, &x).unwrap();
        let head = y.narrow(1, 0, 1).unwrap().sum_all().unwrap();
        assert_eq!(head.to_scalar::<f32>().unwrap(), 1.0);
        let g = head.backward().unwrap();
        let grad = g.get(var.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        // d a0 / d(prop, osc, ipsi, contra): the head has no proprioception;
        // osc and ipsi pass through clamps sitting exactly at 1; contra
        // multiplies bv = 0 (at the clamp's lower bound) and bd = 1 into
        // mv = f(-1) = 0, below its lower bound: no gradient.
        assert_eq!(grad, vec![0.0, 1.0, 1.0, 0.0]);
        // A raw weight exactly at 0 still receives gradient (clamp(min=0)
        // passes it at 0), so a constrained weight that reached 0 can recover.
        // With osc = 0 every unit of the head sits at 0, the lower bound:
        // md = f(ipsi·bd + contra·bv) and mv = f(ipsi·bv + contra·bd) both
        // pass, so ∂a0/∂osc = ipsi·od − contra·od = 1 − (−1) = 2.
        let mut raw0 = raw.clone();
        raw0[1] = 0.0;
        let (y, var) = actor.forward_trainable(&raw0, &x).unwrap();
        let head = y.narrow(1, 0, 1).unwrap().sum_all().unwrap();
        let g = head.backward().unwrap();
        let grad = g.get(var.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(grad[1], 2.0, "osc at 0: {grad:?}");
        // Below zero an excitatory weight is clamped to 0 with no gradient.
        raw0[1] = -0.5;
        let (y, var) = actor.forward_trainable(&raw0, &x).unwrap();
        let g = y
            .narrow(1, 0, 1)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        assert_eq!(
            g.get(var.as_tensor()).unwrap().to_vec1::<f32>().unwrap()[1],
            0.0
        );
    }

    /// For the swim circuit (N = 5, constant init) over 120 steps of random
    /// observations: a function from raw weights to the actions and the
    /// gradient of `sum(actions * loss weights)` in those weights. The loss
    /// weights repeat `(i % period - period / 2) / 10`, mixed in sign, so no
    /// gradient cancels by symmetry.
    fn episode_gradients(
        sharing: Sharing,
        signs: SignConstraint,
        period: usize,
    ) -> impl Fn(&[f32]) -> (Vec<f32>, Vec<f32>) {
        let p = policy(sharing, signs, 5, 0);
        let actor = NcapActor::new(&p, TimeFeature::SWIM).unwrap();
        // The swimmer's full observation and the time feature.
        let dim = ncap_sim::joints::full_observation_len(5) + 1;
        let obs: Vec<f32> = (0..120).flat_map(|t| observation(5, t, 9)).collect();
        let x = actor.inputs(&obs, dim);
        let loss_w: Vec<f32> = (0..120 * 5)
            .map(|i| ((i % period) as f32 - (period / 2) as f32) * 0.1)
            .collect();
        let lw = Tensor::from_slice(&loss_w, (120, 5), &DEVICE).unwrap();
        move |raw: &[f32]| {
            let (y, var) = actor.forward_trainable(raw, &x).unwrap();
            let g = y.mul(&lw).unwrap().sum_all().unwrap().backward().unwrap();
            let actions = y.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let grad = g.get(var.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
            (actions, grad)
        }
    }

    /// Without sign constraints, a negative weight onto a unit whose inputs
    /// are all non-negative silences that unit for good under a gradient:
    /// its pre-activation is `<= 0` whatever the body does, and at 0 the
    /// input is 0, so the weight's gradient is exactly 0 at every step.
    /// This is why PPO's and DDPG's unconstrained seeds end where their sign
    /// draw put them (`scripts/sign_patterns.py`); tested over every phase
    /// of the oscillator and random joint angles of both signs.
    #[test]
    fn a_negative_weight_on_nonnegative_inputs_never_learns() {
        crate::process::check().unwrap();
        let grad = episode_gradients(Sharing::Shared, SignConstraint::Unconstrained, 11);
        // (prop, osc, ipsi, contra), the stuck weights, the silent modules.
        let cases: [([f32; 4], &[usize], std::ops::Range<usize>); 3] = [
            // osc < 0: the head's B-neurons never fire; the body still may.
            ([1.0, -1.0, 1.0, -1.0], &[1], 0..1),
            // prop < 0: no module behind the head ever fires.
            ([-1.0, 1.0, 1.0, -1.0], &[0], 1..5),
            // ipsi, contra < 0: no muscle neuron ever fires, and then no
            // weight upstream of them learns either.
            ([1.0, 1.0, -1.0, -1.0], &[0, 1, 2, 3], 0..5),
        ];
        for (raw, stuck, silent) in cases {
            let (actions, g) = grad(&raw);
            for &i in stuck {
                assert_eq!(g[i].to_bits(), 0f32.to_bits(), "{raw:?}: param {i} {g:?}");
            }
            for t in 0..120 {
                for m in silent.clone() {
                    assert_eq!(actions[t * 5 + m], 0.0, "{raw:?}: step {t} module {m}");
                }
            }
            // Where some weights are not stuck they do learn: the silence is
            // the sign's, not the batch's.
            if stuck.len() < 4 {
                assert!(
                    (0..4).any(|i| !stuck.contains(&i) && g[i] != 0.0),
                    "{raw:?}: {g:?}"
                );
            }
        }
        // A weight at exactly 0 is not stuck: the clamp passes the gradient
        // at its bound.
        let (_, g) = grad(&[1.0, 0.0, 1.0, -1.0]);
        assert_ne!(g[1], 0.0, "osc at 0: {g:?}");
    }

    /// With sign constraints, two of the swim circuit's four weights can stop
    /// learning for good under a gradient, both because a clamp sits flat:
    ///
    /// - `w_osc`, once the head saturates. While the oscillator's `o_d = 1`,
    ///   the head's action is `f(w_ipsi·f(w_osc))`: its gradient in `w_osc`
    ///   is exactly 0 once `w_osc > 1` or `w_ipsi·w_osc > 1` (a clamp above
    ///   its upper bound), and at `o_d = 0` the input is 0. The constant init
    ///   starts both products at exactly 1, where the gradient still passes;
    ///   once PPO raises `w_ipsi` (which the body's modules share) the head
    ///   saturates and its amplitude stays at 1, as in 9 of PPO's 10 plateau
    ///   seeds (`w_osc` 0.998 to 1.002, `w_ipsi` 1.7 to 2.1). Seed 2 and
    ///   all ten uniform-init seeds (whose products start below 1) end
    ///   with `w_ipsi·w_osc` at 0.54 to 0.58, and with higher returns.
    /// - `w_contra`, at any value: in every module one of the two B-neurons
    ///   is 0 (`o_d, o_v` and `q_d, q_v` are complementary), so `w_contra`
    ///   either multiplies 0 or pushes a muscle below 0. The actions do not
    ///   depend on it at all.
    #[test]
    fn a_saturated_head_and_the_contralateral_weight_never_learn() {
        crate::process::check().unwrap();
        let grad = episode_gradients(Sharing::Shared, SignConstraint::Constrained, 7);
        // (prop, osc, ipsi, contra) as PPO leaves them in seed 0.
        let (frozen, g) = grad(&[2.0, 1.0018, 2.0, -1.0]);
        assert_eq!(g[1].to_bits(), 0f32.to_bits(), "osc: {g:?}");
        assert_eq!(g[3].to_bits(), 0f32.to_bits(), "contra: {g:?}");
        assert!(g[0] != 0.0 && g[2] != 0.0, "prop and ipsi learn: {g:?}");
        // The same actions for every saturated head and every contra.
        for (osc, contra) in [(1.0, -1.0), (0.9, -1.0), (4.0, -0.3), (1.0018, -7.0)] {
            let (actions, g) = grad(&[2.0, osc, 2.0, contra]);
            assert_eq!(actions, frozen, "osc {osc}, contra {contra}");
            assert_eq!((g[1], g[3]), (0.0, 0.0), "osc {osc}, contra {contra}");
        }
        // Unsaturated, the oscillator learns: at the constant init itself
        // (both products exactly 1, where the clamps pass the gradient), and
        // at the head amplitude the uniform-init seeds reached.
        for raw in [[1.0, 1.0, 1.0, -1.0], [2.0, 0.3, 2.0, -1.0]] {
            let (_, g) = grad(&raw);
            assert_ne!(g[1], 0.0, "{raw:?}: {g:?}");
            assert_eq!(g[3], 0.0, "{raw:?}: {g:?}");
        }
    }

    /// Without sharing, a module side's B-neuron weight (`w_prop`, or
    /// `w_osc` at the head) and its `w_ipsi` learn as one under a gradient:
    /// equal, they get equal gradients, so from the constant init (all 1)
    /// PPO and DDPG keep each pair equal and the 30-weight circuit trains
    /// as if it had fewer. The side's B-neuron `b = f(w_b·x)` gets gradient
    /// only from its own muscle `m = f(w_ipsi·b + w_contra·b')`: the other
    /// B-neuron `b'` is 0 whenever `x > 0` (`x` is `o_d`/`o_v` or
    /// `q_d`/`q_v`, which are complementary), and `b` drives the other
    /// muscle below 0, where its clamp is flat. So `∂m/∂w_b = f'·w_ipsi·x`
    /// and `∂m/∂w_ipsi = f'·w_b·x` while `b` is unclamped, and both are 0
    /// once `w_b·x > 1` (then `w_ipsi·b = w_b > 1` clamps the muscle too).
    /// Checked for pairs below, at and above the clamps' bound, for any loss
    /// of the actions; an unequal pair gets unequal gradients.
    #[test]
    fn without_sharing_a_b_neuron_weight_and_its_ipsi_learn_as_one() {
        crate::process::check().unwrap();
        let p = policy(Sharing::Unshared, SignConstraint::Constrained, 5, 0);
        let names = p.param_names();
        let index = |name: &str| names.iter().position(|n| n == name).unwrap();
        // (B-neuron weight, its ipsi) for both sides of every module.
        let pairs: Vec<(usize, usize)> = (0..5)
            .flat_map(|m| ["d", "v"].map(|side| (m, side)))
            .map(|(m, side)| {
                let b = if m == 0 { "osc" } else { "prop" };
                (
                    index(&format!("{b}[{side}]@{m}")),
                    index(&format!("ipsi[{side}]@{m}")),
                )
            })
            .collect();
        assert_eq!(pairs.len(), 10);
        let grad = episode_gradients(Sharing::Unshared, SignConstraint::Constrained, 7);
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * (1.0 + a.abs().max(b.abs()));
        // Pair values spread over both sides of 1; contra at several values.
        let mut raw = p.params();
        for (k, &(b, ipsi)) in pairs.iter().enumerate() {
            let w = [0.3, 0.8, 1.0, 1.7, 0.05][k % 5] + 0.1 * (k / 5) as f32;
            raw[b] = w;
            raw[ipsi] = w;
        }
        for (k, name) in names.iter().enumerate() {
            if name.starts_with("contra") {
                raw[k] = -0.4 - 0.2 * (k % 4) as f32;
            }
        }
        let (_, g) = grad(&raw);
        let mut learning = 0;
        for &(b, ipsi) in &pairs {
            assert!(
                close(g[b], g[ipsi]),
                "{} {} vs {} {}: {g:?}",
                names[b],
                g[b],
                names[ipsi],
                g[ipsi]
            );
            learning += usize::from(g[b] != 0.0);
        }
        assert!(learning >= 6, "most pairs learn: {g:?}");
        // Unequal, the pair's gradients part: the tie is the equality's.
        let (b, ipsi) = pairs[3];
        raw[ipsi] = raw[b] * 0.5;
        let (_, g) = grad(&raw);
        assert!(
            !close(g[b], g[ipsi]),
            "{} {} vs {}",
            names[b],
            g[b],
            g[ipsi]
        );
    }

    /// A navigating NCAP: turn and speed inputs on, behind a steering law.
    fn navigator(sharing: Sharing, signs: SignConstraint, joints: usize) -> NcapPolicy {
        let arch = Architecture {
            sharing,
            signs,
            turn: true,
            speed: true,
        };
        NcapPolicy::new(
            Weights::new(arch, joints, Init::Constant, 0).unwrap(),
            Oscillator::SWIM,
        )
        .with_steering(Steering::new([1.7, 0.05, 6.0]).unwrap())
        .unwrap()
    }

    /// Observations of the navigate task: angles, `to_target`, velocities,
    /// the time feature; targets all round the head, at the nose, far, and
    /// once lost (NaN).
    fn navigate_observation(joints: usize, t: usize, seed: u64) -> Vec<f32> {
        let mut obs = observation(joints, t, seed);
        let a = (t as f32 * 0.37).sin() * std::f32::consts::PI;
        let d = match t % 50 {
            0 => 0.0,
            1 => 1e7,
            _ => 0.02 + (t % 17) as f32 * 0.1,
        };
        let target = if t % 97 == 5 {
            [f32::NAN, 0.3]
        } else {
            [-a.sin() * d, -a.cos() * d]
        };
        obs.splice(joints..joints, target);
        obs
    }

    /// The steering law and the circuit's command inputs, differentiated:
    /// ncap-core's actions bit for bit along an episode (the commands set
    /// by the law from `to_target` every step), for both layouts and sign
    /// switches.
    #[test]
    fn navigating_forward_equals_ncap_core_bit_for_bit() {
        crate::process::check().unwrap();
        for (sharing, signs, joints) in [
            (Sharing::Shared, SignConstraint::Constrained, 5),
            (Sharing::Unshared, SignConstraint::Constrained, 4),
            (Sharing::Shared, SignConstraint::Unconstrained, 6),
        ] {
            let mut p = navigator(sharing, signs, joints);
            let mut raw = p.params();
            for (i, r) in raw.iter_mut().enumerate() {
                *r = *r * 1.1 - 0.15 * (i % 3) as f32;
            }
            p.set_params(&raw).unwrap();
            let actor = NcapActor::new(&p, TimeFeature::SWIM).unwrap();
            assert_eq!(actor.param_count(), raw.len());
            let dim = joints + 2 + ncap_sim::joints::body_velocities_len(joints) + 1;
            let obs: Vec<f32> = (0..1000)
                .flat_map(|t| navigate_observation(joints, t, 3))
                .collect();
            let label = format!("{sharing:?}/{signs:?} N={joints}");
            assert_actions_equal(&actor, &mut p, &raw, &obs, dim, joints + 2, &label);
        }
    }

    /// The gradient reaches the steering law: central differences agree
    /// with autodiff for every parameter, the law's three included, where
    /// the function is smooth.
    #[test]
    fn navigating_gradient_matches_finite_differences_and_reaches_the_law() {
        crate::process::check().unwrap();
        let p = navigator(Sharing::Shared, SignConstraint::Constrained, 4);
        let actor = NcapActor::new(&p, TimeFeature::SWIM).unwrap();
        // Moderate weights (the right signs) and a law that keeps the
        // commands off their bounds for most targets.
        let raw = vec![0.4f32, 0.45, 0.5, -0.35, 0.3, -0.4, 0.6, 0.2, 0.5];
        assert_eq!(actor.param_count(), raw.len());
        let dim = 4 + 2 + 15 + 1;
        let obs: Vec<f32> = (0..64)
            .flat_map(|t| navigate_observation(4, t * 7 + 2, 1))
            .collect();
        let grad = check_gradient(&actor, &raw, &obs, dim, "navigating");
        assert!(
            grad[6..].iter().all(|g| *g != 0.0),
            "the law learns: {grad:?}"
        );
    }
}
