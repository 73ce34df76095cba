//! Networks on the autodiff library (candle): MLPs whose parameters live
//! in one flat f32 vector, in [`MlpPolicy`]'s order, so the same numbers are
//! a trainer's parameters, a checkpoint's, and a weights file's.
//!
//! Each update builds tensors from the flat vector (trainable ones as
//! `Var`s), runs the forward pass and `backward()`, and reads the gradient
//! back into a flat vector for [`crate::adam::Adam`]. Copying the
//! parameters costs nothing next to the matrix products.
//!
//! Gradient conventions, where they differ from candle's defaults, follow
//! PyTorch 1.7 (the paper's), see [`super::ops`]. candle's `relu` passes the
//! gradient at exactly 0 (PyTorch's does not); that point has measure zero
//! for a hidden pre-activation and is left as candle has it.

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Tensor, Var};

use super::constant_product::matmul_by_constant;
use super::ops::tanh_tensor;
use crate::policy::mlp::linear_init;
use crate::policy::{Activation, MlpPolicy};

/// The device every network runs on.
pub const DEVICE: Device = Device::Cpu;

pub use super::ops::clamp;

/// `min(a, b)` with PyTorch 1.7's `torch.min(a, b)` gradient: ties go to `a`.
pub fn minimum(a: &Tensor, b: &Tensor) -> candle_core::Result<Tensor> {
    a.le(b)?.where_cond(a, b)
}

/// What follows the last linear layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// Nothing (critics: a value).
    Linear,
    /// `tanh` (actors: actions in [−1, 1]).
    Tanh,
}

/// An MLP's shape: widths (input first), hidden activation, output.
#[derive(Debug, Clone, PartialEq)]
pub struct MlpLayout {
    /// Layer widths, input first, output last.
    pub sizes: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
    /// After the last layer.
    pub output: Output,
}

/// An MLP's parameters as tensors, trainable (`Var`s) or constant.
#[derive(Debug)]
pub struct MlpTensors {
    layers: Vec<(Tensor, Tensor)>,
    vars: Vec<(Var, Var)>,
}

impl MlpLayout {
    /// A layout.
    pub fn new(sizes: Vec<usize>, activation: Activation, output: Output) -> Self {
        MlpLayout {
            sizes,
            activation,
            output,
        }
    }

    /// Number of parameters.
    pub fn param_count(&self) -> usize {
        MlpPolicy::param_count_for(&self.sizes)
    }

    /// PyTorch `nn.Linear` initialisation from `seed`.
    pub fn init(&self, seed: u64) -> Vec<f32> {
        linear_init(&self.sizes, seed)
    }

    /// Tensors over `flat`; `trainable` makes them `Var`s whose gradients
    /// [`MlpTensors::flat_grad`] reads back.
    pub fn tensors(&self, flat: &[f32], trainable: bool) -> candle_core::Result<MlpTensors> {
        if flat.len() != self.param_count() {
            candle_core::bail!(
                "MLP {:?} has {} parameters, got {}",
                self.sizes,
                self.param_count(),
                flat.len()
            );
        }
        let mut layers = Vec::with_capacity(self.sizes.len() - 1);
        let mut vars = Vec::new();
        let mut off = 0;
        for w in self.sizes.windows(2) {
            let (fan_in, fan_out) = (w[0], w[1]);
            let wl = &flat[off..off + fan_in * fan_out];
            let bl = &flat[off + fan_in * fan_out..off + fan_in * fan_out + fan_out];
            off += fan_in * fan_out + fan_out;
            if trainable {
                let wv = Var::from_slice(wl, (fan_out, fan_in), &DEVICE)?;
                let bv = Var::from_slice(bl, fan_out, &DEVICE)?;
                layers.push((wv.as_tensor().clone(), bv.as_tensor().clone()));
                vars.push((wv, bv));
            } else {
                layers.push((
                    Tensor::from_slice(wl, (fan_out, fan_in), &DEVICE)?,
                    Tensor::from_slice(bl, fan_out, &DEVICE)?,
                ));
            }
        }
        Ok(MlpTensors { layers, vars })
    }

