//! Rule tests that need to script world states (crate-internal access).

use dsrnet_runtime::{Action, ActionSet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::baselines::{Orca, OrcaConfig, Straight};
use crate::geometry::{norm, sub};
use crate::{run_episode, DiscreteController, Env, ScenarioConfig, UavStatus};

/// Puts UAV `i` at `pos` with `vel` and `goal`, then refreshes the grid and sensing.
fn script(env: &mut Env, i: usize, pos: [f32; 3], vel: [f32; 3], goal: [f32; 3]) {
    env.pos[i] = pos;
    env.vel[i] = vel;
    env.goal[i] = goal;
    env.rebuild_grid();
    env.sense_all();
}

fn free_env(n: usize) -> Env {
    Env::new(ScenarioConfig::pathway_v1().without_obstacles(), n).unwrap()
}

#[test]
fn kinematic_limits_hold_under_any_command() {
    let mut env = Env::new(ScenarioConfig::pathway_v1(), 32).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for seed in 0..3 {
        env.reset(seed);
        while !env.is_done() {
            let cmds: Vec<[f32; 3]> = (0..32)
                .map(|k| match k % 4 {
                    0 => [f32::NAN, 1.0, 0.0],
                    1 => [
                        rng.random_range(-50.0..50.0),
                        rng.random_range(-50.0..50.0),
                        0.0,
                    ],
                    _ => core::array::from_fn(|_| rng.random_range(-3.0..3.0)),
                })
                .collect();
            let before = env.velocities().to_vec();
            let alive = env.alive().to_vec();
            env.step_velocities(&cmds);
            for i in 0..32 {
                if !alive[i] {
                    continue;
                }
                let v = env.velocities()[i];
                assert!(norm(v) <= 2.0 + 1e-5, "speed {}", norm(v));
                assert!(norm(sub(v, before[i])) <= 4.0 * 0.1 + 1e-5);
            }
        }
    }
}

#[test]
fn a_lone_straight_uav_arrives_on_time() {
    let mut env = free_env(1);
    for seed in 0..5 {
        let mut ctl = Straight;
        env.reset(seed);
        let d = norm(sub(env.goals()[0], env.positions()[0]));
        let ep = run_episode(&mut env, &mut ctl, seed, |_| {});
        assert!(ep.uavs[0].success(), "{ep:?}");
        // Full speed covers 0.2 m per step; the 0 → 2 m/s ramp (5 steps) loses 0.4 m.
        let expected = ((d - 1.0 + 0.4) / 0.2).ceil();
        let steps = ep.steps as f32;
        assert!((steps - expected).abs() <= 2.0, "{steps} vs {expected}");
    }
}

#[test]
fn a_head_on_pair_collides() {
    let mut env = free_env(2);
    script(&mut env, 0, [10.0, 0.0, 3.0], [0.0; 3], [38.0, 0.0, 3.0]);
    script(&mut env, 1, [14.0, 0.0, 3.0], [0.0; 3], [2.0, 0.0, 3.0]);
    let mut ctl = Straight;
    let mut cmds = [[0.0; 3]; 2];
    let mut steps = 0;
    while !env.is_done() {
        crate::Controller::commands(&mut ctl, &env, &mut cmds);
        env.step_velocities(&cmds);
        steps += 1;
    }
    for r in env.records() {
        assert_eq!(r.status, UavStatus::Crashed);
        assert!(r.uav_collision && !r.obstacle_collision);
    }
    // 4 m apart, 0.4 m contact distance, closing at up to 4 m/s.
    assert!((9..=12).contains(&steps), "{steps}");
}

#[test]
fn the_swept_check_catches_a_pass_through_within_one_step() {
    for (offset_y, hit) in [(0.35f32, true), (0.45, false)] {
        let mut env = free_env(2);
        // Relative x goes +0.2 → −0.2 in one step; both end points are ≥ 0.4 m apart.
        script(
            &mut env,
            0,
            [20.0, 0.0, 3.0],
            [2.0, 0.0, 0.0],
            [38.0, 0.0, 3.0],
        );
        script(
            &mut env,
            1,
            [20.2, offset_y, 3.0],
            [-2.0, 0.0, 0.0],
            [2.0, offset_y, 3.0],
        );
        let out = env.step_velocities(&[[2.0, 0.0, 0.0], [-2.0, 0.0, 0.0]]);
        let end = norm(sub(env.positions()[0], env.positions()[1]));
        assert!(end > 0.4, "end points apart: {end}");
        assert_eq!(out.events[0].uav_collision, hit, "offset {offset_y}");
        assert_eq!(out.events[1].uav_collision, hit);
    }
}

#[test]
fn walls_pillars_and_balls_crash_a_uav() {
    // Wall: 0.25 m from the north wall, flying north.
    let mut env = free_env(1);
    script(
        &mut env,
        0,
        [20.0, 5.75, 3.0],
        [0.0, 1.0, 0.0],
        [38.0, 5.0, 3.0],
    );
    let out = env.step_velocities(&[[0.0, 2.0, 0.0]]);
    assert!(out.events[0].obstacle_collision && out.done);
    // Pillar: passing through its axis between steps.
    let mut env = Env::new(ScenarioConfig::pathway_v1(), 1).unwrap();
    let p = env.pillars()[0];
    script(
        &mut env,
        0,
        [p[0] - 0.65, p[1], 3.0],
        [2.0, 0.0, 0.0],
        [38.0, p[1], 3.0],
    );
    let out = env.step_velocities(&[[2.0, 0.0, 0.0]]);
    assert!(out.events[0].obstacle_collision);
    // Ball: a UAV placed just outside a ball, the ball moving into it.
    let mut env = Env::new(ScenarioConfig::pathway_v1(), 1).unwrap();
    let b = env.balls()[0];
    let dir = b.vel_mps;
    let speed = norm(dir);
    let ahead = [
        b.pos_m[0] + dir[0] / speed * 0.75,
        b.pos_m[1] + dir[1] / speed * 0.75,
        b.pos_m[2] + dir[2] / speed * 0.75,
    ];
    script(&mut env, 0, ahead, [0.0; 3], [38.0, 0.0, 3.0]);
    let mut crashed = false;
    for _ in 0..3 {
        crashed |= env.step_velocities(&[[0.0; 3]]).events[0].obstacle_collision;
    }
    assert!(crashed);
}

/// Random actions of set 1 (the set these tests' seeds were chosen with).
fn random_actions(rng: &mut ChaCha8Rng, n: usize) -> Vec<Action> {
    let actions = ActionSet::V1.actions();
    (0..n)
        .map(|_| actions[rng.random_range(0..actions.len())])
        .collect()
}

#[test]
fn a_half_speed_action_flies_its_velocity_command() {
    // `step` with set-2 actions is `step_velocities` with the runtime's commands for them,
    // bit for bit, and a half-speed UAV covers half the distance of a full-speed one.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut env = Env::new(ScenarioConfig::pathway_v1(), 8).unwrap();
    env.reset(3);
    let mut twin = env.clone();
    let set = ActionSet::V2.actions();
    for _ in 0..40 {
        let a: Vec<Action> = (0..8)
            .map(|_| set[rng.random_range(0..set.len())])
            .collect();
        let v_max = env.config().max_speed_mps;
        let cmds: Vec<[f32; 3]> = (0..8)
            .map(|i| {
                if twin.alive()[i] {
                    a[i].velocity_command(&twin.own_state(i), v_max)
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        env.step(&a);
        twin.step_velocities(&cmds);
        assert_eq!(env.positions(), twin.positions());
        assert_eq!(env.velocities(), twin.velocities());
    }

    let mut slow = free_env(1);
    let mut fast = free_env(1);
    for env in [&mut slow, &mut fast] {
        script(env, 0, [5.0, 0.0, 3.0], [0.0; 3], [35.0, 0.0, 3.0]);
    }
    let start = slow.positions()[0];
    for _ in 0..60 {
        slow.step(&[Action::SlowForward]);
        fast.step(&[Action::Forward]);
    }
    let (d_slow, d_fast) = (
        norm(sub(slow.positions()[0], start)),
        norm(sub(fast.positions()[0], start)),
    );
    assert!(
        d_slow > 0.0 && (d_slow / d_fast - 0.5).abs() < 0.05,
        "{d_slow} vs {d_fast}"
    );
    let v = slow.velocities()[0];
    assert!(
        (norm(v) - 0.5 * slow.config().max_speed_mps).abs() < 1e-3,
        "{v:?}"
    );
}

#[test]
fn same_seed_and_actions_give_bit_identical_trajectories() {
    let run = || {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), 16).unwrap();
        env.reset(42);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut bits: Vec<u32> = Vec::new();
        let mut rewards = Vec::new();
        while !env.is_done() {
            let a = random_actions(&mut rng, 16);
            let out = env.step(&a);
            rewards.push(out.team_reward.to_bits());
            for p in env.positions().iter().chain(env.velocities()) {
                bits.extend(p.iter().map(|x| x.to_bits()));
            }
            for i in 0..16 {
                for e in env.observation(i).entities {
                    bits.extend(e.rel_pos_m.iter().map(|x| x.to_bits()));
                }
            }
        }
        (bits, rewards)
    };
    assert_eq!(run(), run());

    let orca = || {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), 16).unwrap();
        let mut ctl = Orca::new(OrcaConfig::default());
        let mut bits = Vec::new();
        run_episode(&mut env, &mut ctl, 3, |e| {
            bits.extend(e.positions().iter().flatten().map(|x| x.to_bits()))
        });
        bits
    };
    assert_eq!(orca(), orca());
}

