//! The runner: plays one training episode with ε-greedy actions and records it for replay;
//! [`Runners`] keeps one per swarm size of a run.

use dsrnet_runtime::Action;
use dsrnet_sim::{Env, SimError, GLOBAL_STATE_DIM};
use rand::Rng;

use crate::config::TrainConfig;
use crate::controller::ActScratch;
use crate::env::make_env_at;
use crate::nn::DsrNet;
use crate::phases::{timed, PhaseTimes};
use crate::replay::Episode;

/// What a training episode achieved (for the `train/*` metrics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeSummary {
    /// Steps taken.
    pub steps: u32,
    /// Undiscounted sum of team rewards.
    pub team_return: f32,
    /// Share of UAVs that arrived without a collision.
    pub success: f32,
}

/// Collects episodes in one env.
#[derive(Debug)]
pub struct Runner {
    env: Env,
    scratch: ActScratch,
    actions: Vec<Action>,
    global: Vec<f32>,
    /// Wall time of this runner's phases (observe, act, sim, replay) so far.
    pub times: PhaseTimes,
}

impl Runner {
    /// A runner over `env`.
    pub fn new(env: Env) -> Self {
        Runner {
            env,
            scratch: ActScratch::default(),
            actions: Vec::new(),
            global: Vec::new(),
            times: PhaseTimes::default(),
        }
    }

    /// The env.
    pub fn env(&self) -> &Env {
        &self.env
    }

    fn record_frame(&mut self, ep: &mut Episode) {
        let (scratch, env) = (&mut self.scratch, &self.env);
        timed(&mut self.times.observe_s, || scratch.featurize_all(env));
        let t = &mut self.times.replay_s;
        timed(t, || {
            self.global.clear();
            for i in 0..self.env.n_uavs() {
                self.global.extend_from_slice(&self.env.global_state(i));
            }
            ep.push_frame(&self.scratch.features, &self.global, self.env.alive());
        });
    }

    /// Plays the episode of `seed` acting ε-greedily with `net`.
    pub fn run<R: Rng>(
        &mut self,
        net: &DsrNet,
        seed: u64,
        epsilon: f32,
        rng: &mut R,
    ) -> (Episode, EpisodeSummary) {
        self.env.reset(seed);
        let n = self.env.n_uavs();
        let mut ep = Episode::new(n, GLOBAL_STATE_DIM);
        let mut team_return = 0.0;
        let mut action_idx = vec![0u8; n];
        let mut agent_rewards = vec![0.0f32; n];
        self.record_frame(&mut ep);
        loop {
            let alive = self.env.alive().to_vec();
            let (scratch, actions) = (&mut self.scratch, &mut self.actions);
            timed(&mut self.times.act_s, || {
                scratch.act(net, &alive, epsilon, rng, actions)
            });
            let (env, actions) = (&mut self.env, &self.actions);
            let out = timed(&mut self.times.sim_s, || env.step(actions));
            for i in 0..n {
                action_idx[i] = self.actions[i].index() as u8;
                agent_rewards[i] = out.events[i].reward;
            }
            team_return += out.team_reward;
            // A step-limit cut is not terminal: the value of the last frame is bootstrapped.
            let terminal = out.done && !out.timed_out;
            ep.push_step(&action_idx, out.team_reward, &agent_rewards, terminal);
            // obs = next_obs: the frame after this step is the next step's input and this
            // step's bootstrap frame.
            self.record_frame(&mut ep);
            if out.done {
                break;
            }
        }
        let stats = dsrnet_sim::EpisodeStats::from_env(&self.env);
        let successes = stats.uavs.iter().filter(|u| u.success()).count();
        let summary = EpisodeSummary {
            steps: self.env.step_count(),
            team_return,
            success: successes as f32 / n.max(1) as f32,
        };
        (ep, summary)
    }
}

/// One [`Runner`] per swarm size of a run (`n_uavs_choices`), all built before the first
/// episode, so a size the world cannot hold fails the run at its start, not hours in. An env
/// is reset from its seed before every episode, so which runner played before changes
/// nothing.
#[derive(Debug)]
pub struct Runners {
    by_size: Vec<(usize, Runner)>,
}

impl Runners {
    /// A runner over `cfg`'s world at each of `sizes`.
    pub fn new(cfg: &TrainConfig, sizes: &[usize]) -> Result<Self, (usize, SimError)> {
        let by_size = sizes
            .iter()
            .map(|&n| Ok((n, Runner::new(make_env_at(cfg, n).map_err(|e| (n, e))?))))
            .collect::<Result<_, _>>()?;
        Ok(Runners { by_size })
    }

    /// The runner at `n_uavs`, `None` when the run has no such size.
    pub fn at(&mut self, n_uavs: usize) -> Option<&mut Runner> {
        self.by_size
            .iter_mut()
            .find(|(n, _)| *n == n_uavs)
            .map(|(_, r)| r)
    }

    /// The runners' phase times, summed.
    pub fn times(&self) -> PhaseTimes {
        let mut t = PhaseTimes::default();
        for (_, r) in &self.by_size {
            t.add(&r.times);
        }
        t
    }
}
