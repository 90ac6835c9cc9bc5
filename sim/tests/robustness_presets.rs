//! The robustness presets (`docs/WORLD.md`, "Robustness presets"): each is deterministic in
//! its seed, leaves the world of a seed alone (all but `dense`, which is another world),
//! corrupts exactly what it says, and every controller gets the same corrupted input.

use dsrnet_runtime::{Action, Entity, Observation};
use dsrnet_sim::baselines::{Orca, OrcaConfig, Straight};
use dsrnet_sim::{
    evaluate, run_episode, Controller, DiscreteController, Env, EpisodeStats, Preset,
    ScenarioConfig,
};

/// Every delivered entity list of an episode, per step, per UAV.
type Frames = Vec<Vec<Vec<Entity>>>;

fn delivered(env: &Env) -> Vec<Vec<Entity>> {
    (0..env.n_uavs())
        .map(|i| env.observation(i).entities.to_vec())
        .collect()
}

fn clean(env: &Env) -> Vec<Vec<Entity>> {
    (0..env.n_uavs())
        .map(|i| env.clean_observation(i).entities.to_vec())
        .collect()
}

/// Flies `ctl` on `config` at `n` UAVs for the episode of `seed`; returns what the UAVs
/// observed, the positions, and the outcome.
fn fly(
    config: ScenarioConfig,
    n: usize,
    seed: u64,
    ctl: &mut dyn Controller,
) -> (Frames, Vec<Vec<[f32; 3]>>, EpisodeStats) {
    let mut env = Env::new(config, n).unwrap();
    let (mut frames, mut pos) = (Vec::new(), Vec::new());
    let stats = run_episode(&mut env, ctl, seed, |e| {
        frames.push(delivered(e));
        pos.push(e.positions().to_vec());
    });
    (frames, pos, stats)
}

fn robustness_presets() -> [ScenarioConfig; 4] {
    [
        ScenarioConfig::pathway_v1_noise(),
        ScenarioConfig::pathway_v1_latency(),
        ScenarioConfig::pathway_v1_intruders(),
        ScenarioConfig::pathway_v1_dense(),
    ]
}

#[test]
fn each_preset_flies_the_same_episode_twice_for_a_seed() {
    for c in robustness_presets() {
        let mut orca = Orca::new(OrcaConfig::default());
        let a = fly(c.clone(), 6, 3, &mut orca);
        let b = fly(c.clone(), 6, 3, &mut orca);
        assert_eq!(a, b, "{}", c.name);
        // And another seed is another episode.
        let other = fly(c.clone(), 6, 4, &mut orca);
        assert_ne!(a.1, other.1, "{}", c.name);
    }
}

/// Noise, latency and intruders draw from streams of their own: the world of a seed is
/// `pathway-v1`'s. With `straight`, which reads no entity, whole episodes are equal.
#[test]
fn sensing_faults_and_intruders_leave_the_world_of_a_seed_alone() {
    let base = fly(ScenarioConfig::pathway_v1(), 8, 11, &mut Straight);
    for c in [
        ScenarioConfig::pathway_v1_noise(),
        ScenarioConfig::pathway_v1_latency(),
    ] {
        let run = fly(c.clone(), 8, 11, &mut Straight);
        assert_eq!(run.1, base.1, "{}: positions", c.name);
        assert_eq!(run.2, base.2, "{}: outcome", c.name);
        assert_ne!(run.0, base.0, "{}: observations should differ", c.name);
    }
    for seed in 0..5 {
        let mut a = Env::new(ScenarioConfig::pathway_v1(), 16).unwrap();
        let mut b = Env::new(ScenarioConfig::pathway_v1_intruders(), 16).unwrap();
        a.reset(seed);
        b.reset(seed);
        assert_eq!(a.positions(), b.positions());
        assert_eq!(a.goals(), b.goals());
        assert_eq!(a.balls(), b.balls());
        assert_eq!(a.pillars(), b.pillars());
    }
}