#[test]
fn grid_and_brute_force_sensing_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (k, n) in [2usize, 8, 32, 128].into_iter().enumerate() {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), n).unwrap();
        for seed in 0..12u64 {
            env.reset(seed * 7 + k as u64);
            let mut steps = 0;
            while !env.is_done() && steps < 120 {
                if steps % 10 == 0 {
                    for i in 0..n {
                        let got = env.observation(i).entities.to_vec();
                        assert_eq!(
                            got,
                            env.sensed_entities_brute_force(i),
                            "n {n} seed {seed} uav {i}"
                        );
                    }
                }
                let a = random_actions(&mut rng, n);
                env.step(&a);
                steps += 1;
            }
        }
    }
}

#[test]
fn observations_follow_the_sensing_rules() {
    let mut env = Env::new(ScenarioConfig::pathway_v1(), 32).unwrap();
    let c = env.config().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut saw_pillar = false;
    for _ in 0..100 {
        let a = random_actions(&mut rng, 32);
        if env.step(&a).done {
            break;
        }
        for i in 0..32 {
            let obs = env.observation(i);
            if !env.alive()[i] {
                assert!(obs.entities.is_empty());
                continue;
            }
            let n_uav = obs
                .entities
                .iter()
                .filter(|e| e.kind == dsrnet_runtime::EntityKind::Uav)
                .count();
            assert!(n_uav <= 8 && obs.entities.len() - n_uav <= 8);
            for e in obs.entities {
                assert!(norm(e.rel_pos_m) - e.radius_m <= c.sensing_radius_m + 1e-4);
                if e.radius_m == 0.0 {
                    // A pillar point: its axis is pillar_radius further along the same ray.
                    saw_pillar = true;
                    assert_eq!(e.rel_pos_m[2], 0.0);
                    assert_eq!(e.rel_vel_mps, env.velocities()[i].map(|v| -v));
                }
            }
            let s = env.global_state(i);
            assert_eq!(s[9], 1.0);
            assert!(s.iter().all(|x| x.abs() <= 1.0 + 1e-5));
        }
    }
    assert!(saw_pillar);
}

