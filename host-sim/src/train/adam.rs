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

    /// One step that *increases* the objective whose gradient estimate is
    /// `ascent` (ES maximises return): Adam minimises `−objective`, whose
    /// gradient is `−ascent + weight_decay · θ`.
    pub fn ascend(&mut self, theta: &mut [f32], ascent: &[f32]) {
        self.t += 1;
        let (b1, b2) = (self.beta1 as f32, self.beta2 as f32);
        let bias1 = 1.0 - self.beta1.powi(self.t as i32);
        let bias2 = 1.0 - self.beta2.powi(self.t as i32);
        let step = (self.lr / bias1) as f32;
        let bias2_sqrt = bias2.sqrt() as f32;
        let (wd, eps) = (self.weight_decay as f32, self.eps as f32);
        for (((p, g), m), v) in theta
            .iter_mut()
            .zip(ascent)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            let grad = -g + wd * *p;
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
    fn weight_decay_pulls_toward_zero() {
        let mut a = Adam::new(1, 0.01, 0.5);
        let mut theta = [2.0f32];
        a.ascend(&mut theta, &[0.0]);
        assert!(theta[0] < 2.0);
    }
}
