//! Training across swarm sizes: which size each training episode has (`n_uavs_choices`,
//! `n_uavs_weights` in [`TrainConfig`]), validated once into a [`SwarmSizes`].
//!
//! Episode `k`'s size is a pure function of the run seed and `k`: the 64-bit word pair `k`
//! of the run's own random stream ([`Stream::SwarmSize`]) mapped onto the cumulative
//! weights. A pure function needs no state in a checkpoint (a resumed run draws what the
//! uninterrupted one would), and no other stream is touched, so nothing else in a run
//! (initial weights, exploration, replay sampling, episode seeds) moves when sizes are
//! added or reweighted. A run with one size makes no draw at all.
//!
//! ```
//! use dsrnet_trainer::config::TrainConfig;
//! use dsrnet_trainer::swarm::SwarmSizes;
//! let cfg = TrainConfig::from_toml_str("n_uavs_choices = [4, 8, 16]\nseed = 3\n")?;
//! let sizes = SwarmSizes::of(&cfg)?;
//! assert_eq!(sizes.sizes(), &[4, 8, 16]);
//! let first: Vec<usize> = (0..6).map(|k| sizes.of_episode(k)).collect();
//! assert!(first.iter().all(|n| [4, 8, 16].contains(n)));
//! // The same seed and episode number always give the same size.
//! assert_eq!(sizes.of_episode(5), SwarmSizes::of(&cfg)?.of_episode(5));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use rand::RngCore;

use crate::config::TrainConfig;
use crate::rng::{stream_rng, Stream};

/// Why a config's swarm sizes cannot be used.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SwarmSizeError {
    /// `n_uavs_choices = []`.
    Empty,
    /// A listed size is 0.
    ZeroSize,
    /// A listed size (or `n_uavs`) is above what the sim supports.
    TooLarge {
        /// The size asked for.
        n_uavs: usize,
        /// The largest size the sim builds ([`dsrnet_sim::MAX_UAVS`]).
        max: usize,
    },
    /// A size is listed twice.
    Repeated {
        /// The size.
        n_uavs: usize,
    },
    /// `n_uavs_weights` is given without `n_uavs_choices`.
    WeightsWithoutChoices,
    /// `n_uavs_weights` does not have one weight per listed size.
    WeightCount {
        /// Sizes listed.
        sizes: usize,
        /// Weights given.
        weights: usize,
    },
    /// A size has weight 0.
    ZeroWeight {
        /// The size.
        n_uavs: usize,
    },
    /// `n_uavs` is set to a size the set does not list.
    NotAChoice {
        /// `n_uavs`.
        n_uavs: usize,
        /// `n_uavs_choices`.
        choices: Vec<usize>,
    },
}

impl std::fmt::Display for SwarmSizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SwarmSizeError::Empty => write!(
                f,
                "n_uavs_choices is empty; list at least one swarm size, or leave the key out to \
                 train every episode at n_uavs"
            ),
            SwarmSizeError::ZeroSize => {
                write!(
                    f,
                    "n_uavs_choices lists 0; every swarm size must be at least 1"
                )
            }
            SwarmSizeError::TooLarge { n_uavs, max } => write!(
                f,
                "swarm size {n_uavs} is unsupported; the sim builds 1..={max} UAVs"
            ),
            SwarmSizeError::Repeated { n_uavs } => write!(
                f,
                "n_uavs_choices lists {n_uavs} twice; list it once and draw it more often with \
                 n_uavs_weights"
            ),
            SwarmSizeError::WeightsWithoutChoices => write!(
                f,
                "n_uavs_weights is set without n_uavs_choices; the weights need the sizes they \
                 weigh"
            ),
            SwarmSizeError::WeightCount { sizes, weights } => write!(
                f,
                "n_uavs_weights has {weights} weights for {sizes} sizes in n_uavs_choices; give \
                 one weight per size"
            ),
            SwarmSizeError::ZeroWeight { n_uavs } => write!(
                f,
                "n_uavs_weights gives size {n_uavs} weight 0; weights must be at least 1 (leave a \
                 size out of n_uavs_choices to never draw it)"
            ),
            SwarmSizeError::NotAChoice { n_uavs, choices } => write!(
                f,
                "n_uavs = {n_uavs} is not among n_uavs_choices {choices:?}; with a set of sizes, \
                 n_uavs must be one of them (leave it out and it is the first)"
            ),
        }
    }
}

