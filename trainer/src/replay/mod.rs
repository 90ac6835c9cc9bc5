//! Episode replay: a FIFO of the last `capacity` episodes, sampled in seeded batches.

mod episode;

pub use episode::Episode;

use std::collections::VecDeque;

use rand::Rng;

/// The last `capacity` complete episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    episodes: VecDeque<Episode>,
}

impl ReplayBuffer {
    /// An empty buffer keeping at most `capacity` episodes (at least 1).
    pub fn new(capacity: usize) -> Self {
        ReplayBuffer {
            capacity: capacity.max(1),
            episodes: VecDeque::with_capacity(capacity.clamp(1, 1 << 16)),
        }
    }

    /// Most episodes kept.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Episodes held.
    pub fn len(&self) -> usize {
        self.episodes.len()
    }

    /// Whether the buffer is empty.
    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }

    /// Adds an episode, dropping the oldest when full.
    pub fn push(&mut self, episode: Episode) {
        if self.episodes.len() == self.capacity {
            self.episodes.pop_front();
        }
        self.episodes.push_back(episode);
    }

    /// Episodes oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Episode> {
        self.episodes.iter()
    }

    /// `batch` distinct episodes drawn uniformly (as PyMARL: without replacement), or `None`
    /// when fewer are stored.
    pub fn sample<'a, R: Rng>(&'a self, batch: usize, rng: &mut R) -> Option<Vec<&'a Episode>> {
        if batch > self.episodes.len() {
            return None;
        }
        let picked = rand::seq::index::sample(rng, self.episodes.len(), batch);
        Some(picked.iter().map(|i| &self.episodes[i]).collect())
    }

    /// `batch` chunks of at most `chunk_steps` consecutive steps: distinct episodes drawn
    /// uniformly (as [`ReplayBuffer::sample`]), each cut at a uniformly drawn start step.
    /// `None` when fewer than `batch` episodes are stored.
    pub fn sample_chunks<R: Rng>(
        &self,
        batch: usize,
        chunk_steps: usize,
        rng: &mut R,
    ) -> Option<Vec<Episode>> {
        let picked = self.sample(batch, rng)?;
        Some(
            picked
                .into_iter()
                .map(|ep| {
                    let start = rng.random_range(0..ep.n_steps().max(1));
                    ep.window(start, chunk_steps.max(1))
                })
                .collect(),
        )
    }

    /// Approximate bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.episodes.iter().map(Episode::heap_bytes).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn tagged(tag: f32) -> Episode {
        let mut ep = Episode::new(1, 1);
        ep.push_frame(&[dsrnet_runtime::Features::default()], &[tag], &[true]);
        ep
    }

    #[test]
    fn fifo_and_seeded_sampling() {
        let mut buf = ReplayBuffer::new(3);
        for k in 0..5 {
            buf.push(tagged(k as f32));
        }
        let tags: Vec<f32> = buf.iter().map(|e| e.global[0]).collect();
        assert_eq!(tags, [2.0, 3.0, 4.0]);
        assert!(buf.sample(4, &mut ChaCha8Rng::seed_from_u64(0)).is_none());
        let a: Vec<f32> = buf
            .sample(2, &mut ChaCha8Rng::seed_from_u64(7))
            .unwrap()
            .iter()
            .map(|e| e.global[0])
            .collect();
        let b: Vec<f32> = buf
            .sample(2, &mut ChaCha8Rng::seed_from_u64(7))
            .unwrap()
            .iter()
            .map(|e| e.global[0])
            .collect();
        assert_eq!(a, b);
        assert_ne!(a[0], a[1]);
    }
}
