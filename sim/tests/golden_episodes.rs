//! Whole `pathway-v1` episodes are bit-identical to the simulator before the linear-time
//! rewrite (commit 2a63f8b): every step's outcome (team reward, per-UAV events and rewards),
//! every UAV's observation, global state, position, velocity and record, the minimum
//! separation, the balls, and the final episode statistics are hashed, and the hashes were
//! recorded with the old code. The benchmark tables depend on these numbers, so a change here
//! is a change of the benchmark, not a refactoring.
//!
//! Episodes: ORCA, random discrete actions and straight flight at N = 2 … 1024, evaluation
//! seeds and training seeds.

use dsrnet_runtime::{Action, ActionSet, EntityKind};
use dsrnet_sim::baselines::{Orca, OrcaConfig, Straight};
use dsrnet_sim::{evaluate, Controller, Env, EpisodeStats, ScenarioConfig, StepOutcome, UavStatus};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// FNV-1a over 32-bit words.
struct Hash(u64);

impl Hash {
    fn new() -> Self {
        Hash(0xcbf2_9ce4_8422_2325)
    }
    fn word(&mut self, w: u32) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f32) {
        self.word(x.to_bits());
    }
    fn fs(&mut self, xs: &[f32]) {
        xs.iter().for_each(|x| self.f(*x));
    }
    fn b(&mut self, x: bool) {
        self.word(u32::from(x));
    }
}

fn hash_outcome(h: &mut Hash, out: &StepOutcome) {
    h.f(out.team_reward);
    h.b(out.done);
    h.b(out.timed_out);
    for e in &out.events {
        h.b(e.arrived);
        h.b(e.uav_collision);
        h.b(e.obstacle_collision);
        h.f(e.reward);
    }
}

fn hash_env(h: &mut Hash, env: &Env) {
    h.word(env.step_count());
    h.b(env.is_done());
    h.b(env.timed_out());
    h.f(env.min_separation_m());
    for i in 0..env.n_uavs() {
        let obs = env.observation(i);
        h.fs(&obs.own.vel_mps);
        h.fs(&obs.own.goal_rel_m);
        h.fs(&obs.own.wall_clearance_m);
        h.f(obs.own.radius_m);
        h.word(obs.entities.len() as u32);
        for e in obs.entities {
            h.b(e.kind == EntityKind::Uav);
            h.fs(&e.rel_pos_m);
            h.fs(&e.rel_vel_mps);
            h.f(e.radius_m);
        }
        h.fs(&env.global_state(i));
        h.fs(&env.positions()[i]);
        h.fs(&env.velocities()[i]);
        h.b(env.alive()[i]);
        let r = env.records()[i];
        h.word(match r.status {
            UavStatus::Flying => 0,
            UavStatus::Arrived => 1,
            UavStatus::Crashed => 2,
        });
        h.b(r.uav_collision);
        h.b(r.obstacle_collision);
        h.word(r.left_at_step.map_or(u32::MAX, |s| s));
    }
    for b in env.balls() {
        h.fs(&b.pos_m);
        h.fs(&b.vel_mps);
    }
}

fn hash_stats(h: &mut Hash, s: &EpisodeStats) {
    h.word(s.seed as u32);
    h.word(s.steps);
    h.f(s.min_separation_m);
    for u in &s.uavs {
        h.b(u.uav_collision);
        h.b(u.obstacle_collision);
        h.b(u.arrived);
        h.b(u.timed_out);
        h.f(u.time_to_goal_s.unwrap_or(-1.0));
    }
}

#[derive(Clone, Copy, Debug)]
enum Pilot {
    Orca,
    Random,
    Straight,
}