#[test]
fn discrete_forward_flies_exactly_like_straight() {
    let trace = |mut ctl: Box<dyn crate::Controller>| {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), 8).unwrap();
        let mut bits = Vec::new();
        let ep = run_episode(&mut env, &mut ctl, 4, |e| {
            bits.extend(e.positions().iter().flatten().map(|x| x.to_bits()))
        });
        (bits, ep)
    };
    let a = trace(Box::new(Straight));
    let b = trace(Box::new(DiscreteController::new(
        |_: &dsrnet_runtime::Observation<'_>| Action::Forward,
    )));
    assert_eq!(a, b);
}

#[test]
fn dead_uavs_are_ignored_and_done_is_sticky() {
    let mut env = free_env(2);
    script(
        &mut env,
        0,
        [20.0, 5.75, 3.0],
        [0.0, 1.0, 0.0],
        [38.0, 5.0, 3.0],
    );
    env.step_velocities(&[[0.0, 2.0, 0.0], [0.0; 3]]);
    assert!(!env.alive()[0] && env.alive()[1]);
    let frozen = env.positions()[0];
    let out = env.step_velocities(&[[2.0, 0.0, 0.0], [0.0; 3]]);
    assert_eq!(env.positions()[0], frozen);
    assert_eq!(out.events[0], crate::UavEvent::default());
    assert_eq!(env.global_state(0)[9], 0.0);
}

