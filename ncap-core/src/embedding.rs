//! Appendix B: the swim-task circuit is a sparse 3-hidden-layer MLP.
//!
//! For `N` modules the network is an MLP with input `[q_0 … q_{N−1}, o^d, o^v]`
//! (raw joint angles in radians, then the oscillator outputs), hidden widths
//! `(2N + 2, 2N, 2N)` — **(12, 10, 10) at N = 5** — and `N` linear outputs:
//!
//! | layer    | units                                   | nonzero weights                                 |
//! |----------|-----------------------------------------|-------------------------------------------------|
//! | hidden 1 | `q^d_j, q^v_j` (j < N), `o^d, o^v`        | `±1/limit` from `q_j`; `1` from `o^d`, `o^v`    |
//! | hidden 2 | `b^d_i, b^v_i` (B-neurons)               | `w_osc` (head) or `w_prop` from module i−1      |
//! | hidden 3 | `m^d_i, m^v_i` (muscles)                 | `w_ipsi` same side, `w_contra` other side       |
//! | output   | `a_i`                                   | `+1` from `m^d_i`, `−1` from `m^v_i`            |
//!
//! All biases are zero. **Activation**: every hidden layer uses
//! `min(relu(z), 1)`, the circuit's clamp, which equals `relu(z) − relu(z − 1)`;
//! a plain-ReLU network therefore embeds it by doubling each hidden unit
//! (one copy with bias 0, one with bias −1, combined with weights +1/−1 in
//! the next layer). We keep the clamped form so the widths are the paper's.
//! The first layer multiplies by `1/limit` where the circuit divides by
//! `limit`, so the two agree to rounding (≈1e-7), not bit for bit.

use crate::error::Error;
use crate::observation::joint_limit;
use crate::synapse::activation;
use crate::weights::{Architecture, Side, Synapse, Weights};

/// A dense MLP with three hidden layers and fixed sizes, holding the NCAP
/// swim circuit's weights (see the module docs for the shape rules).
#[derive(Debug, Clone, PartialEq)]
pub struct MlpEmbedding<
    const IN: usize,
    const H1: usize,
    const H2: usize,
    const H3: usize,
    const OUT: usize,
> {
    w1: [[f32; IN]; H1],
    w2: [[f32; H1]; H2],
    w3: [[f32; H2]; H3],
    w4: [[f32; H3]; OUT],
    b1: [f32; H1],
    b2: [f32; H2],
    b3: [f32; H3],
    b4: [f32; OUT],
}

/// The paper's N = 5 embedding: 7 inputs, hidden (12, 10, 10), 5 outputs.
pub type SwimMlp5 = MlpEmbedding<7, 12, 10, 10, 5>;

impl<const IN: usize, const H1: usize, const H2: usize, const H3: usize, const OUT: usize>
    MlpEmbedding<IN, H1, H2, H3, OUT>
{
    const SHAPE_OK: () = assert!(
        IN == OUT + 2 && H1 == 2 * OUT + 2 && H2 == 2 * OUT && H3 == 2 * OUT && OUT >= 1,
        "an N-module embedding is MlpEmbedding<N + 2, 2N + 2, 2N, 2N, N>"
    );

    /// Embed swim-task weights (no turn or speed inputs; any sharing and sign
    /// setting) with `OUT` modules. Fails with [`Error::Architecture`] if the
    /// weights have another module count or the turn/speed inputs switched on.
    pub fn from_weights<const CAP: usize>(weights: &Weights<CAP>) -> Result<Self, Error> {
        let () = Self::SHAPE_OK;
        let arch: Architecture = weights.architecture();
        if weights.modules() != OUT || arch.turn || arch.speed {
            return Err(Error::Architecture);
        }
        let n = OUT;
        let mut m = MlpEmbedding {
            w1: [[0.0; IN]; H1],
            w2: [[0.0; H1]; H2],
            w3: [[0.0; H2]; H3],
            w4: [[0.0; H3]; OUT],
            b1: [0.0; H1],
            b2: [0.0; H2],
            b3: [0.0; H3],
            b4: [0.0; OUT],
        };
        let inv_limit = 1.0 / joint_limit(n);
        let get = |s, i, side| weights.synapse_weight(s, i, side).unwrap_or(0.0);
        for j in 0..n {
            m.w1[2 * j][j] = inv_limit;
            m.w1[2 * j + 1][j] = -inv_limit;
        }
        m.w1[2 * n][n] = 1.0;
        m.w1[2 * n + 1][n + 1] = 1.0;
        for i in 0..n {
            let (d, v) = (2 * i, 2 * i + 1);
            if i == 0 {
                m.w2[d][2 * n] = get(Synapse::Osc, 0, Side::Dorsal);
                m.w2[v][2 * n + 1] = get(Synapse::Osc, 0, Side::Ventral);
            } else {
                m.w2[d][2 * (i - 1)] = get(Synapse::Prop, i, Side::Dorsal);
                m.w2[v][2 * (i - 1) + 1] = get(Synapse::Prop, i, Side::Ventral);
            }
            m.w3[d][d] = get(Synapse::Ipsi, i, Side::Dorsal);
            m.w3[d][v] = get(Synapse::Contra, i, Side::Dorsal);
            m.w3[v][v] = get(Synapse::Ipsi, i, Side::Ventral);
            m.w3[v][d] = get(Synapse::Contra, i, Side::Ventral);
            m.w4[i][d] = 1.0;
            m.w4[i][v] = -1.0;
        }
        Ok(m)
    }

    /// The forward pass: `input = [q_0 … q_{N−1}, o^d, o^v]` to `N` actions.
    pub fn forward(&self, input: &[f32; IN]) -> [f32; OUT] {
        let h1 = dense(&self.w1, &self.b1, input, true);
        let h2 = dense(&self.w2, &self.b2, &h1, true);
        let h3 = dense(&self.w3, &self.b3, &h2, true);
        dense(&self.w4, &self.b4, &h3, false)
    }

    /// `(nonzero, total)` weight counts, biases included: how sparse the circuit is.
    pub fn sparsity(&self) -> (usize, usize) {
        let mut nonzero = 0;
        let mut count = |xs: &[f32]| {
            nonzero += xs.iter().filter(|&&x| x != 0.0).count();
        };
        self.w1.iter().for_each(|r| count(r));
        self.w2.iter().for_each(|r| count(r));
        self.w3.iter().for_each(|r| count(r));
        self.w4.iter().for_each(|r| count(r));
        count(&self.b1);
        count(&self.b2);
        count(&self.b3);
        count(&self.b4);
        let total = H1 * (IN + 1) + H2 * (H1 + 1) + H3 * (H2 + 1) + OUT * (H3 + 1);
        (nonzero, total)
    }
}

/// `y = act(W x + b)` with the clamped activation, or linear.
fn dense<const I: usize, const O: usize>(
    w: &[[f32; I]; O],
    b: &[f32; O],
    x: &[f32; I],
    clamp: bool,
) -> [f32; O] {
    let mut y = [0.0; O];
    for ((yo, row), bias) in y.iter_mut().zip(w).zip(b) {
        let z = row.iter().zip(x).fold(*bias, |acc, (wi, xi)| acc + wi * xi);
        *yo = if clamp { activation(z) } else { z };
    }
    y
}
