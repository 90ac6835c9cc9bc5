//! Controllers: whatever turns the env's observations into velocity commands.

use dsrnet_runtime::{Action, Observation};

use crate::env::Env;

/// Decides a world-frame velocity command (m/s) for every UAV, once per step.
///
/// A controller may read anything on the [`Env`], but the ones meant to fly (the learned
/// policies, ORCA) read only [`Env::observation`], which is what a UAV senses.
pub trait Controller {
    /// Called after each [`Env::reset`], before the first [`Controller::commands`].
    fn reset(&mut self, _env: &Env) {}

    /// Writes one command per UAV into `out` (`out.len() == env.n_uavs()`); entries of UAVs
    /// that are not flying are ignored by the env.
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]);
}

/// A per-UAV discrete policy, e.g. the runtime's `Model::decide` wrapped by the trainer.
pub trait DiscretePolicy {
    /// The action for one UAV's observation.
    fn act(&mut self, obs: &Observation<'_>) -> Action;
}

impl<F: FnMut(&Observation<'_>) -> Action> DiscretePolicy for F {
    fn act(&mut self, obs: &Observation<'_>) -> Action {
        self(obs)
    }
}

/// Flies a [`DiscretePolicy`]: each flying UAV's action goes through
/// [`Action::velocity_command`], exactly as [`Env::step`] and the UAV do.
#[derive(Clone, Debug)]
pub struct DiscreteController<P> {
    /// The policy, asked once per flying UAV per step in UAV order.
    pub policy: P,
}

impl<P> DiscreteController<P> {
    /// Wraps `policy`.
    pub fn new(policy: P) -> Self {
        DiscreteController { policy }
    }
}

impl<P: DiscretePolicy> Controller for DiscreteController<P> {
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
        let v_max = env.config().max_speed_mps;
        for (i, cmd) in out.iter_mut().enumerate() {
            *cmd = if env.alive()[i] {
                let obs = env.observation(i);
                self.policy.act(&obs).velocity_command(&obs.own, v_max)
            } else {
                [0.0; 3]
            };
        }
    }
}

impl<C: Controller + ?Sized> Controller for &mut C {
    fn reset(&mut self, env: &Env) {
        (**self).reset(env)
    }
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
        (**self).commands(env, out)
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn reset(&mut self, env: &Env) {
        (**self).reset(env)
    }
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
        (**self).commands(env, out)
    }
}
