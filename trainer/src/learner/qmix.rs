//! The QMIX loss with double-Q targets, over the N-invariant mixer.
//!
//! For every transition (episode b, step t) of the batch, with `A_t` the agents alive at t:
//! ```text
//! Q_tot(t)   = Mixer( {q_i(t, a_i,t)}_{i ∈ A_t}, {u_i(t)}_{i ∈ A_t} )
//! a*_i       = argmax_a Q_online_i(t+1, a)                     (double Q: online picks…)
//! Q'_tot     = Mixer_target( {Q_target_i(t+1, a*_i)}_{i ∈ A_t+1}, {u_i(t+1)} )   (…target evaluates)
//! y          = r(t) + γ (1 − terminal(t)) Q'_tot    (or its n-step form, see nstep.rs)
//! L          = Σ_(b,t) (Q_tot(t) − y)² / #transitions
//! ```
//! `y` is a constant (no gradient through the target networks or the argmax). Masking:
//! agents that crashed or arrived are absent from both the q inputs and the mixing (alive
//! masks), and episodes are laid out without padding, so every counted transition is real.
//!
//! With `agent_td_weight` β > 0 the objective gains a per-agent TD term on the per-agent
//! rewards the replay stores (each agent's own Double-DQN error, over its alive rows):
//! ```text
//! y_i(t)  = r_i(t) + γ · Q_target_i(t+1, a*_i)     0 after the agent's last step (n-step alike)
//! L       = L_tot + β · Σ_(b,t,i alive) (q_i(t, a_i,t) − y_i(t))² / #alive rows
//! ```
//! It anchors each agent's Q-values to its own return, a signal that does not pass through
//! the mixer — at a new swarm size the mixer is what is miscalibrated.

use super::batch::EpisodeBatch;
use super::nstep::n_step_targets;
use super::AgentBuffers;
use crate::controller::argmax;
use crate::nn::shard::join;
use crate::nn::{DsrCache, DsrNet, Mixer, MixerBatch};

/// A TD loss value and its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TdLoss {
    /// The objective: mean squared team TD error, plus β times the per-agent term (f64: the
    /// gradient check differentiates it numerically).
    pub loss: f64,
    /// The per-agent TD term's mean squared error (0 when β = 0: not computed).
    pub loss_agent_td: f64,
    /// Mean Q of the taken actions (Q_tot for QMIX).
    pub q_taken_mean: f32,
    /// Mean TD target.
    pub target_mean: f32,
}

/// Per-transition mixer inputs for frames `t` (online) or `t+1` (target).
struct Groups {
    q: Vec<f32>,
    u: Vec<f32>,
    alive: Vec<bool>,
}

impl Groups {
    /// The mixer's view of these groups of `n_agents` slots, each with its team's size.
    fn mixer_batch<'g>(&'g self, n_agents: usize, team_sizes: &'g [usize]) -> MixerBatch<'g> {
        MixerBatch {
            n_groups: team_sizes.len(),
            n_agents,
            q: &self.q,
            states: &self.u,
            alive: &self.alive,
            team_sizes: Some(team_sizes),
        }
    }

    fn with_capacity(g: usize, n: usize, d_u: usize) -> Self {
        Groups {
            q: Vec::with_capacity(g * n),
            u: Vec::with_capacity(g * n * d_u),
            alive: Vec::with_capacity(g * n),
        }
    }
}