#[test]
fn swarm_sizes_up_to_256_run() {
    for n in [2usize, 3, 32, 128, 256] {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), n).unwrap();
        env.reset(1);
        for _ in 0..5 {
            env.step(&vec![Action::Forward; n]);
        }
        assert_eq!(env.alive().len(), n);
    }
    assert!(Env::new(ScenarioConfig::pathway_v1(), 0).is_err());
    assert!(Env::new(ScenarioConfig::pathway_v1(), 5000).is_err());
}

/// Every step's events, rewards and minimum separation against a brute-force recomputation
/// of the same step: all pairs and obstacles for the contacts, all UAVs for the gaps, the
/// reward formula written out.
#[test]
fn steps_match_a_brute_force_recomputation() {
    use crate::collide::{detect_brute_force, Contact, Start};
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (mut steps, mut uav_contacts) = (0, 0);
    for (k, n) in [3usize, 8, 64, 200].into_iter().enumerate() {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), n).unwrap();
        let mut orca = Orca::new(OrcaConfig::default());
        for seed in 0..3u64 {
            env.reset(seed * 5 + k as u64);
            let mut cmds = vec![[0.0f32; 3]; n];
            while !env.is_done() {
                if seed == 0 {
                    crate::Controller::commands(&mut orca, &env, &mut cmds);
                } else {
                    let a = random_actions(&mut rng, n);
                    for (i, c) in cmds.iter_mut().enumerate() {
                        *c = a[i].velocity_command(&env.own_state(i), 2.0);
                    }
                }
                let mut e2 = env.clone();
                e2.integrate(&cmds);
                e2.rebuild_grid();
                let mut contacts = vec![Contact::default(); n];
                let start = Start {
                    pos: &e2.prev_pos,
                    ball_pos: &e2.prev_ball_pos,
                };
                let ms = detect_brute_force(e2.world(), start, e2.min_separation_m, &mut contacts);
                let flew = e2.alive.clone();
                let out = env.step_velocities(&cmds);
                let c = env.config().clone();
                let w = &c.reward;
                let mut total = 0.0f32;
                for i in (0..n).filter(|&i| flew[i]) {
                    let e = out.events[i];
                    assert_eq!(
                        (e.uav_collision, e.obstacle_collision),
                        (contacts[i].uav, contacts[i].obstacle),
                        "n {n} seed {seed} step {} uav {i}",
                        env.step_count()
                    );
                    let p = e2.pos[i];
                    let before = norm(sub(e2.goal[i], e2.prev_pos[i]));
                    let after = norm(sub(e2.goal[i], p));
                    let mut r = w.progress_per_m * (before - after) - w.time_penalty_per_step;
                    if e.crashed() {
                        r -= w.crash_penalty;
                    } else {
                        if e.arrived {
                            r += w.arrival_bonus;
                        }
                        let gap = (0..n)
                            .filter(|&k| k != i && flew[k])
                            .map(|k| norm(sub(e2.pos[k], p)) - 2.0 * c.uav_radius_m)
                            .fold(f32::INFINITY, f32::min);
                        if gap < w.proximity_range_m {
                            r -= w.proximity_penalty * (1.0 - gap.max(0.0) / w.proximity_range_m);
                        }
                    }
                    assert_eq!(e.reward.to_bits(), r.to_bits(), "reward of uav {i}");
                    total += r;
                }
                assert_eq!(out.team_reward.to_bits(), (total / n as f32).to_bits());
                // Then sensing lowers the separation by every flying UAV's nearest UAV.
                let mut ms2 = ms * ms;
                for i in (0..n).filter(|&i| env.alive()[i]) {
                    if let Some(e) = env.observation(i).entities.first() {
                        if e.kind == dsrnet_runtime::EntityKind::Uav {
                            ms2 = ms2.min(crate::geometry::dot(e.rel_pos_m, e.rel_pos_m));
                        }
                    }
                }
                assert_eq!(
                    env.min_separation_m().to_bits(),
                    ms.min(ms2.sqrt()).to_bits()
                );
                steps += 1;
                uav_contacts += contacts.iter().filter(|c| c.uav).count();
            }
        }
    }
    assert!(
        steps > 1000 && uav_contacts > 50,
        "{steps} steps, {uav_contacts} contacts"
    );
}

