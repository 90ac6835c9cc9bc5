//! Independent Double DQN: each UAV learns its own Q with the shared DSRNet agent, no mixer.
//!
//! Reward choice: each UAV learns from its *own* share `r_i` of the team reward (the sim
//! reports it per UAV; the team reward is `Σ r_i / N`). With the team reward instead, a UAV
//! would be credited for another's crash far away, which is exactly the credit-assignment
//! problem the mixer exists to solve; the baseline should not need it.
//!
//! For every alive (episode b, step t, agent i):
//! `y = r_i(t) + γ · [i alive at t+1] · Q_target_i(t+1, argmax_a Q_online_i(t+1, a))`
//! (or its n-step form, see nstep.rs)
//! (a UAV that arrived or crashed at step t has no next value; one still flying at the step
//! limit is bootstrapped), `L = mean (Q_online_i(t, a_t) − y)²`.

use super::batch::EpisodeBatch;
use super::nstep::n_step_targets;
use super::qmix::TdLoss;
use super::AgentBuffers;
use crate::controller::argmax;
use crate::nn::DsrNet;

/// Computes the IDDQN loss and adds its gradient into `agent_grads`; the forward and backward
/// run in `bufs`.
pub(super) fn loss_and_grads(
    batch: &EpisodeBatch<'_>,
    (agent, target_agent): (&DsrNet, &DsrNet),
    gamma: f32,
    agent_grads: &mut DsrNet,
    bufs: &mut AgentBuffers,
) -> TdLoss {
    let AgentBuffers {
        online,
        boot,
        target,
        scratch,
    } = bufs;
    // 2. Online forward on every alive (episode, frame, agent): Q at t for the taken
    //    action, and at t+1 for the double-Q argmax.
    // 3. Target forward on the rows of the frames an n-step target reads (targets are
    //    constants: no backward through it), beside the bootstrap rows' online forward.
    let (q, q_target) = super::qmix::q_values((agent, target_agent), batch, (online, boot, target));
    // 4. Per-agent TD errors. Each agent's steps while alive form one n-step sequence (an
    //    agent never comes back once it has left).
    let (errors, q_sum, y_sum) = per_agent_td_errors(batch, agent.n_actions(), &q, q_target, gamma);
    let n = errors.len().max(1) as f32;
    // 5. dL/dQ: 2δ/n at the taken action, zero elsewhere (including every t+1 use of Q,
    //    whose argmax is not differentiated).
    let mut dq = vec![0.0f32; batch.inputs.n_agents() * agent.n_actions()];
    let mut loss = 0.0f64;
    for &(at, delta) in &errors {
        loss += f64::from(delta) * f64::from(delta);
        dq[at] += 2.0 * delta / n;
    }
    // 6. Backward through the agent network.
    agent.backward_given_input_into(&batch.inputs, online, &dq, agent_grads, scratch);
    TdLoss {
        loss: loss / f64::from(n),
        // IDDQN's loss is per-agent already; there is no separate term.
        loss_agent_td: 0.0,
        q_taken_mean: (q_sum / f64::from(n)) as f32,
        target_mean: (y_sum / f64::from(n)) as f32,
    }
}

/// Each alive (episode, step, agent)'s Double-DQN error on its own reward, in batch order:
/// `(index into q of the taken action, δ = q − y)`, plus the sums of the taken q and of y;
/// `q` is (rows, `n_actions`) over `batch.inputs`, `q_target` the same over
/// `batch.next_inputs`; the n of the n-step targets is the batch's.
/// Each agent's steps while alive form one n-step sequence (an agent never comes back once
/// it has left). IDDQN's loss, and QMIX's optional per-agent term.
pub(super) fn per_agent_td_errors(
    batch: &EpisodeBatch<'_>,
    n_actions: usize,
    q: &[f32],
    q_target: &[f32],
    gamma: f32,
) -> (Vec<(usize, f32)>, f64, f64) {
    let a = n_actions;
    let n_step = batch.n_step();
    let mut errors: Vec<(usize, f32)> = Vec::new();
    let (mut q_sum, mut y_sum) = (0.0f64, 0.0f64);
    let (mut taken, mut rewards, mut boot, mut cut) = (vec![], vec![], vec![], vec![]);
    for (b, ep) in batch.episodes.iter().enumerate() {
        for i in 0..ep.n_agents {
            taken.clear();
            rewards.clear();
            boot.clear();
            cut.clear();
            for t in 0..ep.n_steps() {
                // Dead agents neither act nor learn.
                let Some(r) = batch.row(b, t, i) else {
                    break;
                };
                let next = batch.row(b, t + 1, i);
                // Double Q: the online network picks, the target network evaluates. A frame
                // no n-step target reads has no target row (and its value is not used).
                boot.push(next.map_or(0.0, |rn| {
                    batch.target_row(b, t + 1, i).map_or(0.0, |tn| {
                        q_target[tn * a + argmax(&q[rn * a..(rn + 1) * a])]
                    })
                }));
                cut.push(next.is_none());
                rewards.push(ep.agent_reward(t, i));
                taken.push(r * a + ep.action(t, i));
            }
            let ys = n_step_targets(&rewards, &boot, &cut, gamma, n_step);
            for (&at, y) in taken.iter().zip(ys) {
                errors.push((at, q[at] - y));
                q_sum += f64::from(q[at]);
                y_sum += f64::from(y);
            }
        }
    }
    (errors, q_sum, y_sum)
}
