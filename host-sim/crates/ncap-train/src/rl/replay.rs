//! DDPG's replay buffer (Tonic's `Buffer`, SWIMMER.md §7): the last
//! `capacity` transitions in a ring, sampled uniformly with replacement.
//! Transitions are stored as the networks read them (f32), with the
//! discount `γ·(1 − terminal)` of each.

use rand::RngExt;

/// One transition.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionRef<'a> {
    /// The observation acted on.
    pub observation: &'a [f32],
    /// The action taken.
    pub action: &'a [f32],
    /// The reward.
    pub reward: f32,
    /// The next observation.
    pub next_observation: &'a [f32],
    /// `γ`, or 0 after a terminal step.
    pub discount: f32,
}

/// A sampled batch, row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// `(B, D)`.
    pub observations: Vec<f32>,
    /// `(B, N)`.
    pub actions: Vec<f32>,
    /// `(B,)`.
    pub rewards: Vec<f32>,
    /// `(B, D)`.
    pub next_observations: Vec<f32>,
    /// `(B,)`.
    pub discounts: Vec<f32>,
}

/// The ring buffer.
#[derive(Debug, Clone)]
pub struct Replay {
    capacity: usize,
    dim: usize,
    joints: usize,
    observations: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_observations: Vec<f32>,
    discounts: Vec<f32>,
    /// Slot of the next write.
    index: usize,
    /// Transitions held.
    len: usize,
}

impl Replay {
    /// An empty buffer for `capacity` transitions of `dim`-value observations
    /// and `joints`-value actions. Memory grows as it fills.
    pub fn new(capacity: usize, dim: usize, joints: usize) -> Self {
        Replay {
            capacity,
            dim,
            joints,
            observations: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_observations: Vec::new(),
            discounts: Vec::new(),
            index: 0,
            len: 0,
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Store a transition, overwriting the oldest when full.
    pub fn push(&mut self, t: &TransitionRef<'_>) {
        debug_assert!(t.observation.len() == self.dim && t.action.len() == self.joints);
        if self.len < self.capacity {
            self.observations.extend_from_slice(t.observation);
            self.actions.extend_from_slice(t.action);
            self.rewards.push(t.reward);
            self.next_observations.extend_from_slice(t.next_observation);
            self.discounts.push(t.discount);
            self.len += 1;
        } else {
            let (i, d, n) = (self.index, self.dim, self.joints);
            self.observations[i * d..(i + 1) * d].copy_from_slice(t.observation);
            self.actions[i * n..(i + 1) * n].copy_from_slice(t.action);
            self.rewards[i] = t.reward;
            self.next_observations[i * d..(i + 1) * d].copy_from_slice(t.next_observation);
            self.discounts[i] = t.discount;
        }
        self.index = (self.index + 1) % self.capacity;
    }

    /// `size` transitions drawn uniformly with replacement (Tonic's
    /// `randint(size, batch)`), from `rng`.
    pub fn sample(&self, size: usize, rng: &mut impl rand::Rng) -> Batch {
        let (d, n) = (self.dim, self.joints);
        let mut b = Batch {
            observations: Vec::with_capacity(size * d),
            actions: Vec::with_capacity(size * n),
            rewards: Vec::with_capacity(size),
            next_observations: Vec::with_capacity(size * d),
            discounts: Vec::with_capacity(size),
        };
        for _ in 0..size {
            let i = rng.random_range(0..self.len.max(1));
            b.observations
                .extend_from_slice(&self.observations[i * d..(i + 1) * d]);
            b.actions
                .extend_from_slice(&self.actions[i * n..(i + 1) * n]);
            b.rewards.push(self.rewards[i]);
            b.next_observations
                .extend_from_slice(&self.next_observations[i * d..(i + 1) * d]);
            b.discounts.push(self.discounts[i]);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn t(v: f32) -> ([f32; 2], [f32; 1], [f32; 2]) {
        ([v, -v], [v * 0.1], [v + 1.0, -v - 1.0])
    }

    #[test]
    fn ring_keeps_the_newest_and_samples_uniformly() {
        let mut r = Replay::new(4, 2, 1);
        for k in 0..6 {
            let (o, a, n) = t(k as f32);
            r.push(&TransitionRef {
                observation: &o,
                action: &a,
                reward: k as f32,
                next_observation: &n,
                discount: 0.99,
            });
        }
        assert_eq!(r.len(), 4);
        // Transitions 0 and 1 were overwritten by 4 and 5.
        let mut held: Vec<f32> = r.rewards.clone();
        held.sort_by(f32::total_cmp);
        assert_eq!(held, vec![2.0, 3.0, 4.0, 5.0]);
        // Every sampled row is one stored transition, fields kept together.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let b = r.sample(4000, &mut rng);
        let mut counts = [0usize; 6];
        for k in 0..4000 {
            let v = b.rewards[k];
            assert_eq!(b.observations[2 * k], v);
            assert_eq!(b.next_observations[2 * k], v + 1.0);
            assert_eq!(b.actions[k], v * 0.1);
            counts[v as usize] += 1;
        }
        assert_eq!(&counts[..2], &[0, 0]);
        // Uniform over the 4 held: each near 1000 (binomial sd ≈ 27).
        for c in &counts[2..] {
            assert!((880..1120).contains(c), "{counts:?}");
        }
        // Same generator state, same batch.
        let b2 = r.sample(4000, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1));
        assert_eq!(b, b2);
    }
}
