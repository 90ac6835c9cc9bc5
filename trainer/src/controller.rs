//! The controller (acting): featurize every flying UAV with the runtime's featurizer, run
//! one batched DSRNet forward, pick ε-greedy (or greedy) actions.

use dsrnet_runtime::{featurize, Action, Features};
use dsrnet_sim::Env;
use rand::Rng;

use crate::nn::{AgentBatch, DsrNet};

/// Index of the largest of `q` (the first one on ties, as the runtime).
pub fn argmax<T: PartialOrd>(q: &[T]) -> usize {
    let mut best = 0;
    for (i, v) in q.iter().enumerate() {
        if *v > q[best] {
            best = i;
        }
    }
    best
}

/// Reusable buffers for batched acting.
#[derive(Debug, Default)]
pub struct ActScratch {
    /// Features of every UAV (all-zero for UAVs not flying).
    pub features: Vec<Features>,
    batch: AgentBatch,
    flying: Vec<usize>,
}

impl ActScratch {
    /// Featurizes every UAV of `env` into `self.features`; a UAV not flying, or whose
    /// observation the featurizer rejects, gets all-zero features (the runtime would hover).
    pub fn featurize_all(&mut self, env: &Env) {
        let n = env.n_uavs();
        self.features.resize(n, Features::default());
        for i in 0..n {
            let f = &mut self.features[i];
            if !env.alive()[i] || featurize(&env.observation(i), f).is_err() {
                *f = Features::default();
            }
        }
    }

    /// ε-greedy actions for every UAV after [`ActScratch::featurize_all`]; UAVs not flying
    /// get `Hover` (ignored by the env). Draws two numbers per flying UAV when exploring.
    pub fn act<R: Rng>(
        &mut self,
        net: &DsrNet,
        alive: &[bool],
        epsilon: f32,
        rng: &mut R,
        out: &mut Vec<Action>,
    ) {
        out.clear();
        out.resize(alive.len(), Action::Hover);
        self.flying.clear();
        self.flying
            .extend(alive.iter().enumerate().filter(|(_, &a)| a).map(|(i, _)| i));
        if self.flying.is_empty() {
            return;
        }
        let k_pad = self
            .flying
            .iter()
            .map(|&i| self.features[i].n_entities)
            .max()
            .unwrap_or(0);
        self.batch.clear(k_pad);
        for &i in &self.flying {
            // k_pad is the maximum, so push cannot fail.
            let _ = self.batch.push(&self.features[i]);
        }
        let q = net.q_values(&self.batch);
        // The network's action set: Q rows, exploration and the actions flown all follow it.
        let set = net.config().action_set;
        let n_actions = set.len();
        for (row, &i) in self.flying.iter().enumerate() {
            let greedy = argmax(&q[row * n_actions..(row + 1) * n_actions]);
            let a = if epsilon > 0.0 && rng.random::<f32>() < epsilon {
                rng.random_range(0..n_actions)
            } else {
                greedy
            };
            out[i] = set.action(a).unwrap_or(Action::Hover);
        }
    }
}

/// Greedy batched controller for the sim's evaluation ([`dsrnet_sim::evaluate`]).
#[derive(Debug)]
pub struct GreedyController<'a> {
    net: &'a DsrNet,
    scratch: ActScratch,
    actions: Vec<Action>,
    /// Never drawn from (ε = 0); `act` just needs a generator.
    unused_rng: rand_chacha::ChaCha8Rng,
}

impl<'a> GreedyController<'a> {
    /// Flies `net` greedily.
    pub fn new(net: &'a DsrNet) -> Self {
        GreedyController {
            net,
            scratch: ActScratch::default(),
            actions: Vec::new(),
            unused_rng: rand::SeedableRng::seed_from_u64(0),
        }
    }
}

impl dsrnet_sim::Controller for GreedyController<'_> {
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
        self.scratch.featurize_all(env);
        self.scratch.act(
            self.net,
            env.alive(),
            0.0,
            &mut self.unused_rng,
            &mut self.actions,
        );
        let v_max = env.config().max_speed_mps;
        for (i, cmd) in out.iter_mut().enumerate() {
            *cmd = self.actions[i].velocity_command(&env.own_state(i), v_max);
        }
    }
}
