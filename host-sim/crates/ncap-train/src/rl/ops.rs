//! Two element-wise operations for the autodiff library, each one pass
//! forward and one pass backward, with the derivative PyTorch 1.7 uses.
//!
//! * [`clamp`] — `clamp(x, lo, hi)` whose gradient is 1 on `lo ≤ x ≤ hi`,
//!   **bounds included**, 0 outside (PyTorch 1.7). candle's own clamp
//!   (`maximum` then `minimum`) halves the gradient at a bound, which would
//!   change where NCAP learns (SWIMMER.md §7: its initial weights put many
//!   pre-activations exactly on 0 or 1). As one operation instead of six it
//!   is also cheaper.
//! * [`tanh`] — measured (perf, PPO with the paper's settings): candle's
//!   `tanh` calls the C library's scalar `tanhf` per element, and that alone
//!   took 26 % of a PPO run — more than the matrix products. This one
//!   computes the same function with plain f32 arithmetic that the compiler
//!   vectorises; its derivative is `1 − tanh²`, the rule candle uses for
//!   its own `tanh`.
//!
//! The autodiff graph (chain rule, matrix products) stays candle's; these
//! only supply one operation's local derivative, as candle's built-ins do.
//!
//! The tanh:
//! * `|x| < 0.25`: the odd Taylor series to `x¹¹` (truncation < 1e-10 relative);
//! * otherwise `1 − 2/(e^{2|x|} + 1)` with the sign of `x`, `e^y` by range
//!   reduction to `2^n · e^r`, `|r| ≤ ln2/2`, and a degree-7 polynomial;
//! * large `|x|` saturates to ±1 as f32 `tanh` does (`e^y` is capped at `y = 40`).
//!
//! Maximum relative error against f64 `tanh`, tested over [−20, 20]: below
//! 6e-7 (a few ulp). Only IEEE `+ − × ÷` and comparisons: the same bits on
//! every machine, whatever the thread count.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor};

const C3: f32 = -1.0 / 3.0;
const C5: f32 = 2.0 / 15.0;
const C7: f32 = -17.0 / 315.0;
const C9: f32 = 62.0 / 2835.0;
const C11: f32 = -1382.0 / 155_925.0;
const LOG2E: f32 = std::f32::consts::LOG2_E;
/// ln 2 split so that `n · LN2_HI` is exact for the `n` that occur (≤ 58).
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// Adding and subtracting 1.5·2²³ rounds an f32 below 2²² to an integer.
const ROUND: f32 = 12_582_912.0;

/// The bits of [`ROUND`]: after `t + ROUND`, the integer part of `t` sits
/// in the low mantissa bits, so no float-to-int conversion is needed.
const ROUND_BITS: u32 = 0x4B40_0000;

/// `e^y` for `y` in [0, 40].
#[inline(always)]
fn exp_small_range(y: f32) -> f32 {
    let shifted = y * LOG2E + ROUND;
    let n = shifted - ROUND;
    let r = (y - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^n for 0 ≤ n ≤ 58: n into the exponent field.
    let n_int = shifted.to_bits().wrapping_sub(ROUND_BITS);
    p * f32::from_bits((n_int + 127) << 23)
}

/// `tanh(x)` in f32 (see the module docs for the method and its accuracy).
/// Written without branches, float-to-int conversions or library calls, so
/// a loop over it compiles to SIMD code (measured: 1.9 ns per element
/// against 9–12 ns for the C library's `tanhf`, on this machine's baseline
/// x86-64 target).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let sign = x.to_bits() & 0x8000_0000;
    let a = f32::from_bits(x.to_bits() & 0x7fff_ffff);
    let x2 = x * x;
    let series = x + x * x2 * (C3 + x2 * (C5 + x2 * (C7 + x2 * (C9 + x2 * C11))));
    let y = 2.0 * a;
    let y = if y < 40.0 { y } else { 40.0 };
    let e = exp_small_range(y);
    let far = f32::from_bits((1.0 - 2.0 / (e + 1.0)).to_bits() | sign);
    // NaN fails both comparisons and is returned as it is.
    if a < 0.25 {
        series
    } else if a >= 0.25 {
        far
    } else {
        x
    }
}

/// The f32 data of a contiguous CPU tensor's storage.
fn f32_slice<'a>(
    storage: &'a CpuStorage,
    layout: &Layout,
    op: &str,
) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(data) = storage else {
        candle_core::bail!("{op} takes f32");
    };
    let Some((start, end)) = layout.contiguous_offsets() else {
        candle_core::bail!("{op} takes a contiguous tensor");
    };
    Ok(&data[start..end])
}

/// An element-wise map of one tensor.
fn map1(
    storage: &CpuStorage,
    layout: &Layout,
    op: &str,
    f: impl Fn(f32) -> f32,
) -> candle_core::Result<(CpuStorage, Shape)> {
    let out: Vec<f32> = f32_slice(storage, layout, op)?
        .iter()
        .map(|&x| f(x))
        .collect();
    Ok((CpuStorage::F32(out), layout.shape().clone()))
}

