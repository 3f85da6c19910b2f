//! A ring replay buffer of transitions (s, a, r, s', terminated), preallocated as flat f32 arrays.

use rand::Rng;
use serde::{Deserialize, Serialize};

/// Fixed-capacity storage; the oldest transition is overwritten when full. The arrays are
/// reserved for the full capacity up front and hold only stored rows (so checkpoints do too).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    action_dim: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    terminated: Vec<f32>,
}

/// One transition (s, a, r, s') to store.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    /// s.
    pub obs: &'a [f32],
    /// a.
    pub action: &'a [f32],
    /// r.
    pub reward: f32,
    /// s'.
    pub next_obs: &'a [f32],
    /// The episode terminated at s': targets do not bootstrap from it.
    pub terminated: bool,
}

/// A sampled minibatch, row-major, reused between samples.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// Rows in the batch.
    pub size: usize,
    /// s, `size x obs_dim`.
    pub obs: Vec<f32>,
    /// a, `size x action_dim`.
    pub actions: Vec<f32>,
    /// r.
    pub rewards: Vec<f32>,
    /// s'.
    pub next_obs: Vec<f32>,
    /// 1 where the episode terminated at s' (no bootstrap), 0 otherwise (also on time-limit truncation).
    pub terminated: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer for `capacity` transitions (memory is reserved now, touched when filled).
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize) -> ReplayBuffer {
        ReplayBuffer {
            capacity,
            obs_dim,
            action_dim,
            len: 0,
            next: 0,
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_obs: Vec::new(),
            terminated: Vec::new(),
        }
        .reserved()
    }

    /// (observation, action) dimensions.
    pub fn dims(&self) -> (usize, usize) {
        (self.obs_dim, self.action_dim)
    }

    /// Reserves memory for the full capacity (after construction or loading from a checkpoint).
    pub fn reserved(mut self) -> ReplayBuffer {
        let (c, o, a) = (self.capacity - self.len, self.obs_dim, self.action_dim);
        self.obs.reserve_exact(c * o);
        self.actions.reserve_exact(c * a);
        self.rewards.reserve_exact(c);
        self.next_obs.reserve_exact(c * o);
        self.terminated.reserve_exact(c);
        self
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one transition.
    pub fn push(&mut self, transition: Transition<'_>) {
        let Transition {
            obs,
            action,
            reward,
            next_obs,
            terminated,
        } = transition;
        let (i, o, a) = (self.next, self.obs_dim, self.action_dim);
        if self.len < self.capacity {
            self.obs.extend_from_slice(obs);
            self.actions.extend_from_slice(action);
            self.rewards.push(reward);
            self.next_obs.extend_from_slice(next_obs);
            self.terminated.push(f32::from(terminated));
            self.len += 1;
            self.next = self.len % self.capacity;
            return;
        }
        self.obs[i * o..(i + 1) * o].copy_from_slice(obs);
        self.actions[i * a..(i + 1) * a].copy_from_slice(action);
        self.rewards[i] = reward;
        self.next_obs[i * o..(i + 1) * o].copy_from_slice(next_obs);
        self.terminated[i] = f32::from(terminated);
        self.next = (self.next + 1) % self.capacity;
    }

    /// A full buffer of `capacity` random transitions (s, a, s' and r uniform in [-1, 1], none
    /// terminal), for benchmarks.
    pub fn random(
        capacity: usize,
        obs_dim: usize,
        action_dim: usize,
        rng: &mut impl Rng,
    ) -> ReplayBuffer {
        let mut buffer = ReplayBuffer::new(capacity, obs_dim, action_dim);
        fn v(n: usize, rng: &mut impl Rng) -> Vec<f32> {
            (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
        }
        for _ in 0..capacity {
            let (obs, action, next_obs) = (v(obs_dim, rng), v(action_dim, rng), v(obs_dim, rng));
            buffer.push(Transition {
                obs: &obs,
                action: &action,
                reward: rng.random_range(-1.0..1.0),
                next_obs: &next_obs,
                terminated: false,
            });
        }
        buffer
    }

    /// Draws `size` transitions uniformly with replacement into `batch`.
    pub fn sample(&self, size: usize, rng: &mut impl Rng, batch: &mut Batch) {
        assert!(!self.is_empty(), "sampling from an empty replay buffer");
        let (o, a) = (self.obs_dim, self.action_dim);
        batch.size = size;
        for v in [
            &mut batch.obs,
            &mut batch.actions,
            &mut batch.rewards,
            &mut batch.next_obs,
            &mut batch.terminated,
        ] {
            v.clear();
        }
        for _ in 0..size {
            let i = rng.random_range(0..self.len);
            batch.obs.extend_from_slice(&self.obs[i * o..(i + 1) * o]);
            batch
                .actions
                .extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            batch.rewards.push(self.rewards[i]);
            batch
                .next_obs
                .extend_from_slice(&self.next_obs[i * o..(i + 1) * o]);
            batch.terminated.push(self.terminated[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ring_overwrites_the_oldest_and_samples_stored_rows() {
        let mut buffer = ReplayBuffer::new(3, 1, 1);
        for i in 0..5 {
            let x = i as f32;
            buffer.push(Transition {
                obs: &[x],
                action: &[x],
                reward: x,
                next_obs: &[x + 1.0],
                terminated: i == 4,
            });
        }
        assert_eq!(buffer.len(), 3);
        let mut batch = Batch::default();
        buffer.sample(
            50,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(1),
            &mut batch,
        );
        for b in 0..50 {
            let x = batch.obs[b];
            assert!((2.0..=4.0).contains(&x), "{x} was overwritten");
            assert_eq!(
                (batch.actions[b], batch.rewards[b], batch.next_obs[b]),
                (x, x, x + 1.0)
            );
            assert_eq!(batch.terminated[b], f32::from(x == 4.0));
        }
    }
}
