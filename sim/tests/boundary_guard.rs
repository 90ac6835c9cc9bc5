//! The runtime's boundary guard in the real sim: under it, even a policy that chooses at
//! random never touches the walls, floor or ceiling, while the same policy unguarded crashes
//! into them all the time. This pins that the guard's dynamics are the sim's (speed and
//! acceleration limits, step, semi-implicit Euler, the swept wall rule).
use dsrnet_runtime::{Action, ActionSet, Decision, Observation, MAX_ACTIONS};
use dsrnet_sim::{evaluate_seeds_with_crashes, CrashKind, DiscreteController, ScenarioConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seeded random Q-values for every decision, optionally through the guard.
fn random_policy(
    config: &ScenarioConfig,
    set: ActionSet,
    guarded: bool,
    seed: u64,
) -> impl FnMut(&Observation<'_>) -> Action {
    let guard = config.boundary_guard();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    move |obs| {
        let mut q = [0.0f32; MAX_ACTIONS];
        for v in q.iter_mut().take(set.len()) {
            *v = rng.random();
        }
        let argmax = (0..set.len())
            .max_by(|&a, &b| q[a].total_cmp(&q[b]))
            .unwrap_or(0);
        let decision = Decision {
            action: set.action(argmax).unwrap_or(Action::Hover),
            q,
            action_set: set,
            fallback: None,
        };
        if guarded {
            guard.choose(&decision, &obs.own).action
        } else {
            decision.action
        }
    }
}

/// Crashes into the six faces over `episodes` episodes of `n` UAVs.
fn face_crashes(config: &ScenarioConfig, set: ActionSet, guarded: bool, n: usize) -> u64 {
    let mut ctl = DiscreteController::new(random_policy(config, set, guarded, 7));
    let (_, tally) =
        evaluate_seeds_with_crashes(&mut ctl, config, n, 0..6, || {}).expect("valid world");
    [
        CrashKind::Floor,
        CrashKind::Ceiling,
        CrashKind::SideWall,
        CrashKind::EndWall,
    ]
    .iter()
    .map(|k| tally.by_kind[CrashKind::ALL.iter().position(|c| c == k).unwrap()])
    .sum()
}

#[test]
fn a_guarded_random_policy_never_hits_a_face() {
    // A narrow, low corridor without pillars and balls: random flight reaches the faces fast.
    let mut config = ScenarioConfig::pathway_v1().without_obstacles();
    config.corridor_min_m = [0.0, -2.0, 0.0];
    config.corridor_max_m = [40.0, 2.0, 2.0];
    for set in ActionSet::ALL {
        let unguarded = face_crashes(&config, set, false, 8);
        assert!(
            unguarded > 10,
            "set {set}: the unguarded random policy should hit faces, hit {unguarded}"
        );
        assert_eq!(face_crashes(&config, set, true, 8), 0, "set {set}");
    }
}

#[test]
fn on_the_benchmark_world_the_guard_removes_every_face_crash() {
    let config = ScenarioConfig::pathway_v1();
    let unguarded = face_crashes(&config, ActionSet::V1, false, 4);
    assert!(unguarded > 0, "unguarded: {unguarded}");
    assert_eq!(face_crashes(&config, ActionSet::V1, true, 4), 0);
}
