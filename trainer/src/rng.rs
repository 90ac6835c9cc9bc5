//! Seeded random streams and their resumable state.
//!
//! A ChaCha8 stream is fully described by its seed, stream id and word position, so a
//! checkpoint stores those three numbers instead of serialising the generator.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The exact position of a [`ChaCha8Rng`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RngState {
    /// The 32-byte seed.
    pub seed: [u8; 32],
    /// Stream id.
    pub stream: u64,
    /// Position in the stream, in 32-bit words.
    pub word_pos: u128,
}

impl RngState {
    /// The state of `rng`.
    pub fn capture(rng: &ChaCha8Rng) -> Self {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos(),
        }
    }

    /// A generator at exactly this state.
    pub fn restore(&self) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos);
        rng
    }
}

/// The independent random streams of a run, derived from the run seed so that, e.g.,
/// changing the replay batch size does not change the network's initial weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Network initialisation.
    Init = 1,
    /// ε-greedy exploration.
    Explore = 2,
    /// Replay sampling.
    Replay = 3,
    /// Training-episode seeds.
    EpisodeSeeds = 4,
    /// The swarm size of each training episode (`n_uavs_choices`; read by random access,
    /// one u64 per episode: [`crate::swarm::SwarmSizes::of_episode`]).
    SwarmSize = 5,
    /// Distillation: the dataset's held-out split by episode and its reservoirs. (17, not
    /// 5: the number is part of every stored distillation's results.)
    Dataset = 17,
}

/// The generator of `stream` for run seed `seed`.
pub fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    dsrnet_sim::chacha_stream(seed, stream as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn capture_restore_continues_the_stream() {
        let mut a = stream_rng(5, Stream::Explore);
        for _ in 0..13 {
            let _: u32 = a.random();
        }
        let mut b = RngState::capture(&a).restore();
        let xs: Vec<u64> = (0..8).map(|_| a.random()).collect();
        let ys: Vec<u64> = (0..8).map(|_| b.random()).collect();
        assert_eq!(xs, ys);
        let mut c = stream_rng(5, Stream::Replay);
        assert_ne!(xs[0], c.random::<u64>());
    }
}