/// The obstacle proximity term, recomputed by brute force: the nearest of the six faces and of
/// every pillar and ball (the brute-force sensing reference), for each UAV still flying.
#[test]
fn the_obstacle_proximity_term_matches_a_brute_force_recomputation() {
    let plain = ScenarioConfig::pathway_v1();
    let mut shaped = plain.clone();
    shaped.reward.obstacle_proximity_penalty = 0.3;
    shaped.reward.obstacle_proximity_range_m = 0.8;
    let n = 16;
    let (mut a, mut b) = (
        Env::new(plain, n).unwrap(),
        Env::new(shaped.clone(), n).unwrap(),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut near, mut crashes) = (0, 0);
    for seed in 0..4 {
        a.reset(seed);
        b.reset(seed);
        while !a.is_done() {
            let acts = random_actions(&mut rng, n);
            let out_a = a.step(&acts);
            let out_b = b.step(&acts);
            for i in 0..n {
                let (ea, eb) = (out_a.events[i], out_b.events[i]);
                assert_eq!((ea.crashed(), ea.arrived), (eb.crashed(), eb.arrived));
                crashes += usize::from(ea.obstacle_collision);
                let mut want = ea.reward;
                if b.alive()[i] {
                    let r = shaped.uav_radius_m;
                    let own = b.own_state(i);
                    let gap = b
                        .sensed_entities_brute_force(i)
                        .iter()
                        .filter(|e| e.kind != dsrnet_runtime::EntityKind::Uav)
                        .map(|e| norm(e.rel_pos_m) - e.radius_m - r)
                        .chain(own.wall_clearance_m.iter().map(|c| c - r))
                        .fold(f32::INFINITY, f32::min);
                    assert_eq!(gap.to_bits(), b.obstacle_gap_m(i).to_bits());
                    if gap < 0.8 {
                        near += 1;
                        want -= 0.3 * (1.0 - gap.max(0.0) / 0.8);
                    }
                }
                assert_eq!(eb.reward.to_bits(), want.to_bits(), "seed {seed} uav {i}");
            }
            assert_eq!(a.positions(), b.positions(), "shaping never moves a UAV");
        }
    }
    assert!(
        near > 100 && crashes > 5,
        "{near} shaped steps, {crashes} crashes"
    );
}

#[test]
fn a_nan_or_negative_shaping_term_is_rejected() {
    for bad in [f32::NAN, -0.1, f32::INFINITY] {
        let mut c = ScenarioConfig::pathway_v1();
        c.reward.obstacle_proximity_penalty = bad;
        assert!(Env::new(c, 4).is_err(), "penalty {bad}");
        let mut c = ScenarioConfig::pathway_v1();
        c.reward.obstacle_proximity_range_m = bad;
        assert!(Env::new(c, 4).is_err(), "range {bad}");
    }
}
