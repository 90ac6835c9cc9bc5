//! A sampled batch of episodes laid out for the learner: every (episode, frame, agent) where
//! the agent is alive becomes one row of one [`AgentBatch`], so the online network runs a
//! single batched forward over the whole batch. The target network runs one over a copy of
//! the rows of frames 1 and later: its values are only read at `t + 1`, and frame 0 of a
//! chunk of 8 steps is a ninth of the rows.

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
    /// The rows of `inputs` at frames ≥ 1, in the same order: the target network's inputs.
    pub next_inputs: AgentBatch,
    /// Per episode, its frame-0 rows plus those of every episode before it.
    frame0_rows_through: Vec<usize>,
}

impl<'a> EpisodeBatch<'a> {
    /// Lays out `episodes`.
    pub fn new(episodes: Vec<&'a Episode>) -> Self {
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
        // Per episode, the rows of its frames ≥ 1 (they follow its frame-0 rows).
        let mut later_rows = Vec::with_capacity(episodes.len());
        let mut frame0_rows_through = Vec::with_capacity(episodes.len());
        let mut frame0_rows = 0;
        for (b, ep) in episodes.iter().enumerate() {
            let first = row;
            let mut later = row;
            for t in 0..ep.n_frames() {
                if t == 1 {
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
            if ep.n_frames() <= 1 {
                later = row;
            }
            frame0_rows += later - first;
            frame0_rows_through.push(frame0_rows);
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
            frame0_rows_through,
        }
    }

    /// Row of agent `i` at frame `t` of episode `b`, if it is alive there.
    pub fn row(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        if i >= self.episodes[b].n_agents {
            return None;
        }
        self.row_of[(self.frame_start[b] + t) * self.n_agents + i]
    }

    /// Frame-0 rows of episodes `0..=b`: row `r` of episode `b` at a frame ≥ 1 is row
    /// `r − frame0_rows_through(b)` of `next_inputs`.
    pub fn frame0_rows_through(&self, b: usize) -> usize {
        self.frame0_rows_through[b]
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
    fn the_target_rows_are_the_rows_of_frames_after_the_first() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let episodes = ragged_episodes(&mut rng);
        let batch = EpisodeBatch::new(episodes.iter().collect());
        let (all, next) = (&batch.inputs, &batch.next_inputs);
        assert_eq!(next.k_pad(), all.k_pad());
        let (k, mut seen) = (all.k_pad(), 0);
        for (b, ep) in episodes.iter().enumerate() {
            for t in 1..ep.n_frames() {
                for i in 0..ep.n_agents {
                    let Some(r) = batch.row(b, t, i) else {
                        continue;
                    };
                    let tn = r - batch.frame0_rows_through(b);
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
            "every target row is some frame ≥ 1 row"
        );
        assert!(seen > 10 && seen < all.n_agents());
    }
}
