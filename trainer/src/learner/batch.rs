//! A sampled batch of episodes laid out for the learner: every (episode, frame, agent) where
//! the agent is alive becomes one row of one [`AgentBatch`], so the online network runs a
//! single batched forward over the whole batch. The target network runs one over a copy of
//! the rows whose bootstrap value an n-step target can read (`target_frames`): with
//! `n_step = 3` on chunks of 8 steps that is frames 3..=8, two thirds of the rows.

use dsrnet_runtime::Features;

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
    /// Row of each (episode, frame, agent) in `inputs`, `None` when the agent is dead there.
    pub row_of: Vec<Option<usize>>,
    /// Network inputs, one row per alive (episode, frame, agent).
    pub inputs: AgentBatch,
    /// The rows of `inputs` at the frames whose target value is read ([`target_frames`]),
    /// in the same order: the target network's inputs.
    pub next_inputs: AgentBatch,
    /// The n of the n-step targets the layout serves.
    n_step: usize,
    /// Per episode, its first frame with target rows.
    first_target_frame: Vec<usize>,
    /// Per episode, the rows of `inputs` before its first target row that are not target
    /// rows, plus those of every episode before it.
    skipped_rows_through: Vec<usize>,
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
        frames_of: impl Fn(usize) -> std::ops::Range<usize>,
    ) -> Self {
        let n_agents = episodes.iter().map(|e| e.n_agents).max().unwrap_or(0);
        let mut frame_start = Vec::with_capacity(episodes.len());
        let mut n_frames = 0;
        let mut n_rows = 0;
        let mut k_pad = 0;
        for ep in &episodes {
            frame_start.push(n_frames);
            n_frames += ep.n_frames();
            n_rows += ep.alive.iter().filter(|&&a| a).count();
            k_pad = k_pad.max(
                ep.ent_offsets
                    .windows(2)
                    .map(|w| (w[1] - w[0]) as usize)
                    .max()
                    .unwrap_or(0),
            );
        }
        let mut row_of = vec![None; n_frames * n_agents];
        let mut inputs = AgentBatch::with_k_pad(k_pad, n_rows);
        let mut f = Features::default();
        let mut row = 0;
        // Per episode, the rows of its target frames (they follow its other rows).
        let mut later_rows = Vec::with_capacity(episodes.len());
        let mut first_target_frame = Vec::with_capacity(episodes.len());
        let mut skipped_rows_through = Vec::with_capacity(episodes.len());
        let mut skipped_rows = 0;
        for (b, ep) in episodes.iter().enumerate() {
            let first = row;
            let mut later = row;
            let frames = frames_of(ep.n_frames());
            first_target_frame.push(frames.start);
            for t in 0..ep.n_frames() {
                if t == frames.start {
                    later = row;
                }
                for i in 0..ep.n_agents {
                    if ep.is_alive(t, i) {
                        ep.features_into(t, i, &mut f);
                        // k_pad is the batch maximum, so push cannot fail.
                        let _ = inputs.push(&f);
                        row_of[(frame_start[b] + t) * n_agents + i] = Some(row);
                        row += 1;
                    }
                }
            }
            if frames.is_empty() {
                later = row;
            }
            skipped_rows += later - first;
            skipped_rows_through.push(skipped_rows);
            later_rows.push(later..row);
        }
        let mut next_inputs = AgentBatch::with_k_pad(k_pad, n_rows);
        for rows in later_rows {
            next_inputs.extend_rows(&inputs, rows);
        }
        EpisodeBatch {
            episodes,
            n_agents,
            frame_start,
            row_of,
            inputs,
            next_inputs,
            n_step,
            first_target_frame,
            skipped_rows_through,
        }
    }

    /// Row of agent `i` at frame `t` of episode `b`, if it is alive there.
    pub fn row(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        if i >= self.episodes[b].n_agents {
            return None;
        }
        self.row_of[(self.frame_start[b] + t) * self.n_agents + i]
    }

    /// Row of agent `i` at frame `t` of episode `b` in `next_inputs` (the target network's
    /// output), if it is alive there and `t` is one of the [`target_frames`].
    pub fn target_row(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        if t < self.first_target_frame[b] {
            return None;
        }
        self.row(b, t, i).map(|r| r - self.skipped_rows_through[b])
    }

    /// The n of the n-step targets this layout serves.
    pub fn n_step(&self) -> usize {
        self.n_step
    }

    /// Rows (alive agent-frames) in the batch.
    pub fn n_rows(&self) -> usize {
        self.inputs.n_agents()
    }

    /// Transitions (episode steps) in the batch.
    pub fn n_transitions(&self) -> usize {
        self.episodes.iter().map(|e| e.n_steps()).sum()
    }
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

    #[test]
    fn the_target_rows_are_the_rows_of_the_target_frames() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let episodes = ragged_episodes(&mut rng);
        for n_step in [1, 2, 3, 20] {
            let batch = EpisodeBatch::new(episodes.iter().collect(), n_step);
            let (all, next) = (&batch.inputs, &batch.next_inputs);
            assert_eq!(next.k_pad(), all.k_pad());
            let (k, mut seen) = (all.k_pad(), 0);
            for (b, ep) in episodes.iter().enumerate() {
                let frames = target_frames(ep.n_frames(), n_step);
                for t in 0..ep.n_frames() {
                    for i in 0..ep.n_agents {
                        let target = batch.target_row(b, t, i);
                        let Some(r) = batch.row(b, t, i) else {
                            assert_eq!(target, None);
                            continue;
                        };
                        let Some(tn) = target else {
                            assert!(!frames.contains(&t), "n {n_step}: frame {t} has a value");
                            continue;
                        };
                        assert!(frames.contains(&t), "n {n_step}: frame {t} needs none");
                        assert_eq!(
                            next.own[tn * D_OWN..(tn + 1) * D_OWN],
                            all.own[r * D_OWN..(r + 1) * D_OWN]
                        );
                        let ents = |x: &AgentBatch, r: usize| {
                            x.entities[r * k * D_ENT..(r + 1) * k * D_ENT].to_vec()
                        };
                        assert_eq!(ents(next, tn), ents(all, r));
                        assert_eq!(
                            next.mask[tn * k..(tn + 1) * k],
                            all.mask[r * k..(r + 1) * k]
                        );
                        assert_eq!(
                            next.kinds[tn * k..(tn + 1) * k],
                            all.kinds[r * k..(r + 1) * k]
                        );
                        seen += 1;
                    }
                }
            }
            assert_eq!(
                seen,
                next.n_agents(),
                "n {n_step}: every target row is read"
            );
            assert!(seen > 0 && seen < all.n_agents(), "n {n_step}: {seen} rows");
        }
    }
}
