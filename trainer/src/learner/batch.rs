//! A sampled batch of episodes laid out for the learner: every (episode, frame, agent) where
//! the agent is alive becomes one row, so each network runs one batched forward per role.
//!
//! * `inputs`: the rows of every frame but each episode's (chunk's) last — the frames with a
//!   step, whose Q-values are trained. The online forward over them is kept for backward.
//! * `boot_inputs`: the rows of each episode's last frame. They have no step and so no
//!   gradient: the online network only picks their double-Q argmax, in a forward without
//!   backward (on chunks of 8 steps they are a ninth of the rows).
//! * `next_inputs`: copies of the rows whose bootstrap value an n-step target can read
//!   ([`target_frames`]): the target network's inputs. With `n_step = 3` on chunks of 8
//!   steps that is frames 3..=8, two thirds of the rows.
//!
//! Online rows are numbered across both online batches, `inputs` first, then `boot_inputs`
//! ([`EpisodeBatch::row`]).

use dsrnet_runtime::Features;

use crate::nn::shard::join;
use crate::nn::AgentBatch;
use crate::replay::Episode;

/// Row layout of a batch of episodes.
#[derive(Debug)]
pub struct EpisodeBatch<'a> {
    /// The episodes.
    pub episodes: Vec<&'a Episode>,
    /// Agents per episode slot (the largest `n_agents` of the batch; smaller episodes are
    /// padded with dead agents).
    pub n_agents: usize,
    /// Per episode, the index of its frame 0 in the (episode, frame) numbering.
    pub frame_start: Vec<usize>,
    /// Online row of each (episode, frame, agent), `None` when the agent is dead there: rows
    /// below `inputs.n_agents()` are in `inputs`, the others in `boot_inputs`.
    pub row_of: Vec<Option<usize>>,
    /// The trained rows: every alive (episode, frame, agent) at a frame with a step.
    pub inputs: AgentBatch,
    /// The rows of each episode's last frame (online argmax only, no gradient).
    pub boot_inputs: AgentBatch,
    /// The rows at the frames whose target value is read ([`target_frames`]), in (episode,
    /// frame, agent) order: the target network's inputs.
    pub next_inputs: AgentBatch,
    /// Row of each (episode, frame, agent) in `next_inputs`, if it has one.
    target_of: Vec<Option<usize>>,
    /// The n of the n-step targets the layout serves.
    n_step: usize,
}

/// The frames `1..n_frames` of an episode (or chunk) whose target-network value an n-step
/// target can read: `min(n_step, last) ..= last`, with `last = n_frames − 1`.
///
/// A target `y_t` bootstraps from the frame after the step where its chain stops
/// ([`n_step_targets`](super::nstep::n_step_targets)): after n steps (frame `t + n ≥ n`), at
/// the sequence's last frame, or at a cut — a terminal step or an agent that left — whose
/// value is 0 without the network. Frames `1..n` are read by no target.
pub fn target_frames(n_frames: usize, n_step: usize) -> std::ops::Range<usize> {
    let last = n_frames.saturating_sub(1);
    n_step.clamp(1, last.max(1))..n_frames
}

impl<'a> EpisodeBatch<'a> {
    /// Lays out `episodes` for targets of `n_step` steps (0 is taken as 1).
    pub fn new(episodes: Vec<&'a Episode>, n_step: usize) -> Self {
        let n_step = n_step.max(1);
        Self::lay_out(episodes, n_step, |n_frames| target_frames(n_frames, n_step))
    }

    /// The layout with target rows at every frame ≥ 1, as if every bootstrap value were
    /// read: the reference the pruned layout is tested against.
    #[cfg(test)]
    pub(crate) fn with_every_target_frame(episodes: Vec<&'a Episode>, n_step: usize) -> Self {
        Self::lay_out(episodes, n_step.max(1), |n_frames| 1..n_frames.max(1))
    }