    /// The forward pass on a batch `x` of shape `(B, inputs)`.
    pub fn forward(&self, t: &MlpTensors, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        let last = t.layers.len() - 1;
        // The bias enters as the product of a column of ones with the bias
        // row (the same values as a broadcast add): its gradient is then a
        // matrix product too, instead of candle's strided column sum, which
        // took 10 % of a PPO update (measured with perf).
        let ones = Tensor::ones((x.dim(0)?, 1), DType::F32, &DEVICE)?;
        // Constant weights (DDPG's critic in the actor step) take the
        // product that skips their unused gradient; the same bits either way.
        let constant = t.vars.is_empty();
        for (i, (w, b)) in t.layers.iter().enumerate() {
            let bias = ones.matmul(&b.reshape((1, b.elem_count()))?)?;
            let product = if constant {
                matmul_by_constant(&h, &w.t()?)?
            } else {
                h.matmul(&w.t()?)?
            };
            h = product.add(&bias)?;
            h = if i < last {
                match self.activation {
                    Activation::Tanh => tanh_tensor(&h)?,
                    Activation::Relu => h.relu()?,
                }
            } else {
                match self.output {
                    Output::Linear => h,
                    Output::Tanh => tanh_tensor(&h)?,
                }
            };
        }
        Ok(h)
    }
}

impl MlpTensors {
    /// The gradient of every parameter, in the flat order (0 where the loss
    /// does not depend on a parameter).
    pub fn flat_grad(&self, grads: &GradStore) -> candle_core::Result<Vec<f32>> {
        let mut out = Vec::new();
        for (w, b) in &self.vars {
            for v in [w, b] {
                match grads.get(v.as_tensor()) {
                    Some(g) => out.extend(g.flatten_all()?.to_vec1::<f32>()?),
                    None => out.extend(std::iter::repeat_n(0.0, v.as_tensor().elem_count())),
                }
            }
        }
        Ok(out)
    }
}

/// A `(rows, cols)` f32 tensor from a row-major slice.
pub fn matrix(data: &[f32], rows: usize, cols: usize) -> candle_core::Result<Tensor> {
    Tensor::from_slice(data, (rows, cols), &DEVICE)
}

/// Multiply-adds of an MLP's weight matrices for one sample's forward pass
/// (biases and activations, a few per cent, left out).
pub fn multiply_adds(sizes: &[usize]) -> usize {
    sizes.windows(2).map(|w| w[0] * w[1]).sum()
}

/// What candle's matrix product reaches on this thread at one shape, in
/// floating-point operations per second: `reps` products of an `m × k` by a
/// `k × n` f32 matrix (2·m·k·n operations each), after one untimed product.
/// For benchmarks: the rate against which a trainer's use of the same
/// products is judged, measured in the same run.
pub fn matmul_rate(m: usize, k: usize, n: usize, reps: usize) -> candle_core::Result<f64> {
    let a = matrix(&vec![0.5; m * k], m, k)?;
    let b = matrix(&vec![0.25; k * n], k, n)?;
    let mut sink = a.matmul(&b)?;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        sink = a.matmul(&b)?;
    }
    let seconds = t.elapsed().as_secs_f64();
    // Read the result so the products cannot be skipped.
    let _ = sink.sum_all()?.to_scalar::<f32>()?;
    Ok(2.0 * (m * k * n * reps) as f64 / seconds)
}

