//! End-to-end gradient check of the QMIX chain `Q_tot(mixer(q_i = Q_agent(features_i)[a_i]))`.

use dsrnet_runtime::ActionSet;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::gradcheck::{check_param_grads, rand_vec, random_features};
use super::{AgentBatch, DsrNet, DsrNetConfig, Mixer, MixerBatch, MixerConfig, ParametersExt};

const D_STATE: usize = 4;

struct Chain {
    batch: AgentBatch,
    /// Q-values per agent row: the network's action set's length.
    n_actions: usize,
    actions: Vec<usize>,
    states: Vec<f32>,
    alive: Vec<bool>,
    n_groups: usize,
    n_agents: usize,
    c: Vec<f32>,
}

impl Chain {
    fn chosen_q(&self, q_all: &[f32]) -> Vec<f32> {
        self.actions
            .iter()
            .enumerate()
            .map(|(b, &a)| q_all[b * self.n_actions + a])
            .collect()
    }

    fn loss(&self, net: &DsrNet, mixer: &Mixer) -> f64 {
        let q = self.chosen_q(&net.q_values(&self.batch));
        let mb = MixerBatch {
            n_groups: self.n_groups,
            n_agents: self.n_agents,
            q: &q,
            states: &self.states,
            alive: &self.alive,
            team_sizes: None,
        };
        mixer
            .q_tot(&mb)
            .iter()
            .zip(&self.c)
            .map(|(&a, &b)| f64::from(a * b))
            .sum()
    }
}

// Checks dL/dθ_agent and dL/dθ_mixer of L = Σ_g c_g Q_tot_g(q), q_gi = Q_agent(f_gi)[a_gi],
// through mixer backward (dQ_tot → dq) and agent backward (dq scattered to the chosen action),
// for both action sets (set 2's actions reach the half-speed rows 9..17 of the head).
#[test]
fn qmix_chain_gradients_match_finite_differences() {
    for action_set in ActionSet::ALL {
        qmix_chain_gradients_match_finite_differences_for(action_set);
    }
}

fn qmix_chain_gradients_match_finite_differences_for(action_set: ActionSet) {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let cfg = DsrNetConfig {
        d_model: 8,
        n_heads: 2,
        mlp_hidden: vec![10],
        attention: dsrnet_runtime::Attention::Shared,
        action_set,
    };
    let net = DsrNet::init(&cfg, &mut rng).unwrap();
    let mixer = Mixer::init(
        &MixerConfig {
            d_state: D_STATE,
            d_embed: 5,
            d_mix: 4,
            pooling: Default::default(),
        },
        &mut rng,
    )
    .unwrap();
    let (n_groups, n_agents) = (3, 3);
    let feats: Vec<_> = (0..n_groups * n_agents)
        .map(|i| random_features(i % 5, &mut rng))
        .collect();
    let mut alive = vec![true; n_groups * n_agents];
    alive[4] = false;
    let chain = Chain {
        batch: AgentBatch::from_features(&feats),
        n_actions: action_set.len(),
        actions: (0..feats.len())
            .map(|_| rng.random_range(0..action_set.len()))
            .collect(),
        states: rand_vec(feats.len() * D_STATE, 1.0, &mut rng),
        alive,
        n_groups,
        n_agents,
        c: rand_vec(n_groups, 1.0, &mut rng),
    };

    let (q_all, agent_cache) = net.forward(&chain.batch);
    let q = chain.chosen_q(&q_all);
    let mb = MixerBatch {
        n_groups,
        n_agents,
        q: &q,
        states: &chain.states,
        alive: &chain.alive,
        team_sizes: None,
    };
    let (_, mixer_cache) = mixer.forward(&mb);
    let mut g_mixer = mixer.zeros_like();
    let dq = mixer.backward(&mixer_cache, &chain.c, &mut g_mixer);
    let mut dq_all = vec![0.0; q_all.len()];
    for (b, &a) in chain.actions.iter().enumerate() {
        dq_all[b * chain.n_actions + a] = dq[b];
    }
    let mut g_net = net.zeros_like();
    net.backward(&agent_cache, &dq_all, &mut g_net);

    check_param_grads(&net, &g_net, |n| chain.loss(n, &mixer), 1e-3, 0.02);
    check_param_grads(&mixer, &g_mixer, |m| chain.loss(&net, m), 1e-3, 0.02);
}
