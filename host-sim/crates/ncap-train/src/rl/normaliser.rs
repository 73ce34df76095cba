//! Tonic's `MeanStd` observation normaliser (SWIMMER.md §5, §7).
//!
//! Observations are *recorded* as they are acted on and folded into the
//! running statistics only when the agent updates (after each PPO segment,
//! after each batch of DDPG updates), so the networks see fixed statistics
//! during an update. The statistics are the pooled mean and mean of squares
//! of every recorded observation; `std = max(sqrt(max(E[x²] − E[x]², 0)), 0.01)`.
//! Initially mean 0 and std 1.
//!
//! Accumulators are f64 (Tonic's numpy arrays are float32; f64 sums lose
//! nothing over millions of steps); the mean and std the networks use are
//! f32, as in Tonic's torch parameters.

use serde::{Deserialize, Serialize};

use crate::policy::Normaliser;

/// Tonic's floor on the standard deviation.
pub const STD_FLOOR: f64 = 1e-2;

/// Running statistics plus the observations recorded since the last update.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeanStd {
    /// Observations folded in so far.
    pub count: u64,
    /// Their mean.
    pub mean: Vec<f64>,
    /// Their mean of squares.
    pub mean_sq: Vec<f64>,
    /// The standard deviation derived at the last update.
    pub std: Vec<f64>,
    /// Recorded since the last update: count, sums and sums of squares.
    pub new_count: u64,
    /// Sums of the recorded observations.
    pub new_sum: Vec<f64>,
    /// Sums of their squares.
    pub new_sum_sq: Vec<f64>,
}

impl MeanStd {
    /// Mean 0, std 1, for `dim` components.
    pub fn new(dim: usize) -> Self {
        MeanStd {
            count: 0,
            mean: vec![0.0; dim],
            mean_sq: vec![0.0; dim],
            std: vec![1.0; dim],
            new_count: 0,
            new_sum: vec![0.0; dim],
            new_sum_sq: vec![0.0; dim],
        }
    }

    /// Number of components.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Record one observation (as the network sees it: f32).
    pub fn record(&mut self, observation: &[f32]) {
        for ((s, q), &x) in self
            .new_sum
            .iter_mut()
            .zip(&mut self.new_sum_sq)
            .zip(observation)
        {
            let x = f64::from(x);
            *s += x;
            *q += x * x;
        }
        self.new_count += 1;
    }

    /// Fold the recorded observations into the statistics (Tonic's `update`).
    pub fn update(&mut self) {
        if self.new_count == 0 {
            return;
        }
        let total = self.count + self.new_count;
        let w_old = self.count as f64 / total as f64;
        let w_new = self.new_count as f64 / total as f64;
        let n = self.new_count as f64;
        for i in 0..self.dim() {
            self.mean[i] = w_old * self.mean[i] + w_new * (self.new_sum[i] / n);
            self.mean_sq[i] = w_old * self.mean_sq[i] + w_new * (self.new_sum_sq[i] / n);
            let var = (self.mean_sq[i] - self.mean[i] * self.mean[i]).max(0.0);
            self.std[i] = var.sqrt().max(STD_FLOOR);
        }
        self.count = total;
        self.new_count = 0;
        self.new_sum.iter_mut().for_each(|v| *v = 0.0);
        self.new_sum_sq.iter_mut().for_each(|v| *v = 0.0);
    }

    /// The statistics the networks apply, in f32.
    pub fn frozen(&self) -> Normaliser {
        Normaliser {
            mean: self.mean.iter().map(|&m| m as f32).collect(),
            std: self.std.iter().map(|&s| s as f32).collect(),
        }
    }

    /// Check a restored state: lengths agree, values are finite.
    pub fn validate(&self, dim: usize) -> Result<(), String> {
        let vecs = [
            &self.mean,
            &self.mean_sq,
            &self.std,
            &self.new_sum,
            &self.new_sum_sq,
        ];
        if vecs.iter().any(|v| v.len() != dim) {
            return Err(format!("normaliser vectors must have {dim} components"));
        }
        if vecs.iter().any(|v| v.iter().any(|x| !x.is_finite())) {
            return Err("normaliser values must be finite".into());
        }
        if self.std.iter().any(|&s| s < STD_FLOOR) {
            return Err(format!("normaliser std below the floor {STD_FLOOR}"));
        }
        Ok(())
    }
}

/// Normalise a row-major batch of observations with frozen statistics, in
/// f32 exactly as [`Normaliser::apply`] does for one observation.
pub fn normalise_batch(n: &Normaliser, observations: &[f32]) -> Vec<f32> {
    let dim = n.mean.len();
    observations
        .chunks_exact(dim)
        .flat_map(|row| row.iter().enumerate().map(|(i, &x)| n.apply(i, x)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_as_identity_and_pools_updates() {
        let mut m = MeanStd::new(2);
        assert_eq!(m.frozen().mean, vec![0.0, 0.0]);
        assert_eq!(m.frozen().std, vec![1.0, 1.0]);
        m.record(&[1.0, 10.0]);
        m.record(&[3.0, 10.0]);
        // Not applied until the update.
        assert_eq!(m.frozen().mean, vec![0.0, 0.0]);
        m.update();
        assert_eq!(m.mean, vec![2.0, 10.0]);
        // std of {1, 3} is 1; of {10, 10} is 0, floored at 0.01.
        assert_eq!(m.std, vec![1.0, STD_FLOOR]);
        // A second batch is pooled with the first by counts: {1, 3, 5, 7, 9, 11}.
        for x in [5.0, 7.0, 9.0, 11.0] {
            m.record(&[x, 10.0]);
        }
        m.update();
        assert_eq!(m.count, 6);
        assert!((m.mean[0] - 6.0).abs() < 1e-12);
        let var = [1.0f64, 3.0, 5.0, 7.0, 9.0, 11.0]
            .iter()
            .map(|x| (x - 6.0) * (x - 6.0))
            .sum::<f64>()
            / 6.0;
        assert!((m.std[0] - var.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn batch_normalisation_equals_the_policy_s() {
        let n = Normaliser {
            mean: vec![1.0, -2.0],
            std: vec![2.0, 0.5],
        };
        let out = normalise_batch(&n, &[3.0, -1.0, 1.0, -2.0]);
        assert_eq!(out, vec![1.0, 2.0, 0.0, 0.0]);
    }
}