    fn lay_out(
        episodes: Vec<&'a Episode>,
        n_step: usize,
        frames_of: impl Fn(usize) -> std::ops::Range<usize> + Sync,
    ) -> Self {
        let n_agents = episodes.iter().map(|e| e.n_agents).max().unwrap_or(0);
        let mut frame_start = Vec::with_capacity(episodes.len());
        let mut n_frames = 0;
        let mut k_pad = 0;
        for ep in &episodes {
            frame_start.push(n_frames);
            n_frames += ep.n_frames();
            k_pad = k_pad.max(
                ep.ent_offsets
                    .windows(2)
                    .map(|w| (w[1] - w[0]) as usize)
                    .max()
                    .unwrap_or(0),
            );
        }
        let slot = |b: usize, t: usize, i: usize| (frame_start[b] + t) * n_agents + i;
        // The frames of each role per episode: trained (every frame with a step), bootstrap
        // (the last), target (those an n-step target reads).
        let trained = |n: usize| 0..n.saturating_sub(1);
        let last = |n: usize| n.saturating_sub(1)..n;
        // Number the rows from the alive masks alone: trained rows of every episode, then the
        // bootstrap rows; the target rows on their own.
        let mut row_of = vec![None; n_frames * n_agents];
        let mut target_of = vec![None; n_frames * n_agents];
        let number = |of: &mut Vec<Option<usize>>, frames: &dyn Fn(usize) -> _, n: &mut usize| {
            for (b, ep) in episodes.iter().enumerate() {
                for_alive(ep, frames(ep.n_frames()), |t, i| {
                    of[slot(b, t, i)] = Some(*n);
                    *n += 1;
                });
            }
        };
        let mut n_online = 0;
        number(&mut row_of, &trained, &mut n_online);
        let n_train = n_online;
        number(&mut row_of, &last, &mut n_online);
        let mut n_target = 0;
        number(&mut target_of, &frames_of, &mut n_target);
        // Decoding the features is most of the layout's time: the trained rows on one
        // thread, the bootstrap and target rows on the other (same rows in the same order).
        let eps = &episodes;
        let (inputs, (boot_inputs, next_inputs)) = join(
            || decode_rows(eps, (k_pad, n_train), &trained),
            || {
                (
                    decode_rows(eps, (k_pad, n_online - n_train), &last),
                    decode_rows(eps, (k_pad, n_target), &frames_of),
                )
            },
        );
        debug_assert_eq!(inputs.n_agents() + boot_inputs.n_agents(), n_online);
        debug_assert_eq!(next_inputs.n_agents(), n_target);
        EpisodeBatch {
            episodes,
            n_agents,
            frame_start,
            row_of,
            inputs,
            boot_inputs,
            next_inputs,
            target_of,
            n_step,
        }
    }

    fn slot(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        (i < self.episodes[b].n_agents).then(|| (self.frame_start[b] + t) * self.n_agents + i)
    }

    /// Online row of agent `i` at frame `t` of episode `b`, if it is alive there: a row of
    /// `inputs` below `inputs.n_agents()`, of `boot_inputs` (minus that) from there on.
    pub fn row(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        self.slot(b, t, i).and_then(|s| self.row_of[s])
    }

    /// Row of agent `i` at frame `t` of episode `b` in `next_inputs` (the target network's
    /// output), if it is alive there and `t` is one of the [`target_frames`].
    pub fn target_row(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        self.slot(b, t, i).and_then(|s| self.target_of[s])
    }

    /// The n of the n-step targets this layout serves.
    pub fn n_step(&self) -> usize {
        self.n_step
    }

    /// Online rows (alive agent-frames) in the batch: `inputs` and `boot_inputs`.
    pub fn n_rows(&self) -> usize {
        self.inputs.n_agents() + self.boot_inputs.n_agents()
    }

    /// Transitions (episode steps) in the batch.
    pub fn n_transitions(&self) -> usize {
        self.episodes.iter().map(|e| e.n_steps()).sum()
    }
}

/// Calls `f(t, i)` for every agent `i` alive at each frame `t` of `frames`, in order.
fn for_alive(ep: &Episode, frames: std::ops::Range<usize>, mut f: impl FnMut(usize, usize)) {
    for t in frames {
        for i in 0..ep.n_agents {
            if ep.is_alive(t, i) {
                f(t, i);
            }
        }
    }
}