/// Hash of one episode of `seed` at `n` UAVs, at most `max_steps` steps.
fn episode_hash(pilot: Pilot, n: usize, seed: u64, max_steps: u32) -> u64 {
    let mut env = Env::new(ScenarioConfig::pathway_v1(), n).unwrap();
    env.reset(seed);
    let mut h = Hash::new();
    hash_env(&mut h, &env);
    let mut orca = Orca::new(OrcaConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut cmds = vec![[0.0f32; 3]; n];
    let mut actions = vec![Action::Hover; n];
    while !env.is_done() && env.step_count() < max_steps {
        let out = match pilot {
            Pilot::Orca => {
                orca.commands(&env, &mut cmds);
                env.step_velocities(&cmds)
            }
            Pilot::Straight => {
                Straight.commands(&env, &mut cmds);
                env.step_velocities(&cmds)
            }
            Pilot::Random => {
                // Set 1: the golden traces were recorded with its nine actions.
                let set = ActionSet::V1.actions();
                for a in &mut actions {
                    *a = set[rng.random_range(0..set.len())];
                }
                env.step(&actions)
            }
        };
        hash_outcome(&mut h, &out);
        hash_env(&mut h, &env);
    }
    hash_stats(&mut h, &EpisodeStats::from_env(&env));
    h.0
}

/// `(pilot, N, seed, step limit, hash recorded with the old simulator)`.
const GOLDEN: &[(Pilot, usize, u64, u32, u64)] = &[
    (Pilot::Orca, 2, 0, 400, 0x93d7a1314f91c750),
    (Pilot::Orca, 2, 1_000_007, 400, 0x3ebbfd275fbb963f),
    (Pilot::Orca, 8, 1, 400, 0x8ad043f825de4661),
    (Pilot::Orca, 8, 1_000_000, 400, 0xfebffce99665b5d1),
    (Pilot::Orca, 32, 2, 400, 0x8806a9094928485a),
    (Pilot::Orca, 32, 1_000_003, 400, 0x366505ae8d522f86),
    (Pilot::Orca, 128, 3, 400, 0x6bfa95667dff23ee),
    (Pilot::Orca, 512, 12, 400, 0x3122fe248f88fe58),
    (Pilot::Orca, 1024, 1_000_000, 400, 0xe4ae0a0e6fb79e07),
    (Pilot::Random, 2, 4, 400, 0xd7693a0dcde437e8),
    (Pilot::Random, 8, 5, 400, 0x1914147e45efae73),
    (Pilot::Random, 32, 6, 400, 0xeb74f1afa9d72170),
    (Pilot::Random, 128, 1_000_011, 400, 0xb20126f5612a7046),
    (Pilot::Random, 1024, 7, 400, 0x8d1d94ac7ceb463d),
    (Pilot::Straight, 3, 8, 400, 0x36dd926f907e663d),
    (Pilot::Straight, 32, 9, 400, 0x424ed9205b617864),
    (Pilot::Straight, 128, 10, 400, 0x14dc3995d3bead1c),
    (Pilot::Straight, 256, 1_000_005, 400, 0xc1f469916106cf1c),
    (Pilot::Straight, 1024, 11, 400, 0xe71f2e5552e69d85),
];

#[test]
fn episodes_are_bit_identical_to_the_recorded_ones() {
    let mut wrong = Vec::new();
    for &(pilot, n, seed, max_steps, want) in GOLDEN {
        let got = episode_hash(pilot, n, seed, max_steps);
        if got != want {
            wrong.push(format!(
                "    (Pilot::{pilot:?}, {n}, {seed}, {max_steps}, {got:#018x}),"
            ));
        }
    }
    assert!(wrong.is_empty(), "hashes differ:\n{}", wrong.join("\n"));
}

#[test]
fn evaluation_metrics_are_the_recorded_ones() {
    let c = ScenarioConfig::pathway_v1();
    // Debug prints every float exactly (shortest round trip), unlike the CSV row.
    let rows = [
        format!(
            "{:?}",
            evaluate(&mut Orca::new(OrcaConfig::default()), &c, 8, 4).unwrap()
        ),
        format!("{:?}", evaluate(&mut Straight, &c, 32, 4).unwrap()),
    ];
    let mut h = Hash::new();
    for r in &rows {
        r.bytes().for_each(|b| h.word(u32::from(b)));
    }
    assert_eq!(
        format!("{:#018x}", h.0),
        "0xebb4f8236684d9bc",
        "rows:\n{}",
        rows.join("\n")
    );
}
