//! Non-cooperative intruders (`pathway-v1-intruders`): which UAVs they are, and what they fly.
//!
//! An intruder is an ordinary UAV of the world (sensed, collided with, settled like any
//! other) whose command is always the straight baseline's, [`Action::Forward`] through
//! [`Action::velocity_command`], whatever the controller asked: it never yields. The metrics
//! leave it out ([`crate::EpisodeStats::from_env`]), so they measure the UAVs under test.

use dsrnet_runtime::{Action, OwnState};
use rand::seq::index;

use crate::streams::{episode_rng, EpisodeStream};

/// How many of `n_uavs` UAVs are intruders at `fraction`: `⌈fraction · N⌉` (with a 1e-6
/// tolerance, so 0.3 × 10 is 3 despite 0.3's binary rounding), so at least one for any
/// fraction above 0; but at most `N − 1` unless the fraction is 1, so that something is
/// left under test.
pub(crate) fn count(fraction: f32, n_uavs: usize) -> usize {
    if fraction <= 0.0 {
        return 0;
    }
    if fraction >= 1.0 {
        return n_uavs;
    }
    let m = (f64::from(fraction) * n_uavs as f64 - 1e-6).ceil() as usize;
    m.max(1).min(n_uavs.saturating_sub(1))
}

/// Marks the intruders of the episode of `seed` in `out` (one flag per UAV): [`count`] of
/// them, a uniform draw without replacement from the episode's `Intruders` stream.
pub(crate) fn choose(fraction: f32, seed: u64, out: &mut [bool]) {
    out.iter_mut().for_each(|f| *f = false);
    let m = count(fraction, out.len());
    if m == 0 {
        return;
    }
    let mut rng = episode_rng(seed, EpisodeStream::Intruders);
    for i in index::sample(&mut rng, out.len(), m) {
        out[i] = true;
    }
}

/// An intruder's command: full speed straight at its goal (the straight baseline's).
pub(crate) fn command(own: &OwnState, max_speed_mps: f32) -> [f32; 3] {
    Action::Forward.velocity_command(own, max_speed_mps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quarter_at_least_one_and_never_all_below_one() {
        assert_eq!(count(0.25, 16), 4);
        assert_eq!(count(0.25, 2), 1);
        assert_eq!(count(0.25, 5), 2);
        assert_eq!(count(0.3, 10), 3);
        assert_eq!(count(0.25, 1), 0);
        assert_eq!(count(0.99, 4), 3);
        assert_eq!(count(1.0, 4), 4);
        assert_eq!(count(0.0, 32), 0);
    }

    #[test]
    fn the_choice_is_seeded_and_varies_with_the_seed() {
        let pick = |seed| {
            let mut f = vec![false; 16];
            choose(0.25, seed, &mut f);
            f
        };
        assert_eq!(pick(5), pick(5));
        assert_eq!(pick(5).iter().filter(|f| **f).count(), 4);
        assert!((0..10).any(|s| pick(s) != pick(5)));
    }
}
