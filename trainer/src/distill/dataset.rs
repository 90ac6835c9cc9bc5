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
//! Optionally the capacity is split evenly over the swarm sizes, one reservoir per size
//! ([`Dataset::per_size`]). A step at N = 32 yields 16× the samples of a step at N = 2, so a
//! shared reservoir holds mostly large swarms (N = 2 had 3% of the first pipeline's set) and
//! the student trains least where the teacher is best.
//!
//! Held-out samples (for the agreement metric) are chosen per *episode*, not per sample:
//! consecutive steps of one episode are nearly identical, and splitting them would let the
//! held-out figure measure memorisation. The split is stratified by swarm size and
//! deterministic: of the episodes at each N, episode `c` (counting from 0) is held out when
//! `⌊(c + 1)·f⌋ > ⌊c·f⌋`, so every N holds out its share `f` as soon as it has `1/f` episodes
//! (a random per-episode draw left whole swarm sizes without held-out data in short runs).

use dsrnet_runtime::{ActionSet, Features, MAX_ACTIONS};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One UAV at one step: what it saw and what the teacher thought of each action.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The runtime's features of the UAV's observation.
    pub features: Features,
    /// The teacher's Q-values on exactly these features, in the first
    /// `action_set.len()` entries (the rest zero): [`Sample::teacher_q`].
    pub q_teacher: [f32; MAX_ACTIONS],
    /// The teacher's action set, which is the student's too.
    pub action_set: ActionSet,
    /// Swarm size of the episode it came from (for per-N figures).
    pub n_uavs: u16,
}

impl Sample {
    /// The teacher's Q-values, one per action of its set.
    pub fn teacher_q(&self) -> &[f32] {
        &self.q_teacher[..self.action_set.len()]
    }
}

/// A bounded sample of a stream whose items belong to strata: one Algorithm-R reservoir of
/// `capacity_per_stratum` per stratum, all stored in one slice (so a trainer can take it
/// whole). With one stratum (`None` for every item) it is plain Algorithm R.
#[derive(Clone, Debug)]
pub struct StratifiedReservoir<T> {
    items: Vec<T>,
    /// Per stratum: indices of its items in `items`, and how many it was offered.
    strata: std::collections::BTreeMap<Option<u16>, (Vec<usize>, u64)>,
    capacity_per_stratum: usize,
}

impl<T> StratifiedReservoir<T> {
    /// An empty store keeping at most `capacity_per_stratum` items of each stratum.
    pub fn new(capacity_per_stratum: usize) -> Self {
        StratifiedReservoir {
            items: Vec::new(),
            strata: Default::default(),
            capacity_per_stratum,
        }
    }

    /// Offers one item of `stratum`: kept with probability `capacity / seen` within its
    /// stratum, replacing a uniformly chosen item of the same stratum once that is full.
    pub fn offer<R: Rng>(&mut self, stratum: Option<u16>, item: T, rng: &mut R) {
        let (slots, seen) = self.strata.entry(stratum).or_default();
        *seen += 1;
        if slots.len() < self.capacity_per_stratum {
            slots.push(self.items.len());
            self.items.push(item);
        } else if self.capacity_per_stratum > 0 {
            let j = rng.random_range(0..*seen);
            if j < self.capacity_per_stratum as u64 {
                self.items[slots[j as usize]] = item;
            }
        }
    }

    /// The items kept, every stratum together.
    pub fn items(&self) -> &[T] {
        &self.items
    }

    /// Items offered so far.
    pub fn seen(&self) -> u64 {
        self.strata.values().map(|(_, seen)| seen).sum()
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

/// Training and held-out samples, each a reservoir (or one per swarm size).
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Samples the student trains on.
    pub train: StratifiedReservoir<Sample>,
    /// Samples of held-out episodes, for the agreement metric only.
    pub holdout: StratifiedReservoir<Sample>,
    /// Whether samples are stratified by swarm size.
    per_size: bool,
    holdout_fraction: f64,
    /// Episodes added so far per swarm size (for the stratified split).
    episodes_per_n: std::collections::BTreeMap<u16, u64>,
    rng: ChaCha8Rng,
}

impl Dataset {
    /// An empty dataset of `capacity` training samples (plus up to
    /// `capacity · holdout_fraction` held-out ones); `rng` drives the reservoirs.
    pub fn new(capacity: usize, holdout_fraction: f64, rng: ChaCha8Rng) -> Self {
        Self::with_strata(capacity, 1, holdout_fraction, rng)
    }

    /// An empty dataset of `capacity` training samples split evenly over `n_sizes` swarm
    /// sizes, one reservoir each (the held-out set likewise).
    pub fn per_size(
        capacity: usize,
        n_sizes: usize,
        holdout_fraction: f64,
        rng: ChaCha8Rng,
    ) -> Self {
        Self::with_strata(capacity, n_sizes.max(1), holdout_fraction, rng)
    }

    fn with_strata(
        capacity: usize,
        n_strata: usize,
        holdout_fraction: f64,
        rng: ChaCha8Rng,
    ) -> Self {
        let holdout_capacity = ((capacity as f64) * holdout_fraction).ceil() as usize;
        Dataset {
            train: StratifiedReservoir::new(capacity / n_strata),
            holdout: StratifiedReservoir::new((holdout_capacity / n_strata).max(1)),
            per_size: n_strata > 1,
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
        let n_uavs = samples[0].n_uavs;
        let count = self.episodes_per_n.entry(n_uavs).or_insert(0);
        let c = *count as f64;
        *count += 1;
        let f = self.holdout_fraction;
        let held_out = ((c + 1.0) * f).floor() > (c * f).floor();
        let target = if held_out {
            &mut self.holdout
        } else {
            &mut self.train
        };
        let stratum = self.per_size.then_some(n_uavs);
        for s in samples {
            target.offer(stratum, s, &mut self.rng);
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
            let mut r = StratifiedReservoir::new(10);
            for i in 0..100u32 {
                r.offer(None, i, &mut rng);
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
                q_teacher: [0.0; MAX_ACTIONS],
                action_set: ActionSet::V1,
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

    #[test]
    fn per_size_capacity_keeps_small_swarms() {
        let sample = |n: u16| Sample {
            features: Features::default(),
            q_teacher: [f32::from(n); MAX_ACTIONS],
            action_set: ActionSet::V1,
            n_uavs: n,
        };
        // One episode per size and round: N = 32 offers 16x the samples of N = 2.
        let fill = |mut d: Dataset| {
            for _ in 0..20 {
                d.add_episode(vec![sample(2); 10]);
                d.add_episode(vec![sample(32); 160]);
            }
            d
        };
        let count = |d: &Dataset, n: u16| d.train.items().iter().filter(|s| s.n_uavs == n).count();
        let shared = fill(Dataset::new(400, 0.0, ChaCha8Rng::seed_from_u64(3)));
        let split = fill(Dataset::per_size(400, 2, 0.0, ChaCha8Rng::seed_from_u64(3)));
        assert_eq!(shared.train.len(), 400);
        // Shared: N = 2 keeps about its 1/17 share of the stream.
        assert!(count(&shared, 2) < 60, "{}", count(&shared, 2));
        // Split: each size keeps up to half; N = 2 offered exactly 200, all kept.
        assert_eq!((count(&split, 2), count(&split, 32)), (200, 200));
        assert_eq!(split.train.seen(), 20 * 170);
        // Replacements stay within a stratum: the items still carry their own size's values.
        assert!(split
            .train
            .items()
            .iter()
            .all(|s| s.q_teacher[0] == f32::from(s.n_uavs)));
    }
}
