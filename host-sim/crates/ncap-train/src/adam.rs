//! Adam (Kingma & Ba 2015) with L2 weight decay added to the gradient, as
//! `torch.optim.Adam(weight_decay=…)` does, in f32 like PyTorch's default.

use serde::{Deserialize, Serialize};

/// Optimiser state; serialisable so a checkpoint resumes exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// L2 weight decay.
    pub weight_decay: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator offset.
    pub eps: f64,
    /// Steps taken.
    pub t: u64,
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
}

impl Adam {
    /// Fresh state for `dim` parameters, PyTorch's default betas and eps.
    pub fn new(dim: usize, lr: f64, weight_decay: f64) -> Self {
        Adam {
            lr,
            weight_decay,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            t: 0,
            m: vec![0.0; dim],
            v: vec![0.0; dim],
        }
    }

    /// Whether this state can be the optimiser of `dim` parameters with the
    /// run's settings: moments of that size and finite (the second ones
    /// non-negative), the run's learning rate and decay, PyTorch's betas
    /// and eps. For checkpoints: the error says what disagrees.
    pub fn check(&self, dim: usize, lr: f64, weight_decay: f64) -> Result<(), String> {
        if self.m.len() != dim || self.v.len() != dim {
            return Err(format!(
                "{} first and {} second moments for {dim} parameters",
                self.m.len(),
                self.v.len()
            ));
        }
        if !self.m.iter().all(|x| x.is_finite())
            || !self.v.iter().all(|x| x.is_finite() && *x >= 0.0)
        {
            return Err("moments that are not finite (or negative second moments)".into());
        }
        let fresh = Adam::new(0, lr, weight_decay);
        if (self.lr, self.weight_decay, self.beta1, self.beta2, self.eps)
            != (
                fresh.lr,
                fresh.weight_decay,
                fresh.beta1,
                fresh.beta2,
                fresh.eps,
            )
        {
            return Err(format!(
                "settings lr {} / decay {} / betas ({}, {}) / eps {} differ from the run's lr {lr} / decay {weight_decay}",
                self.lr, self.weight_decay, self.beta1, self.beta2, self.eps
            ));
        }
        Ok(())
    }

    /// One step that *increases* the objective whose gradient estimate is
    /// `ascent` (ES maximises return): Adam minimises `−objective`, whose
    /// gradient is `−ascent + weight_decay · θ`.
    pub fn ascend(&mut self, theta: &mut [f32], ascent: &[f32]) {
        self.step(theta, ascent, -1.0);
    }

    /// One step that *decreases* a loss whose gradient is `gradient` (PPO
    /// and DDPG): `torch.optim.Adam.step()` after `loss.backward()`.
    pub fn descend(&mut self, theta: &mut [f32], gradient: &[f32]) {
        self.step(theta, gradient, 1.0);
    }

    /// PyTorch's Adam update on the loss gradient `sign · g + wd · θ`, in f32.
    fn step(&mut self, theta: &mut [f32], g: &[f32], sign: f32) {
        self.t += 1;
        let (b1, b2) = (self.beta1 as f32, self.beta2 as f32);
        let bias1 = 1.0 - self.beta1.powi(self.t as i32);
        let bias2 = 1.0 - self.beta2.powi(self.t as i32);
        let step = (self.lr / bias1) as f32;
        let bias2_sqrt = bias2.sqrt() as f32;
        let (wd, eps) = (self.weight_decay as f32, self.eps as f32);
        for (((p, g), m), v) in theta.iter_mut().zip(g).zip(&mut self.m).zip(&mut self.v) {
            let grad = sign * g + wd * *p;
            *m = b1 * *m + (1.0 - b1) * grad;
            *v = b2 * *v + (1.0 - b2) * grad * grad;
            let denom = v.sqrt() / bias2_sqrt + eps;
            *p -= step * *m / denom;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_by_lr_in_the_ascent_direction() {
        // With bias correction the first Adam step is lr * sign(gradient).
        let mut a = Adam::new(2, 0.01, 0.0);
        let mut theta = [1.0f32, -1.0];
        a.ascend(&mut theta, &[0.5, -0.25]);
        assert!((theta[0] - 1.01).abs() < 1e-6, "{}", theta[0]);
        assert!((theta[1] + 1.01).abs() < 1e-6, "{}", theta[1]);
    }

    #[test]
    fn descent_mirrors_ascent() {
        let (mut a, mut b) = (Adam::new(2, 0.01, 0.0), Adam::new(2, 0.01, 0.0));
        let (mut x, mut y) = ([0.3f32, -0.7], [0.3f32, -0.7]);
        for k in 0..5 {
            let g = [0.5 - k as f32 * 0.1, 0.25 * k as f32];
            a.ascend(&mut x, &g);
            b.descend(&mut y, &[-g[0], -g[1]]);
        }
        assert_eq!(x, y);
    }

    /// Three steps of `torch.optim.Adam(lr=0.1)` on the loss `x²` from x = 1,
    /// worked by hand in f64: the gradient is 2x.
    #[test]
    fn matches_pytorch_on_a_parabola() {
        let mut a = Adam::new(1, 0.1, 0.0);
        let mut x = [1.0f32];
        let (mut m, mut v, mut xr) = (0.0f64, 0.0f64, 1.0f64);
        for t in 1..=3 {
            let g = 2.0 * xr;
            m = 0.9 * m + 0.1 * g;
            v = 0.999 * v + 0.001 * g * g;
            let denom = v.sqrt() / (1.0 - 0.999f64.powi(t)).sqrt() + 1e-8;
            xr -= 0.1 / (1.0 - 0.9f64.powi(t)) * m / denom;
            let grad = [2.0 * x[0]];
            a.descend(&mut x, &grad);
            // f32 state against an f64 reference: agreement to f32 rounding.
            assert!(
                (f64::from(x[0]) - xr).abs() < 1e-5,
                "step {t}: {} vs {xr}",
                x[0]
            );
        }
    }

    #[test]
    fn weight_decay_pulls_toward_zero() {
        let mut a = Adam::new(1, 0.01, 0.5);
        let mut theta = [2.0f32];
        a.ascend(&mut theta, &[0.0]);
        assert!(theta[0] < 2.0);
    }
}
