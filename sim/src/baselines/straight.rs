//! The straight-line baseline.

use dsrnet_runtime::Action;

use crate::controller::Controller;
use crate::env::Env;

/// Flies every UAV at full speed straight at its goal: the runtime's [`Action::Forward`],
/// so it is also the policy "always pick Forward".
#[derive(Clone, Copy, Debug, Default)]
pub struct Straight;

impl Controller for Straight {
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
        let v_max = env.config().max_speed_mps;
        for (i, cmd) in out.iter_mut().enumerate() {
            *cmd = Action::Forward.velocity_command(&env.own_state(i), v_max);
        }
    }
}
