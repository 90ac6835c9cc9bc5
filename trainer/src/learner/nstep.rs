//! Truncated n-step TD targets over one sequence of consecutive steps.
//!
//! For step t of a sequence of `T` steps, with `m = min(n, T − t, steps until the chain is
//! cut)`:
//! ```text
//! y_t = Σ_{k<m} γ^k r_{t+k} + γ^m · boot_{t+m−1}
//! ```
//! where `boot_s` is the (target-network) value of the frame after step `s`, already 0 when
//! that frame is terminal or the agent is gone. A chain is cut after a step whose next frame
//! has no value (terminal, or the agent crashed or arrived) and at the sequence's end (a
//! sampled chunk's or episode's last frame), where it bootstraps. n = 1 is the one-step
//! target `r_t + γ boot_t`. The data is off-policy, uncorrected, as in Rainbow: ε is small.

/// The n-step targets of one sequence. `rewards`, `boot` and `cut` have one entry per step.
pub(crate) fn n_step_targets(
    rewards: &[f32],
    boot: &[f32],
    cut: &[bool],
    gamma: f32,
    n: usize,
) -> Vec<f32> {
    let steps = rewards.len();
    debug_assert_eq!(boot.len(), steps);
    debug_assert_eq!(cut.len(), steps);
    let n = n.max(1);
    (0..steps)
        .map(|t| {
            let mut y = 0.0f32;
            let mut discount = 1.0f32;
            let mut s = t;
            loop {
                y += discount * rewards[s];
                discount *= gamma;
                if cut[s] || s + 1 == steps || s + 1 - t == n {
                    return y + discount * boot[s];
                }
                s += 1;
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_is_r_plus_gamma_boot() {
        let y = n_step_targets(&[1.0, 2.0], &[10.0, 20.0], &[false, false], 0.5, 1);
        assert_eq!(y, [1.0 + 0.5 * 10.0, 2.0 + 0.5 * 20.0]);
    }

    #[test]
    fn three_step_sums_discounted_rewards_and_truncates_at_cuts_and_the_end() {
        let r = [1.0, 2.0, 3.0, 4.0, 5.0];
        let boot = [10.0, 20.0, 30.0, 0.0, 50.0];
        // Step 3's next frame is terminal for this chain (boot 0, cut).
        let cut = [false, false, false, true, false];
        let g = 0.5f32;
        let y = n_step_targets(&r, &boot, &cut, g, 3);
        // t = 0: r0 + g r1 + g² r2 + g³ boot2.
        assert_eq!(y[0], 1.0 + g * 2.0 + g * g * 3.0 + g * g * g * 30.0);
        // t = 1: r1 + g r2 + g² r3, cut after step 3 (boot3 = 0).
        assert_eq!(y[1], 2.0 + g * 3.0 + g * g * 4.0);
        // t = 3: cut at once.
        assert_eq!(y[3], 4.0);
        // t = 4: the sequence ends: bootstrap from its last frame.
        assert_eq!(y[4], 5.0 + g * 50.0);
    }
}
