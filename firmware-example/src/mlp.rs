//! An MLP(64, 64) policy forward pass, for contrast with NCAP on the same MCU:
//! 23 observations (the paper's MLP input at N = 5), tanh hidden layers,
//! tanh output, f32 and `libm::tanhf` as on the host. Its 6 021 weights are
//! generated at compile time into flash, where a deployed network would sit.

/// Observations (5 joint angles + 6 bodies × 3 velocities).
pub const INPUTS: usize = 23;
/// Hidden width.
pub const HIDDEN: usize = 64;
/// Actions.
pub const OUTPUTS: usize = 5;
/// Parameter count: (23·64 + 64) + (64·64 + 64) + (64·5 + 5).
pub const PARAMS: usize =
    INPUTS * HIDDEN + HIDDEN + HIDDEN * HIDDEN + HIDDEN + HIDDEN * OUTPUTS + OUTPUTS;

const fn splitmix(state: u64) -> (u64, u64) {
    let s = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (s, z ^ (z >> 31))
}

const fn generate() -> [f32; PARAMS] {
    let mut out = [0.0f32; PARAMS];
    let mut state = 42u64;
    let mut i = 0;
    while i < PARAMS {
        let (s, r) = splitmix(state);
        state = s;
        // Uniform in about ±0.125 (PyTorch's 1/sqrt(64) bound).
        out[i] = ((r >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.25;
        i += 1;
    }
    out
}

/// The weights, in flash.
pub static PARAMS_FLASH: [f32; PARAMS] = generate();

fn layer<const I: usize, const O: usize>(params: &[f32], x: &[f32; I], y: &mut [f32; O]) -> usize {
    let (w, rest) = params.split_at(params.len().min(I * O));
    let b = rest.get(..O).unwrap_or(&[]);
    for ((out, row), bias) in y.iter_mut().zip(w.chunks_exact(I)).zip(b) {
        let z = row.iter().zip(x).fold(*bias, |acc, (wi, xi)| acc + wi * xi);
        *out = libm::tanhf(z);
    }
    I * O + O
}

/// One forward pass.
pub fn forward(obs: &[f32; INPUTS], actions: &mut [f32; OUTPUTS]) {
    let mut h1 = [0.0f32; HIDDEN];
    let mut h2 = [0.0f32; HIDDEN];
    let p: &[f32] = &PARAMS_FLASH;
    let used = layer(p, obs, &mut h1);
    let p = p.get(used..).unwrap_or(&[]);
    let used = layer(p, &h1, &mut h2);
    let p = p.get(used..).unwrap_or(&[]);
    layer(p, &h2, actions);
}