impl std::error::Error for SwarmSizeError {}

/// The validated swarm sizes of a run and the weights they are drawn with.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SwarmSizes {
    /// Distinct sizes, in config order.
    sizes: Vec<usize>,
    /// Running sums of the weights, `cumulative_weight[i] = w_0 + … + w_i`.
    cumulative_weight: Vec<u64>,
    /// The run seed (the draw's stream is derived from it).
    seed: u64,
}

impl SwarmSizes {
    /// The sizes of `cfg`: `n_uavs_choices` with their weights (equal when
    /// `n_uavs_weights` is left out), or `n_uavs` alone.
    pub fn of(cfg: &TrainConfig) -> Result<Self, SwarmSizeError> {
        check(cfg)?;
        let sizes = cfg
            .n_uavs_choices
            .clone()
            .unwrap_or_else(|| vec![cfg.n_uavs]);
        let weights = cfg
            .n_uavs_weights
            .clone()
            .unwrap_or_else(|| vec![1; sizes.len()]);
        let cumulative_weight = weights
            .iter()
            .scan(0u64, |sum, &w| {
                *sum += u64::from(w);
                Some(*sum)
            })
            .collect();
        Ok(SwarmSizes {
            sizes,
            cumulative_weight,
            seed: cfg.seed,
        })
    }

    /// The distinct sizes, in config order (validation evaluates at each).
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Whether episodes have more than one size.
    pub fn is_mixed(&self) -> bool {
        self.sizes.len() > 1
    }

    /// The swarm size of training episode number `episode` (0-based, counted from the run's
    /// start, as [`crate::checkpoint::Counters::episodes`]).
    pub fn of_episode(&self, episode: u64) -> usize {
        if !self.is_mixed() {
            return self.sizes[0];
        }
        // Random access into the stream: one u64 (two 32-bit words) per episode.
        let mut rng = stream_rng(self.seed, Stream::SwarmSize);
        rng.set_word_pos(2 * u128::from(episode));
        let total = *self.cumulative_weight.last().unwrap_or(&1);
        // Multiply-shift onto 0..total: exact integer arithmetic, the same on every machine;
        // its bias is below total / 2^64.
        let r = ((u128::from(rng.next_u64()) * u128::from(total)) >> 64) as u64;
        let at = self.cumulative_weight.partition_point(|&c| c <= r);
        self.sizes[at.min(self.sizes.len() - 1)]
    }

    /// The sizes as text for a description: `4` or `4, 8, 16 (weights 2, 1, 1)`.
    pub fn describe(&self) -> String {
        let list = |v: Vec<String>| v.join(", ");
        let sizes = list(self.sizes.iter().map(usize::to_string).collect());
        if !self.is_mixed() {
            return sizes;
        }
        let weights: Vec<String> = std::iter::once(0)
            .chain(self.cumulative_weight.iter().copied())
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| (w[1] - w[0]).to_string())
            .collect();
        format!("{sizes} (weights {})", list(weights))
    }
}

