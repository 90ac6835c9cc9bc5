//! The random streams of one episode, all derived from its seed.
//!
//! Each stream is the ChaCha8 stream of its number under `ChaCha8Rng::seed_from_u64(seed)`,
//! as the trainer's run streams are (`dsrnet_trainer::rng`). Separate streams keep the draws
//! of one part from moving another's: the noise of `pathway-v1-noise` or the intruders of
//! `pathway-v1-intruders` leave the world of seed `s` exactly `pathway-v1`'s world of `s`.
//! The numbers are part of every recorded episode: never renumber, only add.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A random stream of an episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
#[non_exhaustive]
pub enum EpisodeStream {
    /// World generation (pillars, balls, starts, goals): stream 0, the default stream of
    /// `ChaCha8Rng::seed_from_u64(seed)` that generation has always used.
    World = 0,
    /// Sensing noise, drawn per step. (32 and up: clear of the trainer's run streams 1–5 and
    /// 17, so no stream of an episode seed coincides with one of an equal run seed.)
    SensingNoise = 32,
    /// Which UAVs are intruders, drawn at the reset.
    Intruders = 33,
}

/// The generator of `stream` for the episode of `seed`.
pub fn episode_rng(seed: u64, stream: EpisodeStream) -> ChaCha8Rng {
    chacha_stream(seed, stream as u64)
}

/// ChaCha8 stream number `stream` under `ChaCha8Rng::seed_from_u64(seed)`: how a seed and a
/// stream number become a generator, for the sim's episode streams and the trainer's run
/// streams alike.
pub fn chacha_stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn the_world_stream_is_the_plain_seeded_generator_and_others_differ() {
        let mut plain = ChaCha8Rng::seed_from_u64(7);
        let mut world = episode_rng(7, EpisodeStream::World);
        let a: Vec<u64> = (0..4).map(|_| plain.random()).collect();
        let b: Vec<u64> = (0..4).map(|_| world.random()).collect();
        assert_eq!(a, b);
        let c: u64 = episode_rng(7, EpisodeStream::SensingNoise).random();
        let d: u64 = episode_rng(7, EpisodeStream::Intruders).random();
        assert!(c != a[0] && d != a[0] && c != d);
    }
}