/// A scalar tensor's value.
pub fn scalar(t: &Tensor) -> candle_core::Result<f64> {
    Ok(f64::from(t.to_dtype(DType::F32)?.to_scalar::<f32>()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Policy;

    /// The library's forward pass equals the policy's hand-written one (the
    /// one rollouts use) to within 2e-6 relative: matrix products sum in
    /// another order, and the training tanh ([`super::super::ops::tanh`])
    /// is not libm's.
    #[test]
    fn forward_matches_the_rollout_policy() {
        crate::process::check().unwrap();
        for (activation, output) in [
            (Activation::Tanh, Output::Tanh),
            (Activation::Relu, Output::Tanh),
        ] {
            let layout = MlpLayout::new(vec![7, 16, 9, 3], activation, output);
            let flat = layout.init(3);
            let mut policy = MlpPolicy::new(7, &[16, 9], 3, activation, 3).unwrap();
            assert_eq!(crate::policy::Parametric::params(&policy), flat);
            let x: Vec<f32> = (0..7 * 4)
                .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.3)
                .collect();
            let t = layout.tensors(&flat, false).unwrap();
            let y = layout
                .forward(&t, &matrix(&x, 4, 7).unwrap())
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            for (row, got) in x.chunks(7).zip(y.chunks(3)) {
                let obs: Vec<f64> = row.iter().map(|&v| f64::from(v)).collect();
                let mut a = [0.0f64; 3];
                policy.act(&obs, &mut a).unwrap();
                for (p, g) in a.iter().zip(got) {
                    assert!(
                        (p - f64::from(*g)).abs() <= 2e-6 * p.abs().max(1e-3),
                        "{p} vs {g}"
                    );
                }
            }
        }
    }

    /// Gradients of the library's MLP against central finite differences in f64.
    #[test]
    fn gradient_matches_finite_differences() {
        crate::process::check().unwrap();
        let layout = MlpLayout::new(vec![3, 5, 2], Activation::Tanh, Output::Linear);
        let flat = layout.init(9);
        let x = [0.2f32, -0.4, 0.9, 1.1, 0.0, -0.3];
        let loss = |p: &[f32]| -> f64 {
            let t = layout.tensors(p, false).unwrap();
            let y = layout.forward(&t, &matrix(&x, 2, 3).unwrap()).unwrap();
            scalar(&y.sqr().unwrap().sum_all().unwrap()).unwrap()
        };
        let t = layout.tensors(&flat, true).unwrap();
        let y = layout.forward(&t, &matrix(&x, 2, 3).unwrap()).unwrap();
        let g = t
            .flat_grad(&y.sqr().unwrap().sum_all().unwrap().backward().unwrap())
            .unwrap();
        for i in 0..flat.len() {
            let h = 1e-2f32;
            let (mut a, mut b) = (flat.clone(), flat.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (loss(&a) - loss(&b)) / f64::from(2.0 * h);
            assert!(
                (fd - f64::from(g[i])).abs() < 2e-3,
                "param {i}: fd {fd}, grad {}",
                g[i]
            );
        }
    }

    #[test]
    fn clamp_passes_the_gradient_at_its_bounds() {
        crate::process::check().unwrap();
        let x = Var::from_slice(&[-0.5f32, 0.0, 0.5, 1.0, 1.5], 5, &DEVICE).unwrap();
        let y = clamp(x.as_tensor(), 0.0, 1.0).unwrap();
        assert_eq!(y.to_vec1::<f32>().unwrap(), vec![0.0, 0.0, 0.5, 1.0, 1.0]);
        let g = y.sum_all().unwrap().backward().unwrap();
        let gx = g.get(x.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        // PyTorch 1.7: 1 on [lo, hi] including both bounds, 0 outside.
        assert_eq!(gx, vec![0.0, 1.0, 1.0, 1.0, 0.0]);
        // candle's own clamp would give 0.5 at the bounds: the reason for ours.
        let y2 = x.as_tensor().clamp(0f32, 1f32).unwrap();
        let g2 = y2.sum_all().unwrap().backward().unwrap();
        let g2 = g2.get(x.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(g2[1], 0.5);
    }

    #[test]
    fn minimum_sends_ties_to_the_first_argument() {
        crate::process::check().unwrap();
        let a = Var::from_slice(&[1.0f32, 2.0, 3.0], 3, &DEVICE).unwrap();
        let b = Var::from_slice(&[1.0f32, 1.0, 4.0], 3, &DEVICE).unwrap();
        let m = minimum(a.as_tensor(), b.as_tensor()).unwrap();
        assert_eq!(m.to_vec1::<f32>().unwrap(), vec![1.0, 1.0, 3.0]);
        let g = m.sum_all().unwrap().backward().unwrap();
        assert_eq!(
            g.get(a.as_tensor()).unwrap().to_vec1::<f32>().unwrap(),
            vec![1.0, 0.0, 1.0]
        );
        assert_eq!(
            g.get(b.as_tensor()).unwrap().to_vec1::<f32>().unwrap(),
            vec![0.0, 1.0, 0.0]
        );
    }
}
