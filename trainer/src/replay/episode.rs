//! One stored episode: featurized observations, global states and alive masks per frame and
//! agent, actions per step and agent, team reward and terminal flag per step.
//!
//! An episode of `T` steps has `T + 1` frames: frame `t` is what the agents saw before acting
//! at step `t`, frame `T` is what they saw after the last step (the bootstrap frame). Dead
//! agents (crashed or arrived) store no features, only `alive = false`. Entity rows are
//! stored without padding (most UAVs sense far fewer than 16 entities), which keeps the
//! 5000-episode buffer near a gigabyte instead of several.

use dsrnet_runtime::{EntityKind, Features, D_ENT, D_OWN};

// Actions are stored as `u8`: every action set's indices must fit.
const _: () = assert!(dsrnet_runtime::MAX_ACTIONS <= u8::MAX as usize + 1);

/// A complete or in-progress episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Agents (UAVs) in the episode.
    pub n_agents: usize,
    /// Width of one agent's global state `u_i`.
    pub d_global: usize,
    /// Own features, `(frames, n_agents, D_OWN)`, zero for dead agents.
    pub own: Vec<f32>,
    /// Start of each (frame, agent)'s entity rows in `ent_rows` (in rows), plus one final end.
    pub ent_offsets: Vec<u32>,
    /// Entity feature rows, `D_ENT` floats each.
    pub ent_rows: Vec<f32>,
    /// Entity kind per row ([`EntityKind::index`]).
    pub ent_kinds: Vec<u8>,
    /// Global states, `(frames, n_agents, d_global)`.
    pub global: Vec<f32>,
    /// Alive mask, `(frames, n_agents)`.
    pub alive: Vec<bool>,
    /// Chosen action index, `(steps, n_agents)` (0 for agents dead at that step), into the
    /// run's action set (below 9 or 17; a `u8` holds every set's, checked below).
    pub actions: Vec<u8>,
    /// Team reward per step.
    pub rewards: Vec<f32>,
    /// Each agent's own share of the reward, `(steps, n_agents)` (independent learners).
    pub agent_rewards: Vec<f32>,
    /// Whether the step ended the episode by reaching a terminal state (everyone arrived or
    /// crashed). A step-limit cut is *not* terminal: its last frame is bootstrapped.
    pub terminal: Vec<bool>,
}

impl Episode {
    /// A random episode of `steps` steps in which every agent stays alive and senses
    /// `entities` entities (alternately UAVs and obstacles): features, global states and
    /// rewards uniform in ±1 (rewards ±0.1), actions uniform over action set 1. The workload
    /// of the `qmix_update` bench and the `update_loop` example, one definition so both
    /// measure the same update.
    pub fn synthetic(
        rng: &mut impl rand::Rng,
        n_agents: usize,
        d_global: usize,
        steps: usize,
        entities: usize,
    ) -> Self {
        let mut ep = Episode::new(n_agents, d_global);
        for t in 0..=steps {
            let feats: Vec<Features> = (0..n_agents)
                .map(|_| {
                    let mut f = Features::default();
                    f.own
                        .iter_mut()
                        .for_each(|x| *x = rng.random_range(-1.0..1.0));
                    f.n_entities = entities;
                    for j in 0..entities {
                        f.entities[j] = [0.0; D_ENT].map(|_| rng.random_range(-1.0..1.0));
                        f.kinds[j] = if j % 2 == 0 {
                            EntityKind::Uav
                        } else {
                            EntityKind::Obstacle
                        };
                    }
                    f
                })
                .collect();
            let global: Vec<f32> = (0..n_agents * d_global)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            ep.push_frame(&feats, &global, &vec![true; n_agents]);
            if t < steps {
                let actions: Vec<u8> = (0..n_agents).map(|_| rng.random_range(0..9u8)).collect();
                let r: Vec<f32> = (0..n_agents).map(|_| rng.random_range(-0.1..0.1)).collect();
                ep.push_step(&actions, r.iter().sum::<f32>() / n_agents as f32, &r, false);
            }
        }
        ep
    }

    /// An empty episode for `n_agents` agents with `d_global`-wide global states.
    pub fn new(n_agents: usize, d_global: usize) -> Self {
        Episode {
            n_agents,
            d_global,
            own: Vec::new(),
            ent_offsets: vec![0],
            ent_rows: Vec::new(),
            ent_kinds: Vec::new(),
            global: Vec::new(),
            alive: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            agent_rewards: Vec::new(),
            terminal: Vec::new(),
        }
    }

    /// Frames stored so far.
    pub fn n_frames(&self) -> usize {
        self.alive.len() / self.n_agents.max(1)
    }

    /// Steps stored so far (`T`).
    pub fn n_steps(&self) -> usize {
        self.rewards.len()
    }

