//! A sampled batch of episodes laid out for the learner: every (episode, frame, agent) where
//! the agent is alive becomes one row of one [`AgentBatch`], so the online and the target
//! network each run a single batched forward over the whole batch.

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
        for (b, ep) in episodes.iter().enumerate() {
            for t in 0..ep.n_frames() {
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
        }
        EpisodeBatch {
            episodes,
            n_agents,
            frame_start,
            row_of,
            inputs,
        }
    }

    /// Row of agent `i` at frame `t` of episode `b`, if it is alive there.
    pub fn row(&self, b: usize, t: usize, i: usize) -> Option<usize> {
        if i >= self.episodes[b].n_agents {
            return None;
        }
        self.row_of[(self.frame_start[b] + t) * self.n_agents + i]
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