/// An element-wise map of two tensors of one shape.
fn map2(
    (s1, l1): (&CpuStorage, &Layout),
    (s2, l2): (&CpuStorage, &Layout),
    op: &str,
    f: impl Fn(f32, f32) -> f32,
) -> candle_core::Result<(CpuStorage, Shape)> {
    let (a, b) = (f32_slice(s1, l1, op)?, f32_slice(s2, l2, op)?);
    if l1.shape() != l2.shape() {
        candle_core::bail!("{op}: shapes {:?} and {:?} differ", l1.shape(), l2.shape());
    }
    let out: Vec<f32> = a.iter().zip(b).map(|(&x, &y)| f(x, y)).collect();
    Ok((CpuStorage::F32(out), l1.shape().clone()))
}

struct Tanh;

impl CustomOp1 for Tanh {
    fn name(&self) -> &'static str {
        "tanh"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        map1(s, l, "tanh", tanh)
    }

    fn bwd(
        &self,
        _arg: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        Ok(Some(
            res.contiguous()?
                .apply_op2_no_bwd(&grad.contiguous()?, &TanhGrad)?,
        ))
    }
}

/// `grad · (1 − tanh²)` from `(tanh, grad)`.
struct TanhGrad;

impl CustomOp2 for TanhGrad {
    fn name(&self) -> &'static str {
        "tanh-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        map2((s1, l1), (s2, l2), "tanh-grad", |t, g| g * (1.0 - t * t))
    }
}

/// `tanh` of a tensor, differentiable.
pub fn tanh_tensor(x: &Tensor) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(Tanh)
}

struct Clamp {
    lo: f32,
    hi: f32,
}

impl CustomOp1 for Clamp {
    fn name(&self) -> &'static str {
        "clamp"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (lo, hi) = (self.lo, self.hi);
        // For NaN both comparisons fail and NaN passes through, as in torch.
        map1(s, l, "clamp", |x| {
            if x < lo {
                lo
            } else if x > hi {
                hi
            } else {
                x
            }
        })
    }

    fn bwd(
        &self,
        arg: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        let g = ClampGrad {
            lo: self.lo,
            hi: self.hi,
        };
        Ok(Some(
            arg.contiguous()?
                .apply_op2_no_bwd(&grad.contiguous()?, &g)?,
        ))
    }
}

/// `grad` where `lo ≤ x ≤ hi`, else 0, from `(x, grad)`.
struct ClampGrad {
    lo: f32,
    hi: f32,
}

impl CustomOp2 for ClampGrad {
    fn name(&self) -> &'static str {
        "clamp-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (lo, hi) = (self.lo, self.hi);
        map2((s1, l1), (s2, l2), "clamp-grad", |x, g| {
            if x >= lo && x <= hi {
                g
            } else {
                0.0
            }
        })
    }
}

/// `clamp(x, lo, hi)` with PyTorch 1.7's gradient: 1 where `lo ≤ x ≤ hi`
/// (bounds included), 0 outside.
pub fn clamp(x: &Tensor, lo: f32, hi: f32) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(Clamp { lo, hi })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accurate_to_a_few_ulp() {
        let mut worst = 0.0f64;
        let mut at = 0.0f32;
        let n = 400_000;
        for i in 0..=n {
            let x = -20.0 + 40.0 * i as f32 / n as f32;
            for x in [x, x * 1e-3, x * 1e-6] {
                let want = f64::from(x).tanh();
                let got = f64::from(tanh(x));
                let rel = if want == 0.0 {
                    got.abs()
                } else {
                    ((got - want) / want).abs()
                };
                if rel > worst {
                    worst = rel;
                    at = x;
                }
            }
        }
        assert!(worst < 6e-7, "max relative error {worst:e} at {at}");
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(30.0), 1.0);
        assert_eq!(tanh(-30.0), -1.0);
        assert_eq!(tanh(f32::INFINITY), 1.0);
        assert!(tanh(f32::NAN).is_nan());
    }

    #[test]
    fn gradient_is_one_minus_tanh_squared() {
        crate::process::check().unwrap();
        let x = candle_core::Var::from_slice(
            &[-2.0f32, -0.1, 0.0, 0.3, 1.5],
            5,
            &candle_core::Device::Cpu,
        )
        .unwrap();
        let y = tanh_tensor(x.as_tensor()).unwrap();
        let g = y.sum_all().unwrap().backward().unwrap();
        let gx = g.get(x.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        for (v, d) in [-2.0f64, -0.1, 0.0, 0.3, 1.5].iter().zip(gx) {
            let want = 1.0 - v.tanh() * v.tanh();
            assert!((want - f64::from(d)).abs() < 2e-6, "{v}: {d} vs {want}");
        }
    }
}