/// Over every delivered entity of a few hovering episodes (about 190,000 draws per
/// component group), `observed − exact` has mean within 5 standard errors of 0
/// (5 σ / √n ≈ 0.003) and a standard deviation within 2 % of the preset's σ (its standard
/// error is σ / √(2n) ≈ 0.16 %). Kinds, radii and the entity count are exact.
#[test]
fn noise_has_mean_zero_and_the_preset_sigma() {
    let c = ScenarioConfig::pathway_v1_noise();
    let (sp, sv) = (
        c.robustness.pos_noise_sigma_m,
        c.robustness.vel_noise_sigma_mps,
    );
    let mut env = Env::new(c, 16).unwrap();
    let hover = vec![[0.0f32; 3]; 16];
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    for seed in 0..2 {
        env.reset(seed);
        for _ in 0..200 {
            for i in 0..16 {
                let (o, e) = (
                    env.observation(i).entities,
                    env.clean_observation(i).entities,
                );
                assert_eq!(o.len(), e.len());
                for (o, e) in o.iter().zip(e) {
                    assert_eq!((o.kind, o.radius_m), (e.kind, e.radius_m));
                    for a in 0..3 {
                        pos.push(f64::from(o.rel_pos_m[a] - e.rel_pos_m[a]));
                        vel.push(f64::from(o.rel_vel_mps[a] - e.rel_vel_mps[a]));
                    }
                }
            }
            env.step_velocities(&hover);
        }
    }
    for (name, d, sigma) in [("position", &pos, sp), ("velocity", &vel, sv)] {
        let n = d.len() as f64;
        assert!(n > 100_000.0, "{name}: only {n} draws");
        let mean = d.iter().sum::<f64>() / n;
        let std = (d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n).sqrt();
        let sigma = f64::from(sigma);
        assert!(mean.abs() < 5.0 * sigma / n.sqrt(), "{name}: mean {mean}");
        assert!(
            (std / sigma - 1.0).abs() < 0.02,
            "{name}: std {std} vs {sigma}"
        );
    }
}

/// The entities observed at step t are exactly the clean ones of step max(t − k, 0) (so
/// before k steps, the reset's), for every UAV flying at t; the own state is current.
#[test]
fn latency_delivers_the_clean_entities_of_k_steps_before() {
    let c = ScenarioConfig::pathway_v1_latency();
    let k = c.robustness.latency_steps as usize;
    assert_eq!(k, 3);
    let mut env = Env::new(c, 8).unwrap();
    let mut orca = Orca::new(OrcaConfig::default());
    env.reset(2);
    orca.reset(&env);
    let mut history = vec![clean(&env)];
    let mut cmds = vec![[0.0f32; 3]; 8];
    let mut t: usize = 0;
    loop {
        let then = &history[t.saturating_sub(k)];
        for (i, then) in then.iter().enumerate() {
            let obs = env.observation(i);
            assert_eq!(obs.own, env.own_state(i), "own state is current");
            let want: &[Entity] = if env.alive()[i] { then } else { &[] };
            assert_eq!(obs.entities, want, "step {t}, UAV {i}");
        }
        if env.is_done() {
            break;
        }
        orca.commands(&env, &mut cmds);
        env.step_velocities(&cmds);
        t += 1;
        history.push(clean(&env));
    }
    assert!(t > 2 * k, "the episode should outlast the latency");
    // The delay is real: moving UAVs see something other than the present.
    assert!((k..t).any(|s| history[s] != history[s - k]));
}

/// Hovers every UAV it is asked for.
struct Hover;

impl Controller for Hover {
    fn commands(&mut self, _env: &Env, out: &mut [[f32; 3]]) {
        out.iter_mut().for_each(|c| *c = [0.0; 3]);
    }
}

