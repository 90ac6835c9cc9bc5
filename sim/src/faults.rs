//! Sensing faults: what the env delivers as the UAVs' observations when the scenario's
//! [`Robustness`] corrupts sensing (latency, Gaussian noise).
//!
//! Every controller reads its input through [`crate::Env::observation`], so corrupting the
//! delivered entities here is the one place where ORCA, the straight baseline and the
//! learned policies all get the same corrupted input. The exact sensing (`sensing`) is left
//! untouched: it also feeds the search hints and the separation metric, which must not see
//! the faults.
//!
//! Per step `t` (the reset is step 0), after sensing:
//! 1. the clean entity lists of step `t` go into a ring of `k + 1` slots (`k` the latency);
//! 2. each UAV flying now gets the clean list of step `max(t − k, 0)`, unchanged (positions
//!    relative to where it was then; its own state is always current); one not flying gets
//!    none, as without faults;
//! 3. with a σ above 0, every delivered entity, in UAV order and list order, gets six
//!    independent N(0, 1) draws (position x, y, z, then velocity x, y, z) from the episode's
//!    `SensingNoise` stream, scaled by `pos_noise_sigma_m` and `vel_noise_sigma_mps`. Kinds
//!    and radii stay exact.
//!
//! So for `t < k` a UAV sees the entities of the reset (a sensor's first frame held until
//! the pipeline fills), and noise never touches the world's own draws.

use dsrnet_runtime::Entity;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::Robustness;
use crate::sensing::Sensed;
use crate::streams::{episode_rng, EpisodeStream};

/// The delivered observations and the state that makes them.
#[derive(Clone, Debug)]
pub(crate) struct SensingFaults {
    latency_steps: u32,
    pos_sigma_m: f32,
    vel_sigma_mps: f32,
    /// Clean sensed lists of the last `latency_steps + 1` steps: step `s` in slot
    /// `s % (latency_steps + 1)`.
    history: Vec<Sensed>,
    /// What the UAVs observe this step.
    delivered: Sensed,
    noise: ChaCha8Rng,
}

impl SensingFaults {
    /// The faults of `r` for `n_uavs` UAVs sensing up to `cap_per_uav` entities each; `None`
    /// when `r` does not corrupt sensing (then the env delivers what it senses).
    pub fn new(r: &Robustness, n_uavs: usize, cap_per_uav: usize) -> Option<Self> {
        r.corrupts_sensing().then(|| SensingFaults {
            latency_steps: r.latency_steps,
            pos_sigma_m: r.pos_noise_sigma_m,
            vel_sigma_mps: r.vel_noise_sigma_mps,
            history: vec![Sensed::new(n_uavs, cap_per_uav); r.latency_steps as usize + 1],
            delivered: Sensed::new(n_uavs, cap_per_uav),
            noise: episode_rng(0, EpisodeStream::SensingNoise),
        })
    }

    /// Starts the noise stream of the episode of `seed` (before its step-0 delivery).
    pub fn reset(&mut self, seed: u64) {
        self.noise = episode_rng(seed, EpisodeStream::SensingNoise);
    }

    /// Takes step `step`'s clean sensing and builds what each UAV observes (module doc).
    pub fn deliver(&mut self, clean: &Sensed, step: u32, alive: &[bool]) {
        let slots = self.latency_steps + 1;
        let slot = &mut self.history[(step % slots) as usize];
        // Field by field: `Vec::clone_from` reuses the slot's buffers, a derived
        // `Sensed::clone_from` would allocate anew every step.
        slot.ents.clone_from(&clean.ents);
        slot.start.clone_from(&clean.start);
        slot.len.clone_from(&clean.len);
        let old = &self.history[(step.saturating_sub(self.latency_steps) % slots) as usize];
        let out = &mut self.delivered;
        out.ents.clear();
        for (i, &flying) in alive.iter().enumerate() {
            out.start[i] = out.ents.len() as u32;
            // A UAV flying now flew at the older step too (none comes back), so its old
            // list exists; one that has left observes nothing, as without faults.
            if flying {
                out.ents.extend_from_slice(old.of(i));
            }
            out.len[i] = out.ents.len() as u32 - out.start[i];
        }
        if self.pos_sigma_m > 0.0 || self.vel_sigma_mps > 0.0 {
            for e in &mut out.ents {
                add_noise(e, self.pos_sigma_m, self.vel_sigma_mps, &mut self.noise);
            }
        }
    }

    /// UAV `i`'s delivered entities.
    pub fn of(&self, i: usize) -> &[Entity] {
        self.delivered.of(i)
    }
}

/// Adds σ-scaled N(0, 1) draws to `e`'s relative position and velocity; always six draws,
/// so the stream's position does not depend on which σ is zero.
fn add_noise(e: &mut Entity, pos_sigma_m: f32, vel_sigma_mps: f32, rng: &mut ChaCha8Rng) {
    let z = [
        standard_normal_pair(rng),
        standard_normal_pair(rng),
        standard_normal_pair(rng),
    ];
    let (zp, zv) = ([z[0].0, z[0].1, z[1].0], [z[1].1, z[2].0, z[2].1]);
    if pos_sigma_m > 0.0 {
        for (x, z) in e.rel_pos_m.iter_mut().zip(zp) {
            *x += pos_sigma_m * z;
        }
    }
    if vel_sigma_mps > 0.0 {
        for (x, z) in e.rel_vel_mps.iter_mut().zip(zv) {
            *x += vel_sigma_mps * z;
        }
    }
}

/// Two independent N(0, 1) values (Box–Muller, in f64 so the tails are not cut short by
/// f32's resolution near 0; `1 − u` keeps the logarithm's argument in (0, 1]).
pub(crate) fn standard_normal_pair(rng: &mut ChaCha8Rng) -> (f32, f32) {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    ((r * c) as f32, (r * s) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean 0 and variance 1 over 200,000 draws: the standard errors are 1/√n ≈ 0.0022 for
    /// the mean and √(2/n) ≈ 0.0032 for the variance, so 0.01 is above 3 standard errors.
    #[test]
    fn box_muller_draws_are_standard_normal() {
        let mut rng = episode_rng(3, EpisodeStream::SensingNoise);
        let n = 100_000;
        let (mut sum, mut sum2, mut beyond_2) = (0.0f64, 0.0f64, 0u32);
        for _ in 0..n {
            let (a, b) = standard_normal_pair(&mut rng);
            for z in [f64::from(a), f64::from(b)] {
                sum += z;
                sum2 += z * z;
                beyond_2 += u32::from(z.abs() > 2.0);
            }
        }
        let m = 2.0 * f64::from(n);
        let mean = sum / m;
        let var = sum2 / m - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        // P(|z| > 2) = 0.0455 for a normal; the tails are there.
        let tail = f64::from(beyond_2) / m;
        assert!((tail - 0.0455).abs() < 0.003, "tail {tail}");
    }
}