    /// Appends one frame. `features[i]` is used only when `alive[i]`; `global` is
    /// `(n_agents, d_global)`.
    ///
    /// # Panics
    /// When the slice lengths do not match the episode's shape.
    pub fn push_frame(&mut self, features: &[Features], global: &[f32], alive: &[bool]) {
        assert_eq!(features.len(), self.n_agents, "features per agent");
        assert_eq!(alive.len(), self.n_agents, "alive per agent");
        assert_eq!(
            global.len(),
            self.n_agents * self.d_global,
            "global state shape"
        );
        for (f, &a) in features.iter().zip(alive) {
            if a {
                self.own.extend_from_slice(&f.own);
                for (row, kind) in f.entity_rows().iter().zip(&f.kinds) {
                    self.ent_rows.extend_from_slice(row);
                    self.ent_kinds.push(kind.index() as u8);
                }
            } else {
                self.own.extend_from_slice(&[0.0; D_OWN]);
            }
            self.ent_offsets.push(self.ent_kinds.len() as u32);
        }
        self.global.extend_from_slice(global);
        self.alive.extend_from_slice(alive);
    }

    /// Appends one step's actions, team reward, per-agent rewards and terminal flag
    /// (between two frames).
    pub fn push_step(
        &mut self,
        actions: &[u8],
        reward: f32,
        agent_rewards: &[f32],
        terminal: bool,
    ) {
        assert_eq!(actions.len(), self.n_agents, "actions per agent");
        assert_eq!(agent_rewards.len(), self.n_agents, "rewards per agent");
        self.actions.extend_from_slice(actions);
        self.agent_rewards.extend_from_slice(agent_rewards);
        self.rewards.push(reward);
        self.terminal.push(terminal);
    }

    /// Whether agent `agent` was alive at frame `frame`.
    pub fn is_alive(&self, frame: usize, agent: usize) -> bool {
        self.alive[frame * self.n_agents + agent]
    }

    /// Action of `agent` at step `step`.
    pub fn action(&self, step: usize, agent: usize) -> usize {
        usize::from(self.actions[step * self.n_agents + agent])
    }

    /// Reward of `agent` at step `step`.
    pub fn agent_reward(&self, step: usize, agent: usize) -> f32 {
        self.agent_rewards[step * self.n_agents + agent]
    }

    /// Global state of `agent` at `frame`.
    pub fn global_state(&self, frame: usize, agent: usize) -> &[f32] {
        let at = (frame * self.n_agents + agent) * self.d_global;
        &self.global[at..at + self.d_global]
    }

    /// Rebuilds the features of `agent` at `frame` into `out` (all-zero for a dead agent).
    pub fn features_into(&self, frame: usize, agent: usize, out: &mut Features) {
        let slot = frame * self.n_agents + agent;
        out.own
            .copy_from_slice(&self.own[slot * D_OWN..(slot + 1) * D_OWN]);
        let (lo, hi) = (
            self.ent_offsets[slot] as usize,
            self.ent_offsets[slot + 1] as usize,
        );
        out.n_entities = hi - lo;
        out.entities = [[0.0; D_ENT]; dsrnet_runtime::MAX_ENTITIES];
        for (j, r) in (lo..hi).enumerate() {
            out.entities[j].copy_from_slice(&self.ent_rows[r * D_ENT..(r + 1) * D_ENT]);
            out.kinds[j] = if self.ent_kinds[r] == 0 {
                EntityKind::Uav
            } else {
                EntityKind::Obstacle
            };
        }
        for k in &mut out.kinds[out.n_entities..] {
            *k = EntityKind::Uav;
        }
    }

    /// The features of `agent` at `frame`.
    pub fn features(&self, frame: usize, agent: usize) -> Features {
        let mut f = Features::default();
        self.features_into(frame, agent, &mut f);
        f
    }

    /// A copy of `steps` consecutive steps starting at step `start` (clipped to the episode's
    /// end): frames `start ..= start + steps`, so the window's last frame is its bootstrap
    /// frame and a terminal step keeps its flag. Used to sample short chunks instead of whole
    /// episodes: the agent is feed-forward, so a chunk is as valid a sample as an episode.
    pub fn window(&self, start: usize, steps: usize) -> Episode {
        let start = start.min(self.n_steps());
        let end = (start + steps).min(self.n_steps());
        let n = self.n_agents;
        let (f0, f1) = (start * n, (end + 1) * n);
        let (r0, r1) = (self.ent_offsets[f0] as usize, self.ent_offsets[f1] as usize);
        Episode {
            n_agents: n,
            d_global: self.d_global,
            own: self.own[f0 * D_OWN..f1 * D_OWN].to_vec(),
            ent_offsets: self.ent_offsets[f0..=f1]
                .iter()
                .map(|&o| o - r0 as u32)
                .collect(),
            ent_rows: self.ent_rows[r0 * D_ENT..r1 * D_ENT].to_vec(),
            ent_kinds: self.ent_kinds[r0..r1].to_vec(),
            global: self.global[f0 * self.d_global..f1 * self.d_global].to_vec(),
            alive: self.alive[f0..f1].to_vec(),
            actions: self.actions[start * n..end * n].to_vec(),
            rewards: self.rewards[start..end].to_vec(),
            agent_rewards: self.agent_rewards[start * n..end * n].to_vec(),
            terminal: self.terminal[start..end].to_vec(),
        }
    }