/// The rows of every alive agent at the frames `frames_of(n_frames)` of each episode, in
/// (episode, frame, agent) order, padded to `k_pad` entities (`capacity` rows reserved).
fn decode_rows(
    episodes: &[&Episode],
    (k_pad, capacity): (usize, usize),
    frames_of: &(impl Fn(usize) -> std::ops::Range<usize> + ?Sized),
) -> AgentBatch {
    let mut rows = AgentBatch::with_k_pad(k_pad, capacity);
    let mut f = Features::default();
    for ep in episodes {
        for_alive(ep, frames_of(ep.n_frames()), |t, i| {
            ep.features_into(t, i, &mut f);
            // k_pad is the batch maximum, so push cannot fail.
            let _ = rows.push(&f);
        });
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsrnet_runtime::{D_ENT, D_OWN};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Episodes of different sizes and lengths whose agents leave at random frames.
    fn ragged_episodes(rng: &mut ChaCha8Rng) -> Vec<Episode> {
        [(3, 5), (8, 1), (5, 0), (2, 9)]
            .iter()
            .map(|&(n, steps)| {
                let full = Episode::synthetic(rng, n, 4, steps, 3);
                let leave: Vec<usize> = (0..n).map(|_| rng.random_range(0..=steps + 1)).collect();
                let mut ep = Episode::new(n, 4);
                for t in 0..=steps {
                    let feats: Vec<Features> = (0..n).map(|i| full.features(t, i)).collect();
                    let alive: Vec<bool> = (0..n).map(|i| t < leave[i]).collect();
                    ep.push_frame(&feats, &vec![0.5; n * 4], &alive);
                    if t < steps {
                        ep.push_step(&vec![1; n], 0.0, &vec![0.0; n], false);
                    }
                }
                ep
            })
            .collect()
    }

    #[test]
    fn target_frames_are_the_frames_an_n_step_target_reads() {
        // A chunk of 8 steps has frames 0..=8.
        assert_eq!(target_frames(9, 1), 1..9);
        assert_eq!(target_frames(9, 3), 3..9);
        assert_eq!(target_frames(9, 8), 8..9);
        // n longer than the chunk: only the last frame bootstraps.
        assert_eq!(target_frames(9, 20), 8..9);
        // No step, no target.
        assert!(target_frames(1, 3).is_empty());
        assert!(target_frames(0, 3).is_empty());
    }

    /// Own features, entities, mask and kinds of row `r` of `x`.
    fn row_values(x: &AgentBatch, r: usize) -> (Vec<f32>, Vec<f32>, Vec<bool>, Vec<u8>) {
        let k = x.k_pad();
        (
            x.own[r * D_OWN..(r + 1) * D_OWN].to_vec(),
            x.entities[r * k * D_ENT..(r + 1) * k * D_ENT].to_vec(),
            x.mask[r * k..(r + 1) * k].to_vec(),
            x.kinds[r * k..(r + 1) * k].to_vec(),
        )
    }

    #[test]
    fn trained_rows_bootstrap_rows_and_target_rows_hold_the_frames_they_should() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let episodes = ragged_episodes(&mut rng);
        for n_step in [1, 2, 3, 20] {
            let batch = EpisodeBatch::new(episodes.iter().collect(), n_step);
            let (train, boot, next) = (&batch.inputs, &batch.boot_inputs, &batch.next_inputs);
            assert_eq!((next.k_pad(), boot.k_pad()), (train.k_pad(), train.k_pad()));
            let n_train = train.n_agents();
            let (mut seen, mut rows) = (0, 0);
            for (b, ep) in episodes.iter().enumerate() {
                let frames = target_frames(ep.n_frames(), n_step);
                for t in 0..ep.n_frames() {
                    for i in 0..ep.n_agents {
                        let target = batch.target_row(b, t, i);
                        let Some(r) = batch.row(b, t, i) else {
                            assert!(!ep.is_alive(t, i));
                            assert_eq!(target, None);
                            continue;
                        };
                        rows += 1;
                        // The last frame has no step: its rows are the bootstrap rows.
                        let online = if t + 1 == ep.n_frames() {
                            assert!(r >= n_train, "n {n_step}: last frame {t} is trained");
                            row_values(boot, r - n_train)
                        } else {
                            assert!(r < n_train, "n {n_step}: frame {t} is not trained");
                            row_values(train, r)
                        };
                        assert_eq!(online, row_values(&ep_batch(ep, t, i, train.k_pad()), 0));
                        let Some(tn) = target else {
                            assert!(!frames.contains(&t), "n {n_step}: frame {t} has a value");
                            continue;
                        };
                        assert!(frames.contains(&t), "n {n_step}: frame {t} needs none");
                        assert_eq!(row_values(next, tn), online);
                        seen += 1;
                    }
                }
            }
            assert_eq!(rows, batch.n_rows());
            assert_eq!(
                seen,
                next.n_agents(),
                "n {n_step}: every target row is read"
            );
            assert!(seen > 0 && seen < rows, "n {n_step}: {seen} rows");
        }
    }

    /// Agent `i` at frame `t` of `ep` alone in a batch padded to `k_pad`.
    fn ep_batch(ep: &Episode, t: usize, i: usize, k_pad: usize) -> AgentBatch {
        let mut x = AgentBatch::with_k_pad(k_pad, 1);
        x.push(&ep.features(t, i)).unwrap();
        x
    }
}
