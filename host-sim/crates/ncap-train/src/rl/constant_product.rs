//! `x · R` where the gradient flows into `x` only: the product of a layer
//! whose weights are held constant, as the critic's are in DDPG's actor
//! step (the actor ascends `Q(s, μ(s))` through a critic it does not
//! train).
//!
//! candle's `matmul` differentiates both of its operands whether or not
//! either is trainable: backward through a constant `(256, 256)` layer it
//! also computes `xᵀ · g`, a product as large as the one the gradient needs,
//! allocates a zeroed accumulator for it and adds into it, and nothing reads
//! the result. This operation computes the very same products candle's
//! `matmul` does — forward the same storage-level product on the same
//! layouts, backward `g · Rᵀ` by `matmul` itself — so every number it
//! produces is the same to the bit, and it skips only the discarded one.

use candle_core::backend::BackendStorage;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Storage, Tensor};

/// The product by a constant right-hand side `rhs`, `(k, n)`.
struct ConstantProduct {
    rhs: Tensor,
}

impl CustomOp1 for ConstantProduct {
    fn name(&self) -> &'static str {
        "matmul-by-constant"
    }

    fn cpu_fwd(
        &self,
        lhs: &CpuStorage,
        lhs_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (m, k) = lhs_layout.shape().dims2()?;
        let (k2, n) = self.rhs.dims2()?;
        if k != k2 {
            candle_core::bail!("matmul-by-constant: ({m}, {k}) by ({k2}, {n})");
        }
        let (rhs, rhs_layout) = self.rhs.storage_and_layout();
        let Storage::Cpu(rhs) = &*rhs else {
            candle_core::bail!("matmul-by-constant takes CPU tensors");
        };
        // What `Tensor::matmul` calls for two matrices (one batch of one).
        let out = lhs.matmul(rhs, (1, m, n, k), lhs_layout, rhs_layout)?;
        Ok((out, Shape::from((m, n))))
    }

    fn bwd(
        &self,
        _lhs: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        // candle's own rule for the left operand of a product.
        Ok(Some(grad.matmul(&self.rhs.t()?)?))
    }
}

/// `x.matmul(rhs)` for a 2-D `x` and a constant 2-D `rhs`: the same values,
/// and the same gradient for `x`, without the gradient for `rhs`. Where
/// `x` carries no gradient, or `rhs` does (it is not constant), this is
/// candle's `matmul` itself.
pub fn matmul_by_constant(x: &Tensor, rhs: &Tensor) -> candle_core::Result<Tensor> {
    if !x.track_op() || rhs.track_op() || x.rank() != 2 || rhs.rank() != 2 {
        return x.matmul(rhs);
    }
    x.apply_op1(ConstantProduct { rhs: rhs.clone() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn bits(t: &Tensor) -> Vec<u32> {
        t.flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect()
    }

    /// Forward values and the gradient of `x` equal candle's `matmul`'s to
    /// the bit, at a layer's shapes (a transposed weight view included), and
    /// with a zero-heavy gradient (ReLU's), where the sign of 0 could differ.
    #[test]
    fn equals_candles_product_to_the_bit() {
        crate::process::check().unwrap();
        let dev = Device::Cpu;
        for (m, k, n) in [(100, 30, 256), (100, 256, 256), (100, 256, 1), (7, 3, 5)] {
            let xs: Vec<f32> = (0..m * k)
                .map(|i| ((i * 7919 % 1000) as f32 - 500.0) * 1e-3)
                .collect();
            let ws: Vec<f32> = (0..n * k)
                .map(|i| ((i * 104_729 % 997) as f32 - 498.0) * 1e-3)
                .collect();
            let w = Tensor::from_slice(&ws, (n, k), &dev).unwrap();
            let wt = w.t().unwrap();
            let results: Vec<(Vec<u32>, Vec<u32>)> = [false, true]
                .iter()
                .map(|&ours| {
                    let x = Var::from_slice(&xs, (m, k), &dev).unwrap();
                    let y = if ours {
                        matmul_by_constant(x.as_tensor(), &wt).unwrap()
                    } else {
                        x.as_tensor().matmul(&wt).unwrap()
                    };
                    let loss = y.relu().unwrap().sum_all().unwrap();
                    let g = loss.backward().unwrap();
                    (bits(&y), bits(g.get(x.as_tensor()).unwrap()))
                })
                .collect();
            assert_eq!(results[0].0, results[1].0, "forward at ({m}, {k}, {n})");
            assert_eq!(results[0].1, results[1].1, "gradient at ({m}, {k}, {n})");
        }
    }

    /// A trainable right side keeps its gradient: the operation declines
    /// and candle's product runs.
    #[test]
    fn a_trainable_right_side_is_still_differentiated() {
        crate::process::check().unwrap();
        let dev = Device::Cpu;
        let x = Var::from_slice(&[1.0f32, 2.0, 3.0, 4.0], (2, 2), &dev).unwrap();
        let r = Var::from_slice(&[0.5f32, -1.0, 2.0, 0.25], (2, 2), &dev).unwrap();
        let y = matmul_by_constant(x.as_tensor(), r.as_tensor()).unwrap();
        let g = y.sum_all().unwrap().backward().unwrap();
        // d/dR sum(x·R) = xᵀ · 1: column sums of x.
        assert_eq!(
            g.get(r.as_tensor()).unwrap().to_vec2::<f32>().unwrap(),
            vec![vec![4.0, 4.0], vec![6.0, 6.0]]
        );
    }
}
