//! The distillation dataset: (features, teacher Q-values) pairs, bounded by reservoir
//! sampling.
//!
//! DAgger aggregates every round's data. With a bounded store, a reservoir (Vitter's
//! Algorithm R) keeps a uniform sample of *everything collected so far*, so early
//! teacher-flown rounds and late student-flown rounds stay represented in proportion to how
//! much of each was collected; a FIFO would instead forget the teacher's own trajectories,
//! which is the opposite of what aggregation is for. A sample is ~0.7 KiB (fixed-capacity
//! [`Features`]), so the default 200,000 samples take ~140 MiB.
//!
//! Held-out samples (for the agreement metric) are chosen per *episode*, not per sample:
//! consecutive steps of one episode are nearly identical, and splitting them would let the
//! held-out figure measure memorisation. The split is stratified by swarm size and
//! deterministic: of the episodes at each N, episode `c` (counting from 0) is held out when
//! `⌊(c + 1)·f⌋ > ⌊c·f⌋`, so every N holds out its share `f` as soon as it has `1/f` episodes
//! (a random per-episode draw left whole swarm sizes without held-out data in short runs).

use dsrnet_runtime::{Features, N_ACTIONS};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One UAV at one step: what it saw and what the teacher thought of each action.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The runtime's features of the UAV's observation.
    pub features: Features,
    /// The teacher's Q-values on exactly these features.
    pub q_teacher: [f32; N_ACTIONS],
    /// Swarm size of the episode it came from (for per-N figures).
    pub n_uavs: u16,
}

/// A bounded uniform sample of a stream (Algorithm R).
#[derive(Clone, Debug)]
pub struct Reservoir<T> {
    items: Vec<T>,
    capacity: usize,
    seen: u64,
}

impl<T> Reservoir<T> {
    /// An empty reservoir keeping at most `capacity` items.
    pub fn new(capacity: usize) -> Self {
        Reservoir {
            items: Vec::new(),
            capacity,
            seen: 0,
        }
    }

    /// Offers one item: kept with probability `capacity / seen`, replacing a uniformly
    /// chosen one once full.
    pub fn offer<R: Rng>(&mut self, item: T, rng: &mut R) {
        self.seen += 1;
        if self.items.len() < self.capacity {
            self.items.push(item);
        } else if self.capacity > 0 {
            let j = rng.random_range(0..self.seen);
            if j < self.capacity as u64 {
                self.items[j as usize] = item;
            }
        }
    }

    /// The items kept.
    pub fn items(&self) -> &[T] {
        &self.items
    }

    /// Items offered so far.
    pub fn seen(&self) -> u64 {
        self.seen
    }

    /// Items kept.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// Training and held-out samples, each a reservoir.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Samples the student trains on.
    pub train: Reservoir<Sample>,
    /// Samples of held-out episodes, for the agreement metric only.
    pub holdout: Reservoir<Sample>,
    holdout_fraction: f64,
    /// Episodes added so far per swarm size (for the stratified split).
    episodes_per_n: std::collections::BTreeMap<u16, u64>,
    rng: ChaCha8Rng,
}

impl Dataset {
    /// An empty dataset of `capacity` training samples (plus up to
    /// `capacity · holdout_fraction` held-out ones); `rng` drives the reservoirs.
    pub fn new(capacity: usize, holdout_fraction: f64, rng: ChaCha8Rng) -> Self {
        let holdout_capacity = ((capacity as f64) * holdout_fraction).ceil() as usize;
        Dataset {
            train: Reservoir::new(capacity),
            holdout: Reservoir::new(holdout_capacity.max(1)),
            holdout_fraction,
            episodes_per_n: Default::default(),
            rng,
        }
    }

    /// Adds one episode's samples (all of one swarm size), all to the training set or all to
    /// the held-out set.
    pub fn add_episode(&mut self, samples: Vec<Sample>) {
        if samples.is_empty() {
            return;
        }
        let count = self.episodes_per_n.entry(samples[0].n_uavs).or_insert(0);
        let c = *count as f64;
        *count += 1;
        let f = self.holdout_fraction;
        let held_out = ((c + 1.0) * f).floor() > (c * f).floor();
        let target = if held_out {
            &mut self.holdout
        } else {
            &mut self.train
        };
        for s in samples {
            target.offer(s, &mut self.rng);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn reservoir_is_bounded_and_roughly_uniform() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut counts = [0u32; 10];
        for _ in 0..2000 {
            let mut r = Reservoir::new(10);
            for i in 0..100u32 {
                r.offer(i, &mut rng);
            }
            assert_eq!((r.len(), r.seen()), (10, 100));
            for &i in r.items() {
                counts[(i / 10) as usize] += 1;
            }
        }
        // Each decile of the stream should hold ~10% of 20,000 kept items.
        for c in counts {
            assert!((1700..2300).contains(&c), "{counts:?}");
        }
    }

    #[test]
    fn holdout_is_stratified_by_swarm_size() {
        let mut d = Dataset::new(1000, 0.25, ChaCha8Rng::seed_from_u64(2));
        let episode = |n: u16| {
            vec![Sample {
                features: Features::default(),
                q_teacher: [0.0; N_ACTIONS],
                n_uavs: n,
            }]
        };
        for _ in 0..8 {
            d.add_episode(episode(2));
            d.add_episode(episode(32));
        }
        let held: Vec<u16> = d.holdout.items().iter().map(|s| s.n_uavs).collect();
        assert_eq!(held.iter().filter(|&&n| n == 2).count(), 2, "{held:?}");
        assert_eq!(held.iter().filter(|&&n| n == 32).count(), 2, "{held:?}");
        assert_eq!(d.train.len(), 12);
    }
}