/// Computes the QMIX TD loss of `batch` and adds its gradient into `agent_grads` and
/// `mixer_grads` (the online networks' gradient buffers); the agent network's forward and
/// backward run in `bufs`.
pub(super) fn loss_and_grads(
    batch: &EpisodeBatch<'_>,
    (agent, target_agent): (&DsrNet, &DsrNet),
    (mixer, target_mixer): (&Mixer, &Mixer),
    gamma: f32,
    agent_td_weight: f32,
    (agent_grads, mixer_grads): (&mut DsrNet, &mut Mixer),
    bufs: &mut AgentBuffers,
) -> TdLoss {
    let n = batch.n_agents;
    let n_step = batch.n_step();
    // Q rows are the agent's action set long (9 or 17); replay stores indices into them.
    let a = agent.n_actions();
    let d_u = batch.episodes.first().map_or(0, |e| e.d_global);
    let n_groups = batch.n_transitions();
    let AgentBuffers {
        online,
        boot,
        target,
        scratch,
    } = bufs;
    // 2. Online forward on every alive (episode, frame, agent) row: the trained rows kept
    //    for backward, the last frames' without (only their argmax is read).
    // 3. Target forward on the rows of the frames an n-step target reads (`target_frames`);
    //    its outputs are constants.
    let (q, q_target) = q_values((agent, target_agent), batch, (online, boot, target));

    // 4. Gather per transition: chosen-action q and state at t; double-Q values and state at
    //    t+1. Dead agents get q = 0 and alive = false, so the mixer ignores them.
    let mut now = Groups::with_capacity(n_groups, n, d_u);
    let mut next = Groups::with_capacity(n_groups, n, d_u);
    let mut taken_at: Vec<Option<usize>> = Vec::with_capacity(n_groups * n);
    let mut rewards = Vec::with_capacity(n_groups);
    let mut terminal = Vec::with_capacity(n_groups);
    // The episode's own swarm size per transition: in a batch of mixed sizes the slots past
    // it are padding, which team-scaled pooling must not count as team members.
    let mut team_sizes = Vec::with_capacity(n_groups);
    let zeros = vec![0.0f32; d_u];
    for (b, ep) in batch.episodes.iter().enumerate() {
        for t in 0..ep.n_steps() {
            for i in 0..n {
                match batch.row(b, t, i) {
                    Some(r) => {
                        let at = r * a + ep.action(t, i);
                        now.q.push(q[at]);
                        now.u.extend_from_slice(ep.global_state(t, i));
                        now.alive.push(true);
                        taken_at.push(Some(at));
                    }
                    None => {
                        now.q.push(0.0);
                        now.u.extend_from_slice(&zeros);
                        now.alive.push(false);
                        taken_at.push(None);
                    }
                }
                match batch.row(b, t + 1, i) {
                    Some(rn) => {
                        // Double Q: the online network picks the action, the target network
                        // evaluates it. A frame no n-step target reads has no target row.
                        let value = batch.target_row(b, t + 1, i).map_or(0.0, |tn| {
                            q_target[tn * a + argmax(&q[rn * a..(rn + 1) * a])]
                        });
                        next.q.push(value);
                        next.u.extend_from_slice(ep.global_state(t + 1, i));
                        next.alive.push(true);
                    }
                    None => {
                        next.q.push(0.0);
                        next.u.extend_from_slice(&zeros);
                        next.alive.push(false);
                    }
                }
            }
            rewards.push(ep.rewards[t]);
            terminal.push(ep.terminal[t]);
            team_sizes.push(ep.n_agents);
        }
    }

    // 5. Mix: online Q_tot(t) (kept for backward), target Q'_tot(t+1), on two threads (they
    //    are independent).
    let ((q_tot, mix_cache), q_tot_next) = join(
        || mixer.forward(&now.mixer_batch(n, &team_sizes)),
        || target_mixer.q_tot(&next.mixer_batch(n, &team_sizes)),
    );

    // 6. Targets and TD errors. A terminal step has no next value; test the flag rather than
    //    multiply by (1 − terminal): a group with nobody alive may mix to NaN. Groups are
    //    laid out episode by episode, so each episode's steps form one n-step sequence.
    let boot: Vec<f32> = (0..n_groups)
        .map(|g| if terminal[g] { 0.0 } else { q_tot_next[g] })
        .collect();
    let mut targets = Vec::with_capacity(n_groups);
    let mut g0 = 0;
    for ep in &batch.episodes {
        let g1 = g0 + ep.n_steps();
        targets.extend(n_step_targets(
            &rewards[g0..g1],
            &boot[g0..g1],
            &terminal[g0..g1],
            gamma,
            n_step,
        ));
        g0 = g1;
    }
    let inv_g = 1.0 / n_groups.max(1) as f32;
    let mut d_q_tot = vec![0.0f32; n_groups];
    let (mut loss, mut q_sum, mut y_sum) = (0.0f64, 0.0f64, 0.0f64);
    for g in 0..n_groups {
        let y = targets[g];
        let delta = q_tot[g] - y;
        loss += f64::from(delta) * f64::from(delta);
        q_sum += f64::from(q_tot[g]);
        y_sum += f64::from(y);
        d_q_tot[g] = 2.0 * delta * inv_g;
    }

    // 7. Backward through the mixer, scatter dL/dq_i onto the taken actions, then backward
    //    through the agent network. Dead agents' dq is dropped (they had no row).
    let dq_agents = mixer.backward(&mix_cache, &d_q_tot, mixer_grads);
    let mut dq = vec![0.0f32; batch.inputs.n_agents() * a];
    for (slot, at) in taken_at.iter().enumerate() {
        if let Some(at) = at {
            dq[*at] += dq_agents[slot];
        }
    }
    // 8. The per-agent TD term (β > 0 only): its gradient joins the team term's on the
    //    taken actions before the one backward pass through the agent network.
    let loss_agent_td = if agent_td_weight > 0.0 {
        let (errors, _, _) = super::iddqn::per_agent_td_errors(batch, a, &q, q_target, gamma);
        let inv = 1.0 / errors.len().max(1) as f32;
        let mut sum = 0.0f64;
        for &(at, delta) in &errors {
            sum += f64::from(delta) * f64::from(delta);
            dq[at] += agent_td_weight * 2.0 * delta * inv;
        }
        sum * f64::from(inv)
    } else {
        0.0
    };
    agent.backward_given_input_into(&batch.inputs, online, &dq, agent_grads, scratch);
    TdLoss {
        loss: loss * f64::from(inv_g) + f64::from(agent_td_weight) * loss_agent_td,
        loss_agent_td,
        q_taken_mean: (q_sum * f64::from(inv_g)) as f32,
        target_mean: (y_sum * f64::from(inv_g)) as f32,
    }
}