/// Checks `cfg`'s sizes (part of [`TrainConfig::validate`]).
pub(crate) fn check(cfg: &TrainConfig) -> Result<(), SwarmSizeError> {
    let max = dsrnet_sim::MAX_UAVS;
    if cfg.n_uavs > max {
        return Err(SwarmSizeError::TooLarge {
            n_uavs: cfg.n_uavs,
            max,
        });
    }
    let Some(choices) = &cfg.n_uavs_choices else {
        return match cfg.n_uavs_weights {
            Some(_) => Err(SwarmSizeError::WeightsWithoutChoices),
            None => Ok(()),
        };
    };
    if choices.is_empty() {
        return Err(SwarmSizeError::Empty);
    }
    for (k, &n) in choices.iter().enumerate() {
        if n == 0 {
            return Err(SwarmSizeError::ZeroSize);
        }
        if n > max {
            return Err(SwarmSizeError::TooLarge { n_uavs: n, max });
        }
        if choices[..k].contains(&n) {
            return Err(SwarmSizeError::Repeated { n_uavs: n });
        }
    }
    if let Some(weights) = &cfg.n_uavs_weights {
        if weights.len() != choices.len() {
            return Err(SwarmSizeError::WeightCount {
                sizes: choices.len(),
                weights: weights.len(),
            });
        }
        if let Some(k) = weights.iter().position(|&w| w == 0) {
            return Err(SwarmSizeError::ZeroWeight { n_uavs: choices[k] });
        }
    }
    if !choices.contains(&cfg.n_uavs) {
        return Err(SwarmSizeError::NotAChoice {
            n_uavs: cfg.n_uavs,
            choices: choices.clone(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sizes(text: &str) -> SwarmSizes {
        SwarmSizes::of(&TrainConfig::from_toml_str(text).unwrap()).unwrap()
    }

    #[test]
    fn one_size_makes_no_draw_and_a_set_draws_every_size() {
        let one = sizes("n_uavs = 8\n");
        assert!(!one.is_mixed());
        assert!((0..100).all(|k| one.of_episode(k) == 8));
        assert_eq!(one.describe(), "8");
        let set = sizes("n_uavs_choices = [4, 8, 16]\n");
        let mut counts = [0usize; 3];
        for k in 0..3000 {
            let n = set.of_episode(k);
            counts[[4, 8, 16].iter().position(|&s| s == n).unwrap()] += 1;
        }
        // Equal weights: about 1000 each (binomial sd ≈ 26).
        assert!(
            counts.iter().all(|&c| (880..1120).contains(&c)),
            "{counts:?}"
        );
        assert_eq!(set.describe(), "4, 8, 16 (weights 1, 1, 1)");
    }

    #[test]
    fn weights_set_the_shares_and_the_seed_sets_the_sequence() {
        let w = sizes("n_uavs_choices = [4, 16]\nn_uavs_weights = [3, 1]\n");
        let fours = (0..4000).filter(|&k| w.of_episode(k) == 4).count();
        // Expected 3000 (sd ≈ 27).
        assert!((2880..3120).contains(&fours), "{fours}");
        let a = sizes("n_uavs_choices = [4, 16]\nseed = 1\n");
        let b = sizes("n_uavs_choices = [4, 16]\nseed = 2\n");
        let seq = |s: &SwarmSizes| (0..64).map(|k| s.of_episode(k)).collect::<Vec<_>>();
        assert_eq!(seq(&a), seq(&sizes("n_uavs_choices = [4, 16]\nseed = 1\n")));
        assert_ne!(seq(&a), seq(&b));
    }

    #[test]
    fn n_uavs_defaults_to_the_first_choice_and_round_trips() {
        let cfg = TrainConfig::from_toml_str("n_uavs_choices = [8, 4]\n").unwrap();
        assert_eq!(cfg.n_uavs, 8);
        let back = TrainConfig::from_toml_str(&cfg.to_toml_string()).unwrap();
        assert_eq!(back, cfg);
        let given = TrainConfig::from_toml_str("n_uavs = 4\nn_uavs_choices = [8, 4]\n").unwrap();
        assert_eq!(given.n_uavs, 4);
    }

    #[test]
    fn unusable_sets_are_errors_that_say_why() {
        let err = |text: &str| TrainConfig::from_toml_str(text).unwrap_err().to_string();
        let cases = [
            ("n_uavs_choices = []\n", "n_uavs_choices is empty"),
            ("n_uavs_choices = [4, 0]\n", "lists 0"),
            (
                "n_uavs_choices = [4, 2000]\n",
                "swarm size 2000 is unsupported; the sim builds 1..=1024",
            ),
            ("n_uavs = 2000\n", "swarm size 2000 is unsupported"),
            ("n_uavs_choices = [4, 8, 4]\n", "lists 4 twice"),
            ("n_uavs_weights = [1, 2]\n", "without n_uavs_choices"),
            (
                "n_uavs_choices = [4, 8]\nn_uavs_weights = [1]\n",
                "1 weights for 2 sizes",
            ),
            (
                "n_uavs_choices = [4, 8]\nn_uavs_weights = [1, 0]\n",
                "size 8 weight 0",
            ),
            (
                "n_uavs = 32\nn_uavs_choices = [4, 8]\n",
                "n_uavs = 32 is not among n_uavs_choices [4, 8]",
            ),
        ];
        for (text, says) in cases {
            let e = err(text);
            assert!(e.contains(says), "{text:?}: {e}");
        }
    }
}
