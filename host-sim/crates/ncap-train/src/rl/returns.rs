//! λ-returns and advantages over a PPO segment (GAE, Schulman et al. 2016),
//! in Tonic's formulation (SWIMMER.md §7):
//!
//! ```text
//! R_T-1 bootstraps from V(s'_T-1);  for t = T-1 … 0:
//!   b_t = (1 − λ)·V(s'_t) + λ·R_t+1          (mix one-step value and the longer return)
//!   b_t = V(s'_t)            if the episode was reset after t (time limit)
//!   b_t = 0                  if t was terminal (the simulation failed)
//!   R_t = r_t + γ·b_t
//! ```
//! The advantage is `R_t − V(s_t)`, normalised over the segment to mean 0 and
//! standard deviation 1 (unless the deviation is 0). Reaching the time limit
//! is a reset, not a termination: its value is bootstrapped.

/// λ-returns for one segment; every slice has the segment's length.
/// `resets[t]`: the episode ended after step `t` (time limit or failure);
/// `terminations[t]`: it ended in a state with no future (failure only).
pub fn lambda_returns(
    values: &[f64],
    next_values: &[f64],
    rewards: &[f64],
    resets: &[bool],
    terminations: &[bool],
    discount: f64,
    trace_decay: f64,
) -> Vec<f64> {
    let n = rewards.len();
    debug_assert!(
        values.len() == n && next_values.len() == n && resets.len() == n && terminations.len() == n
    );
    let mut returns = vec![0.0; n];
    let mut last = next_values.last().copied().unwrap_or(0.0);
    for t in (0..n).rev() {
        let mut bootstrap = if resets[t] {
            next_values[t]
        } else {
            (1.0 - trace_decay) * next_values[t] + trace_decay * last
        };
        if terminations[t] {
            bootstrap = 0.0;
        }
        last = rewards[t] + discount * bootstrap;
        returns[t] = last;
    }
    returns
}

/// `R − V`, normalised to mean 0 and (population) std 1 when the std is not 0.
pub fn normalised_advantages(returns: &[f64], values: &[f64]) -> Vec<f64> {
    let adv: Vec<f64> = returns.iter().zip(values).map(|(r, v)| r - v).collect();
    let n = adv.len().max(1) as f64;
    let mean = adv.iter().sum::<f64>() / n;
    let std = (adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / n).sqrt();
    if std == 0.0 {
        adv
    } else {
        adv.iter().map(|a| (a - mean) / std).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4-step segment worked by hand: γ = 0.5, λ = 0.5, a time-limit reset
    /// after step 1, values V(s) = 0 everywhere except as given.
    #[test]
    fn hand_worked_segment() {
        let values = [0.0; 4];
        let next_values = [2.0, 4.0, 6.0, 8.0];
        let rewards = [1.0, 1.0, 1.0, 1.0];
        let resets = [false, true, false, false];
        let terms = [false; 4];
        let r = lambda_returns(&values, &next_values, &rewards, &resets, &terms, 0.5, 0.5);
        // t = 3: last = V(s'_3) = 8; b = 0.5·8 + 0.5·8 = 8; R = 1 + 4 = 5.
        // t = 2: b = 0.5·6 + 0.5·5 = 5.5; R = 1 + 2.75 = 3.75.
        // t = 1: reset: b = V(s'_1) = 4; R = 1 + 2 = 3.
        // t = 0: b = 0.5·2 + 0.5·3 = 2.5; R = 1 + 1.25 = 2.25.
        assert_eq!(r, vec![2.25, 3.0, 3.75, 5.0]);
        // A termination cuts the bootstrap entirely.
        let terms = [false, false, false, true];
        let r = lambda_returns(&values, &next_values, &rewards, &resets, &terms, 0.5, 0.5);
        assert_eq!(r[3], 1.0);
        assert_eq!(r[2], 1.0 + 0.5 * (0.5 * 6.0 + 0.5 * 1.0));
    }

    /// λ = 1 without resets is the discounted Monte-Carlo return plus the
    /// discounted bootstrap; λ = 0 is the one-step TD target.
    #[test]
    fn limits_of_lambda() {
        let values = [0.0; 3];
        let next_values = [1.0, 2.0, 3.0];
        let rewards = [1.0, 2.0, 4.0];
        let no = [false; 3];
        let r1 = lambda_returns(&values, &next_values, &rewards, &no, &no, 0.9, 1.0);
        assert!((r1[0] - (1.0 + 0.9 * 2.0 + 0.81 * 4.0 + 0.729 * 3.0)).abs() < 1e-12);
        let r0 = lambda_returns(&values, &next_values, &rewards, &no, &no, 0.9, 0.0);
        assert_eq!(r0, vec![1.0 + 0.9, 2.0 + 1.8, 4.0 + 2.7]);
    }

    #[test]
    fn advantages_are_standardised() {
        let a = normalised_advantages(&[1.0, 2.0, 3.0], &[0.0, 0.0, 0.0]);
        let mean: f64 = a.iter().sum::<f64>() / 3.0;
        let var: f64 = a.iter().map(|x| x * x).sum::<f64>() / 3.0;
        assert!(mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-12);
        // Constant advantages stay as they are (std 0).
        assert_eq!(
            normalised_advantages(&[2.0, 2.0], &[1.0, 1.0]),
            vec![1.0, 1.0]
        );
    }
}