/// Q-values (rows, A) of every online row of `batch` ([`EpisodeBatch::row`]) and of every
/// target row ([`EpisodeBatch::target_row`]). The trained rows' forward runs first, on its
/// two shards, and stays in `online` for backward. The bootstrap rows' online forward (in
/// `boot`) and the target network's forward (in `target`) need nothing from each other, so
/// they run side by side: the bootstrap rows alone are too few to keep both cores busy.
/// Forwards without a backward give each row's Q-values whatever rows share their batch or
/// thread (tested in `nn::dsrnet`), so this is the sequential result bit for bit.
pub(super) fn q_values<'t>(
    (agent, target_agent): (&DsrNet, &DsrNet),
    batch: &EpisodeBatch<'_>,
    (online, boot, target): (&mut DsrCache, &mut DsrCache, &'t mut DsrCache),
) -> (Vec<f32>, &'t [f32]) {
    let mut q = agent.forward_uncopied_into(&batch.inputs, online).to_vec();
    let (q_boot, q_target) = join(
        || agent.q_values_into(&batch.boot_inputs, boot),
        || target_agent.q_values_into(&batch.next_inputs, target),
    );
    q.extend_from_slice(q_boot);
    (q, q_target)
}

/// The QMIX TD loss of a batch without touching any gradient buffer (the gradient check
/// and diagnostics).
pub fn qmix_td_loss(
    batch: &EpisodeBatch<'_>,
    nets: (&DsrNet, &DsrNet),
    mixers: (&Mixer, &Mixer),
    gamma: f32,
    agent_td_weight: f32,
) -> TdLoss {
    use crate::nn::ParametersExt;
    let mut ag = nets.0.zeros_like();
    let mut mg = mixers.0.zeros_like();
    let mut bufs = AgentBuffers::default();
    loss_and_grads(
        batch,
        nets,
        mixers,
        gamma,
        agent_td_weight,
        (&mut ag, &mut mg),
        &mut bufs,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::check_param_grads;
    use crate::nn::shard::Plan;
    use crate::nn::{AgentBatch, DsrNetConfig, MixerConfig, MixerPooling, ParametersExt};
    use crate::replay::Episode;
    use dsrnet_runtime::{EntityKind, Features, D_ENT};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A synthetic episode with `n` agents whose alive masks follow `deaths[i]` (the first
    /// frame agent i is dead), 0–5 entities of random kinds per agent, random rewards, and a
    /// terminal last step when everybody is dead at the end.
    fn episode(rng: &mut ChaCha8Rng, n: usize, steps: usize, deaths: &[usize]) -> Episode {
        let d_u = 10;
        let mut ep = Episode::new(n, d_u);
        for t in 0..=steps {
            let alive: Vec<bool> = (0..n).map(|i| t < deaths[i]).collect();
            let feats: Vec<Features> = (0..n)
                .map(|_| {
                    let mut f = Features::default();
                    f.own
                        .iter_mut()
                        .for_each(|x| *x = rng.random_range(-1.0..1.0));
                    f.n_entities = rng.random_range(0..=5);
                    for j in 0..f.n_entities {
                        f.entities[j] = [0.0; D_ENT].map(|_| rng.random_range(-1.0..1.0));
                        f.kinds[j] = if rng.random::<bool>() {
                            EntityKind::Uav
                        } else {
                            EntityKind::Obstacle
                        };
                    }
                    f
                })
                .collect();
            let global: Vec<f32> = (0..n * d_u).map(|_| rng.random_range(-1.0..1.0)).collect();
            ep.push_frame(&feats, &global, &alive);
            if t < steps {
                let actions: Vec<u8> = (0..n).map(|_| rng.random_range(0..9u8)).collect();
                let r: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let terminal = t + 1 == steps && deaths.iter().all(|&d| d <= steps);
                ep.push_step(&actions, r.iter().sum::<f32>() / n as f32, &r, terminal);
            }
        }
        assert!(ep.is_consistent());
        ep
    }

    /// A d 8 agent network and a 4-wide mixer on the sim's 10-value global states.
    fn small_configs(pooling: MixerPooling) -> (DsrNetConfig, MixerConfig) {
        let acfg = DsrNetConfig {
            d_model: 8,
            n_heads: 2,
            mlp_hidden: vec![8],
            attention: dsrnet_runtime::Attention::Shared,
            action_set: dsrnet_runtime::ActionSet::V1,
        };
        let mcfg = MixerConfig {
            d_state: 10,
            d_embed: 4,
            d_mix: 4,
            pooling,
        };
        (acfg, mcfg)
    }

    /// Online and target agent and mixer of [`small_configs`], drawn in that order.
    fn small_nets(rng: &mut ChaCha8Rng, pooling: MixerPooling) -> (DsrNet, DsrNet, Mixer, Mixer) {
        let (acfg, mcfg) = small_configs(pooling);
        (
            DsrNet::init(&acfg, rng).unwrap(),
            DsrNet::init(&acfg, rng).unwrap(),
            Mixer::init(&mcfg, rng).unwrap(),
            Mixer::init(&mcfg, rng).unwrap(),
        )
    }

    #[test]
    fn qmix_td_loss_gradient_matches_finite_differences() {
        // d L / d θ for L = mean_(b,t) (Q_tot(t) − y)², y held constant (target nets and the
        // online argmax at t+1 are not differentiated), checked for agent and mixer θ.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (agent, target_agent, mixer, target_mixer) = small_nets(&mut rng, MixerPooling::Sum);
        // Agent 1 of the first episode dies at frame 2, agent 2 at frame 4; all die by the
        // end (terminal); the second episode is cut at the step limit (bootstrapped).
        let eps = [
            episode(&mut rng, 3, 5, &[6, 2, 4]),
            episode(&mut rng, 3, 4, &[9, 9, 1]),
        ];
        // 3-step targets: the check covers the n-step sums across deaths and both ends, and
        // the target rows laid out only for the frames those targets read.
        let batch = EpisodeBatch::new(eps.iter().collect(), 3);
        let gamma = 0.9;
        // β = 0.7 adds the per-agent term L_i = Σ (q_i − y_i)² / #alive rows, y_i from the
        // agents' own rewards, cut where each agent leaves: d(L + β L_i)/dθ is checked.
        for beta in [0.0f32, 0.7] {
            let mut ag = agent.zeros_like();
            let mut mg = mixer.zeros_like();
            let base = loss_and_grads(
                &batch,
                (&agent, &target_agent),
                (&mixer, &target_mixer),
                gamma,
                beta,
                (&mut ag, &mut mg),
                &mut AgentBuffers::default(),
            );
            assert!(base.loss.is_finite() && base.loss > 0.0);
            assert_eq!(base.loss_agent_td > 0.0, beta > 0.0);
            let nets = (&target_agent, (&mixer, &target_mixer));
            check_param_grads(
                &agent,
                &ag,
                |a| qmix_td_loss(&batch, (a, nets.0), nets.1, gamma, beta).loss,
                // Small step: with hundreds of rows, a larger one crosses ReLU kinks and flips
                // t+1 argmaxes (both make the loss locally non-smooth).
                3e-4,
                0.03,
            );
            check_param_grads(
                &mixer,
                &mg,
                |m| qmix_td_loss(&batch, (&agent, nets.0), (m, &target_mixer), gamma, beta).loss,
                1e-3,
                0.03,
            );
            // Targets are constants: the target networks get no gradient, and moving them
            // changes the loss only through y.
            let mut moved = target_agent.clone();
            moved.scale(1.5);
            let l2 = qmix_td_loss(&batch, (&agent, &moved), nets.1, gamma, beta).loss;
            assert_ne!(l2, base.loss);
        }
    }

    #[test]
    fn the_pruned_target_rows_give_the_same_bits_as_targets_at_every_frame() {
        // The batch runs the target network only on the frames an n-step target reads. A
        // frame it leaves out would change the loss if any target read it (its value is 0
        // there), so equal bits against the layout with target rows at every frame ≥ 1
        // show none is read — for QMIX with and without the per-agent term, and IDDQN.
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let (agent, target_agent, mixer, target_mixer) = small_nets(&mut rng, MixerPooling::Sum);
        let eps = [
            episode(&mut rng, 3, 8, &[9, 2, 5]),
            episode(&mut rng, 4, 8, &[10, 10, 1, 7]),
            episode(&mut rng, 2, 3, &[9, 9]),
        ];
        for n_step in [1, 3, 4, 12] {
            let pruned = EpisodeBatch::new(eps.iter().collect(), n_step);
            let every = EpisodeBatch::with_every_target_frame(eps.iter().collect(), n_step);
            if n_step > 1 {
                assert!(pruned.next_inputs.n_agents() < every.next_inputs.n_agents());
            }
            let qmix = |batch: &EpisodeBatch<'_>, beta: f32| {
                let (mut ag, mut mg) = (agent.zeros_like(), mixer.zeros_like());
                let l = loss_and_grads(
                    batch,
                    (&agent, &target_agent),
                    (&mixer, &target_mixer),
                    0.9,
                    beta,
                    (&mut ag, &mut mg),
                    &mut AgentBuffers::default(),
                );
                (l, ag.flatten(), mg.flatten())
            };
            for beta in [0.0f32, 0.7] {
                assert_eq!(
                    qmix(&pruned, beta),
                    qmix(&every, beta),
                    "n {n_step}, β {beta}"
                );
            }
            let iddqn = |batch: &EpisodeBatch<'_>| {
                let mut ag = agent.zeros_like();
                let l = super::super::iddqn::loss_and_grads(
                    batch,
                    (&agent, &target_agent),
                    0.9,
                    &mut ag,
                    &mut AgentBuffers::default(),
                );
                (l, ag.flatten())
            };
            assert_eq!(iddqn(&pruned), iddqn(&every), "IDDQN, n {n_step}");
        }
    }

    #[test]
    fn side_by_side_forwards_give_the_one_thread_q_values() {
        // 12 episodes of 12 agents: 144 bootstrap rows and over 400 target rows, so both
        // forwards that run side by side also split into two shards each.
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let (agent, target_agent, _, _) = small_nets(&mut rng, MixerPooling::Sum);
        let eps: Vec<Episode> = (0..12)
            .map(|_| episode(&mut rng, 12, 8, &[9; 12]))
            .collect();
        let batch = EpisodeBatch::new(eps.iter().collect(), 3);
        assert_eq!(batch.boot_inputs.n_agents(), 144);
        assert!(batch.next_inputs.n_agents() >= 2 * Plan::FORWARD_ONLY.min_shard_agents);
        let one_thread = |net: &DsrNet, inputs: &AgentBatch| {
            let mut cache = DsrCache::new();
            let plan = Plan {
                n_shards: 1,
                ..Plan::FORWARD_ONLY
            };
            net.forward_into_plan(inputs, &mut cache, false, plan);
            cache.q().to_vec()
        };
        let mut expected = one_thread(&agent, &batch.inputs);
        expected.extend(one_thread(&agent, &batch.boot_inputs));
        let (mut online, mut boot, mut target) =
            (DsrCache::new(), DsrCache::new(), DsrCache::new());
        let (q, q_target) = q_values(
            (&agent, &target_agent),
            &batch,
            (&mut online, &mut boot, &mut target),
        );
        assert_eq!(q, expected);
        assert_eq!(q_target, one_thread(&target_agent, &batch.next_inputs));
    }

    #[test]
    fn padded_agents_of_a_mixed_size_batch_contribute_nothing() {
        // A batch of a 4-agent and a 2-agent episode lays the 2-agent one out with two
        // padded agents, absent from frame 0. The batch loss is the mean over transitions, so
        // with T_a, T_b steps: L_ab = (T_a L_a + T_b L_b) / (T_a + T_b), and the same for
        // dL/dθ of agent and mixer. Equality says the padding adds no row, no q and no mixer
        // input, and each episode is learned from as if it were alone, under every pooling:
        // team-scaled pooling scales by the episode's own team size (2), not the batch's 4.
        for pooling in crate::nn::mixer::EVERY_POOLING {
            padded_agents_contribute_nothing_with(pooling);
        }
    }

    fn padded_agents_contribute_nothing_with(pooling: MixerPooling) {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let (agent, target_agent, mixer, target_mixer) = small_nets(&mut rng, pooling);
        let big = episode(&mut rng, 4, 5, &[9, 3, 9, 5]);
        let small = episode(&mut rng, 2, 3, &[9, 2]);
        let grads = |eps: Vec<&Episode>| {
            let batch = EpisodeBatch::new(eps, 3);
            let (mut ag, mut mg) = (agent.zeros_like(), mixer.zeros_like());
            let l = loss_and_grads(
                &batch,
                (&agent, &target_agent),
                (&mixer, &target_mixer),
                0.9,
                0.0,
                (&mut ag, &mut mg),
                &mut AgentBuffers::default(),
            );
            let mut flat = ag.flatten();
            flat.extend(mg.flatten());
            (l.loss, flat, batch.n_rows())
        };
        let (l_mixed, g_mixed, rows_mixed) = grads(vec![&big, &small]);
        let (l_big, g_big, rows_big) = grads(vec![&big]);
        let (l_small, g_small, rows_small) = grads(vec![&small]);
        // The padded agents have no row.
        assert_eq!(rows_mixed, rows_big + rows_small);
        let (ta, tb) = (big.n_steps() as f64, small.n_steps() as f64);
        let l_expected = (ta * l_big + tb * l_small) / (ta + tb);
        assert!(
            (l_mixed - l_expected).abs() <= 1e-5 * l_expected.abs().max(1.0),
            "{pooling:?}: {l_mixed} vs {l_expected}"
        );
        let scale = g_mixed.iter().fold(0.0f32, |m, g| m.max(g.abs()));
        assert!(scale > 0.0);
        for (k, ((&m, &a), &b)) in g_mixed.iter().zip(&g_big).zip(&g_small).enumerate() {
            let expected = ((ta * f64::from(a) + tb * f64::from(b)) / (ta + tb)) as f32;
            assert!(
                (m - expected).abs() <= 1e-4 * scale,
                "{pooling:?}, parameter {k}: {m} vs {expected}"
            );
        }
    }

    #[test]
    fn dead_agents_do_not_affect_the_loss() {
        // Agent 2 is dead from frame 0 in one copy; in the other it does not exist at all
        // (a 2-agent episode padded by the batch). The loss must be identical.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (acfg, mcfg) = small_configs(MixerPooling::Sum);
        let agent = DsrNet::init(&acfg, &mut rng).unwrap();
        let mixer = Mixer::init(&mcfg, &mut rng).unwrap();
        let three = episode(&mut rng, 3, 4, &[9, 3, 0]);
        let mut two = Episode::new(2, 10);
        for t in 0..three.n_frames() {
            let f: Vec<Features> = (0..2).map(|i| three.features(t, i)).collect();
            let g: Vec<f32> = (0..2)
                .flat_map(|i| three.global_state(t, i).to_vec())
                .collect();
            two.push_frame(&f, &g, &[three.is_alive(t, 0), three.is_alive(t, 1)]);
            if t < three.n_steps() {
                two.push_step(
                    &[three.actions[t * 3], three.actions[t * 3 + 1]],
                    three.rewards[t],
                    &[three.agent_reward(t, 0), three.agent_reward(t, 1)],
                    three.terminal[t],
                );
            }
        }
        let l3 = qmix_td_loss(
            &EpisodeBatch::new(vec![&three], 4),
            (&agent, &agent),
            (&mixer, &mixer),
            0.99,
            // The per-agent term must ignore dead agents too.
            0.5,
        );
        let l2 = qmix_td_loss(
            &EpisodeBatch::new(vec![&two], 4),
            (&agent, &agent),
            (&mixer, &mixer),
            0.99,
            // The per-agent term must ignore dead agents too.
            0.5,
        );
        assert!(
            (l3.loss - l2.loss).abs() <= 1e-6 * l3.loss.abs().max(1.0),
            "{} vs {}",
            l3.loss,
            l2.loss
        );
    }
}