#[test]
fn intruders_fly_the_straight_command_whatever_they_are_told() {
    let c = ScenarioConfig::pathway_v1_intruders();
    for (n, want) in [(2, 1), (16, 4)] {
        let mut env = Env::new(c.clone(), n).unwrap();
        env.reset(7);
        assert_eq!(env.intruders().iter().filter(|f| **f).count(), want);
        let starts = env.positions().to_vec();
        let (mut asked, mut straight) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        for _ in 0..30 {
            Hover.commands(&env, &mut asked);
            Straight.commands(&env, &mut straight);
            for i in 0..n {
                let want = if env.intruders()[i] {
                    straight[i]
                } else {
                    asked[i]
                };
                assert_eq!(env.flown_command(i, asked[i]), want);
            }
            env.step_velocities(&asked);
        }
        // Only the intruders moved; the hovering UAVs never left their start.
        for (i, start) in starts.iter().enumerate() {
            let moved = env.positions()[i] != *start;
            assert_eq!(moved, env.intruders()[i], "UAV {i}");
        }
        assert_eq!(EpisodeStats::from_env(&env).uavs.len(), n - want);
    }
    // The metrics count the UAVs under test only: 12 of 16 per episode.
    let m = evaluate(&mut Straight, &c, 16, 3).unwrap();
    assert_eq!(m.success.trials, 12 * 3);
}

#[test]
fn dense_preset_has_more_and_faster_balls() {
    let base = ScenarioConfig::pathway_v1();
    let c = ScenarioConfig::pathway_v1_dense();
    assert!(c.validate().is_ok());
    let mut env = Env::new(c.clone(), 32).unwrap();
    for seed in 0..5 {
        env.reset(seed);
        assert_eq!(env.balls().len(), c.n_balls);
        assert!(env.balls().len() > base.n_balls);
        for b in env.balls() {
            let speed = b.vel_mps.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((1.0 - 1e-4..=2.0 + 1e-4).contains(&speed), "{speed}");
        }
        assert!(!env.generation_info().lattice_fallback);
    }
}

/// A policy that records what it was given and flies straight.
#[derive(Default)]
struct Recording(Vec<Vec<Entity>>);

impl dsrnet_sim::DiscretePolicy for Recording {
    fn act(&mut self, obs: &Observation<'_>) -> Action {
        self.0.push(obs.entities.to_vec());
        Action::Forward
    }
}

/// A discrete policy (the learned policies' path) is given exactly the env's corrupted
/// observation; ORCA's neighbours are built from the same (tested in the ORCA module).
#[test]
fn a_discrete_policy_is_given_the_corrupted_observation() {
    for c in [
        ScenarioConfig::pathway_v1_noise(),
        ScenarioConfig::pathway_v1_latency(),
    ] {
        let mut env = Env::new(c.clone(), 8).unwrap();
        let mut ctl = DiscreteController::new(Recording::default());
        env.reset(1);
        let mut cmds = vec![[0.0f32; 3]; 8];
        let (mut want, mut exact) = (Vec::new(), Vec::new());
        for _ in 0..20 {
            for i in (0..8).filter(|&i| env.alive()[i]) {
                want.push(env.observation(i).entities.to_vec());
                exact.push(env.clean_observation(i).entities.to_vec());
            }
            ctl.commands(&env, &mut cmds);
            env.step_velocities(&cmds);
        }
        assert_eq!(ctl.policy.0, want, "{}", c.name);
        assert_ne!(ctl.policy.0, exact, "{}", c.name);
    }
}

#[test]
fn every_preset_name_resolves_to_its_config() {
    let names = [
        "pathway-v1",
        "pathway-v1-no-obstacles",
        "pathway-v1-noise",
        "pathway-v1-latency",
        "pathway-v1-intruders",
        "pathway-v1-dense",
    ];
    for name in names {
        let p = Preset::from_name(name).unwrap();
        assert_eq!(p.config().name, name);
    }
    assert_eq!(
        Preset::from_name("pathway-v1").unwrap().config(),
        ScenarioConfig::pathway_v1()
    );
}