    /// Checks the internal lengths agree (used after decoding a checkpoint).
    pub fn is_consistent(&self) -> bool {
        let frames = self.n_frames();
        let slots = frames * self.n_agents;
        let rows = self.ent_kinds.len();
        self.n_agents > 0
            && self.alive.len() == slots
            && self.own.len() == slots * D_OWN
            && self.global.len() == slots * self.d_global
            && self.ent_offsets.len() == slots + 1
            && self.ent_offsets.first() == Some(&0)
            && self.ent_offsets.last().map(|&o| o as usize) == Some(rows)
            && self.ent_offsets.windows(2).all(|w| w[0] <= w[1])
            && self
                .ent_offsets
                .windows(2)
                .all(|w| (w[1] - w[0]) as usize <= dsrnet_runtime::MAX_ENTITIES)
            && self.ent_rows.len() == rows * D_ENT
            && self.ent_kinds.iter().all(|&k| k <= 1)
            && self.rewards.len() + 1 == frames
            && self.terminal.len() == self.rewards.len()
            && self.actions.len() == self.rewards.len() * self.n_agents
            && self.agent_rewards.len() == self.actions.len()
            && self
                .actions
                .iter()
                .all(|&a| usize::from(a) < dsrnet_runtime::MAX_ACTIONS)
    }

    /// Bytes held (for logging the buffer's footprint).
    pub fn heap_bytes(&self) -> usize {
        4 * (self.own.len()
            + self.ent_rows.len()
            + self.global.len()
            + self.rewards.len()
            + self.agent_rewards.len())
            + 4 * self.ent_offsets.len()
            + self.ent_kinds.len()
            + self.alive.len()
            + self.actions.len()
            + self.terminal.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feat(seed: f32, n: usize) -> Features {
        let mut f = Features::default();
        f.own
            .iter_mut()
            .enumerate()
            .for_each(|(k, x)| *x = seed + k as f32);
        f.n_entities = n;
        for j in 0..n {
            f.entities[j] = [seed * 10.0 + j as f32; D_ENT];
            f.kinds[j] = if j % 2 == 0 {
                EntityKind::Uav
            } else {
                EntityKind::Obstacle
            };
        }
        f
    }

    #[test]
    fn frames_round_trip_and_dead_agents_store_nothing() {
        let mut ep = Episode::new(2, 3);
        ep.push_frame(&[feat(1.0, 3), feat(2.0, 0)], &[0.0; 6], &[true, true]);
        ep.push_step(&[4, 1], -0.5, &[-0.25, -0.75], false);
        ep.push_frame(&[feat(3.0, 16), feat(9.0, 5)], &[1.0; 6], &[true, false]);
        assert!(ep.is_consistent());
        assert_eq!((ep.n_frames(), ep.n_steps()), (2, 1));
        assert_eq!(ep.features(0, 0), feat(1.0, 3));
        assert_eq!(ep.features(0, 1), feat(2.0, 0));
        assert_eq!(ep.features(1, 0), feat(3.0, 16));
        assert_eq!(ep.features(1, 1), Features::default());
        assert_eq!(ep.ent_kinds.len(), 19);
        assert_eq!(ep.action(0, 0), 4);
        assert_eq!(ep.global_state(1, 1), &[1.0; 3]);
    }

    #[test]
    fn windows_are_consistent_sub_episodes() {
        let mut ep = Episode::new(2, 1);
        for t in 0..5 {
            let f = [feat(t as f32, t), feat(10.0 + t as f32, 5 - t)];
            ep.push_frame(&f, &[t as f32, -(t as f32)], &[true, t < 3]);
            if t < 4 {
                ep.push_step(&[t as u8, 1], t as f32, &[0.5, 0.5], t == 3);
            }
        }
        let w = ep.window(1, 2);
        assert!(w.is_consistent());
        assert_eq!((w.n_frames(), w.n_steps()), (3, 2));
        for t in 0..3 {
            for i in 0..2 {
                assert_eq!(w.features(t, i), ep.features(t + 1, i));
                assert_eq!(w.is_alive(t, i), ep.is_alive(t + 1, i));
                assert_eq!(w.global_state(t, i), ep.global_state(t + 1, i));
            }
        }
        assert_eq!(w.rewards, [1.0, 2.0]);
        assert_eq!(w.action(1, 0), 2);
        // Clipped at the end, and the terminal flag travels with its step.
        let tail = ep.window(3, 8);
        assert!(tail.is_consistent());
        assert_eq!((tail.n_steps(), tail.terminal.as_slice()), (1, &[true][..]));
    }
}
